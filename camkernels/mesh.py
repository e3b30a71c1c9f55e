"""Triangle meshes through the Warp kernels: depth, face and barycentric buffers by rasterization
or ray casting. Same arguments, results and semantics as ``camkernels.reference.render_mesh``."""

from __future__ import annotations

import threading
import time
from functools import partial
from typing import Any

import numpy as np

from . import _arrays, _checks, _cpu, _render_args
from .cameras.base import Camera, apply_linear
from .cameras.paraperspective import ParaPerspective
from .reference.mesh import mesh_arrays
from .results import MeshBuffers

#: Camera kinds whose images of straight lines are straight: the rasterizer is exact for them.
RASTER_KINDS = ("pinhole", "projective_at_infinity", "affine")
#: Depth pieces the para-perspective caster splits each pixel's preimage curve into.
CURVE_PIECES = 16
#: The CPU rasterizer splits faces over threads once each share has a face per this many pixels.
PIXELS_PER_SPLIT_FACE = 8
#: Threads of the GPU launch that strides over the tiles beyond each face's first.
EXTRA_GRID = 1 << 18
_BOX_PAD = 1e-6  # relative enlargement of the float32 BVH boxes around the float64 faces
_BOX_PAD64 = 1e-12  # the same relative to the world coordinates of the boxes' centre
#: Camera-frame BVHs a ``DeviceMesh`` keeps for para-perspective cameras (one per linear stage).
FRAME_BVH_KEEP = 4
#: Faces a leaf of the BVH holds at most (``wp.Bvh``'s ``leaf_size``).
BVH_LEAF_SIZE = 1
#: Per device kind: whether triangle meshes are ray cast by the float32-filtered caster first
#: (``kernels/mesh.py`` ``_FILTER_TRAVERSE``: a float32 traversal whose triangle test has rigorous
#: error bounds, then a launch of float64 tests of its possible hits only, which traverses the
#: rare pixels with more again) or by the exact caster alone (every candidate tested in float64). Both give the same
#: buffers bit for bit (tests run both); the filter is the faster on an H100 and no slower on
#: the CPU (bench/RESULTS.md). The filter's C++ traversal reads Warp's BVH nodes through Warp's
#: C++ types, so it is on only for the Warp releases it was tested with (``FILTER_WARP``); with
#: any other release the exact caster (Warp's public ``bvh_query_ray``) does all the work.
RAY_FILTER = {"cpu": True, "cuda": True}
#: Warp releases (major.minor) whose BVH layout the filtered caster was tested against.
FILTER_WARP = ("1.19",)


def _warp_release() -> str:
    try:
        from importlib.metadata import version
        return ".".join(version("warp-lang").split(".")[:2])
    except Exception:  # not installed as a distribution (a source tree): trust it
        return FILTER_WARP[0]


if _warp_release() not in FILTER_WARP:
    RAY_FILTER = {"cpu": False, "cuda": False}


def _kernels():
    from .kernels import mesh as km

    return km


