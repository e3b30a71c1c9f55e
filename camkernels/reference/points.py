"""Brute-force numpy reference of the point buffers: the oracle the Warp kernels must match.

Semantics (``conventions``): every drawable point covers, at its float32 depth,

* ``radius == 0``: the pixel containing its projection, ``col = floor(u)``, ``row = floor(v)``;
* ``radius > 0``: every pixel whose centre lies within ``radius`` pixels of its projection,
  ``(col + 0.5 - u)^2 + (row + 0.5 - v)^2 <= radius^2``;

and each pixel keeps the k smallest ``(depth32, index)`` pairs, sorted.

Besides the buffers, the reference reports the pixels whose content depends on float64 rounding
(``ambiguous_points``): a projection within ``EDGE_EPS`` pixels (or its computed error bound, if
larger) of a pixel edge or of the splat circle, a depth at a clip boundary, or two competing
depths whose float32 order could flip. Kernel tests demand exact equality everywhere else.
"""

from __future__ import annotations

import itertools
from typing import Any

import numpy as np

from .. import _render_args
from ..cameras.base import apply_linear
from ..results import PointBuffers

#: Half-width of the band around pixel edges (and splat circles) treated as ambiguous, pixels.
EDGE_EPS = 1e-6
#: Safety factor applied to the propagated float64 rounding spread.
SPREAD_FACTOR = 16.0
_EPS64 = 2.0**-53


def render_points(points: Any, camera: Any, width: int, height: int | None, *,
                  radius: float = 0.0, k: int = 1, near: float | None = None,
                  far: float | None = None) -> PointBuffers:
    """Depth and index buffers of a point cloud (numpy reference, float64 arithmetic).

    Args:
        points: (N, 3) float32/float64 world points ((N, 2) for the line camera). Non-finite
            points are skipped.
        camera: a camera model, or a sequence of cameras of one model (a batch).
        width, height: image size in pixels (the line camera: ``height`` None or 1).
        radius: splat radius in pixels (>= 0), see the module docstring.
        k: number of nearest points kept per pixel (1 to 64).
        near, far: inclusive depth clip range (default unbounded).

    Returns:
        ``PointBuffers``: depth float32 ``+inf`` empty, index int64 ``-1`` empty, shape
        ``([M,] H, W[, k])`` (line camera ``([M,] W[, k])``).
    """
    args = _render_args.render_args(camera, width, height, radius=radius, k=k, near=near, far=far)
    depth, index, _ = _render(points, args, want_ambiguity=False)
    return PointBuffers(depth=depth, index=index)


def ambiguous_points(points: Any, camera: Any, width: int, height: int | None, *,
                     radius: float = 0.0, k: int = 1, near: float | None = None,
                     far: float | None = None) -> np.ndarray:
    """Pixels of :func:`render_points` whose content float64 rounding could change: bool array of
    the buffers' shape without the k axis. Same arguments as :func:`render_points`."""
    args = _render_args.render_args(camera, width, height, radius=radius, k=k, near=near, far=far)
    return _render(points, args, want_ambiguity=True)[2]


def _render(points: Any, args: _render_args.RenderArgs, want_ambiguity: bool):
    X = _render_args.points_for(points, args.cameras[0]).astype(np.float64)
    depths, indices, ambig = [], [], []
    for cam in args.cameras:
        d, i, a = _render_one(X, cam, args, want_ambiguity)
        depths.append(d)
        indices.append(i)
        ambig.append(a)
    shape, shape1 = args.shape(), args.shape(with_k=False)
    depth = np.stack(depths).reshape(shape)
    index = np.stack(indices).reshape(shape)
    amb = np.stack(ambig).reshape(shape1) if want_ambiguity else None
    depth.setflags(write=False)
    index.setflags(write=False)
    return depth, index, amb


def _f32(x: np.ndarray) -> np.ndarray:
    with np.errstate(over="ignore"):
        return x.astype(np.float32) + np.float32(0.0)  # + 0 turns -0.0 into +0.0


