"""How much of the BVH the ray caster visits per ray on the mesh benchmark's height field: nodes
and candidate faces, a diagnostic for the caster's cost (see bench/RESULTS.md). The traversal of
``kernels/mesh.py`` (nearest child first, the same float32 start point, unit direction and
box tests) is replayed in Python on a sample of rays, with the limit at the end of the clipped
segment and at the ray's hit (the caster's limit shrinks from the first to the second as it finds
hits, so its work lies between the two counts).

    python bench/ray_candidates.py --faces 1000000 --width 1920 --height 1080
"""

from __future__ import annotations

import argparse
import sys

import numpy as np

sys.path.insert(0, __file__.rsplit("/", 1)[0])
from mesh import camera, height_field  # noqa: E402

import camkernels as ck  # noqa: E402
from camkernels import bvh  # noqa: E402


def visit(tree: bvh.BoxTree, org: np.ndarray, rcp: np.ndarray, limit: np.float32) -> tuple[int, int]:
    """(nodes, candidates) of the traversal of the ray within ``limit``."""
    stack = [(0, 0, np.float32(0))]
    nodes = cands = 0
    while stack:
        ref, count, entry = stack.pop()
        if entry > limit:
            continue
        if count > 0:
            cands += count
            continue
        nodes += 1
        b = tree.boxes[ref].reshape(2, 2, 3)
        t0, t1 = (b[:, 0] - org) * rcp, (b[:, 1] - org) * rcp
        tn = np.maximum(np.minimum(t0, t1).max(1), np.float32(0))
        tf = np.maximum(t0, t1).min(1)
        hit = [(tn[c], tree.links[ref, c], tree.links[ref, 2 + c]) for c in (1, 0)
               if tn[c] <= tf[c] and tn[c] <= limit]
        hit.sort(key=lambda h: -h[0])  # the nearer child on top
        stack.extend((r, c, t) for t, r, c in hit)
    return nodes, cands


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--faces", type=int, default=100_000)
    ap.add_argument("--width", type=int, default=640)
    ap.add_argument("--height", type=int, default=480)
    ap.add_argument("--rays", type=int, default=2000, help="rays sampled")
    ap.add_argument("--leaf-max", type=int, default=bvh.LEAF_MAX)
    a = ap.parse_args(argv)
    V, F = height_field(a.faces)
    cam = camera(a.width, a.height)
    dm = ck.prepare_mesh(V, F)
    lo, hi = dm.boxes()
    tree = bvh.build(lo, hi, leaf_max=a.leaf_max)
    hit = ck.render_mesh(dm, None, cam, a.width, a.height, method="raycast").depth.ravel().astype(np.float64)
    rng = np.random.default_rng(0)
    sel = rng.choice(a.width * a.height, min(a.rays, a.width * a.height), replace=False)
    o, d = cam.rays(np.column_stack([sel % a.width + 0.5, sel // a.width + 0.5]))
    blo, bhi = dm.bounds
    counts = {"whole clipped segment": [], "up to the hit": []}
    with np.errstate(divide="ignore", invalid="ignore"):
        for i, j in enumerate(sel):
            ta, tb = (blo - o[i]) / d[i], (bhi - o[i]) / d[i]
            s0, s1 = max(np.max(np.minimum(ta, tb)), 0.0), np.min(np.maximum(ta, tb))
            if not s0 <= s1:
                continue
            nd = np.linalg.norm(d[i])
            org = (o[i] + s0 * d[i]).astype(np.float32)
            u = (d[i] / nd).astype(np.float32)
            rcp = np.where(np.abs(u) >= 1e-30, 1 / np.where(u == 0, 1, u), 1e30).astype(np.float32)
            margin = 1e-5 * (1 + abs(s0) + abs(s1))
            for name, end in (("whole clipped segment", s1), ("up to the hit", min(hit[j], s1))):
                counts[name].append(visit(tree, org, rcp, np.float32((end - s0 + margin) * nd)))
    print(f"{len(F)} faces, {a.width}x{a.height}, leaves of at most {a.leaf_max}: {len(tree.boxes)} nodes, "
          f"depth {tree.depth}; {len(counts['up to the hit'])} rays crossing the mesh box")
    for name, c in counts.items():
        c = np.array(c)
        print(f"  {name}: nodes per ray mean {c[:, 0].mean():.1f} (p90 {np.percentile(c[:, 0], 90):.0f}), "
              f"candidates mean {c[:, 1].mean():.2f} (p90 {np.percentile(c[:, 1], 90):.0f}, max {c[:, 1].max()})")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
