"""The lens layer shared by the central cameras with distortion (``opencv``, ``fisheye``, ``fov``,
``division``, ``eucm``, ``equirectangular``): a pose, a *projection* of camera coordinates to
normalised coordinates (a, b), a *distortion* of (a, b), and the affine map to pixels

    u = fx * ad + skew * bd + cx,    v = fy * bd + cy      (pixel centres at half-integers).

``img_from_cam`` is closed form. ``cam_from_img`` inverts the distortion by ``newton`` (a
safeguarded Newton iteration shared by every model whose distortion has no closed-form inverse)
and turns (a, b) into a viewing ray. Every operation is written as the Warp twins evaluate it
(``kernels/cameras/lens.py``), one IEEE operation at a time, and the elementary functions come
from ``ieee``, so numpy, Warp's CPU and CUDA agree bit for bit.

**Valid domain.** A distortion polynomial folds back beyond some radius, so points far outside
the field of view would land inside the image. Each camera keeps ``rho_max``, the end of the
range where its radial map is increasing (``radial_limit``), and images no point beyond it (nor,
for the fisheye projection, beyond theta = pi); pixels outside the image of that range have no
ray.

**Depth.** ``depth="z"`` (camera z; only points with z > 0 are imaged) or ``depth="range"`` (the
distance from the centre; the only kind that sees beyond 90 degrees off the axis). The ray of a
pixel is parametrised by the depth kind: direction with camera z = 1, or of unit length.
"""

from __future__ import annotations

from typing import Any, ClassVar

import numpy as np

from .. import _checks
from .base import Camera, random_view

#: Slots of the distortion coefficients (``Camera.coeffs``), as the twins read them: radial
#: numerator n1..n6 (on rho^2 .. rho^12), denominator d1..d3, tangential p1, p2, thin prism s1..s4,
#: and POST (non-zero: tangential and prism terms of the radially distorted coordinates).
N1, D1, P1, S1, POST = 0, 6, 9, 11, 15
#: Flags the camera sets from its coefficients: a denominator, tangential or prism terms (their
#: absence skips operations whose result is exact anyway: a division by 1, additions of 0).
DEN, TAN = 16, 17
N_COEFFS = 18
#: Newton: most iterations, and the residual (in normalised units, relative to 1 + |target|)
#: accepted as converged.
NEWTON_STEPS = 40
NEWTON_TOL = 2.0 ** -40
DEPTHS = ("z", "range")


# --- the polynomial distortion (OpenCV's radial-tangential-thin-prism form) -----------------------
def poly_distort(c: np.ndarray, a, b):
    """(ad, bd) = radial(rho^2) (a, b) + tangential + thin prism, rho^2 = a^2 + b^2, with
    radial = (1 + n1 rho^2 + ... + n6 rho^12) / (1 + d1 rho^2 + d2 rho^4 + d3 rho^6). The
    tangential and prism terms are of (a, b), or, with slot ``POST`` set, of the radially
    distorted (a, b) rad (COLMAP's RAD_TAN_THIN_PRISM_FISHEYE)."""
    r2 = a * a + b * b
    rad = _radial(c, r2)
    ua, ub = a * rad, b * rad
    if c[TAN] == 0.0:
        return ua, ub
    if c[POST] != 0.0:
        a, b = ua, ub
        r2 = a * a + b * b
    ab = a * b
    ad = (ua + (c[P1] * (2.0 * ab) + c[P1 + 1] * (r2 + 2.0 * (a * a)))) + r2 * (c[S1] + r2 * c[S1 + 1])
    bd = (ub + (c[P1] * (r2 + 2.0 * (b * b)) + c[P1 + 1] * (2.0 * ab))) + r2 * (c[S1 + 2] + r2 * c[S1 + 3])
    return ad, bd


def _radial(c, r2):
    h = c[N1 + 5]
    for k in (4, 3, 2, 1, 0):
        h = c[N1 + k] + r2 * h
    num = 1.0 + r2 * h
    if c[DEN] == 0.0:
        return num
    den = 1.0 + r2 * (c[D1] + r2 * (c[D1 + 1] + r2 * c[D1 + 2]))
    return num / den


