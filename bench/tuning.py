"""Tuning run on the GPU for the choices the ray caster makes by measurement: its register cap,
block size and thread tile (``kernels/mesh.py`` ``RAYCAST_MAX_REGISTERS``, ``RAYCAST_BLOCK_DIM``,
``RAYCAST_TILE``).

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
    return out


def gpu_ms(fn, repeats: int, sync) -> tuple[float, float, dict]:
    """Median wall ms, median summed kernel ms of one call, and the median ms per kernel name."""
    import warp as wp

    fn()
    sync()
    walls, totals, per = [], [], {}
    for _ in range(repeats):
        sync()
        t = time.perf_counter()
        fn()
        sync()
        walls.append(time.perf_counter() - t)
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
    for (regs, block), kern in raycast_variants().items():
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
