"""Tuning run on the GPU for the choices the ray caster makes by measurement: its register cap,
block size and thread tile (``kernels/mesh.py`` ``RAYCAST_MAX_REGISTERS``, ``RAYCAST_BLOCK_DIM``,
``RAYCAST_TILE``), beside two yardsticks: the float32-filtered caster of
bench/raycast_filter.py (exact, bit-identical to the library) and Warp's own float32
``mesh_query_ray`` on a ``wp.Mesh`` (not exact: it differs near edges), in the same tiles.

    python bench/tuning.py raycast --device cuda:0 --faces 1000000 --width 1920 --height 1080
    python bench/tuning.py curvecast ...   (the para-perspective curve caster's variants)
    python bench/tuning.py leaves ...      (the library's caster on BVHs of 1 to 8 faces a leaf)

Each configuration renders bench/mesh.py's height field and is checked bit for bit against the
library; printed: the median GPU time of the caster's kernel (Warp's CUDA activity timer) and the
median wall time of a call. The variants are separate Warp modules (``raycast_variants``), which
``python bench/device_prep.py --tuning`` compiles ahead of a visit (``--sweep``: the register and
block sweep in row-major order, as first measured). (A ``rounds`` mode tuned the point render's
rounds, measured slower and removed: bench/RESULTS.md.) Not a test.
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import time

import numpy as np

sys.path.insert(0, __file__.rsplit("/", 1)[0])

#: Ray caster variants: (cuda_max_registers or None, block_dim).
RAYCAST_VARIANTS = [(None, 256), (None, 128), (None, 64), (128, 256), (96, 256), (80, 256),
                    (64, 256), (96, 128), (64, 128), (128, 128), (112, 128), (80, 128), (72, 128),
                    (96, 64), (128, 64)]
#: Thread tiles of the ray caster tried with the library's register cap and block (None: rows).
RAYCAST_TILES = [(8, 4), (4, 8), (16, 8), (32, 4)]


def raycast_variants(sweep: bool = False) -> dict:
    """One ray-caster kernel (pinhole family) per variant, each in a module of its own."""
    from camkernels.kernels import mesh as km

    out = {}
    for regs, block in RAYCAST_VARIANTS if sweep else []:
        opts = {"module": "unique", "module_options": {"fuse_fp": False, "block_dim": block}}
        if regs is not None:
            opts["cuda_max_registers"] = regs
        out[regs, block] = km._make_raycast(km.ray_from_stage, km.RayStage, **opts)
    for regs in LIBRARY_CAPS:
        out["library", regs, km.RAYCAST_BLOCK_DIM] = km._make_raycast(
            km.ray_from_stage, km.RayStage, module="unique", cuda_max_registers=regs,
            module_options={"fuse_fp": False, "block_dim": km.RAYCAST_BLOCK_DIM})
    import raycast_filter as rf

    for regs, block, exact in FILTER_VARIANTS:
        out["filtered", regs, block, exact] = rf.filtered_caster(regs, block, exact=exact)
    for block in (128, 256):
        out["bare", block] = bare_caster(block)
    return out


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


#: Float32-filtered caster variants (bench/raycast_filter.py): (registers cap, block_dim, exact);
#: exact=False times its filtering traversal alone (no float64 resolve; buffers left empty).
FILTER_VARIANTS = [(80, 128, True), (72, 128, True), (64, 128, True), (56, 128, True),
                   (64, 128, False)]
#: Register caps of the library's caster tried in its tiles and blocks.
LIBRARY_CAPS = [64, 72, 88, 96]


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


def caster_setup(a, dev: str, dm, cam):
    """What ``camkernels.mesh._raycast`` passes the library's caster for one camera: (the launch
    arguments after rows and items, as a function of the BVH id), ray parameters, tiles, launch
    size, output buffers, and the library's own render to compare against."""
    import warp as wp

    import camkernels as ck

    args = ck._render_args.render_args(cam, a.width, a.height)
    span = wp.array([ck.mesh._depth_span(cam, dm.bounds, args.near, args.far)], dtype=wp.float64, device=dev)
    _, params = ck.mesh._ray_params([cam], dev)
    box = ck.mesh._ray_box(dm)
    tiles, total = ck.mesh._ray_tiles(1, a.width, a.height)
    lo, hi = cam.depth_domain
    n = a.width * a.height
    out = (wp.empty(n, dtype=wp.float32, device=dev), wp.empty(n, dtype=wp.int64, device=dev),
           wp.empty((n, 3), dtype=wp.float32, device=dev))
    want = ck.render_mesh(dm, None, cam, a.width, a.height, method="raycast")

    def common_from(bvh_id):
        return [wp.uint64(bvh_id), params, span, box[0], box[1], a.width, a.height, args.near,
                args.far, lo, hi, 0, tiles, 0, *out]

    return common_from, params, tiles, total, out, want