def _evaluations(camera, X: np.ndarray):
    """Project with the camera's own float64 formulas, and again with the camera coordinates
    moved to every corner of their rounding-error box. Returns centre (uv, d, ok) and, over all
    evaluations where the model images the point, the min/max of uv and d and any/all validity."""
    A = camera.linear_stage()
    with np.errstate(all="ignore"):
        cam = apply_linear(A, X)
        err = 4.0 * _EPS64 * (np.abs(X) @ np.abs(A[:, :-1]).T + np.abs(A[:, -1]))

        def img(c):
            uv, d = camera.img_from_cam(c)
            if uv.ndim == 1:  # line camera: a 1D image is row 0 of a one-row image
                uv = np.column_stack([uv, np.full(len(uv), 0.5)])
            ok = np.all(np.isfinite(uv), axis=1) & np.isfinite(d)
            return uv, d, ok

        uv, d, ok = img(cam)
        lo_uv = np.where(ok[:, None], uv, np.inf)
        hi_uv = np.where(ok[:, None], uv, -np.inf)
        lo_d = np.where(ok, d, np.inf)
        hi_d = np.where(ok, d, -np.inf)
        ok_any, ok_all = ok.copy(), ok.copy()
        for signs in itertools.product((-1.0, 1.0), repeat=cam.shape[1]):
            uv_c, d_c, ok_c = img(cam + np.asarray(signs) * err)
            ok_any |= ok_c
            ok_all &= ok_c
            lo_uv = np.where(ok_c[:, None], np.minimum(lo_uv, uv_c), lo_uv)
            hi_uv = np.where(ok_c[:, None], np.maximum(hi_uv, uv_c), hi_uv)
            lo_d = np.where(ok_c, np.minimum(lo_d, d_c), lo_d)
            hi_d = np.where(ok_c, np.maximum(hi_d, d_c), hi_d)
    return uv, d, ok, lo_uv, hi_uv, lo_d, hi_d, ok_any, ok_all


