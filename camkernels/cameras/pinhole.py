"""The pinhole camera ``K [R | t]``."""

from __future__ import annotations

from typing import Any

import numpy as np

from .. import _checks, geometry
from .base import Camera, random_view


def _intrinsics(K: Any) -> np.ndarray:
    K = _checks.float_matrix(K, "K", (3, 3))
    if K[1, 0] != 0 or K[2, 0] != 0 or K[2, 1] != 0:
        raise ValueError(f"K must be upper triangular, got {K.tolist()}")
    if not (K[0, 0] > 0 and K[1, 1] > 0 and K[2, 2] > 0):
        raise ValueError(f"K must have a positive diagonal (fx, fy > 0), got {np.diag(K).tolist()}")
    K = K / K[2, 2]
    K.setflags(write=False)
    return K


class Pinhole(Camera):
    """Pinhole (central projection) camera ``P = K R [I | -C] = K [R | t]``, ``t = -R C``.

        K = [[fx, s, cx],
             [0, fy, cy],
             [0,  0,  1]]

    World to camera: ``X_cam = R X + t`` (x right, y down, z forward); image:
    ``u = fx x/z + s y/z + cx``, ``v = fy y/z + cy``; depth = ``z`` (the camera z coordinate),
    imaged iff ``z > 0``. Pixel centres sit at half-integers (see ``conventions``): use
    ``conventions.K_from_opencv`` for OpenCV/COLMAP intrinsics.

    Args:
        K: (3, 3) upper-triangular intrinsics with positive diagonal (normalised to K[2,2] = 1).
        R: (3, 3) rotation, world to camera (default identity).
        t: (3,) translation (default zeros); give either ``t`` or ``C``.
        C: (3,) camera centre in world coordinates.
    """

    kind = "pinhole"

    def __init__(self, K: Any, R: Any = None, t: Any = None, *, C: Any = None) -> None:
        self.K = _intrinsics(K)
        self.R = _checks.rotation(np.eye(3) if R is None else R, "R")
        if t is not None and C is not None:
            raise ValueError("give either t or C, not both")
        if C is not None:
            C = _checks.float_matrix(C, "C", (3,))
            t = -self.R @ C
        self.t = _checks.float_matrix(np.zeros(3) if t is None else t, "t", (3,))
        self._freeze()

    @classmethod
    def from_intrinsics(cls, *, f: float | None = None, fx: float | None = None,
                        fy: float | None = None, cx: float = 0.0, cy: float = 0.0,
                        skew: float = 0.0, R: Any = None, t: Any = None,
                        C: Any = None) -> "Pinhole":
        """Build from focal length(s) in pixels (``f`` for square pixels, or ``fx`` and ``fy``),
        principal point ``(cx, cy)`` in pixels, skew ``s``, and a pose (R, t) or (R, C)."""
        if f is not None and (fx is not None or fy is not None):
            raise ValueError("give either f or fx/fy, not both")
        if f is not None:
            fx = fy = _checks.real_scalar(f, "f", positive=True)
        if fx is None or fy is None:
            raise ValueError("give the focal length: f, or both fx and fy")
        fx = _checks.real_scalar(fx, "fx", positive=True)
        fy = _checks.real_scalar(fy, "fy", positive=True)
        K = np.array([[fx, _checks.real_scalar(skew, "skew"), _checks.real_scalar(cx, "cx")],
                      [0.0, fy, _checks.real_scalar(cy, "cy")],
                      [0.0, 0.0, 1.0]])
        return cls(K, R, t, C=C)

    @classmethod
    def from_matrix(cls, P: Any) -> "Pinhole":
        """Build from a finite 3x4 camera matrix by RQ decomposition (``geometry.decompose``)."""
        K, R, t = geometry.decompose(P)
        return cls(K, R, t)

    @classmethod
    def examples(cls, rng: np.random.Generator, width: int, height: int) -> list["Pinhole"]:
        v = random_view(rng, width, height)
        return [cls.from_intrinsics(fx=v["fx"], fy=v["fy"], cx=v["cx"], cy=v["cy"], skew=v["skew"],
                                    R=v["R"], t=v["t"])]

    # parameters ----------------------------------------------------------------------
    @property
    def fx(self) -> float:
        return float(self.K[0, 0])

    @property
    def fy(self) -> float:
        return float(self.K[1, 1])

    @property
    def skew(self) -> float:
        return float(self.K[0, 1])

    @property
    def cx(self) -> float:
        return float(self.K[0, 2])

    @property
    def cy(self) -> float:
        return float(self.K[1, 2])

    @property
    def center(self) -> np.ndarray:
        """Camera centre ``C = -R^T t`` in world coordinates, (3,)."""
        return -self.R.T @ self.t

    def matrix(self) -> np.ndarray:
        """The 3x4 camera matrix ``K [R | t]``."""
        return self.K @ np.column_stack([self.R, self.t])

    # stages --------------------------------------------------------------------------
    def linear_stage(self) -> np.ndarray:
        """``[R | t]``: camera coordinates (x, y, z)."""
        return np.column_stack([self.R, self.t])

    def img_from_cam(self, cam: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        x, y, z = cam[:, 0], cam[:, 1], cam[:, 2]
        with np.errstate(all="ignore"):
            iz = 1.0 / z
            xn, yn = x * iz, y * iz
            u = self.fx * xn + self.skew * yn + self.cx
            v = self.fy * yn + self.cy
        uv = np.column_stack([u, v])
        uv[~(z > 0)] = np.nan
        return uv, z.copy()

    def cam_from_img(self, uv: Any, depth: Any) -> np.ndarray:
        """Camera coordinates of the point seen at ``uv`` (N, 2) with depth z: (N, 3)."""
        uv = self._image_coords(uv)
        z = _checks.depth_values(depth, len(uv))
        yn = (uv[:, 1] - self.cy) / self.fy
        xn = (uv[:, 0] - self.cx - self.skew * yn) / self.fx
        return np.column_stack([xn * z, yn * z, z])

    def back_project(self, uv: Any, depth: Any) -> np.ndarray:
        cam = self.cam_from_img(uv, depth)
        return (cam - self.t) @ self.R

    def raster_stage(self) -> tuple[np.ndarray, bool, np.ndarray]:
        """``[K [R | t]; r3 t3]``, central, anchored at C."""
        Rt = np.column_stack([self.R, self.t])
        return np.vstack([self.K @ Rt, Rt[2]]), True, self.center

    def ray_stage(self) -> tuple[np.ndarray, np.ndarray]:
        """Origin: the centre C; direction: ``R^T K^-1 (u, v, 1)`` (camera z = 1)."""
        Ao = np.zeros((3, 3))
        Ao[:, 2] = self.center
        Kinv = np.linalg.inv(self.K)
        Kinv[2] = (0.0, 0.0, 1.0)
        return Ao, self.R.T @ Kinv

    def _repr_fields(self) -> str:
        return f"fx={self.fx:g}, fy={self.fy:g}, cx={self.cx:g}, cy={self.cy:g}, skew={self.skew:g}"
