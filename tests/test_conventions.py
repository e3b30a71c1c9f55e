"""The written conventions, each checked once."""

import numpy as np
import pytest

import camkernels as ck
from camkernels import conventions, geometry, reference


def test_camera_axes_x_right_y_down_z_forward():
    R, t = geometry.look_at([0, 0, -5.0], [0, 0, 0], up=(0, -1, 0))
    cam = ck.Pinhole.from_intrinsics(f=10, cx=50, cy=50, R=R, t=t)
    c = cam.project(np.array([[1.0, 0, 0], [0, 1.0, 0], [0, 0, 0]])).uv
    assert c[0, 0] > c[2, 0] and c[0, 1] == c[2, 1]   # +x is to the right
    assert c[1, 1] > c[2, 1] and c[1, 0] == c[2, 0]   # +y is down
    np.testing.assert_allclose(cam.t, -cam.R @ cam.center)


def test_pixel_centres_at_half_integers():
    c = conventions.pixel_centers(3, 2)
    np.testing.assert_array_equal(c, [[0.5, 0.5], [1.5, 0.5], [2.5, 0.5],
                                      [0.5, 1.5], [1.5, 1.5], [2.5, 1.5]])
    # a point at the optical axis of a camera with cx = W / 2 lands on the middle pixel's edge
    # for even W and in the middle pixel for odd W
    cam = ck.Pinhole.from_intrinsics(f=1, cx=1.5, cy=1.5)
    assert reference.render_points(np.array([[0, 0, 1.0]]), cam, 3, 3).index[1, 1] == 0


def test_opencv_intrinsics_converter():
    Kcv = np.array([[500.0, 0, 319.5], [0, 500, 239.5], [0, 0, 1]])
    K = conventions.K_from_opencv(Kcv)
    assert K[0, 2] == 320 and K[1, 2] == 240
    np.testing.assert_array_equal(conventions.K_to_opencv(K), Kcv)
    # OpenCV's pixel (0, 0) centre is at 0.0; ours at 0.5: the same ray
    cam = ck.Pinhole(K)
    X = np.array([[(0 - 319.5) / 500, (0 - 239.5) / 500, 1.0]])
    np.testing.assert_allclose(cam.project(X).uv, [[0.5, 0.5]])


def test_buffer_dtypes_and_empty_values():
    res = reference.render_points(np.zeros((0, 3)), ck.Pinhole.from_intrinsics(f=1), 4, 3)
    assert res.depth.shape == (3, 4) and res.depth.dtype == np.float32 and np.isposinf(res.depth).all()
    assert res.index.dtype == np.int64 and (res.index == -1).all()
    with pytest.raises(ValueError):
        res.depth[0, 0] = 1.0  # results are read-only
