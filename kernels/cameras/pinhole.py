"""Warp twin of camkernels/cameras/pinhole.py (kind "pinhole": Pinhole, finite ProjectiveCamera)."""

import warp as wp

from ._common import nan64, STAGE, with_stage


@wp.struct
class Params:
    cam_from_world: wp.mat44d  # rows [R | t]
    fx: wp.float64
    fy: wp.float64
    skew: wp.float64
    cx: wp.float64
    cy: wp.float64


def params(camera) -> Params:
    """The kernel parameters of a numpy camera of this kind."""
    p = with_stage(Params(), camera)
    K = camera.pinhole.K if hasattr(camera, "pinhole") else camera.K
    p.fx, p.fy, p.skew, p.cx, p.cy = K[0, 0], K[1, 1], K[0, 1], K[0, 2], K[1, 2]
    return p


@wp.func
def cam_from_world(p: Params, X: wp.vec4d) -> wp.vec4d:
    """Camera coordinates R X + t."""
    return p.cam_from_world * X


@wp.func
def img_from_cam(p: Params, c: wp.vec4d) -> wp.vec3d:
    """(u, v, depth) = (fx x/z + s y/z + cx, fy y/z + cy, z); u, v NaN unless z > 0."""
    z = c[2]
    if not (z > wp.float64(0.0)):
        return wp.vec3d(nan64(), nan64(), z)
    iz = wp.float64(1.0) / z
    xn = c[0] * iz
    yn = c[1] * iz
    return wp.vec3d(p.fx * xn + p.skew * yn + p.cx, p.fy * yn + p.cy, z)


#: Pixel rays: ``Camera.ray_stage``.
RAYS = STAGE
#: Register cap of the one-camera k = 1 point kernel (``kernels/points.py`` ``RENDER1``) on
#: CUDA: full occupancy without spilling (bench/RESULTS.md); other models use the default cap.
RENDER1_MAX_REGISTERS = 32
