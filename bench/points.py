"""Point-render benchmark: camkernels' Warp kernels against the numpy reference and, where
installed, Open3D's ``PointCloud.project_to_depth_image`` and a torch ``scatter_reduce(amin)``
z-buffer, on the same points and camera.

    python bench/points.py --device cpu --n 10000000 --width 640 --height 480
    python bench/points.py --device cuda:0 --n 100000000 --width 1920 --height 1080 --prepared

Prints one line per measurement (median of --repeats after --warmup runs) and, with --json, writes
them to a file. Timings: wall clock around the call with the device synchronised; for CUDA also
the GPU time of each kernel (Warp's CUDA activity timer). Inputs and outputs stay on the device.
"""

from __future__ import annotations

import argparse
import json
import platform
import statistics
import sys
import time

import numpy as np

import camkernels as ck
from camkernels import _cpu, reference, scenes


def cloud(n: int, kind: str, seed: int = 0) -> np.ndarray:
    """(n, 3) float32: ``uniform`` in the cube [-1, 1]^3 the default cameras frame (no spatial
    order: the worst case for caches), or ``scene`` (the default torus + ground cloud)."""
    if kind == "scene":
        return scenes.default_points(n, seed)
    rng = np.random.default_rng(seed)
    out = np.empty((n, 3), np.float32)
    step = 1 << 24
    for s in range(0, n, step):
        out[s:s + step] = rng.random((min(step, n - s), 3), dtype=np.float32) * 2 - 1
    return out


def timed(fn, repeats: int, warmup: int, sync) -> list[float]:
    for _ in range(warmup):
        fn()
    sync()
    out = []
    for _ in range(repeats):
        sync()
        t = time.perf_counter()
        fn()
        sync()
        out.append(time.perf_counter() - t)
    return out


def report(rows: list[dict], name: str, n: int, times: list[float], unit: str = "pts",
           **extra) -> None:
    """Record and print the median and minimum of ``times`` for ``n`` items (points, pixels)."""
    med = statistics.median(times)
    row = {"what": name, "n": n, "ms": 1e3 * med, "min_ms": 1e3 * min(times),
           f"{unit}_per_s": n / med, **extra}
    rows.append(row)
    ex = " ".join(f"{k}={v}" for k, v in extra.items())
    print(f"{name:46s} n={n:<11d} {1e3 * med:10.3f} ms  (min {1e3 * min(times):.3f})  "
          f"{n / med / 1e6:10.1f} M{unit}/s {ex}", flush=True)


