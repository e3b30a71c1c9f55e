"""The 1D line camera: 2D world points to a 1D image."""

from __future__ import annotations

from typing import Any

import numpy as np

from .. import _checks
from .base import Camera, builder_keeping_P


class LineCamera(Camera):
    """Line camera ``P = K2 R2 [I | -c]`` (2x3, 5 dof) mapping 2D points to a 1D image:

        (x, w) = P (X, Y, 1),    u = x / w,    K2 = [[alpha, x0], [0, 1]].

    Depth is ``w / ||m^2||``, the distance from the centre c along the optical axis (the second
    row of R2); imaged iff depth > 0. The sign of P matters: for a 1D camera P and -P give the
    same image coordinate but opposite viewing directions (both ``R2`` and ``-R2`` are
    rotations), so P is taken as oriented, its front where ``P^2 . (X, Y, 1) > 0``.

    Args:
        P: (2, 3) matrix with invertible left 2x2 block; normalised by ``1 / ||m^2||``.
    """

    kind = "line"
    world_dim = 2
    image_dim = 1

    def __init__(self, P: Any) -> None:
        P = _checks.float_matrix(P, "P", (2, 3)).copy()
        M = P[:, :2]
        n = np.linalg.norm(M, axis=1)
        if not abs(np.linalg.det(M)) > 1e-12 * np.prod(np.maximum(n, 1e-300)):
            raise ValueError(f"P's left 2x2 block must be invertible (rank-2 line camera), "
                             f"det {np.linalg.det(M):.3g}")
        P /= n[1]
        P.setflags(write=False)
        self.P = P
        self._freeze()

    @classmethod
    def from_params(cls, alpha: float, x0: float = 0.0, *, theta: float = 0.0,
                    c: Any = (0.0, 0.0)) -> "LineCamera":
        """Build ``K2 R2 [I | -c]`` from focal length ``alpha`` > 0 (pixels), principal point x0,
        the rotation angle ``theta`` (radians) of ``R2 = [[cos, -sin], [sin, cos]]`` (world to
        camera; the optical axis is R2's second row) and the centre ``c`` (2,)."""
        a = _checks.real_scalar(alpha, "alpha", positive=True)
        x0 = _checks.real_scalar(x0, "x0")
        th = _checks.real_scalar(theta, "theta")
        c = _checks.float_matrix(c, "c", (2,))
        R2 = np.array([[np.cos(th), -np.sin(th)], [np.sin(th), np.cos(th)]])
        K2 = np.array([[a, x0], [0.0, 1.0]])
        return cls(K2 @ R2 @ np.column_stack([np.eye(2), -c]))

    @classmethod
    def examples(cls, rng: np.random.Generator, width: int, height: int) -> list["LineCamera"]:
        """A line camera that sees the unit disc around the origin in ``width`` pixels."""
        th = rng.uniform(-np.pi, np.pi)
        R2 = np.array([[np.cos(th), -np.sin(th)], [np.sin(th), np.cos(th)]])
        dist = rng.uniform(2.0, 12.0)
        c = -R2.T @ np.array([rng.uniform(-0.3, 0.3), dist])
        return [cls.from_params(rng.uniform(0.3, 1.5) * width * dist / 2.0, rng.uniform(0, width),
                                theta=th, c=c)]

    def matrix(self) -> np.ndarray:
        return self.P.copy()

    def _fields(self) -> dict[str, Any]:
        return {"P": self.P}

    _builder = classmethod(builder_keeping_P)

    @property
    def center(self) -> np.ndarray:
        """Camera centre c (2,), ``P (c, 1) = 0``."""
        return -np.linalg.solve(self.P[:, :2], self.P[:, 2])

    def decompose(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``P = K2 R2 [I | -c]`` with K2 = [[alpha, x0], [0, 1]] (alpha may be negative for a
        mirrored camera), R2 a rotation and c the centre. Returns K2, R2, c."""
        M = self.P[:, :2]
        r2 = M[1] / np.linalg.norm(M[1])
        r1 = np.array([r2[1], -r2[0]])  # R2 = [r1; r2] with det +1
        R2 = np.vstack([r1, r2])
        K2 = M @ R2.T
        K2[1, 0] = 0.0
        return K2, R2, self.center

    def ray_stage(self) -> tuple[np.ndarray, np.ndarray]:
        """Origin: the centre c; direction ``M^-1 (u, 1)`` (depth rate 1)."""
        Minv = np.linalg.inv(self.P[:, :2])
        return np.column_stack([np.zeros(2), self.center]), Minv.copy()

    def linear_stage(self) -> np.ndarray:
        """The normalised P: camera coordinates (x, w) with w the depth."""
        return self.P.copy()

    def img_from_cam(self, cam: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        x, w = cam[:, 0], cam[:, 1]
        with np.errstate(all="ignore"):
            u = x / w
        u[~(w > 0)] = np.nan
        return u, w.copy()

    def back_project(self, uv: Any, depth: Any) -> np.ndarray:
        u = self._image_coords(uv)
        w = _checks.depth_values(depth, len(u))
        b = np.column_stack([u * w, w]) - self.P[:, 2]
        return np.linalg.solve(self.P[:, :2], b.T).T

    def _repr_fields(self) -> str:
        return f"P={self.P.tolist()}"
