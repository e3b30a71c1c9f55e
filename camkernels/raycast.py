"""Host side of the ray casters (``kernels/raycast.py``, ``kernels/raycast_filtered.py``): which
caster a device uses (``ray_caster``), the launch parameters (the cameras' rays, their depth spans
of the mesh, the mesh's box, the thread tiles, the filter's float32 rows) and the launches.

Triangle meshes are ray cast by the float32-filtered caster where it is enabled
(``filter_enabled``): a float32 traversal whose triangle test has rigorous error bounds, then a
launch of float64 tests of its possible hits only, which traverses the rare pixels with more
again. Elsewhere, and for the line camera's segment meshes, the exact caster does all the work
(every candidate tested in float64, Warp's public ``bvh_query_ray``). Both give the same buffers
bit for bit (the tests run both); the filter is the faster (figures: bench/RESULTS.md).

Lens cameras' pixel rays come from a ray table (``ray_table``): every pixel centre's direction
in the camera frame, computed once per intrinsics, image size and device by the ray family's
``table`` kernel (the per-pixel Newton inverse) and kept for the next renders (24 bytes a pixel,
``RAY_TABLES_KEEP`` tables), so a lens ray cast costs about a pinhole's.

The filtered traversal is C++ that reads Warp's BVH nodes through Warp's own C++ types
(``kernels/raycast_filtered.cpp``), so ``filter_enabled(device, bvh)`` lets it run only where
``RAY_FILTER`` allows it, on a Warp BVH layout it was written for (``FILTER_LAYOUTS``: the
fingerprint ``bvh_layout`` takes of Warp's C++ headers), and once it passed a self-test at its
first use per (device, BVH constructor): both casters render ``_check_scene`` and must agree bit
for bit. Otherwise one RuntimeWarning says why, and the exact caster renders there.
"""

from __future__ import annotations

import hashlib
import os
import re
import threading
import warnings
from functools import partial
from typing import TYPE_CHECKING, Any

import numpy as np

from . import _arrays, _cpu
from .cameras.base import Camera

if TYPE_CHECKING:
    from ._render_args import RenderArgs
    from .mesh import DeviceMesh

#: Per device kind: whether the float32-filtered caster may run at all (the tests turn it off to
#: run the exact caster alone). Where it may, it runs once it passed its self-test on that device
#: and BVH constructor (``filter_enabled``).
RAY_FILTER = {"cpu": True, "cuda": True}
#: Fingerprints (``bvh_layout``) of the Warp C++ BVH layout the filtered traversal reads through
#: Warp's own types (``kernels/raycast_filtered.cpp``): warp-lang 1.19 and 1.20 share this one.
#: Another layout is never read, since reading it could fault rather than merely disagree.
FILTER_LAYOUTS = ("28d4ef03a16f14e7",)

#: The self-tests' outcomes by (device, BVH constructor): True where the filtered caster runs
#: (``filter_enabled``; clear it to test again).
SELF_TESTS: dict[tuple[str, str], bool] = {}
_CHECK_LOCK = threading.Lock()


def _kernels():
    from .kernels import raycast as kr

    return kr


def bvh_layout() -> str:
    """A fingerprint of the installed Warp's BVH layout: the text of ``struct BVHPackedNodeHalf``,
    ``struct BVH``, ``bvh_get`` and ``intersect_ray_aabb`` in its C++ headers, comments and
    white space removed (the filtered traversal's C++ reads exactly these)."""
    import warp

    native = os.path.join(os.path.dirname(warp.__file__), "native")
    with open(os.path.join(native, "bvh.h")) as f:
        bvh = f.read()
    with open(os.path.join(native, "intersect.h")) as f:
        isect = f.read()
    parts = [_block(bvh, "struct BVHPackedNodeHalf"), _block(bvh, "struct BVH {"),
             _block(bvh, "CUDA_CALLABLE inline BVH bvh_get"), _block(isect, "intersect_ray_aabb(const vec3& pos")]
    parts = [re.sub(r"\s+", " ", re.sub(r"//[^\n]*", "", p)) for p in parts]
    return hashlib.sha256("\n".join(parts).encode()).hexdigest()[:16]


