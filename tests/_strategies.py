"""Hypothesis strategies: random cameras of every model framing the unit ball around the origin,
and the cloud scale each needs. Shared by the reference and kernel tests."""

from __future__ import annotations

import numpy as np
from hypothesis import strategies as st

import camkernels as ck

MODELS = [
    "Pinhole", "ProjectiveCamera", "ProjectiveCamera(at infinity)", "Orthographic",
    "ScaledOrthographic", "WeakPerspective", "AffineCamera", "ParaPerspective",
    "LinearPushbroom", "LineCamera",
]


@st.composite
def rotations(draw) -> np.ndarray:
    q = np.array(draw(st.lists(st.floats(-1, 1), min_size=4, max_size=4)))
    if np.linalg.norm(q) < 0.1:
        q = np.array([1.0, 0.0, 0.0, 0.0])
    w, x, y, z = q / np.linalg.norm(q)
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ])


def rotation2(theta: float) -> np.ndarray:
    return np.array([[np.cos(theta), -np.sin(theta)], [np.sin(theta), np.cos(theta)]])


@st.composite
def cameras(draw, model: str, width: int, height: int):
    """A camera of ``model`` that sees the unit ball around the origin roughly filling a
    width x height image."""
    R = draw(rotations())
    dist = draw(st.floats(2.0, 12.0))
    t = np.array([draw(st.floats(-0.3, 0.3)), draw(st.floats(-0.3, 0.3)), dist])
    size = max(width, height)
    f = draw(st.floats(0.3, 1.5)) * size * dist / 2.0
    fx, fy = f, f * draw(st.floats(0.7, 1.4))
    cx = draw(st.floats(0.0, float(width)))
    cy = draw(st.floats(0.0, float(height)))
    skew = draw(st.floats(-0.1, 0.1)) * f
    pin = ck.Pinhole.from_intrinsics(fx=fx, fy=fy, cx=cx, cy=cy, skew=skew, R=R, t=t)
    k = f / dist
    if model == "Pinhole":
        return pin
    if model == "ProjectiveCamera":
        lam = draw(st.sampled_from([-1.0, 1.0])) * draw(st.floats(0.05, 20.0))
        return ck.ProjectiveCamera(lam * pin.matrix())
    if model == "ProjectiveCamera(at infinity)":
        A = ck.AffineCamera.from_pinhole(pin, dist).matrix()
        # a non-affine camera at infinity: a homography with a real perspective row
        h = np.array([draw(st.floats(0.02, 0.3)) * draw(st.sampled_from([-1.0, 1.0])),
                      draw(st.floats(-0.3, 0.3))]) / size
        H = np.array([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [h[0], h[1], 1.0]])
        lam = draw(st.sampled_from([-1.0, 1.0])) * draw(st.floats(0.05, 20.0))
        return ck.ProjectiveCamera(lam * H @ A)
    pp = (cx, cy)
    if model == "Orthographic":
        # one world unit per pixel: tests draw clouds scale_for(camera) times larger
        return ck.Orthographic(R, t, principal_point=pp)
    if model == "ScaledOrthographic":
        return ck.ScaledOrthographic(R, t, k, principal_point=pp)
    if model == "WeakPerspective":
        return ck.WeakPerspective(R, t, fx / dist, fy / dist, principal_point=pp)
    if model == "AffineCamera":
        return ck.AffineCamera.from_pinhole(pin, dist)
    if model == "ParaPerspective":
        return ck.ParaPerspective.from_pinhole(pin, dist * draw(st.floats(0.8, 1.25)))
    if model == "LinearPushbroom":
        vx = draw(st.floats(0.5, 2.0)) * 2.0 / width * draw(st.sampled_from([-1.0, 1.0]))
        vy, vz = draw(st.floats(-0.5, 0.5)) / width, draw(st.floats(-0.5, 0.5)) / width
        u0 = draw(st.floats(0.0, float(width)))
        C0 = R.T @ np.array([-vx * u0, -vy * u0, -dist])
        return ck.LinearPushbroom.from_motion(C0, R.T @ np.array([vx, vy, vz]), R, f=fy, cv=cy)
    if model == "LineCamera":
        th = draw(st.floats(-np.pi, np.pi))
        R2 = rotation2(th)
        c = -R2.T @ np.array([draw(st.floats(-0.3, 0.3)), dist])
        alpha = draw(st.floats(0.3, 1.5)) * width * dist / 2.0
        return ck.LineCamera.from_params(alpha, cx, theta=th, c=c)
    raise ValueError(model)


def scale_for(camera) -> float:
    """World radius of the cloud a test should draw for this camera (the orthographic camera has
    one world unit per pixel)."""
    if isinstance(camera, ck.Orthographic):
        return 12.0
    return 1.0
