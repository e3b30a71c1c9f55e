"""The ray casters' bounding-volume hierarchy: a binary tree over float32 boxes, built on the host
by binned surface-area heuristic, laid out for a nearest-child-first traversal (``kernels/bvh.py``).

Layout (``BoxTree``): node j holds the boxes of both its children, so a traversal step reads one
node and tests two boxes; a child is either another node or a leaf, a run of consecutive
positions of ``order`` (the items in leaf order). The tree is built in numpy with stable sorts
only, so the same boxes give the same tree on every machine, and it is uploaded unchanged to
every device: CPU and CUDA traverse the same nodes.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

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
