"""Warp twin of camkernels/cameras/opencv.py (kind "opencv": OpenCVCamera)."""

import warp as wp

from ._common import RayFamily
from .lens import Lens, cam_from_world, make_ray, make_table, params, perspective_poly_dir, perspective_poly_img

Params = Lens
__all__ = ["Params", "params", "cam_from_world", "img_from_cam", "RAYS"]


@wp.func
def img_from_cam(p: Lens, c: wp.vec4d) -> wp.vec3d:
    """(u, v, depth) through the lens (``lens.perspective_poly_img``)."""
    return perspective_poly_img(p, c)


#: The ray of pixel (u, v): the Newton inverse of the distortion (``lens.perspective_poly_dir``),
#: from the ray table where the host made one.
ray = make_ray(perspective_poly_dir)


#: Pixel rays: the inverse of the lens, per pixel.
RAYS = RayFamily("opencv", Lens, params, ray, make_table(perspective_poly_dir))
