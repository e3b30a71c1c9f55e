"""Tuning run on the GPU for the choices the ray caster makes by measurement: its register cap,
block size and thread tile (``kernels/mesh.py`` ``RAYCAST_MAX_REGISTERS``, ``RAYCAST_BLOCK_DIM``,
``RAYCAST_TILE``), and a candidate for the next change: ``raycast_packed``, the library's
triangle caster with each BVH item's float64 triangle in one contiguous row (one load per
candidate instead of the items -> faces -> vertices chain; the face index is read only on a hit).

    python bench/tuning.py raycast --device cuda:0 --faces 1000000 --width 1920 --height 1080

Each configuration renders bench/mesh.py's height field and is checked bit for bit against the
first; printed: the median GPU time of the caster's kernel (Warp's CUDA activity timer) and the
median wall time of a call. The variants are separate Warp modules (``raycast_variants``), which
``python bench/device_prep.py --tuning`` compiles ahead of a visit. (A ``rounds`` mode tuned the
point render's rounds, measured slower and removed: bench/RESULTS.md.) Not a test.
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


def raycast_variants() -> dict:
    """One ray-caster kernel (pinhole family) per variant, each in a module of its own."""
    from camkernels.kernels import mesh as km

    out = {}
    for regs, block in RAYCAST_VARIANTS:
        opts = {"module": "unique", "module_options": {"fuse_fp": False, "block_dim": block}}
        if regs is not None:
            opts["cuda_max_registers"] = regs
        out[regs, block] = km._make_raycast(km.ray_from_stage, km.RayStage, **opts)
    for regs, block in PACKED_VARIANTS:
        out["packed", regs, block] = packed_caster(regs, block)
    return out


def packed_caster(regs: int | None, block: int):
    """The library's pinhole-family ray caster, reading candidate triangles from a packed
    (items, 9) float64 array ordered like the BVH's items."""
    import warp as wp

    from camkernels.kernels import mesh as km

    opts = {"module": "unique", "module_options": {"fuse_fp": False, "block_dim": block}}
    if regs is not None:
        opts["cuda_max_registers"] = regs

    @wp.kernel(enable_backward=False, **opts)
    def raycast_packed(tris: wp.array2d(dtype=wp.float64), items: wp.array(dtype=wp.int32),
                       bvh: wp.uint64, cams: wp.array(dtype=km.RayStage),
                       span: wp.array2d(dtype=wp.float64), box_lo: wp.vec3d, box_hi: wp.vec3d,
                       width: int, height: int, near: wp.float64, far: wp.float64,
                       lo: wp.float64, hi: wp.float64, cull: int, tiles: wp.vec4i, t0: int,
                       depth: wp.array(dtype=wp.float32), face: wp.array(dtype=wp.int64),
                       bary: wp.array2d(dtype=wp.float32)):
        """The library's caster, triangles from ``tris`` (see the module docstring)."""
        t = wp.tid() + t0
        ci = t / tiles[3]
        j = t - ci * tiles[3]
        tn = tiles[0] * tiles[1]
        tile = j / tn
        o = j - tile * tn
        ty = tile / tiles[2]
        row = ty * tiles[1] + o / tiles[0]
        col = (tile - ty * tiles[2]) * tiles[0] + o - (o / tiles[0]) * tiles[0]
        if row >= height or col >= width:
            return
        i = (ci * height + row) * width + col
        rd = km.ray_from_stage(cams[ci], wp.float64(col) + wp.float64(0.5), wp.float64(row) + wp.float64(0.5))
        O = wp.vec3d(rd[0, 0], rd[0, 1], rd[0, 2])
        D = wp.vec3d(rd[1, 0], rd[1, 1], rd[1, 2])
        best = wp.int64(km.EMPTY)
        bb = wp.vec3d(km.ZERO, km.ZERO, km.ZERO)
        s0 = span[ci, 0]
        s1 = span[ci, 1]
        for k in range(3):
            if D[k] != km.ZERO:
                ta = (box_lo[k] - O[k]) / D[k]
                tb = (box_hi[k] - O[k]) / D[k]
                s0 = wp.max(s0, wp.min(ta, tb))
                s1 = wp.min(s1, wp.max(ta, tb))
            elif O[k] < box_lo[k] or O[k] > box_hi[k]:
                s1 = s0 - km.ONE
        if km.finite(O[0] + O[1] + O[2] + D[0] + D[1] + D[2]) and s0 <= s1:
            start = O + s0 * D
            margin = wp.float64(1e-5) * (km.ONE + wp.abs(s0) + wp.abs(s1))
            maxd = wp.float32((s1 - s0) + margin)
            query = wp.bvh_query_ray(bvh, wp.vec3f(wp.float32(start[0]), wp.float32(start[1]), wp.float32(start[2])),
                                     wp.vec3f(wp.float32(D[0]), wp.float32(D[1]), wp.float32(D[2])))
            item = int(0)
            while wp.bvh_query_next(query, item, maxd):
                h = km.hit_triangle(O, D, wp.vec3d(tris[item, 0], tris[item, 1], tris[item, 2]),
                                    wp.vec3d(tris[item, 3], tris[item, 4], tris[item, 5]),
                                    wp.vec3d(tris[item, 6], tris[item, 7], tris[item, 8]), cull)
                if km.accept(h[0], lo, hi, near, far):
                    key = km.hit_key(h[0], items[item])
                    if key < best:
                        best = key
                        bb = wp.vec3d(h[1], h[2], h[3])
                        maxd = wp.float32((h[0] - s0) + margin)
        km.write_hit(i, best, bb, depth, face, bary)

    return raycast_packed


