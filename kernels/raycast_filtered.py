"""The float32-filtered ray caster (triangle meshes): the exact caster's buffers, with most
candidate triangles rejected in float32 under a rigorous error bound instead of tested in float64.

Algorithm: one ray per pixel centre, in two launches.

1. ``raycast_filtered`` (``make_raycast_filtered``): the ray set up in float32 (``filter_ray``)
   traverses the BVH in float32 only, nearest child first, testing each candidate triangle in
   float32 (Moeller-Trumbore) with a bound on its error from the exact value (below). The
   traversal is C++ over Warp's BVH nodes, ``raycast_filtered.cpp`` (``filter_traverse``: two
   slots for possible hits, in registers; ``filter_traverse_n``: FILTER_SLOTS of them, for the
   pixels whose two overflow).
2. ``raycast_resolve`` (``kernels/raycast.py``, the exact caster's ``finish`` mode): the possible
   hits tested in float64 (``resolve``), the buffers written; the rare pixels with more possible
   hits than FILTER_SLOTS traversed exactly within the limit the first launch reached.

The bound: each Moeller-Trumbore term is within 9 u (u = 2^-24) of the product of its factors' L1
norms of its exact value, to first order (derived at FILTER_KAPPA; checked against exact rational
arithmetic by tests/test_ray_filter_bound.py); the filter allows FILTER_KAPPA = 16 u times that
product (27.7 u for the barycentric terms), which covers the float32 rounding of ray, triangle
and test with 1.8x to 3.5x to spare, and FILTER_MIN_NORM extends it to underflow. So a triangle
the filter rejects has an exact barycentric below zero by more than the bound, and the float64
watertight test, whose own rounding is about 2^-27 of that bound, rejects it too, unless a face
is some 10^7 times smaller than its distance from the ray origin: then the pixel lies far within
``MESH_EDGE_EPS`` of the edge, and the reference marks it ambiguous.

No list, counter or atomic is involved: a pixel's possible hits live in its own output buffers
(below), so the first launch holds no float64 state and stays within
RAYCAST_FILTERED_MAX_REGISTERS. The float64 tests of the rare crowded pixels (rays through a
vertex, coincident faces, depth ties) are chains of dependent operations that cost the same
wherever they run, so they stay in the second launch.

Buffers between the launches (the pixel's own output buffers, scratch until the second launch
writes them): ``face`` (int64) holds

* ``slots_key(c0, c1) >= 0``: two slots, BVH items ``c + 1`` in its low and high 32 bits (0: no
  possible hit, an empty pixel);
* ``~slots_key(c0, c1) < 0`` (not REDO): FILTER_SLOTS slots, the first two packed so, slot 2 in
  ``depth``'s bits, slots 3 to 5 in ``bary``'s (``float_bits``; ``wide_slot`` reads them);
* ``REDO``: more possible hits than that; ``depth`` holds the traversal limit reached (along the
  unit direction), within which the second launch traverses exactly.

``rows32`` (``camkernels.raycast.filter_rows``): per BVH item r, vec4f rows 3r, 3r + 1, 3r + 2:
X0 - centre, X1 - X0, X2 - X0 rounded to float32, each with its L1 norm (rounded up, at least
FILTER_MIN_NORM) in w.

Where it runs: ``camkernels.raycast.filter_enabled`` (a known Warp BVH layout and a self-test at
first use per device and BVH constructor).
"""

from pathlib import Path

import warp as wp

from .keys import ONE
from .meshmath import (accept, clipped_span, divided, hit_key, hit_triangle, make_pixel_ray, ray_length,
                       tile_pixel)

wp.set_module_options({"fuse_fp": False})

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
#: (an adversarial search with exact rational values reaches at most 0.9 of the first-order
#: bound, S's, a case tests/test_ray_filter_bound.py keeps). Its test rejects a triangle only
#: where the float64 test rejects it too. A wider factor only widens the band of unsure rays
#: (more pixels with two or more slots; bench/RESULTS.md).
FILTER_KAPPA = 16.0
#: The factor of the ray's float64 share of the bound (the start point's rounding and the float64
#: watertight test's, in world magnitudes, ``filter_ray``).
FILTER_KAPPA64 = 256.0
#: The least L1 norm the filter's rows hold (``camkernels.raycast.filter_rows``). The bounds above
#: are relative; a product below 2^-126 (or an input rounded to a subnormal) errs by up to 2^-150
#: absolutely instead. Errors not multiplied by a norm (at most 9 of them a term) are covered by
#: the allowances' constant pad (tiny, 1e-37); the others are 2^-150 times a norm at most twice
#: (in U: 2 |T|_1 from e x e2; in det: 2 |e1|_1; in S: 2 |e2|_1 from T x e1), and with every
#: norm, |a|_1 included, at least 2^-60 the slack of the allowance exceeds them (S's, the least:
#: 7u 2^-60 2^-60 |e2|_1 against 2^-149 |e2|_1). Without it a face with an edge of 10^-42
#: next to one of 10^8 could be rejected where it is hit (tests/test_ray_filter_bound.py).
FILTER_MIN_NORM = 2.0 ** -60
U32 = 2.0 ** -24
U64 = 2.0 ** -53
#: Slots of the second pass, for the pixels the first one's two overflow: as many as the pixel's
#: output buffers hold until the second launch writes them (face two, depth one, bary three).
FILTER_SLOTS = 6
#: ``face``'s mark of a pixel left to the exact traversal (module docstring). -2^62 is neither a
#: ``slots_key`` nor the complement of one: its complement's low half, 2^32 - 1, is no slot + 1
#: (items < 2^31).
REDO = wp.constant(wp.int64(-(2**62)))

