"""Warp twin of camkernels/cameras/lens.py: the lens cameras' shared parameters (``Lens``), their
projections, the polynomial distortion, its Newton inverse and the pixel rays, operation for
operation as the numpy layer evaluates them."""

import numpy as np
import warp as wp

from camkernels.cameras import lens as L

from . import ieee
from ._common import ONE, ZERO, nan64, with_stage

wp.set_module_options({"fuse_fp": False})  # the ray tables' kernels: numpy's operations exactly

Coeffs = wp.types.vector(length=L.N_COEFFS, dtype=wp.float64)
TWO = wp.constant(wp.float64(2.0))
HALF = wp.constant(wp.float64(0.5))
PI = wp.constant(wp.float64(np.pi))
TOL = wp.constant(wp.float64(L.NEWTON_TOL))
STEPS = wp.constant(L.NEWTON_STEPS)
N1, D1, P1, S1, POST, DEN, TAN = (wp.constant(k) for k in (L.N1, L.D1, L.P1, L.S1, L.POST, L.DEN, L.TAN))


@wp.struct
class Lens:
    cam_from_world: wp.mat44d  # rows [R | t]
    R: wp.mat33d
    centre: wp.vec3d
    fx: wp.float64
    fy: wp.float64
    cx: wp.float64
    cy: wp.float64
    skew: wp.float64
    c: Coeffs  # the model's coefficients (lens.py's slots)
    e0: wp.float64  # model-specific scalars (e.g. FOV's omega)
    e1: wp.float64
    rho2_max: wp.float64  # the valid domain: rho^2 at most this
    range_depth: int  # depth kind: 0 camera z, 1 distance from the centre
    dirs: wp.array(dtype=wp.vec3d)  # the ray table: pixel-centre directions, row-major (or empty)
    width: int  # the ray table's image width


def params(camera, e0: float = 0.0, e1: float = 0.0) -> Lens:
    """The kernel parameters of a numpy ``LensCamera``."""
    p = with_stage(Lens(), camera)
    p.R = wp.mat33d(camera.R)
    p.centre = wp.vec3d(*camera.center)
    p.fx, p.fy, p.cx, p.cy, p.skew = camera.fx, camera.fy, camera.cx, camera.cy, camera.skew
    p.c = Coeffs(*camera.coeffs)
    p.e0, p.e1 = e0, e1
    p.rho2_max = camera.rho_max * camera.rho_max
    p.range_depth = int(camera.depth == "range")
    return p


@wp.func
def cam_from_world(p: Lens, X: wp.vec4d) -> wp.vec4d:
    """Camera coordinates R X + t."""
    return p.cam_from_world * X


# --- projection and pixels --------------------------------------------------------------------------
@wp.func
def perspective(p: Lens, c: wp.vec4d) -> wp.vec3d:
    """(a, b, ok) = ((x, y) / z, 1.0 where z > 0 and a^2 + b^2 <= rho2_max)."""
    z = c[2]
    iz = ONE / z
    a = c[0] * iz
    b = c[1] * iz
    ok = z > ZERO and a * a + b * b <= p.rho2_max
    return wp.vec3d(a, b, wp.where(ok, ONE, ZERO))


@wp.func
def equidistant(p: Lens, c: wp.vec4d) -> wp.vec3d:
    """(a, b, ok) = (theta (x, y) / r, 1.0 off the backward axis, theta < pi, theta^2 <= rho2_max)."""
    x = c[0]
    y = c[1]
    z = c[2]
    r = wp.sqrt(x * x + y * y)
    th = ieee.atan2(r, z)
    s = ONE / z
    if r > ZERO:
        s = th / r
    ok = (r > ZERO or z > ZERO) and th < PI and th * th <= p.rho2_max
    return wp.vec3d(x * s, y * s, wp.where(ok, ONE, ZERO))


@wp.func
def to_pixel(p: Lens, c: wp.vec4d, ok: bool, ad: wp.float64, bd: wp.float64) -> wp.vec3d:
    """(u, v, depth) of distorted coordinates; u, v NaN unless ``ok`` (and z > 0 for z depth)."""
    x = c[0]
    y = c[1]
    z = c[2]
    d = z
    if p.range_depth != 0:
        d = wp.sqrt((x * x + y * y) + z * z)
    elif not (z > ZERO):
        ok = False
    u = (p.fx * ad + p.skew * bd) + p.cx
    v = p.fy * bd + p.cy
    return wp.vec3d(wp.where(ok, u, nan64()), wp.where(ok, v, nan64()), d)


@wp.func
def from_pixel(p: Lens, u: wp.float64, v: wp.float64) -> wp.vec2d:
    """Distorted normalised coordinates (ad, bd) of pixel (u, v)."""
    bd = (v - p.cy) / p.fy
    return wp.vec2d(((u - p.cx) - p.skew * bd) / p.fx, bd)


