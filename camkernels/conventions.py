"""The conventions every part of camkernels follows, written down once (each tested in
``tests/test_conventions.py``).

* World to camera: ``X_cam = R @ X_world + t`` with ``t = -R @ C`` (C the centre); camera axes
  x right, y down, z forward (OpenCV / COLMAP). Names read target-from-source
  (``cam_from_world``, ``img_from_cam``).
* Image coordinates are continuous (u, v) in pixels: pixel (col, row) covers
  ``[col, col + 1) x [row, row + 1)`` and its centre is ``(col + 0.5, row + 0.5)``
  (``PIXEL_CENTER``). OpenCV intrinsics put centres at integers: convert with
  :func:`K_from_opencv` / :func:`K_to_opencv`.
* Depth is in world units, each model's own (README's model table, each model's docstring):
  camera z for the pinhole and the affine models, H&Z depth ``sign(det M) w / (T ||m3||)`` for a
  finite projective camera, distances for the pushbroom and line cameras. Affine cameras see
  negative depths and order them correctly.
* A point is drawn iff its coordinates and projection are finite, the camera model images it
  (see each model), ``near <= depth <= far`` (inclusive) and its float32 depth is finite. With
  ``radius == 0`` it covers the pixel containing its projection, ``(floor(u), floor(v))`` (left
  and top borders inside); with ``radius > 0`` every pixel whose centre is within ``radius``
  pixels, ``(col + 0.5 - u)^2 + (row + 0.5 - v)^2 <= radius^2``. A mesh pixel shows the nearest
  surface hit by the viewing ray (para-perspective: curve) of its centre.
* Ownership: at every pixel the point (triangle) with the smallest ``(depth32, index)`` pair wins,
  where ``depth32`` is the depth rounded to float32: nearest wins, equal float32 depths go to the
  lower index. Depth ``-0.0`` counts as ``+0.0``. Identical on every device, for any chunking
  and any number of CPU threads. The kernels pack the pair into one int64 key
  (``camkernels.kernels.keys``: the order-preserving float32 bits, then the index), whose integer
  order is the ownership order, so partial key buffers (threads, chunks) merge by elementwise
  min and k-buffers keep each pixel's k smallest keys.
* Buffers are row-major: ``buf.index[m, y, x, j]`` (int64) is the index of the j-th nearest point
  covering row y, column x of camera m's image and ``buf.depth[m, y, x, j]`` (float32) its depth,
  sorted along j by ``(depth32, index)``; ``res.face[m, y, x]``, ``res.depth[m, y, x]`` and
  ``res.bary[m, y, x, i]`` the visible face, its depth and the weight of vertex
  ``faces[face][i]``. The m axis is there only for a sequence of cameras, j only for k > 1; the
  line camera has no y (and two weights). Empty: depth ``+inf``, index / face ``-1``, bary 0.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from . import _checks

#: Offset of a pixel's centre from its integer corner, in pixels.
PIXEL_CENTER = 0.5


def K_from_opencv(K: Any) -> np.ndarray:
    """Intrinsics with OpenCV's pixel-centre convention (centres at integers) to camkernels'
    (centres at +0.5): ``cx += 0.5, cy += 0.5``. (3, 3) float64."""
    K = _checks.float_matrix(K, "K", (3, 3)).copy()
    K[0, 2] += PIXEL_CENTER * K[2, 2]
    K[1, 2] += PIXEL_CENTER * K[2, 2]
    return K


def K_to_opencv(K: Any) -> np.ndarray:
    """Inverse of :func:`K_from_opencv`: ``cx -= 0.5, cy -= 0.5``. (3, 3) float64."""
    K = _checks.float_matrix(K, "K", (3, 3)).copy()
    K[0, 2] -= PIXEL_CENTER * K[2, 2]
    K[1, 2] -= PIXEL_CENTER * K[2, 2]
    return K


def pixel_centers(width: int, height: int) -> np.ndarray:
    """Centres of all pixels, row-major: (H * W, 2) float64 ``(col + 0.5, row + 0.5)``."""
    w = _checks.positive_int(width, "width")
    h = _checks.positive_int(height, "height")
    v, u = np.meshgrid(np.arange(h) + PIXEL_CENTER, np.arange(w) + PIXEL_CENTER, indexing="ij")
    return np.column_stack([u.ravel(), v.ravel()])
