"""Warp twin of camkernels/cameras/projective.py for cameras at infinity (kind
"projective_at_infinity"); finite projective cameras render as their pinhole decomposition."""

import warp as wp

from ._common import nan64, ONE, ZERO, RayFamily, with_stage


@wp.struct
class Params:
    cam_from_world: wp.mat44d  # rows P^1, P^2, P^3 and the depth row (d, 0)


def params(camera) -> Params:
    """The kernel parameters of a numpy camera of this kind."""
    return with_stage(Params(), camera)


@wp.func
def cam_from_world(p: Params, X: wp.vec4d) -> wp.vec4d:
    """(x, y, w, depth) = (P X, d . X)."""
    return p.cam_from_world * X


@wp.func
def img_from_cam(p: Params, c: wp.vec4d) -> wp.vec3d:
    """(x / w, y / w, depth); u, v NaN where w = 0."""
    w = c[2]
    if w == wp.float64(0.0):
        return wp.vec3d(nan64(), nan64(), c[3])
    return wp.vec3d(c[0] / w, c[1] / w, c[3])


@wp.struct
class InfRays:
    Qinv: wp.mat44d  # inverse of Q = [P; (d, 0)], which maps (X, 1) to (x, y, w, depth)


def ray_params(camera) -> InfRays:
    """The ray parameters of a camera at infinity (``ProjectiveCamera.ray_inverse``)."""
    p = InfRays()
    p.Qinv = wp.mat44d(camera.ray_inverse())
    return p


@wp.func
def ray_at_infinity(p: InfRays, u: wp.float64, v: wp.float64) -> wp.mat33d:
    """Ray of a camera at infinity: Q^-1 (lam u, lam v, lam, s), lam fixed by the last row."""
    q = p.Qinv
    lam = ONE / ((q[3, 0] * u + q[3, 1] * v) + q[3, 2])
    dlam = -q[3, 3] * lam
    o0 = (q[0, 0] * (lam * u) + q[0, 1] * (lam * v)) + q[0, 2] * lam
    o1 = (q[1, 0] * (lam * u) + q[1, 1] * (lam * v)) + q[1, 2] * lam
    o2 = (q[2, 0] * (lam * u) + q[2, 1] * (lam * v)) + q[2, 2] * lam
    d0 = ((q[0, 0] * (dlam * u) + q[0, 1] * (dlam * v)) + q[0, 2] * dlam) + q[0, 3]
    d1 = ((q[1, 0] * (dlam * u) + q[1, 1] * (dlam * v)) + q[1, 2] * dlam) + q[1, 3]
    d2 = ((q[2, 0] * (dlam * u) + q[2, 1] * (dlam * v)) + q[2, 2] * dlam) + q[2, 3]
    return wp.mat33d(o0, o1, o2, d0, d1, d2, ZERO, ZERO, ZERO)


#: Pixel rays: rational in the pixel (``ProjectiveCamera.rays``), through ``Q^-1``.
RAYS = RayFamily("projective_at_infinity", InfRays, ray_params, ray_at_infinity)
