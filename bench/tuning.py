"""Tuning run on the GPU for the choices the ray caster makes by measurement: its register caps
and thread tile (``kernels/mesh.py`` ``RAYCAST_MAX_REGISTERS``, ``RAYCAST_FILTERED_MAX_REGISTERS``,
``RAYCAST_TILE``; the library as called, the exact caster alone with ``RAY_FILTER`` off, the
filtered caster's two launches at other caps), beside two
yardsticks: the caster on camkernels' own tree (bench/own_bvh.py: nearest-child-first traversal,
exact, bit-identical; several builder settings; nodes in scalar or 16-byte loads) and Warp's own float32 ``mesh_query_ray`` on a
``wp.Mesh`` (not exact: it differs near edges), in the same tiles.

    python bench/tuning.py raycast --device cuda:0 --faces 1000000 --width 1920 --height 1080
    python bench/tuning.py curvecast ...   (the para-perspective curve caster's variants)

Each configuration renders bench/mesh.py's height field and is checked bit for bit against the
library; printed: the median GPU time of the caster's kernel (Warp's CUDA activity timer) and the
median wall time of a call. The variants are separate Warp modules, which ``python
bench/device_prep.py --tuning`` compiles ahead of a visit. Not a test.
"""

import argparse
import functools
import inspect
import json
import re
import statistics
import sys
import time

import numpy as np

sys.path.insert(0, __file__.rsplit("/", 1)[0])

#: Register caps of the library's caster tried in its tiles and blocks.
LIBRARY_CAPS = [72, 96]
#: Thread tiles of the library's caster tried at its register cap.
RAYCAST_TILES = [(4, 8)]
#: Register caps of the own-tree caster, and builder settings of the trees it is tried on
#: (``own_bvh.build``; the first: the defaults).
OWN_CAPS = [80, 96, 128]
#: Register caps of the library's filtered caster's two launches (``kernels/mesh.py``
#: ``RAYCAST_FILTERED``, ``RAYCAST_RESOLVE``), each tried with the other's library kernel.
FILTERED_CAPS = [48, 64, 72]
RESOLVE_CAPS = [56, 64, 80]
#: Register caps of the first launch's traversal variants (TRAVERSALS).
TRAVERSAL_CAPS = [56]
#: The float32 filter's error factor before 2026-12-13 (``kernels/mesh.py`` ``FILTER_KAPPA``),
#: timed beside the library's (variant ("filter", "kappa", KAPPA_BEFORE)).
KAPPA_BEFORE = 64.0
TREES = [{}, {"leaf_max": 8, "step_cost": 2.0}]
#: Warp BVHs (constructor, leaf_size) the library's caster is timed on besides its own tree
#: (``camkernels.mesh``: SAH, ``BVH_LEAF_SIZE``), and the ``wp.Mesh`` BVHs of the bare query.
WARP_TREES = [("sah", 2), ("sah", 4), ("cubql", 1), ("cubql", 4), ("lbvh", 1)]
BARE_TREES = [("sah", 4), ("sah", 1), ("cubql", 4)]


def bare_caster(block: int):
    """Warp's own float32 closest hit (``mesh_query_ray`` on a ``wp.Mesh``), one ray per pixel
    centre in the library's thread tiles: the floor the issue's 0.47 ms was measured with."""
    import warp as wp

    from camkernels.kernels import mesh as km

    @wp.kernel(enable_backward=False, module="unique", module_options={"fuse_fp": False, "block_dim": block})
    def raycast_bare(mesh: wp.uint64, cams: wp.array(dtype=km.RayStage), width: int, height: int,
                     tiles: wp.vec4i, depth: wp.array(dtype=wp.float32), face: wp.array(dtype=wp.int64)):
        """Nearest float32 hit of the pixel's ray."""
        p = km.tile_pixel(wp.tid(), tiles, width, height)
        if p[1] < 0:
            return
        i = p[1] * width + p[2]
        rd = km.ray_from_stage(cams[0], wp.float64(p[2]) + wp.float64(0.5), wp.float64(p[1]) + wp.float64(0.5))
        O = wp.vec3f(wp.float32(rd[0, 0]), wp.float32(rd[0, 1]), wp.float32(rd[0, 2]))
        D = wp.vec3f(wp.float32(rd[1, 0]), wp.float32(rd[1, 1]), wp.float32(rd[1, 2]))
        q = wp.mesh_query_ray(mesh, O, D, wp.float32(1.0e30))
        if q.result:
            depth[i] = q.t
            face[i] = wp.int64(q.face)
        else:
            depth[i] = wp.float32(wp.inf)
            face[i] = wp.int64(-1)

    return raycast_bare


