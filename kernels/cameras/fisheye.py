"""Warp twin of camkernels/cameras/fisheye.py (kind "fisheye": FisheyeCamera)."""

import warp as wp

from ._common import RayFamily
from .lens import Lens, cam_from_world, equidistant_poly_dir, equidistant_poly_img, make_ray, make_table, params

Params = Lens
__all__ = ["Params", "params", "cam_from_world", "img_from_cam", "RAYS"]


@wp.func
def img_from_cam(p: Lens, c: wp.vec4d) -> wp.vec3d:
    """(u, v, depth) through the lens (``lens.equidistant_poly_img``)."""
    return equidistant_poly_img(p, c)


#: The ray of pixel (u, v): the Newton inverse of the distortion (``lens.equidistant_poly_dir``),
#: from the ray table where the host made one.
ray = make_ray(equidistant_poly_dir)


#: Pixel rays: the inverse of the lens, per pixel.
RAYS = RayFamily("fisheye", Lens, params, ray, make_table(equidistant_poly_dir))