class DeviceMesh:
    """A mesh uploaded to a Warp device, with its BVH built on first use and kept, so that many
    renders (cameras, calls) share one build. Pass it as ``vertices`` with ``faces=None``.

    Attributes:
        vertices: (V, 3) float64 numpy copy ((V, 2) for 2D segment meshes).
        faces: (F, 3) int64 numpy copy ((F, 2) segments).
        device: the Warp device name.
        centre: (3,) float64 centre of the mesh's box (world units); the ray casters' float32
            BVH boxes and rays are relative to it.
        bvh_build_ms: time of the BVH build in milliseconds (None until built).
    """

    def __init__(self, vertices: Any, faces: Any, *, dim: int = 3, device: str | None = None,
                 bvh: str = "sah") -> None:
        wp = _arrays.warp()
        if isinstance(dim, bool) or dim not in (2, 3):
            raise ValueError(f"dim must be 2 (segment meshes) or 3 (triangle meshes), got {dim!r}")
        self.device = _arrays.resolve_device(device, None)
        self.world_dim = dim
        V = np.array(_checks.points_array(vertices, "vertices", dim), dtype=np.float64)
        F = np.array(_checks.faces_array(faces, len(V), arity=dim), dtype=np.int64)
        V.setflags(write=False)
        F.setflags(write=False)
        if len(F) > 2**31 - 1 or len(V) > 2**31 - 1:
            raise ValueError(f"vertices and faces: at most 2**31 - 1 each, got {len(V)} and {len(F)}")
        if bvh not in ("sah", "lbvh", "median"):
            raise ValueError(f"bvh must be 'sah', 'lbvh' or 'median', got {bvh!r}")
        self.vertices, self.faces = V, F
        self._bvh_kind = bvh
        self.V = wp.array(V, dtype=wp.float64, device=self.device)
        self.F = wp.array(F.astype(np.int32), dtype=wp.int32, device=self.device)
        ok = np.all(np.isfinite(V[F]), axis=(1, 2)) if len(F) else np.zeros(0, bool)
        self.valid_faces = np.nonzero(ok)[0]
        used = V[F[self.valid_faces]].reshape(-1, dim) if len(self.valid_faces) else np.zeros((0, dim))
        self.bounds = (used.min(0), used.max(0)) if len(used) else None
        #: Largest |coordinate| or side of the scene's box (world units).
        self.extent = float(max(np.abs(used).max(initial=0.0),
                                np.ptp(used, axis=0).max(initial=0.0) if len(used) else 0.0))
        #: Centre of the scene's box (float64 3-vector, z = 0 for 2D meshes): the world BVH's
        #: float32 boxes and the float32 rays traversing it are relative to it, so their rounding
        #: is relative to the scene's size, not to its distance from the world origin.
        self.centre = np.zeros(3)
        if self.bounds is not None:
            self.centre[:dim] = 0.5 * self.bounds[0] + 0.5 * self.bounds[1]
        self._bvh = None
        self._rows = None
        self._rows32 = None
        self._frames: dict = {}  # camera-frame BVHs by linear stage, oldest first (para-perspective)
        self._lock = threading.Lock()  # threads sharing the mesh build each of these once
        self.bvh_build_ms: float | None = None

    def boxes(self, V: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """float32 boxes (lowers, uppers) of the valid faces, enlarged to contain the float64
        faces with a margin for the float32 traversal: of the mesh's own vertices relative to
        ``centre``, of given vertex coordinates ``V`` (a camera frame) as they are."""
        c = self.centre if V is None else np.zeros(3)
        V = self.vertices if V is None else V
        P = V[self.faces[self.valid_faces]]
        lo, hi = P.min(1), P.max(1)
        if self.world_dim == 2:
            lo = np.column_stack([lo, np.full(len(lo), -1.0)])
            hi = np.column_stack([hi, np.full(len(hi), 1.0)])
        with np.errstate(over="ignore", invalid="ignore"):
            size = hi - lo
            lo, hi = lo - c, hi - c
            scale = np.maximum(np.abs(lo).max(1, initial=0), np.abs(hi).max(1, initial=0))[:, None]
            extent = max(np.abs(lo).max(initial=0.0), np.abs(hi).max(initial=0.0),
                         (hi.max(0) - lo.min(0)).max() if len(lo) else 0.0)
            # float32 rays are off by ~6e-8 of the scene size (start point, direction over the
            # crossing), faces by ~6e-8 of their coordinates: a 1e-6 relative pad covers both;
            # the float64 tests and the shift by c round by ~1e-16 of the world coordinates
            pad = _BOX_PAD * (1.0 + scale + extent) + size * _BOX_PAD + _BOX_PAD64 * np.abs(c).max()
            # a face beyond the float32 range (or, shifted, beyond float64's): an infinite bound
            lo32 = np.nextafter((lo - pad).astype(np.float32), np.float32(-np.inf))
            hi32 = np.nextafter((hi + pad).astype(np.float32), np.float32(np.inf))
        lo32[np.isnan(lo32)] = -np.inf
        hi32[np.isnan(hi32)] = np.inf
        return lo32, hi32

    def build(self, V: np.ndarray | None = None):
        """(bvh, items) for the given vertex coordinates (default: the mesh's own)."""
        wp = _arrays.warp()
        lo, hi = self.boxes(V)
        t = time.perf_counter()
        bvh = wp.Bvh(wp.array(lo, dtype=wp.vec3f, device=self.device),
                     wp.array(hi, dtype=wp.vec3f, device=self.device), constructor=self._bvh_kind, leaf_size=BVH_LEAF_SIZE)
        wp.synchronize_device(self.device)
        ms = 1e3 * (time.perf_counter() - t)
        items = wp.array(self.valid_faces.astype(np.int32), dtype=wp.int32, device=self.device)
        return bvh, items, ms

    def bvh(self):
        """The world-space BVH over the valid faces and the map from its items to face indices."""
        with self._lock:
            if self._bvh is None:
                bvh, items, ms = self.build()
                self._bvh = (bvh, items)
                self.bvh_build_ms = ms
            return self._bvh

    def frame_bvh(self, A: np.ndarray):
        """(vertices A (X, 1) as a float64 Warp array, their largest |coordinate|, BVH, items) for
        the linear map A (a camera's ``linear_stage``); BVH and items are None when no face is
        valid. The last ``FRAME_BVH_KEEP`` are kept (least recently used out), so renders
        through a few cameras, a batch of them included, build each once."""
        wp = _arrays.warp()
        key = A.tobytes()
        with self._lock:
            data = self._frames.pop(key, None)
            if data is None:
                Vc = apply_linear(A, self.vertices)
                bvh, items, _ = self.build(Vc) if len(self.valid_faces) else (None, None, None)
                data = (wp.array(Vc, dtype=wp.float64, device=self.device),
                        float(np.abs(Vc).max(initial=0.0)), bvh, items)
            self._frames[key] = data
            while len(self._frames) > FRAME_BVH_KEEP:
                self._frames.pop(next(iter(self._frames)))
            return data

    def rows(self):
        """(items, 9) float64 Warp array: BVH item r's triangle (X0, X1, X2) in one row, so the
        ray casters read a candidate in one load (2D segments: (items, 4), (X0, X1); one row of
        zeros for a mesh without valid faces)."""
        with self._lock:
            if self._rows is None:
                wp = _arrays.warp()
                width = self.faces.shape[1] * self.world_dim
                P = self.vertices[self.faces[self.valid_faces]].reshape(len(self.valid_faces), width)
                self._rows = wp.array(P if len(P) else np.zeros((1, width)), dtype=wp.float64,
                                      device=self.device)
            return self._rows


    def rows32(self):
        """(3 items,) vec4f Warp array for the float32-filtered ray caster: BVH item r's triangle
        as rows 3r, 3r + 1, 3r + 2 (``_filter_rows``; one zero triangle when no face is valid).
        Triangle meshes only."""
        with self._lock:
            if self._rows32 is None:
                wp = _arrays.warp()
                X = self.vertices[self.faces[self.valid_faces]]
                out = _filter_rows(X, self.centre) if len(X) else np.zeros((1, 3, 4), np.float32)
                self._rows32 = wp.array(out.reshape(-1, 4), dtype=wp.vec4f, device=self.device)
            return self._rows32


def _filter_rows(X: np.ndarray, centre: np.ndarray) -> np.ndarray:
    """(m, 3, 4) float32 rows of the float32 ray filter (``kernels/mesh.py`` ``_LEAF_STEP``) for
    (m, 3, 3) float64 triangles X: X0 - centre, X1 - X0, X2 - X0 (the float64 differences rounded
    to float32; beyond float32's range: inf, the filter's unsure case), each with its L1 norm in w,
    rounded up and at least ``FILTER_MIN_NORM`` (so that the filter's allowance also covers
    underflow, whose errors are absolute; a larger norm only makes the filter more cautious)."""
    km = _kernels()
    out = np.zeros((len(X), 3, 4), np.float32)
    with np.errstate(over="ignore", invalid="ignore"):
        for k, w in enumerate((X[:, 0] - centre, X[:, 1] - X[:, 0], X[:, 2] - X[:, 0])):
            w32 = w.astype(np.float32)
            out[:, k, :3] = w32
            n = np.abs(w32.astype(np.float64)).sum(1) * (1.0 + 2.0 ** -20)
            n32 = np.nextafter(n.astype(np.float32), np.float32(np.inf))
            out[:, k, 3] = np.maximum(n32, np.float32(km.FILTER_MIN_NORM))
    return out


def prepare_mesh(vertices: Any, faces: Any = None, *, device: str | None = None,
                 bvh: str = "sah", dim: int | None = None) -> DeviceMesh:
    """Upload a mesh once for many renders (the BVH is built on first ray cast and reused).

    Args:
        vertices: (V, 3) float vertices, or a ``trimesh.Trimesh`` (then ``faces=None``);
            (V, 2) for line-camera segment meshes.
        faces: (F, 3) integer faces ((F, 2) segments).
        device: Warp device (default "cpu").
        bvh: BVH constructor for the ray casters: "sah" (best queries), "lbvh" (fast build on
            GPU), "median".
        dim: 3 for triangle meshes, 2 for segment meshes (default: from the vertices' shape).
    """
    if hasattr(vertices, "vertices") and hasattr(vertices, "faces"):
        if faces is not None:
            raise TypeError(f"faces must be None when vertices is a mesh ({type(vertices).__name__}), "
                            "which brings its own faces")
        vertices, faces = np.asarray(vertices.vertices), np.asarray(vertices.faces)
    if faces is None:
        raise TypeError("faces must be given (an (F, 3) integer array) unless vertices is a mesh")
    if dim is None:
        try:
            shape = np.shape(vertices) if isinstance(vertices, (np.ndarray, list, tuple)) else ()
        except ValueError:  # ragged: DeviceMesh names the problem
            shape = ()
        dim = 2 if len(shape) == 2 and shape[1] == 2 else 3
    return DeviceMesh(vertices, faces, dim=dim, device=device, bvh=bvh)


def _depth_span(cam: Camera, bounds, near: float, far: float) -> tuple[float, float]:
    """Depths at which a hit can lie: the clip range and the model's domain, cut to the depth
    range of the mesh's bounding box (depth is affine in X for every ray-cast model)."""
    lo_b, hi_b = bounds
    dim = len(lo_b)
    corners = np.array(np.meshgrid(*[[lo_b[k], hi_b[k]] for k in range(dim)], indexing="ij")).reshape(dim, -1).T
    A = cam.linear_stage()
    if isinstance(cam, ParaPerspective) or cam.kind in ("pinhole", "affine"):
        dep = apply_linear(A, corners)[:, 2]
    elif cam.kind == "projective_at_infinity":
        dep = apply_linear(A, corners)[:, 3]
    elif cam.kind == "pushbroom":
        dep = apply_linear(A, corners)[:, 2]
    else:  # line
        dep = apply_linear(A, corners)[:, 1]
    dlo, dhi = cam.depth_domain
    pad = 1e-6 * (1.0 + abs(dep).max())
    s0 = max(near, dep.min() - pad, dlo)
    s1 = min(far, dep.max() + pad, dhi)
    return s0, s1


def render_mesh(vertices: Any, faces: Any, camera: Any, width: int, height: int | None, *,
                method: str = "auto", near: float | None = None, far: float | None = None,
                cull_backfaces: bool = False, device: str | None = None,
                as_numpy: bool = True) -> MeshBuffers:
    """Depth, face and barycentric buffers of a triangle mesh on a Warp device.

    Args:
        vertices: (V, 3) float world vertices, a ``trimesh.Trimesh`` (``faces=None``), or a
            ``DeviceMesh`` from :func:`prepare_mesh` (``faces=None``; its BVH is reused).
            The line camera takes (V, 2) vertices and (F, 2) segments.
        faces: (F, 3) integer faces.
        camera: a camera model, or a sequence of cameras of one model (a batch).
        width, height: image size in pixels (line camera: ``height`` None or 1).
        method: "raster" (pinhole, projective and affine cameras: exact there), "raycast"
            (every model: rays from ``rays``, the para-perspective camera's curves), or "auto"
            (the rasterizer where it is exact, else the caster).
        near, far: inclusive depth clip range.
        cull_backfaces: skip faces whose outward normal ``(v1 - v0) x (v2 - v0)`` points away
            from the camera (front faces run counter-clockwise in the image as displayed, x
            right and y down: ``(u1 - u0)(v2 - v0) - (u2 - u0)(v1 - v0) < 0``).
        device: Warp device; default the ``DeviceMesh``'s, else "cpu".
        as_numpy: numpy results (default) or Warp arrays on ``device``.

    Returns:
        ``MeshBuffers``: depth float32 ([M,] H, W) ``+inf`` empty, face int64 ``-1`` empty, bary
        float32 ([M,] H, W, 3) weights of ``faces[face]``'s vertices, zeros where empty.
    """
    args = _render_args.render_args(camera, width, height, near=near, far=far)
    if len(args.cameras) * args.width * args.height > 2**31 - 1:
        raise ValueError("cameras x height x width must be < 2**31 pixels: render the batch in parts")
    cull_backfaces = _checks.flag(cull_backfaces, "cull_backfaces")
    as_numpy = _checks.flag(as_numpy, "as_numpy")
    if method not in ("auto", "raster", "raycast"):
        raise ValueError(f"method must be 'auto', 'raster' or 'raycast', got {method!r}")
    cams = args.cameras
    kind = cams[0].kind
    if method == "auto":
        method = "raster" if kind in RASTER_KINDS else "raycast"
    if method == "raster" and kind not in RASTER_KINDS:
        raise ValueError(f"method='raster' is exact only for cameras that image lines as lines "
                         f"(pinhole, projective, affine); {type(cams[0]).__name__} needs 'raycast'")
    if isinstance(vertices, DeviceMesh):
        if faces is not None:
            raise TypeError("faces must be None when vertices is a DeviceMesh")
        mesh = vertices
        if device is not None and _arrays.resolve_device(device, None) != mesh.device:
            raise ValueError(f"device {device!r} differs from the DeviceMesh's {mesh.device!r}")
    else:
        V, F = mesh_arrays(vertices, faces, cams[0])
        mesh = DeviceMesh(V, F, dim=cams[0].world_dim, device=device)
    if mesh.world_dim != cams[0].world_dim:
        raise ValueError(f"a {type(cams[0]).__name__} needs a {cams[0].world_dim}D mesh, got {mesh.world_dim}D")
    if len(cams) * len(mesh.faces) > 2**31 - 1:
        raise ValueError("cameras x faces must be < 2**31: render the batch in parts")
    shape = args.shape(with_k=False)
    if not as_numpy:  # Warp results whose strides Warp cannot hold: refused before any work
        _arrays.check_output(shape, 8, "render_mesh")
        _arrays.check_output(shape + (mesh.world_dim,), 4, "render_mesh")
    wp = _arrays.warp()
    dev = mesh.device
    m, H, W = len(cams), args.height, args.width
    n = m * H * W
    depth = wp.empty(n, dtype=wp.float32, device=dev)
    face = wp.empty(n, dtype=wp.int64, device=dev)
    bary = wp.empty((n, mesh.world_dim), dtype=wp.float32, device=dev)
    empty_mesh = len(mesh.valid_faces) == 0
    if method == "raster":
        _raster(mesh, cams, args, bool(cull_backfaces), depth, face, bary)
    elif isinstance(cams[0], ParaPerspective):
        for i, cam in enumerate(cams):
            sl = slice(i * H * W, (i + 1) * H * W)
            _curvecast(mesh, cam, args, bool(cull_backfaces), empty_mesh, depth[sl], face[sl], bary[sl])
    else:
        _raycast(mesh, cams, args, bool(cull_backfaces), empty_mesh, depth, face, bary)
    return MeshBuffers(depth=_arrays.finish(depth, shape, as_numpy),
                       face=_arrays.finish(face, shape, as_numpy),
                       bary=_arrays.finish(bary, shape + (mesh.world_dim,), as_numpy))


def raster_params(camera: Camera):
    """The rasterizer's parameters of one camera (a ``kernels.mesh.RasterCam``), made once."""
    return camera._memo("raster_params", lambda: _raster_params(camera))


def _raster_params(camera: Camera):
    wp = _arrays.warp()
    km = _kernels()
    H, central, anchor = camera.raster_stage()
    p = km.RasterCam()
    p.H = wp.mat44d(H)
    p.anchor = wp.vec3d(anchor)
    p.central = 1 if central else 0
    p.lo, p.hi = camera.depth_domain
    return p


def raster_cameras(cams, device: str):
    """The rasterizer's per-camera parameters as a Warp array (kept on a single camera)."""
    wp = _arrays.warp()

    def make():
        return wp.array([raster_params(c) for c in cams], dtype=_kernels().RasterCam, device=device)

    return cams[0]._memo(("raster_array", device), make) if len(cams) == 1 else make()


def _raster(mesh: DeviceMesh, cams, args, cull: bool, depth, face, bary) -> None:
    wp = _arrays.warp()
    km = _kernels()
    dev = mesh.device
    m, H, W = len(cams), args.height, args.width
    nf = len(mesh.faces)
    rc = raster_cameras(cams, dev)
    npix = m * H * W
    keys = wp.full(npix, int(np.iinfo(np.int64).max), dtype=wp.int64, device=dev)
    if nf:
        bbox = wp.empty(m * nf, dtype=wp.vec4i, device=dev)
        tiles = wp.empty(m * nf, dtype=wp.int64, device=dev)
        _cpu.run([partial(wp.launch, km.raster_setup, dim=b - a,
                          inputs=[mesh.V, mesh.F, rc, W, H, args.near, args.far, int(cull), a,
                                  bbox, tiles], device=dev)
                  for a, b in _cpu.ranges(m * nf, dev)], [km], dev)
        extra = wp.empty_like(tiles)
        wp.launch(km.extra_tiles, dim=m * nf, inputs=[tiles, extra], device=dev)
        offsets = wp.empty_like(tiles)
        wp.utils.array_scan(extra, offsets, inclusive=False)
        common = [mesh.V, mesh.F, rc, W, H, args.near, args.far]
        # tile 0 of every face, then a grid of g threads strides over the other tiles, whose
        # number stays on the device (nothing waits for the host). On the CPU each thread takes a
        # share of the faces and every n-th extra tile into its own key buffer (worth it once a
        # share has a face per PIXELS_PER_SPLIT_FACE pixels), merged by min.
        n = len(_cpu.ranges(m * nf, dev, min_work=max(_cpu.MIN_WORK, npix // PIXELS_PER_SPLIT_FACE),
                            most=_cpu.most_key_buffers(npix)))
        g = EXTRA_GRID if not dev.startswith("cpu") else 1
        bufs = [keys] + [wp.full(npix, int(np.iinfo(np.int64).max), dtype=wp.int64, device=dev)
                         for _ in range(n - 1)]

        def share(j, faces_range, buf):
            a, b = faces_range
            wp.launch(km.raster_first, dim=b - a, inputs=common + [tiles, bbox, a, buf], device=dev)
            wp.launch(km.raster_extra, dim=g, inputs=common + [offsets, extra, bbox, wp.int64(j * g),
                                                              wp.int64(n * g), buf], device=dev)

        _cpu.run([partial(share, j, fr, buf) for j, (fr, buf) in
                  enumerate(zip(_cpu.split(m * nf, n), bufs))], [km], dev)
        _cpu.merge_keys(bufs, 1, None, dev)
    _cpu.run([partial(wp.launch, km.raster_resolve, dim=b - a,
                      inputs=[mesh.V, mesh.F, rc, W, H, a, keys, depth, face, bary], device=dev)
              for a, b in _cpu.ranges(npix, dev)], [km], dev)


def _ray_params(cams, device: str):
    """(kernel family, Warp array of the cameras' ray parameters); kept on a single camera."""
    if len(cams) == 1:
        return cams[0]._memo(("ray_params", device), lambda: _make_ray_params(cams, device))
    return _make_ray_params(cams, device)


def _make_ray_params(cams, device: str):
    wp = _arrays.warp()
    km = _kernels()
    if cams[0].kind == "projective_at_infinity":
        out = []
        for c in cams:
            p = km.InfRays()
            p.Qinv = wp.mat44d(c.ray_inverse())
            out.append(p)
        return "projective_at_infinity", wp.array(out, dtype=km.InfRays, device=device)
    out = []
    for c in cams:
        Ao, Ad = c.ray_stage()
        p = km.RayStage()
        if c.image_dim == 1:  # (u, 1) columns -> (u, v, 1) with a zero v column, z row zero
            Ao = np.vstack([np.column_stack([Ao[:, 0], np.zeros(2), Ao[:, 1]]), np.zeros(3)])
            Ad = np.vstack([np.column_stack([Ad[:, 0], np.zeros(2), Ad[:, 1]]), np.zeros(3)])
        p.Ao = wp.mat33d(Ao)
        p.Ad = wp.mat33d(Ad)
        out.append(p)
    return "stage", wp.array(out, dtype=km.RayStage, device=device)


def _raycast(mesh: DeviceMesh, cams, args, cull, empty_mesh, depth, face, bary) -> None:
    wp = _arrays.warp()
    km = _kernels()
    dev = mesh.device
    m, H, W = len(cams), args.height, args.width
    if empty_mesh:
        bvh_id, items = 0, wp.zeros(1, dtype=wp.int32, device=dev)
    else:
        bvh, items = mesh.bvh()
        bvh_id = bvh.id
    rows = mesh.rows()
    which, params = _ray_params(cams, dev)
    lo, hi = cams[0].depth_domain
    box = _ray_box(mesh)
    span_arr = _ray_spans(mesh, cams, args, empty_mesh)
    tiles, total = _ray_tiles(m, W, H)
    block = {"block_dim": km.RAYCAST_BLOCK_DIM} if dev.startswith("cuda") else {}
    common = [params, span_arr, box[0], box[1], box[2], W, H, args.near, args.far, lo, hi, int(cull), tiles]
    exact = km.RAYCAST[which]
    ranges = _cpu.ranges(total, dev, min_work=_cpu.MIN_WORK // 8)
    if empty_mesh or mesh.world_dim != 3 or not RAY_FILTER["cuda" if dev.startswith("cuda") else "cpu"]:
        _cpu.run([partial(wp.launch, exact, dim=b - a, inputs=[rows, items, wp.uint64(bvh_id), *common, a,
                                                                 depth, face, bary],
                          device=dev, **block) for a, b in ranges], [exact.module], dev)
        return
    # the float32 traversal leaves each pixel's possible hits in its buffers; their float64 tests
    # then write the buffers (each range's pixels are its own in both launches)
    rows32 = mesh.rows32()
    filtered, resolve = km.RAYCAST_FILTERED[which], km.RAYCAST_RESOLVE[which]
    geo = [params, span_arr, box[0], box[1], box[2], W, H]
    _cpu.run([partial(wp.launch, filtered, dim=b - a, inputs=[wp.uint64(bvh_id), rows32, *geo, int(cull), tiles,
                                                               a, depth, face, bary],
                      device=dev, **block) for a, b in ranges], [filtered.module], dev)
    _cpu.run([partial(wp.launch, resolve, dim=b - a, inputs=[rows, items, wp.uint64(bvh_id), *common, a,
                                                              depth, face, bary],
                      device=dev, **block) for a, b in ranges], [resolve.module], dev)


def _ray_spans(mesh: DeviceMesh, cams, args, empty_mesh: bool):
    """(M, 2) float64 Warp array: each camera's depth span of the mesh (``_depth_span``); a
    single camera keeps its last one, reused while mesh box, near and far stay the same."""
    wp = _arrays.warp()
    key = None if empty_mesh else (mesh.bounds[0].tobytes(), mesh.bounds[1].tobytes(), args.near,
                                   args.far)

    def make():
        spans = ([[1.0, 0.0]] * len(cams) if empty_mesh else
                 [_depth_span(c, mesh.bounds, args.near, args.far) for c in cams])
        return wp.array(np.array(spans), dtype=wp.float64, device=mesh.device)

    if len(cams) > 1:
        return make()
    slot = cams[0]._memo(("ray_span", mesh.device), lambda: [None])
    entry = slot[0]  # (key, array), replaced whole: safe when threads share the camera
    if entry is None or entry[0] != key:
        entry = (key, make())
        slot[0] = entry
    return entry[1]


def _ray_tiles(m: int, W: int, H: int):
    """The ray casters' thread tiles (``RAYCAST_TILE`` cut to the image, so a line camera's warp
    casts 32 pixels of its one row) and the launch size. Row-major when the padding of the last
    tiles would take the launch past 2^31 - 1 threads (row-major has none)."""
    wp = _arrays.warp()
    km = _kernels()
    tw, th = km.RAYCAST_TILE or (W, 1)
    tw, th = min(tw, W), min(th, H)
    cols = -(-W // tw)
    per_camera = cols * -(-H // th) * tw * th
    if m * per_camera > 2**31 - 1:
        tw, th, cols, per_camera = W, 1, 1, W * H
    return wp.vec4i(tw, th, cols, per_camera), m * per_camera


def _ray_box(mesh: DeviceMesh):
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


def _curvecast(mesh: DeviceMesh, cam: ParaPerspective, args, cull, empty_mesh, depth, face, bary) -> None:
    """Para-perspective: a camera-frame BVH (``DeviceMesh.frame_bvh``) and the curve caster."""
    wp = _arrays.warp()
    km = _kernels()
    from .kernels.cameras import paraperspective as kpara

    dev = mesh.device
    H, W = args.height, args.width
    Vd, extent, bvh, items = mesh.frame_bvh(cam.linear_stage())
    if empty_mesh:
        span = np.array([[1.0, 0.0]])
        bvh_id, items = 0, wp.zeros(1, dtype=wp.int32, device=dev)
    else:
        span = np.array([_depth_span(cam, mesh.bounds, args.near, args.far)])
        bvh_id = bvh.id
    span_arr = wp.array(span, dtype=wp.float64, device=dev)
    tiles, total = _ray_tiles(1, W, H)
    block = {"block_dim": km.RAYCAST_BLOCK_DIM} if dev.startswith("cuda") else {}
    _cpu.run([partial(wp.launch, km.curvecast, dim=b - a,
                      inputs=[Vd, mesh.F, items, wp.uint64(bvh_id), kpara.params(cam), span_arr,
                              extent, CURVE_PIECES, W, H, args.near, args.far, int(cull), tiles,
                              a, depth, face, bary], device=dev, **block)
              for a, b in _cpu.ranges(total, dev, min_work=_cpu.MIN_WORK // 8)],
             [km.curvecast.module], dev)
    # another camera's render may replace the mesh's frame BVH and free this one as soon as
    # nothing references it: wait for the caster before returning
    wp.synchronize_device(dev)
