"""``camkernels`` (or ``python -m camkernels``): render the built-in default scene (a point cloud
and a torus mesh) through every camera model with the Warp kernels and print a summary (points
drawn, pixels covered, depth range, time), checking the buffers against the numpy reference.
With ``--out DIR``: also write each model's mesh depth, face-id and normal previews and its point
depth preview (PNG), ``contact_sheet.png`` (every model side by side) and ``summary.json``.
Exits 1 if any buffers differ from the reference.

``camkernels views MESH... (--orbit N | --sphere N) --out DIR``: a dataset of one scene (the
meshes as objects, GLB / glTF / OBJ / PLY through trimesh) seen by N pinhole views around it:
per view the buffers (``--format npz``), depth and instance previews (``png``) or a BOP scene
folder (``bop``), and the cameras as a COLMAP model (``DIR/colmap``) and ``transforms.json``.
Bad files or arguments: one line on stderr, exit status 2 (``--debug`` for the traceback)."""

from __future__ import annotations

import argparse
import json
import os
import time

import numpy as np

from . import _arrays, attributes, writers
from . import mesh as _mesh
from . import points as _points
from . import reference, scenes


def main(argv: list[str] | None = None) -> int:
    import sys

    argv = sys.argv[1:] if argv is None else list(argv)
    if argv[:1] == ["views"]:
        return views_main(argv[1:])
    ap = argparse.ArgumentParser(prog="camkernels", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--width", type=int, default=320)
    ap.add_argument("--height", type=int, default=240)
    ap.add_argument("--points", type=int, default=200_000, help="size of the default cloud")
    ap.add_argument("--device", default="cpu", help="Warp device, e.g. cpu or cuda:0")
    ap.add_argument("--out", help="folder for the previews, contact sheet and summary (made if missing)")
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
    sheet: dict = {}
    summary: dict = {"device": args.device, "width": args.width, "height": args.height, "models": {}}
    if args.out:
        os.makedirs(args.out, exist_ok=True)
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
        summary["models"][name] = {"points_drawn": drawn, "point_pixels": int(filled.sum()), "mesh_method": method,
                                   "mesh_pixels": int((mres.face >= 0).sum()), "points_match_reference": bool(same),
                                   "mesh_matches_reference": bool(msame)}
        if args.out and not line:
            sheet.update(_previews(args.out, name, cam, res, mres, V, F))
    print("Orthographic is the theory's unscaled camera (one world unit = one pixel), so the unit-size "
          "scene covers a few pixels; ScaledOrthographic and the others frame it.")
    if args.out:
        writers.contact_sheet(sheet, os.path.join(args.out, "contact_sheet.png"), columns=4)
        with open(os.path.join(args.out, "summary.json"), "w") as f:
            json.dump(summary, f, indent=1)
        print(f"wrote {len(sheet)} previews, contact_sheet.png and summary.json to {args.out}")
    return 1 if bad else 0


def _previews(out: str, name: str, cam, points, mesh, V, F) -> dict:
    """Write one model's previews (point depth; mesh depth, face ids, normals); return the
    contact sheet's tiles."""
    stem = os.path.join(out, name.replace("(", "_").replace(")", "").replace(" ", "_"))
    tiles = {f"{name} points": writers.preview_depth(points.depth, f"{stem}_points_depth.png"),
             f"{name} mesh": writers.preview_depth(mesh.depth, f"{stem}_mesh_depth.png")}
    writers.preview_ids(mesh.face, f"{stem}_mesh_faces.png")
    writers.preview_normals(attributes.normals(mesh, V, F, cam), f"{stem}_mesh_normals.png")
    return tiles


def views_main(argv: list[str]) -> int:
    """``camkernels views``: see the module docstring."""
    import sys

    ap = argparse.ArgumentParser(prog="camkernels views", description="A dataset of one scene in N views.")
    ap.add_argument("meshes", nargs="+", help="mesh or scene files (trimesh: OBJ, PLY, STL, GLB, glTF, ...)")
    how = ap.add_mutually_exclusive_group(required=True)
    how.add_argument("--orbit", type=int, help="N views on a circle 20 degrees above the scene")
    how.add_argument("--sphere", type=int, help="N views on a Fibonacci sphere")
    ap.add_argument("--out", required=True, help="output folder (made if missing)")
    ap.add_argument("--format", choices=["npz", "png", "bop"], default="npz")
    ap.add_argument("--width", type=int, default=640)
    ap.add_argument("--height", type=int, default=480)
    ap.add_argument("--fov", type=float, default=50.0, help="horizontal field of view, degrees")
    ap.add_argument("--device", default="cpu")
    ap.add_argument("--debug", action="store_true", help="show the traceback of an error")
    args = ap.parse_args(argv)
    try:
        written = _views(args)
    except (OSError, ValueError, TypeError) as e:
        if args.debug:
            raise
        print(f"camkernels views: error: {e}", file=sys.stderr)
        return 2
    print(f"wrote {written} views to {args.out}")
    return 0


def _views(args) -> int:
    import trimesh

    from . import bop, io, views
    from .cameras.pinhole import Pinhole
    from .scene import Scene

    dev = _arrays.resolve_device(args.device, None)
    if args.width < 1 or args.height < 1:
        raise ValueError(f"--width and --height must be positive, got {args.width}x{args.height}")
    scene = Scene(device=dev)
    for path in args.meshes:
        if not os.path.isfile(path):
            raise FileNotFoundError(f"no such mesh file: {path!r}")
        try:
            loaded = trimesh.load(path)
        except Exception as e:  # trimesh raises many kinds for a malformed file
            raise ValueError(f"{path}: not a mesh trimesh can read ({type(e).__name__}: {e})") from None
        part = Scene.from_trimesh(loaded)
        if not part.ids:
            raise ValueError(f"{path}: holds no triangles")
        for i in part.ids:  # each node of each file an object of the one scene
            V, F, T, _ = part.object(i)
            scene.add(V, F, pose=T, category=os.path.basename(path))
    V, _, _ = scene.world_mesh()
    lo, hi = V.min(0), V.max(0)
    centre, size = (lo + hi) / 2, float(np.linalg.norm(hi - lo))
    n = args.orbit if args.orbit is not None else args.sphere
    if n is None or n < 1:
        raise ValueError(f"--orbit / --sphere takes a positive count, got {n}")
    radius = 0.75 * size / np.tan(np.radians(args.fov) / 2)  # the scene fills about half the view
    poses = (views.orbit(n, radius, target=centre) if args.orbit is not None else views.sphere(n, radius, target=centre))
    f = 0.5 * args.width / np.tan(np.radians(args.fov) / 2)
    cams = views.posed(Pinhole.from_intrinsics(f=f, cx=args.width / 2, cy=args.height / 2), poses)
    os.makedirs(args.out, exist_ok=True)
    names = {f"{k:06d}.png": c for k, c in enumerate(cams)}
    if args.format == "bop":
        bop.write_bop(args.out, scene, cams, args.width, args.height)
    else:
        for name, cam in names.items():
            b = scene.render(cam, args.width, args.height)
            stem = os.path.join(args.out, name[:-4])
            if args.format == "npz":
                writers.write_npz(stem + ".npz", b.mesh, instance=b.instance)
            else:
                writers.preview_depth(b.depth, stem + "_depth.png")
                writers.preview_ids(b.instance, stem + "_instance.png")
    io.write_colmap(os.path.join(args.out, "colmap"), io.Reconstruction.from_cameras(names, (args.width, args.height)),
                    overwrite=True)
    io.write_transforms(os.path.join(args.out, "transforms.json"), names, (args.width, args.height))
    return len(cams)


def cli() -> None:
    """The ``camkernels`` console script."""
    raise SystemExit(main())


if __name__ == "__main__":
    cli()
