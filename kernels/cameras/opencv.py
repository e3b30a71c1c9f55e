"""Warp twin of camkernels/cameras/opencv.py (kind "opencv": OpenCVCamera)."""

import warp as wp

from ._common import RayFamily
from .lens import Lens, cam_from_world, params, perspective_poly_img, perspective_poly_ray

Params = Lens
__all__ = ["Params", "params", "cam_from_world", "img_from_cam", "RAYS"]


@wp.func
def img_from_cam(p: Lens, c: wp.vec4d) -> wp.vec3d:
    """(u, v, depth) through the lens (``lens.perspective_poly_img``)."""
    return perspective_poly_img(p, c)


@wp.func
def ray(p: Lens, u: wp.float64, v: wp.float64) -> wp.mat33d:
    """The ray of pixel (u, v): the Newton inverse of the distortion (``lens.perspective_poly_ray``)."""
    return perspective_poly_ray(p, u, v)


#: Pixel rays: the inverse of the lens, per pixel.
RAYS = RayFamily("opencv", Lens, params, ray)
