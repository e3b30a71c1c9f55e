"""Digests of the default scene's buffers through every camera model, to show that a change leaves
every buffer bit for bit the same (a tool, not a test: run it on both trees and compare).

    python tests/digests.py write before.json [--device cpu]     # on the previous commit
    python tests/digests.py write after.json                     # on the change
    python tests/digests.py compare before.json after.json       # exit 1 on any difference

Each entry is a SHA-256 prefix of one call's outputs (dtype, shape and bytes): project_points,
render_points at k = 1 and k = 4 with splats and a batch of two cameras, and render_mesh by every
method the model allows, with and without back-face culling, at 160 x 120.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import sys

import numpy as np


def digest(*arrays) -> str:
    m = hashlib.sha256()
    for a in arrays:
        a = np.ascontiguousarray(np.asarray(a))
        m.update(str((a.dtype.str, a.shape)).encode())
        m.update(a.tobytes())
    return m.hexdigest()[:16]


def digests(device: str = "cpu", width: int = 160, height: int = 120) -> dict[str, str]:
    import camkernels as ck
    from camkernels import scenes

    cams = scenes.default_cameras(width, height)
    X3, X2 = scenes.default_points(20_000), scenes.default_points_2d(4_000)
    V3, F3 = scenes.default_mesh()
    V2, F2 = scenes.default_polygon_2d()
    out = {}
    for name, cam in cams.items():
        line = cam.image_dim == 1
        X, (V, F), h = (X2, (V2, F2), None) if line else (X3, (V3, F3), height)
        p = ck.project_points(X, cam, device=device)
        out[f"{name}/project"] = digest(p.uv, p.depth, p.valid)
        for k, r in ((1, 0.0), (4, 1.5)):
            b = ck.render_points(X, cam, width, h, k=k, radius=r, device=device)
            out[f"{name}/points k={k} r={r}"] = digest(b.depth, b.index)
        b = ck.render_points(X, [cam, cam], width, h, k=2, device=device)
        out[f"{name}/points batch"] = digest(b.depth, b.index)
        # the rasterizer's models by kind name, not the registry: the tool runs on older trees too
        raster = not line and cam.kind in ("pinhole", "projective_at_infinity", "affine")
        for method in ["raycast"] + (["raster"] if raster else []):
            for cull in (False, True):
                b = ck.render_mesh(V, F, cam, width, h, method=method, cull_backfaces=cull, device=device)
                out[f"{name}/mesh {method} cull={cull}"] = digest(b.depth, b.face, b.bary)
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    sub = ap.add_subparsers(dest="cmd", required=True)
    w = sub.add_parser("write")
    w.add_argument("out")
    w.add_argument("--device", default="cpu")
    c = sub.add_parser("compare")
    c.add_argument("a")
    c.add_argument("b")
    a = ap.parse_args(argv)
    if a.cmd == "write":
        d = digests(a.device)
        with open(a.out, "w") as f:
            json.dump(d, f, indent=1, sort_keys=True)
        print(f"{len(d)} digests written to {a.out}")
        return 0
    with open(a.a) as f:
        da = json.load(f)
    with open(a.b) as f:
        db = json.load(f)
    differ = sorted(k for k in da.keys() | db.keys() if da.get(k) != db.get(k))
    print(f"{len(da)} / {len(db)} digests; {len(differ)} differ" + "".join(f"\n  {k}" for k in differ))
    return 1 if differ else 0


if __name__ == "__main__":
    sys.exit(main())