def _tangential_jacobian(c, a, b):
    """Partials of the tangential and prism terms by their (a, b)."""
    r2 = a * a + b * b
    p1, p2 = c[P1], c[P1 + 1]
    sa = c[S1] + 2.0 * (c[S1 + 1] * r2)
    sb = c[S1 + 2] + 2.0 * (c[S1 + 3] * r2)
    t11 = (2.0 * (p1 * b) + 6.0 * (p2 * a)) + (2.0 * a) * sa
    t12 = (2.0 * (p1 * a) + 2.0 * (p2 * b)) + (2.0 * b) * sa
    t21 = (2.0 * (p1 * a) + 2.0 * (p2 * b)) + (2.0 * a) * sb
    t22 = (6.0 * (p1 * b) + 2.0 * (p2 * a)) + (2.0 * b) * sb
    return t11, t12, t21, t22


def poly_jacobian(c: np.ndarray, a, b):
    """The four partial derivatives (d ad/da, d ad/db, d bd/da, d bd/db) of ``poly_distort``."""
    r2 = a * a + b * b
    h = c[N1 + 5]
    g = 6.0 * c[N1 + 5]
    for k in (4, 3, 2, 1, 0):
        h = c[N1 + k] + r2 * h
        g = (k + 1.0) * c[N1 + k] + r2 * g
    num = 1.0 + r2 * h
    den = 1.0 + r2 * (c[D1] + r2 * (c[D1 + 1] + r2 * c[D1 + 2]))
    dden = c[D1] + r2 * (2.0 * c[D1 + 1] + r2 * (3.0 * c[D1 + 2]))
    rad = num / den
    q = (g * den - num * dden) / (den * den)
    r11 = rad + (2.0 * a) * (a * q)
    r12 = (2.0 * b) * (a * q)
    r21 = (2.0 * a) * (b * q)
    r22 = rad + (2.0 * b) * (b * q)
    if c[POST] == 0.0:
        t11, t12, t21, t22 = _tangential_jacobian(c, a, b)
        return r11 + t11, r12 + t12, r21 + t21, r22 + t22
    t11, t12, t21, t22 = _tangential_jacobian(c, a * rad, b * rad)
    t11, t22 = 1.0 + t11, 1.0 + t22
    return (t11 * r11 + t12 * r21, t11 * r12 + t12 * r22, t21 * r11 + t22 * r21, t21 * r12 + t22 * r22)


def newton(c: np.ndarray, rho2_max: float, ad, bd):
    """(a, b) with ``poly_distort(c, a, b) == (ad, bd)`` within ``NEWTON_TOL`` and a^2 + b^2 <=
    rho2_max; NaN where the iteration does not converge (a pixel outside the image of the valid
    domain). Steps that would leave the domain are halved; each element stops at its own
    convergence, as each thread of the twin does."""
    ad = np.asarray(ad, np.float64)
    bd = np.asarray(bd, np.float64)
    with np.errstate(all="ignore"):
        tol = NEWTON_TOL * (1.0 + np.maximum(np.abs(ad), np.abs(bd)))
        r2 = ad * ad + bd * bd
        s = np.where(r2 > rho2_max, np.sqrt(rho2_max / r2), 1.0)
        a, b = ad * s, bd * s
        done = np.zeros(ad.shape, bool)
        live = np.isfinite(ad) & np.isfinite(bd)
        for it in range(NEWTON_STEPS + 1):
            fa, fb = poly_distort(c, a, b)
            fa, fb = fa - ad, fb - bd
            ok = live & ~done & (np.abs(fa) <= tol) & (np.abs(fb) <= tol)
            done |= ok
            act = live & ~done
            if it == NEWTON_STEPS or not act.any():
                break
            j11, j12, j21, j22 = poly_jacobian(c, a, b)
            det = j11 * j22 - j12 * j21
            da = (j22 * fa - j12 * fb) / det
            db = (j11 * fb - j21 * fa) / det
            live &= np.isfinite(da) & np.isfinite(db)
            act &= live
            na, nb = a - da, b - db
            for _ in range(NEWTON_STEPS):  # halve the steps that leave the domain
                out = act & (na * na + nb * nb > rho2_max)
                if not out.any():
                    break
                da, db = np.where(out, 0.5 * da, da), np.where(out, 0.5 * db, db)
                na, nb = np.where(out, a - da, na), np.where(out, b - db, nb)
            out = na * na + nb * nb > rho2_max
            a = np.where(act & ~out, na, a)
            b = np.where(act & ~out, nb, b)
    return np.where(done, a, np.nan), np.where(done, b, np.nan)


