"""Fitzgibbon's one-parameter division model, COLMAP's DIVISION and SIMPLE_DIVISION."""

from __future__ import annotations

from typing import Any

import numpy as np

from .. import _checks
from .lens import N_COEFFS, LensCamera


class DivisionCamera(LensCamera):
    """Perspective camera with the division model: the undistorted (a, b) = (x, y) / z are the
    distorted ones divided by ``1 + k rd^2``, so that in closed form

        (ad, bd) = 2 (a, b) / (1 + sqrt(1 - 4 k r^2)),   r^2 = a^2 + b^2,

    then ``u = fx ad + cx``, ``v = fy bd + cy``. Valid domain: ``4 k r^2 <= 1`` (k > 0: the map
    ends there); for k < 0 every point in front is imaged.

    Args:
        fx, fy, cx, cy: pixels; k: the division coefficient; R, t / C: the pose;
        depth: "z" (default) or "range".
    """

    kind = "division"
    coeff_names = ("k",)

    def __init__(self, fx: Any, fy: Any, cx: Any, cy: Any, k: Any = 0.0, *, skew: Any = 0.0, R: Any = None,
                 t: Any = None, C: Any = None, depth: str = "z") -> None:
        self.k = _checks.real_scalar(k, "k")
        c = np.zeros(N_COEFFS)
        c[0] = self.k
        self._set(fx, fy, cx, cy, c, R, t, C, skew, depth)

    def _rho_max(self) -> float:
        return float(0.5 / np.sqrt(self.k)) if self.k > 0 else float("inf")

    @property
    def params(self) -> dict[str, float]:
        return {"k": self.k}

    def distorted(self, a, b):
        with np.errstate(all="ignore"):
            r2 = a * a + b * b
            f = 2.0 / (1.0 + np.sqrt(1.0 - (4.0 * self.k) * r2))
        return a * f, b * f

    def undistorted(self, ad, bd):
        with np.errstate(all="ignore"):
            rd2 = ad * ad + bd * bd
            kr = self.k * rd2
            den = 1.0 + kr
            ok = (den > 0.0) & (kr <= 1.0)
        return np.where(ok, ad / den, np.nan), np.where(ok, bd / den, np.nan)

    @classmethod
    def example_lens(cls, rng: np.random.Generator, scale: float) -> dict[str, float]:
        return {"k": rng.uniform(-0.3, 0.1)}
