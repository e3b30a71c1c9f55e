"""The enhanced unified camera model (Khomutenko et al.), COLMAP's EUCM."""

from __future__ import annotations

from typing import Any

import numpy as np

from .. import _checks
from .lens import N_COEFFS, LensCamera


class EUCMCamera(LensCamera):
    """Enhanced unified camera: with ``d = sqrt(beta (x^2 + y^2) + z^2)`` and
    ``den = alpha d + (1 - alpha) z``,

        u = fx x / den + cx,   v = fy y / den + cy,

    imaged for z > 0 (as COLMAP) and den > 0. Its inverse is closed form: for (a, b) = ((u - cx)
    / fx, (v - cy) / fy) and r^2 = a^2 + b^2, the ray is (a, b, (1 - beta alpha^2 r^2) /
    (alpha sqrt(1 - (2 alpha - 1) beta r^2) + 1 - alpha)), where the root is real.

    Args:
        fx, fy, cx, cy: pixels; alpha in [0, 1], beta > 0; R, t / C: the pose;
        depth: "z" (default) or "range".
    """

    kind = "eucm"
    coeff_names = ("alpha", "beta")

    def __init__(self, fx: Any, fy: Any, cx: Any, cy: Any, alpha: Any, beta: Any, *, skew: Any = 0.0,
                 R: Any = None, t: Any = None, C: Any = None, depth: str = "z") -> None:
        self.alpha = _checks.real_scalar(alpha, "alpha")
        self.beta = _checks.real_scalar(beta, "beta", positive=True)
        if not 0.0 <= self.alpha <= 1.0:
            raise ValueError(f"alpha must lie in [0, 1], got {self.alpha}")
        self._set(fx, fy, cx, cy, np.zeros(N_COEFFS), R, t, C, skew, depth)

    @property
    def params(self) -> dict[str, float]:
        return {"alpha": self.alpha, "beta": self.beta}

    def normalised(self, x, y, z):
        with np.errstate(all="ignore"):
            d = np.sqrt(self.beta * (x * x + y * y) + z * z)
            den = self.alpha * d + (1.0 - self.alpha) * z
            ok = (z > 0.0) & (den > 0.0)
            return x / den, y / den, ok

    def distorted(self, a, b):
        return a, b

    def undistorted(self, ad, bd):
        return ad, bd

    def direction(self, a, b):
        al, be = self.alpha, self.beta
        with np.errstate(all="ignore"):
            r2 = a * a + b * b
            disc = 1.0 - ((2.0 * al - 1.0) * be) * r2
            mz = (1.0 - (be * (al * al)) * r2) / (al * np.sqrt(disc) + (1.0 - al))
            ok = (disc >= 0.0) & (mz > 0.0)
            if self.depth == "z":
                dx, dy, dz = a / mz, b / mz, np.ones_like(a)
            else:
                n = np.sqrt((a * a + b * b) + mz * mz)
                dx, dy, dz = a / n, b / n, mz / n
        return np.where(ok, dx, np.nan), np.where(ok, dy, np.nan), np.where(ok, dz, np.nan)

    @classmethod
    def example_lens(cls, rng: np.random.Generator, scale: float) -> dict[str, float]:
        return {"alpha": rng.uniform(0.2, 0.8), "beta": rng.uniform(0.7, 1.3)}