def radial_slope(c: np.ndarray, rho):
    """d/d rho of rho radial(rho^2), the radius map of ``poly_distort`` without its tangential
    and prism terms (``radial_limit``'s slope)."""
    rho = np.asarray(rho, np.float64)
    j11, _, _, _ = poly_jacobian(np.where(np.arange(N_COEFFS) < P1, c, 0.0), rho, np.zeros_like(rho))

    return j11


def radial_limit(slope, cap: float) -> float:
    """The end of the range (0, cap] where a radius map increases: the first zero of its
    ``slope`` (vectorised), found by a scan (linear to 1, geometric beyond, to min(cap, 1e6)) and
    bisection to float64 precision. ``cap`` when the slope stays positive (``inf`` for an
    unbounded cap)."""
    top = min(cap, 1e6)
    rho = np.linspace(0.0, min(top, 1.0), 2049)
    if top > 1.0:
        rho = np.concatenate([rho, np.geomspace(1.0, top, 2049)[1:]])
    with np.errstate(all="ignore"):
        bad = ~(slope(rho) > 0.0)
    if not bad.any():
        return float(cap)
    i = int(np.argmax(bad))  # first sample whose slope is not positive; the one before is
    lo, hi = float(rho[i - 1]), float(rho[i])
    while True:
        mid = 0.5 * (lo + hi)
        if mid <= lo or mid >= hi:
            return lo
        with np.errstate(all="ignore"):
            up = slope(np.array([mid]))[0] > 0.0
        lo, hi = (mid, hi) if up else (lo, mid)


