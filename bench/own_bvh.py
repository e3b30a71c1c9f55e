"""An experiment kept for the next attempt at the ray caster's budget (bench/RESULTS.md, session
of 2026-12-12 12:32 UTC): camkernels' own BVH, a binary tree over the faces' float32 boxes built
in numpy by binned surface-area heuristic, laid out for a nearest-child-first traversal (node j
holds both children's boxes; a child is a node or a run of leaf positions), and the library's
ray caster with Warp's ``wp.Bvh`` query replaced by a traversal of that tree. Bit-identical to the
library on the CPU and on an H100, as fast as Warp's traversal on the CPU, but slower on the H100
(0.79-0.89 ms with scalar node loads, 0.69 ms at best with the 16-byte loads of ``vector=True``,
against the exact library caster's 0.65-0.66 ms for 10^6 faces at 1920x1080; RESULTS, 26th to
28th visits). A float32 filter on this tree, written in Warp Python, was slower still (0.88 ms;
its float32 loop alone 0.55 ms, 29th visit): the library's filtered caster traverses Warp's BVH
in C++ instead (0.54 ms). ``bench/tuning.py raycast`` times it beside the library. Not part of
the package.

    tree = build(lo, hi)                 # lo, hi: (n, 3) float32 boxes (DeviceMesh.boxes())
    arrays = upload(dm, tree)            # rows, items, boxes, links on dm.device
    wp.launch(own_tree_caster(80, 128), dim=..., inputs=[*arrays, params, span, ...])
"""


from dataclasses import dataclass

import numpy as np
import warp as wp

#: Entries of the traversal stack (``kernels/bvh.py``); the builder keeps every node within this
#: many levels of the root, so the stack never overflows (deeper subtrees become larger leaves).
STACK = 32
#: Items a leaf holds at most, except at the depth limit.
LEAF_MAX = 4
#: Bins of the surface-area heuristic along a node's longest centroid axis.
BINS = 16
#: Cost of a traversal step relative to one item test (the heuristic's constant).
STEP_COST = 1.0


@dataclass(frozen=True)
class BoxTree:
    """A BVH over n boxes.

    Attributes:
        boxes: (nodes, 12) float32: child 0's lower and upper corners (x, y, z each), then child 1's.
        links: (nodes, 4) int32: (ref0, ref1, count0, count1); count 0: child c is node ref_c;
            count > 0: child c is the leaf of ``order[ref_c : ref_c + count_c]``.
        order: (n,) int64: the item at each leaf position.
        depth: levels below the root of the deepest node (at most ``max_depth`` - 1, so at
            most ``STACK`` - 2 and the traversal stack holds at most ``STACK`` - 1 entries).
    """

    boxes: np.ndarray
    links: np.ndarray
    order: np.ndarray
    depth: int


