"""The BOP scene writer (``camkernels.bop.write_bop``): the documented files and keys with their
types, poses that project the model origin where camkernels does (in OpenCV's pixel convention),
depth PNGs and masks equal to the buffers."""

import json

import numpy as np
import pytest
import trimesh
from PIL import Image

import camkernels as ck
from camkernels import bop, views

from _impls import DEVICES

pytestmark = pytest.mark.skipif(not DEVICES, reason="no Warp device can compile kernels here")
W, H = 40, 30


@pytest.mark.parametrize("device", DEVICES)
def test_write_bop_scene_folder(tmp_path, device):
    scene = ck.Scene(device=device)
    box = trimesh.creation.box(extents=(40.0, 40.0, 40.0))  # mm
    ball = trimesh.creation.icosphere(subdivisions=2, radius=25.0)
    T = np.eye(4)
    T[:3, 3] = [-15.0, 0.0, 0.0]
    scene.add(box.vertices, box.faces, pose=T, obj_id=1)
    T2 = np.eye(4)
    T2[:3, 3] = [20.0, 5.0, -30.0]
    scene.add(ball.vertices, ball.faces, pose=T2, obj_id=5)
    cams = views.posed(ck.Pinhole.from_intrinsics(f=40.0, cx=W / 2, cy=H / 2), views.orbit(3, 250.0))
    docs = bop.write_bop(tmp_path, scene, cams, W, H, depth_scale=0.1)
    for name in ("scene_camera", "scene_gt", "scene_gt_info"):
        assert json.loads((tmp_path / f"{name}.json").read_text()) == docs[name]
    for im, cam in enumerate(cams):
        c = docs["scene_camera"][str(im)]
        assert set(c) == {"cam_K", "depth_scale", "cam_R_w2c", "cam_t_w2c"}
        K = np.reshape(c["cam_K"], (3, 3))
        assert K[0, 2] == cam.cx - 0.5 and K[1, 2] == cam.cy - 0.5
        info = scene.info(cam, W, H)
        buf = scene.render(cam, W, H)
        for gt, (g, gi) in enumerate(zip(docs["scene_gt"][str(im)], docs["scene_gt_info"][str(im)])):
            assert set(g) == {"cam_R_m2c", "cam_t_m2c", "obj_id"} and isinstance(g["obj_id"], int)
            assert set(gi) == {"bbox_obj", "bbox_visib", "px_count_all", "px_count_valid", "px_count_visib",
                               "visib_fract"}
            # the model origin through K [R_m2c | t_m2c] is camkernels' projection less half a pixel
            x = K @ np.asarray(g["cam_t_m2c"])
            want = cam.project(scene.pose(g["obj_id"])[None, :3, 3]).uv[0] - 0.5
            np.testing.assert_allclose(x[:2] / x[2], want, atol=1e-9)
            o = info[g["obj_id"]]
            assert gi["px_count_visib"] == o.px_count_visib and gi["bbox_obj"] == list(o.bbox_obj)
            for sub, m in (("mask", o.mask), ("mask_visib", o.mask_visib)):
                got = np.asarray(Image.open(tmp_path / sub / f"{im:06d}_{gt:06d}.png"))
                np.testing.assert_array_equal(got == 255, m)
        depth = ck.writers.read_depth_png(tmp_path / "depth" / f"{im:06d}.png", 0.1)
        hit = np.isfinite(buf.depth)
        np.testing.assert_array_equal(np.isfinite(depth), hit)
        assert np.abs(depth[hit] - buf.depth[hit]).max() <= 0.05 + 1e-4


def test_write_bop_refuses_non_pinhole_cameras(tmp_path):
    scene = ck.Scene()
    box = trimesh.creation.box()
    scene.add(box.vertices, box.faces)
    with pytest.raises(ValueError, match="cameras\\[0\\]: BOP stores a pinhole K"):
        bop.write_bop(tmp_path, scene, [ck.FisheyeCamera(10, 10, 5, 5)], 10, 10)
