"""Warp twin of camkernels/cameras/fisheye.py (kind "fisheye": FisheyeCamera)."""

import warp as wp

from ._common import RayFamily
from .lens import Lens, cam_from_world, equidistant_poly_img, equidistant_poly_ray, params

Params = Lens
__all__ = ["Params", "params", "cam_from_world", "img_from_cam", "RAYS"]


@wp.func
def img_from_cam(p: Lens, c: wp.vec4d) -> wp.vec3d:
    """(u, v, depth) through the lens (``lens.equidistant_poly_img``)."""
    return equidistant_poly_img(p, c)


@wp.func
def ray(p: Lens, u: wp.float64, v: wp.float64) -> wp.mat33d:
    """The ray of pixel (u, v): the Newton inverse of the distortion (``lens.equidistant_poly_ray``)."""
    return equidistant_poly_ray(p, u, v)


#: Pixel rays: the inverse of the lens, per pixel.
RAYS = RayFamily("fisheye", Lens, params, ray)
