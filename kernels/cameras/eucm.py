"""Warp twin of camkernels/cameras/eucm.py (kind "eucm": EUCMCamera)."""

import warp as wp

from ._common import ONE, ZERO, RayFamily, nan64
from .lens import TWO, Lens, cam_from_world, from_pixel, make_ray, make_table, to_pixel
from .lens import params as lens_params

Params = Lens
__all__ = ["Params", "params", "cam_from_world", "img_from_cam", "RAYS"]


def params(camera) -> Lens:
    """The lens parameters with e0 = alpha, e1 = beta."""
    return lens_params(camera, camera.alpha, camera.beta)


@wp.func
def img_from_cam(p: Lens, c: wp.vec4d) -> wp.vec3d:
    """(u, v, depth) = (fx x / den + cx, fy y / den + cy), den = alpha d + (1 - alpha) z."""
    x = c[0]
    y = c[1]
    z = c[2]
    d = wp.sqrt(p.e1 * (x * x + y * y) + z * z)
    den = p.e0 * d + (ONE - p.e0) * z
    ok = z > ZERO and den > ZERO
    return to_pixel(p, c, ok, x / den, y / den)


@wp.func
def pixel_direction(p: Lens, u: wp.float64, v: wp.float64) -> wp.vec3d:
    """The closed-form inverse, where its root is real and the ray points forward."""
    q = from_pixel(p, u, v)
    a = q[0]
    b = q[1]
    al = p.e0
    be = p.e1
    r2 = a * a + b * b
    disc = ONE - ((TWO * al - ONE) * be) * r2
    mz = (ONE - (be * (al * al)) * r2) / (al * wp.sqrt(disc) + (ONE - al))
    if not (disc >= ZERO and mz > ZERO):
        return wp.vec3d(nan64(), nan64(), nan64())
    if p.range_depth == 0:
        return wp.vec3d(a / mz, b / mz, ONE)
    n = wp.sqrt((a * a + b * b) + mz * mz)
    return wp.vec3d(a / n, b / n, mz / n)


#: Pixel rays: the closed-form inverse (from the ray table where the host made one).
ray = make_ray(pixel_direction)
RAYS = RayFamily("eucm", Lens, params, ray, make_table(pixel_direction))
