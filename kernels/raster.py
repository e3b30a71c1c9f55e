"""The mesh rasterizer, for the cameras that image straight lines as straight lines (homogeneous
2D rasterization, exact there).

Algorithm: each vertex goes to ``x = H (X, 1)`` (x, y, w and depth; ``RasterCam.H``); a face's
edge functions are ``E_i(p) = det[x_j; x_k; p]`` for the pixel centre ``p = (u, v, 1)``, its
barycentrics ``b_i = E_i / sum E`` (perspective-correct) and its depth ``sum b_i z_i`` (the exact
ray/plane intersection). E_i is evaluated as the 2D cross product ``q_j x q_k`` of the vertex
images shifted to the pixel, ``q = (x - u w, y - v w)``: q depends on its vertex and the pixel
alone, so every face sharing a vertex sees the same q, and a cross product of two floats
``a d - b c`` has the sign of its exact value or is 0 (rounding is monotonic). Ties (E = 0) are
broken by moving the sample to ``p + (eps, eps^2)`` symbolically, and shared edges have exactly
opposite edge functions, so a closed mesh covers each pixel centre exactly once per layer, also
where vertices fall on pixel centres. The direct form ``E_i = p . (x_j x x_k)`` has large terms
that cancel, so faces around a vertex would see different roundings and leave holes or double
coverage there (tests: a coverage count on every pixel of depth-map meshes seen by their own
camera, and fans around a vertex within 1e-16 to 1e-10 px of a centre).

Faces crossing the camera's principal plane need no clipping: the edge functions and the depth
test handle them. Their box is that of the part in front of the camera (beyond ``near`` when it
is > 0; ``front_box``), a vertex on the principal plane opening the box towards its direction, so
a ground plane passing under the camera does not make each crossing face test the whole image.

Launches and buffers, per (camera, face) ``idx = camera * faces + face`` and per pixel
``camera * H * W + row * W + col``:

1. ``raster_setup``: ``bbox[idx]`` (vec4i: first and last column, first and last row of the
   pixel centres to test) and ``tiles[idx]`` (int64: how many TILE x TILE pixel tiles cover it;
   0: the face draws nothing).
2. ``extra_tiles``: ``extra[idx] = max(tiles - 1, 0)``; the host scans it into ``offsets``
   (exclusive), which numbers every tile beyond a face's first.
3. ``raster_first`` (tile 0 of every face, one thread each) and ``raster_extra`` (the other
   tiles: a fixed grid, ``camkernels.raster.EXTRA_GRID`` threads on a GPU, strides over them and
   reads their total on the device, so nothing waits for the host and a large face never makes
   one thread loop over the image): ``atomic_min`` of each covered pixel's ownership key
   (``keys.py``: depth32 and face, ``EMPTY`` for none) into ``keys``.
4. ``raster_resolve``: each pixel's key decoded into ``depth`` (float32, +inf empty), ``face``
   (int64, -1 empty) and ``bary`` (float32 x 3, recomputed for the owner; zeros empty).

``raster_coverage`` is a brute-force test kernel (faces covering each pixel centre).
"""

import warp as wp

from .keys import EMPTY, ONE, ZERO, depth_key, finite, key_depth, key_index
from .meshmath import cross2, cross3, dot3, vertex

wp.set_module_options({"fuse_fp": False})

#: Pixels of a rasterizer tile's side: one thread tests TILE x TILE pixel centres of a face.
TILE = 8


@wp.struct
class RasterCam:
    H: wp.mat44d     # rows: x, y, w, depth of (X, 1)
    anchor: wp.vec3d  # centre (central) or viewing direction (parallel)
    central: int
    lo: wp.float64    # open depth domain
    hi: wp.float64


@wp.func
def hom(H: wp.mat44d, X: wp.vec3d) -> wp.vec4d:
    """H (X, 1)."""
    return H * wp.vec4d(X[0], X[1], X[2], ONE)


@wp.func
def xyw(x: wp.vec4d) -> wp.vec3d:
    """The homogeneous image part (x, y, w) of a vertex image."""
    return wp.vec3d(x[0], x[1], x[2])


