"""Warp twin of camkernels/cameras/fov.py (kind "fov": FOVCamera)."""

import warp as wp

from . import ieee
from ._common import ZERO, RayFamily, nan64
from .lens import (HALF, PI, Lens, cam_from_world, from_pixel, make_ray, make_table, perspective,
                   perspective_direction, to_pixel)
from .lens import params as lens_params

Params = Lens
__all__ = ["Params", "params", "cam_from_world", "img_from_cam", "RAYS"]


def params(camera) -> Lens:
    """The lens parameters with e0 = omega, e1 = 2 tan(omega / 2)."""
    return lens_params(camera, camera.omega, camera.tan2)


@wp.func
def img_from_cam(p: Lens, c: wp.vec4d) -> wp.vec3d:
    """(u, v, depth): (a, b) scaled by atan(r tan2) / (omega r)."""
    n = perspective(p, c)
    a = n[0]
    b = n[1]
    r = wp.sqrt(a * a + b * b)
    f = p.e1 / p.e0
    if r > ZERO:
        f = ieee.atan(r * p.e1) / (p.e0 * r)
    return to_pixel(p, c, n[2] != ZERO, a * f, b * f)


@wp.func
def pixel_direction(p: Lens, u: wp.float64, v: wp.float64) -> wp.vec3d:
    """The closed-form inverse: r = tan(rd omega) / tan2, for rd omega < pi / 2."""
    q = from_pixel(p, u, v)
    rd = wp.sqrt(q[0] * q[0] + q[1] * q[1])
    t = rd * p.e0
    g = p.e0 / p.e1
    if rd > ZERO:
        g = ieee.tan(t) / (p.e1 * rd)
    if not (t < HALF * PI):
        return wp.vec3d(nan64(), nan64(), nan64())
    return perspective_direction(p, q[0] * g, q[1] * g)


#: Pixel rays: the closed-form inverse (from the ray table where the host made one).
ray = make_ray(pixel_direction)
RAYS = RayFamily("fov", Lens, params, ray, make_table(pixel_direction))