#: The C++ body of the filtered traversal (``raycast_filtered.cpp``, package data).
TRAVERSE_SOURCE = (Path(__file__).parent / "raycast_filtered.cpp").read_text()


def traverse_source(slots: int) -> str:
    """The body of the traversal with ``slots`` slots: its two defines, then
    ``raycast_filtered.cpp``."""
    ka = repr(float(wp.float32(FILTER_KAPPA * (U32 + U64)))) + "f"
    return f"#define CK_FILTER_KA {ka}\n#define CK_FILTER_SLOTS {slots}\n" + TRAVERSE_SOURCE


SlotsN = wp.types.vector(length=FILTER_SLOTS + 2, dtype=wp.int32)


@wp.func_native(traverse_source(2))
def filter_traverse(bvh: wp.uint64, rows32: wp.array(dtype=wp.vec4f), org: wp.vec3f, e: wp.vec3f,
                    rcp: wp.vec3f, kb: wp.float32, cull: int, maxd: wp.float32, m32: wp.float32,
                    lim: wp.float32) -> wp.vec4i:
    """(slot 0, slot 1, overflow, limit bits) of the float32-filtered traversal."""
    ...


@wp.func_native(traverse_source(FILTER_SLOTS))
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
    """(org, e, rcp, kb, maxd, m32, lim) of the float32 filter for ray O + s D, s in (s0, s1):
    start point relative to the centre, unit direction, its reciprocal, the ray's share of the
    error bound, the initial limit, the margin, and the limit for certain hits."""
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
    kb = wp.float32(FILTER_KAPPA * U32) * no + wp.float32(wp.float64(FILTER_KAPPA64 * U64) * world)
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
def wide_slot(k: wp.int64, i: int, depth: wp.array(dtype=wp.float32), bary: wp.array2d(dtype=wp.float32),
              j: int) -> int:
    """Slot j of the FILTER_SLOTS the first launch left in pixel i's buffers (face k, depth, bary)."""
    if j < 2:
        return slot(~k, j)
    if j == 2:
        return int_bits(depth[i])
    return int_bits(bary[i, j - 3])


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


def make_raycast_filtered(ray, Params, **options):
    """The first launch's kernel for the ray family (ray, Params; ``kernels/cameras/_common.py``);
    ``options``: the kernel's module and register cap (``kernels/raycast.py``)."""
    pixel_ray = make_pixel_ray(ray, Params)

    @wp.kernel(enable_backward=False, **options)
    def raycast_filtered(bvh: wp.uint64, rows32: wp.array(dtype=wp.vec4f), cams: wp.array(dtype=Params),
                         span: wp.array2d(dtype=wp.float64), box_lo: wp.vec3d, box_hi: wp.vec3d,
                         centre: wp.vec3d, width: int, height: int, cull: int, tiles: wp.vec4i, t0: int,
                         depth: wp.array(dtype=wp.float32), face: wp.array(dtype=wp.int64),
                         bary: wp.array2d(dtype=wp.float32)):
        """One ray per pixel centre: the float32-filtered traversal; the pixel's possible hits left
        in its buffers for the second launch (module docstring)."""
        p = tile_pixel(wp.tid() + t0, tiles, width, height)
        if p[1] < 0:
            return
        ci = p[0]
        i = (ci * height + p[1]) * width + p[2]
        O, D = pixel_ray(cams[ci], p[2], p[1])
        k = wp.int64(0)
        s0, s1, cast = clipped_span(O, D, span[ci, 0], span[ci, 1], box_lo, box_hi)
        if cast:
            org, e, rcp, kb, maxd, m32, lim = filter_ray(O, D, s0, s1, centre)
            c = filter_traverse(bvh, rows32, org, e, rcp, kb, cull, maxd, m32, lim)
            k = slots_key(c[0], c[1])
            if c[2] != 0:  # more possible hits than two: again with FILTER_SLOTS, within the limit
                cn = filter_traverse_n(bvh, rows32, org, e, rcp, kb, cull, float_bits(c[3]), m32, lim)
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