# --- the camera ------------------------------------------------------------------------------------
class LensCamera(Camera):
    """Base class of the central cameras with a lens: pose ``X_cam = R X + t`` (x right, y down,
    z forward), focal lengths and principal point in pixels, a depth kind and the model's
    coefficients (``coeffs``, ``N_COEFFS`` slots; what they mean is the model's).

    Subclasses set ``kind``, ``projection`` ("perspective": (a, b) = (x, y) / z; "fisheye":
    (a, b) = theta (x, y) / r, the equidistant angle theta off the axis; or their own
    ``normalised``) and implement ``distorted`` / ``undistorted`` and ``coeff_names``."""

    #: How camera coordinates become normalised coordinates: "perspective" or "fisheye".
    projection: ClassVar[str] = "perspective"
    #: Names of the model's own parameters, in its constructor's order.
    coeff_names: ClassVar[tuple[str, ...]] = ()

    def _set(self, fx: Any, fy: Any, cx: Any, cy: Any, coeffs: np.ndarray, R: Any, t: Any, C: Any,
             skew: Any, depth: str) -> None:
        self.fx = _checks.real_scalar(fx, "fx", positive=True)
        self.fy = _checks.real_scalar(fy, "fy", positive=True)
        self.cx = _checks.real_scalar(cx, "cx")
        self.cy = _checks.real_scalar(cy, "cy")
        self.skew = _checks.real_scalar(skew, "skew")
        if depth not in DEPTHS:
            raise ValueError(f"depth must be 'z' or 'range', got {depth!r}")
        self.depth = depth
        self.R = _checks.rotation(np.eye(3) if R is None else R, "R")
        if t is not None and C is not None:
            raise ValueError("give either t or C, not both")
        if C is not None:
            t = -self.R @ _checks.float_matrix(C, "C", (3,))
        self.t = _checks.float_matrix(np.zeros(3) if t is None else t, "t", (3,))
        coeffs = np.array(coeffs, np.float64)
        coeffs[DEN] = float(np.any(coeffs[D1:D1 + 3] != 0.0))
        coeffs[TAN] = float(np.any(coeffs[P1:P1 + 6] != 0.0))
        coeffs.setflags(write=False)
        self.coeffs = coeffs
        self.rho_max = self._rho_max()
        self._freeze()

    def _rho_max(self) -> float:
        """The end of the valid domain in the normalised radius (``radial_limit``)."""
        return float("inf")

    @property
    def params(self) -> dict[str, float]:
        """The model's own parameters by name (``coeff_names``)."""
        raise NotImplementedError

    @property
    def center(self) -> np.ndarray:
        """Camera centre ``C = -R^T t`` in world coordinates, (3,)."""
        return -self.R.T @ self.t

    def with_pose(self, R: Any = None, t: Any = None, *, C: Any = None) -> "LensCamera":
        """The same lens at another pose."""
        return self._rebuild(R=R, t=t, C=C)

    def with_depth(self, depth: str) -> "LensCamera":
        """The same camera reporting depth of another kind ("z" or "range")."""
        return self._rebuild(R=self.R, t=self.t, depth=depth)

    def _rebuild(self, **kw) -> "LensCamera":
        args = dict(self.params, fx=self.fx, fy=self.fy, cx=self.cx, cy=self.cy, skew=self.skew,
                    R=self.R, t=self.t, depth=self.depth)
        args.update(kw)
        if args.get("C") is not None:
            args["t"] = None
        return type(self)(**args)

    def _fields(self) -> dict[str, Any]:
        return {"fx": self.fx, "fy": self.fy, "cx": self.cx, "cy": self.cy, **self.params,
                "skew": self.skew, "R": self.R, "t": self.t, "depth": self.depth}

    # --- stages -------------------------------------------------------------------------------
    def linear_stage(self) -> np.ndarray:
        """``[R | t]``: camera coordinates (x, y, z)."""
        return np.column_stack([self.R, self.t])

    def normalised(self, x, y, z):
        """(a, b, ok): normalised coordinates of camera points and where the projection images
        them (in front for "perspective"; off the backward axis for "fisheye"; and within
        ``rho_max``)."""
        with np.errstate(all="ignore"):
            if self.projection == "perspective":
                iz = 1.0 / z
                a, b = x * iz, y * iz
                ok = z > 0.0
                rho2 = a * a + b * b
            else:
                r = np.sqrt(x * x + y * y)
                from .ieee import atan2

                th = atan2(r, z)
                s = np.where(r > 0.0, th / r, 1.0 / z)
                a, b = x * s, y * s
                ok = (r > 0.0) | (z > 0.0)
                rho2 = th * th
                ok &= th < np.pi
            ok &= rho2 <= self.rho_max * self.rho_max
        return a, b, ok

    def distorted(self, a, b):
        """(ad, bd): the distortion of normalised coordinates."""
        return poly_distort(self.coeffs, a, b)

    def undistorted(self, ad, bd):
        """(a, b): the inverse of ``distorted`` within the valid domain, NaN where none."""
        return newton(self.coeffs, self.rho_max * self.rho_max, ad, bd)

    def direction(self, a, b):
        """Camera-frame ray directions of normalised coordinates, parametrised by the depth kind
        (camera z = 1, or unit length); NaN where that depth cannot parametrise the ray."""
        with np.errstate(all="ignore"):
            if self.projection == "perspective":
                dx, dy, dz = a, b, np.ones_like(a)
                if self.depth == "range":
                    n = np.sqrt((a * a + b * b) + 1.0)
                    dx, dy, dz = a / n, b / n, 1.0 / n
                return dx, dy, dz
            from .ieee import cos, sin

            th = np.sqrt(a * a + b * b)
            s = np.where(th > 0.0, sin(th) / th, 1.0)
            dx, dy, dz = a * s, b * s, cos(th)
            if self.depth == "z":
                dx, dy = dx / dz, dy / dz
                bad = ~(dz > 0.0)
                dx, dy, dz = np.where(bad, np.nan, dx), np.where(bad, np.nan, dy), np.where(bad, np.nan, 1.0)
            return dx, dy, dz

    def img_from_cam(self, cam: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        x, y, z = cam[:, 0], cam[:, 1], cam[:, 2]
        with np.errstate(all="ignore"):
            a, b, ok = self.normalised(x, y, z)
            ad, bd = self.distorted(a, b)
            u = (self.fx * ad + self.skew * bd) + self.cx
            v = self.fy * bd + self.cy
            d = z.copy() if self.depth == "z" else np.sqrt((x * x + y * y) + z * z)
        if self.depth == "z":
            ok &= z > 0.0
        uv = np.column_stack([u, v])
        uv[~ok] = np.nan
        return uv, d

    def cam_from_img(self, uv: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Camera-frame ray directions (dx, dy, dz) of pixels (N, 2), parametrised by the depth
        kind; NaN where a pixel has no ray."""
        uv = self._image_coords(uv)
        with np.errstate(all="ignore"):
            bd = (uv[:, 1] - self.cy) / self.fy
            ad = ((uv[:, 0] - self.cx) - self.skew * bd) / self.fx
            a, b = self.undistorted(ad, bd)
            return self.direction(a, b)

    def rays(self, uv: Any) -> tuple[np.ndarray, np.ndarray]:
        """Rays ``X(s) = C + s D`` of pixels (N, 2), s the depth of the camera's kind; NaN where a
        pixel has no ray (outside the image of the valid domain)."""
        dx, dy, dz = self.cam_from_img(uv)
        R = self.R
        D = np.column_stack([(R[0, k] * dx + R[1, k] * dy) + R[2, k] * dz for k in range(3)])
        O = np.broadcast_to(self.center, D.shape).copy()
        return O, D

    def back_project(self, uv: Any, depth: Any) -> np.ndarray:
        """World points at pixels uv with depths ``depth`` of the camera's kind; ValueError where
        a pixel has no ray (outside the image of the valid domain)."""
        O, D = self.rays(uv)
        z = _checks.depth_values(depth, len(O))
        bad = ~np.all(np.isfinite(D), axis=1)
        if bad.any():
            raise ValueError(f"uv: {int(bad.sum())} of {len(O)} pixels have no ray through "
                             f"{type(self).__name__} (outside the image of its valid domain; first: "
                             f"{self._image_coords(uv)[np.argmax(bad)].tolist()})")
        return O + z[:, None] * D

    def depth_bounds(self, lo: np.ndarray, hi: np.ndarray) -> tuple[float, float]:
        """The depths of the box [lo, hi]: z from its corners, range from the centre's distance
        to the box and to its farthest corner."""
        if self.depth == "z":
            return super().depth_bounds(lo, hi)
        corners = np.array(np.meshgrid(*zip(lo, hi), indexing="ij")).reshape(3, -1).T
        C = self.center
        near = np.sqrt(np.sum(np.maximum(np.maximum(lo - C, C - hi), 0.0) ** 2))
        return float(near), float(np.sqrt(np.max(np.sum((corners - C) ** 2, axis=1))))

    @classmethod
    def examples(cls, rng: np.random.Generator, width: int, height: int) -> list["LensCamera"]:
        """A random view of the unit ball, through the model's ``example_lens``, in both depth
        kinds."""
        v = random_view(rng, width, height)
        lens = cls.example_lens(rng, v["fx"] / v["dist"])
        cam = cls(**lens, fx=v["fx"], fy=v["fx"] * rng.uniform(0.9, 1.1), cx=v["cx"], cy=v["cy"], R=v["R"],
                  t=v["t"])
        return [cam, cam.with_depth("range")]

    @classmethod
    def example_lens(cls, rng: np.random.Generator, scale: float) -> dict[str, float]:
        """Random coefficients of a plausible lens (``examples``)."""
        raise NotImplementedError

    def _repr_fields(self) -> str:
        own = ", ".join(f"{k}={v:g}" for k, v in self.params.items())
        return (f"fx={self.fx:g}, fy={self.fy:g}, cx={self.cx:g}, cy={self.cy:g}"
                + (f", {own}" if own else "") + f", depth={self.depth!r}")