@wp.func
def edge_inside(sg: wp.float64, e: wp.float64, xj: wp.vec4d, xk: wp.vec4d) -> bool:
    """sg e > 0 at the sample moved by (eps, eps^2): the tie rule on edge (j, k), whose
    function's u and v rates are the first two components of x_j x x_k."""
    if e != ZERO:
        return sg * e > ZERO
    c = cross3(xyw(xj), xyw(xk))
    if c[0] != ZERO:
        return sg * c[0] > ZERO
    return sg * c[1] > ZERO


@wp.func
def shifted(x: wp.vec4d, u: wp.float64, v: wp.float64) -> wp.vec2d:
    """A vertex image moved to the pixel (u, v): (x - u w, y - v w)."""
    return wp.vec2d(x[0] - u * x[2], x[1] - v * x[2])


@wp.func
def raster_eval(x0: wp.vec4d, x1: wp.vec4d, x2: wp.vec4d, u: wp.float64, v: wp.float64) -> wp.vec4d:
    """(depth, b0, b1, b2) of the face with vertex images x0, x1, x2 at pixel centre (u, v);
    depth NaN outside."""
    q0 = shifted(x0, u, v)
    q1 = shifted(x1, u, v)
    q2 = shifted(x2, u, v)
    e0 = cross2(q1, q2)
    e1 = cross2(q2, q0)
    e2 = cross2(q0, q1)
    s = (e0 + e1) + e2
    nan = wp.float64(wp.nan)
    if s == ZERO or not finite(s):
        return wp.vec4d(nan, nan, nan, nan)
    sg = ONE
    if s < ZERO:
        sg = -ONE
    if not (edge_inside(sg, e0, x1, x2) and edge_inside(sg, e1, x2, x0) and edge_inside(sg, e2, x0, x1)):
        return wp.vec4d(nan, nan, nan, nan)
    b0 = e0 / s
    b1 = e1 / s
    b2 = e2 / s
    return wp.vec4d((b0 * x0[3] + b1 * x1[3]) + b2 * x2[3], b0, b1, b2)


@wp.func
def faces_forward(cam: RasterCam, X0: wp.vec3d, X1: wp.vec3d, X2: wp.vec3d) -> bool:
    """The outward normal (X1 - X0) x (X2 - X0) faces the camera (viewing direction . n < 0)."""
    n = cross3(X1 - X0, X2 - X0)
    if cam.central != 0:
        return dot3(X0 - cam.anchor, n) < ZERO
    return dot3(cam.anchor, n) < ZERO


@wp.func
def finite_abs(x: wp.float64) -> wp.float64:
    """|x|, or 0 for an infinite x."""
    if finite(x):
        return wp.abs(x)
    return ZERO


@wp.func
def box_point(x: wp.vec3d, box: wp.vec4d) -> wp.vec4d:
    """The box (umin, umax, vmin, vmax) grown by the image (x / w, y / w) of x = (x, y, w)."""
    u = x[0] / x[2]
    v = x[1] / x[2]
    return wp.vec4d(wp.min(box[0], u), wp.max(box[1], u), wp.min(box[2], v), wp.max(box[3], v))


@wp.func
def box_direction(x: wp.float64, y: wp.float64, tx: wp.float64, ty: wp.float64, box: wp.vec4d) -> wp.vec4d:
    """The box opened by a point at infinity in direction (x, y): towards the sign of each
    component, both ways where it is within its rounding tolerance (tx, ty) of 0."""
    inf = wp.float64(wp.inf)
    b = box
    if x > -tx:
        b[1] = inf
    if x < tx:
        b[0] = -inf
    if y > -ty:
        b[3] = inf
    if y < ty:
        b[2] = -inf
    return b


