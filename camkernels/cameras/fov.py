"""The FOV (field-of-view) lens model of Devernay and Faugeras, COLMAP's FOV."""

from __future__ import annotations

from typing import Any

import numpy as np

from .. import _checks
from .lens import N_COEFFS, LensCamera


class FOVCamera(LensCamera):
    """Perspective camera with the FOV distortion: with (a, b) = (x, y) / z and r = |(a, b)|,

        (ad, bd) = (a, b) atan(2 r tan(omega / 2)) / (omega r)

    then ``u = fx ad + cx``, ``v = fy bd + cy``. Its inverse is closed form,
    ``r = tan(rd omega) / (2 tan(omega / 2))``, for ``rd omega < pi / 2``: every point in front
    is imaged, inside that radius.

    Args:
        fx, fy, cx, cy: pixels; omega: the field-of-view parameter in radians, in (0, pi);
        R, t / C: the pose; depth: "z" (default) or "range".
    """

    kind = "fov"
    coeff_names = ("omega",)

    def __init__(self, fx: Any, fy: Any, cx: Any, cy: Any, omega: Any, *, skew: Any = 0.0, R: Any = None,
                 t: Any = None, C: Any = None, depth: str = "z") -> None:
        w = _checks.real_scalar(omega, "omega", positive=True)
        if not w < np.pi:
            raise ValueError(f"omega must lie in (0, pi), got {w}")
        self.omega = w
        #: 2 tan(omega / 2), computed once on the host (the twin reads it from its parameters).
        self.tan2 = float(2.0 * np.tan(0.5 * w))
        self._set(fx, fy, cx, cy, np.zeros(N_COEFFS), R, t, C, skew, depth)

    @property
    def params(self) -> dict[str, float]:
        return {"omega": self.omega}

    def distorted(self, a, b):
        from .ieee import atan

        with np.errstate(all="ignore"):
            r = np.sqrt(a * a + b * b)
            f = np.where(r > 0.0, atan(r * self.tan2) / (self.omega * r), self.tan2 / self.omega)
        return a * f, b * f

    def undistorted(self, ad, bd):
        from .ieee import tan

        with np.errstate(all="ignore"):
            rd = np.sqrt(ad * ad + bd * bd)
            t = rd * self.omega
            g = np.where(rd > 0.0, tan(t) / (self.tan2 * rd), self.omega / self.tan2)
            ok = t < 0.5 * np.pi
        return np.where(ok, ad * g, np.nan), np.where(ok, bd * g, np.nan)

    @classmethod
    def example_lens(cls, rng: np.random.Generator, scale: float) -> dict[str, float]:
        return {"omega": rng.uniform(0.3, 1.2)}
