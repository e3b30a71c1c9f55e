"""Mesh-render benchmark: the rasterizer and the ray caster on a height field of --faces triangles
(or an OBJ file), with the BVH built once (its build time reported separately) and the numpy
reference timed where it can run.

    python bench/mesh.py --device cpu --faces 100000 --width 640 --height 480
    python bench/mesh.py --device cuda:0 --faces 1000000 --width 1920 --height 1080 --bvh sah
    python bench/mesh.py --faces 100000 --offset 3.2e5 4.1e6 150   (far from the world origin)

Prints one line per measurement (median of --repeats after --warmup), --json writes them.
Inputs stay on the device (a DeviceMesh); outputs are Warp arrays (no copy back).
"""

from __future__ import annotations

import argparse
import json
import platform
import sys
import time

import numpy as np

import camkernels as ck
from camkernels import _cpu, reference

sys.path.insert(0, __file__.rsplit("/", 1)[0])
from points import gpu_breakdown, report, timed  # noqa: E402  (bench/points.py's helpers)


def height_field(faces: int, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """A bumpy n x n grid in the plane z = 0 ([-1, 1]^2) with about ``faces`` triangles."""
    n = max(2, int(round(np.sqrt(faces / 2))) + 1)
    xs = np.linspace(-1, 1, n)
    X, Y = np.meshgrid(xs, xs)
    rng = np.random.default_rng(seed)
    Z = 0.05 * np.sin(7 * X) * np.cos(5 * Y) + rng.uniform(-0.002, 0.002, X.shape)
    V = np.column_stack([X.ravel(), Y.ravel(), Z.ravel()])
    r, c = np.meshgrid(np.arange(n - 1), np.arange(n - 1), indexing="ij")
    a = (r * n + c).ravel()
    F = np.concatenate([np.column_stack([a, a + 1, a + n + 1]), np.column_stack([a, a + n + 1, a + n])])
    return V, F


def camera(width: int, height: int, offset=(0.0, 0.0, 0.0), model: str = "Pinhole") -> ck.Camera:
    """A pinhole 2.6 units in front of the scene's centre, moved with it by ``offset``, or a lens
    camera of ``scenes.lens_cameras`` (its mild distortion) at the same pose and focal length."""
    o = np.asarray(offset, dtype=np.float64)
    R, t = ck.geometry.look_at(np.array([0.0, 0.0, -2.6]) + o, o)
    f = 0.5 * width / np.tan(np.radians(22))
    if model != "Pinhole":
        return ck.scenes.lens_cameras(width, height, R, t, f)[model]
    return ck.Pinhole.from_intrinsics(f=f, cx=width / 2, cy=height / 2, R=R, t=t)


def load_obj(path: str) -> tuple[np.ndarray, np.ndarray]:
    """Vertices and triangles of a Wavefront OBJ (polygons fanned), centred and scaled into
    [-1, 1]^3; materials and textures are ignored."""
    V, F = [], []
    with open(path) as fh:
        for line in fh:
            if line.startswith("v "):
                V.append([float(x) for x in line.split()[1:4]])
            elif line.startswith("f "):
                idx = [int(tok.split("/")[0]) for tok in line.split()[1:]]
                idx = [i - 1 if i > 0 else len(V) + i for i in idx]
                F.extend([idx[0], idx[j], idx[j + 1]] for j in range(1, len(idx) - 1))
    V = np.array(V, dtype=np.float64)
    V = (V - V.mean(0)) / np.abs(V - V.mean(0)).max()
    return V, np.array(F, dtype=np.int64)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--device", default="cpu")
    ap.add_argument("--faces", type=int, default=100_000)
    ap.add_argument("--obj", help="render this mesh file instead of the height field")
    ap.add_argument("--width", type=int, default=640)
    ap.add_argument("--height", type=int, default=480)
    ap.add_argument("--methods", default="raster,raycast")
    ap.add_argument("--bvh", default="sah", choices=["sah", "lbvh", "median"])
    ap.add_argument("--repeats", type=int, default=10)
    ap.add_argument("--warmup", type=int, default=2)
    ap.add_argument("--reference-max", type=float, default=2e8,
                    help="time the numpy reference up to this many pixel x face pairs")
    ap.add_argument("--offset", type=float, nargs=3, default=[0.0, 0.0, 0.0], metavar=("X", "Y", "Z"),
                    help="move the scene and camera by this vector (e.g. UTM-like coordinates)")
    ap.add_argument("--camera", default="Pinhole", choices=["Pinhole", *ck.scenes.lens_cameras(8, 8, np.eye(3), np.zeros(3), 1.0)],
                    help="the pinhole, or a lens camera at its pose (ray cast only)")
    ap.add_argument("--json")
    a = ap.parse_args(argv)

    import warp as wp

    wp.config.log_level = wp.LOG_WARNING
    wp.init()
    dev = str(wp.get_device(a.device))
    V, F = load_obj(a.obj) if a.obj else height_field(a.faces)
    V = V + np.array(a.offset)
    cam = camera(a.width, a.height, a.offset, a.camera)
    info = {"device": wp.get_device(dev).name, "warp": wp.__version__, "python": sys.version.split()[0],
            "machine": platform.machine(), "date": time.strftime("%Y-%m-%d"), "argv": sys.argv[1:],
            "cpu_threads": _cpu.threads() if dev.startswith("cpu") else None,
            "faces": len(F), "vertices": len(V), "ray_caster": ck.raycast.ray_caster(dev, a.bvh)}
    print(info, flush=True)
    rows: list[dict] = []

    def sync():
        wp.synchronize_device(dev)

    dm = ck.prepare_mesh(V, F, device=dev, bvh=a.bvh)
    dm.build()  # a first build, discarded: warms up the builder
    dm.bvh()
    print(f"BVH build ({a.bvh}, {len(F)} faces): {dm.bvh_build_ms:.1f} ms", flush=True)
    rows.append({"what": f"bvh build {a.bvh}", "ms": dm.bvh_build_ms, "faces": len(F)})
    pixels = a.width * a.height
    for method in [m.strip() for m in a.methods.split(",") if m.strip()]:
        t = timed(lambda: ck.render_mesh(dm, None, cam, a.width, a.height, method=method,
                                         as_numpy=False), a.repeats, a.warmup, sync)
        report(rows, f"camkernels {method} {a.camera} on {dev} ({len(F)} faces)", pixels, t, unit="px")
        if dev.startswith("cuda"):
            gpu_breakdown(rows, lambda: ck.render_mesh(dm, None, cam, a.width, a.height, method=method,
                                                       as_numpy=False))
        got = ck.render_mesh(dm, None, cam, a.width, a.height, method=method)
        rows[-1]["covered_pixels"] = int((got.face >= 0).sum())
    if pixels * len(F) <= a.reference_max:
        t = timed(lambda: reference.render_mesh(V, F, cam, a.width, a.height), 1, 0, lambda: None)
        report(rows, "numpy reference (brute force)", pixels, t, unit="px")
    if a.json:
        with open(a.json, "w") as f:
            json.dump({"info": info, "rows": rows}, f, indent=1)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