@wp.func
def front_edge(xi: wp.vec4d, xj: wp.vec4d, zc: wp.float64, box: wp.vec4d) -> wp.vec4d:
    """Grow the box by vertex i if it is in front (depth - zc >= 0) and by the point where edge
    (i, j) crosses the depth zc: finite where its w is clearly positive, else a point at
    infinity (zc = 0: the principal plane)."""
    gi = xi[3] - zc
    gj = xj[3] - zc
    b = box
    if gi > ZERO and xi[2] > ZERO:
        b = box_point(xyw(xi), b)
    elif gi >= ZERO:
        b = box_direction(xi[0], xi[1], wp.float64(1e-9) * wp.abs(xi[0]), wp.float64(1e-9) * wp.abs(xi[1]), b)
    if (gi > ZERO and gj < ZERO) or (gi < ZERO and gj > ZERO):
        t = gi / (gi - gj)
        c = xi + t * (xj - xi)
        tw = wp.float64(1e-9) * (wp.abs(xi[2]) + wp.abs(xj[2]))
        if c[2] > tw:
            b = box_point(xyw(c), b)
        else:
            b = box_direction(c[0], c[1], wp.float64(1e-9) * (wp.abs(xi[0]) + wp.abs(xj[0])),
                              wp.float64(1e-9) * (wp.abs(xi[1]) + wp.abs(xj[1])), b)
    return b


@wp.func
def front_box(x0: wp.vec4d, x1: wp.vec4d, x2: wp.vec4d, zc: wp.float64) -> wp.vec4d:
    """Image box (umin, umax, vmin, vmax) of the part of a face crossing a central camera's
    principal plane that lies at depth >= zc (> 0: near; 0: in front); empty: umin > umax."""
    inf = wp.float64(wp.inf)
    b = wp.vec4d(inf, -inf, inf, -inf)
    b = front_edge(x0, x1, zc, b)
    b = front_edge(x1, x2, zc, b)
    b = front_edge(x2, x0, zc, b)
    return b


@wp.kernel(enable_backward=False)
def raster_setup(V: wp.array2d(dtype=wp.float64), F: wp.array2d(dtype=wp.int32),
                 cams: wp.array(dtype=RasterCam), width: int, height: int, near: wp.float64,
                 far: wp.float64, cull: int, t0: int, bbox: wp.array(dtype=wp.vec4i),
                 tiles: wp.array(dtype=wp.int64)):
    """Per (camera, face) t0 + thread: the pixel box to test and its number of tiles."""
    idx = wp.tid() + t0
    nf = F.shape[0]
    ci = idx / nf
    f = idx - ci * nf
    tiles[idx] = wp.int64(0)
    cam = cams[ci]
    X0 = vertex(V, F[f, 0])
    X1 = vertex(V, F[f, 1])
    X2 = vertex(V, F[f, 2])
    if not (finite(X0[0] + X0[1] + X0[2]) and finite(X1[0] + X1[1] + X1[2]) and finite(X2[0] + X2[1] + X2[2])):
        return
    if cull != 0 and not faces_forward(cam, X0, X1, X2):
        return
    x0 = hom(cam.H, X0)
    x1 = hom(cam.H, X1)
    x2 = hom(cam.H, X2)
    zmin = wp.min(wp.min(x0[3], x1[3]), x2[3])
    zmax = wp.max(wp.max(x0[3], x1[3]), x2[3])
    if zmax < near or zmin > far or zmax <= cam.lo or zmin >= cam.hi:
        return  # depth is affine over the face: no point of it can be drawn
    w_pos = x0[2] > ZERO and x1[2] > ZERO and x2[2] > ZERO
    w_neg = x0[2] < ZERO and x1[2] < ZERO and x2[2] < ZERO
    inf = wp.float64(wp.inf)
    box = wp.vec4d(-inf, inf, -inf, inf)  # a face crossing the line at infinity: whole image
    if w_pos or w_neg:
        box = wp.vec4d(inf, -inf, inf, -inf)
        box = box_point(xyw(x0), box)
        box = box_point(xyw(x1), box)
        box = box_point(xyw(x2), box)
    elif cam.central != 0:
        box = front_box(x0, x1, x2, wp.max(near, ZERO))
    umin = box[0]
    umax = box[1]
    vmin = box[2]
    vmax = box[3]
    tol = wp.float64(1e-7) * (ONE + wp.max(finite_abs(umin) + finite_abs(umax), finite_abs(vmin) + finite_abs(vmax)))
    # pixel centres col + 0.5 in [umin, umax], widened by a rounding margin, clamped first
    fc0 = wp.max(wp.ceil(wp.max(umin - tol - wp.float64(0.5), wp.float64(-1.0))), ZERO)
    fc1 = wp.min(wp.floor(wp.min(umax + tol - wp.float64(0.5), wp.float64(width))), wp.float64(width - 1))
    fr0 = wp.max(wp.ceil(wp.max(vmin - tol - wp.float64(0.5), wp.float64(-1.0))), ZERO)
    fr1 = wp.min(wp.floor(wp.min(vmax + tol - wp.float64(0.5), wp.float64(height))), wp.float64(height - 1))
    if not (fc0 <= fc1 and fr0 <= fr1):
        return
    c0 = int(fc0)
    c1 = int(fc1)
    r0 = int(fr0)
    r1 = int(fr1)
    bbox[idx] = wp.vec4i(c0, c1, r0, r1)
    tiles[idx] = wp.int64((c1 - c0 + TILE) / TILE) * wp.int64((r1 - r0 + TILE) / TILE)


