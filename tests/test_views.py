"""Camera sets (``camkernels.views``): where the eyes are, that every view looks at its target,
and ``posed`` for pose-built cameras."""

import numpy as np
import pytest

import camkernels as ck
from camkernels import views


def eye(pose):
    R, t = pose
    return -R.T @ t


def test_orbit_eyes_are_on_the_circle_at_the_elevation():
    target = np.array([0.5, -0.2, 1.0])
    poses = views.orbit(12, 3.0, target=target, elevation=30.0)
    up = np.array([0.0, -1.0, 0.0])
    for p in poses:
        d = eye(p) - target
        assert np.linalg.norm(d) == pytest.approx(3.0)
        assert np.degrees(np.arcsin(d @ up / 3.0)) == pytest.approx(30.0)
    steps = [np.linalg.norm(eye(a) - eye(b)) for a, b in zip(poses, poses[1:] + poses[:1])]
    assert np.ptp(steps) < 1e-9  # evenly spaced


@pytest.mark.parametrize("make", [lambda: views.orbit(7, 2.0, target=[1, 2, 3]),
                                  lambda: views.sphere(50, 4.0, target=[1, 2, 3]),
                                  lambda: views.random_views(9, [-5, -5, -5], [5, 5, 5], target=[1, 2, 3], seed=3),
                                  lambda: views.look_at_list([[4, 2, 3], [1, 2, -3]], [1, 2, 3])])
def test_every_view_sees_its_target_at_the_principal_point(make):
    cam = ck.Pinhole.from_intrinsics(f=100.0, cx=32.0, cy=24.0)
    for c in views.posed(cam, make()):
        p = c.project(np.array([[1.0, 2.0, 3.0]]))
        assert p.valid[0]
        np.testing.assert_allclose(p.uv[0], [32.0, 24.0], atol=1e-9)


def test_fibonacci_directions_cover_the_sphere():
    poses = views.sphere(400, 1.0)
    E = np.array([eye(p) for p in poses])
    np.testing.assert_allclose(np.linalg.norm(E, axis=1), 1.0)
    assert np.abs(E.mean(axis=0)).max() < 0.01  # balanced
    probe = np.random.default_rng(0).normal(size=(2000, 3))
    probe /= np.linalg.norm(probe, axis=1)[:, None]
    gap = np.arccos(np.clip(probe @ E.T, -1, 1)).min(axis=1).max()
    assert gap < 0.15  # no direction farther than ~8.6 degrees from a view


def test_posed_keeps_the_lens_and_refuses_matrix_cameras():
    lens = ck.FisheyeCamera(30, 30, 32, 24, k1=0.02, depth="range")
    got = views.posed(lens, views.orbit(3, 2.0))
    assert all(type(c) is ck.FisheyeCamera and c.params == lens.params and c.depth == "range" for c in got)
    with pytest.raises(ValueError, match="not built from a pose"):
        views.posed(ck.scenes.default_cameras(8, 8)["LinearPushbroom"], views.orbit(2, 1.0))
    with pytest.raises(ValueError, match=r"poses\[0\]"):
        views.posed(lens, [np.eye(3)])


def test_bad_arguments_name_themselves():
    with pytest.raises(ValueError, match="n"):
        views.orbit(0, 1.0)
    with pytest.raises(ValueError, match="radius"):
        views.sphere(3, -1.0)
    with pytest.raises(ValueError, match="elevation"):
        views.orbit(3, 1.0, elevation=90)
    with pytest.raises(ValueError, match="hi must exceed lo"):
        views.random_views(3, [0, 0, 0], [1, 0, 1])
    with pytest.raises(ValueError, match="eyes"):
        views.look_at_list(np.zeros((2, 2)))