@wp.func
def perspective_direction(p: Lens, a: wp.float64, b: wp.float64) -> wp.vec3d:
    """Camera-frame direction of (a, b) = (x, y) / z: camera z = 1 or unit length."""
    if p.range_depth == 0:
        return wp.vec3d(a, b, ONE)
    n = wp.sqrt((a * a + b * b) + ONE)
    return wp.vec3d(a / n, b / n, ONE / n)


@wp.func
def equidistant_direction(p: Lens, a: wp.float64, b: wp.float64) -> wp.vec3d:
    """Camera-frame direction of (a, b) = theta (x, y) / r: unit length, or camera z = 1 (NaN
    beyond 90 degrees)."""
    th = wp.sqrt(a * a + b * b)
    s = ONE
    if th > ZERO:
        s = ieee.sin(th) / th
    dx = a * s
    dy = b * s
    dz = ieee.cos(th)
    if p.range_depth == 0:
        if not (dz > ZERO):
            return wp.vec3d(nan64(), nan64(), nan64())
        return wp.vec3d(dx / dz, dy / dz, ONE)
    return wp.vec3d(dx, dy, dz)


def make_ray(pixel_direction):
    """The ray family's ``ray(p, u, v)`` for a camera-frame ``pixel_direction(p, u, v)``: read
    from the ray table where the host gave one (u, v are pixel centres col + 0.5, row + 0.5),
    else computed."""
    @wp.func
    def ray(p: Lens, u: wp.float64, v: wp.float64) -> wp.mat33d:
        if p.dirs.shape[0] > 0:
            return world_ray(p, p.dirs[int(v) * p.width + int(u)])
        return world_ray(p, pixel_direction(p, u, v))

    return ray


def make_table(pixel_direction):
    """The ray family's ``table`` kernel for a camera-frame ``pixel_direction(p, u, v)``."""
    @wp.kernel(enable_backward=False)
    def table(p: Lens, width: int, t0: int, dirs: wp.array(dtype=wp.vec3d)):
        i = t0 + wp.tid()
        row = i // width
        col = i - row * width
        dirs[i] = pixel_direction(p, wp.float64(col) + HALF, wp.float64(row) + HALF)

    return table


@wp.func
def world_ray(p: Lens, d: wp.vec3d) -> wp.mat33d:
    """Rows: origin (the centre) and world direction R^T d of a camera-frame direction."""
    R = p.R
    D0 = (R[0, 0] * d[0] + R[1, 0] * d[1]) + R[2, 0] * d[2]
    D1_ = (R[0, 1] * d[0] + R[1, 1] * d[1]) + R[2, 1] * d[2]
    D2 = (R[0, 2] * d[0] + R[1, 2] * d[1]) + R[2, 2] * d[2]
    o = p.centre
    return wp.mat33d(o[0], o[1], o[2], D0, D1_, D2, ZERO, ZERO, ZERO)


# --- the polynomial distortion and its inverse ------------------------------------------------------
@wp.func
def radial(c: Coeffs, r2: wp.float64) -> wp.float64:
    h = c[N1 + 5]
    h = c[N1 + 4] + r2 * h
    h = c[N1 + 3] + r2 * h
    h = c[N1 + 2] + r2 * h
    h = c[N1 + 1] + r2 * h
    h = c[N1] + r2 * h
    num = ONE + r2 * h
    if c[DEN] == ZERO:
        return num
    den = ONE + r2 * (c[D1] + r2 * (c[D1 + 1] + r2 * c[D1 + 2]))
    return num / den


@wp.func
def poly_distort(c: Coeffs, a: wp.float64, b: wp.float64) -> wp.vec2d:
    r2 = a * a + b * b
    rad = radial(c, r2)
    ua = a * rad
    ub = b * rad
    if c[TAN] == ZERO:
        return wp.vec2d(ua, ub)
    if c[POST] != ZERO:
        a = ua
        b = ub
        r2 = a * a + b * b
    ab = a * b
    ad = (ua + (c[P1] * (TWO * ab) + c[P1 + 1] * (r2 + TWO * (a * a)))) + r2 * (c[S1] + r2 * c[S1 + 1])
    bd = (ub + (c[P1] * (r2 + TWO * (b * b)) + c[P1 + 1] * (TWO * ab))) + r2 * (c[S1 + 2] + r2 * c[S1 + 3])
    return wp.vec2d(ad, bd)


@wp.func
def tangential_jacobian(c: Coeffs, a: wp.float64, b: wp.float64) -> wp.vec4d:
    r2 = a * a + b * b
    p1 = c[P1]
    p2 = c[P1 + 1]
    six = wp.float64(6.0)
    sa = c[S1] + TWO * (c[S1 + 1] * r2)
    sb = c[S1 + 2] + TWO * (c[S1 + 3] * r2)
    t11 = (TWO * (p1 * b) + six * (p2 * a)) + (TWO * a) * sa
    t12 = (TWO * (p1 * a) + TWO * (p2 * b)) + (TWO * b) * sa
    t21 = (TWO * (p1 * a) + TWO * (p2 * b)) + (TWO * a) * sb
    t22 = (six * (p1 * b) + TWO * (p2 * a)) + (TWO * b) * sb
    return wp.vec4d(t11, t12, t21, t22)


