"""Brute-force numpy reference of the mesh buffers: exact viewing-ray / triangle intersection.

For every pixel centre the reference intersects that pixel's preimage (a ray for every model with
straight rays, pushbroom included; a curve for the para-perspective camera) with every triangle
(every segment, for the line camera) in float64 and keeps the nearest hit by
``(depth32, face)``. Because it never projects edges, it is right for cameras whose images of
straight edges are curves.

Rays use the watertight ray/triangle test (Woop, Benthin and Wald 2013): the vertices relative
to the ray origin are sheared so that the ray runs along its dominant axis, and the edge
functions are 2D cross products of those per-vertex values, so faces sharing a vertex or an edge
see the same numbers there and a ray through an edge or a vertex never slips between them (2D
segments likewise, with ``D x (v - O)`` per vertex). Its operations are written out in the order
the Warp ray caster uses, so the two agree bit for bit. The para-perspective curve meets a
face's plane at a root of a quadratic in the curve's parameter.

``bary`` holds the perspective-correct weights of ``faces[face]``'s vertices of the world point
seen at the pixel centre (zeros where empty).

Skipped, never hit: triangles with a non-finite vertex, degenerate (zero-area) triangles, and
with ``cull_backfaces`` the triangles whose outward normal ``(v1 - v0) x (v2 - v0)`` (2D segments:
``(e_y, -e_x)``) does not face the viewing direction: front faces run counter-clockwise in the
image as displayed (x right, y down), ``(u1 - u0)(v2 - v0) - (u2 - u0)(v1 - v0) < 0``. Hits count
iff the depth is inside the model's domain (e.g. > 0 for central cameras) and
``near <= depth <= far``.

Brute force: the cost grows as pixels x faces, so it serves
checks at small sizes.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from .. import _checks, _render_args
from ..cameras.base import Camera, apply_linear
from ..cameras.paraperspective import ParaPerspective
from ..conventions import pixel_centers
from ..results import MeshBuffers

#: Image distance (pixels) from a triangle edge under which a pixel centre counts as on the edge.
MESH_EDGE_EPS = 1e-4
#: Relative depth difference under which two surfaces at a pixel count as tied.
MESH_DEPTH_RTOL = 1e-6
#: Relative distance (of the hit point's magnitude plus the face's size) beyond which a float64
#: hit point outside its face's bounding box counts as noise: the ray lies in the face's plane up
#: to rounding, and the kernels' BVH boxes (padded by 1e-6 of the scene) need not contain such a
#: point, so a face hit that way never decides a pixel beyond doubt.
MESH_OFF_BOX = 1e-9
_STEP = 1e-3  # pixel step of the finite differences giving barycentric gradients
_PAIRS = 1 << 21  # (pixel, triangle) pairs evaluated at once


def mesh_arrays(vertices: Any, faces: Any, camera: Camera) -> tuple[np.ndarray, np.ndarray]:
    """Vertices as float64 (V, world_dim) and faces as int64 (F, world_dim), validated; accepts
    a ``trimesh.Trimesh`` as ``vertices`` with ``faces=None``."""
    if hasattr(vertices, "vertices") and hasattr(vertices, "faces"):
        if faces is not None:
            raise TypeError(f"faces must be None when vertices is a mesh ({type(vertices).__name__}), "
                            "which brings its own faces")
        vertices, faces = np.asarray(vertices.vertices), np.asarray(vertices.faces)
    dim = camera.world_dim
    V = _checks.points_array(vertices, "vertices", dim).astype(np.float64)
    if faces is None:
        raise TypeError("faces must be given (an (F, 3) integer array) unless vertices is a mesh")
    F = _checks.faces_array(faces, len(V), arity=dim)
    return V, F


def render_mesh(vertices: Any, faces: Any, camera: Any, width: int, height: int | None, *,
                near: float | None = None, far: float | None = None,
                cull_backfaces: bool = False) -> MeshBuffers:
    """Depth, face and barycentric buffers of a triangle mesh (numpy reference).

    Args:
        vertices: (V, 3) float world points ((V, 2) for the line camera), or a
            ``trimesh.Trimesh`` (then ``faces=None``).
        faces: (F, 3) integer vertex indices ((F, 2) segments for the line camera).
        camera: a camera model, or a sequence of cameras of one model.
        width, height: image size in pixels (line camera: ``height`` None or 1).
        near, far: inclusive depth clip range (default unbounded).
        cull_backfaces: skip triangles seen from behind (see the module docstring).

    Returns:
        ``MeshBuffers``: depth float32 ([M,] H, W) ``+inf`` empty; face int64 ``-1`` empty;
        bary float32 ([M,] H, W, 3) (line camera (W, 2)), zeros where empty.
    """
    res, _ = _render(vertices, faces, camera, width, height, near, far, cull_backfaces, False,
                     MESH_EDGE_EPS, MESH_DEPTH_RTOL)
    return res


def ambiguous_mesh(vertices: Any, faces: Any, camera: Any, width: int, height: int | None, *,
                   near: float | None = None, far: float | None = None,
                   cull_backfaces: bool = False, edge_eps: float = MESH_EDGE_EPS,
                   depth_rtol: float = MESH_DEPTH_RTOL) -> np.ndarray:
    """Pixels of :func:`render_mesh` whose owner is not decided beyond rounding: a candidate
    surface's edge passes within ``edge_eps`` pixels of the centre, two candidate depths (or a
    depth and a clip bound) are within ``depth_rtol`` relative, or a candidate's float64 hit
    point lies outside its face's box (``MESH_OFF_BOX``: the ray in the face's plane, the depth
    rounding noise). Bool, buffer shape."""
    eps = _checks.real_scalar(edge_eps, "edge_eps", nonnegative=True)
    rtol = _checks.real_scalar(depth_rtol, "depth_rtol", nonnegative=True)
    return _render(vertices, faces, camera, width, height, near, far, cull_backfaces, True,
                   eps, rtol)[1]


def _render(vertices, faces, camera, width, height, near, far, cull, want_amb, eps, rtol):
    args = _render_args.render_args(camera, width, height, near=near, far=far)
    if not isinstance(cull, (bool, np.bool_)):
        raise TypeError(f"cull_backfaces must be a bool, got {type(cull).__name__}")
    V, F = mesh_arrays(vertices, faces, args.cameras[0])
    nb = args.cameras[0].world_dim
    out_d, out_f, out_b, out_a = [], [], [], []
    for cam in args.cameras:
        d, f, b, a = _render_one(V, F, cam, args, bool(cull), want_amb, eps, rtol)
        out_d.append(d), out_f.append(f), out_b.append(b), out_a.append(a)
    shape = args.shape(with_k=False)
    depth = np.stack(out_d).reshape(shape)
    face = np.stack(out_f).reshape(shape)
    bary = np.stack(out_b).reshape(shape + (nb,))
    for a in (depth, face, bary):
        a.setflags(write=False)
    amb = np.stack(out_a).reshape(shape) if want_amb else None
    return MeshBuffers(depth=depth, face=face, bary=bary), amb


def _centres(args) -> np.ndarray:
    c = pixel_centers(args.width, args.height)
    return c[:, 0] if args.line else c


def _render_one(V, F, cam, args, cull, want_amb, eps, rtol):
    uv = _centres(args)
    n_pix, nb = len(uv), cam.world_dim
    best_d = np.full(n_pix, np.inf, dtype=np.float32)
    best_f = np.full(n_pix, -1, dtype=np.int64)
    best_b = np.zeros((n_pix, nb), dtype=np.float32)
    best_s = np.full(n_pix, np.nan)
    ok_tri = np.all(np.isfinite(V[F]), axis=(1, 2)) if len(F) else np.zeros(0, bool)
    tris = np.nonzero(ok_tri)[0]
    lo, hi = cam.depth_domain
    near, far = args.near, args.far
    chunk = max(1, _PAIRS // max(n_pix, 1))
    cand = []  # (pixel, face, depth, min signed edge distance in px) of every candidate
    for c0 in range(0, len(tris), chunk):
        tc = tris[c0:c0 + chunk]
        layers = _intersect(cam, V, F[tc], uv, cull, want_amb)
        if want_amb:
            du = _shift(uv, 0, args.line)
            layers_u = _intersect(cam, V, F[tc], du, cull)
            layers_v = _intersect(cam, V, F[tc], _shift(uv, 1, args.line), cull) if not args.line else None
        for li, (s, b, off) in enumerate(layers):
            with np.errstate(invalid="ignore"):
                inside = np.all(b >= 0, axis=2)
                good = inside & (s > lo) & (s < hi) & (s >= near) & (s <= far)
                s32 = np.where(good, _f32(s), np.inf)
            # nearest by (depth32, face) within the chunk, then merge with the running best
            fidx = np.broadcast_to(tc, s32.shape)
            order = np.lexsort((fidx, s32), axis=1)[:, 0] if s32.shape[1] else np.zeros(n_pix, int)
            if s32.shape[1] == 0:
                continue
            rows = np.arange(n_pix)
            cd, cf = s32[rows, order], tc[order]
            better = (cd < best_d) | ((cd == best_d) & (cf < best_f) & np.isfinite(cd))
            best_d = np.where(better, cd, best_d)
            best_f = np.where(better, cf, best_f)
            best_b = np.where(better[:, None], b[rows, order].astype(np.float32), best_b)
            best_s = np.where(better, s[rows, order], best_s)
            if want_amb:
                with np.errstate(invalid="ignore", divide="ignore"):
                    grads = [(layers_u[li][1] - b) / _STEP]
                    if layers_v is not None:
                        grads.append((layers_v[li][1] - b) / _STEP)
                    gn = np.sqrt(sum(g * g for g in grads))
                    dist = np.min(b / gn, axis=2)
                    tol = rtol * np.abs(s) + 1e-300
                    edge_on = off & inside  # a noise hit: its barycentric gradients are noise too
                    maybe = (np.isfinite(s) & ((dist >= -eps) | edge_on) & (s > lo - tol) & (s < hi + tol)
                             & (s >= near - tol) & (s <= far + tol))
                    sure = ((dist > eps) & (s > lo + tol) & (s < hi - tol)
                            & (s >= near + tol) & (s <= far - tol) & ~off)
                p_i, t_i = np.nonzero(maybe)
                cand.append((p_i, tc[t_i], s[p_i, t_i], sure[p_i, t_i]))
    best_b[best_f < 0] = 0.0
    if not want_amb:
        return best_d, best_f, best_b, None
    amb = np.zeros(n_pix, dtype=bool)
    if cand:
        p_i = np.concatenate([c[0] for c in cand])
        f_i = np.concatenate([c[1] for c in cand])
        s_i = np.concatenate([c[2] for c in cand])
        sure = np.concatenate([c[3] for c in cand])
        w = best_f[p_i] >= 0
        is_winner = w & (f_i == best_f[p_i]) & (s_i == best_s[p_i])
        amb[p_i[is_winner & ~sure]] = True          # the winner itself is marginal
        amb[p_i[~w]] = True                          # no hit, but a marginal candidate
        sw = best_s[p_i]
        tol = rtol * np.maximum(np.abs(sw), np.abs(s_i))
        with np.errstate(invalid="ignore"):
            rival = w & ~is_winner & (s_i <= sw + tol)
        amb[p_i[rival]] = True                       # another surface ties or may cover it
    return best_d, best_f, best_b, amb


def _shift(uv, axis, line):
    if line:
        return uv + _STEP
    out = uv.copy()
    out[:, axis] += _STEP
    return out


def _f32(x):
    with np.errstate(over="ignore"):
        return x.astype(np.float32) + np.float32(0.0)


def _off_box(O, D, s, b, *corners):
    """(P, T) bool: the float64 hits (depth s finite, barycentrics b >= 0) whose point O + s D
    lies outside the box of the face's corners ((T, d) each) by more than MESH_OFF_BOX of its
    magnitude plus the box's size (max norms)."""
    off = np.zeros(s.shape, bool)
    with np.errstate(all="ignore"):
        p, t = np.nonzero(np.isfinite(s) & np.all(b >= 0, axis=2))
        if len(p):
            X = O[p] + s[p, t][:, None] * D[p]
            lo = np.minimum.reduce([c[t] for c in corners])
            hi = np.maximum.reduce([c[t] for c in corners])
            out = np.max(np.maximum(lo - X, X - hi), axis=-1)
            scale = np.max(np.abs(X), axis=-1) + np.max(hi - lo, axis=-1)
            off[p, t] = out > MESH_OFF_BOX * scale
    return off