def tune_raycast(a, dev, sync, rows) -> None:
    import camkernels as ck
    from camkernels.kernels import mesh as km
    from mesh import camera, height_field

    V, F = height_field(a.faces)
    cam = camera(a.width, a.height)
    dm = ck.prepare_mesh(V, F, device=dev, bvh="sah")
    dm.bvh()
    saved = km.RAYCAST["stage"], km.RAYCAST_BLOCK_DIM, km.RAYCAST_TILE
    km.RAYCAST_TILE = None  # the variants in row-major order, as first measured
    base = None
    variants = raycast_variants(a.sweep)

    def measure_library(base):
        """Wall ms, kernels ms, caster ms of the library's render as now configured, whether its
        buffers equal ``base`` (the first measured), and base."""
        fn = lambda: ck.render_mesh(dm, None, cam, a.width, a.height, method="raycast", as_numpy=False)  # noqa: E731
        wall, total, per = gpu_ms(fn, a.repeats, sync)
        got = fn()
        got = tuple(x.numpy().tobytes() for x in (got.face, got.depth, got.bary))
        return (wall, total, sum(v for k, v in per.items() if "raycast" in k), base is None or got == base,
                base or got)

    for key, kern in variants.items():
        if isinstance(key[0], str):
            continue
        regs, block = key
        km.RAYCAST["stage"] = kern
        km.RAYCAST_BLOCK_DIM = block
        wall, total, ray_ms, same, base = measure_library(base)
        rows.append({"cuda_max_registers": regs, "block_dim": block, "raycast_ms": ray_ms,
                     "kernels_ms": total, "wall_ms": wall, "identical": same})
        print(f"raycast regs={regs} block={block}: kernel {ray_ms:.3f} ms  wall {wall:.3f} ms  "
              f"identical={same}", flush=True)
    km.RAYCAST["stage"], km.RAYCAST_BLOCK_DIM = saved[:2]
    for tile in RAYCAST_TILES:
        km.RAYCAST_TILE = tile
        wall, total, ray_ms, same, base = measure_library(base)
        rows.append({"cuda_max_registers": km.RAYCAST_MAX_REGISTERS, "block_dim": km.RAYCAST_BLOCK_DIM,
                     "tile": tile, "raycast_ms": ray_ms, "kernels_ms": total, "wall_ms": wall,
                     "identical": same})
        print(f"raycast library kernel, thread tile {tile}: kernel {ray_ms:.3f} ms  wall {wall:.3f} ms  "
              f"identical={same}", flush=True)
    km.RAYCAST_TILE = saved[2]
    # the candidates, launched as camkernels.mesh._raycast launches the library's caster
    import warp as wp

    import raycast_filter as rf

    bvh, items = dm.bvh()
    P = dm.vertices[dm.faces[dm.valid_faces]]
    packed = dm.rows()
    tris32 = wp.array(rf.packed_triangles(P), dtype=wp.float32, device=dev)
    common_from, params, tiles, total, out, want = caster_setup(a, dev, dm, cam)
    wmesh = None
    for key, kern in variants.items():
        if not isinstance(key[0], str):
            continue
        block = {"block_dim": key[-1] if key[0] == "bare" else key[2]} if dev.startswith("cuda") else {}
        common = common_from(bvh.id)
        if key[0] == "library":
            inputs = [packed, items] + common
        elif key[0] == "filtered":
            inputs = [packed, tris32, items] + common
        else:
            if wmesh is None:
                wmesh = wp.Mesh(points=wp.array(dm.vertices, dtype=wp.vec3f, device=dev),
                                indices=wp.array(dm.faces.astype(np.int32).ravel(), dtype=wp.int32, device=dev),
                                bvh_constructor="sah")
            inputs = [wmesh.id, params, a.width, a.height, tiles, out[0], out[1]]
        fn = lambda: wp.launch(kern, dim=total, device=dev, inputs=inputs, **block)  # noqa: E731,B023
        wall, total_ms, per = gpu_ms(fn, a.repeats, sync)
        fn()
        f = out[1].numpy().reshape(want.face.shape)
        same = (np.array_equal(f, want.face) and out[0].numpy().tobytes() == want.depth.tobytes()
                and (key[0] == "bare" or out[2].numpy().tobytes() == want.bary.tobytes()))
        rows.append({"variant": key, "per_kernel": per, "raycast_ms": total_ms, "wall_ms": wall, "identical": same,
                     "faces_differing": int((f != want.face).sum())})
        print(f"{key}: kernel {total_ms:.3f} ms  wall {wall:.3f} ms  identical={same} "
              f"(faces differing: {int((f != want.face).sum())})", flush=True)


