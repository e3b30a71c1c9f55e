"""Pieces shared by the Warp camera twins: the 4x4 embedding of a linear stage and the ray
families the ray casters are generated for."""

from dataclasses import dataclass
from typing import Any, Callable

import numpy as np
import warp as wp

from ..keys import ONE, ZERO

_QNAN_BITS = wp.constant(wp.int64(0x7FF8000000000000))


@wp.func
def nan64() -> wp.float64:
    """numpy's NaN (the positive quiet NaN) on every device: Warp's ``NAN`` literal has its sign
    bit set in CUDA builds, so the twins' "not imaged" uv would differ from numpy's in the bits."""
    return wp.cast(_QNAN_BITS, wp.float64)


def mat44(A: np.ndarray, columns: tuple[int, ...] | None = None) -> wp.mat44d:
    """Embed an (m, n) linear stage into a 4x4 float64 matrix acting on (X, Y, Z, 1).

    ``columns`` names the column of the 4x4 each of A's columns goes to (the line camera's
    (x, y, 1) go to 0, 1, 3)."""
    out = np.zeros((4, 4))
    cols = range(A.shape[1]) if columns is None else columns
    for j, c in enumerate(cols):
        out[: A.shape[0], c] = A[:, j]
    return wp.mat44d(out)


def with_stage(p: Any, camera, columns: tuple[int, ...] | None = None) -> Any:
    """``p`` (a twin's ``Params``) with its ``cam_from_world`` field set to the camera's
    ``linear_stage`` as a 4x4 (``mat44``); returns p."""
    p.cam_from_world = mat44(camera.linear_stage(), columns)
    return p


@dataclass(frozen=True)
class RayFamily:
    """How the ray casters get a model's pixel rays: ``Params`` (a ``wp.struct``), ``params``
    (camera -> Params) and the ``@wp.func`` ``ray(p, u, v) -> mat33d`` whose rows are the origin
    and the direction of pixel (u, v)'s ray (depth grows at rate 1 along it; third row unused).
    Models that share a family share the casters' kernels.

    ``table`` (optional): a kernel ``(p, width, t0, dirs)`` writing pixel centre t0 + thread's
    camera-frame ray direction of a width x (len(dirs) / width) image (row-major), the same numbers ``ray`` computes; the
    host then hands ``ray`` the table in ``p.dirs`` (``camkernels.raycast.ray_params``) so that a
    costly inverse runs once per intrinsics and image size, not per pixel and launch."""

    name: str
    Params: Any
    params: Callable[[Any], Any]
    ray: Any
    table: Any = None


@wp.struct
class RayStage:
    Ao: wp.mat33d  # origin = Ao (u, v, 1)
    Ad: wp.mat33d  # direction = Ad (u, v, 1), unit depth rate


def stage_params(camera) -> RayStage:
    """The ray stage ``Camera.ray_stage()`` as 3x3 matrices on (u, v, 1): a 1D image's (u, 1)
    columns go to u and 1 (v's column zero), 2D worlds get a zero z row."""
    Ao, Ad = camera.ray_stage()
    p = RayStage()
    if camera.image_dim == 1:
        Ao = np.vstack([np.column_stack([Ao[:, 0], np.zeros(2), Ao[:, 1]]), np.zeros(3)])
        Ad = np.vstack([np.column_stack([Ad[:, 0], np.zeros(2), Ad[:, 1]]), np.zeros(3)])
    p.Ao = wp.mat33d(Ao)
    p.Ad = wp.mat33d(Ad)
    return p


@wp.func
def ray_from_stage(p: RayStage, u: wp.float64, v: wp.float64) -> wp.mat33d:
    """Rows: origin and direction of the ray of pixel (u, v) (third row unused)."""
    q = wp.vec3d(u, v, ONE)
    o = p.Ao * q
    d = p.Ad * q
    return wp.mat33d(o[0], o[1], o[2], d[0], d[1], d[2], ZERO, ZERO, ZERO)


#: Rays affine in the pixel (``Camera.ray_stage``).
STAGE = RayFamily("stage", RayStage, stage_params, ray_from_stage)
