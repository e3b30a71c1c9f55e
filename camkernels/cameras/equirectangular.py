"""The equirectangular (360 x 180 degree spherical) camera."""

from __future__ import annotations

from typing import Any

import numpy as np

from .. import _checks
from .base import random_view
from .lens import N_COEFFS, LensCamera


class Equirectangular(LensCamera):
    """Spherical panorama: longitude ``lon = atan2(x, z)`` (0 straight ahead, +x at +90 degrees)
    and latitude ``lat = atan2(y, sqrt(x^2 + z^2))`` (+y down, as the image rows), then

        u = fx lon + cx,  v = fy lat + cy,  fx = width / (2 pi), fy = height / pi, (cx, cy) the centre

    (COLMAP's EQUIRECTANGULAR and nerfstudio's: the seam behind the camera at u = 0 and width,
    up at v = 0). Depth is the range (distance from the centre); every point but the centre is
    imaged. Pixels beyond the image continue the sphere periodically (over the poles, around the
    seam), so every pixel has a ray.

    Args:
        width, height: the image size in pixels (usually width = 2 height).
        R, t / C: the pose (world to camera), as for ``Pinhole``.
    """

    kind = "equirectangular"
    projection = "equirectangular"

    def __init__(self, width: Any, height: Any, *, R: Any = None, t: Any = None, C: Any = None,
                 depth: str = "range") -> None:
        w = _checks.real_scalar(width, "width", positive=True)
        h = _checks.real_scalar(height, "height", positive=True)
        if depth != "range":
            raise ValueError(f"depth: an equirectangular camera reports range only, got {depth!r}")
        self.width, self.height = w, h
        self._set(w / (2.0 * np.pi), h / np.pi, 0.5 * w, 0.5 * h, np.zeros(N_COEFFS), R, t, C, 0.0, depth)

    @property
    def params(self) -> dict[str, float]:
        return {"width": self.width, "height": self.height}

    def _fields(self) -> dict[str, Any]:
        return {"width": self.width, "height": self.height, "R": self.R, "t": self.t}

    def _rebuild(self, **kw) -> "Equirectangular":
        args = dict(width=self.width, height=self.height, R=self.R, t=self.t, depth=self.depth)
        args.update(kw)
        if args.get("C") is not None:
            args["t"] = None
        return type(self)(**args)

    def normalised(self, x, y, z):
        from .ieee import atan2

        with np.errstate(all="ignore"):
            h = np.sqrt(x * x + z * z)
            ok = (h + np.abs(y)) > 0.0
            return atan2(x, z), atan2(y, h), ok

    def distorted(self, a, b):
        return a, b

    def undistorted(self, ad, bd):
        return ad, bd

    def direction(self, a, b):
        from .ieee import cos, sin

        with np.errstate(all="ignore"):
            cb = cos(b)
            return cb * sin(a), sin(b), cb * cos(a)

    @classmethod
    def examples(cls, rng: np.random.Generator, width: int, height: int) -> list["Equirectangular"]:
        v = random_view(rng, width, height)
        return [cls(width, height, R=v["R"], t=v["t"] * rng.uniform(0.15, 0.4))]