def tune_leaves(a, dev, sync, rows) -> None:
    """The library's caster on BVHs with 1, 2, 4 and 8 faces a leaf (Warp's ``leaf_size``): a
    shallower tree means fewer dependent node loads a ray, larger leaves more candidates."""
    import warp as wp

    import camkernels as ck
    from camkernels.kernels import mesh as km
    from mesh import camera, height_field

    V, F = height_field(a.faces)
    cam = camera(a.width, a.height)
    dm = ck.prepare_mesh(V, F, device=dev, bvh="sah")
    lo, hi = dm.boxes()
    common_from, _, tiles, total, out, want = caster_setup(a, dev, dm, cam)
    _, items = dm.bvh()
    block = {"block_dim": km.RAYCAST_BLOCK_DIM} if dev.startswith("cuda") else {}
    for leaf in (1, 2, 4, 8):
        t = time.perf_counter()
        bvh = wp.Bvh(wp.array(lo, dtype=wp.vec3f, device=dev), wp.array(hi, dtype=wp.vec3f, device=dev),
                     constructor="sah", leaf_size=leaf)
        sync()
        build = 1e3 * (time.perf_counter() - t)
        inputs = [dm.rows(), items] + common_from(bvh.id)
        fn = lambda: wp.launch(km.RAYCAST["stage"], dim=total, device=dev, inputs=inputs, **block)  # noqa: E731,B023
        wall, total_ms, _ = gpu_ms(fn, a.repeats, sync)
        fn()
        same = (out[1].numpy().tobytes() == want.face.tobytes() and out[0].numpy().tobytes() == want.depth.tobytes()
                and out[2].numpy().tobytes() == want.bary.tobytes())
        rows.append({"leaf_size": leaf, "build_ms": build, "raycast_ms": total_ms, "wall_ms": wall,
                     "identical": same})
        print(f"leaf_size {leaf}: build {build:.0f} ms  kernel {total_ms:.3f} ms  wall {wall:.3f} ms  "
              f"identical={same}", flush=True)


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
    ap.add_argument("what", choices=["raycast", "curvecast", "leaves"])
    ap.add_argument("--device", default="cuda:0")
    ap.add_argument("--faces", type=int, default=1_000_000)
    ap.add_argument("--width", type=int, default=1920)
    ap.add_argument("--height", type=int, default=1080)
    ap.add_argument("--repeats", type=int, default=15)
    ap.add_argument("--sweep", action="store_true",
                    help="also the register / block sweep of the library caster in row-major order")
    ap.add_argument("--json")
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
    {"raycast": tune_raycast, "curvecast": tune_curvecast, "leaves": tune_leaves}[a.what](a, dev, sync, rows)
    if a.json:
        with open(a.json, "w") as f:
            json.dump({"info": info, "rows": rows}, f, indent=1, default=str)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
