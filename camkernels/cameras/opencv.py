"""OpenCV's pinhole camera with its full ``distCoeffs`` (radial-tangential, rational, thin prism)."""

from __future__ import annotations

from typing import Any

import numpy as np

from .. import _checks
from .lens import D1, N1, N_COEFFS, P1, S1, LensCamera, radial_limit, radial_slope

_NAMES = ("k1", "k2", "p1", "p2", "k3", "k4", "k5", "k6", "s1", "s2", "s3", "s4")


class OpenCVCamera(LensCamera):
    """Perspective camera with OpenCV's distortion, coefficients in ``distCoeffs`` order
    (k1, k2, p1, p2, k3, k4, k5, k6, s1, s2, s3, s4): with (a, b) = (x, y) / z, r^2 = a^2 + b^2,

        ad = a (1 + k1 r^2 + k2 r^4 + k3 r^6) / (1 + k4 r^2 + k5 r^4 + k6 r^6)
             + 2 p1 a b + p2 (r^2 + 2 a^2) + s1 r^2 + s2 r^4
        bd = b (same)  + p1 (r^2 + 2 b^2) + 2 p2 a b + s3 r^2 + s4 r^4

    and ``u = fx ad + skew bd + cx``, ``v = fy bd + cy`` (pixel centres at half-integers: add 0.5
    to OpenCV's cx, cy; ``conventions.K_from_opencv``). COLMAP's SIMPLE_RADIAL, RADIAL, OPENCV and
    FULL_OPENCV are this model with some coefficients zero (``colmap.from_colmap``). Only points
    within the radius where the radial map increases (``rho_max``) are imaged.

    Args:
        fx, fy, cx, cy: focal lengths and principal point in pixels; skew in pixels.
        k1 .. s4: the distortion coefficients (default 0).
        R, t / C: the pose (world to camera), as for ``Pinhole``.
        depth: "z" (default) or "range".
    """

    kind = "opencv"
    coeff_names = _NAMES

    def __init__(self, fx: Any, fy: Any, cx: Any, cy: Any, k1: Any = 0.0, k2: Any = 0.0, p1: Any = 0.0,
                 p2: Any = 0.0, k3: Any = 0.0, k4: Any = 0.0, k5: Any = 0.0, k6: Any = 0.0, s1: Any = 0.0,
                 s2: Any = 0.0, s3: Any = 0.0, s4: Any = 0.0, *, skew: Any = 0.0, R: Any = None,
                 t: Any = None, C: Any = None, depth: str = "z") -> None:
        v = {n: _checks.real_scalar(x, n) for n, x in zip(_NAMES, (k1, k2, p1, p2, k3, k4, k5, k6, s1, s2, s3, s4))}
        c = np.zeros(N_COEFFS)
        c[N1:N1 + 3] = v["k1"], v["k2"], v["k3"]
        c[D1:D1 + 3] = v["k4"], v["k5"], v["k6"]
        c[P1:P1 + 2] = v["p1"], v["p2"]
        c[S1:S1 + 4] = v["s1"], v["s2"], v["s3"], v["s4"]
        self._set(fx, fy, cx, cy, c, R, t, C, skew, depth)

    @classmethod
    def from_opencv(cls, K: Any, dist: Any = (), *, R: Any = None, t: Any = None,
                    depth: str = "z") -> "OpenCVCamera":
        """From OpenCV's camera matrix and ``distCoeffs`` (0, 4, 5, 8 or 12 values), shifting the
        principal point by +0.5 to half-integer pixel centres."""
        K = _checks.float_matrix(K, "K", (3, 3))
        d = np.asarray(dist, np.float64).ravel()
        if d.size not in (0, 4, 5, 8, 12):
            raise ValueError(f"dist: OpenCV distCoeffs have 4, 5, 8 or 12 values here, got {d.size} "
                             "(the tilted-sensor terms tauX, tauY are not supported)")
        if K[1, 0] != 0 or K[2, 0] != 0 or K[2, 1] != 0 or K[2, 2] != 1:
            raise ValueError(f"K must be [[fx, s, cx], [0, fy, cy], [0, 0, 1]], got {K.tolist()}")
        return cls(K[0, 0], K[1, 1], K[0, 2] + 0.5, K[1, 2] + 0.5, *d, skew=K[0, 1], R=R, t=t, depth=depth)

    def _rho_max(self) -> float:
        c = self.coeffs
        if not np.any(c[N1:P1]):
            return float("inf")
        return radial_limit(lambda r: radial_slope(c, r), float("inf"))

    @property
    def params(self) -> dict[str, float]:
        c = self.coeffs
        vals = (c[N1], c[N1 + 1], c[P1], c[P1 + 1], c[N1 + 2], c[D1], c[D1 + 1], c[D1 + 2], *c[S1:S1 + 4])
        return {n: float(x) for n, x in zip(_NAMES, vals)}

    @classmethod
    def example_lens(cls, rng: np.random.Generator, scale: float) -> dict[str, float]:
        return {"k1": rng.uniform(-0.3, 0.3), "k2": rng.uniform(-0.1, 0.1), "p1": rng.uniform(-2e-3, 2e-3),
                "p2": rng.uniform(-2e-3, 2e-3), "k3": rng.uniform(-0.02, 0.02), "k4": rng.uniform(0, 0.1),
                "s1": rng.uniform(-1e-3, 1e-3), "s3": rng.uniform(-1e-3, 1e-3)}
