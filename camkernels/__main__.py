"""``python -m camkernels``: render the built-in default scene through every camera model and
print a summary (points drawn, pixels covered, depth range, time)."""

from __future__ import annotations

import argparse
import time

from . import reference, scenes

def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m camkernels", description=__doc__)
    ap.add_argument("--width", type=int, default=320)
    ap.add_argument("--height", type=int, default=240)
    ap.add_argument("--points", type=int, default=200_000, help="size of the default cloud")
    args = ap.parse_args(argv)

    cams = scenes.default_cameras(args.width, args.height)
    pts3, pts2 = scenes.default_points(args.points), scenes.default_points_2d(args.points // 10)
    V3, F3 = scenes.default_mesh()
    V2, F2 = scenes.default_polygon_2d()
    mw, mh = max(args.width // 5, 1), max(args.height // 5, 1)
    mesh_cams = scenes.default_cameras(mw, mh)
    print(f"camkernels default scene: {len(pts3)} points, torus mesh of {len(F3)} triangles; "
          f"points at {args.width}x{args.height}, mesh at {mw}x{mh} (numpy reference)")
    print(f"{'model':30s} {'drawn':>8s} {'pixels':>8s} {'depth range':>17s} {'ms':>7s}"
          f" | {'mesh px':>7s} {'ms':>7s}")
    for name, cam in cams.items():
        line = cam.image_dim == 1
        pts = pts2 if line else pts3
        h = None if line else args.height
        t0 = time.perf_counter()
        res = reference.render_points(pts, cam, args.width, h)
        t1 = time.perf_counter()
        drawn = int(cam.project(pts).valid.sum())
        filled = res.index >= 0
        d = res.depth[filled]
        rng = f"{d.min():7.3f}..{d.max():<7.3f}" if d.size else "empty".rjust(17)
        V, F = (V2, F2) if line else (V3, F3)
        t2 = time.perf_counter()
        mres = reference.render_mesh(V, F, mesh_cams[name], mw, None if line else mh)
        t3 = time.perf_counter()
        print(f"{name:30s} {drawn:8d} {int(filled.sum()):8d} {rng:>17s} {1e3 * (t1 - t0):7.1f}"
              f" | {int((mres.face >= 0).sum()):7d} {1e3 * (t3 - t2):7.1f}")
    return 0

if __name__ == "__main__":
    raise SystemExit(main())
