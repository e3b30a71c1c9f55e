"""Camera sets for datasets: poses that look at a target from an orbit, from a Fibonacci sphere,
from random points of a box or from listed eyes, and ``posed`` (one camera's intrinsics at each
pose). A pose is ``(R, t)`` with ``X_cam = R X + t`` (``geometry.look_at``); ``up`` is the world's
up direction, the default scene's ``-y`` unless given.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from . import _checks, geometry
from .cameras.base import Camera

Pose = tuple[np.ndarray, np.ndarray]
UP = (0.0, -1.0, 0.0)


def _frame(up: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Unit up and two unit directions spanning the plane orthogonal to it."""
    u = _checks.float_matrix(up, "up", (3,))
    if not np.linalg.norm(u) > 0:
        raise ValueError("up must be a non-zero vector")
    u = u / np.linalg.norm(u)
    a = np.cross(u, [1.0, 0.0, 0.0] if abs(u[0]) < 0.9 else [0.0, 0.0, 1.0])
    a /= np.linalg.norm(a)
    return u, a, np.cross(u, a)


def _count(n: Any) -> int:
    return _checks.positive_int(n, "n")


def look_at_list(eyes: Any, targets: Any = (0.0, 0.0, 0.0), *, up: Any = UP) -> list[Pose]:
    """Poses at ``eyes`` (N, 3) looking at ``targets`` (one point or (N, 3))."""
    E = np.atleast_2d(np.asarray(eyes, np.float64))
    if E.ndim != 2 or E.shape[1] != 3 or len(E) == 0:
        raise ValueError(f"eyes must be (N, 3), got shape {np.shape(eyes)}")
    T = np.broadcast_to(np.asarray(targets, np.float64), E.shape)
    return [geometry.look_at(e, t, up=up) for e, t in zip(E, T)]


def orbit(n: Any, radius: Any, *, target: Any = (0.0, 0.0, 0.0), elevation: Any = 20.0,
          up: Any = UP) -> list[Pose]:
    """``n`` poses evenly spaced on a circle of ``radius`` around ``target``, ``elevation``
    degrees above the plane orthogonal to ``up``, looking at the target."""
    n, r = _count(n), _checks.real_scalar(radius, "radius", positive=True)
    el = np.radians(_checks.real_scalar(elevation, "elevation"))
    if not abs(el) < np.pi / 2:
        raise ValueError(f"elevation must lie strictly between -90 and 90 degrees, got {elevation}")
    u, a, b = _frame(up)
    phi = 2 * np.pi * np.arange(n) / n
    dirs = np.cos(el) * (np.cos(phi)[:, None] * a + np.sin(phi)[:, None] * b) + np.sin(el) * u
    c = _checks.float_matrix(target, "target", (3,))
    return look_at_list(c + r * dirs, c, up=up)


def sphere(n: Any, radius: Any, *, target: Any = (0.0, 0.0, 0.0), up: Any = UP) -> list[Pose]:
    """``n`` poses on a Fibonacci sphere of ``radius`` around ``target`` (near-uniform
    directions, none exactly along ``up``), looking at the target."""
    n, r = _count(n), _checks.real_scalar(radius, "radius", positive=True)
    u, a, b = _frame(up)
    k = np.arange(n) + 0.5
    h = 1.0 - 2.0 * k / n  # height along up, strictly inside (-1, 1)
    phi = np.pi * (1.0 + np.sqrt(5.0)) * k
    s = np.sqrt(1.0 - h * h)
    dirs = s[:, None] * (np.cos(phi)[:, None] * a + np.sin(phi)[:, None] * b) + h[:, None] * u
    c = _checks.float_matrix(target, "target", (3,))
    return look_at_list(c + r * dirs, c, up=up)


def random_views(n: Any, lo: Any, hi: Any, *, target: Any = (0.0, 0.0, 0.0), up: Any = UP,
                 seed: Any = 0) -> list[Pose]:
    """``n`` poses at uniform random eyes in the box [lo, hi] (eyes too close to the target or
    along ``up`` through it are drawn again), looking at the target; reproducible by ``seed``."""
    n = _count(n)
    lo = _checks.float_matrix(lo, "lo", (3,))
    hi = _checks.float_matrix(hi, "hi", (3,))
    if not np.all(hi > lo):
        raise ValueError(f"hi must exceed lo in every coordinate, got lo={lo.tolist()}, hi={hi.tolist()}")
    c = _checks.float_matrix(target, "target", (3,))
    u, _, _ = _frame(up)
    rng = np.random.default_rng(seed)
    eyes: list[np.ndarray] = []
    size = float(np.linalg.norm(hi - lo))
    for _ in range(1000 * n):
        e = rng.uniform(lo, hi)
        d = e - c
        if np.linalg.norm(d) > 1e-6 * size and np.linalg.norm(d - (d @ u) * u) > 1e-6 * size:
            eyes.append(e)
            if len(eyes) == n:
                return look_at_list(np.array(eyes), c, up=up)
    raise ValueError("no eyes away from the target could be drawn in the box [lo, hi]")


def posed(camera: Camera, poses: Any) -> list[Camera]:
    """``camera``'s intrinsics at each pose ``(R, t)``: cameras of its class (those built from a
    pose: ``Pinhole`` and the lens cameras)."""
    d = camera.to_dict()
    if "R" not in d or "t" not in d:
        raise ValueError(f"camera: a {type(camera).__name__} is not built from a pose (R, t); posed needs one")
    out = []
    for i, pose in enumerate(poses):
        try:
            R, t = pose
        except (TypeError, ValueError):
            raise ValueError(f"poses[{i}] must be a pair (R, t)") from None
        out.append(Camera.from_dict({**d, "R": np.asarray(R, np.float64).tolist(),
                                     "t": np.asarray(t, np.float64).tolist()}))
    return out
