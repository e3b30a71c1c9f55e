"""An experiment for bench/tuning.py: the library's ray caster behind a float32 filter with
rigorous error bounds. Each candidate is first tested in float32 on (X0, X1 - X0, X2 - X0)
rows; the bounds (a few float32 units of the products' magnitudes, covering the roundings of
the inputs, of the float32 arithmetic and of the float64 test) sort it into a sure miss, a sure
hit with a depth interval, or unsure. Sure misses and candidates whose depth interval starts
beyond the nearest sure hit's (in float32 rounding of the depth, so the tie rule is kept) are
dropped; the rest, at most K_LIST, are tested after the traversal with the library's float64
test on the packed rows (more than K_LIST: the pixel is cast again exactly). The result is
the library's, bit for bit (checked by bench/tuning.py). Not used by the library.
"""
import warp as wp
from camkernels.kernels import mesh as km
from camkernels.kernels.keys import EMPTY, ONE, ZERO

U32 = wp.constant(wp.float32(5.9604645e-08))  # 2^-24
K_LIST = 4


@wp.func
def amax(a: wp.vec3f) -> wp.float32:
    """Largest absolute component."""
    return wp.max(wp.max(wp.abs(a[0]), wp.abs(a[1])), wp.abs(a[2]))


@wp.func
def tri_filter(S: wp.vec3f, D: wp.vec3f, Dm: wp.float32, alpha_r: wp.float32, s0f: wp.float32,
               X0: wp.vec3f, e1: wp.vec3f, e2: wp.vec3f, cull: int, lo: wp.float64,
               hi: wp.float64, near: wp.float64, far: wp.float64) -> wp.vec3f:
    """(status, s_lo, s_hi): status 0 a sure miss, 2 a sure hit with depth in [s_lo, s_hi], 1 unsure."""
    u = U32
    tv = S - X0
    alpha = wp.float32(3.0) * u * (amax(S) + amax(X0)) + alpha_r
    tau = wp.float32(64.0) * u * amax(tv) + wp.float32(8.0) * alpha
    e1m = amax(e1)
    e2m = amax(e2)
    pvec = wp.cross(D, e2)
    det = wp.dot(e1, pvec)
    t1 = wp.dot(tv, pvec)
    qvec = wp.cross(tv, e1)
    t2 = wp.dot(D, qvec)
    t3 = wp.dot(e2, qvec)
    ed = wp.float32(64.0) * u * e1m * Dm * e2m
    unsure = wp.vec3f(wp.float32(1.0), -wp.float32(wp.inf), wp.float32(wp.inf))
    miss = wp.vec3f(wp.float32(0.0), wp.float32(0.0), wp.float32(0.0))
    adet = wp.abs(det)
    if not (adet > wp.float32(2.0) * ed):
        return unsure
    sg = wp.sign(det)
    if cull != 0 and sg < wp.float32(0.0):
        return miss
    e_1 = Dm * e2m * tau
    e_2 = Dm * e1m * tau
    e_3 = e1m * e2m * tau
    a1 = sg * t1
    a2 = sg * t2
    a0 = sg * ((det - t1) - t2)
    e_0 = ((ed + e_1) + e_2) + wp.float32(4.0) * u * ((adet + wp.abs(t1)) + wp.abs(t2))
    if a1 < -e_1 or a2 < -e_2 or a0 < -e_0:
        return miss
    tp = t3 / det
    et = (e_3 + wp.abs(tp) * ed) / (adet - ed) + wp.float32(4.0) * u * wp.abs(tp)
    sm = s0f + tp
    es = (et + wp.float32(4.0) * u * (wp.abs(s0f) + wp.abs(tp)) + wp.float32(2.0) * u * wp.abs(sm)) * wp.float32(1.001) + wp.float32(1e-30)
    slo = sm - es
    shi = sm + es
    if wp.float64(shi) <= lo or wp.float64(slo) >= hi or wp.float64(shi) < near or wp.float64(slo) > far:
        return miss
    if (a1 > e_1 and a2 > e_2 and a0 > e_0 and wp.float64(slo) > lo and wp.float64(shi) < hi
            and wp.float64(slo) >= near and wp.float64(shi) <= far and wp.abs(slo) < wp.float32(1e37)
            and wp.abs(shi) < wp.float32(1e37)):
        return wp.vec3f(wp.float32(2.0), slo, shi)
    return wp.vec3f(wp.float32(1.0), slo, shi)


