"""Warp twin of camkernels/cameras/equirectangular.py (kind "equirectangular")."""

import warp as wp

from . import ieee
from ._common import ZERO, RayFamily
from .lens import Lens, cam_from_world, params, to_pixel, world_ray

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
def ray(p: Lens, u: wp.float64, v: wp.float64) -> wp.mat33d:
    """Unit ray of pixel (u, v)."""
    bd = (v - p.cy) / p.fy
    ad = ((u - p.cx) - p.skew * bd) / p.fx
    cb = ieee.cos(bd)
    return world_ray(p, wp.vec3d(cb * ieee.sin(ad), ieee.sin(bd), cb * ieee.cos(ad)))


#: Pixel rays: points of the unit sphere.
RAYS = RayFamily("equirectangular", Lens, params, ray)