def gpu_breakdown(rows: list[dict], fn) -> None:
    """Run ``fn`` once under Warp's CUDA activity timer; print and record each kernel's GPU time."""
    import warp as wp

    with wp.ScopedTimer("kernels", cuda_filter=wp.TIMING_ALL, synchronize=True, print=False) as st:
        fn()
    for r in st.timing_results:
        print(f"    gpu {r.name:60s} {r.elapsed:8.3f} ms")
    rows[-1]["gpu_breakdown_ms"] = {r.name: r.elapsed for r in st.timing_results}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--device", default="cpu")
    ap.add_argument("--n", type=int, default=1_000_000)
    ap.add_argument("--width", type=int, default=640)
    ap.add_argument("--height", type=int, default=480)
    ap.add_argument("--camera", default="Pinhole", choices=list(scenes.default_cameras(8, 8)))
    ap.add_argument("--cloud", default="uniform", choices=["uniform", "scene"])
    ap.add_argument("--k", type=int, default=1)
    ap.add_argument("--radius", type=float, default=0.0)
    ap.add_argument("--repeats", type=int, default=10)
    ap.add_argument("--warmup", type=int, default=2)
    ap.add_argument("--reference-max", type=int, default=10_000_000,
                    help="time the numpy reference up to this many points")
    ap.add_argument("--baselines", default="open3d,torch",
                    help="comma list of optional baselines to try (open3d, torch)")
    ap.add_argument("--prepared", action="store_true",
                    help="also render the cloud sorted once by prepare_points (its time apart)")
    ap.add_argument("--interleave", action="store_true",
                    help="also time camkernels and Open3D alternately, call by call (A/B), and "
                         "report the spread of their ratio (a shared machine drifts)")
    ap.add_argument("--json", help="write the measurements to this file")
    a = ap.parse_args(argv)

    import warp as wp

    wp.config.log_level = wp.LOG_WARNING
    wp.init()
    dev = str(wp.get_device(a.device))
    cam = scenes.default_cameras(a.width, a.height)[a.camera]
    X = cloud(a.n, a.cloud) if cam.world_dim == 3 else scenes.default_points_2d(a.n)
    h = None if cam.world_dim == 2 else a.height
    rows: list[dict] = []
    info = {"device": wp.get_device(dev).name, "warp": wp.__version__, "python": sys.version.split()[0],
            "machine": platform.machine(), "date": time.strftime("%Y-%m-%d"), "argv": sys.argv[1:],
            "cpu_threads": _cpu.threads() if dev.startswith("cpu") else None,
            "points_per_thread": ck.points.POINTS_PER_THREAD["cuda" if dev.startswith("cuda") else "cpu"]}
    print(info, flush=True)

    def sync():
        wp.synchronize_device(dev)

    Xd = wp.array(X, dtype=wp.float32, device=dev)
    sync()
    kw = dict(k=a.k, radius=a.radius)
    t = timed(lambda: ck.render_points(Xd, cam, a.width, h, device=dev, as_numpy=False, **kw),
              a.repeats, a.warmup, sync)
    report(rows, f"camkernels {a.camera} k={a.k} r={a.radius} on {dev}", a.n, t)
    if dev.startswith("cuda"):
        gpu_breakdown(rows, lambda: ck.render_points(Xd, cam, a.width, h, device=dev, as_numpy=False, **kw))
    if a.prepared:
        # the cloud sorted once (prepare_points), then rendered through the camera
        prep, dp = [], None
        for _ in range(2):  # the first call compiles the sorting kernels
            dp = None  # free the last copy first
            dp = ck.prepare_points(Xd, dim=cam.world_dim)
            prep.append(dp.prepare_ms)
        rows.append({"what": "prepare_points (Morton sort on the device)", "n": a.n,
                     "ms": prep[-1], "first_ms": prep[0]})
        print(f"prepare_points: {prep[-1]:.3f} ms (first call {prep[0]:.3f} ms)", flush=True)
        t = timed(lambda: ck.render_points(dp, cam, a.width, h, as_numpy=False, **kw),
                  a.repeats, a.warmup, sync)
        report(rows, f"camkernels {a.camera} k={a.k} r={a.radius} on {dev}, prepared cloud", a.n, t)
        if dev.startswith("cuda"):
            gpu_breakdown(rows, lambda: ck.render_points(dp, cam, a.width, h, as_numpy=False, **kw))
        got = ck.render_points(dp, cam, a.width, h, **kw)
        want = ck.render_points(Xd, cam, a.width, h, **kw)
        same = got.index.tobytes() == want.index.tobytes() and got.depth.tobytes() == want.depth.tobytes()
        rows[-1]["equals_array"] = same
        print(f"prepared cloud's buffers equal the array's: {same}", flush=True)
        del dp
    if dev.startswith("cuda"):
        # the floor: reading the xyz once (a device-to-device copy of the same bytes)
        tmp = wp.empty_like(Xd)
        t = timed(lambda: wp.copy(tmp, Xd), a.repeats, a.warmup, sync)
        report(rows, "device copy of the xyz (floor)", a.n, t,
               GBps=round(2 * X.nbytes / statistics.median(t) / 1e9, 1))
        del tmp
    if a.n <= a.reference_max:
        reps = max(1, min(a.repeats, 3))
        t = timed(lambda: reference.render_points(X, cam, a.width, h, **kw), reps, 0, lambda: None)
        report(rows, "numpy reference", a.n, t)
    base = {b.strip() for b in a.baselines.split(",") if b.strip()}
    if "open3d" in base and cam.kind == "pinhole" and a.k == 1 and a.radius == 0:
        try:
            import open3d as o3d
            import open3d.core as o3c
        except Exception as e:  # noqa: BLE001
            print(f"open3d: not available ({type(e).__name__}: {e})")
        else:
            o3dev = o3c.Device("CUDA:0" if dev.startswith("cuda") else "CPU:0")
            pcd = o3d.t.geometry.PointCloud(o3c.Tensor(X, device=o3dev))
            K = o3c.Tensor(cam.K, dtype=o3c.float64)
            E = o3c.Tensor(np.vstack([np.column_stack([cam.R, cam.t]), [0, 0, 0, 1]]), dtype=o3c.float64)
            def o3d_fn():
                pcd.project_to_depth_image(a.width, a.height, K, E, depth_scale=1.0, depth_max=1e9)

            o3d_sync = (lambda: o3c.cuda.synchronize()) if dev.startswith("cuda") else (lambda: None)
            t = timed(o3d_fn, a.repeats, a.warmup, o3d_sync)
            report(rows, f"open3d project_to_depth_image ({o3dev})", a.n, t, note="depth only")
            if a.interleave:
                ours = lambda: ck.render_points(Xd, cam, a.width, h, device=dev, as_numpy=False, **kw)  # noqa: E731
                ta, tb = [], []
                for r in range(a.repeats):
                    for fn, sy, out in ((ours, sync, ta), (o3d_fn, o3d_sync, tb))[::1 if r % 2 else -1]:
                        out.extend(timed(fn, 1, 0, lambda: (sync(), o3d_sync())))
                ratio = sorted(b / a_ for a_, b in zip(ta, tb))
                med = statistics.median(ratio)
                rows.append({"what": "interleaved A/B: open3d time / camkernels time", "n": a.n,
                             "camkernels_ms": 1e3 * statistics.median(ta),
                             "open3d_ms": 1e3 * statistics.median(tb), "ratio_median": med,
                             "ratio_min": ratio[0], "ratio_max": ratio[-1]})
                print(f"interleaved A/B ({a.repeats} rounds): camkernels {1e3 * statistics.median(ta):.1f} ms, "
                      f"open3d {1e3 * statistics.median(tb):.1f} ms; open3d / camkernels per round: "
                      f"median {med:.2f}x, range {ratio[0]:.2f}-{ratio[-1]:.2f}x", flush=True)
    if "torch" in base and cam.kind == "pinhole" and a.k == 1 and a.radius == 0:
        try:
            import torch
        except Exception as e:  # noqa: BLE001
            print(f"torch: not available ({type(e).__name__}: {e})")
        else:
            td = "cuda" if dev.startswith("cuda") else "cpu"
            P = torch.tensor(X, device=td)
            Rt = torch.tensor(np.column_stack([cam.R, cam.t]), dtype=torch.float32, device=td)
            Kt = torch.tensor(cam.K, dtype=torch.float32, device=td)

            def zbuf():
                c = P @ Rt[:, :3].T + Rt[:, 3]
                z = c[:, 2]
                uv = (c @ Kt.T)[:, :2] / z[:, None]
                col, row = uv[:, 0].floor().long(), uv[:, 1].floor().long()
                ok = (z > 0) & (col >= 0) & (col < a.width) & (row >= 0) & (row < a.height)
                buf = torch.full((a.height * a.width,), float("inf"), device=td)
                return buf.scatter_reduce(0, (row * a.width + col)[ok], z[ok], reduce="amin")

            sy = (lambda: torch.cuda.synchronize()) if td == "cuda" else (lambda: None)
            t = timed(zbuf, a.repeats, a.warmup, sy)
            report(rows, f"torch scatter_reduce(amin) z-buffer ({td})", a.n, t, note="depth only, float32")
    if a.json:
        with open(a.json, "w") as f:
            json.dump({"info": info, "rows": rows}, f, indent=1)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
