"""Warp twin of ``camkernels/bvh.py``: ray tests against the nodes of a ``BoxTree`` and the
traversal stack. The tree's boxes are float32; a ray enters them as a float32 start point,
unit direction and reciprocal direction, and distances are measured from the start point."""

import warp as wp

from camkernels.bvh import STACK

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
