"""Warp twin of camkernels/cameras/paraperspective.py (kind "paraperspective")."""

import warp as wp

from ._common import nan64, with_stage


@wp.struct
class Params:
    cam_from_world: wp.mat44d  # rows [R | t]
    fx: wp.float64
    fy: wp.float64
    skew: wp.float64
    cx: wp.float64
    cy: wp.float64
    zbar: wp.float64


def params(camera) -> Params:
    """The kernel parameters of a numpy camera of this kind."""
    p = with_stage(Params(), camera)
    K = camera.K
    p.fx, p.fy, p.skew, p.cx, p.cy = K[0, 0], K[1, 1], K[0, 1], K[0, 2], K[1, 2]
    p.zbar = camera.zbar
    return p


@wp.func
def cam_from_world(p: Params, X: wp.vec4d) -> wp.vec4d:
    """Camera coordinates R X + t."""
    return p.cam_from_world * X


@wp.func
def img_from_cam(p: Params, c: wp.vec4d) -> wp.vec3d:
    """u = (fx x + s y) g + cx, v = fy y g + cy with g = (2 Z - z) / Z^2; imaged iff 0 < z < 2 Z."""
    z = c[2]
    if not (z > wp.float64(0.0) and z < wp.float64(2.0) * p.zbar):
        return wp.vec3d(nan64(), nan64(), z)
    g = (wp.float64(2.0) * p.zbar - z) / (p.zbar * p.zbar)
    return wp.vec3d((p.fx * c[0] + p.skew * c[1]) * g + p.cx, (p.fy * c[1]) * g + p.cy, z)


#: Pixels back-project to curves: cast by ``kernels/curvecast.py`` (on ``Params``), not by rays.
RAYS = None
