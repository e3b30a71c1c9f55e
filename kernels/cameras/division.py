"""Warp twin of camkernels/cameras/division.py (kind "division": DivisionCamera)."""

import warp as wp

from ._common import ONE, ZERO, RayFamily, nan64
from .lens import (TWO, Lens, cam_from_world, from_pixel, make_ray, make_table, params, perspective,
                   perspective_direction, to_pixel)

Params = Lens
__all__ = ["Params", "params", "cam_from_world", "img_from_cam", "RAYS"]


@wp.func
def img_from_cam(p: Lens, c: wp.vec4d) -> wp.vec3d:
    """(u, v, depth): (a, b) 2 / (1 + sqrt(1 - 4 k r^2)), k = c[0]."""
    n = perspective(p, c)
    a = n[0]
    b = n[1]
    r2 = a * a + b * b
    f = TWO / (ONE + wp.sqrt(ONE - (wp.float64(4.0) * p.c[0]) * r2))
    return to_pixel(p, c, n[2] != ZERO, a * f, b * f)


@wp.func
def pixel_direction(p: Lens, u: wp.float64, v: wp.float64) -> wp.vec3d:
    """The closed-form inverse (a, b) = (ad, bd) / (1 + k rd^2), where single-valued."""
    q = from_pixel(p, u, v)
    kr = p.c[0] * (q[0] * q[0] + q[1] * q[1])
    den = ONE + kr
    if not (den > ZERO and kr <= ONE):
        return wp.vec3d(nan64(), nan64(), nan64())
    return perspective_direction(p, q[0] / den, q[1] / den)


#: Pixel rays: the closed-form inverse (from the ray table where the host made one).
ray = make_ray(pixel_direction)
RAYS = RayFamily("division", Lens, params, ray, make_table(pixel_direction))
