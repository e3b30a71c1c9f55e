"""Warp twin of camkernels/cameras/projective.py for cameras at infinity (kind
"projective_at_infinity"); finite projective cameras render as their pinhole decomposition."""

import warp as wp

from ._common import NAN, mat44


@wp.struct
class Params:
    cam_from_world: wp.mat44d  # rows P^1, P^2, P^3 and the depth row (d, 0)


def params(camera) -> Params:
    """The kernel parameters of a numpy camera of this kind."""
    p = Params()
    p.cam_from_world = mat44(camera.linear_stage())
    return p


@wp.func
def cam_from_world(p: Params, X: wp.vec4d) -> wp.vec4d:
    """(x, y, w, depth) = (P X, d . X)."""
    return p.cam_from_world * X


@wp.func
def img_from_cam(p: Params, c: wp.vec4d) -> wp.vec3d:
    """(x / w, y / w, depth); u, v NaN where w = 0."""
    w = c[2]
    if w == wp.float64(0.0):
        return wp.vec3d(NAN, NAN, c[3])
    return wp.vec3d(c[0] / w, c[1] / w, c[3])
