"""Warp mesh kernels: a rasterizer for the cameras that image lines as lines, and ray / curve
casters on a BVH for every camera, all writing depth, face and barycentric buffers.

Rasterizer (homogeneous 2D rasterization): each vertex goes to ``x = H (X, 1)`` (x, y, w and
depth); a face's edge functions are ``E_i(p) = det[x_j; x_k; p]`` for the pixel centre
``p = (u, v, 1)``, its barycentrics ``b_i = E_i / sum E`` (perspective-correct) and its depth
``sum b_i z_i`` (the exact ray/plane intersection). No near-plane clipping is needed. E_i is
evaluated as the 2D cross product ``q_j x q_k`` of the vertex images shifted to the pixel,
``q = (x - u w, y - v w)``: q depends on its vertex and the pixel alone, so every face sharing a
vertex sees the same q, and a cross product of two floats ``a d - b c`` has the sign of its
exact value or is 0 (rounding is monotonic). Ties (E = 0) are broken by moving the sample to
``p + (eps, eps^2)`` symbolically, and shared edges have exactly opposite edge functions, so a
closed mesh covers each pixel centre exactly once per layer, also where vertices fall on pixel
centres. Work is split in 8x8-pixel tiles of each face's bounding box, one thread per tile.

Ray casters: a float32 BVH over slightly enlarged face boxes finds the candidates; each is tested
with the reference's float64 watertight ray/triangle test (Woop, Benthin, Wald 2013: edge
functions are 2D cross products of per-vertex sheared values, so faces sharing a vertex or an
edge see the same numbers), written out in the same order, on its float64 vertices
packed in one row per BVH item, and the smallest (depth32, face) wins; the traversal limit
shrinks as hits are found. The filtered caster (triangle meshes, every device) traverses in float32
only, nearest child first, testing each candidate in float32 (Moeller-Trumbore) with a rigorous
bound on its error from the exact value: a triangle it rejects is one the float64 test rejects
(but where the float64 test's rounding is itself decisive, in pixels the reference marks
ambiguous). It runs in two launches: the float32 traversal alone writes each pixel's at most two
possible hits into ``face`` (a pixel with more is traversed again with FILTER_SLOTS slots, held
in its depth and barycentric buffers too); a second launch tests them in float64 and writes the
buffers, and traverses the rare pixels with still more exactly. The float32 launch thus holds no
float64 state and runs at a low register cap, and the second one has little to do.
"""

import warp as wp

from .cameras import paraperspective as kpara
from .keys import EMPTY, ONE, ZERO, depth_key, finite, key_depth, key_index

wp.set_module_options({"fuse_fp": False})

TILE = 8


@wp.struct
class RasterCam:
    H: wp.mat44d     # rows: x, y, w, depth of (X, 1)
    anchor: wp.vec3d  # centre (central) or viewing direction (parallel)
    central: int
    lo: wp.float64    # open depth domain
    hi: wp.float64


@wp.struct
class RayStage:
    Ao: wp.mat33d  # origin = Ao (u, v, 1)
    Ad: wp.mat33d  # direction = Ad (u, v, 1), unit depth rate


@wp.struct
class InfRays:
    Qinv: wp.mat44d  # inverse of [P; (d, 0)] of a camera at infinity


@wp.func
def dot3(a: wp.vec3d, b: wp.vec3d) -> wp.float64:
    """(a0 b0 + a1 b1) + a2 b2."""
    return (a[0] * b[0] + a[1] * b[1]) + a[2] * b[2]