def _block(src: str, start: str) -> str:
    """The text of ``src`` from ``start`` to the brace closing the block that follows it."""
    i = src.index(start)
    depth = 0
    for j in range(src.index("{", i), len(src)):
        depth += (src[j] == "{") - (src[j] == "}")
        if depth == 0:
            return src[i:j + 1]
    raise ValueError(f"unbalanced braces after {start!r}")


def filter_enabled(device: str, bvh: str = "sah") -> bool:
    """Whether the float32-filtered caster runs on ``device`` for meshes with BVHs built by
    ``bvh``: allowed by ``RAY_FILTER``, on a known Warp BVH layout (``FILTER_LAYOUTS``), and
    agreeing bit for bit with the exact caster on a small canonical scene (run once per device
    and constructor, at first use). Otherwise the exact caster renders, with one warning that
    says why."""
    if not RAY_FILTER["cuda" if device.startswith("cuda") else "cpu"]:
        return False
    key = (device, bvh)
    with _CHECK_LOCK:
        if key not in SELF_TESTS:
            why = _self_test(device, bvh)
            if why:
                warnings.warn(f"camkernels: the float32-filtered ray caster is off on {device} (bvh={bvh!r}): "
                              f"{why}; the exact caster renders the same buffers, slower", RuntimeWarning,
                              stacklevel=2)
            SELF_TESTS[key] = not why
        return SELF_TESTS[key]


def ray_caster(device: str, bvh: str = "sah") -> str:
    """"filtered" or "exact": the caster a triangle-mesh ray cast on ``device`` uses (for meshes
    whose BVH ``bvh`` builds)."""
    return "filtered" if filter_enabled(device, bvh) else "exact"


def _self_test(device: str, bvh: str) -> str:
    """Why the filtered caster cannot run on this device and BVH constructor ("" if it can): an
    unknown Warp BVH layout, an error, or buffers differing from the exact caster's on
    ``_check_scene``."""
    try:
        layout = bvh_layout()
    except (OSError, ValueError) as e:
        return f"Warp's BVH headers could not be read ({e})"
    if layout not in FILTER_LAYOUTS:
        import warp

        return (f"warp-lang {warp.__version__}'s BVH layout (fingerprint {layout}) is not one it was "
                f"built for ({', '.join(FILTER_LAYOUTS)})")
    from ._render_args import render_args
    from .mesh import DeviceMesh

    V, F, cams = _check_scene()
    try:
        mesh = DeviceMesh(V, F, device=device, bvh=bvh)
        for cam in cams:
            args = render_args(cam, 40, 40)
            got = [_buffers(mesh, cam, args, filtered) for filtered in (True, False)]
            if any(a.tobytes() != b.tobytes() for a, b in zip(*got)):
                return "it disagrees with the exact caster on the self-test scene"
    except Exception as e:  # a compile or launch failure of the native traversal
        return f"its self-test raised {type(e).__name__}: {e}"
    return ""


def _buffers(mesh: DeviceMesh, cam: Camera, args: RenderArgs, filtered: bool) -> list[np.ndarray]:
    """One camera's (depth, face, bary) as numpy arrays, ray cast by the filtered or exact caster."""
    wp = _arrays.warp()
    n = args.width * args.height
    out = [wp.empty(n, dtype=wp.float32, device=mesh.device), wp.empty(n, dtype=wp.int64, device=mesh.device),
           wp.empty((n, 3), dtype=wp.float32, device=mesh.device)]
    _cast(mesh, (cam,), args, False, *out, filtered=filtered)
    return [a.numpy() for a in out]


