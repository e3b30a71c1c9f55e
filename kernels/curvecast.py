"""The curve caster, for cameras whose pixels back-project to curves (the para-perspective
camera, ``camkernels/cameras/paraperspective.py``).

Algorithm: a pixel's preimage is a curve in the camera frame, ``X = (a / g, b / g, 2 Z - Z^2 g)``
for g in (0, 2 / Z) (Z: ``zbar``; (a, b): the pixel through the intrinsics). One thread per pixel
centre (in the ray casters' thread tiles, ``tile_pixel``) walks it in depth pieces
(``camkernels.curvecast.CURVE_PIECES`` over the camera's depth span of the mesh), near to far;
the curve is monotone in camera coordinates, so each piece's box (padded) gathers the candidate
faces from a BVH over the faces in the camera frame ``[R | t]`` (``wp.bvh_query_aabb``; one BVH
per linear stage, so the host casts a batch's cameras one at a time). Each is tested as
the reference does (``hit_curve``: both roots of the curve / face-plane quadratic), the smallest
ownership key (``keys.py``) wins, and the walk stops once a hit lies before the piece's end.

Buffers: ``Vc`` (float64: the vertices in the camera frame), ``F`` (int32 faces), ``items``
(int32: BVH item r's face), ``span`` (float64 (1, 2): the camera's depth span of the mesh); out:
``depth`` (float32, +inf empty), ``face`` (int64, -1 empty), ``bary`` (float32 x 3, zeros empty).
"""

import warp as wp

from .cameras import paraperspective as kpara
from .keys import EMPTY, ONE, ZERO, finite
from .meshmath import accept, cross3, dot3, hit_key, tile_pixel, vertex, write_hit
from .raycast import RAYCAST_BLOCK_DIM

#: The curve caster's Warp module, compiled on its own so that its larger state does not raise the
#: ray casters' register cap: blocks of RAYCAST_BLOCK_DIM threads, at most CURVE_MAX_REGISTERS
#: registers a thread (uncapped it runs at low occupancy; chosen by measurement, bench/RESULTS.md).
CURVE_MODULE = "camkernels.kernels.curvecast"
CURVE_MAX_REGISTERS = 128

wp.set_module_options({"fuse_fp": False, "block_dim": RAYCAST_BLOCK_DIM}, module=CURVE_MODULE)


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


def make_curvecast(**options):
    """The curve caster's kernel; ``options``: its module and register cap."""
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


curvecast = make_curvecast(module=CURVE_MODULE, cuda_max_registers=CURVE_MAX_REGISTERS)
