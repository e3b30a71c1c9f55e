"""How much a coarse per-tile depth bound (a "hi-Z" buffer in shared memory) could cut the key
buffer reads of a one-camera point render from an array in random order (numpy, no GPU).

The GPU render of a random-order cloud is bound by one random 32-byte L2 read per point (the
early depth test) on top of reading the points (bench/RESULTS.md). A hi-Z scheme renders a prefix
of the cloud, takes each tile's largest depth, and lets the rest of the cloud skip the key read
when its depth exceeds its tile's bound. This counts, at a reduced image size with the same points
per pixel as 10^8 points into 1920x1080, the fraction of points that still need the key read.

    python bench/hiz_estimate.py [--width 480 --height 270] [--cloud uniform scene]

Not a test.
"""

from __future__ import annotations

import argparse
import sys

import numpy as np

sys.path.insert(0, __file__.rsplit("/", 1)[0])

from camkernels import scenes  # noqa: E402
from points import cloud  # noqa: E402


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--width", type=int, default=480)
    ap.add_argument("--height", type=int, default=270)
    ap.add_argument("--cloud", nargs="+", default=["uniform", "scene"])
    ap.add_argument("--prefix", type=float, nargs="+", default=[0.1, 0.25])
    ap.add_argument("--tiles", type=int, nargs="+", default=[4, 8, 16])
    a = ap.parse_args(argv)
    W, H = a.width, a.height
    n = int(1e8 * W * H / (1920 * 1080))
    cam = scenes.default_cameras(W, H)["Pinhole"]
    for kind in a.cloud:
        pr = cam.project(cloud(n, kind).astype(np.float64))
        col, row = np.floor(pr.uv[:, 0]), np.floor(pr.uv[:, 1])
        ok = pr.valid & (col >= 0) & (col < W) & (row >= 0) & (row < H)
        p = (row[ok] * W + col[ok]).astype(np.int64)
        d = pr.depth[ok]
        # points passing the plain early test: strictly nearer than every earlier point of the pixel
        o = np.argsort(p, kind="stable")
        ps, ds = p[o], d[o]
        first = np.r_[True, ps[1:] != ps[:-1]]
        grp = np.cumsum(first) - 1
        span = 2.0 * (ds.max() - ds.min()) + 1.0  # groups offset apart: one running min serves all
        running = np.minimum.accumulate(ds - grp * span) + grp * span
        before = np.r_[np.inf, running[:-1]]
        before[first] = np.inf
        print(f"{kind}: {len(p)} points in view, {len(p) / (W * H):.1f} a pixel; "
              f"{(ds < before).mean():.3f} pass the early test in cloud order", flush=True)
        for q in a.prefix:
            m = int(q * len(p))
            pre = np.full(W * H, np.inf)
            np.minimum.at(pre, p[:m], d[:m])
            for t in a.tiles:
                g = np.full((-(-H // t) * t, -(-W // t) * t), -np.inf)
                g[:H, :W] = pre.reshape(H, W)
                bound = g.reshape(g.shape[0] // t, t, g.shape[1] // t, t).max((1, 3))
                rest = bound[(p[m:] // W) // t, (p[m:] % W) // t]
                print(f"  prefix {q:.2f}, tiles {t}x{t}: {(d[m:] <= rest).mean():.3f} of the rest "
                      "still read the key buffer", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