def _dot(a, b):
    """a . b over the last axis, as the kernels evaluate it: (a0 b0 + a1 b1) + a2 b2."""
    return (a[..., 0] * b[..., 0] + a[..., 1] * b[..., 1]) + a[..., 2] * b[..., 2]


def _cross(a, b):
    """a x b over the last axis, component by component as in the kernels."""
    a0, a1, a2 = a[..., 0], a[..., 1], a[..., 2]
    b0, b1, b2 = b[..., 0], b[..., 1], b[..., 2]
    return np.stack(np.broadcast_arrays(a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0), -1)


def _intersect(cam: Camera, V, F, uv, cull, want_off=False):
    """Layers of (depth (P, T), barycentrics (P, T, nb), off (P, T)) of each pixel's preimage with
    each face; NaN depth where there is no intersection. ``off`` (None unless ``want_off``): the
    float64 hit point lies outside the face's box by more than rounding (``_off_box``), where the
    ray lies in the face's plane up to rounding and its depth is noise (never for the
    para-perspective curves, whose caster walks depth pieces). Every operation is written out in the order the
    Warp ray caster uses, so the two agree bit for bit."""
    if cam.model.pixels == "curves":
        return _intersect_curve(cam, V, F, uv, cull)
    O, D = cam.rays(uv)
    if cam.world_dim == 2:
        return [_intersect_segments(O, D, V, F, cull, want_off)]
    v0, v1, v2 = V[F[:, 0]], V[F[:, 1]], V[F[:, 2]]
    Dp, Op = D[:, None, :], O[:, None, :]
    with np.errstate(all="ignore"):
        # watertight ray / triangle (Woop, Benthin, Wald 2013) with the depth-rate direction D
        # (the ray parameter is the depth): each vertex relative to the origin is sheared so that
        # the ray runs along D's dominant axis kz; the edge functions are 2D cross products of
        # per-vertex values, so faces sharing a vertex or an edge see the same numbers there
        kz = _dominant_axis(D)
        d = _cycled(D[:, None, :], kz)
        rz = 1.0 / d[..., 2]
        sx, sy = d[..., 0] * rz, d[..., 1] * rz

        def shear(X):
            A = _cycled(X[None] - Op, kz)
            return A[..., 0] - sx * A[..., 2], A[..., 1] - sy * A[..., 2], A[..., 2]

        ax, ay, az = shear(v0)
        bx, by, bz = shear(v1)
        cx, cy, cz = shear(v2)
        U = cx * by - cy * bx
        V_ = ax * cy - ay * cx
        W_ = bx * ay - by * ax
        inside = ((U >= 0) & (V_ >= 0) & (W_ >= 0)) | ((U <= 0) & (V_ <= 0) & (W_ <= 0))
        det = (U + V_) + W_
        T = (U * az + V_ * bz) + W_ * cz
        inv = 1.0 / det
        tiny = ~np.isfinite(inv)  # |det| below 1 / DBL_MAX: divide instead
        b = np.stack([np.where(tiny, U / det, U * inv), np.where(tiny, V_ / det, V_ * inv),
                      np.where(tiny, W_ / det, W_ * inv)], axis=2)
        s = np.where(tiny, T / det, T * inv) * rz
        bad = ~inside | (det == 0) | ~np.isfinite(s)
        if cull:
            bad |= ~(_dot(Dp, _cross((v1 - v0)[None], (v2 - v0)[None])) < 0)
        s = np.where(bad, np.nan, s)
        off = _off_box(O, D, s, b, v0, v1, v2) if want_off else None
    return [(s, b, off)]


