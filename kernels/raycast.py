"""The exact ray caster on a BVH, for every camera whose pixels back-project to straight rays
(triangle meshes, and the line camera's 2D segment meshes), and the Warp module that holds all
the ray casters' kernels.

Algorithm: one thread per pixel centre (in thread tiles, ``tile_pixel``); the pixel's ray
(``RayFamily.ray`` of its camera's model) is clipped to the mesh's padded box, then traverses a
float32 BVH over slightly enlarged face boxes (``wp.bvh_query_ray``) from the clipped start
point, relative to the boxes' centre. Each candidate is tested with the reference's float64
watertight test (``hit_triangle``; ``hit_segment`` in 2D), written out in the same order, and the
smallest ownership key (``keys.py``: depth32, face) wins; the traversal limit shrinks as hits are
found. The winner's barycentrics are recomputed after the traversal (same test, same numbers), so
the loop carries one key.

The watertight test (Woop, Benthin and Wald 2013): the vertices relative to the ray origin are
sheared so that the ray runs along its dominant axis, and the edge functions are 2D cross products
of those per-vertex values, so faces sharing a vertex or an edge see the same numbers and a ray
through a vertex or an edge never slips between them (2D segments: ``D x (v - O)`` per vertex).
A test that is not watertight (Moeller-Trumbore in float64) leaves holes in depth-map meshes,
whose vertices lie on the rays of pixel centres.

Known limits of the float32 BVH:

* one face 10^6 times farther out than the rest of the mesh widens every box by 1e-6 of that span
  (a float32 ray crossing the whole span is off by that much), and casting gets much slower; the
  rasterizer is unaffected;
* for a ray origin some 10^14 times the mesh's size away from it, the float64 test's own rounding
  (about an ulp of the origin) exceeds the boxes' pad, and a few pixels near face edges may
  differ from the reference without being marked ambiguous;
* where a pixel's ray lies in a face's plane (seen exactly edge-on), the float64 depth for that
  face is rounding noise and may lie outside its box, so which face wins depends on the traversal
  order (the filtered and exact casters may differ there); the reference marks such pixels
  ambiguous (``MESH_OFF_BOX``).

Buffers: ``rows`` (float64, one row per BVH item r: its triangle X0, X1, X2 in 9 columns, or its
segment X0, X1 in 4), ``items`` (int32: item r's face), ``span`` (float64 (M, 2): each camera's
depth span of the mesh, ``camkernels.raycast.depth_span``), the padded box and the centre, the
thread tiles (``camkernels.raycast.ray_tiles``); out: ``depth`` (float32, +inf empty), ``face``
(int64, -1 empty), ``bary`` (float32 x 3, x 2 for segments; zeros empty).

Kernels, one per ray family (``kernels/cameras``), all in the Warp module RAYCAST_MODULE:
``RAYCAST`` (this caster), and the filtered caster's two launches (``raycast_filtered.py``):
``RAYCAST_FILTERED`` (its float32 traversal) and ``RAYCAST_RESOLVE`` (this caster's ``finish``
mode: the float64 tests of the possible hits the first launch left in the pixel's buffers).
"""

import warp as wp

from .cameras import ray_families
from .keys import EMPTY, ONE, ZERO, finite
from .meshmath import (accept, clipped_span, cross2, hit_key, hit_triangle, make_pixel_ray, ray_length,
                       tile_pixel, write_hit)
from .raycast_filtered import FILTER_SLOTS, REDO, make_raycast_filtered, resolve, slot, wide_slot

#: The ray casters' Warp module (the curve caster's is ``kernels/curvecast.py``'s): compiled for
#: blocks of RAYCAST_BLOCK_DIM threads, each kernel with a register cap of its own. Uncapped,
#: Warp's BVH traversal and the float64 ray state take so many registers that the caster runs at
#: low occupancy; the caps below are chosen by measurement (bench/RESULTS.md).
RAYCAST_MODULE = "camkernels.kernels.raycast"
RAYCAST_BLOCK_DIM = 128
#: The exact caster's register cap.
RAYCAST_MAX_REGISTERS = 80
#: The filtered caster's: its float32 traversal, and its float64 tests (which contain the exact
#: traversal for the pixels left over).
RAYCAST_FILTERED_MAX_REGISTERS = 56
RAYCAST_RESOLVE_MAX_REGISTERS = 64
#: Pixels of a caster's thread tile (columns, rows), cut to the image: a warp's 32 rays are
#: neighbours in both directions and traverse the same BVH nodes (faster than row-major order on
#: the GPU and the CPU, bench/RESULTS.md). None: row-major order.
RAYCAST_TILE = (8, 4)

wp.set_module_options({"fuse_fp": False, "block_dim": RAYCAST_BLOCK_DIM}, module=RAYCAST_MODULE)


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
def row_hit(O: wp.vec3d, D: wp.vec3d, rows: wp.array2d(dtype=wp.float64), r: int, cull: int) -> wp.vec4d:
    """Ray / primitive test of packed row r: a triangle (X0, X1, X2), or a 2D segment (X0, X1)."""
    if rows.shape[1] == 4:
        return hit_segment(O, D, wp.vec3d(rows[r, 0], rows[r, 1], ZERO),
                           wp.vec3d(rows[r, 2], rows[r, 3], ZERO), cull)
    return hit_triangle(O, D, wp.vec3d(rows[r, 0], rows[r, 1], rows[r, 2]),
                        wp.vec3d(rows[r, 3], rows[r, 4], rows[r, 5]),
                        wp.vec3d(rows[r, 6], rows[r, 7], rows[r, 8]), cull)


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


def make_raycast(ray, Params, finish=False, **options):
    """The exact caster's kernel for the ray family (ray, Params); finish: the filtered caster's
    second launch instead (float64 tests of the possible hits the first left in the pixel's
    buffers, ``raycast_filtered.py``); ``options``: the kernel's module and register cap."""
    pixel_ray = make_pixel_ray(ray, Params)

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


#: The exact casters, by ray family of the registered camera models.
RAYCAST = {name: make_raycast(f.ray, f.Params, module=RAYCAST_MODULE, cuda_max_registers=RAYCAST_MAX_REGISTERS)
           for name, f in ray_families().items()}
#: The filtered casters' first launch (triangle meshes; ``camkernels.raycast.ray_caster``).
RAYCAST_FILTERED = {name: make_raycast_filtered(f.ray, f.Params, module=RAYCAST_MODULE,
                                                cuda_max_registers=RAYCAST_FILTERED_MAX_REGISTERS)
                    for name, f in ray_families().items()}
#: ... and their second.
RAYCAST_RESOLVE = {name: make_raycast(f.ray, f.Params, finish=True, module=RAYCAST_MODULE,
                                      cuda_max_registers=RAYCAST_RESOLVE_MAX_REGISTERS)
                   for name, f in ray_families().items()}
