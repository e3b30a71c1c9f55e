"""The equidistant fisheye with a polynomial in the angle: Kannala-Brandt / OpenCV fisheye, and
COLMAP's fisheye models with tangential and thin-prism terms."""

from __future__ import annotations

from typing import Any

import numpy as np

from .. import _checks
from .lens import N1, N_COEFFS, P1, POST, S1, LensCamera, radial_limit, radial_slope

_NAMES = ("k1", "k2", "k3", "k4", "k5", "k6", "p1", "p2", "s1", "s2", "s3", "s4")


class FisheyeCamera(LensCamera):
    """Fisheye camera: theta is the angle of the point off the optical axis, (a, b) = theta (x, y)
    / r with r = sqrt(x^2 + y^2), and

        ad = a (1 + k1 theta^2 + k2 theta^4 + ... + k6 theta^12) + 2 p1 a b + p2 (theta^2 + 2 a^2)
             + s1 theta^2 + s2 theta^4
        bd = b (same) + p1 (theta^2 + 2 b^2) + 2 p2 a b + s3 theta^2 + s4 theta^4

    then ``u = fx ad + skew bd + cx``, ``v = fy bd + cy``. With k1..k4 only it is OpenCV's
    ``cv2.fisheye`` (Kannala-Brandt; ``skew = fx * alpha``); COLMAP's SIMPLE_FISHEYE, FISHEYE,
    SIMPLE_RADIAL_FISHEYE, RADIAL_FISHEYE, OPENCV_FISHEYE, THIN_PRISM_FISHEYE and
    RAD_TAN_THIN_PRISM_FISHEYE are this model (``colmap.from_colmap``). Fields of view beyond 180
    degrees are imaged with ``depth="range"``. With ``tangential_after_radial`` the p and s terms
    are of the radially distorted (ad, bd) and their radius (COLMAP's RAD_TAN_THIN_PRISM_FISHEYE,
    Meta Aria's Fisheye624: there p0 is our p2, p1 our p1); theta is limited to where the radial map increases
    (``rho_max``, at most pi).

    Args:
        fx, fy, cx, cy, skew: pixels; k1 .. s4: coefficients (default 0); R, t / C: the pose;
        depth: "z" (default; only points in front, theta < 90 degrees) or "range".
    """

    kind = "fisheye"
    projection = "fisheye"
    coeff_names = _NAMES

    def __init__(self, fx: Any, fy: Any, cx: Any, cy: Any, k1: Any = 0.0, k2: Any = 0.0, k3: Any = 0.0,
                 k4: Any = 0.0, k5: Any = 0.0, k6: Any = 0.0, p1: Any = 0.0, p2: Any = 0.0, s1: Any = 0.0,
                 s2: Any = 0.0, s3: Any = 0.0, s4: Any = 0.0, *, tangential_after_radial: bool = False,
                 skew: Any = 0.0, R: Any = None, t: Any = None, C: Any = None, depth: str = "z") -> None:
        v = [_checks.real_scalar(x, n) for n, x in zip(_NAMES, (k1, k2, k3, k4, k5, k6, p1, p2, s1, s2, s3, s4))]
        c = np.zeros(N_COEFFS)
        c[N1:N1 + 6] = v[:6]
        c[P1:P1 + 2] = v[6:8]
        c[S1:S1 + 4] = v[8:]
        c[POST] = float(_checks.flag(tangential_after_radial, "tangential_after_radial"))
        self._set(fx, fy, cx, cy, c, R, t, C, skew, depth)

    @classmethod
    def from_opencv(cls, K: Any, D: Any = (), *, R: Any = None, t: Any = None,
                    depth: str = "z") -> "FisheyeCamera":
        """From ``cv2.fisheye``'s K and D (k1..k4), shifting cx, cy by +0.5; K[0, 1] = fx alpha."""
        K = _checks.float_matrix(K, "K", (3, 3))
        d = np.asarray(D, np.float64).ravel()
        if d.size not in (0, 4):
            raise ValueError(f"D: cv2.fisheye takes 4 coefficients (k1..k4), got {d.size}")
        return cls(K[0, 0], K[1, 1], K[0, 2] + 0.5, K[1, 2] + 0.5, *d, skew=K[0, 1], R=R, t=t, depth=depth)

    def _rho_max(self) -> float:
        c = self.coeffs
        return radial_limit(lambda th: radial_slope(c, th), float(np.pi))

    @property
    def params(self) -> dict[str, float]:
        c = self.coeffs
        own = {n: float(x) for n, x in zip(_NAMES, (*c[N1:N1 + 6], *c[P1:P1 + 2], *c[S1:S1 + 4]))}
        return {**own, "tangential_after_radial": bool(c[POST])}

    @classmethod
    def example_lens(cls, rng: np.random.Generator, scale: float) -> dict[str, float]:
        return {"k1": rng.uniform(-0.05, 0.05), "k2": rng.uniform(-0.01, 0.01), "k3": rng.uniform(-1e-3, 1e-3),
                "k4": rng.uniform(-1e-4, 1e-4), "p1": rng.uniform(-1e-3, 1e-3), "s1": rng.uniform(-1e-3, 1e-3)}
