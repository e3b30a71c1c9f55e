"""Argument handling shared by ``camkernels.reference`` and the Warp-backed public API, so both
accept and reject exactly the same inputs."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from . import _checks
from .cameras.base import Camera

#: Largest k of a k-nearest point buffer.
MAX_K = 64


@dataclass(frozen=True)
class RenderArgs:
    cameras: tuple[Camera, ...]
    batched: bool
    width: int
    height: int  # 1 for the line camera
    radius: float
    k: int
    near: float
    far: float

    @property
    def line(self) -> bool:
        return self.cameras[0].image_dim == 1

    def shape(self, with_k: bool = True) -> tuple[int, ...]:
        """Output buffer shape: ([M,] [H,] W[, k])."""
        s: tuple[int, ...] = (self.width,) if self.line else (self.height, self.width)
        if self.batched:
            s = (len(self.cameras),) + s
        if with_k and self.k > 1:
            s = s + (self.k,)
        return s


def cameras_arg(camera: Any) -> tuple[tuple[Camera, ...], bool]:
    """A camera or a non-empty sequence of cameras of one model."""
    if isinstance(camera, Camera):
        return (camera,), False
    if isinstance(camera, (list, tuple)):
        cams = tuple(camera)
        if not cams:
            raise ValueError("camera must be a camera or a non-empty sequence of cameras, got []")
        for i, c in enumerate(cams):
            if not isinstance(c, Camera):
                raise TypeError(f"camera[{i}] must be a camera model, got {type(c).__name__}")
        kinds = {(type(c).__name__, c.kind) for c in cams}
        if len({c.kind for c in cams}) != 1:
            raise ValueError(f"a batch of cameras must share one model, got {sorted(kinds)}")
        return cams, True
    raise TypeError(f"camera must be a camera model or a sequence of them, got {type(camera).__name__}")


def render_args(camera: Any, width: Any, height: Any, *, radius: Any = 0.0, k: Any = 1,
                near: Any = None, far: Any = None) -> RenderArgs:
    cams, batched = cameras_arg(camera)
    w = _checks.positive_int(width, "width")
    if cams[0].image_dim == 1:
        if height not in (None, 1):
            h = _checks.positive_int(height, "height")
            raise ValueError(f"a line camera renders a 1D image: height must be None or 1, got {h}")
        h = 1
    else:
        h = _checks.positive_int(height, "height")
    if w * h > 2**31 - 1:
        raise ValueError(f"width * height must be < 2**31, got {w} * {h}")
    kk = _checks.positive_int(k, "k", maximum=MAX_K)
    lo, hi = _checks.near_far(near, far)
    return RenderArgs(cams, batched, w, h, _checks.radius(radius), kk, lo, hi)


def points_for(points: Any, camera: Camera) -> np.ndarray:
    """World points as an (N, world_dim) float32/float64 numpy array."""
    return _checks.points_array(points, "points", camera.world_dim)

