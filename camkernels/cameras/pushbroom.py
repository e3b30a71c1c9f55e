"""The linear pushbroom camera (Gupta & Hartley): a 1D perspective sensor moving on a line."""

from __future__ import annotations

from typing import Any

import numpy as np

from .. import _checks
from .base import Camera, builder_keeping_P, random_view


class LinearPushbroom(Camera):
    """Linear pushbroom camera, 11 dof: with ``(x, y, w) = P X``,

        u = x = P^1 . X,      v = y / w = (P^2 . X) / (P^3 . X).

    The column u is the time at which the sensor's view plane ``P^1 . X = u`` sweeps over the
    point; inside that plane rows 2-3 form a 1D perspective camera with centre ``C(u)`` (the
    solution of ``P X = (u, 0, 0)``). World lines image to hyperbolas
    ``a u v + b u + c v + d = 0``. Pixel preimages are straight lines (rays from ``C(u)``).

    Depth is the distance along the sensor's optical axis within the view plane:
    ``depth = w / ||m3_perp||`` with ``m3_perp`` the part of ``m^3`` orthogonal to ``m^1``;
    imaged iff depth > 0. P's rows 2-3 are defined up to a common positive scale (their sign
    says which side is the front); row 1 is fixed (it is the column coordinate).

    Args:
        P: (3, 4) matrix with invertible left 3x3 block (the sensor centre is finite).
    """

    kind = "pushbroom"

    def __init__(self, P: Any) -> None:
        P = _checks.float_matrix(P, "P", (3, 4)).copy()
        M = P[:, :3]
        n = np.linalg.norm(M, axis=1)
        if n[0] == 0:
            raise ValueError("P's first row must not vanish on X (it is the column time coordinate)")
        if not abs(np.linalg.det(M)) > 1e-12 * np.prod(np.maximum(n, 1e-300)):
            raise ValueError("P's left 3x3 block must be invertible for a linear pushbroom camera "
                             f"(det {np.linalg.det(M):.3g})")
        m1 = M[0] / n[0]
        perp = M[2] - (M[2] @ m1) * m1
        P[1:] /= np.linalg.norm(perp)
        P.setflags(write=False)
        self.P = P
        self._freeze()

    @classmethod
    def from_motion(cls, C0: Any, V: Any, R: Any = None, *, f: float, cv: float = 0.0) -> "LinearPushbroom":
        """Build from the sensor's motion and optics.

        The sensor centre moves as ``C(u) = C0 + u V`` (V: world units per column), with constant
        orientation R (world to sensor frame: x across the track, y along the sensor line,
        z forward); the view plane at time u is the sensor's x = 0 plane, and within it
        ``v = f y / z + cv``.

        Args:
            C0: (3,) centre at column 0. V: (3,) velocity per column, with ``r1 . V != 0``.
            R: (3, 3) rotation (default identity). f: focal length > 0, pixels. cv: principal row.
        """
        C0 = _checks.float_matrix(C0, "C0", (3,))
        V = _checks.float_matrix(V, "V", (3,))
        R = _checks.rotation(np.eye(3) if R is None else R, "R")
        f = _checks.real_scalar(f, "f", positive=True)
        cv = _checks.real_scalar(cv, "cv")
        r1, r2, r3 = R
        s = r1 @ V
        if not abs(s) > 1e-12 * max(np.linalg.norm(V), 1e-300):
            raise ValueError("V must cross the view plane (r1 . V != 0)")
        P = np.zeros((3, 4))
        P[0, :3] = r1 / s
        a2 = r2 - (r2 @ V) / s * r1
        a3 = r3 - (r3 @ V) / s * r1
        P[0, 3] = -P[0, :3] @ C0
        P[2, :3], P[2, 3] = a3, -a3 @ C0
        P[1, :3] = f * a2 + cv * a3
        P[1, 3] = -P[1, :3] @ C0
        return cls(P)

    @classmethod
    def examples(cls, rng: np.random.Generator, width: int, height: int) -> list["LinearPushbroom"]:
        """A sensor sweeping the unit ball in about the image's width of columns."""
        v = random_view(rng, width, height)
        vx = rng.uniform(0.5, 2.0) * 2.0 / width * rng.choice([-1.0, 1.0])
        vy, vz = rng.uniform(-0.5, 0.5, 2) / width
        u0 = rng.uniform(0.0, width)
        C0 = v["R"].T @ np.array([-vx * u0, -vy * u0, -v["dist"]])
        return [cls.from_motion(C0, v["R"].T @ np.array([vx, vy, vz]), v["R"], f=v["fy"], cv=v["cy"])]

    def matrix(self) -> np.ndarray:
        """The 3x4 pushbroom matrix, rows 2-3 normalised so that ``w`` is the depth."""
        return self.P.copy()

    def _fields(self) -> dict[str, Any]:
        return {"P": self.P}

    _builder = classmethod(builder_keeping_P)

    def sensor_center(self, u: Any) -> np.ndarray:
        """Sensor centre ``C(u)`` at columns u (N,): (N, 3), ``P C(u) = (u, 0, 0)``."""
        u = np.atleast_1d(_checks.numeric_array(u, "u", "a real number or an array of shape (N,)")
                          .astype(np.float64))
        if u.ndim != 1:
            raise ValueError(f"u must be a scalar or have shape (N,), got shape {np.shape(u)}")
        if not np.all(np.isfinite(u)):
            raise ValueError("u must be finite")
        b = np.column_stack([u - self.P[0, 3], -np.full_like(u, self.P[1, 3]),
                             -np.full_like(u, self.P[2, 3])])
        return np.linalg.solve(self.P[:, :3], b.T).T

    def ray_stage(self) -> tuple[np.ndarray, np.ndarray]:
        """``X(s) = M^-1 ((u, v s, s) - p4)``: origin ``M^-1 (u e1 - p4)`` (the sensor centre
        C(u)), direction ``M^-1 (0, v, 1)``."""
        Minv = np.linalg.inv(self.P[:, :3])
        Ao = np.column_stack([Minv[:, 0], np.zeros(3), -(Minv @ self.P[:, 3])])
        Ad = np.column_stack([np.zeros(3), Minv[:, 1], Minv[:, 2]])
        return Ao, Ad

    def linear_stage(self) -> np.ndarray:
        """The normalised P: camera coordinates (u, y, w) with w the depth."""
        return self.P.copy()

    def img_from_cam(self, cam: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        u, y, w = cam[:, 0], cam[:, 1], cam[:, 2]
        with np.errstate(all="ignore"):
            uv = np.column_stack([u, y / w])
        uv[~(w > 0)] = np.nan
        return uv, w.copy()

    def back_project(self, uv: Any, depth: Any) -> np.ndarray:
        uv = self._image_coords(uv)
        w = _checks.depth_values(depth, len(uv))
        b = np.column_stack([uv[:, 0], uv[:, 1] * w, w]) - self.P[:, 3]
        return np.linalg.solve(self.P[:, :3], b.T).T

    def _repr_fields(self) -> str:
        return f"P={self.P.tolist()}"
