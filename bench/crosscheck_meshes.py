"""Cross-check on real scanned meshes (../shared/data/meshes, see SOURCES.md there): the rasterizer
and the ray caster are independent algorithms (edge functions vs. a BVH traversal with a
watertight ray/triangle test); report the pixels where their face buffers differ and whether
their depths agree bit for bit.

    python bench/crosscheck_meshes.py --device cpu --width 640 --height 480
"""

from __future__ import annotations

import argparse
import os
import sys

import numpy as np

import camkernels as ck

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from mesh import load_obj  # noqa: E402

MESHES = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "shared", "data", "meshes")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--device", default="cpu")
    ap.add_argument("--width", type=int, default=640)
    ap.add_argument("--height", type=int, default=480)
    ap.add_argument("--dir", default=MESHES)
    a = ap.parse_args(argv)
    R, t = ck.geometry.look_at([0.3, -0.2, -2.6], [0, 0, 0])
    cam = ck.Pinhole.from_intrinsics(f=0.5 * a.width / np.tan(np.radians(22)), cx=a.width / 2,
                                     cy=a.height / 2, R=R, t=t)
    names = sorted(f for f in os.listdir(a.dir) if f.endswith(".obj"))
    for name in names:
        V, F = load_obj(os.path.join(a.dir, name))
        dm = ck.prepare_mesh(V, F, device=a.device)
        r = ck.render_mesh(dm, None, cam, a.width, a.height, method="raster")
        c = ck.render_mesh(dm, None, cam, a.width, a.height, method="raycast")
        same_depth = np.array_equal(r.depth.view(np.int32), c.depth.view(np.int32))
        print(f"{name:20s} faces {len(F):7d} covered {int((r.face >= 0).sum()):7d} "
              f"faces differ at {int((r.face != c.face).sum())} px, depth bits equal: {same_depth}, "
              f"max |bary diff| {np.abs(r.bary - c.bary).max():.1e}", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
