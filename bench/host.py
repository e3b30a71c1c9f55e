"""Host (Python) time of one call: tiny renders (8x6 pixels, 64 points, a 200-face mesh) whose
kernels take microseconds, so the time per call is the API's own work (argument checks,
allocations, launches). On a GPU this is what a synchronised call's wall time adds to its kernels.

    python bench/host.py [--device cpu] [--calls 200] [--profile points|raster|raycast]

Not a test.
"""

from __future__ import annotations

import argparse
import cProfile
import pstats
import sys
import time

import warp as wp

sys.path.insert(0, __file__.rsplit("/", 1)[0])

import camkernels as ck  # noqa: E402
from mesh import camera, height_field  # noqa: E402


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--device", default="cpu")
    ap.add_argument("--calls", type=int, default=200)
    ap.add_argument("--profile", choices=["points", "raster", "raycast"])
    a = ap.parse_args(argv)
    wp.config.log_level = wp.LOG_WARNING
    wp.init()
    W, H = 8, 6
    cam = ck.scenes.default_cameras(W, H)["Pinhole"]
    X = wp.array(ck.scenes.default_points(64), dtype=wp.float32, device=a.device)
    V, F = height_field(200)
    mcam = camera(W, H)
    dm = ck.prepare_mesh(V, F, device=a.device)
    dm.bvh()
    jobs = {
        "points": lambda: ck.render_points(X, cam, W, H, device=a.device, as_numpy=False),
        "raster": lambda: ck.render_mesh(dm, None, mcam, W, H, method="raster", as_numpy=False),
        "raycast": lambda: ck.render_mesh(dm, None, mcam, W, H, method="raycast", as_numpy=False),
    }
    print({"device": wp.get_device(a.device).name, "warp": wp.__version__,
           "date": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime())}, flush=True)
    for name, fn in jobs.items():
        for _ in range(20):
            fn()
        wp.synchronize_device(a.device)
        t = time.perf_counter()
        for _ in range(a.calls):
            fn()
        wp.synchronize_device(a.device)
        print(f"{name:8s} {(time.perf_counter() - t) / a.calls * 1e6:8.1f} us a call", flush=True)
    if a.profile:
        pr = cProfile.Profile()
        pr.enable()
        for _ in range(a.calls):
            jobs[a.profile]()
        pr.disable()
        pstats.Stats(pr).sort_stats("tottime").print_stats(20)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
