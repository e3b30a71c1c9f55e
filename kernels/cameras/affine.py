"""Warp twin of camkernels/cameras/affine.py (kind "affine": every affine camera)."""

import warp as wp

from ._common import STAGE, with_stage


@wp.struct
class Params:
    cam_from_world: wp.mat44d  # rows [R | t]
    a11: wp.float64
    a12: wp.float64
    a22: wp.float64
    x0: wp.float64
    y0: wp.float64


def params(camera) -> Params:
    """The kernel parameters of a numpy camera of this kind."""
    p = with_stage(Params(), camera)
    p.a11, p.a12, p.a22 = camera.K2[0, 0], camera.K2[0, 1], camera.K2[1, 1]
    p.x0, p.y0 = camera.x0[0], camera.x0[1]
    return p


@wp.func
def cam_from_world(p: Params, X: wp.vec4d) -> wp.vec4d:
    """Camera coordinates R X + t."""
    return p.cam_from_world * X


@wp.func
def img_from_cam(p: Params, c: wp.vec4d) -> wp.vec3d:
    """(u, v) = K2 (x, y) + x0, depth z; every depth is imaged."""
    return wp.vec3d(p.a11 * c[0] + p.a12 * c[1] + p.x0, p.a22 * c[1] + p.y0, c[2])


#: Pixel rays: ``Camera.ray_stage``.
RAYS = STAGE
#: Register cap of the one-camera k = 1 point kernel (``kernels/points.py`` ``RENDER1``) on
#: CUDA: full occupancy without spilling (bench/RESULTS.md); other models use the default cap.
RENDER1_MAX_REGISTERS = 32
