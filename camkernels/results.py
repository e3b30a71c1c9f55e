"""The three result types. The numpy reference and the Warp kernels return the same ones."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any


@dataclass(frozen=True)
class Projection:
    """Per-point projection through a camera.

    Attributes:
        uv: (N, 2) float64 continuous image coordinates in pixels (the line camera: (N,)).
        depth: (N,) float64 depth in the camera model's depth definition (world units).
        valid: (N,) bool: the coordinates are finite and the model images the point
            (in front of a perspective camera, inside the para-perspective domain, ...)
            and, when near/far were given, ``near <= depth <= far``.
    """

    uv: Any
    depth: Any
    valid: Any


@dataclass(frozen=True)
class PointBuffers:
    """Depth and index buffers of a point render.

    Attributes:
        depth: float32, shape (H, W), (H, W, k) for k > 1, with a leading M for a batch of
            cameras; the line camera drops H. ``+inf`` where empty.
        index: int64, same shape; index of the owning point, ``-1`` where empty.
            Along the k axis entries are sorted by (depth, index).
    """

    depth: Any
    index: Any


@dataclass(frozen=True)
class MeshBuffers:
    """Depth, triangle-id and barycentric buffers of a mesh render.

    Attributes:
        depth: float32 (H, W) (line camera: (W,)), ``+inf`` where empty.
        face: int64, same shape, index of the visible face, ``-1`` where empty.
        bary: float32 (H, W, 3) (line camera: (W, 2)): weights of the face's vertices, in
            the order of ``faces[face]``, of the world point seen at the pixel centre
            (perspective-correct); zeros where empty.
    """

    depth: Any
    face: Any
    bary: Any