@wp.func
def raster_tile(V: wp.array2d(dtype=wp.float64), F: wp.array2d(dtype=wp.int32),
                cams: wp.array(dtype=RasterCam), width: int, height: int, near: wp.float64,
                far: wp.float64, bbox: wp.array(dtype=wp.vec4i), lo: int, t: int,
                keys: wp.array(dtype=wp.int64)):
    """Tile t of (camera, face) lo: atomic_min of (depth32, face) into every pixel it covers."""
    nf = F.shape[0]
    ci = lo / nf
    f = lo - ci * nf
    cam = cams[ci]
    b = bbox[lo]
    ntx = (b[1] - b[0] + TILE) / TILE
    ty = t / ntx
    tx = t - ty * ntx
    cs = b[0] + tx * TILE
    rs = b[2] + ty * TILE
    ce = wp.min(cs + TILE - 1, b[1])
    re = wp.min(rs + TILE - 1, b[3])
    x0 = hom(cam.H, vertex(V, F[f, 0]))
    x1 = hom(cam.H, vertex(V, F[f, 1]))
    x2 = hom(cam.H, vertex(V, F[f, 2]))
    base = ci * height * width
    for row in range(rs, re + 1):
        for col in range(cs, ce + 1):
            r = raster_eval(x0, x1, x2, wp.float64(col) + wp.float64(0.5), wp.float64(row) + wp.float64(0.5))
            d = r[0]
            if d > cam.lo and d < cam.hi and d >= near and d <= far:
                d32 = wp.float32(d)
                if finite(wp.float64(d32)):
                    if d32 == wp.float32(0.0):
                        d32 = wp.float32(0.0)
                    key = depth_key(d32, f)
                    pix = base + row * width + col
                    if key < keys[pix]:
                        wp.atomic_min(keys, pix, key)


@wp.kernel(enable_backward=False)
def raster_first(V: wp.array2d(dtype=wp.float64), F: wp.array2d(dtype=wp.int32),
                 cams: wp.array(dtype=RasterCam), width: int, height: int, near: wp.float64,
                 far: wp.float64, tiles: wp.array(dtype=wp.int64), bbox: wp.array(dtype=wp.vec4i),
                 f0: int, keys: wp.array(dtype=wp.int64)):
    """Tile 0 of (camera, face) f0 + thread, if the face has any: the one-tile face's only."""
    lo = f0 + wp.tid()
    if tiles[lo] != wp.int64(0):
        raster_tile(V, F, cams, width, height, near, far, bbox, lo, 0, keys)