def _area(lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """Half the surface area of boxes (..., 3); 0 for empty (inverted) boxes."""
    d = np.maximum(hi - lo, 0.0)
    return d[..., 0] * d[..., 1] + d[..., 1] * d[..., 2] + d[..., 2] * d[..., 0]


def _reduce(op, x: np.ndarray, starts: np.ndarray, ends: np.ndarray):
    """``op`` over the runs x[starts[i]:ends[i]] (each non-empty), split into the even and odd runs."""
    if not len(starts):
        return np.zeros((0, 3), x.dtype), np.zeros((0, 3), x.dtype)
    pad = np.concatenate([x, x[:1]])
    r = op.reduceat(pad, np.stack([starts, ends], 1).ravel())[::2]
    return r[0::2], r[1::2]


def build(lower: np.ndarray, upper: np.ndarray, *, leaf_max: int = LEAF_MAX, bins: int = BINS,
          max_depth: int = STACK - 1, step_cost: float = STEP_COST) -> BoxTree:
    """Binned-SAH BVH over the boxes ``[lower[i], upper[i]]``, level by level.

    Each node splits its items along the longest axis of their centroids at the best of
    ``bins - 1`` planes by the surface-area heuristic (cost ``step_cost + (A_L n_L + A_R n_R) / A``
    against ``n`` for a leaf); items whose centroids coincide are split by count. A node becomes a
    leaf when it holds one item, or at most ``leaf_max`` and splitting does not pay, or at
    ``max_depth``. The root is always a node (a single item is its two children).

    Args:
        lower, upper: (n, 3) float32 corners, 1 <= n <= 2^30, lower <= upper (infinite bounds
            allowed: faces beyond the float32 range).
        max_depth: at most ``STACK`` - 1.
    """
    lo = np.ascontiguousarray(lower, dtype=np.float32)
    hi = np.ascontiguousarray(upper, dtype=np.float32)
    n = len(lo)
    if n < 1 or lo.shape != (n, 3) or hi.shape != (n, 3):
        raise ValueError(f"lower, upper: (n, 3) boxes with n >= 1, got {lower.shape}, {upper.shape}")
    if n > 2**30:  # the traversal stack holds 2 node + child in an int32
        raise ValueError(f"lower, upper: at most 2**30 boxes, got {n}")
    if not np.all(lo <= hi):  # NaN fails too
        raise ValueError("lower, upper: boxes with lower <= upper (no NaN)")
    if not 1 <= max_depth <= STACK - 1:
        raise ValueError(f"max_depth must be in [1, {STACK - 1}] (the traversal stack), got {max_depth}")
    order = np.arange(n, dtype=np.int64)
    # the boxes kept in the order of ``order`` (sequential reads level by level), exact and, for
    # the cost estimates and centroids, cut to the finite float32 range (a face beyond it has an
    # infinite box bound)
    plo, phi = lo.copy(), hi.copy()
    top = float(np.finfo(np.float32).max)
    cen = 0.5 * (np.clip(lo, -top, top).astype(np.float64) + np.clip(hi, -top, top).astype(np.float64))
    boxes = np.zeros((n, 12), np.float32)  # at most n - 1 nodes (one for a lone item)
    ref = np.zeros(2 * n, np.int64)
    cnt = np.zeros(2 * n, np.int64)
    nodes = 0
    deepest = 0
    # the current level's segments of ``order``: [s, e), the link slot of their parent, depth
    s = np.array([0], np.int64)
    e = np.array([n], np.int64)
    slot = np.array([-1], np.int64)
    depth = 0
    while len(s):
        srt = np.argsort(s)  # segments in the order of their items: while no leaf has been
        s, e, slot = s[srt], e[srt], slot[srt]  # made, this level's items are all n in place
        k = len(s)
        size = e - s
        seg = np.repeat(np.arange(k), size)
        off = np.concatenate([[0], np.cumsum(size)[:-1]])
        full = len(seg) == n
        pos = slice(None) if full else s[seg] + (np.arange(len(seg)) - off[seg])
        c = cen[pos]
        cmin = np.minimum.reduceat(c, off)
        cmax = np.maximum.reduceat(c, off)
        axis = np.argmax(cmax - cmin, axis=1)
        ca = c[np.arange(len(c)), axis[seg]]
        amin = cmin[np.arange(k), axis][seg]
        ext = (cmax - cmin)[np.arange(k), axis][seg]
        rank = np.arange(len(seg)) - off[seg]
        with np.errstate(divide="ignore", invalid="ignore"):
            b = np.floor((ca - amin) / ext * bins)
        b = np.where(ext > 0, np.clip(np.nan_to_num(b), 0, bins - 1),
                     np.where(2 * rank < size[seg], 0, bins - 1)).astype(np.int64)
        key = seg * bins + b
        srt = np.argsort(key, kind="stable")
        at = srt if full else pos[srt]
        order[pos] = order[at]
        cen[pos] = c[srt]
        ilo, ihi = plo[at], phi[at]
        plo[pos], phi[pos] = ilo, ihi
        key = key[srt]
        # the (segment, bin) groups: exact boxes and the position after each
        gs = np.flatnonzero(np.concatenate([[True], key[1:] != key[:-1]]))
        ge = np.append(gs[1:], len(key))
        gseg = seg[gs]
        glo = np.clip(np.minimum.reduceat(ilo, gs), -top, top).astype(np.float64)
        ghi = np.clip(np.maximum.reduceat(ihi, gs), -top, top).astype(np.float64)
        # in units of the segment's box (costs compare within a segment, and the split cost is
        # a ratio of areas), then the boxes of the groups up to and from each group within its
        # segment: the shift by 4 x the segment number restarts the running min / max at each
        # segment (the opposite shift running backwards); float64 rounding of these estimates
        # only moves the choice of plane (the nodes' boxes are reduced exactly below)
        first_g = np.flatnonzero(np.concatenate([[True], gseg[1:] != gseg[:-1]]))
        base = np.minimum.reduceat(glo, first_g)
        unit = (np.maximum.reduceat(ghi, first_g) - base).max(1)
        unit = np.where(unit > 0, unit, 1.0)
        glo = (glo - base[gseg]) / unit[gseg, None]
        ghi = (ghi - base[gseg]) / unit[gseg, None]
        shift = (4.0 * gseg)[:, None]
        alo = np.minimum.accumulate(glo - shift, 0) + shift
        ahi = np.maximum.accumulate(ghi + shift, 0) - shift
        slo = np.minimum.accumulate((glo + shift)[::-1], 0)[::-1] - shift
        shi = np.maximum.accumulate((ghi - shift)[::-1], 0)[::-1] + shift
        # candidate planes: after each group but its segment's last
        cand = np.flatnonzero(gseg[:-1] == gseg[1:])
        cs = gseg[cand]
        nl = ge[cand] - off[cs]
        cost = _area(alo[cand], ahi[cand]) * nl + _area(slo[cand + 1], shi[cand + 1]) * (size[cs] - nl)
        best = np.full(k, np.inf)
        np.minimum.at(best, cs, cost)
        first = np.full(k, -1, np.int64)  # the level position of the left child's last item
        hit = np.flatnonzero(cost == best[cs])
        u, at = np.unique(cs[hit], return_index=True)
        first[u] = ge[cand[hit[at]]] - 1
        lastg = np.append(np.flatnonzero(gseg[:-1] != gseg[1:]), len(gs) - 1)  # each segment's
        area = _area(alo[lastg], ahi[lastg])  # last group: the prefix is the segment's box
        with np.errstate(divide="ignore", invalid="ignore"):
            split_cost = step_cost + np.where(area > 0, best / area, best)
        split = (size > 1) & (first >= 0) & (depth < max_depth)
        split &= (size > leaf_max) | (split_cost < size)
        if depth == 0:
            split[:] = True  # the root is a node: a lone item becomes both of its children
        # leaves: the parent's link slot points at the run
        leaf = ~split
        ref[slot[leaf]], cnt[slot[leaf]] = s[leaf], size[leaf]
        idx = np.flatnonzero(split)
        ids = nodes + np.arange(len(idx))
        nodes += len(idx)
        if len(idx):
            deepest = depth
        if depth > 0:
            ref[slot[idx]], cnt[slot[idx]] = ids, 0
        lone = first[idx] < 0  # the root over one item
        nl = np.where(lone, size[idx], first[idx] - off[idx] + 1)
        ls, le = s[idx], s[idx] + nl
        rs, re = np.where(lone, s[idx], le), e[idx]
        # exact float32 boxes of both children: reductions over their runs of this level's items
        lstart = off[idx]
        rstart = np.where(lone, off[idx], off[idx] + nl)
        bounds = np.stack([lstart, rstart], 1).ravel()
        ends = np.stack([lstart + nl, off[idx] + size[idx]], 1).ravel()
        boxes[ids, 0:3], boxes[ids, 6:9] = _reduce(np.minimum, ilo, bounds, ends)
        boxes[ids, 3:6], boxes[ids, 9:12] = _reduce(np.maximum, ihi, bounds, ends)
        s = np.concatenate([ls, rs])
        e = np.concatenate([le, re])
        slot = np.concatenate([2 * ids, 2 * ids + 1])
        depth += 1
    links = np.stack([ref[0:2 * nodes:2], ref[1:2 * nodes:2], cnt[0:2 * nodes:2],
                      cnt[1:2 * nodes:2]], axis=1).astype(np.int32)
    return BoxTree(boxes=boxes[:nodes].copy(), links=links, order=order, depth=deepest)


#: The traversal stack: one link slot (2 node + child) per postponed child. Small, so that the
#: stacks of a block's threads stay in L1 (its zero initialisation is then cheap too).
Stack = wp.types.vector(length=STACK, dtype=wp.int32)
#: A direction component of magnitude below this counts as zero: its reciprocal is ``BIG``.
TINY = wp.constant(wp.float32(1.0e-30))
BIG = wp.constant(wp.float32(1.0e30))


@wp.func
def reciprocal(d: wp.vec3f) -> wp.vec3f:
    """1 / d per component, ``BIG`` for components below ``TINY`` (no inf, so no 0 * inf)."""
    r = wp.vec3f(BIG, BIG, BIG)
    for k in range(3):
        if wp.abs(d[k]) >= TINY:
            r[k] = wp.float32(1.0) / d[k]
    return r


@wp.func
def child_span(boxes: wp.array2d(dtype=wp.float32), j: int, c: int, org: wp.vec3f,
               rcp: wp.vec3f) -> wp.vec2f:
    """(entry, exit) distances of the ray through child c's box of node j, entry at least 0."""
    o = c * 6
    ax = (boxes[j, o + 0] - org[0]) * rcp[0]
    bx = (boxes[j, o + 3] - org[0]) * rcp[0]
    ay = (boxes[j, o + 1] - org[1]) * rcp[1]
    by = (boxes[j, o + 4] - org[1]) * rcp[1]
    az = (boxes[j, o + 2] - org[2]) * rcp[2]
    bz = (boxes[j, o + 5] - org[2]) * rcp[2]
    tn = wp.max(wp.max(wp.min(ax, bx), wp.min(ay, by)), wp.max(wp.min(az, bz), wp.float32(0.0)))
    tf = wp.min(wp.min(wp.max(ax, bx), wp.max(ay, by)), wp.max(az, bz))
    return wp.vec2f(tn, tf)


@wp.func
def node_spans(boxes: wp.array2d(dtype=wp.float32), j: int, org: wp.vec3f, rcp: wp.vec3f) -> wp.vec4f:
    """(entry, exit) of child 0, then of child 1, of node j (scalar loads)."""
    a = child_span(boxes, j, 0, org, rcp)
    b = child_span(boxes, j, 1, org, rcp)
    return wp.vec4f(a[0], a[1], b[0], b[1])


@wp.func
def node_links(links: wp.array2d(dtype=wp.int32), j: int) -> wp.vec4i:
    """(ref0, ref1, count0, count1) of node j (scalar loads)."""
    return wp.vec4i(links[j, 0], links[j, 1], links[j, 2], links[j, 3])


@wp.func
def pop_test(boxes: wp.array2d(dtype=wp.float32), j: int, c: int, org: wp.vec3f, rcp: wp.vec3f,
             maxd: wp.float32) -> bool:
    """A postponed child still starts within the limit (its box tested again)."""
    return child_span(boxes, j, c, org, rcp)[0] <= maxd


@wp.func_native("""
#if defined(__CUDA_ARCH__)
    const float4 v = __ldg(reinterpret_cast<const float4*>(a.data) + i);
    return wp::vec4f(v.x, v.y, v.z, v.w);
#else
    return a.data[i];
#endif
""")
def load4f(a: wp.array(dtype=wp.vec4f), i: int) -> wp.vec4f:
    """Element i of a, one 16-byte load on CUDA."""
    ...


@wp.func_native("""
#if defined(__CUDA_ARCH__)
    const int4 v = __ldg(reinterpret_cast<const int4*>(a.data) + i);
    return wp::vec4i(v.x, v.y, v.z, v.w);
#else
    return a.data[i];
#endif
""")
def load4i(a: wp.array(dtype=wp.vec4i), i: int) -> wp.vec4i:
    """Element i of a, one 16-byte load on CUDA."""
    ...


@wp.func
def slab(lo: wp.vec3f, hi: wp.vec3f, org: wp.vec3f, rcp: wp.vec3f) -> wp.vec2f:
    """(entry, exit) of the ray through the box [lo, hi], entry at least 0."""
    ax = (lo[0] - org[0]) * rcp[0]
    bx = (hi[0] - org[0]) * rcp[0]
    ay = (lo[1] - org[1]) * rcp[1]
    by = (hi[1] - org[1]) * rcp[1]
    az = (lo[2] - org[2]) * rcp[2]
    bz = (hi[2] - org[2]) * rcp[2]
    tn = wp.max(wp.max(wp.min(ax, bx), wp.min(ay, by)), wp.max(wp.min(az, bz), wp.float32(0.0)))
    tf = wp.min(wp.min(wp.max(ax, bx), wp.max(ay, by)), wp.max(az, bz))
    return wp.vec2f(tn, tf)


@wp.func
def node_spans4(boxes: wp.array(dtype=wp.vec4f), j: int, org: wp.vec3f, rcp: wp.vec3f) -> wp.vec4f:
    """``node_spans`` from three 16-byte loads (node j's 12 floats as boxes[3j : 3j + 3])."""
    p = load4f(boxes, 3 * j)
    q = load4f(boxes, 3 * j + 1)
    r = load4f(boxes, 3 * j + 2)
    a = slab(wp.vec3f(p[0], p[1], p[2]), wp.vec3f(p[3], q[0], q[1]), org, rcp)
    b = slab(wp.vec3f(q[2], q[3], r[0]), wp.vec3f(r[1], r[2], r[3]), org, rcp)
    return wp.vec4f(a[0], a[1], b[0], b[1])


@wp.func
def node_links4(links: wp.array(dtype=wp.vec4i), j: int) -> wp.vec4i:
    """``node_links`` in one 16-byte load."""
    return load4i(links, j)


@wp.func
def pop_any(boxes: wp.array(dtype=wp.vec4f), j: int, c: int, org: wp.vec3f, rcp: wp.vec3f,
            maxd: wp.float32) -> bool:
    """Every postponed child is visited (its children's boxes are tested against the limit)."""
    return True


def own_tree_caster(regs: int, block: int, vector: bool = False):
    """The ray caster on ``build``'s tree, pinhole family (``km.RayStage`` rays), with at most
    ``regs`` registers in blocks of ``block``: the library's caster with its traversal replaced.
    vector=True: nodes read in 16-byte loads (``upload(..., vector=True)`` arrays) and postponed
    children popped without testing their box again, as Warp's ``mesh_query_ray`` does."""
    from camkernels.kernels import mesh as km

    if vector:
        Boxes, Links = wp.array(dtype=wp.vec4f), wp.array(dtype=wp.vec4i)
        spans, node, pop_ok = node_spans4, node_links4, pop_any
    else:
        Boxes, Links = wp.array2d(dtype=wp.float32), wp.array2d(dtype=wp.int32)
        spans, node, pop_ok = node_spans, node_links, pop_test

    ray, Params = km.ray_from_stage, km.RayStage
    pixel_ray = km._pixel_ray(ray, Params)
    options = {"module": "unique", "cuda_max_registers": regs,
               "module_options": {"fuse_fp": False, "block_dim": block}}

    # rows[r] is leaf position r's primitive, face items[r]; the winner's barycentrics are
    # recomputed after the traversal (same test, same numbers) so the loop carries one key.
    @wp.kernel(enable_backward=False, **options)
    def raycast(rows: wp.array2d(dtype=wp.float64), items: wp.array(dtype=wp.int32),
                boxes: Boxes, links: Links, cams: wp.array(dtype=Params), span: wp.array2d(dtype=wp.float64), box_lo: wp.vec3d,
                box_hi: wp.vec3d, centre: wp.vec3d, width: int, height: int, near: wp.float64,
                far: wp.float64, lo: wp.float64, hi: wp.float64, cull: int, tiles: wp.vec4i,
                t0: int, depth: wp.array(dtype=wp.float32), face: wp.array(dtype=wp.int64),
                bary: wp.array2d(dtype=wp.float32)):
        """One ray per pixel centre (thread t0 + tid: ``tile_pixel``); the nearest exact float64 hit."""
        p = km.tile_pixel(wp.tid() + t0, tiles, width, height)
        if p[1] < 0:
            return
        ci = p[0]
        i = (ci * height + p[1]) * width + p[2]
        O, D = pixel_ray(cams[ci], p[2], p[1])
        best = wp.int64(km.EMPTY)
        won = int(-1)
        bb = wp.vec3d(km.ZERO, km.ZERO, km.ZERO)
        s0, s1, cast = km.clipped_span(O, D, span[ci, 0], span[ci, 1], box_lo, box_hi)
        if cast:
            m = wp.max(wp.max(wp.abs(D[0]), wp.abs(D[1])), wp.abs(D[2]))
            # float32 traversal in distance from the clipped start point along the unit
            # direction; |D| = nd without overflow or underflow (inf for |D| beyond float64
            # only weakens the limit)
            start = (O + s0 * D) - centre  # the boxes are relative to the mesh's centre
            org = wp.vec3f(wp.float32(start[0]), wp.float32(start[1]), wp.float32(start[2]))
            e = D / m
            ne = wp.length(e)
            nd = m * ne
            rcp = reciprocal(wp.vec3f(wp.float32(e[0] / ne), wp.float32(e[1] / ne),
                                      wp.float32(e[2] / ne)))
            margin = wp.float64(1e-5) * (km.ONE + wp.abs(s0) + wp.abs(s1))
            maxd = wp.float32(((s1 - s0) + margin) * nd)
            stack = Stack()  # postponed children: link slot 2 node + child
            sp = int(0)
            cur = int(0)  # the current child: node cur (cnt 0) or the leaf rows [cur, cur + cnt)
            cnt = int(0)
            go = int(1)
            while go != 0:
                nxt = int(0)
                if cnt > 0:
                    for r in range(cur, cur + cnt):
                        h = km.row_hit(O, D, rows, r, cull)
                        if km.accept(h[0], lo, hi, near, far):
                            key = km.hit_key(h[0], items[r])
                            if key < best:
                                best = key
                                won = r
                                maxd = wp.min(maxd, wp.float32(((h[0] - s0) + margin) * nd))
                else:
                    t = spans(boxes, cur, org, rcp)
                    h0 = t[0] <= t[1] and t[0] <= maxd
                    h1 = t[2] <= t[3] and t[2] <= maxd
                    c = int(-1)  # the child taken next
                    if h0 and h1:
                        c = int(0)
                        if t[2] < t[0]:
                            c = int(1)
                        stack[sp] = 2 * cur + 1 - c  # the farther child, for later
                        sp += 1
                    elif h0:
                        c = int(0)
                    elif h1:
                        c = int(1)
                    if c >= 0:  # (selects, not ln[c]: a dynamic index puts ln in local memory)
                        ln = node(links, cur)
                        cnt = wp.where(c == 0, ln[2], ln[3])
                        cur = wp.where(c == 0, ln[0], ln[1])
                        nxt = 1
                if nxt == 0:  # pop the nearest postponed child still within the limit
                    go = int(0)
                    while go == 0 and sp > 0:
                        sp -= 1
                        j = stack[sp] >> 1
                        cj = stack[sp] & 1
                        if pop_ok(boxes, j, cj, org, rcp, maxd):
                            ln = node(links, j)
                            cur = wp.where(cj == 0, ln[0], ln[1])
                            cnt = wp.where(cj == 0, ln[2], ln[3])
                            go = int(1)
            if won >= 0:
                h = km.row_hit(O, D, rows, won, cull)
                bb = wp.vec3d(h[1], h[2], h[3])
        km.write_hit(i, best, bb, depth, face, bary)

    return raycast


def upload(dm, tree: BoxTree, vector: bool = False):
    """(rows, items, boxes, links) Warp arrays on ``dm.device``: leaf position r's float64
    triangle and face index, and the tree (vector=True: boxes as (3 nodes,) vec4f, links as
    (nodes,) vec4i, for ``own_tree_caster(..., vector=True)``)."""
    faces = dm.valid_faces[tree.order]
    width = dm.faces.shape[1] * dm.world_dim
    P = dm.vertices[dm.faces[faces]].reshape(len(faces), width)
    return (wp.array(P, dtype=wp.float64, device=dm.device),
            wp.array(faces.astype(np.int32), dtype=wp.int32, device=dm.device),
            wp.array(tree.boxes.reshape(-1, 4), dtype=wp.vec4f, device=dm.device) if vector else
            wp.array(tree.boxes, dtype=wp.float32, device=dm.device),
            wp.array(tree.links, dtype=wp.vec4i, device=dm.device) if vector else
            wp.array(tree.links, dtype=wp.int32, device=dm.device))
