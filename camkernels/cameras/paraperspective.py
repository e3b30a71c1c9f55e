"""The para-perspective camera: the first-order approximation of a pinhole camera about Z̄."""

from __future__ import annotations

from typing import Any

import numpy as np

from .. import _checks
from .base import Camera, random_view
from .pinhole import Pinhole


class ParaPerspective(Camera):
    """First-order Taylor expansion of the pinhole projection along z about the mean depth Z̄
    (the seed text's definition; the weak perspective camera is the zero-order term):

        u = (fx x + s y) (2 Z̄ - z) / Z̄² + cx,     v = fy y (2 Z̄ - z) / Z̄² + cy,

    with ``(x, y, z) = R X + t``. The error against the pinhole is second order in
    ``(z - Z̄) / Z̄``. Depth is ``z``. The map is not affine (world lines image to parabolas) and has
    no matrix form; it folds at ``z = 2 Z̄``, so a point is imaged iff ``0 < z < 2 Z̄``. Pixels
    back-project to curves ``(x, y) = (a, b) Z̄² / (2 Z̄ - z)``, not rays.

    Args:
        K, R, t / C: as for :class:`Pinhole`.
        zbar: the expansion depth Z̄ > 0.
    """

    kind = "paraperspective"

    @property
    def depth_domain(self) -> tuple[float, float]:  # type: ignore[override]
        return (0.0, 2.0 * self.zbar)

    def __init__(self, K: Any, R: Any = None, t: Any = None, *, zbar: float, C: Any = None) -> None:
        p = Pinhole(K, R, t, C=C)
        self.K, self.R, self.t = p.K, p.R, p.t
        self.zbar = _checks.real_scalar(zbar, "zbar", positive=True)
        self._freeze()

    @classmethod
    def from_pinhole(cls, camera: Pinhole, zbar: float) -> "ParaPerspective":
        """The first-order approximation of ``camera`` about depth ``zbar``."""
        if not isinstance(camera, Pinhole):
            raise TypeError(f"camera must be a Pinhole, got {type(camera).__name__}")
        return cls(camera.K, camera.R, camera.t, zbar=zbar)

    @classmethod
    def examples(cls, rng: np.random.Generator, width: int, height: int) -> list["ParaPerspective"]:
        v = random_view(rng, width, height)
        pin = Pinhole.from_intrinsics(fx=v["fx"], fy=v["fy"], cx=v["cx"], cy=v["cy"], skew=v["skew"],
                                      R=v["R"], t=v["t"])
        return [cls.from_pinhole(pin, v["dist"] * rng.uniform(0.8, 1.25))]

    @property
    def pinhole(self) -> Pinhole:
        """The pinhole camera being approximated."""
        return Pinhole(self.K, self.R, self.t)

    def _fields(self) -> dict[str, Any]:
        return {"K": self.K, "R": self.R, "t": self.t, "zbar": self.zbar}

    def linear_stage(self) -> np.ndarray:
        """``[R | t]``: camera coordinates (x, y, z)."""
        return np.column_stack([self.R, self.t])

    def img_from_cam(self, cam: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        x, y, z = cam[:, 0], cam[:, 1], cam[:, 2]
        K, zb = self.K, self.zbar
        g = (2.0 * zb - z) / (zb * zb)
        u = (K[0, 0] * x + K[0, 1] * y) * g + K[0, 2]
        v = (K[1, 1] * y) * g + K[1, 2]
        uv = np.column_stack([u, v])
        uv[~((z > 0) & (z < 2.0 * zb))] = np.nan
        return uv, z.copy()

    def cam_from_img(self, uv: Any, depth: Any) -> np.ndarray:
        """Camera coordinates of the point at ``uv`` (N, 2) with depth z in (0, 2 Z̄): (N, 3)."""
        uv = self._image_coords(uv)
        z = _checks.depth_values(depth, len(uv))
        K, zb = self.K, self.zbar
        with np.errstate(all="ignore"):
            g = (2.0 * zb - z) / (zb * zb)
            y = (uv[:, 1] - K[1, 2]) / (K[1, 1] * g)
            x = ((uv[:, 0] - K[0, 2]) / g - K[0, 1] * y) / K[0, 0]
        return np.column_stack([x, y, z])

    def back_project(self, uv: Any, depth: Any) -> np.ndarray:
        return (self.cam_from_img(uv, depth) - self.t) @ self.R

    def _repr_fields(self) -> str:
        return f"fx={self.K[0, 0]:g}, fy={self.K[1, 1]:g}, zbar={self.zbar:g}"