def _check_scene():
    """The self-test's scene: a 16 x 16-cell grid whose vertices and cell diagonals fall on pixel
    centres of the first camera (shared edges, vertex ties, pixels with more possible hits than
    the first pass's two slots), a bumpy sheet in front of a quarter of it (a second layer: both
    children of nodes hit, nearest first), faces grazing the first camera's rays, and a second,
    oblique camera. Returns (vertices, faces, cameras); 40 x 40 pixels each."""
    from . import geometry
    from .cameras.pinhole import Pinhole

    n, s = 17, 0.125
    xs = (np.arange(n) - 8) * s
    X, Y = np.meshgrid(xs, xs)
    V = [np.column_stack([X.ravel(), Y.ravel(), np.zeros(n * n)])]
    r, c = np.meshgrid(np.arange(n - 1), np.arange(n - 1), indexing="ij")
    a = (r * n + c).ravel()
    F = [np.concatenate([np.column_stack([a, a + 1, a + n + 1]), np.column_stack([a, a + n + 1, a + n])])]
    m = 7
    X2, Y2 = np.meshgrid(np.linspace(0.05, 0.8, m), np.linspace(0.05, 0.8, m))
    Z2 = -0.5 + 0.1 * np.sin(9 * X2) * np.cos(7 * Y2) + 0.01 * np.cos(31 * X2 + 17 * Y2)
    V.append(np.column_stack([X2.ravel(), Y2.ravel(), Z2.ravel()]))
    r, c = np.meshgrid(np.arange(m - 1), np.arange(m - 1), indexing="ij")
    a = (r * m + c).ravel() + n * n
    F.append(np.concatenate([np.column_stack([a, a + 1, a + m + 1]), np.column_stack([a, a + m + 1, a + m])]))
    o = n * n + m * m
    V.append(np.array([[0, -0.6, -1.5], [0, -0.2, -1.0], [0, -0.6, -0.5], [0, -1.0, -1.0],
                       [1e-7, 0.3, -1.2], [-1e-7, 0.6, -0.9], [0, 0.6, -1.5]]))
    F.append(np.array([[0, 1, 2], [0, 2, 3], [4, 5, 6]]) + o)
    R, t = geometry.look_at(np.array([0.0, 0.0, -4.0]), np.zeros(3))
    R2, t2 = geometry.look_at(np.array([1.3, -0.9, -3.1]), np.array([0.1, 0.05, 0.0]))
    cams = [Pinhole.from_intrinsics(f=64.0, cx=20.5, cy=20.5, R=R, t=t),
            Pinhole.from_intrinsics(f=45.0, cx=20.0, cy=20.0, R=R2, t=t2)]
    return np.vstack(V), np.vstack(F), cams


def launch(mesh: DeviceMesh, cams: tuple[Camera, ...], args: RenderArgs, cull: bool, depth, face,
           bary) -> None:
    """Ray cast the mesh through the cameras (pixels that back-project to straight rays) into the
    flat buffers depth, face and bary (camera, row, column order): triangle meshes by the
    filtered caster where ``filter_enabled``, everything else by the exact caster."""
    filtered = mesh.world_dim == 3 and len(mesh.valid_faces) > 0 and filter_enabled(mesh.device, mesh.bvh_kind)
    _cast(mesh, cams, args, cull, depth, face, bary, filtered=filtered)


def _cast(mesh: DeviceMesh, cams: tuple[Camera, ...], args: RenderArgs, cull: bool, depth, face, bary, *,
          filtered: bool) -> None:
    """``launch`` by the filtered caster (``filtered``: triangle meshes with faces) or the exact one."""
    wp = _arrays.warp()
    kr = _kernels()
    dev = mesh.device
    empty_mesh = len(mesh.valid_faces) == 0
    if empty_mesh:
        bvh_id, items = 0, wp.zeros(1, dtype=wp.int32, device=dev)
    else:
        bvh, items = mesh.bvh()
        bvh_id = bvh.id
    rows = mesh.rows()
    which, params = ray_params(cams, dev, args.width, args.height)
    lo, hi = cams[0].depth_domain
    box = ray_box(mesh)
    span = ray_spans(mesh, cams, args.near, args.far)
    tiles, total = ray_tiles(len(cams), args.width, args.height)
    geo = [params, span, box[0], box[1], box[2], args.width, args.height]
    exact = [rows, items, wp.uint64(bvh_id), *geo, args.near, args.far, lo, hi, int(cull), tiles]
    out = [depth, face, bary]
    if empty_mesh or mesh.world_dim != 3 or not filtered:
        launch_pixels(kr.RAYCAST[which], total, exact, out, dev)
        return
    # the float32 traversal leaves each pixel's possible hits in its buffers; their float64 tests
    # then write the buffers (each range's pixels are its own in both launches)
    launch_pixels(kr.RAYCAST_FILTERED[which], total, [wp.uint64(bvh_id), mesh.rows32(), *geo, int(cull), tiles],
                  out, dev)
    launch_pixels(kr.RAYCAST_RESOLVE[which], total, exact, out, dev)