@wp.func
def cross3(a: wp.vec3d, b: wp.vec3d) -> wp.vec3d:
    """a x b, component by component."""
    return wp.vec3d(a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


@wp.func
def vertex(V: wp.array2d(dtype=wp.float64), i: int) -> wp.vec3d:
    """Vertex i as a 3-vector (2D vertices get z = 0)."""
    if V.shape[1] == 2:
        return wp.vec3d(V[i, 0], V[i, 1], ZERO)
    return wp.vec3d(V[i, 0], V[i, 1], V[i, 2])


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
def cross2(a: wp.vec2d, b: wp.vec2d) -> wp.float64:
    """a0 b1 - a1 b0."""
    return a[0] * b[1] - a[1] * b[0]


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


# --- ray and curve casters ------------------------------------------------------------------

@wp.func
def ray_from_stage(p: RayStage, u: wp.float64, v: wp.float64) -> wp.mat33d:
    """Rows: origin and direction of the ray of pixel (u, v) (third row unused)."""
    q = wp.vec3d(u, v, ONE)
    o = p.Ao * q
    d = p.Ad * q
    return wp.mat33d(o[0], o[1], o[2], d[0], d[1], d[2], ZERO, ZERO, ZERO)


@wp.func
def ray_at_infinity(p: InfRays, u: wp.float64, v: wp.float64) -> wp.mat33d:
    """Ray of a camera at infinity: Q^-1 (lam u, lam v, lam, s), lam fixed by the last row."""
    q = p.Qinv
    lam = ONE / ((q[3, 0] * u + q[3, 1] * v) + q[3, 2])
    dlam = -q[3, 3] * lam
    o0 = (q[0, 0] * (lam * u) + q[0, 1] * (lam * v)) + q[0, 2] * lam
    o1 = (q[1, 0] * (lam * u) + q[1, 1] * (lam * v)) + q[1, 2] * lam
    o2 = (q[2, 0] * (lam * u) + q[2, 1] * (lam * v)) + q[2, 2] * lam
    d0 = ((q[0, 0] * (dlam * u) + q[0, 1] * (dlam * v)) + q[0, 2] * dlam) + q[0, 3]
    d1 = ((q[1, 0] * (dlam * u) + q[1, 1] * (dlam * v)) + q[1, 2] * dlam) + q[1, 3]
    d2 = ((q[2, 0] * (dlam * u) + q[2, 1] * (dlam * v)) + q[2, 2] * dlam) + q[2, 3]
    return wp.mat33d(o0, o1, o2, d0, d1, d2, ZERO, ZERO, ZERO)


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
    """Watertight ray / triangle (Woop, Benthin, Wald 2013) as in the reference: (depth, b0,
    b1, b2), depth NaN if no hit."""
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


@wp.func
def hit_segment(O: wp.vec3d, D: wp.vec3d, X0: wp.vec3d, X1: wp.vec3d, cull: int) -> wp.vec4d:
    """Watertight 2D ray / segment as in the reference: (depth, b0, b1, 0), depth NaN if no hit."""
    nan = wp.float64(wp.nan)
    miss = wp.vec4d(nan, nan, nan, nan)
    r0 = wp.vec2d(X0[0] - O[0], X0[1] - O[1])
    r1 = wp.vec2d(X1[0] - O[0], X1[1] - O[1])
    d = wp.vec2d(D[0], D[1])
    g0 = cross2(d, r0)
    g1 = cross2(d, r1)
    den = g1 - g0
    s = cross2(r0, r1) / den
    if den == ZERO or not finite(s):
        return miss
    if cull != 0:
        if not (D[0] * (X1[1] - X0[1]) - D[1] * (X1[0] - X0[0]) < ZERO):
            return miss
    b0 = g1 / den
    b1 = -(g0 / den)
    if not (b0 >= ZERO and b1 >= ZERO):
        return miss
    return wp.vec4d(s, b0, b1, ZERO)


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
def row_hit(O: wp.vec3d, D: wp.vec3d, rows: wp.array2d(dtype=wp.float64), r: int, cull: int) -> wp.vec4d:
    """Ray / primitive test of packed row r: a triangle (X0, X1, X2), or a 2D segment (X0, X1)."""
    if rows.shape[1] == 4:
        return hit_segment(O, D, wp.vec3d(rows[r, 0], rows[r, 1], ZERO),
                           wp.vec3d(rows[r, 2], rows[r, 3], ZERO), cull)
    return hit_triangle(O, D, wp.vec3d(rows[r, 0], rows[r, 1], rows[r, 2]),
                        wp.vec3d(rows[r, 3], rows[r, 4], rows[r, 5]),
                        wp.vec3d(rows[r, 6], rows[r, 7], rows[r, 8]), cull)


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


def _pixel_ray(ray, Params):
    """The Warp function (cam, col, row) -> (origin, direction) of a pixel centre's ray for the
    ray family ``ray`` (parameters ``Params``)."""
    @wp.func
    def pixel_ray(cam: Params, col: int, row: int):
        """Origin and direction of the ray of pixel centre (col + 0.5, row + 0.5)."""
        rd = ray(cam, wp.float64(col) + wp.float64(0.5), wp.float64(row) + wp.float64(0.5))
        return wp.vec3d(rd[0, 0], rd[0, 1], rd[0, 2]), wp.vec3d(rd[1, 0], rd[1, 1], rd[1, 2])

    return pixel_ray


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


@wp.func
def exact_cast(O: wp.vec3d, D: wp.vec3d, rows: wp.array2d(dtype=wp.float64), items: wp.array(dtype=wp.int32),
               bvh: wp.uint64, s0: wp.float64, s1: wp.float64, centre: wp.vec3d, near: wp.float64,
               far: wp.float64, lo: wp.float64, hi: wp.float64, cull: int, limit: wp.float32):
    """(key, item) of the nearest exact hit of ray O + s D, s in (s0, s1), traversing the BVH in
    float32 from the start point O + s0 D within ``limit`` along the unit direction (item -1: none)."""
    # relative to the centre (as the BVH's boxes), in distance (depth times nd = |D|)
    start = (O + s0 * D) - centre
    nd = ray_length(D)
    margin = wp.float64(1e-5) * (ONE + wp.abs(s0) + wp.abs(s1))
    maxd = wp.min(wp.float32(((s1 - s0) + margin) * nd), limit)
    query = wp.bvh_query_ray(bvh, wp.vec3f(wp.float32(start[0]), wp.float32(start[1]), wp.float32(start[2])),
                             wp.vec3f(wp.float32(D[0] / nd), wp.float32(D[1] / nd), wp.float32(D[2] / nd)))
    best = EMPTY
    won = int(-1)
    item = int(0)
    while wp.bvh_query_next(query, item, maxd):
        h = row_hit(O, D, rows, item, cull)
        if accept(h[0], lo, hi, near, far):
            key = hit_key(h[0], items[item])
            if key < best:
                best = key
                won = item
                maxd = wp.float32(((h[0] - s0) + margin) * nd)
    return best, won


#: The float32 filter's error factor. First-order bounds, u = 2^-24, on float32 inputs that are
#: float64 values rounded (a, e1, e2, org, e: u each, relative), the exact value taken on the
#: float64 inputs and m_i = |e_j e2_k| + |e_k e2_j| (the terms of (e x e2)_i, at most |e2|_1
#: since |e|_inf <= 1): T = org - a is within 2u (|org_i| + |a_i|); (e x e2)_i within 4u m_i (two
#: inputs, two products, a difference); a three-term dot product adds 3u (a product and two
#: sums); so U = T . (e x e2) is within 9u (|org|_1 + |a|_1) |e2|_1, V = e . (T x e1) within 9u
#: (|org|_1 + |a|_1) |e1|_1 (T x e1: 5u), S = e2 . (T x e1) within 9u (|org|_1 + |a|_1) |e1|_1
#: |e2|_1, det within 8u |e1|_1 |e2|_1, and W = det - U - V within the sum of theirs plus 2u of
#: its terms' sizes. The filter allows FILTER_KAPPA u times those norm products (sqrt 3 more for
#: U, V and det): 1.8 times the first-order bound for S, 3.1 for U and V, 3.5 for det, 2.5 for
#: W, so the u^2 terms, the bounds' own float32 rounding and the u64 rounding of the inputs
#: (the unit direction e is D times 1 / |D| in float64, then rounded to float32: within u32 +
#: 2 u64 of the exact one, a common scale of which changes no sign) are well inside the slack
#: (an adversarial search with exact rational values, in review: at most 0.9 of the first-order
#: bound, S's, a case tests/test_ray_filter_bound.py keeps). Its test rejects a triangle only
#: where the float64 test rejects it too. (64 until
#: 2026-12-13: a 4 times wider band of unsure rays, 100,000 instead of 31,000 two-slot pixels
#: and 1,393 instead of 133 crowded ones on bench/mesh.py's height field, 10^6 faces at 1920 x
#: 1080.) FILTER_KAPPA64: the factor of the ray's float64 share (the start point's rounding and
#: the float64 watertight test's, in world magnitudes, ``filter_ray``), kept at its former 4 x 64.
FILTER_KAPPA = 16.0
FILTER_KAPPA64 = 256.0
#: The least L1 norm the filter's rows hold (``camkernels.mesh._filter_rows``). The bounds above are
#: relative; a product below 2^-126 (or an input rounded to a subnormal) errs by up to 2^-150
#: absolutely instead. Errors not multiplied by a norm (at most 9 of them a term) are covered by
#: the allowances' constant pad (tiny, 1e-37); the others are 2^-150 times a norm at most twice
#: (in U: 2 |T|_1 from e x e2; in det: 2 |e1|_1; in S: 2 |e2|_1 from T x e1), and with every
#: norm, |a|_1 included, at least 2^-60 the slack of the allowance exceeds them (S's, the least:
#: 7u 2^-60 2^-60 |e2|_1 against 2^-149 |e2|_1). Without it a face with an edge of 10^-42
#: next to one of 10^8 could be rejected where it is hit (found in review, 2026-12-13).
FILTER_MIN_NORM = 2.0 ** -60
_U32 = 2.0 ** -24
_U64 = 2.0 ** -53
#: Marks, in ``face``, a pixel the filtered caster's first launch leaves to the exact traversal
#: (more possible hits than FILTER_SLOTS; ``depth`` then holds its limit along the unit
#: direction). Its other values: two slots (``slots_key``, >= 0), or FILTER_SLOTS of them (the
#: complement of a ``slots_key``, then ``depth`` and ``bary``'s bits, ``wide_slot``). -2^62 is
#: neither: its complement's low half, 2^32 - 1, is no slot + 1 (items < 2^31).
REDO = wp.constant(wp.int64(-(2**62)))

# The filtered traversal, in C++ over Warp's own BVH (``wp.Bvh``: nodes as two packed halves,
# leaves as ranges of ``primitive_indices``): nearest child first, a stack of packed nodes, an
# inner loop over internal nodes until a leaf (``_TRAVERSE_LOOP``), every
# box test Warp's ``intersect_ray_aabb`` on the float32 ray (org + t e, e a unit vector) with the
# limit maxd, and each leaf triangle tested in float32 against rows32 (X0 - centre, X1 - X0,
# X2 - X0, L1 norms in w). Moeller-Trumbore without the division: det = e1 . (e x e2),
# U = T . (e x e2), V = e . (T x e1), S = e2 . (T x e1) with T = org - (X0 - centre); each computed
# value is within FILTER_KAPPA u of the product of its factors' L1 norms of its exact value
# (ka: the triangle's share, kb: the ray's; the derivation at FILTER_KAPPA), so a triangle with
# U, V or det - U - V below minus its bound (signs taken from det) is a miss in exact
# arithmetic, and for the float64 watertight test too, whose rounding is some 2^-27 of that
# bound (module docstring); with |det| above its bound,
# t = S / det lies in [t - et, t + et]. A possible hit within the limit takes a slot (or a slot
# whose hit starts beyond the limit); a certain one (inside by more than the bounds, strictly
# inside the clipped span by the margin m32) lowers the limit to its t + et + m32. Returns the
# slots (two: ``filter_traverse``; FILTER_SLOTS: ``filter_traverse_n``), overflow (more possible
# hits than slots, or a stack deeper than 32) and the limit's bits.
_TRAVERSE_HEAD = r"""
    const wp::BVH b = wp::bvh_get(bvh);
    const float inf = INFINITY;
    const float ka = %(ka)s;
    const float sq3 = 1.7320509f;
    const float tiny = 1.0e-37f;
    uint64_t stack[32];
    int sp = 0;
    int over = 0;
%(decl)s
    const float* rw = reinterpret_cast<const float*>(rows32.data);
    auto half = [&](const wp::BVHPackedNodeHalf* nodes, int k, float& x, float& y, float& z, unsigned int& w) {
#if defined(__CUDA_ARCH__)
        const float4 f = __ldg(reinterpret_cast<const float4*>(nodes) + k);
        x = f.x; y = f.y; z = f.z; w = __float_as_uint(f.w);
#else
        const wp::BVHPackedNodeHalf n = nodes[k];
        x = n.x; y = n.y; z = n.z; w = n.i | (n.b << 31);
#endif
    };
    auto row = [&](int k, float& x, float& y, float& z, float& w) {
#if defined(__CUDA_ARCH__)
        const float4 f = __ldg(reinterpret_cast<const float4*>(rw) + k);
        x = f.x; y = f.y; z = f.z; w = f.w;
#else
        x = rw[4 * k]; y = rw[4 * k + 1]; z = rw[4 * k + 2]; w = rw[4 * k + 3];
#endif
    };
    // a node: (leaf flag << 62) | (upper half's link << 31) | lower half's link
    auto pack = [](unsigned int lw, unsigned int uw) -> uint64_t {
        return ((uint64_t)(lw >> 31) << 62) | ((uint64_t)(uw & 0x7fffffffu) << 31) | (uint64_t)(lw & 0x7fffffffu);
    };
    float lx, ly, lz, ux, uy, uz;
    unsigned int lw, uw;
    const int root = *b.root;
    half(b.node_lowers, root, lx, ly, lz, lw);
    half(b.node_uppers, root, ux, uy, uz, uw);
    uint64_t node = pack(lw, uw);
"""
# an internal node: its children's boxes tested, the nearer one next, the other pushed (the
# traversal ends at "done" when nothing is left)
_NODE_STEP = r"""
            const int first = (int)(node & 0x7fffffffu);
            const int second = (int)((node >> 31) & 0x7fffffffu);
            float a0x, a0y, a0z, b0x, b0y, b0z, a1x, a1y, a1z, b1x, b1y, b1z;
            unsigned int w0l, w0u, w1l, w1u;
            half(b.node_lowers, first, a0x, a0y, a0z, w0l);
            half(b.node_uppers, first, b0x, b0y, b0z, w0u);
            half(b.node_lowers, second, a1x, a1y, a1z, w1l);
            half(b.node_uppers, second, b1x, b1y, b1z, w1u);
            float t0 = inf, t1 = inf;
            const bool h0 = wp::intersect_ray_aabb(org, rcp, wp::vec3(a0x, a0y, a0z), wp::vec3(b0x, b0y, b0z), t0) && !(t0 >= maxd);
            const bool h1 = wp::intersect_ray_aabb(org, rcp, wp::vec3(a1x, a1y, a1z), wp::vec3(b1x, b1y, b1z), t1) && !(t1 >= maxd);
            if (h0 && h1) {
                if (sp >= 32) {
                    over = 1;
                    goto done;
                }
                const bool near0 = t0 <= t1;
                stack[sp++] = near0 ? pack(w1l, w1u) : pack(w0l, w0u);
                node = near0 ? pack(w0l, w0u) : pack(w1l, w1u);
            } else if (h0) {
                node = pack(w0l, w0u);
            } else if (h1) {
                node = pack(w1l, w1u);
            } else {
                if (sp == 0)
                    goto done;
                node = stack[--sp];
            }
"""
# a leaf: its triangles tested (the possible hits inserted in the slots: "insert")
_LEAF_STEP = r"""
        const int first = (int)(node & 0x7fffffffu);
        const int second = (int)((node >> 31) & 0x7fffffffu);
        for (int pc = first; pc < second; ++pc) {
            const int prim = b.primitive_indices[pc];
            float ax, ay, az, na, bx, by, bz, n1, cx, cy, cz, n2;
            row(3 * prim, ax, ay, az, na);
            row(3 * prim + 1, bx, by, bz, n1);
            row(3 * prim + 2, cx, cy, cz, n2);
            const float px = e[1] * cz - e[2] * cy, py = e[2] * cx - e[0] * cz, pz = e[0] * cy - e[1] * cx;
            const float det = bx * px + by * py + bz * pz;
            const float tx = org[0] - ax, ty = org[1] - ay, tz = org[2] - az;
            const float U = tx * px + ty * py + tz * pz;
            const float qx = ty * bz - tz * by, qy = tz * bx - tx * bz, qz = tx * by - ty * bx;
            const float V = e[0] * qx + e[1] * qy + e[2] * qz;
            const float S = cx * qx + cy * qy + cz * qz;
            const float n12 = n1 * n2;
            const float g = ka * na + kb;
            const float gn = sq3 * g;
            const float ed = sq3 * ka * n12 + tiny;
            const float eU = gn * n2 + tiny, eV = gn * n1 + tiny, eS = g * n12 + tiny;
            const float eW = (ed + eU) + eV;
            float lo = -inf, hi = inf;
            bool sure = false;
            // a term beyond float32's range (inf, or NaN from inf - inf) rejects nothing: the
            // float64 test decides; so does a det within its bound (a grazing ray)
            const float W = (det - U) - V;
            const float z = (((U * 0.0f + V * 0.0f) + S * 0.0f) + det * 0.0f) + W * 0.0f;  // NaN unless all finite
            if (z == 0.0f && wp::abs(det) > ed) {
                if (cull != 0 && det < 0.0f)
                    continue;
                const float sg = det > 0.0f ? 1.0f : -1.0f;
                const float sU = sg * U, sV = sg * V, sW = sg * W;
                if (sU < -eU || sV < -eV || sW < -eW)
                    continue;
                const float t = S / det;
                const float et = (eS + wp::abs(t) * ed) / (wp::abs(det) - ed) + 1.0e-6f * wp::abs(t);
                if (t - et <= t + et) {
                    lo = t - et;
                    hi = t + et;
                    sure = sU > eU && sV > eV && sW > eW;
                }
            }
            if (lo > maxd)
                continue;
            if (sure && lo > m32 && hi < lim)
                maxd = wp::min(maxd, hi + m32);
%(insert)s
        }
"""
# "while-while" (Aila and Laine 2009): internal nodes until a leaf, then the leaf (a warp's rays
# step through nodes together and then test their leaves together; 0.508 against 0.542 ms for
# the if-then loop it replaced, both launches, H100, 10^6 faces at 1920 x 1080, bench/tuning.py)
_TRAVERSE_LOOP = r"""
    for (;;) {
        while ((node >> 62) == 0) {
@NODE@        }
@LEAF@        if (sp == 0)
            break;
        node = stack[--sp];
    }
done:
"""
_TRAVERSE_TAIL = r"""
    union { float f; int i; } m;
    m.f = maxd;
%(finish)s
"""
_FILTER_TRAVERSE = (_TRAVERSE_HEAD[1:] + _TRAVERSE_LOOP[1:].replace("@NODE@", _NODE_STEP[1:]).replace("@LEAF@", _LEAF_STEP[1:])
                    + _TRAVERSE_TAIL[1:])
_KA = repr(float(wp.float32(FILTER_KAPPA * (_U32 + _U64)))) + "f"
#: Slots of the second pass, for the pixels the first one's two overflow: as many as the pixel's
#: output buffers hold until the second launch writes them (face two, depth one, bary three).
FILTER_SLOTS = 6
#: The first pass: two slots in registers; returns (slot 0, slot 1, overflow, limit bits).
_PARTS2 = {"ka": _KA, "decl": """\
    int c0 = -1, c1 = -1;
    float l0 = 0.0f, l1 = 0.0f;""", "insert": """\
                if (c0 < 0 || l0 > maxd) {
                    c0 = prim; l0 = lo;
                } else if (c1 < 0 || l1 > maxd) {
                    c1 = prim; l1 = lo;
                } else {
                    over = 1;
                }""", "finish": """\
    if (c0 >= 0 && l0 > maxd)
        c0 = -1;
    if (c1 >= 0 && l1 > maxd)
        c1 = -1;
    return wp::vec4i(c0, c1, over, m.i);"""}
_TRAVERSE2 = _FILTER_TRAVERSE % _PARTS2
#: The second pass: FILTER_SLOTS slots; returns (slots..., overflow, limit bits).
_PARTS_N = {"ka": _KA, "decl": """\
    int cs[%(n)d];
    float ls[%(n)d];
    for (int k = 0; k < %(n)d; ++k) {
        cs[k] = -1;
        ls[k] = 0.0f;
    }""" % {"n": FILTER_SLOTS}, "insert": """\
                {
                    int k = 0;
                    while (k < %(n)d && !(cs[k] < 0 || ls[k] > maxd))
                        ++k;
                    if (k < %(n)d) {
                        cs[k] = prim; ls[k] = lo;
                    } else {
                        over = 1;
                    }
                }""" % {"n": FILTER_SLOTS}, "finish": """\
    wp::vec_t<%(m)d, int> r;
    for (int k = 0; k < %(n)d; ++k)
        r[k] = (cs[k] >= 0 && ls[k] > maxd) ? -1 : cs[k];
    r[%(n)d] = over;
    r[%(n)d + 1] = m.i;
    return r;""" % {"n": FILTER_SLOTS, "m": FILTER_SLOTS + 2}}
_TRAVERSE_N = _FILTER_TRAVERSE % _PARTS_N
SlotsN = wp.types.vector(length=FILTER_SLOTS + 2, dtype=wp.int32)


@wp.func_native(_TRAVERSE2)
def filter_traverse(bvh: wp.uint64, rows32: wp.array(dtype=wp.vec4f), org: wp.vec3f, e: wp.vec3f,
                    rcp: wp.vec3f, kb: wp.float32, cull: int, maxd: wp.float32, m32: wp.float32,
                    lim: wp.float32) -> wp.vec4i:
    """(slot 0, slot 1, overflow, limit bits) of the float32-filtered traversal (``_FILTER_TRAVERSE``)."""
    ...


@wp.func_native(_TRAVERSE_N)
def filter_traverse_n(bvh: wp.uint64, rows32: wp.array(dtype=wp.vec4f), org: wp.vec3f, e: wp.vec3f,
                      rcp: wp.vec3f, kb: wp.float32, cull: int, maxd: wp.float32, m32: wp.float32,
                      lim: wp.float32) -> SlotsN:
    """(FILTER_SLOTS slots, overflow, limit bits): ``filter_traverse`` with more slots."""
    ...


@wp.func_native("""
    union { int i; float f; } m;
    m.i = x;
    return m.f;
""")
def float_bits(x: int) -> wp.float32:
    """The float32 whose bits are x."""
    ...


@wp.func_native("""
    union { float f; int i; } m;
    m.f = x;
    return m.i;
""")
def int_bits(x: wp.float32) -> int:
    """The bits of float32 x (``float_bits``'s inverse)."""
    ...


@wp.func
def filter_ray(O: wp.vec3d, D: wp.vec3d, s0: wp.float64, s1: wp.float64, centre: wp.vec3d):
    """(org, e, rcp, kb, maxd, m32, lim) of the float32 filter (``_FILTER_TRAVERSE``) for ray
    O + s D, s in (s0, s1): start point relative to the centre, unit direction, its reciprocal, the
    ray's share of the error bound, the initial limit, the margin, and the limit for certain hits."""
    start = (O + s0 * D) - centre  # BVH boxes are relative to the centre
    org = wp.vec3f(wp.float32(start[0]), wp.float32(start[1]), wp.float32(start[2]))
    nd = ray_length(D)
    u = divided(D, nd)
    e = wp.vec3f(wp.float32(u[0]), wp.float32(u[1]), wp.float32(u[2]))
    rcp = wp.vec3f(wp.float32(1.0) / e[0], wp.float32(1.0) / e[1], wp.float32(1.0) / e[2])
    margin = wp.float64(1e-5) * (ONE + wp.abs(s0) + wp.abs(s1))
    maxd = wp.float32(((s1 - s0) + margin) * nd)
    m32 = wp.float32(margin * nd)
    lim = maxd - wp.float32(2.0) * m32
    # the ray's share of the filter's bound: the float32 start point, and float64 rounding of the
    # start point and of the float64 test (world magnitudes)
    world = (((wp.abs(O[0]) + wp.abs(O[1])) + wp.abs(O[2])) + ((wp.abs(centre[0]) + wp.abs(centre[1])) + wp.abs(centre[2]))
             + wp.abs(s0) * ((wp.abs(D[0]) + wp.abs(D[1])) + wp.abs(D[2]))
             + ((wp.abs(start[0]) + wp.abs(start[1])) + wp.abs(start[2])))
    no = (wp.abs(org[0]) + wp.abs(org[1])) + wp.abs(org[2])
    kb = wp.float32(FILTER_KAPPA * _U32) * no + wp.float32(wp.float64(FILTER_KAPPA64 * _U64) * world)
    return org, e, rcp, kb, maxd, m32, lim


@wp.func
def slots_key(c0: int, c1: int) -> wp.int64:
    """The filter's two slots (items, -1 for none) packed in one non-negative int64 (0: none)."""
    return wp.int64(c0 + 1) | (wp.int64(c1 + 1) << wp.int64(32))


@wp.func
def slot(k: wp.int64, j: int) -> int:
    """Slot j (0 or 1) of ``slots_key``'s packed k: an item, or -1."""
    return int((k >> wp.int64(32 * j)) & wp.int64(0xFFFFFFFF)) - 1


@wp.func
def resolve(O: wp.vec3d, D: wp.vec3d, rows: wp.array2d(dtype=wp.float64), items: wp.array(dtype=wp.int32),
            r: int, cull: int, lo: wp.float64, hi: wp.float64, near: wp.float64, far: wp.float64,
            best: wp.int64, hb: wp.vec4d):
    """(key, hit) of the better of (best, hb) and item r's float64 hit (r < 0: none)."""
    if r < 0:
        return best, hb
    h = hit_triangle(O, D, wp.vec3d(rows[r, 0], rows[r, 1], rows[r, 2]), wp.vec3d(rows[r, 3], rows[r, 4], rows[r, 5]),
                     wp.vec3d(rows[r, 6], rows[r, 7], rows[r, 8]), cull)
    if accept(h[0], lo, hi, near, far):
        key = hit_key(h[0], items[r])
        if key < best:
            return key, h
    return best, hb


@wp.func
def wide_slot(k: wp.int64, i: int, depth: wp.array(dtype=wp.float32), bary: wp.array2d(dtype=wp.float32),
              j: int) -> int:
    """Slot j of the FILTER_SLOTS the first launch left in pixel i's buffers (face k, depth, bary)."""
    if j < 2:
        return slot(~k, j)
    if j == 2:
        return int_bits(depth[i])
    return int_bits(bary[i, j - 3])


def _make_raycast_filtered(ray, Params, traverse=filter_traverse, traverse_n=filter_traverse_n,
                           ray_filter=filter_ray, **options):
    # The first of the filtered caster's two launches: the float32 traversal alone, so that the
    # kernel holds no float64 state through it and runs at a low register cap (traverse,
    # traverse_n: the two passes, ``filter_traverse`` and ``filter_traverse_n``, or variants;
    # ray_filter: their float32 ray, ``filter_ray`` or a variant).
    pixel_ray = _pixel_ray(ray, Params)

    @wp.kernel(enable_backward=False, **options)
    def raycast_filtered(bvh: wp.uint64, rows32: wp.array(dtype=wp.vec4f), cams: wp.array(dtype=Params),
                         span: wp.array2d(dtype=wp.float64), box_lo: wp.vec3d, box_hi: wp.vec3d,
                         centre: wp.vec3d, width: int, height: int, cull: int, tiles: wp.vec4i, t0: int,
                         depth: wp.array(dtype=wp.float32), face: wp.array(dtype=wp.int64),
                         bary: wp.array2d(dtype=wp.float32)):
        """One ray per pixel centre: the float32-filtered traversal; the pixel's possible hits left
        in its buffers for the second launch (``REDO``)."""
        p = tile_pixel(wp.tid() + t0, tiles, width, height)
        if p[1] < 0:
            return
        ci = p[0]
        i = (ci * height + p[1]) * width + p[2]
        O, D = pixel_ray(cams[ci], p[2], p[1])
        k = wp.int64(0)
        s0, s1, cast = clipped_span(O, D, span[ci, 0], span[ci, 1], box_lo, box_hi)
        if cast:
            org, e, rcp, kb, maxd, m32, lim = ray_filter(O, D, s0, s1, centre)
            c = traverse(bvh, rows32, org, e, rcp, kb, cull, maxd, m32, lim)
            k = slots_key(c[0], c[1])
            if c[2] != 0:  # more possible hits than two: again with FILTER_SLOTS, within the limit
                cn = traverse_n(bvh, rows32, org, e, rcp, kb, cull, float_bits(c[3]), m32, lim)
                if cn[FILTER_SLOTS] != 0:  # still more
                    k = REDO
                    depth[i] = float_bits(cn[FILTER_SLOTS + 1])
                else:
                    k = ~slots_key(cn[0], cn[1])
                    depth[i] = float_bits(cn[2])
                    for j in range(3):
                        bary[i, j] = float_bits(cn[3 + j])
        face[i] = k

    return raycast_filtered


def _make_raycast(ray, Params, finish=False, **options):
    # rows[r] is BVH item r's primitive, face items[r]; the winner's barycentrics are recomputed
    # after the traversal (same test, same numbers) so the loop carries one key. finish: the
    # filtered caster's second launch (float64 tests of the possible hits the first left in the
    # pixel's buffers, ``REDO``); otherwise the exact caster (every pixel traversed).
    pixel_ray = _pixel_ray(ray, Params)

    @wp.kernel(enable_backward=False, name="raycast_resolve" if finish else "raycast", **options)
    def raycast(rows: wp.array2d(dtype=wp.float64), items: wp.array(dtype=wp.int32), bvh: wp.uint64,
                cams: wp.array(dtype=Params), span: wp.array2d(dtype=wp.float64), box_lo: wp.vec3d,
                box_hi: wp.vec3d, centre: wp.vec3d, width: int, height: int, near: wp.float64,
                far: wp.float64, lo: wp.float64, hi: wp.float64, cull: int, tiles: wp.vec4i, t0: int,
                depth: wp.array(dtype=wp.float32), face: wp.array(dtype=wp.int64),
                bary: wp.array2d(dtype=wp.float32)):
        """One ray per pixel centre (thread t0 + tid: ``tile_pixel``); the nearest exact float64 hit
        (finish: among the possible hits the filtered caster left in the pixel's buffers)."""
        p = tile_pixel(wp.tid() + t0, tiles, width, height)
        if p[1] < 0:
            return
        ci = p[0]
        i = (ci * height + p[1]) * width + p[2]
        k = REDO
        if wp.static(finish):
            k = face[i]
        best = EMPTY
        hb = wp.vec4d(ZERO, ZERO, ZERO, ZERO)
        if k != wp.int64(0):
            O, D = pixel_ray(cams[ci], p[2], p[1])
            if k > wp.int64(0):
                for j in range(2):
                    best, hb = resolve(O, D, rows, items, slot(k, j), cull, lo, hi, near, far, best, hb)
            elif k != REDO:
                j = int(0)
                while j < FILTER_SLOTS:
                    best, hb = resolve(O, D, rows, items, wide_slot(k, i, depth, bary, j), cull, lo, hi, near,
                                       far, best, hb)
                    j += 1
            else:  # traversed exactly (within the limit the first launch reached)
                limit = wp.float32(wp.inf)
                if wp.static(finish):
                    limit = depth[i]
                s0, s1, cast = clipped_span(O, D, span[ci, 0], span[ci, 1], box_lo, box_hi)
                if cast:
                    best, won = exact_cast(O, D, rows, items, bvh, s0, s1, centre, near, far, lo, hi, cull, limit)
                    if won >= 0:
                        hb = row_hit(O, D, rows, won, cull)
        write_hit(i, best, wp.vec3d(hb[1], hb[2], hb[3]), depth, face, bary)

    return raycast


#: The ray casters have a module of their own, compiled for blocks of RAYCAST_BLOCK_DIM threads
#: with at most RAYCAST_MAX_REGISTERS registers a thread: Warp's BVH traversal and the float64
#: ray state otherwise take 114 registers (144 before the packed rows; read from the sm_90
#: cubin's register count), and the caster runs at
#: low occupancy (on an H100, 10^6 faces at 1920 x 1080, row-major: 1.85 ms uncapped in blocks
#: of 256, 0.94 ms at 96 registers in blocks of 128; packed rows in 8 x 4 tiles: 0.74 ms at 96,
#: 0.71 ms at 80; bench/tuning.py).
RAYCAST_BLOCK_DIM = 128
RAYCAST_MAX_REGISTERS = 80
#: Pixels of a ray caster's thread tile (columns, rows), cut to the image: a warp's 32 rays are
#: neighbours in both directions and traverse the same BVH nodes (H200, the benchmark above:
#: 0.95 ms in row-major order, 0.81 ms in 8 x 4 tiles; 2-core CPU, 10^5 faces at 640 x 480, both
#: in one process: 110-111 ms, 104-105 ms). None: row-major order.
RAYCAST_TILE = (8, 4)
RAYCAST_MODULE = "camkernels.kernels.raycast"
wp.set_module_options({"fuse_fp": False, "block_dim": RAYCAST_BLOCK_DIM}, module=RAYCAST_MODULE)
_RAYCAST_OPTIONS = {"module": RAYCAST_MODULE, "cuda_max_registers": RAYCAST_MAX_REGISTERS}
RAYCAST = {
    "stage": _make_raycast(ray_from_stage, RayStage, **_RAYCAST_OPTIONS),
    "projective_at_infinity": _make_raycast(ray_at_infinity, InfRays, **_RAYCAST_OPTIONS),
}
#: The filtered casters (triangle meshes, every device; ``camkernels.mesh.RAY_FILTER``), same module:
#: the float32 traversal at most RAYCAST_FILTERED_MAX_REGISTERS registers a thread, then its
#: float64 tests (RAYCAST_RESOLVE, which contain the exact traversal for the pixels left over) at
#: most RAYCAST_RESOLVE_MAX_REGISTERS. On an H100, 10^6 faces at 1920 x 1080 (bench/tuning.py,
#: 2026-12-13 02:47 UTC, each cap with the other launch as committed): 0.508 ms for both
#: launches; traversal at 48 / 64 / 72 registers 0.519 / 0.522 / 0.536 ms (shared-memory spilling
#: 0.511); tests at 56 / 80: 0.511 / 0.511 ms.
RAYCAST_FILTERED_MAX_REGISTERS = 56
RAYCAST_RESOLVE_MAX_REGISTERS = 64
_FILTERED_OPTIONS = {"module": RAYCAST_MODULE, "cuda_max_registers": RAYCAST_FILTERED_MAX_REGISTERS}
_RESOLVE_OPTIONS = {"module": RAYCAST_MODULE, "cuda_max_registers": RAYCAST_RESOLVE_MAX_REGISTERS}
RAYCAST_FILTERED = {
    "stage": _make_raycast_filtered(ray_from_stage, RayStage, **_FILTERED_OPTIONS),
    "projective_at_infinity": _make_raycast_filtered(ray_at_infinity, InfRays, **_FILTERED_OPTIONS),
}
RAYCAST_RESOLVE = {
    "stage": _make_raycast(ray_from_stage, RayStage, finish=True, **_RESOLVE_OPTIONS),
    "projective_at_infinity": _make_raycast(ray_at_infinity, InfRays, finish=True, **_RESOLVE_OPTIONS),
}


@wp.func
def hit_curve(aa: wp.float64, bb: wp.float64, zb: wp.float64, X0: wp.vec3d, X1: wp.vec3d,
              X2: wp.vec3d, cull: int, root: int) -> wp.vec4d:
    """Para-perspective: root 0 or 1 of the curve / face-plane quadratic, as in the reference."""
    nan = wp.float64(wp.nan)
    miss = wp.vec4d(nan, nan, nan, nan)
    e1 = X1 - X0
    e2 = X2 - X0
    n = cross3(e1, e2)
    cpl = dot3(n, X0)
    zz = zb * zb
    alpha = (-n[2]) * zz
    beta = (wp.float64(2.0) * zb) * n[2] - cpl
    gamma = n[0] * aa + n[1] * bb
    d00 = dot3(e1, e1)
    d01 = dot3(e1, e2)
    d11 = dot3(e2, e2)
    den = d00 * d11 - d01 * d01
    disc = beta * beta - (wp.float64(4.0) * alpha) * gamma
    sq = wp.sqrt(disc)
    if not (beta >= ZERO):
        sq = -sq
    q = wp.float64(-0.5) * (beta + sq)
    g = nan
    if alpha == ZERO:
        if root == 0:
            g = -gamma / beta
    elif root == 0:
        g = q / alpha
    else:
        g = gamma / q
    if not (disc >= ZERO and g > ZERO and g < wp.float64(2.0) / zb):
        return miss
    X = wp.vec3d(aa / g, bb / g, wp.float64(2.0) * zb - zz * g)
    r = X - X0
    d20 = dot3(r, e1)
    d21 = dot3(r, e2)
    b1 = (d11 * d20 - d01 * d21) / den
    b2 = (d00 * d21 - d01 * d20) / den
    s = X[2]
    if not finite(s) or den == ZERO:
        return miss
    if cull != 0:
        gg = (g * g) * zz
        if not (dot3(wp.vec3d(aa / gg, bb / gg, ONE), n) < ZERO):
            return miss
    b0 = (ONE - b1) - b2
    if not (b0 >= ZERO and b1 >= ZERO and b2 >= ZERO):
        return miss
    return wp.vec4d(s, b0, b1, b2)


def _make_curvecast(**options):
    @wp.kernel(enable_backward=False, **options)
    def curvecast(Vc: wp.array2d(dtype=wp.float64), F: wp.array2d(dtype=wp.int32),
                  items: wp.array(dtype=wp.int32), bvh: wp.uint64, cam: kpara.Params,
                  span: wp.array2d(dtype=wp.float64), extent: wp.float64, pieces: int, width: int,
                  height: int, near: wp.float64, far: wp.float64, cull: int, tiles: wp.vec4i, t0: int,
                  depth: wp.array(dtype=wp.float32), face: wp.array(dtype=wp.int64),
                  bary: wp.array2d(dtype=wp.float32)):
        """Para-perspective: walk the pixel's preimage curve in depth pieces, near to far; each
        piece's box (the curve is monotone in camera coordinates) gathers candidate faces from the
        camera-frame BVH, tested exactly; stop once a hit lies before the piece's end."""
        p = tile_pixel(wp.tid() + t0, tiles, width, height)
        if p[1] < 0:
            return
        i = p[1] * width + p[2]
        u = wp.float64(p[2]) + wp.float64(0.5)
        v = wp.float64(p[1]) + wp.float64(0.5)
        b_ = (v - cam.cy) / cam.fy
        a_ = ((u - cam.cx) - cam.skew * b_) / cam.fx
        zb = cam.zbar
        zz = zb * zb
        best = EMPTY
        best_s = wp.float64(wp.inf)
        bst = wp.vec3d(ZERO, ZERO, ZERO)
        z0 = span[0, 0]
        z1 = span[0, 1]
        if z0 <= z1:
            step = (z1 - z0) / wp.float64(pieces)
            for k in range(pieces):
                za = z0 + wp.float64(k) * step
                zc = z0 + wp.float64(k + 1) * step
                if k == pieces - 1:
                    zc = z1
                ga = (wp.float64(2.0) * zb - za) / zz
                gc = (wp.float64(2.0) * zb - zc) / zz
                pa = wp.vec3d(a_ / ga, b_ / ga, za)
                big = wp.float32(3.0e38)
                if gc > ZERO:
                    pc = wp.vec3d(a_ / gc, b_ / gc, zc)
                    lo3 = wp.min(pa, pc)
                    hi3 = wp.max(pa, pc)
                else:
                    # the piece reaches the fold z = 2 Z, where (x, y) = (a, b) / g runs to infinity
                    lo3 = wp.vec3d(pa[0], pa[1], za)
                    hi3 = wp.vec3d(pa[0], pa[1], wp.float64(2.0) * zb)
                pad = wp.float64(1e-6) * (ONE + extent + wp.max(wp.abs(lo3[0]), wp.abs(lo3[1]))
                                          + wp.max(wp.abs(hi3[0]), wp.abs(hi3[1])) + wp.abs(hi3[2]))
                lo32 = wp.vec3f(wp.float32(lo3[0] - pad), wp.float32(lo3[1] - pad), wp.float32(lo3[2] - pad))
                hi32 = wp.vec3f(wp.float32(hi3[0] + pad), wp.float32(hi3[1] + pad), wp.float32(hi3[2] + pad))
                if not (gc > ZERO):
                    if a_ > ZERO:
                        hi32 = wp.vec3f(big, hi32[1], hi32[2])
                    if a_ < ZERO:
                        lo32 = wp.vec3f(-big, lo32[1], lo32[2])
                    if b_ > ZERO:
                        hi32 = wp.vec3f(hi32[0], big, hi32[2])
                    if b_ < ZERO:
                        lo32 = wp.vec3f(lo32[0], -big, lo32[2])
                query = wp.bvh_query_aabb(bvh, lo32, hi32)
                item = int(0)
                while wp.bvh_query_next(query, item):
                    f = items[item]
                    X0 = vertex(Vc, F[f, 0])
                    X1 = vertex(Vc, F[f, 1])
                    X2 = vertex(Vc, F[f, 2])
                    for root in range(2):
                        h = hit_curve(a_, b_, zb, X0, X1, X2, cull, root)
                        if accept(h[0], ZERO, wp.float64(2.0) * zb, near, far):
                            key = hit_key(h[0], f)
                            if key < best:
                                best = key
                                best_s = h[0]
                                bst = wp.vec3d(h[1], h[2], h[3])
                if best_s <= zc:
                    break
        write_hit(i, best, bst, depth, face, bary)

    return curvecast


#: The para-perspective caster has a module of its own too, for blocks of RAYCAST_BLOCK_DIM in the
#: ray casters' thread tiles, with at most CURVE_MAX_REGISTERS registers a thread (it takes 185
#: uncapped; on an H100, 10^6 faces at 1920 x 1080: 6.26 ms uncapped in blocks of 256, row-major;
#: 4.84 ms uncapped in 8 x 4 tiles of 128; at 128 / 96 / 80 / 64 registers: 3.04 / 3.48 / 3.74 /
#: 4.17 ms; bench/tuning.py curvecast).
CURVE_MAX_REGISTERS = 128
CURVE_MODULE = "camkernels.kernels.curvecast"
wp.set_module_options({"fuse_fp": False, "block_dim": RAYCAST_BLOCK_DIM}, module=CURVE_MODULE)
curvecast = _make_curvecast(module=CURVE_MODULE, cuda_max_registers=CURVE_MAX_REGISTERS)

