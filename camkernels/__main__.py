"""``python -m camkernels``: render the built-in default scene (a point cloud and a torus mesh)
through every camera model with the Warp kernels and print a summary (points drawn, pixels
covered, depth range, time), checking the buffers against the numpy reference. Exits 1 if any
differ."""

from __future__ import annotations

import argparse
import time

import numpy as np

from . import _arrays
from . import mesh as _mesh
from . import points as _points
from . import reference, scenes


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m camkernels", description=__doc__)
    ap.add_argument("--width", type=int, default=320)
    ap.add_argument("--height", type=int, default=240)
    ap.add_argument("--points", type=int, default=200_000, help="size of the default cloud")
    ap.add_argument("--device", default="cpu", help="Warp device, e.g. cpu or cuda:0")
    args = ap.parse_args(argv)
    try:
        args.device = _arrays.resolve_device(args.device, None)
    except ValueError as e:
        ap.error(str(e))

    cams = scenes.default_cameras(args.width, args.height)
    pts3, pts2 = scenes.default_points(args.points), scenes.default_points_2d(args.points // 10)
    mw, mh = max(args.width // 5, 1), max(args.height // 5, 1)
    mesh_cams = scenes.default_cameras(mw, mh)
    V3, F3 = scenes.default_mesh()
    V2, F2 = scenes.default_polygon_2d()
    print(f"camkernels default scene on Warp {args.device}: {len(pts3)} points (k=1, and k=4 with "
          f"radius 1.5) at {args.width}x{args.height}; a torus of {len(F3)} triangles at "
          f"{args.width}x{args.height} (method auto), checked against the numpy reference at {mw}x{mh}")
    print(f"{'model':30s} {'drawn':>8s} {'pixels':>8s} {'depth range':>17s} {'ms':>7s} {'ms k=4':>7s}"
          f" {'= ref':>6s} | {'mesh':>7s} {'px':>7s} {'ms':>7s} {'= ref':>6s}")
    bad = 0
    for name, cam in cams.items():
        line = cam.image_dim == 1
        pts = pts2 if line else pts3
        h = None if line else args.height
        _points.render_points(pts[:10], cam, args.width, h, device=args.device)  # compile/warm up
        t0 = time.perf_counter()
        res = _points.render_points(pts, cam, args.width, h, device=args.device)
        t1 = time.perf_counter()
        res4 = _points.render_points(pts, cam, args.width, h, device=args.device, k=4, radius=1.5)
        t2 = time.perf_counter()
        same = np.array_equal(res.index, reference.render_points(pts, cam, args.width, h).index)
        bad += not same
        drawn = int(_points.project_points(pts, cam, device=args.device).valid.sum())
        filled = res.index >= 0
        d = res.depth[filled]
        rng = f"{d.min():7.3f}..{d.max():<7.3f}" if d.size else "empty".rjust(17)
        V, F = (V2, F2) if line else (V3, F3)
        method = "raster" if cam.model.raster else "raycast"
        _mesh.render_mesh(V, F, cam, 8, None if line else 8, device=args.device)  # compile
        t3 = time.perf_counter()
        mres = _mesh.render_mesh(V, F, cam, args.width, h, device=args.device)
        t4 = time.perf_counter()
        small = _mesh.render_mesh(V, F, mesh_cams[name], mw, None if line else mh, device=args.device)
        ref = reference.render_mesh(V, F, mesh_cams[name], mw, None if line else mh)
        amb = reference.ambiguous_mesh(V, F, mesh_cams[name], mw, None if line else mh)
        msame = np.array_equal(small.face[~amb], ref.face[~amb])
        bad += not msame
        print(f"{name:30s} {drawn:8d} {int(filled.sum()):8d} {rng:>17s} {1e3 * (t1 - t0):7.1f}"
              f" {1e3 * (t2 - t1):7.1f} {'yes' if same else 'NO':>6s} | {method:>7s}"
              f" {int((mres.face >= 0).sum()):7d} {1e3 * (t4 - t3):7.1f} {'yes' if msame else 'NO':>6s}")
        del res4
    print("Orthographic is the theory's unscaled camera (one world unit = one pixel), so the unit-size "
          "scene covers a few pixels; ScaledOrthographic and the others frame it.")
    return 1 if bad else 0


if __name__ == "__main__":
    raise SystemExit(main())