def _dominant_axis(D):
    """Per ray, the axis of D's largest magnitude (the first of equal ones), as the kernels."""
    a = np.abs(D)
    k = np.where(a[:, 1] > a[:, 0], 1, 0)
    return np.where(a[:, 2] > a[np.arange(len(D)), k], 2, k)


def _cycled(A, kz):
    """(A[kx], A[ky], A[kz]) along the last axis of (P, T, 3) A, kx and ky the axes after the
    per-pixel kz (P,)."""
    idx = (kz[:, None] + np.array([1, 2, 3])) % 3
    return np.take_along_axis(A, np.broadcast_to(idx[:, None, :], A.shape[:2] + (3,)), axis=2)


def _intersect_segments(O, D, V, F, cull, want_off=False):
    v0, v1 = V[F[:, 0]], V[F[:, 1]]
    dx, dy = D[:, None, 0], D[:, None, 1]
    with np.errstate(all="ignore"):
        # O + s D = b0 v0 + b1 v1 with g_j = D x (v_j - O) per vertex (watertight: a vertex
        # shared by two segments gives both the same g)
        r0x, r0y = v0[None, :, 0] - O[:, None, 0], v0[None, :, 1] - O[:, None, 1]
        r1x, r1y = v1[None, :, 0] - O[:, None, 0], v1[None, :, 1] - O[:, None, 1]
        g0 = dx * r0y - dy * r0x
        g1 = dx * r1y - dy * r1x
        den = g1 - g0
        s = (r0x * r1y - r0y * r1x) / den
        bad = (den == 0) | ~np.isfinite(s)
        if cull:
            ex, ey = (v1[:, 0] - v0[:, 0])[None], (v1[:, 1] - v0[:, 1])[None]
            bad |= ~(dx * ey - dy * ex < 0)   # normal (e_y, -e_x) against D
        # 0 - x, as Warp negates (so a zero weight is +0 in both)
        b = np.stack(np.broadcast_arrays(g1 / den, 0.0 - g0 / den), axis=2)
    s = np.where(bad, np.nan, s)
    off = _off_box(O[:, :2], D[:, :2], s, b, v0[:, :2], v1[:, :2]) if want_off else None
    return s, b, off


