"""Per-pixel attributes (``camkernels.attributes``): interpolation against a numpy evaluation of
the reference buffers, per-face lookups that never wrap -1, normals of a sphere against the
analytic normal, frames and bad input."""

import functools

import numpy as np
import pytest
import trimesh

import camkernels as ck
from camkernels import attributes, reference


@functools.lru_cache(maxsize=1)
def sphere_scene():
    m = trimesh.creation.icosphere(subdivisions=4, radius=0.8)
    R, t = ck.geometry.look_at(np.array([0.3, -0.4, -3.0]), np.zeros(3))
    cam = ck.Pinhole.from_intrinsics(f=60.0, cx=24.0, cy=18.0, R=R, t=t)
    V, F = np.asarray(m.vertices), np.asarray(m.faces)
    return V, F, cam, reference.render_mesh(V, F, cam, 48, 36)


def test_interpolate_is_the_float32_weighted_sum_in_vertex_order():
    V, F, cam, buf = sphere_scene()
    attr = np.random.default_rng(0).normal(size=(len(V), 4)).astype(np.float32)
    got = attributes.interpolate(buf, F, attr, fill=[1, 2, 3, 4])
    hit = buf.face >= 0
    assert hit.mean() > 0.2 and got.shape == (36, 48, 4) and got.dtype == np.float32
    want = np.zeros((hit.sum(), 4), np.float32)
    for j in range(3):
        want = want + buf.bary[hit][:, j:j + 1] * attr[F[buf.face[hit], j]]
    assert got[hit].tobytes() == want.tobytes()
    assert (got[~hit] == [1, 2, 3, 4]).all()
    one = attributes.interpolate(buf, F, attr[:, 0])
    assert one.shape == (36, 48) and (one[hit] == got[hit][:, 0]).all() and (one[~hit] == 0).all()


def test_interpolated_object_coordinates_are_the_hit_points():
    V, F, cam, buf = sphere_scene()
    xyz = attributes.interpolate(buf, F, V.astype(np.float32))
    hit = buf.face >= 0
    rows, cols = np.nonzero(hit)
    X = cam.back_project(np.column_stack([cols + 0.5, rows + 0.5]), buf.depth[hit].astype(np.float64))
    np.testing.assert_allclose(xyz[hit], X, atol=1e-5)


def test_face_values_never_wrap_minus_one():
    V, F, cam, buf = sphere_scene()
    ids = np.arange(len(F)) + 100
    got = attributes.face_values(buf, ids, fill=-7)
    assert (got[buf.face < 0] == -7).all()
    assert (got[buf.face >= 0] == buf.face[buf.face >= 0] + 100).all()
    assert not np.isin(ids[-1], got[buf.face < 0])


# the mesh is a sphere to within its facets: face normals are off by up to the facets' angular
# radius (edge / radius ~ 0.06), interpolated vertex normals by a fraction of it
@pytest.mark.parametrize("kind, tol", [("face", 0.06), ("vertex", 0.01)])
def test_sphere_normals_are_the_analytic_normal_facing_the_camera(kind, tol):
    V, F, cam, buf = sphere_scene()
    n = attributes.normals(buf, V, F, cam, kind=kind)
    hit = buf.face >= 0
    rows, cols = np.nonzero(hit)
    X = cam.back_project(np.column_stack([cols + 0.5, rows + 0.5]), buf.depth[hit].astype(np.float64))
    want = X / np.linalg.norm(X, axis=1)[:, None]  # outward; the visible side faces the camera
    assert np.abs(np.linalg.norm(n[hit], axis=1) - 1).max() < 1e-5
    assert np.abs(n[hit] - want).max() < tol
    assert (n[~hit] == 0).all()
    cam_n = attributes.normals(buf, V, F, cam, kind=kind, frame="camera")
    np.testing.assert_allclose(cam_n[hit], n[hit] @ cam.R.T, atol=1e-6)
    assert (cam_n[hit][:, 2] < 0.2).all()  # facing the camera: pointing back along -z mostly


def test_normals_face_the_camera_from_inside_a_closed_mesh():
    m = trimesh.creation.box(extents=(4.0, 4.0, 4.0))
    cam = ck.Pinhole.from_intrinsics(f=20.0, cx=16.0, cy=12.0)
    buf = reference.render_mesh(m.vertices, m.faces, cam, 32, 24)
    n = attributes.normals(buf, m.vertices, m.faces, cam)
    assert (buf.face >= 0).all() and np.allclose(n[12, 16], [0, 0, -1], atol=1e-6)


def test_bad_input_names_the_argument():
    V, F, cam, buf = sphere_scene()
    with pytest.raises(ValueError, match="attribute has"):
        attributes.interpolate(buf, F, np.zeros((3, 2)))
    with pytest.raises(ValueError, match="faces"):
        attributes.interpolate(buf, F[:, :1], np.zeros((len(V), 2)))
    with pytest.raises(ValueError, match="faces: the buffers name face"):
        attributes.interpolate(buf, F[:10], np.zeros((len(V), 2)))
    with pytest.raises(TypeError, match="MeshBuffers"):
        attributes.interpolate(buf.face, F, np.zeros(len(V)))
    with pytest.raises(ValueError, match="kind"):
        attributes.normals(buf, V, F, cam, kind="smooth")
    with pytest.raises(ValueError, match="rotation R"):
        push = ck.scenes.default_cameras(48, 36)["LinearPushbroom"]
        attributes.normals(buf, V, F, push, frame="camera")
    with pytest.raises(ValueError, match="values has"):
        attributes.face_values(buf, np.zeros(3))