def filtered_caster(regs=None, block=128, module="unique", exact=True):
    opts = {"module": module, "module_options": {"fuse_fp": False, "block_dim": block}}
    if regs is not None:
        opts["cuda_max_registers"] = regs

    @wp.kernel(enable_backward=False, **opts)
    def raycast_filtered(rows: wp.array2d(dtype=wp.float64),
                         tris: wp.array2d(dtype=wp.float32), items: wp.array(dtype=wp.int32),
                         bvh: wp.uint64, cams: wp.array(dtype=km.RayStage),
                         span: wp.array2d(dtype=wp.float64), box_lo: wp.vec3d, box_hi: wp.vec3d,
                         width: int, height: int, near: wp.float64, far: wp.float64,
                         lo: wp.float64, hi: wp.float64, cull: int, tiles: wp.vec4i, t0: int,
                         depth: wp.array(dtype=wp.float32), face: wp.array(dtype=wp.int64),
                         bary: wp.array2d(dtype=wp.float32)):
        """The library's caster behind a float32 filter with error bounds (exact results)."""
        p = km.tile_pixel(wp.tid() + t0, tiles, width, height)
        if p[1] < 0:
            return
        ci = p[0]
        i = (ci * height + p[1]) * width + p[2]
        pu = wp.float64(p[2]) + wp.float64(0.5)
        pv = wp.float64(p[1]) + wp.float64(0.5)
        rd = km.ray_from_stage(cams[ci], pu, pv)
        O = wp.vec3d(rd[0, 0], rd[0, 1], rd[0, 2])
        D = wp.vec3d(rd[1, 0], rd[1, 1], rd[1, 2])
        best = wp.int64(EMPTY)
        bb = wp.vec3d(ZERO, ZERO, ZERO)
        seg = km.clip_to_box(O, D, span[ci, 0], span[ci, 1], box_lo, box_hi)
        s0 = seg[0]
        s1 = seg[1]
        if km.finite(O[0] + O[1] + O[2] + D[0] + D[1] + D[2]) and s0 <= s1:
            start = O + s0 * D
            margin = wp.float64(1e-5) * (ONE + wp.abs(s0) + wp.abs(s1))
            maxd = wp.float32((s1 - s0) + margin)
            S32 = wp.vec3f(wp.float32(start[0]), wp.float32(start[1]), wp.float32(start[2]))
            D32 = wp.vec3f(wp.float32(D[0]), wp.float32(D[1]), wp.float32(D[2]))
            Dm = amax(D32) * (wp.float32(1.0) + U32 * wp.float32(2.0))
            omax = wp.max(wp.max(wp.abs(O[0]), wp.abs(O[1])), wp.abs(O[2]))
            dmax = wp.max(wp.max(wp.abs(D[0]), wp.abs(D[1])), wp.abs(D[2]))
            alpha_r = wp.float32((omax + wp.abs(s0) * dmax) * wp.float64(3.6e-15))
            s0f = wp.float32(s0)
            m32 = wp.float32(margin) * wp.float32(1.1)
            U = wp.float32(wp.inf)
            lst = wp.vec4i(0, 0, 0, 0)
            lsl = wp.vec4f(0.0, 0.0, 0.0, 0.0)
            n = int(0)
            over = int(0)
            query = wp.bvh_query_ray(bvh, S32, D32)
            item = int(0)
            while wp.bvh_query_next(query, item, maxd):
                X0 = wp.vec3f(tris[item, 0], tris[item, 1], tris[item, 2])
                e1 = wp.vec3f(tris[item, 3], tris[item, 4], tris[item, 5])
                e2 = wp.vec3f(tris[item, 6], tris[item, 7], tris[item, 8])
                r = tri_filter(S32, D32, Dm, alpha_r, s0f, X0, e1, e2, cull, lo, hi, near, far)
                if r[0] != wp.float32(0.0) and not (r[1] > U):
                    if r[0] == wp.float32(2.0) and r[2] < U:
                        U = r[2]
                        maxd = wp.min(maxd, (U - s0f) + m32)
                    if n == K_LIST:  # compact: drop the entries now beaten by U
                        m = int(0)
                        for q in range(K_LIST):
                            if not (lsl[q] > U):
                                lst[m] = lst[q]
                                lsl[m] = lsl[q]
                                m += 1
                        n = m
                    if n < K_LIST:
                        lst[n] = item
                        lsl[n] = r[1]
                        n += 1
                    else:
                        over = 1
            rd = km.ray_from_stage(cams[ci], pu, pv)
            O = wp.vec3d(rd[0, 0], rd[0, 1], rd[0, 2])
            D = wp.vec3d(rd[1, 0], rd[1, 1], rd[1, 2])
            if wp.static(not exact):  # the filtering traversal alone (timing only)
                pass
            elif over == 0:
                for q in range(n):
                    if not (lsl[q] > U):
                        h = km.row_hit(O, D, rows, lst[q], cull)
                        if km.accept(h[0], lo, hi, near, far):
                            key = km.hit_key(h[0], items[lst[q]])
                            if key < best:
                                best = key
                                bb = wp.vec3d(h[1], h[2], h[3])
            else:  # the list overflowed: the exact traversal
                maxd = wp.float32((s1 - s0) + margin)
                query2 = wp.bvh_query_ray(bvh, S32, D32)
                while wp.bvh_query_next(query2, item, maxd):
                    h = km.row_hit(O, D, rows, item, cull)
                    if km.accept(h[0], lo, hi, near, far):
                        key = km.hit_key(h[0], items[item])
                        if key < best:
                            best = key
                            bb = wp.vec3d(h[1], h[2], h[3])
                            maxd = wp.float32((h[0] - s0) + margin)
        km.write_hit(i, best, bb, depth, face, bary)

    return raycast_filtered


def packed_triangles(P):
    """(F, 9) float32 rows (X0, X1 - X0, X2 - X0) of (F, 3, 3) float64 triangles."""
    import numpy as np

    return np.concatenate([P[:, 0], P[:, 1] - P[:, 0], P[:, 2] - P[:, 0]], axis=1).astype(np.float32)