def _intersect_curve(cam: ParaPerspective, V, F, uv, cull):
    """Para-perspective: the preimage of (u, v) is ``(x, y, z) = (a, b) / g, z = 2 Z - Z^2 g``
    for ``g`` in (0, 2 / Z); a plane n . X = c meets it where
    ``-n_z Z^2 g^2 + (2 n_z Z - c) g + (n_x a + n_y b) = 0``."""
    K, zb = cam.K, cam.zbar
    Vc = apply_linear(cam.linear_stage(), V)
    v0, v1, v2 = Vc[F[:, 0]], Vc[F[:, 1]], Vc[F[:, 2]]
    e1, e2 = v1 - v0, v2 - v0
    n = _cross(e1, e2)
    cpl = _dot(n, v0)
    bb = (uv[:, 1] - K[1, 2]) / K[1, 1]
    aa = ((uv[:, 0] - K[0, 2]) - K[0, 1] * bb) / K[0, 0]
    zz = zb * zb
    alpha = (-n[None, :, 2]) * zz
    beta = (2.0 * zb) * n[None, :, 2] - cpl[None]
    gamma = n[None, :, 0] * aa[:, None] + n[None, :, 1] * bb[:, None]
    d00, d01, d11 = _dot(e1, e1), _dot(e1, e2), _dot(e2, e2)
    den = d00 * d11 - d01 * d01
    with np.errstate(all="ignore"):
        disc = beta * beta - (4.0 * alpha) * gamma
        sq = np.sqrt(disc)
        q = -0.5 * (beta + np.where(beta >= 0, sq, -sq))
        lin = alpha == 0
        g1 = np.where(lin, -gamma / beta, q / alpha)
        g2 = np.where(lin, np.nan, gamma / q)
        layers = []
        for g in (g1, g2):
            g = np.where((disc >= 0) & (g > 0) & (g < 2.0 / zb), g, np.nan)
            X = np.stack(np.broadcast_arrays(aa[:, None] / g, bb[:, None] / g, 2.0 * zb - zz * g), axis=2)
            r = X - v0[None]
            d20, d21 = _dot(r, e1[None]), _dot(r, e2[None])
            b1 = (d11 * d20 - d01 * d21) / den
            b2 = (d00 * d21 - d01 * d20) / den
            s = X[..., 2]
            bad = ~np.isfinite(s) | (den == 0)[None]
            if cull:
                gg = (g * g) * zz
                tang = np.stack(np.broadcast_arrays(aa[:, None] / gg, bb[:, None] / gg, np.ones_like(g)), axis=2)
                bad |= ~(_dot(tang, n[None]) < 0)
            layers.append((np.where(bad, np.nan, s), np.stack([(1.0 - b1) - b2, b1, b2], axis=2),
                           np.zeros(s.shape, bool)))
    return layers
