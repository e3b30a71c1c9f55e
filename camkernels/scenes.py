"""The built-in default scene: a deterministic point cloud and mesh, and one camera of every
model looking at it. Used by ``python -m camkernels`` (which renders it through every model on
the Warp kernels and checks the buffers against the reference), the benchmarks and the tests.

``default_points(n)`` / ``default_points_2d(n)`` (line camera), ``default_mesh()`` /
``default_polygon_2d()`` (line camera) and ``default_cameras(width, height)``, a dict keyed by
camera class name (with a lens camera of every lens model, ``lens_cameras``). The scene fits the unit cube around the origin; the ``Orthographic`` camera is the
theory's unscaled one (one world unit = one pixel), so it sees the scene a few pixels wide.
"""

from __future__ import annotations

import numpy as np

from . import geometry
from .cameras import (AffineCamera, Camera, DivisionCamera, EUCMCamera, Equirectangular,
                      FisheyeCamera, FOVCamera, LineCamera, LinearPushbroom, OpenCVCamera,
                      Orthographic, ParaPerspective, Pinhole, ProjectiveCamera,
                      ScaledOrthographic, WeakPerspective)


def default_points(n: int = 200_000, seed: int = 0) -> np.ndarray:
    """(n, 3) float32: a torus (R 0.7, r 0.25) around the z axis plus a noisy ground plane at
    y = 0.6, inside the unit cube around the origin (y is down, as in the camera frames)."""
    rng = np.random.default_rng(seed)
    m = n * 2 // 3
    a, b = rng.uniform(0, 2 * np.pi, m), rng.uniform(0, 2 * np.pi, m)
    torus = np.column_stack([(0.7 + 0.25 * np.cos(b)) * np.cos(a), 0.25 * np.sin(b),
                             (0.7 + 0.25 * np.cos(b)) * np.sin(a)])
    g = n - m
    ground = np.column_stack([rng.uniform(-1, 1, g), 0.6 + rng.normal(0, 0.005, g),
                              rng.uniform(-1, 1, g)])
    return np.vstack([torus, ground]).astype(np.float32)


def default_points_2d(n: int = 20_000, seed: int = 0) -> np.ndarray:
    """(n, 2) float32 points on a circle of radius 0.7 and a segment at y = 0.6 (line camera)."""
    rng = np.random.default_rng(seed)
    a = rng.uniform(0, 2 * np.pi, n // 2)
    circ = 0.7 * np.column_stack([np.cos(a), np.sin(a)])
    seg = np.column_stack([rng.uniform(-1, 1, n - n // 2), np.full(n - n // 2, 0.6)])
    return np.vstack([circ, seg]).astype(np.float32)


def default_mesh() -> tuple[np.ndarray, np.ndarray]:
    """A closed torus mesh (vertices (V, 3) float64, faces (F, 3) int64) matching the cloud."""
    import trimesh

    m = trimesh.creation.torus(major_radius=0.7, minor_radius=0.25, major_sections=48,
                               minor_sections=24)
    # trimesh's torus lies in the xy plane; turn it into the xz plane like the cloud
    V = np.asarray(m.vertices)[:, [0, 2, 1]] * np.array([1.0, 1.0, -1.0])
    return V, np.asarray(m.faces, dtype=np.int64)


def default_polygon_2d(n: int = 64) -> tuple[np.ndarray, np.ndarray]:
    """A closed counter-clockwise polygon of radius 0.7 (vertices (n, 2), segments (n, 2))."""
    a = np.linspace(0, 2 * np.pi, n, endpoint=False)
    V = 0.7 * np.column_stack([np.cos(a), np.sin(a)])
    F = np.column_stack([np.arange(n), (np.arange(n) + 1) % n])
    return V, F


def default_cameras(width: int = 640, height: int = 480) -> dict[str, Camera]:
    """One camera of every model, all framing the default scene, keyed by model name."""
    eye = np.array([0.4, -1.6, -3.2])
    R, t = geometry.look_at(eye, np.zeros(3), up=(0.0, -1.0, 0.0))
    dist = float(np.linalg.norm(eye))
    f = min(width, height * 4 / 3) * dist / 2.6
    pin = Pinhole.from_intrinsics(fx=f, fy=f * 1.001, cx=width / 2, cy=height / 2, R=R, t=t)
    skewed = Pinhole.from_intrinsics(fx=f, fy=f, cx=width / 2, cy=height / 2, skew=0.02 * f,
                                     R=R, t=t)
    k = f / dist
    pp = (width / 2, height / 2)
    affine = AffineCamera.from_pinhole(skewed, dist)
    H = np.array([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [2e-5, 1e-5, 1.0]])
    at_inf = ProjectiveCamera(H @ affine.matrix())
    vx = 2.4 / width
    C0 = R.T @ np.array([-vx * width / 2, 0.0, -dist])
    push = LinearPushbroom.from_motion(C0, R.T @ np.array([vx, 0.0, 0.0]), R, f=k * dist,
                                       cv=height / 2)
    return {
        "Pinhole": pin,
        "ProjectiveCamera": ProjectiveCamera(-2.0 * pin.matrix()),
        "ProjectiveCamera(at infinity)": at_inf,
        "Orthographic": Orthographic(R, t, principal_point=pp),
        "ScaledOrthographic": ScaledOrthographic(R, t, k, principal_point=pp),
        "WeakPerspective": WeakPerspective.from_pinhole(pin, dist),
        "AffineCamera": affine,
        "ParaPerspective": ParaPerspective.from_pinhole(skewed, dist),
        "LinearPushbroom": push,
        "LineCamera": LineCamera.from_params(width * dist / 2.6, width / 2, theta=0.3,
                                             c=-dist * np.array([np.sin(0.3), np.cos(0.3)])),
        **lens_cameras(width, height, R, t, f),
    }


def lens_cameras(width: int, height: int, R, t, f: float) -> dict[str, Camera]:
    """One camera of every lens model at pose (R, t) with focal length f (pixels): mild
    distortions that keep the default scene in view; the panorama sees it from the same place."""
    c = dict(fx=f, fy=f, cx=width / 2, cy=height / 2, R=R, t=t)
    return {
        "OpenCVCamera": OpenCVCamera(**c, k1=-0.12, k2=0.02, p1=1e-3, p2=-5e-4, k3=-1e-3),
        "FisheyeCamera": FisheyeCamera(**c, k1=0.02, k2=-4e-3, k3=5e-4, k4=-2e-5),
        "FOVCamera": FOVCamera(**c, omega=0.7),
        "DivisionCamera": DivisionCamera(**c, k=-0.08),
        "EUCMCamera": EUCMCamera(**c, alpha=0.55, beta=1.05),
        "Equirectangular": Equirectangular(width, height, R=R, t=t),
    }
