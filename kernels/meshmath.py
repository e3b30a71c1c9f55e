"""Small Warp functions shared by the mesh kernels (``raster``, ``raycast``, ``raycast_filtered``,
``curvecast``): float64 vector products, the reference's watertight ray / triangle test, the
ownership keys and buffer writes, the casters' thread tiles and ray set-up.

Every function evaluates its float64 operations one at a time in the order written (the modules
that compile them set ``fuse_fp`` off), so CPU, CUDA and the numpy reference agree bit for bit.
"""

import warp as wp

from .keys import EMPTY, ONE, ZERO, depth_key, finite, key_depth, key_index


@wp.func
def dot3(a: wp.vec3d, b: wp.vec3d) -> wp.float64:
    """(a0 b0 + a1 b1) + a2 b2."""
    return (a[0] * b[0] + a[1] * b[1]) + a[2] * b[2]


@wp.func
def cross3(a: wp.vec3d, b: wp.vec3d) -> wp.vec3d:
    """a x b, component by component."""
    return wp.vec3d(a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


@wp.func
def cross2(a: wp.vec2d, b: wp.vec2d) -> wp.float64:
    """a0 b1 - a1 b0."""
    return a[0] * b[1] - a[1] * b[0]


@wp.func
def vertex(V: wp.array2d(dtype=wp.float64), i: int) -> wp.vec3d:
    """Vertex i as a 3-vector (2D vertices get z = 0)."""
    if V.shape[1] == 2:
        return wp.vec3d(V[i, 0], V[i, 1], ZERO)
    return wp.vec3d(V[i, 0], V[i, 1], V[i, 2])


# --- the watertight ray / triangle test (Woop, Benthin, Wald 2013), as in the reference --------

@wp.func
def dominant_axis(D: wp.vec3d) -> int:
    """The axis of D's largest magnitude (the first of equal ones)."""
    k = int(0)
    m = wp.abs(D[0])
    if wp.abs(D[1]) > m:
        k = 1
        m = wp.abs(D[1])
    if wp.abs(D[2]) > m:
        k = 2
    return k


@wp.func
def cycled(A: wp.vec3d, kz: int) -> wp.vec3d:
    """(A[kx], A[ky], A[kz]) with kx, ky the axes after kz (constant indices: no local memory)."""
    if kz == 0:
        return wp.vec3d(A[1], A[2], A[0])
    if kz == 1:
        return wp.vec3d(A[2], A[0], A[1])
    return A


@wp.func
def sheared(A: wp.vec3d, sx: wp.float64, sy: wp.float64) -> wp.vec2d:
    """A cycled vertex (relative to the ray origin) sheared so that the ray runs along its z."""
    return wp.vec2d(A[0] - sx * A[2], A[1] - sy * A[2])


@wp.func
def hit_triangle(O: wp.vec3d, D: wp.vec3d, X0: wp.vec3d, X1: wp.vec3d, X2: wp.vec3d,
                 cull: int) -> wp.vec4d:
    """Watertight ray / triangle as in the reference: (depth, b0, b1, b2), depth NaN if no hit.
    Its edge functions are 2D cross products of per-vertex sheared values, so faces sharing a
    vertex or an edge see the same numbers."""
    nan = wp.float64(wp.nan)
    miss = wp.vec4d(nan, nan, nan, nan)
    if cull != 0:  # first, so that the vertices and D need not stay live through the test
        if not (dot3(D, cross3(X1 - X0, X2 - X0)) < ZERO):
            return miss
    kz = dominant_axis(D)
    d = cycled(D, kz)
    rz = ONE / d[2]
    sx = d[0] * rz
    sy = d[1] * rz
    A = cycled(X0 - O, kz)
    B = cycled(X1 - O, kz)
    C = cycled(X2 - O, kz)
    a = sheared(A, sx, sy)
    b = sheared(B, sx, sy)
    c = sheared(C, sx, sy)
    U = cross2(c, b)
    V = cross2(a, c)
    W = cross2(b, a)
    if not ((U >= ZERO and V >= ZERO and W >= ZERO) or (U <= ZERO and V <= ZERO and W <= ZERO)):
        return miss
    det = (U + V) + W
    if det == ZERO:
        return miss
    T = (U * A[2] + V * B[2]) + W * C[2]
    inv = ONE / det
    b0 = U * inv
    b1 = V * inv
    b2 = W * inv
    s = (T * inv) * rz
    if not finite(inv):  # |det| below 1 / DBL_MAX: divide instead
        b0 = U / det
        b1 = V / det
        b2 = W / det
        s = (T / det) * rz
    if not finite(s):
        return miss
    return wp.vec4d(s, b0, b1, b2)


# --- ownership keys and the output buffers --------------------------------------------------

@wp.func
def accept(s: wp.float64, lo: wp.float64, hi: wp.float64, near: wp.float64, far: wp.float64) -> bool:
    """Depth s inside the model's open domain (lo, hi) and the closed clip range [near, far]."""
    return s > lo and s < hi and s >= near and s <= far


@wp.func
def hit_key(s: wp.float64, f: int) -> wp.int64:
    """The ownership key of face f at depth s (EMPTY when the float32 depth overflows)."""
    d32 = wp.float32(s)
    if not finite(wp.float64(d32)):
        return EMPTY
    if d32 == wp.float32(0.0):
        d32 = wp.float32(0.0)
    return depth_key(d32, f)


@wp.func
def write_hit(i: int, best: wp.int64, bb: wp.vec3d, depth: wp.array(dtype=wp.float32),
              face: wp.array(dtype=wp.int64), bary: wp.array2d(dtype=wp.float32)):
    """Write pixel i's owner (key ``best``, barycentrics ``bb``), or the empty values."""
    if best == EMPTY:
        depth[i] = wp.float32(wp.inf)
        face[i] = wp.int64(-1)
        for j in range(bary.shape[1]):
            bary[i, j] = wp.float32(0.0)
        return
    depth[i] = key_depth(best)
    face[i] = key_index(best)
    for j in range(bary.shape[1]):
        bary[i, j] = wp.float32(bb[j])


# --- the casters' pixels and rays -----------------------------------------------------------

@wp.func
def tile_pixel(t: int, tiles: wp.vec4i, width: int, height: int) -> wp.vec3i:
    """(camera, row, col) of thread t: pixel t % (tw th) of tile t / (tw th) of its camera
    (``tiles`` = tw, th, tiles a row, threads a camera); row and col -1 beyond the image."""
    ci = t / tiles[3]
    j = t - ci * tiles[3]
    tn = tiles[0] * tiles[1]
    tile = j / tn
    o = j - tile * tn
    ty = tile / tiles[2]
    row = ty * tiles[1] + o / tiles[0]
    col = (tile - ty * tiles[2]) * tiles[0] + o - (o / tiles[0]) * tiles[0]
    if row >= height or col >= width:
        return wp.vec3i(ci, -1, -1)
    return wp.vec3i(ci, row, col)


def make_pixel_ray(ray, Params):
    """The Warp function (cam, col, row) -> (origin, direction) of a pixel centre's ray for the
    ray family ``ray`` (parameters ``Params``; ``kernels/cameras/_common.py`` ``RayFamily``)."""
    @wp.func
    def pixel_ray(cam: Params, col: int, row: int):
        """Origin and direction of the ray of pixel centre (col + 0.5, row + 0.5)."""
        rd = ray(cam, wp.float64(col) + wp.float64(0.5), wp.float64(row) + wp.float64(0.5))
        return wp.vec3d(rd[0, 0], rd[0, 1], rd[0, 2]), wp.vec3d(rd[1, 0], rd[1, 1], rd[1, 2])

    return pixel_ray


@wp.func
def clip_to_box(O: wp.vec3d, D: wp.vec3d, s0: wp.float64, s1: wp.float64, box_lo: wp.vec3d,
                box_hi: wp.vec3d) -> wp.vec2d:
    """The depth span (s0, s1) of ray O + s D cut to its passage through the box (empty: s0 > s1;
    the box is padded, so a reciprocal's rounding does not matter, where it is finite)."""
    for k in range(3):
        if D[k] != ZERO:
            r = ONE / D[k]
            ta = (box_lo[k] - O[k]) * r
            tb = (box_hi[k] - O[k]) * r
            if not finite(r):
                ta = (box_lo[k] - O[k]) / D[k]
                tb = (box_hi[k] - O[k]) / D[k]
            s0 = wp.max(s0, wp.min(ta, tb))
            s1 = wp.min(s1, wp.max(ta, tb))
        elif O[k] < box_lo[k] or O[k] > box_hi[k]:
            s1 = s0 - ONE
    return wp.vec2d(s0, s1)


@wp.func
def clipped_span(O: wp.vec3d, D: wp.vec3d, s0: wp.float64, s1: wp.float64, box_lo: wp.vec3d,
                 box_hi: wp.vec3d):
    """(s0, s1, cast): the depth span (s0, s1) of ray O + s D cut to the box, and whether the ray
    is cast at all (finite origin, a finite non-zero direction, a non-empty span)."""
    seg = clip_to_box(O, D, s0, s1, box_lo, box_hi)
    m = wp.max(wp.max(wp.abs(D[0]), wp.abs(D[1])), wp.abs(D[2]))
    return seg[0], seg[1], finite(O[0] + O[1] + O[2] + m) and m > ZERO and seg[0] <= seg[1]


@wp.func
def divided(D: wp.vec3d, d: wp.float64) -> wp.vec3d:
    """D / d as D times the reciprocal of d (one division, not three), or divided where the
    reciprocal is not finite."""
    r = ONE / d
    if finite(r):
        return D * r
    return D / d


@wp.func
def ray_length(D: wp.vec3d) -> wp.float64:
    """|D| without overflow or underflow (the largest component times the unit vector's length)."""
    m = wp.max(wp.max(wp.abs(D[0]), wp.abs(D[1])), wp.abs(D[2]))
    return m * wp.length(divided(D, m))
