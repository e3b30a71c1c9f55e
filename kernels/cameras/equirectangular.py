"""Warp twin of camkernels/cameras/equirectangular.py (kind "equirectangular")."""

import warp as wp

from . import ieee
from ._common import ZERO, RayFamily
from .lens import Lens, cam_from_world, make_ray, make_table, params, to_pixel

Params = Lens
__all__ = ["Params", "params", "cam_from_world", "img_from_cam", "RAYS"]


@wp.func
def img_from_cam(p: Lens, c: wp.vec4d) -> wp.vec3d:
    """(u, v) = (fx lon + cx, fy lat + cy), depth the range; the centre is not imaged."""
    x = c[0]
    y = c[1]
    z = c[2]
    h = wp.sqrt(x * x + z * z)
    ok = (h + wp.abs(y)) > ZERO
    return to_pixel(p, c, ok, ieee.atan2(x, z), ieee.atan2(y, h))


@wp.func
def pixel_direction(p: Lens, u: wp.float64, v: wp.float64) -> wp.vec3d:
    """Unit direction of pixel (u, v)."""
    bd = (v - p.cy) / p.fy
    ad = ((u - p.cx) - p.skew * bd) / p.fx
    cb = ieee.cos(bd)
    return wp.vec3d(cb * ieee.sin(ad), ieee.sin(bd), cb * ieee.cos(ad))


#: Pixel rays: points of the unit sphere (from the ray table where the host made one).
ray = make_ray(pixel_direction)
RAYS = RayFamily("equirectangular", Lens, params, ray, make_table(pixel_direction))