def raycast_variants() -> dict:
    """The ray-caster kernels (pinhole family) compared, each in a module of its own."""
    from camkernels.kernels import mesh as km

    import own_bvh

    out = {}
    for regs in LIBRARY_CAPS:
        out["library", regs] = km._make_raycast(
            km.ray_from_stage, km.RayStage, module="unique", cuda_max_registers=regs,
            module_options={"fuse_fp": False, "block_dim": km.RAYCAST_BLOCK_DIM})
    for regs in OWN_CAPS:
        out["own_tree", regs] = own_bvh.own_tree_caster(regs, km.RAYCAST_BLOCK_DIM)
        out["own_tree_vector", regs] = own_bvh.own_tree_caster(regs, km.RAYCAST_BLOCK_DIM, vector=True)
    out["bare", 128] = bare_caster(128)
    return out


def filtered_variants() -> dict:
    """The library's filtered caster (pinhole family): its float32 traversal at each of
    FILTERED_CAPS and its float64 tests at each of RESOLVE_CAPS, a module each."""
    from camkernels.kernels import mesh as km

    opts = {"module": "unique", "module_options": {"fuse_fp": False, "block_dim": km.RAYCAST_BLOCK_DIM}}
    out = {("filter", regs): km._make_raycast_filtered(km.ray_from_stage, km.RayStage, cuda_max_registers=regs, **opts)
           for regs in FILTERED_CAPS}
    out.update({("resolve", regs): km._make_raycast(km.ray_from_stage, km.RayStage, finish=True,
                                                     cuda_max_registers=regs, **opts) for regs in RESOLVE_CAPS})
    # register spills (and the traversal stack) in shared memory, at the blocks per SM of the
    # library's caps (CUDA 13 toolkits; otherwise the option is ignored)
    blocks = {"filter": 65536 // (km.RAYCAST_BLOCK_DIM * km.RAYCAST_FILTERED_MAX_REGISTERS)}
    smem = dict(opts, enable_cuda_smem_spilling=True)
    out["filter", "smem"] = km._make_raycast_filtered(
        km.ray_from_stage, km.RayStage, launch_bounds=(km.RAYCAST_BLOCK_DIM, blocks["filter"]), **smem)
    variants = traversal_variants()
    for name in TRAVERSALS:
        trav, trav_n = variants[name]
        for regs in TRAVERSAL_CAPS:
            out["filter", name, regs] = km._make_raycast_filtered(
                km.ray_from_stage, km.RayStage, traverse=trav, traverse_n=trav_n, cuda_max_registers=regs, **opts)
    trav, trav_n, ray = variants["kappa"]
    out["filter", "kappa", KAPPA_BEFORE] = km._make_raycast_filtered(
        km.ray_from_stage, km.RayStage, traverse=trav, traverse_n=trav_n, ray_filter=ray,
        cuda_max_registers=km.RAYCAST_FILTERED_MAX_REGISTERS, **opts)
    return out


#: Traversal loops of the first launch tried besides the library's while-while loop
#: (``kernels/mesh.py`` ``_TRAVERSE_LOOP``), from the same node and leaf steps: "ifif", one node
#: or one leaf an iteration (the loop before 2026-12-13: 0.542 against 0.508 ms for both launches
#: on an H100). (Tried and dropped the same day: while-while with the first leaf postponed until
#: every ray of the warp has one, Aila and Laine's speculative traversal, 0.769 against 0.506 ms
#: on an H200.)
TRAVERSALS = {"ifif": r"""
    for (;;) {
        if ((node >> 62) != 0) {
@LEAF@            if (sp == 0)
                break;
            node = stack[--sp];
            continue;
        }
@NODE@    }
done:
"""}


def traversal_source(name: str) -> str:
    """``kernels/mesh.py``'s ``_FILTER_TRAVERSE`` (unformatted) with TRAVERSALS[name]'s loop."""
    from camkernels.kernels import mesh as km

    node, leaf = km._NODE_STEP[1:], km._LEAF_STEP[1:]
    return (km._TRAVERSE_HEAD[1:] + TRAVERSALS[name][1:].replace("@NODE@", node).replace("@LEAF@", leaf)
            + km._TRAVERSE_TAIL[1:])


@functools.lru_cache(maxsize=None)
def traversal_variants() -> dict:
    """{name: (traverse, traverse_n)}: the two passes (``km.filter_traverse``,
    ``km.filter_traverse_n``) of each TRAVERSALS variant, Warp native functions of their own
    (written to a module file, which Warp needs for their source, and imported; once a process);
    and "kappa": (traverse, traverse_n, filter_ray) with the error factor KAPPA_BEFORE."""
    import importlib.util
    import tempfile

    import warp as wp

    from camkernels.kernels import mesh as km

    code = ["import warp as wp", "from camkernels.kernels import mesh as km", ""]
    for name in TRAVERSALS:
        src = traversal_source(name)
        for lib, parts, ret in ((km.filter_traverse, km._PARTS2, "wp.vec4i"),
                                (km.filter_traverse_n, km._PARTS_N, "km.SlotsN")):
            code += ["", f"@wp.func_native({src % parts!r})",
                     f"def {lib.key}_{name}(bvh: wp.uint64, rows32: wp.array(dtype=wp.vec4f), org: wp.vec3f, "
                     "e: wp.vec3f, rcp: wp.vec3f, kb: wp.float32, cull: int, maxd: wp.float32, m32: wp.float32, "
                     f"lim: wp.float32) -> {ret}:", f'    """``{lib.key}`` traversing as {name}."""', "    ...", ""]
    # the filter with the error factor it had until 2026-12-13 (KAPPA_BEFORE): both passes, and
    # filter_ray's source with the factor replaced
    ka = repr(float(wp.float32(KAPPA_BEFORE * (km._U32 + km._U64)))) + "f"
    for lib, parts, ret in ((km.filter_traverse, km._PARTS2, "wp.vec4i"), (km.filter_traverse_n, km._PARTS_N, "km.SlotsN")):
        code += ["", f"@wp.func_native({km._FILTER_TRAVERSE % dict(parts, ka=ka)!r})",
                 f"def {lib.key}_kappa(bvh: wp.uint64, rows32: wp.array(dtype=wp.vec4f), org: wp.vec3f, "
                 "e: wp.vec3f, rcp: wp.vec3f, kb: wp.float32, cull: int, maxd: wp.float32, m32: wp.float32, "
                 f"lim: wp.float32) -> {ret}:", f'    """``{lib.key}`` with KAPPA_BEFORE."""', "    ...", ""]
    ray = inspect.getsource(km.filter_ray.func)
    if "FILTER_KAPPA * _U32" not in ray:
        raise RuntimeError("kernels/mesh.py's filter_ray lost the factor this variant replaces")
    code += ["", "from camkernels.kernels.mesh import FILTER_KAPPA64, ONE, _U32, _U64, divided, ray_length  # noqa", "",
             ray.replace("def filter_ray(", "def filter_ray_kappa(").replace("FILTER_KAPPA * _U32",
                                                                              f"{KAPPA_BEFORE!r} * _U32")]
    path = f"{tempfile.mkdtemp()}/camkernels_traversals.py"
    with open(path, "w") as f:
        f.write("\n".join(code))
    spec = importlib.util.spec_from_file_location("camkernels_traversals", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    out = {name: (getattr(mod, f"filter_traverse_{name}"), getattr(mod, f"filter_traverse_n_{name}"))
           for name in TRAVERSALS}
    out["kappa"] = (mod.filter_traverse_kappa, mod.filter_traverse_n_kappa, mod.filter_ray_kappa)
    return out


#: Parts of the first launch timed alone: "pixel" (the thread's pixel and face written), "ray"
#: (also the float64 ray, its span clipped to the mesh's box and the filter's float32 ray, every
#: value of which is folded into face; until 2026-12-13 02:50 UTC only some were: 0.057 ms on an
#: H100 then, a lower bound).
FIRST_PARTS = ("pixel", "ray")


def first_launch_parts() -> dict:
    """One kernel per FIRST_PARTS entry (the first launch's signature), a module each; what it
    computes is folded into face (a timing, not the library)."""
    import warp as wp

    from camkernels.kernels import mesh as km

    pixel_ray = km._pixel_ray(km.ray_from_stage, km.RayStage)

    def make(part):
        @wp.kernel(enable_backward=False, module="unique", name=f"raycast_filtered_{part}",
                   cuda_max_registers=km.RAYCAST_FILTERED_MAX_REGISTERS,
                   module_options={"fuse_fp": False, "block_dim": km.RAYCAST_BLOCK_DIM})
        def floor(bvh: wp.uint64, rows32: wp.array(dtype=wp.vec4f), cams: wp.array(dtype=km.RayStage),
                  span: wp.array2d(dtype=wp.float64), box_lo: wp.vec3d, box_hi: wp.vec3d, centre: wp.vec3d,
                  width: int, height: int, cull: int, tiles: wp.vec4i, t0: int, depth: wp.array(dtype=wp.float32),
                  face: wp.array(dtype=wp.int64), bary: wp.array2d(dtype=wp.float32)):
            """A part of the first launch (FIRST_PARTS)."""
            p = km.tile_pixel(wp.tid() + t0, tiles, width, height)
            if p[1] < 0:
                return
            ci = p[0]
            i = (ci * height + p[1]) * width + p[2]
            k = wp.int64(0)
            if wp.static(part == "ray"):
                O, D = pixel_ray(cams[ci], p[2], p[1])
                s0, s1, cast = km.clipped_span(O, D, span[ci, 0], span[ci, 1], box_lo, box_hi)
                if cast:
                    org, e, rcp, kb, maxd, m32, lim = km.filter_ray(O, D, s0, s1, centre)
                    v = ((org[0] + org[1]) + (org[2] + e[0])) + ((e[1] + e[2]) + (rcp[0] + rcp[1]))
                    k = wp.int64(km.int_bits((v + (rcp[2] + kb)) + ((maxd + m32) + lim)) & 1)
            face[i] = k

        return floor

    return {part: make(part) for part in FIRST_PARTS}


#: Parts of the float64 launch timed alone, after the library's first launch (not the library's
#: buffers: ``identical`` is False for them): "floor" reads each pixel's slots and writes the
#: empty values, "rows" also loads the float64 rows of its two slots, "two" tests the two-slot
#: pixels in float64 as the library does, without the code for pixels with more.
RESOLVE_PARTS = ("floor", "rows", "two")


def resolve_parts() -> dict:
    """One kernel per RESOLVE_PARTS entry (the float64 launch's signature), a module each."""
    import warp as wp

    from camkernels.kernels import mesh as km

    pixel_ray = km._pixel_ray(km.ray_from_stage, km.RayStage)

    def make(part):
        @wp.kernel(enable_backward=False, module="unique", name=f"raycast_resolve_{part}",
                   cuda_max_registers=km.RAYCAST_RESOLVE_MAX_REGISTERS,
                   module_options={"fuse_fp": False, "block_dim": km.RAYCAST_BLOCK_DIM})
        def ablation(rows: wp.array2d(dtype=wp.float64), items: wp.array(dtype=wp.int32), bvh: wp.uint64,
                     cams: wp.array(dtype=km.RayStage), span: wp.array2d(dtype=wp.float64), box_lo: wp.vec3d,
                     box_hi: wp.vec3d, centre: wp.vec3d, width: int, height: int, near: wp.float64,
                     far: wp.float64, lo: wp.float64, hi: wp.float64, cull: int, tiles: wp.vec4i, t0: int,
                     depth: wp.array(dtype=wp.float32), face: wp.array(dtype=wp.int64),
                     bary: wp.array2d(dtype=wp.float32)):
            """A part of the float64 launch (RESOLVE_PARTS)."""
            p = km.tile_pixel(wp.tid() + t0, tiles, width, height)
            if p[1] < 0:
                return
            ci = p[0]
            i = (ci * height + p[1]) * width + p[2]
            k = face[i]
            best = wp.int64(km.EMPTY)
            hb = wp.vec4d(km.ZERO, km.ZERO, km.ZERO, km.ZERO)
            if k > wp.int64(0):
                if wp.static(part == "rows"):
                    t = km.ZERO
                    for j in range(2):
                        r = km.slot(k, j)
                        if r >= 0:
                            for c in range(9):
                                t += rows[r, c]
                    best = km.hit_key(t, 0)
                if wp.static(part == "two"):
                    O, D = pixel_ray(cams[ci], p[2], p[1])
                    for j in range(2):
                        best, hb = km.resolve(O, D, rows, items, km.slot(k, j), cull, lo, hi, near, far, best, hb)
            km.write_hit(i, best, wp.vec3d(hb[1], hb[2], hb[3]), depth, face, bary)

        return ablation

    return {part: make(part) for part in RESOLVE_PARTS}


def build_ms(fn, sync) -> tuple:
    """(fn(), wall ms of the call with the device synchronised before and after)."""
    sync()
    t = time.perf_counter()
    res = fn()
    sync()
    return res, 1e3 * (time.perf_counter() - t)


def gpu_ms(fn, repeats: int, sync) -> tuple[float, float, dict]:
    """Median wall ms, median summed kernel ms of one call, and the median ms per kernel name."""
    import warp as wp

    from points import timed

    walls = timed(fn, repeats, 1, sync)
    totals, per = [], {}
    for _ in range(repeats):
        with wp.ScopedTimer("k", cuda_filter=wp.TIMING_KERNEL, synchronize=True, print=False) as st:
            fn()
        totals.append(sum(r.elapsed for r in st.timing_results))
        names: dict = {}
        for r in st.timing_results:
            names[r.name] = names.get(r.name, 0.0) + r.elapsed
        for k, v in names.items():
            per.setdefault(k, []).append(v)
    return (1e3 * statistics.median(walls), statistics.median(totals),
            {k: statistics.median(v) for k, v in per.items()})


def tune_raycast(a, dev, sync, rows) -> None:
    """The library's render, its kernel at other register caps and tiles, and the yardsticks,
    each checked bit for bit against the library's render (the bare query: counted)."""
    import warp as wp

    import camkernels as ck
    from camkernels.kernels import mesh as km
    from mesh import camera, height_field

    import own_bvh

    V, F = height_field(a.faces)
    cam = camera(a.width, a.height)
    dm = ck.prepare_mesh(V, F, device=dev, bvh="sah")
    bvh, items = dm.bvh()
    print(f"Warp SAH BVH build {dm.bvh_build_ms:.0f} ms", flush=True)
    want = ck.render_mesh(dm, None, cam, a.width, a.height, method="raycast")

    def record(what, fn, out):
        if what != ("library", km.RAYCAST_MAX_REGISTERS, km.RAYCAST_TILE) and not re.search(a.only, str(what)):
            return
        wall, total_ms, per = gpu_ms(fn, a.repeats, sync)
        res = fn() or out
        f = res[1].numpy().reshape(want.face.shape)
        same = (np.array_equal(f, want.face) and res[0].numpy().tobytes() == want.depth.tobytes()
                and (what[0] == "bare" or res[2].numpy().tobytes() == want.bary.tobytes()))
        ray_ms = sum(v for k, v in per.items() if "raycast" in k)
        rows.append({"variant": what, "raycast_ms": ray_ms, "kernels_ms": total_ms, "wall_ms": wall,
                     "identical": same, "faces_differing": int((f != want.face).sum())})
        print(f"{what}: kernel {ray_ms:.3f} ms  wall {wall:.3f} ms  identical={same} "
              f"(faces differing: {int((f != want.face).sum())})", flush=True)

    def library():
        r = ck.render_mesh(dm, None, cam, a.width, a.height, method="raycast", as_numpy=False)
        return r.depth, r.face, r.bary

    record(("library", km.RAYCAST_MAX_REGISTERS, km.RAYCAST_TILE), library, None)
    saved_tile = km.RAYCAST_TILE
    for tile in RAYCAST_TILES:
        km.RAYCAST_TILE = tile
        record(("library", km.RAYCAST_MAX_REGISTERS, tile), library, None)
    km.RAYCAST_TILE = saved_tile
    saved_filter = dict(ck.mesh.RAY_FILTER)
    ck.mesh.RAY_FILTER.update(cpu=False, cuda=False)
    record(("library_exact", km.RAYCAST_MAX_REGISTERS, km.RAYCAST_TILE), library, None)
    ck.mesh.RAY_FILTER.update(saved_filter)
    args = ck._render_args.render_args(cam, a.width, a.height)
    span = wp.array([ck.mesh._depth_span(cam, dm.bounds, args.near, args.far)], dtype=wp.float64, device=dev)
    _, params = ck.mesh._ray_params([cam], dev)
    box = ck.mesh._ray_box(dm)
    tiles, total = ck.mesh._ray_tiles(1, a.width, a.height)
    lo, hi = cam.depth_domain
    n = a.width * a.height
    out = (wp.empty(n, dtype=wp.float32, device=dev), wp.empty(n, dtype=wp.int64, device=dev),
           wp.empty((n, 3), dtype=wp.float32, device=dev))
    common = [params, span, box[0], box[1], box[2], a.width, a.height, args.near, args.far, lo, hi, 0, tiles, 0, *out]
    block = {"block_dim": km.RAYCAST_BLOCK_DIM} if dev.startswith("cuda") else {}
    lb, ub = dm.boxes()
    trees = []
    for opts in TREES if re.search(a.only, "('own_tree") else []:
        t = time.perf_counter()
        tree = own_bvh.build(lb, ub, **opts)
        print(f"own tree {opts}: build {1e3 * (time.perf_counter() - t):.0f} ms, {len(tree.boxes)} nodes, "
              f"depth {tree.depth}", flush=True)
        trees.append((opts, own_bvh.upload(dm, tree), own_bvh.upload(dm, tree, vector=True)))
    for ctor, leaf in WARP_TREES:
        if not re.search(a.only, str(("library", km.RAYCAST_MAX_REGISTERS, ctor, leaf))):
            continue
        tree, ms = build_ms(lambda: wp.Bvh(wp.array(lb, dtype=wp.vec3f, device=dev),  # noqa: B023
                                           wp.array(ub, dtype=wp.vec3f, device=dev),
                                           constructor=ctor, leaf_size=leaf), sync)  # noqa: B023
        print(f"Warp {ctor} BVH, leaves of {leaf}: build {ms:.0f} ms", flush=True)
        inputs = [dm.rows(), items, wp.uint64(tree.id), *common]
        record(("library", km.RAYCAST_MAX_REGISTERS, ctor, leaf), lambda: wp.launch(  # noqa: B023
            km.RAYCAST["stage"], dim=total, device=dev, inputs=inputs, **block), out)  # noqa: B023
    variants = filtered_variants()
    lib = {"filter": km.RAYCAST_FILTERED["stage"], "resolve": km.RAYCAST_RESOLVE["stage"]}
    finputs = [wp.uint64(bvh.id), dm.rows32(), params, span, box[0], box[1], box[2], a.width, a.height, 0, tiles, 0,
               *out]
    rinputs = [dm.rows(), items, wp.uint64(bvh.id), *common]
    wp.launch(lib["filter"], dim=total, device=dev, inputs=finputs, **block)  # the first launch's own output
    first = out[1].numpy()
    two = ((first & 0xFFFFFFFF) > 0) & ((first >> 32) > 0) & (first > 0)
    kinds = {"none": int((first == 0).sum()), "two": int(two.sum()), "one": int(((first > 0) & ~two).sum()),
             "wide": int(((first < 0) & (first != km.REDO.value)).sum()), "redo": int((first == km.REDO.value).sum())}
    print(f"first launch's pixels: {kinds}", flush=True)
    rows.append({"variant": "first_launch_pixels", **kinds})
    for key, kern in variants.items():
        two = dict(lib, **{key[0]: kern})

        def both(two=two):
            wp.launch(two["filter"], dim=total, device=dev, inputs=finputs, **block)
            wp.launch(two["resolve"], dim=total, device=dev, inputs=rinputs, **block)

        record(("library_filtered", *key), both, out)
    for part, kern in first_launch_parts().items():
        record(("first_launch", part), lambda: wp.launch(kern, dim=total, device=dev, inputs=finputs,  # noqa: B023
                                                         **block), out)
    for part, kern in resolve_parts().items():  # the float64 launch's parts (after the first launch)
        def parts(kern=kern):
            wp.launch(lib["filter"], dim=total, device=dev, inputs=finputs, **block)
            wp.launch(kern, dim=total, device=dev, inputs=rinputs, **block)

        record(("library_filtered", "resolve_part", part), parts, out)
    for key, kern in raycast_variants().items():
        runs = []
        if key[0] == "library":
            runs.append((key, [dm.rows(), items, wp.uint64(bvh.id), *common]))
        elif key[0] == "own_tree":
            runs += [((*key, str(opts)), [*arrays, *common]) for opts, arrays, _ in trees]
        elif key[0] == "own_tree_vector":
            runs += [((*key, str(opts)), [*arrays, *common]) for opts, _, arrays in trees]
        else:
            wmeshes = []  # kept alive while their runs launch
            for ctor, leaf in BARE_TREES:
                wm, ms = build_ms(lambda: wp.Mesh(  # noqa: B023
                    points=wp.array(dm.vertices, dtype=wp.vec3f, device=dev),
                    indices=wp.array(dm.faces.astype(np.int32).ravel(), dtype=wp.int32, device=dev),
                    bvh_constructor=ctor, bvh_leaf_size=leaf), sync)  # noqa: B023
                print(f"wp.Mesh {ctor}, leaves of {leaf}: build {ms:.0f} ms", flush=True)
                wmeshes.append(wm)
                runs.append(((*key, ctor, leaf), [wm.id, params, a.width, a.height, tiles, out[0], out[1]]))
        for what, inputs in runs:
            record(what, lambda: wp.launch(kern, dim=total, device=dev, inputs=inputs, **block), out)  # noqa: B023


#: Para-perspective curve caster variants: (registers cap or None, block_dim, thread tiles or None).
CURVE_VARIANTS = [(None, 256, None), (None, 128, (8, 4)), (128, 128, (8, 4)), (96, 128, (8, 4)),
                  (80, 128, (8, 4)), (64, 128, (8, 4))]


def curvecast_variants() -> dict:
    """One para-perspective caster per CURVE_VARIANTS entry, each in a module of its own."""
    from camkernels.kernels import mesh as km

    out = {}
    for regs, block, tile in CURVE_VARIANTS:
        opts = {"module": "unique", "module_options": {"fuse_fp": False, "block_dim": block}}
        if regs is not None:
            opts["cuda_max_registers"] = regs
        out[regs, block, tile] = km._make_curvecast(**opts)
    return out


def tune_curvecast(a, dev, sync, rows) -> None:
    """The curve caster's variants on bench/mesh.py's height field through the para-perspective
    approximation of its pinhole, launched as camkernels.mesh._curvecast launches the library's."""
    import warp as wp

    import camkernels as ck
    from camkernels.kernels import mesh as km
    from camkernels.kernels.cameras import paraperspective as kpara
    from mesh import camera, height_field

    V, F = height_field(a.faces)
    cam = ck.ParaPerspective.from_pinhole(camera(a.width, a.height), 2.6)
    dm = ck.prepare_mesh(V, F, device=dev, bvh="sah")
    want = ck.render_mesh(dm, None, cam, a.width, a.height, method="raycast")
    wall, total_ms, per = gpu_ms(lambda: ck.render_mesh(dm, None, cam, a.width, a.height, method="raycast",
                                                        as_numpy=False), a.repeats, sync)
    print(f"library curve caster: kernels {total_ms:.3f} ms  wall {wall:.3f} ms", flush=True)
    rows.append({"variant": "library", "kernels_ms": total_ms, "wall_ms": wall})
    Vd, extent, bvh, items = dm.frame_bvh(cam.linear_stage())
    args = ck._render_args.render_args(cam, a.width, a.height)
    span = wp.array([ck.mesh._depth_span(cam, dm.bounds, args.near, args.far)], dtype=wp.float64, device=dev)
    n = a.width * a.height
    out = (wp.empty(n, dtype=wp.float32, device=dev), wp.empty(n, dtype=wp.int64, device=dev),
           wp.empty((n, 3), dtype=wp.float32, device=dev))
    saved = km.RAYCAST_TILE
    for (regs, block, tile), kern in curvecast_variants().items():
        km.RAYCAST_TILE = tile
        tiles, total = ck.mesh._ray_tiles(1, a.width, a.height)
        opt = {"block_dim": block} if dev.startswith("cuda") else {}
        inputs = [Vd, dm.F, items, wp.uint64(bvh.id), kpara.params(cam), span, extent,
                  ck.mesh.CURVE_PIECES, a.width, a.height, args.near, args.far, 0, tiles, 0, *out]
        fn = lambda: wp.launch(kern, dim=total, device=dev, inputs=inputs, **opt)  # noqa: E731,B023
        wall, total_ms, _ = gpu_ms(fn, a.repeats, sync)
        fn()
        same = (np.array_equal(out[1].numpy(), want.face.ravel())
                and out[0].numpy().tobytes() == want.depth.tobytes()
                and out[2].numpy().tobytes() == want.bary.tobytes())
        rows.append({"variant": ["curve", regs, block, tile], "kernel_ms": total_ms, "wall_ms": wall,
                     "identical": same})
        print(f"curvecast regs={regs} block={block} tile={tile}: kernel {total_ms:.3f} ms  wall "
              f"{wall:.3f} ms  identical={same}", flush=True)
    km.RAYCAST_TILE = saved


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("what", choices=["raycast", "curvecast"])
    ap.add_argument("--device", default="cuda:0")
    ap.add_argument("--faces", type=int, default=1_000_000)
    ap.add_argument("--width", type=int, default=1920)
    ap.add_argument("--height", type=int, default=1080)
    ap.add_argument("--repeats", type=int, default=15)
    ap.add_argument("--json")
    ap.add_argument("--only", default="", help="regex: time only the ray-caster variants whose label "
                    "matches (the library as committed always runs)")
    a = ap.parse_args(argv)

    import warp as wp

    wp.config.log_level = wp.LOG_WARNING
    wp.init()
    dev = str(wp.get_device(a.device))
    info = {"device": wp.get_device(dev).name, "warp": wp.__version__,
            "date": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()), "argv": sys.argv[1:]}
    print(info, flush=True)

    def sync():
        wp.synchronize_device(dev)

    rows: list[dict] = []
    {"raycast": tune_raycast, "curvecast": tune_curvecast}[a.what](a, dev, sync, rows)
    if a.json:
        with open(a.json, "w") as f:
            json.dump({"info": info, "rows": rows}, f, indent=1, default=str)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
