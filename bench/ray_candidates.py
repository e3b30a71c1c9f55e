"""How many BVH candidates the ray caster meets per ray on the mesh benchmark's height field: a
diagnostic for the caster's cost (see bench/RESULTS.md), counted with the same float32 BVH, ray
start (clipped to the mesh box) and traversal limit as the caster, along the whole clipped segment
and up to the ray's hit.

    python bench/ray_candidates.py --device cpu --faces 1000000 --width 1920 --height 1080
"""

from __future__ import annotations

import argparse
import sys

import numpy as np
import warp as wp

sys.path.insert(0, __file__.rsplit("/", 1)[0])
from mesh import camera, height_field  # noqa: E402

import camkernels as ck  # noqa: E402


@wp.kernel(enable_backward=False)
def count(bvh: wp.uint64, start: wp.array(dtype=wp.vec3f), direction: wp.array(dtype=wp.vec3f),
          limit: wp.array(dtype=wp.float32), out: wp.array(dtype=wp.int32)):
    """Candidates of ray i within its limit."""
    i = wp.tid()
    q = wp.bvh_query_ray(bvh, start[i], direction[i])
    item = int(0)
    n = int(0)
    while wp.bvh_query_next(q, item, limit[i]):
        n += 1
    out[i] = n


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--device", default="cpu")
    ap.add_argument("--faces", type=int, default=100_000)
    ap.add_argument("--width", type=int, default=640)
    ap.add_argument("--height", type=int, default=480)
    ap.add_argument("--bvh", default="sah", choices=["sah", "lbvh", "median"])
    a = ap.parse_args(argv)
    wp.config.log_level = wp.LOG_WARNING
    wp.init()
    V, F = height_field(a.faces)
    cam = camera(a.width, a.height)
    dm = ck.prepare_mesh(V, F, device=a.device, bvh=a.bvh)
    bvh, _ = dm.bvh()
    u, v = np.meshgrid(np.arange(a.width) + 0.5, np.arange(a.height) + 0.5)
    o, d = cam.rays(np.column_stack([u.ravel(), v.ravel()]))
    hit = ck.render_mesh(dm, None, cam, a.width, a.height, method="raycast").depth.ravel().astype(np.float64)
    lo, hi = dm.bounds
    s0 = np.full(len(o), -np.inf)
    s1 = np.full(len(o), np.inf)
    with np.errstate(divide="ignore", invalid="ignore"):
        for k in range(3):
            ta, tb = (lo[k] - o[:, k]) / d[:, k], (hi[k] - o[:, k]) / d[:, k]
            s0, s1 = np.maximum(s0, np.minimum(ta, tb)), np.minimum(s1, np.maximum(ta, tb))
    ok = s0 <= s1
    start = wp.array((o + np.where(ok, s0, 0)[:, None] * d - dm.centre).astype(np.float32), dtype=wp.vec3f, device=a.device)
    direction = wp.array(d.astype(np.float32), dtype=wp.vec3f, device=a.device)
    out = wp.zeros(len(o), dtype=wp.int32, device=a.device)
    whole = s1 - s0
    for name, lim in (("whole clipped segment", whole), ("up to the hit", np.where(np.isfinite(hit), hit - s0 + 1e-5, whole))):
        wp.launch(count, dim=len(o), inputs=[bvh.id, start, direction,
                                            wp.array(np.where(ok, lim, -1).astype(np.float32), device=a.device), out],
                  device=a.device)
        c = out.numpy()[ok]
        print(f"{len(F)} faces, {a.width}x{a.height}, {a.bvh}: candidates per ray, {name}: "
              f"mean {c.mean():.2f}, p90 {np.percentile(c, 90):.0f}, max {c.max()}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