def launch_pixels(kernel, total: int, inputs: list, outputs: list, device: str) -> None:
    """Launch a caster's kernel over thread indices [0, total) (``ray_tiles``), split over the
    CPU's threads; its arguments: ``inputs``, a range's first thread index, ``outputs``."""
    wp = _arrays.warp()
    block = {"block_dim": _kernels().RAYCAST_BLOCK_DIM} if device.startswith("cuda") else {}
    _cpu.run([partial(wp.launch, kernel, dim=b - a, inputs=[*inputs, a, *outputs], device=device, **block)
              for a, b in _cpu.ranges(total, device, min_work=_cpu.MIN_WORK // 8)], [kernel.module], device)


def depth_span(cam: Camera, bounds, near: float, far: float) -> tuple[float, float]:
    """Depths at which a hit can lie: the clip range and the model's domain, cut to the depths of
    the mesh's bounding box (``Camera.depth_bounds``), padded."""
    dmin, dmax = cam.depth_bounds(*bounds)
    dlo, dhi = cam.depth_domain
    pad = 1e-6 * (1.0 + max(abs(dmin), abs(dmax)))
    return max(near, dmin - pad, dlo), min(far, dmax + pad, dhi)


def ray_params(cams: tuple[Camera, ...], device: str, width: int | None = None,
               height: int | None = None) -> tuple[str, Any]:
    """(ray family name, Warp array of the cameras' ray parameters), from the cameras' model's
    twin (``RAYS``), with the family's ray table of a width x height image where it has one
    (``ray_table``); kept on a single camera."""
    if len(cams) == 1:
        return cams[0]._memo(("ray_params", device, width, height),
                             lambda: _make_ray_params(cams, device, width, height))
    return _make_ray_params(cams, device, width, height)


def _make_ray_params(cams, device: str, width, height) -> tuple[str, Any]:
    wp = _arrays.warp()
    family = cams[0].model.kernels().RAYS
    params = [family.params(c) for c in cams]
    if family.table is not None and width is not None:
        for p in params:
            p.dirs = ray_table(family, p, width, height, device)
            p.width = width
    out = wp.array(params, dtype=family.Params, device=device)
    out.keep = params  # the parameters hold their ray tables: alive while the array is
    return family.name, out


#: Ray tables kept (``ray_table``), least recently used dropped first: cameras sharing intrinsics
#: and image size (the images of one COLMAP camera) share one.
RAY_TABLES_KEEP = 4
#: The kept ray tables, by (family, device, width, height, intrinsics); oldest first.
RAY_TABLES: dict = {}
_TABLE_LOCK = threading.Lock()


def ray_table(family, p, width: int, height: int, device: str):
    """(height * width,) ``wp.vec3d``: the camera-frame ray direction of every pixel centre of a
    camera of ray family ``family`` with parameters ``p``, by the family's ``table`` kernel (the
    same numbers its ``ray`` computes per pixel), made once per intrinsics, image size and device
    and kept (``RAY_TABLES_KEEP``)."""
    wp = _arrays.warp()
    key = (family.name, device, width, height, p.fx, p.fy, p.cx, p.cy, p.skew, tuple(p.c), p.e0, p.e1,
           p.rho2_max, p.range_depth)
    with _TABLE_LOCK:
        got = RAY_TABLES.pop(key, None)
        if got is None:
            got = wp.empty(width * height, dtype=wp.vec3d, device=device)
            n = width * height
            _cpu.run([partial(wp.launch, family.table, dim=b - a, inputs=[p, width, a, got], device=device)
                      for a, b in _cpu.ranges(n, device, min_work=_cpu.MIN_WORK // 8)], [family.table.module],
                     device)
        RAY_TABLES[key] = got
        while len(RAY_TABLES) > RAY_TABLES_KEEP:
            RAY_TABLES.pop(next(iter(RAY_TABLES)))
    return got


def ray_spans(mesh: DeviceMesh, cams: tuple[Camera, ...], near: float, far: float):
    """(M, 2) float64 Warp array: each camera's depth span of the mesh (``depth_span``; (1, 0),
    empty, for a mesh without valid faces); a single camera keeps its last one, reused while mesh
    box, near and far stay the same."""
    wp = _arrays.warp()
    empty_mesh = len(mesh.valid_faces) == 0
    key = None if empty_mesh else (mesh.bounds[0].tobytes(), mesh.bounds[1].tobytes(), near, far)

    def make():
        spans = ([[1.0, 0.0]] * len(cams) if empty_mesh else
                 [depth_span(c, mesh.bounds, near, far) for c in cams])
        return wp.array(np.array(spans), dtype=wp.float64, device=mesh.device)

    if len(cams) > 1:
        return make()
    slot = cams[0]._memo(("ray_span", mesh.device), lambda: [None])
    entry = slot[0]  # (key, array), replaced whole: safe when threads share the camera
    if entry is None or entry[0] != key:
        entry = (key, make())
        slot[0] = entry
    return entry[1]


def ray_tiles(m: int, W: int, H: int) -> tuple[Any, int]:
    """The casters' thread tiles (``RAYCAST_TILE`` cut to the image, so a line camera's warp
    casts 32 pixels of its one row) as the kernels' ``tiles`` (tile width, height, tiles a row,
    threads a camera), and the launch size. Row-major when the padding of the last tiles would
    take the launch past 2^31 - 1 threads (row-major has none)."""
    wp = _arrays.warp()
    tw, th = _kernels().RAYCAST_TILE or (W, 1)
    tw, th = min(tw, W), min(th, H)
    cols = -(-W // tw)
    per_camera = cols * -(-H // th) * tw * th
    if m * per_camera > 2**31 - 1:
        tw, th, cols, per_camera = W, 1, 1, W * H
    return wp.vec4i(tw, th, cols, per_camera), m * per_camera


def ray_box(mesh: DeviceMesh) -> tuple[Any, Any, Any]:
    """The mesh's bounding box, padded, and the centre of its BVH's boxes, as float64 3-vectors:
    rays are clipped to the box before the float32 traversal starts, so the start point is never
    far from the geometry, and traverse relative to the centre."""
    wp = _arrays.warp()
    if mesh.bounds is None:
        return wp.vec3d(0.0, 0.0, 0.0), wp.vec3d(-1.0, -1.0, -1.0), wp.vec3d(0.0, 0.0, 0.0)
    lo, hi = mesh.bounds
    pad = 1e-6 * (1.0 + mesh.extent)
    if mesh.world_dim == 2:
        lo, hi = np.append(lo, -1.0), np.append(hi, 1.0)
    return wp.vec3d(*(lo - pad)), wp.vec3d(*(hi + pad)), wp.vec3d(*mesh.centre)


def filter_rows(X: np.ndarray, centre: np.ndarray) -> np.ndarray:
    """(m, 3, 4) float32 rows of the float32 ray filter (``kernels/raycast_filtered.py``) for
    (m, 3, 3) float64 triangles X: X0 - centre, X1 - X0, X2 - X0 (the float64 differences rounded
    to float32; beyond float32's range: inf, the filter's unsure case), each with its L1 norm in w,
    rounded up and at least ``FILTER_MIN_NORM`` (so that the filter's allowance also covers
    underflow, whose errors are absolute; a larger norm only makes the filter more cautious)."""
    from .kernels.raycast_filtered import FILTER_MIN_NORM

    out = np.zeros((len(X), 3, 4), np.float32)
    with np.errstate(over="ignore", invalid="ignore"):
        for k, w in enumerate((X[:, 0] - centre, X[:, 1] - X[:, 0], X[:, 2] - X[:, 0])):
            w32 = w.astype(np.float32)
            out[:, k, :3] = w32
            n = np.abs(w32.astype(np.float64)).sum(1) * (1.0 + 2.0 ** -20)
            n32 = np.nextafter(n.astype(np.float32), np.float32(np.inf))
            out[:, k, 3] = np.maximum(n32, np.float32(FILTER_MIN_NORM))
    return out
