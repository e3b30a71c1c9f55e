"""The conventions every part of camkernels follows, written down once.

* World to camera: ``X_cam = R @ X_world + t`` with ``t = -R @ C`` (C the centre); camera axes
  x right, y down, z forward (OpenCV / COLMAP).
* Image coordinates are continuous (u, v) in pixels: pixel (col, row) covers
  ``[col, col + 1) x [row, row + 1)`` and its centre is ``(col + 0.5, row + 0.5)``
  (``PIXEL_CENTER``). OpenCV intrinsics put centres at integers: convert with
  :func:`K_from_opencv` / :func:`K_to_opencv`.
* Buffers are row-major (H, W) (the line camera: (W,)); ``depth`` float32, ``+inf`` where empty;
  ``index`` / ``face`` int64, ``-1`` where empty.
* Ownership: at every pixel the point (triangle) with the smallest ``(depth32, index)`` pair wins,
  where ``depth32`` is the depth rounded to float32: nearest wins, equal float32 depths go to the
  lower index. Depth ``-0.0`` counts as ``+0.0``. Identical on every device.
* A point is drawn iff its coordinates and projection are finite, the camera model images it
  (see each model), ``near <= depth <= far`` and its float32 depth is finite.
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
