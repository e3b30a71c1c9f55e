"""Scenes of several objects (``camkernels.Scene``): the instance buffer against rendering each
object alone (an object owns the pixels where its depth is the smallest), BOP-style masks and
statistics, moving objects by pose, trimesh scenes, bad input."""

import numpy as np
import pytest
import trimesh

import camkernels as ck

from _impls import DEVICES

pytestmark = pytest.mark.skipif(not DEVICES, reason="no Warp device can compile kernels here")
W, H = 48, 36


def pose(t, angle=0.0):
    T = np.eye(4)
    c, s = np.cos(angle), np.sin(angle)
    T[:3, :3] = [[c, 0, s], [0, 1, 0], [-s, 0, c]]
    T[:3, 3] = t
    return T


def camera():
    R, t = ck.geometry.look_at(np.array([0.2, -0.5, -4.0]), np.zeros(3))
    return ck.Pinhole.from_intrinsics(f=50.0, cx=W / 2, cy=H / 2, R=R, t=t)


def two_objects(device):
    box = trimesh.creation.box(extents=(1.0, 1.0, 1.0))
    ball = trimesh.creation.icosphere(subdivisions=2, radius=0.6)
    scene = ck.Scene(device=device)
    a = scene.add(box.vertices, box.faces, pose=pose([-0.3, 0.0, 0.0], 0.4))
    b = scene.add(ball.vertices, ball.faces, pose=pose([0.4, 0.1, -0.8]), obj_id=7, category="ball")
    return scene, a, b


@pytest.mark.parametrize("device", DEVICES)
@pytest.mark.parametrize("method", ["raster", "raycast"])
def test_each_object_owns_the_pixels_where_it_is_nearest(device, method):
    scene, a, b = two_objects(device)
    cam = camera()
    buf = scene.render(cam, W, H, method=method)
    assert buf.instance.dtype == np.int32 and set(np.unique(buf.instance)) == {-1, a, b}
    alone = {}
    V, F, ids = scene.world_mesh()
    for i in scene.ids:
        sel = ids == i
        alone[i] = ck.render_mesh(V, F[sel], cam, W, H, method=method, device=device)
    nearest = np.where(alone[a].depth <= alone[b].depth, a, b)
    anyhit = (alone[a].face >= 0) | (alone[b].face >= 0)
    np.testing.assert_array_equal(buf.instance, np.where(anyhit, nearest, -1))
    for i in scene.ids:
        own = buf.instance == i
        np.testing.assert_array_equal(buf.depth[own], alone[i].depth[own])
    assert (buf.face[buf.instance == b] >= scene.face_offsets[b]).all()


@pytest.mark.parametrize("device", DEVICES)
def test_info_masks_and_statistics(device):
    scene, a, b = two_objects(device)
    cam = camera()
    info = scene.info(cam, W, H)
    for i, inf in info.items():
        assert (inf.mask_visib <= inf.mask).all()  # owned pixels are within the own silhouette
        assert inf.px_count_all == inf.mask.sum() and inf.px_count_visib == inf.mask_visib.sum()
        assert 0.0 <= inf.visib_fract <= 1.0
        rows, cols = np.nonzero(inf.mask)
        assert inf.bbox_obj == (cols.min(), rows.min(), cols.max() - cols.min() + 1, rows.max() - rows.min() + 1)
    assert info[b].visib_fract == 1.0 and info[a].visib_fract < 1.0  # the ball is in front of the box


@pytest.mark.parametrize("device", DEVICES)
def test_moving_an_object_by_pose(device):
    scene, a, b = two_objects(device)
    cam = camera()
    before = scene.render(cam, W, H)
    scene.set_pose(b, pose([5.0, 0.0, 0.0]))  # out of view
    after = scene.render(cam, W, H)
    assert (after.instance != b).all() and (before.instance == b).any()
    info = scene.info(cam, W, H, buffers=after)
    assert info[b].px_count_all == 0 and info[b].visib_fract == 0.0 and info[b].bbox_obj == (-1, -1, -1, -1)


@pytest.mark.parametrize("device", DEVICES)
def test_a_trimesh_scene_becomes_objects_at_their_node_transforms(device):
    box = trimesh.creation.box(extents=(1.0, 1.0, 1.0))
    ball = trimesh.creation.icosphere(subdivisions=2, radius=0.6)
    ts = trimesh.Scene()
    ts.add_geometry(box, node_name="box", geom_name="box", transform=pose([-0.3, 0.0, 0.0], 0.4))
    ts.add_geometry(ball, node_name="ball", geom_name="ball", transform=pose([0.4, 0.1, -0.8]))
    got = ck.Scene.from_trimesh(ts, device=device).render(camera(), W, H)
    scene, _, _ = two_objects(device)
    want = scene.render(camera(), W, H)
    assert got.depth.tobytes() == want.depth.tobytes()
    assert sorted(np.unique(got.instance)) == [-1, 0, 1]


def test_bad_input_is_refused_by_name():
    scene = ck.Scene()
    with pytest.raises(ValueError, match="no objects"):
        scene.world_mesh()
    box = trimesh.creation.box()
    scene.add(box.vertices, box.faces, obj_id=3)
    with pytest.raises(ValueError, match="already"):
        scene.add(box.vertices, box.faces, obj_id=3)
    with pytest.raises(ValueError, match="obj_id"):
        scene.add(box.vertices, box.faces, obj_id=-2)
    with pytest.raises(ValueError, match="no object 9"):
        scene.set_pose(9, np.eye(4))
    bad = np.eye(4)
    bad[3, 0] = 1.0
    with pytest.raises(ValueError, match="pose"):
        scene.set_pose(3, bad)
    with pytest.raises(ValueError, match="rotation"):
        scene.set_pose(3, np.diag([2.0, 1.0, 1.0, 1.0]))
    with pytest.raises(TypeError, match="trimesh.Scene"):
        ck.Scene.from_trimesh("scene.glb")
