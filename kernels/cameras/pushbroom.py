"""Warp twin of camkernels/cameras/pushbroom.py (kind "pushbroom")."""

import warp as wp

from ._common import nan64, STAGE, with_stage


@wp.struct
class Params:
    cam_from_world: wp.mat44d  # the normalised pushbroom matrix: rows give (u, y, w)


def params(camera) -> Params:
    """The kernel parameters of a numpy camera of this kind."""
    return with_stage(Params(), camera)


@wp.func
def cam_from_world(p: Params, X: wp.vec4d) -> wp.vec4d:
    """(u, y, w) = P X."""
    return p.cam_from_world * X


@wp.func
def img_from_cam(p: Params, c: wp.vec4d) -> wp.vec3d:
    """(u, y / w, w); v NaN unless w > 0."""
    w = c[2]
    if not (w > wp.float64(0.0)):
        return wp.vec3d(nan64(), nan64(), w)
    return wp.vec3d(c[0], c[1] / w, w)


#: Pixel rays: ``Camera.ray_stage``.
RAYS = STAGE