@wp.kernel(enable_backward=False)
def raster_extra(V: wp.array2d(dtype=wp.float64), F: wp.array2d(dtype=wp.int32),
                 cams: wp.array(dtype=RasterCam), width: int, height: int, near: wp.float64,
                 far: wp.float64, offsets: wp.array(dtype=wp.int64), extra: wp.array(dtype=wp.int64),
                 bbox: wp.array(dtype=wp.vec4i), unit0: wp.int64, stride: wp.int64,
                 keys: wp.array(dtype=wp.int64)):
    """The tiles beyond the first, numbered by ``offsets`` (the exclusive scan of ``extra``, the
    per-face counts): thread i takes units unit0 + i, + stride, ... below their total, which is
    read here, so the host need not wait for it; a binary search finds each unit's face."""
    last = offsets.shape[0] - 1
    stop = offsets[last] + extra[last]
    unit = unit0 + wp.int64(wp.tid())
    while unit < stop:
        lo = int(0)
        hi = last
        while lo < hi:  # the last (camera, face) whose first extra tile is <= unit
            mid = (lo + hi + 1) / 2
            if offsets[mid] <= unit:
                lo = mid
            else:
                hi = mid - 1
        raster_tile(V, F, cams, width, height, near, far, bbox, lo, int(unit - offsets[lo]) + 1, keys)
        unit += stride


@wp.kernel(enable_backward=False)
def extra_tiles(tiles: wp.array(dtype=wp.int64), extra: wp.array(dtype=wp.int64)):
    """Tiles beyond the first of each (camera, face)."""
    i = wp.tid()
    extra[i] = wp.max(tiles[i] - wp.int64(1), wp.int64(0))


@wp.kernel(enable_backward=False)
def raster_resolve(V: wp.array2d(dtype=wp.float64), F: wp.array2d(dtype=wp.int32),
                   cams: wp.array(dtype=RasterCam), width: int, height: int, t0: int,
                   keys: wp.array(dtype=wp.int64), depth: wp.array(dtype=wp.float32),
                   face: wp.array(dtype=wp.int64), bary: wp.array2d(dtype=wp.float32)):
    """Decode pixel t0 + thread's key; recompute the owner's barycentrics (raster formula)."""
    i = wp.tid() + t0
    key = keys[i]
    if key == EMPTY:
        depth[i] = wp.float32(wp.inf)
        face[i] = wp.int64(-1)
        for j in range(3):
            bary[i, j] = wp.float32(0.0)
        return
    f = int(key_index(key))
    hw = height * width
    ci = i / hw
    pix = i - ci * hw
    row = pix / width
    col = pix - row * width
    cam = cams[ci]
    r = raster_eval(hom(cam.H, vertex(V, F[f, 0])), hom(cam.H, vertex(V, F[f, 1])),
                    hom(cam.H, vertex(V, F[f, 2])), wp.float64(col) + wp.float64(0.5),
                    wp.float64(row) + wp.float64(0.5))
    depth[i] = key_depth(key)
    face[i] = wp.int64(f)
    bary[i, 0] = wp.float32(r[1])
    bary[i, 1] = wp.float32(r[2])
    bary[i, 2] = wp.float32(r[3])


@wp.kernel(enable_backward=False)
def raster_coverage(V: wp.array2d(dtype=wp.float64), F: wp.array2d(dtype=wp.int32),
                    cam: RasterCam, width: int, height: int, count: wp.array2d(dtype=wp.int32)):
    """Per pixel centre, how many faces the raster test puts it in, front faces (outward normal
    towards the camera) in column 0 and back faces in column 1, depth clipping ignored. Along a
    ray through a closed mesh the two are equal, and for a convex one both are 1 inside the
    silhouette: cracks or double ownership break that (brute force over faces: a test kernel)."""
    i = wp.tid()
    row = i / width
    col = i - row * width
    u = wp.float64(col) + wp.float64(0.5)
    v = wp.float64(row) + wp.float64(0.5)
    front = int(0)
    back = int(0)
    for f in range(F.shape[0]):
        X0 = vertex(V, F[f, 0])
        X1 = vertex(V, F[f, 1])
        X2 = vertex(V, F[f, 2])
        r = raster_eval(hom(cam.H, X0), hom(cam.H, X1), hom(cam.H, X2), u, v)
        if r[0] > cam.lo and r[0] < cam.hi:
            if faces_forward(cam, X0, X1, X2):
                front += 1
            else:
                back += 1
    count[i, 0] = front
    count[i, 1] = back