#: Packed-triangle caster variants: (cuda_max_registers or None, block_dim), with the library's tile.
PACKED_VARIANTS = [(96, 128), (96, 64), (80, 128), (None, 128)]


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
    variants = raycast_variants()
    for key, kern in variants.items():
        if key[0] == "packed":
            continue
        regs, block = key
        km.RAYCAST["stage"] = kern
        km.RAYCAST_BLOCK_DIM = block
        fn = lambda: ck.render_mesh(dm, None, cam, a.width, a.height, method="raycast", as_numpy=False)  # noqa: E731
        wall, total, per = gpu_ms(fn, a.repeats, sync)
        ray_ms = sum(v for k, v in per.items() if "raycast" in k)
        got = fn()
        got = tuple(x.numpy().tobytes() for x in (got.face, got.depth, got.bary))
        same = base is None or got == base
        base = base or got
        rows.append({"cuda_max_registers": regs, "block_dim": block, "raycast_ms": ray_ms,
                     "kernels_ms": total, "wall_ms": wall, "identical": same})
        print(f"raycast regs={regs} block={block}: kernel {ray_ms:.3f} ms  wall {wall:.3f} ms  "
              f"identical={same}", flush=True)
    km.RAYCAST["stage"], km.RAYCAST_BLOCK_DIM = saved[:2]
    for tile in RAYCAST_TILES:
        km.RAYCAST_TILE = tile
        fn = lambda: ck.render_mesh(dm, None, cam, a.width, a.height, method="raycast", as_numpy=False)  # noqa: E731
        wall, total, per = gpu_ms(fn, a.repeats, sync)
        ray_ms = sum(v for k, v in per.items() if "raycast" in k)
        got = fn()
        same = tuple(x.numpy().tobytes() for x in (got.face, got.depth, got.bary)) == base
        rows.append({"cuda_max_registers": km.RAYCAST_MAX_REGISTERS, "block_dim": km.RAYCAST_BLOCK_DIM,
                     "tile": tile, "raycast_ms": ray_ms, "kernels_ms": total, "wall_ms": wall,
                     "identical": same})
        print(f"raycast library kernel, thread tile {tile}: kernel {ray_ms:.3f} ms  wall {wall:.3f} ms  "
              f"identical={same}", flush=True)
    km.RAYCAST_TILE = saved[2]
    # the packed-triangle candidate, launched as camkernels.mesh._raycast launches the library's
    import warp as wp

    bvh, items = dm.bvh()
    tris = wp.array(dm.vertices[dm.faces[dm.valid_faces]].reshape(-1, 9), dtype=wp.float64, device=dev)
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
    for key, kern in variants.items():
        if key[0] != "packed":
            continue
        block = {"block_dim": key[2]} if dev.startswith("cuda") else {}
        fn = lambda: wp.launch(kern, dim=total, device=dev, **block, inputs=[  # noqa: E731
            tris, items, wp.uint64(bvh.id), params, span, box[0], box[1], a.width, a.height,
            args.near, args.far, lo, hi, 0, tiles, 0, *out])
        wall, total_ms, per = gpu_ms(fn, a.repeats, sync)
        fn()
        same = (np.array_equal(out[1].numpy(), want.face.ravel())
                and out[0].numpy().tobytes() == want.depth.tobytes()
                and out[2].numpy().tobytes() == want.bary.tobytes())
        rows.append({"packed": True, "cuda_max_registers": key[1], "block_dim": key[2],
                     "raycast_ms": total_ms, "wall_ms": wall, "identical": same})
        print(f"raycast_packed regs={key[1]} block={key[2]} tile={km.RAYCAST_TILE}: kernel "
              f"{total_ms:.3f} ms  wall {wall:.3f} ms  identical={same}", flush=True)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("what", choices=["raycast"])
    ap.add_argument("--device", default="cuda:0")
    ap.add_argument("--faces", type=int, default=1_000_000)
    ap.add_argument("--width", type=int, default=1920)
    ap.add_argument("--height", type=int, default=1080)
    ap.add_argument("--repeats", type=int, default=15)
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
    tune_raycast(a, dev, sync, rows)
    if a.json:
        with open(a.json, "w") as f:
            json.dump({"info": info, "rows": rows}, f, indent=1, default=str)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
