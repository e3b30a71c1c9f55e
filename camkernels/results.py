"""The three result types. The numpy reference and the Warp kernels return the same ones: numpy
arrays (read-only), or Warp arrays on the device with ``as_numpy=False``."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any


@dataclass(frozen=True)
class Projection:
    """Per-point projection through a camera (or a batch of M cameras: a leading M on each).

    Attributes:
        uv: (N, 2) float64 continuous image coordinates in pixels (the line camera: (N,)), NaN
            where the model does not image the point; ``uv[m, n]`` is point n through camera m.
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

    ``index[m, y, x, j]`` is the index (in the input cloud, global across chunks) of the j-th
    nearest point covering row y, column x of camera m's image, ``depth[m, y, x, j]`` its float32
    depth; m only for a batch of cameras, j only for k > 1, no y for the line camera.

    Attributes:
        depth: float32, shape (H, W), (H, W, k) for k > 1, with a leading M for a batch of
            cameras; the line camera drops H. ``+inf`` where empty.
        index: int64, same shape; index of the owning point, ``-1`` where empty.
            Along the k axis entries are sorted by (depth32, index), empty slots last.
    """

    depth: Any
    index: Any


@dataclass(frozen=True)
class MeshBuffers:
    """Depth, triangle-id and barycentric buffers of a mesh render.

    ``face[m, y, x]`` is the face seen at the centre of row y, column x of camera m's image,
    ``depth[m, y, x]`` its depth there and ``bary[m, y, x, i]`` the weight of vertex
    ``faces[face][i]``; m only for a batch of cameras, no y for the line camera.

    Attributes:
        depth: float32 ([M,] H, W) (line camera: ([M,] W)), ``+inf`` where empty.
        face: int64, same shape, index of the visible face, ``-1`` where empty.
        bary: float32 ([M,] H, W, 3) (line camera: ([M,] W, 2)): weights of the face's
            vertices, in the order of ``faces[face]``, of the world point seen at the pixel
            centre (perspective-correct); zeros where empty.
    """

    depth: Any
    face: Any
    bary: Any
