"""Warp twin of camkernels/cameras/line.py (kind "line": 2D points, 1D image as row 0)."""

import warp as wp

from ._common import nan64, STAGE, with_stage


@wp.struct
class Params:
    cam_from_world: wp.mat44d  # the normalised 2x3 P acting on (X, Y, 0, 1)


def params(camera) -> Params:
    """The kernel parameters of a numpy camera of this kind."""
    return with_stage(Params(), camera, columns=(0, 1, 3))


@wp.func
def cam_from_world(p: Params, X: wp.vec4d) -> wp.vec4d:
    """(x, w) = P (X, Y, 1)."""
    return p.cam_from_world * X


@wp.func
def img_from_cam(p: Params, c: wp.vec4d) -> wp.vec3d:
    """(x / w, 0.5, w): the 1D image is the centre line of a one-row image; NaN unless w > 0."""
    w = c[1]
    if not (w > wp.float64(0.0)):
        return wp.vec3d(nan64(), nan64(), w)
    return wp.vec3d(c[0] / w, wp.float64(0.5), w)


#: Pixel rays: ``Camera.ray_stage``.
RAYS = STAGE