@wp.func
def poly_jacobian(c: Coeffs, a: wp.float64, b: wp.float64) -> wp.vec4d:
    r2 = a * a + b * b
    h = c[N1 + 5]
    g = wp.float64(6.0) * c[N1 + 5]
    h = c[N1 + 4] + r2 * h
    g = wp.float64(5.0) * c[N1 + 4] + r2 * g
    h = c[N1 + 3] + r2 * h
    g = wp.float64(4.0) * c[N1 + 3] + r2 * g
    h = c[N1 + 2] + r2 * h
    g = wp.float64(3.0) * c[N1 + 2] + r2 * g
    h = c[N1 + 1] + r2 * h
    g = TWO * c[N1 + 1] + r2 * g
    h = c[N1] + r2 * h
    g = ONE * c[N1] + r2 * g
    num = ONE + r2 * h
    den = ONE + r2 * (c[D1] + r2 * (c[D1 + 1] + r2 * c[D1 + 2]))
    dden = c[D1] + r2 * (TWO * c[D1 + 1] + r2 * (wp.float64(3.0) * c[D1 + 2]))
    rad = num / den
    q = (g * den - num * dden) / (den * den)
    r11 = rad + (TWO * a) * (a * q)
    r12 = (TWO * b) * (a * q)
    r21 = (TWO * a) * (b * q)
    r22 = rad + (TWO * b) * (b * q)
    if c[POST] == ZERO:
        t = tangential_jacobian(c, a, b)
        return wp.vec4d(r11 + t[0], r12 + t[1], r21 + t[2], r22 + t[3])
    t = tangential_jacobian(c, a * rad, b * rad)
    t11 = ONE + t[0]
    t22 = ONE + t[3]
    return wp.vec4d(t11 * r11 + t[1] * r21, t11 * r12 + t[1] * r22, t[2] * r11 + t22 * r21, t[2] * r12 + t22 * r22)


@wp.func
def finite(x: wp.float64) -> bool:
    return x - x == ZERO


@wp.func
def newton(c: Coeffs, rho2_max: wp.float64, ad: wp.float64, bd: wp.float64) -> wp.vec2d:
    """(a, b) with poly_distort(c, a, b) = (ad, bd) within TOL and a^2 + b^2 <= rho2_max; NaN
    where the safeguarded iteration does not converge."""
    nan = wp.vec2d(nan64(), nan64())
    if not (finite(ad) and finite(bd)):
        return nan
    tol = TOL * (ONE + wp.max(wp.abs(ad), wp.abs(bd)))
    r2 = ad * ad + bd * bd
    s = ONE
    if r2 > rho2_max:
        s = wp.sqrt(rho2_max / r2)
    a = ad * s
    b = bd * s
    it = int(0)
    while it <= STEPS:
        f = poly_distort(c, a, b)
        fa = f[0] - ad
        fb = f[1] - bd
        if wp.abs(fa) <= tol and wp.abs(fb) <= tol:
            return wp.vec2d(a, b)
        if it == STEPS:
            return nan
        j = poly_jacobian(c, a, b)
        det = j[0] * j[3] - j[1] * j[2]
        da = (j[3] * fa - j[1] * fb) / det
        db = (j[0] * fb - j[2] * fa) / det
        if not (finite(da) and finite(db)):
            return nan
        na = a - da
        nb = b - db
        h = int(0)
        while h < STEPS and na * na + nb * nb > rho2_max:
            da = HALF * da
            db = HALF * db
            na = a - da
            nb = b - db
            h += 1
        if not (na * na + nb * nb > rho2_max):
            a = na
            b = nb
        it += 1
    return nan


# --- the polynomial models' image and rays (one function per projection, so that a kernel holds
# only its own projection's code) ---------------------------------------------------------------------
@wp.func
def perspective_poly_img(p: Lens, c: wp.vec4d) -> wp.vec3d:
    n = perspective(p, c)
    d = poly_distort(p.c, n[0], n[1])
    return to_pixel(p, c, n[2] != ZERO, d[0], d[1])


@wp.func
def perspective_poly_dir(p: Lens, u: wp.float64, v: wp.float64) -> wp.vec3d:
    q = from_pixel(p, u, v)
    n = newton(p.c, p.rho2_max, q[0], q[1])
    return perspective_direction(p, n[0], n[1])


@wp.func
def equidistant_poly_img(p: Lens, c: wp.vec4d) -> wp.vec3d:
    n = equidistant(p, c)
    d = poly_distort(p.c, n[0], n[1])
    return to_pixel(p, c, n[2] != ZERO, d[0], d[1])


@wp.func
def equidistant_poly_dir(p: Lens, u: wp.float64, v: wp.float64) -> wp.vec3d:
    q = from_pixel(p, u, v)
    n = newton(p.c, p.rho2_max, q[0], q[1])
    return equidistant_direction(p, n[0], n[1])
