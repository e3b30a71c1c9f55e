"""Per-pixel attributes of mesh buffers: one thread per pixel interpolates a per-vertex attribute
with the pixel's barycentrics (``camkernels/attributes.py`` is the host side).

Buffers: ``face`` (P,) int64 (-1 empty), ``bary`` (P, nb) float32, the faces (F, nb) int32, the
attribute (V, C) float32; the output (P, C) float32 holds ``fill`` where the pixel is empty.
"""

import warp as wp

wp.set_module_options({"fuse_fp": False})


@wp.kernel(enable_backward=False)
def interpolate(face: wp.array(dtype=wp.int64), bary: wp.array2d(dtype=wp.float32),
                faces: wp.array2d(dtype=wp.int32), attr: wp.array2d(dtype=wp.float32),
                fill: wp.array(dtype=wp.float32), out: wp.array2d(dtype=wp.float32)):
    """out[i] = sum_j bary[i, j] attr[faces[face[i], j]] (j in vertex order), or fill."""
    i = wp.tid()
    f = face[i]
    for c in range(attr.shape[1]):
        if f < wp.int64(0):
            out[i, c] = fill[c]
        else:
            acc = wp.float32(0.0)
            for j in range(faces.shape[1]):
                acc = acc + bary[i, j] * attr[faces[int(f), j], c]
            out[i, c] = acc