def _render_one(X: np.ndarray, camera, args: _render_args.RenderArgs, want_ambiguity: bool):
    W, H, K, r = args.width, args.height, args.k, args.radius
    uv, d, ok, lo_uv, hi_uv, lo_d, hi_d, ok_any, ok_all = _evaluations(camera, X)
    with np.errstate(all="ignore"):
        d32 = _f32(d)
        valid = ok & (d >= args.near) & (d <= args.far) & np.isfinite(d32)
        # rounding boxes of the projection and the depth
        tau_uv = np.maximum(EDGE_EPS, SPREAD_FACTOR * (hi_uv - lo_uv))
        box_lo, box_hi = lo_uv - tau_uv, hi_uv + tau_uv
        tau_d = SPREAD_FACTOR * (hi_d - lo_d) + 4.0 * _EPS64 * np.abs(d)
        dlo, dhi = lo_d - tau_d, hi_d + tau_d
        lo32, hi32 = _f32(dlo), _f32(dhi)
        sure_valid = (ok_all & (dlo >= args.near) & (dhi <= args.far)
                      & np.isfinite(lo32) & np.isfinite(hi32))
        maybe = (ok_any & (dhi >= args.near) & (dlo <= args.far)
                 & (np.isfinite(lo32) | np.isfinite(hi32)))
    if not want_ambiguity:
        maybe = valid
    idx = np.nonzero(maybe)[0]
    # candidate pixels: those that some position in the box could cover, clipped to the image
    if want_ambiguity:
        clo, chi = box_lo[idx], box_hi[idx]
    else:
        clo = chi = uv[idx]
    if r == 0:
        c0, c1 = np.floor(clo[:, 0]), np.floor(chi[:, 0])
        r0, r1 = np.floor(clo[:, 1]), np.floor(chi[:, 1])
    else:
        c0, c1 = np.ceil(clo[:, 0] - r - 0.5) - 1, np.floor(chi[:, 0] + r - 0.5) + 1
        r0, r1 = np.ceil(clo[:, 1] - r - 0.5) - 1, np.floor(chi[:, 1] + r - 0.5) + 1
    c0, c1 = np.clip(c0, 0, W), np.clip(c1, -1, W - 1)
    r0, r1 = np.clip(r0, 0, H), np.clip(r1, -1, H - 1)
    nc = np.maximum(c1 - c0 + 1, 0).astype(np.int64)
    nr = np.maximum(r1 - r0 + 1, 0).astype(np.int64)
    n = nc * nr
    e_pt = np.repeat(np.arange(len(idx)), n)
    start = np.cumsum(n) - n
    local = np.arange(int(n.sum())) - np.repeat(start, n)
    nc_e = np.repeat(nc, n)
    col = np.repeat(c0.astype(np.int64), n) + local % np.maximum(nc_e, 1)
    row = np.repeat(r0.astype(np.int64), n) + local // np.maximum(nc_e, 1)
    p = idx[e_pt]
    pix = row * W + col
    # the reference's own decision, with the kernel's formula
    if r == 0:
        member = valid[p] & (np.floor(uv[p, 0]) == col) & (np.floor(uv[p, 1]) == row)
    else:
        dx = col + 0.5 - uv[p, 0]
        dy = row + 0.5 - uv[p, 1]
        member = valid[p] & (dx * dx + dy * dy <= r * r)

    depth_buf = np.full((H * W, K), np.inf, dtype=np.float32)
    index_buf = np.full((H * W, K), -1, dtype=np.int64)
    m = np.nonzero(member)[0]
    order = m[np.lexsort((p[m], d32[p[m]], pix[m]))]
    opix = pix[order]
    first = np.ones(len(order), dtype=bool)
    first[1:] = opix[1:] != opix[:-1]
    gstart = np.maximum.accumulate(np.where(first, np.arange(len(order)), 0))
    rank = np.arange(len(order)) - gstart
    top = rank < K
    depth_buf[opix[top], rank[top]] = d32[p[order[top]]]
    index_buf[opix[top], rank[top]] = p[order[top]]
    if not want_ambiguity:
        return depth_buf, index_buf, None

    ambiguous = np.zeros(H * W, dtype=bool)
    # (a) entries whose membership or validity is uncertain, unless surely behind the k-th best
    if r == 0:
        inside = ((box_lo[p, 0] >= col) & (box_hi[p, 0] < col + 1)
                  & (box_lo[p, 1] >= row) & (box_hi[p, 1] < row + 1))
    else:
        cx, cy = col + 0.5, row + 0.5
        far_x = np.maximum(np.abs(cx - box_lo[p, 0]), np.abs(cx - box_hi[p, 0]))
        far_y = np.maximum(np.abs(cy - box_lo[p, 1]), np.abs(cy - box_hi[p, 1]))
        inside = far_x * far_x + far_y * far_y <= r * r
        near_x = np.maximum(np.maximum(box_lo[p, 0] - cx, cx - box_hi[p, 0]), 0.0)
        near_y = np.maximum(np.maximum(box_lo[p, 1] - cy, cy - box_hi[p, 1]), 0.0)
        possible = near_x * near_x + near_y * near_y <= r * r
    unsure = ~(sure_valid[p] & inside)
    if r > 0:
        unsure &= possible
    kth_hi = np.full(H * W, np.inf, dtype=np.float32)
    full = top & (rank == K - 1)
    kth_hi[opix[full]] = hi32[p[order[full]]]
    u_e = np.nonzero(unsure)[0]
    hit = lo32[p[u_e]] <= kth_hi[pix[u_e]]
    ambiguous[pix[u_e[hit]]] = True
    # (b) competing depths whose float32 order is not fixed
    nxt = np.nonzero(top[:-1] & ~first[1:])[0]
    a, b = p[order[nxt]], p[order[nxt + 1]]
    fixed = (hi32[a] < lo32[b]) | ((lo32[a] == hi32[a]) & (hi32[a] == lo32[b]) & (lo32[b] == hi32[b]))
    ambiguous[opix[nxt[~fixed]]] = True
    return depth_buf, index_buf, ambiguous
