"""The lens models against outside implementations: OpenCV (``cv2.projectPoints``,
``cv2.fisheye.projectPoints``) and COLMAP (pycolmap's camera models), to 1e-6 px on random points
inside each model's valid domain, and COLMAP's model table (names, ids, parameter orders)."""

import cv2
import numpy as np
import pycolmap
import pytest

import camkernels as ck
from camkernels import colmap

W, H = 640, 480
#: A plausible value of every COLMAP parameter name.
VALUES = {"f": 400, "fx": 400, "fy": 420, "cx": 321, "cy": 239, "k": -0.05, "k1": -0.05, "k2": 0.01, "p1": 1e-3,
          "p2": -5e-4, "k3": 2e-3, "k4": -1e-3, "k5": 0.002, "k6": -0.001, "omega": 0.9, "sx1": 1e-3, "sy1": -1e-3,
          "k0": -0.05, "p0": 5e-4, "s0": 1e-3, "s1": -1e-4, "s2": 2e-3, "s3": 1e-4, "alpha": 0.6, "beta": 1.1,
          "w": W, "h": H}


def in_view(rng, n=2000, half=0.6):
    """Camera-frame points in front, within ``half`` of the axis in x/z and y/z."""
    return np.column_stack([rng.uniform(-half, half, (n, 2)), np.ones(n)]) * rng.uniform(0.5, 5, (n, 1))


def test_the_colmap_table_is_pycolmaps():
    """Every pycolmap model is in the table with its id and parameter names in order, and no other."""
    theirs = {}
    for mid in pycolmap.CameraModelId.__members__.values():
        if mid.name == "INVALID":
            continue
        theirs[mid.name] = (int(mid), tuple(s.strip() for s in pycolmap.Camera(model=mid, width=W, height=H)
                                            .params_info.split(",")))
    ours = {m.name: (m.id, m.params) for m in colmap.MODELS.values()}
    assert ours == theirs


@pytest.mark.parametrize("name", list(colmap.MODELS))
def test_colmap_models_project_and_cast_rays_as_pycolmap(name):
    m = colmap.MODELS[name]
    params = [VALUES[n] for n in m.params]
    theirs = pycolmap.Camera(model=name, width=W, height=H, params=params)
    cam = ck.from_colmap(name, W, H, params)
    rng = np.random.default_rng(m.id)
    X = in_view(rng)
    got = cam.project(X)
    want = theirs.img_from_cam(X)
    assert got.valid.all() and np.isfinite(want).all()
    np.testing.assert_allclose(got.uv, want, rtol=0, atol=1e-6)
    uv = np.column_stack([rng.uniform(0, W, 500), rng.uniform(0, H, 500)])
    _, D = cam.rays(uv)
    np.testing.assert_allclose(D / np.linalg.norm(D, axis=1)[:, None], theirs.cam_ray_from_img(uv), rtol=0, atol=1e-9)


@pytest.mark.parametrize("n", [4, 5, 8, 12])
def test_opencv_cameras_project_as_cv2(n):
    rng = np.random.default_rng(n)
    K = np.array([[500.0, 0.0, 319.5], [0.0, 510.0, 239.5], [0.0, 0.0, 1.0]])
    dist = np.array([-0.2, 0.05, 1e-3, -2e-3, 0.01, 0.02, -0.01, 0.003, 1e-3, -1e-4, 2e-3, 1e-4])[:n]
    rvec, tvec = rng.normal(size=3) * 0.2, rng.normal(size=3) * 0.1
    R = cv2.Rodrigues(rvec)[0]
    cam = ck.OpenCVCamera.from_opencv(K, dist, R=R, t=tvec)
    X = (in_view(rng) - tvec) @ R  # world points in front of the camera
    want, _ = cv2.projectPoints(X, rvec, tvec, K, dist)
    got = cam.project(X)
    assert got.valid.all()
    np.testing.assert_allclose(got.uv - 0.5, want[:, 0], rtol=0, atol=1e-6)


@pytest.mark.parametrize("alpha", [0.0, 0.01])
def test_fisheye_cameras_project_as_cv2_fisheye(alpha):
    rng = np.random.default_rng(3)
    K = np.array([[300.0, 300.0 * alpha, 319.5], [0.0, 310.0, 239.5], [0.0, 0.0, 1.0]])
    D = np.array([0.05, -0.01, 2e-3, -1e-4])
    cam = ck.FisheyeCamera.from_opencv(K, D)
    X = in_view(rng, half=2.5)  # up to 74 degrees off the axis
    want, _ = cv2.fisheye.projectPoints(X[:, None], np.zeros(3), np.zeros(3), K, D, alpha=alpha)
    got = cam.project(X)
    assert got.valid.all()
    np.testing.assert_allclose(got.uv - 0.5, want[:, 0], rtol=0, atol=1e-6)


def test_cv2_folds_points_beyond_the_radial_limit_into_the_image_and_camkernels_does_not():
    """OpenCV's projectPoints images a point far outside the field of view inside the image when
    the radial polynomial folds back; the camera's valid domain refuses it."""
    K = np.array([[500.0, 0.0, 319.5], [0.0, 500.0, 239.5], [0.0, 0.0, 1.0]])
    dist = np.array([-0.5, 0.0, 0.0, 0.0, 0.0])
    cam = ck.OpenCVCamera.from_opencv(K, dist)
    X = np.array([[1.5, 0.0, 1.0]])  # 56 degrees off the axis: 1.5 (1 - 0.5 1.5^2) < 0 folds it left
    want, _ = cv2.projectPoints(X, np.zeros(3), np.zeros(3), K, dist)
    assert 0 <= want[0, 0, 0] < 640
    assert not cam.project(X).valid[0]
