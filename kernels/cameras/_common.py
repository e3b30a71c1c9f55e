"""Pieces shared by the Warp camera twins."""

import numpy as np
import warp as wp

NAN = wp.constant(wp.float64(np.nan))


def mat44(A: np.ndarray, columns: tuple[int, ...] | None = None) -> wp.mat44d:
    """Embed an (m, n) linear stage into a 4x4 float64 matrix acting on (X, Y, Z, 1).

    ``columns`` names the column of the 4x4 each of A's columns goes to (the line camera's
    (x, y, 1) go to 0, 1, 3)."""
    out = np.zeros((4, 4))
    cols = range(A.shape[1]) if columns is None else columns
    for j, c in enumerate(cols):
        out[: A.shape[0], c] = A[:, j]
    return wp.mat44d(out)
