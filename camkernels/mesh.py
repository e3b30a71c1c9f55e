"""Triangle meshes through the Warp kernels: depth, face and barycentric buffers by rasterization
or ray casting. Same arguments, results and semantics as ``camkernels.reference.render_mesh``.

``render_mesh`` runs in four steps: ``_validate`` (arguments checked, the mesh uploaded),
``_plan`` (the algorithm), ``_launch`` (the algorithm's host module, ``camkernels.raster``,
``camkernels.raycast`` or ``camkernels.curvecast``, mirroring ``kernels/``) and ``_resolve`` (the
result buffers).
"""

from __future__ import annotations

import threading
import time
from dataclasses import dataclass
from typing import Any

import numpy as np

from . import _arrays, _checks, _render_args, curvecast, raster, raycast
from .cameras.base import Camera, apply_linear
from .raycast import filter_rows
from .reference.mesh import mesh_arrays
from .results import MeshBuffers

_BOX_PAD = 1e-6  # relative enlargement of the float32 BVH boxes around the float64 faces
_BOX_PAD64 = 1e-12  # the same relative to the world coordinates of the boxes' centre
#: Camera-frame BVHs a ``DeviceMesh`` keeps for curve-cast cameras (one per linear stage).
FRAME_BVH_KEEP = 4
#: Faces a leaf of the BVH holds at most (``wp.Bvh``'s ``leaf_size``).
BVH_LEAF_SIZE = 1
#: Each algorithm's launch (``launch(mesh, cams, args, cull, depth, face, bary)``), by name.
ALGORITHMS = {"raster": raster.launch, "raycast": raycast.launch, "curvecast": curvecast.launch}


class DeviceMesh:
    """A mesh uploaded to a Warp device, with its BVH built on first use and kept, so that many
    renders (cameras, calls) share one build. Pass it as ``vertices`` with ``faces=None``.

    Kept per mesh, each built on first use: the world-frame BVH of the ray casters (float32 boxes
    of the faces, enlarged by 1e-6 of the mesh's size and relative to ``centre``, so that a mesh
    far from the world origin casts as fast as one at it), the float64 triangle rows in BVH-item
    order (``rows``: one load per candidate, 72 bytes a triangle, 32 a segment), the float32 rows
    of the filtered caster (``rows32``: 48 bytes a triangle), and, for curve-cast
    (para-perspective) cameras, the camera-frame BVHs of the last ``FRAME_BVH_KEEP`` linear stages
    (``frame_bvh``).

    Attributes:
        vertices: (V, 3) float64 numpy copy ((V, 2) for 2D segment meshes).
        faces: (F, 3) int64 numpy copy ((F, 2) segments).
        device: the Warp device name.
        centre: (3,) float64 centre of the mesh's box (world units); the ray casters' float32
            BVH boxes and rays are relative to it.
        bvh_kind: the BVH constructor ("sah", "lbvh" or "median").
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
        self.bvh_kind = bvh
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
                     wp.array(hi, dtype=wp.vec3f, device=self.device), constructor=self.bvh_kind, leaf_size=BVH_LEAF_SIZE)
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
        as rows 3r, 3r + 1, 3r + 2 (``camkernels.raycast.filter_rows``; one zero triangle when no face is valid).
        Triangle meshes only."""
        with self._lock:
            if self._rows32 is None:
                wp = _arrays.warp()
                X = self.vertices[self.faces[self.valid_faces]]
                out = filter_rows(X, self.centre) if len(X) else np.zeros((1, 3, 4), np.float32)
                self._rows32 = wp.array(out.reshape(-1, 4), dtype=wp.vec4f, device=self.device)
            return self._rows32


def prepare_mesh(vertices: Any, faces: Any = None, *, device: str | None = None,
                 bvh: str = "sah", dim: int | None = None) -> DeviceMesh:
    """Upload a mesh once for many renders: pass the ``DeviceMesh`` as ``vertices`` with
    ``faces=None``. Its ray-casting BVH is built on the first ray cast and reused by every later
    render and camera (``DeviceMesh.bvh_build_ms`` reports the build); the rasterizer needs none.

    Args:
        vertices: (V, 3) float vertices, or a ``trimesh.Trimesh`` (then ``faces=None``);
            (V, 2) for line-camera segment meshes.
        faces: (F, 3) integer faces ((F, 2) segments).
        device: Warp device (default "cpu").
        bvh: BVH constructor for the ray casters: "sah" (slowest build, fastest traversal: for
            meshes cast many times), "lbvh" (fast build on a GPU: for meshes cast once or a few
            times), "median". The buffers are the same with every constructor (up to the
            traversal order at edge-on pixels, which the reference marks ambiguous).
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


@dataclass(frozen=True)
class _Render:
    """A validated ``render_mesh`` call."""

    mesh: DeviceMesh
    args: _render_args.RenderArgs
    method: str  # "raster" or "raycast"
    cull: bool
    as_numpy: bool


def render_mesh(vertices: Any, faces: Any, camera: Any, width: int, height: int | None, *,
                method: str = "auto", near: float | None = None, far: float | None = None,
                cull_backfaces: bool = False, device: str | None = None,
                as_numpy: bool = True) -> MeshBuffers:
    """Depth, face and barycentric buffers of a triangle mesh on a Warp device.

    Ownership as for points: the face with the smallest (depth32, face) at a pixel centre wins
    (nearest float32 depth, ties to the lower face index), on every device. ``method="raster"``
    and ``"raycast"`` give the same faces; ray cast buffers equal ``reference.render_mesh`` bit
    for bit, rasterized depths are within one float32 ulp and barycentrics within 1e-5 of it (the
    rasterizer computes the same ray/plane intersection by another formula), everywhere outside
    ``reference.ambiguous_mesh``. How each works: ``help(camkernels.raster)``,
    ``help(camkernels.raycast)``, ``help(camkernels.curvecast)``.

    Args:
        vertices: (V, 3) float world vertices, a ``trimesh.Trimesh`` (``faces=None``), or a
            ``DeviceMesh`` from :func:`prepare_mesh` (``faces=None``), which keeps the upload and
            its BVHs for every later call and camera; plain arrays are uploaded (and, for a ray
            cast, get a BVH built) on every call. The line camera takes (V, 2) vertices and
            (F, 2) segments.
        faces: (F, 3) integer faces.
        camera: a camera model, or a sequence of M cameras of one model: one launch for the
            rasterizer and the ray casters (the curve caster casts them one after the other);
            outputs gain a leading M.
        width, height: image size in pixels (line camera: ``height`` None or 1).
        method: "raster" (exact for the models whose ``Model.raster`` is set: pinhole,
            projective finite and at infinity, every affine model), "raycast" (every model:
            straight rays from ``Camera.rays``, the para-perspective camera's pixel curves), or
            "auto" (the rasterizer where it is exact, else the caster).
        near, far: inclusive depth clip range.
        cull_backfaces: skip faces whose outward normal ``(v1 - v0) x (v2 - v0)`` points away
            from the camera (front faces run counter-clockwise in the image as displayed, x
            right and y down: ``(u1 - u0)(v2 - v0) - (u2 - u0)(v1 - v0) < 0``).
        device: Warp device; default the ``DeviceMesh``'s, else "cpu".
        as_numpy: read-only numpy results (default) or Warp arrays on ``device``. Warp keeps
            byte strides as int32, so a Warp result whose stride would reach 2**31 bytes raises
            ValueError before any work; numpy results have no such limit.

    Returns:
        ``MeshBuffers``: depth float32 ([M,] H, W) ``+inf`` empty, face int64 ``-1`` empty, bary
        float32 ([M,] H, W, 3) weights of ``faces[face]``'s vertices, zeros where empty.

    Raises:
        ValueError: bad arguments (named); ``method="raster"`` for a model whose images of lines
            are curves; cameras x height x width or cameras x faces of 2**31 or more (render the
            batch in parts); Warp results beyond int32 strides (above).
        TypeError: ``faces`` given with a ``DeviceMesh`` or a trimesh, or missing otherwise.

    On ``device="cpu"`` the launches are split over all cores (``CAMKERNELS_CPU_THREADS``): the
    rasterizer's faces once each share has a face per ``raster.PIXELS_PER_SPLIT_FACE`` pixels
    (one key buffer per share, merged by elementwise min), the casters' pixels in ranges
    (disjoint pixels, nothing to merge); the buffers do not depend on the number of threads.
    """
    job = _validate(vertices, faces, camera, width, height, method, near, far, cull_backfaces, device,
                    as_numpy)
    return _resolve(job, _launch(job, _plan(job)))


def _validate(vertices, faces, camera, width, height, method, near, far, cull_backfaces, device,
              as_numpy) -> _Render:
    """render_mesh's arguments checked (the first problem raised), "auto" made a method and the
    mesh uploaded (a ``DeviceMesh`` is used as it is)."""
    args = _render_args.render_args(camera, width, height, near=near, far=far)
    if len(args.cameras) * args.width * args.height > 2**31 - 1:
        raise ValueError("cameras x height x width must be < 2**31 pixels: render the batch in parts")
    cull_backfaces = _checks.flag(cull_backfaces, "cull_backfaces")
    as_numpy = _checks.flag(as_numpy, "as_numpy")
    method = _method(method, args.cameras[0])
    mesh = _device_mesh(vertices, faces, args.cameras[0], device)
    if len(args.cameras) * len(mesh.faces) > 2**31 - 1:
        raise ValueError("cameras x faces must be < 2**31: render the batch in parts")
    job = _Render(mesh, args, method, bool(cull_backfaces), bool(as_numpy))
    if not job.as_numpy:  # Warp results whose strides Warp cannot hold: refused before any work
        _arrays.check_output(_shape(job), 8, "render_mesh")
        _arrays.check_output(_shape(job) + (mesh.world_dim,), 4, "render_mesh")
    return job


def _method(method: Any, cam: Camera) -> str:
    """"raster" or "raycast": the method asked for ("auto": the rasterizer where it is exact)."""
    if method not in ("auto", "raster", "raycast"):
        raise ValueError(f"method must be 'auto', 'raster' or 'raycast', got {method!r}")
    if method == "auto":
        return "raster" if cam.model.raster else "raycast"
    if method == "raster" and not cam.model.raster:
        raise ValueError(f"method='raster' is exact only for cameras that image lines as lines "
                         f"(pinhole, projective, affine); {type(cam).__name__} needs 'raycast'")
    return method


def _device_mesh(vertices: Any, faces: Any, cam: Camera, device: str | None) -> DeviceMesh:
    """The mesh on its device: a ``DeviceMesh`` as it is (``faces`` None, ``device`` its own or
    None), other vertices and faces checked and uploaded; of the camera's world dimension."""
    if isinstance(vertices, DeviceMesh):
        if faces is not None:
            raise TypeError("faces must be None when vertices is a DeviceMesh")
        mesh = vertices
        if device is not None and _arrays.resolve_device(device, None) != mesh.device:
            raise ValueError(f"device {device!r} differs from the DeviceMesh's {mesh.device!r}")
    else:
        V, F = mesh_arrays(vertices, faces, cam)
        mesh = DeviceMesh(V, F, dim=cam.world_dim, device=device)
    if mesh.world_dim != cam.world_dim:
        raise ValueError(f"a {type(cam).__name__} needs a {cam.world_dim}D mesh, got {mesh.world_dim}D")
    return mesh


def _plan(job: _Render) -> str:
    """The algorithm that renders the job (a key of ``ALGORITHMS``): the rasterizer, or the caster
    for the way the model's pixels back-project (rays or curves)."""
    if job.method == "raster":
        return "raster"
    return "curvecast" if job.args.cameras[0].model.pixels == "curves" else "raycast"


def _launch(job: _Render, algorithm: str) -> tuple[Any, Any, Any]:
    """(depth, face, bary): flat Warp buffers on the mesh's device, written by the algorithm."""
    wp = _arrays.warp()
    n = len(job.args.cameras) * job.args.height * job.args.width
    dev = job.mesh.device
    depth = wp.empty(n, dtype=wp.float32, device=dev)
    face = wp.empty(n, dtype=wp.int64, device=dev)
    bary = wp.empty((n, job.mesh.world_dim), dtype=wp.float32, device=dev)
    ALGORITHMS[algorithm](job.mesh, job.args.cameras, job.args, job.cull, depth, face, bary)
    return depth, face, bary


def _resolve(job: _Render, buffers: tuple[Any, Any, Any]) -> MeshBuffers:
    """The flat buffers shaped ([M,] [H,] W) as the call's ``MeshBuffers`` (numpy or Warp)."""
    depth, face, bary = buffers
    shape = _shape(job)
    return MeshBuffers(depth=_arrays.finish(depth, shape, job.as_numpy),
                       face=_arrays.finish(face, shape, job.as_numpy),
                       bary=_arrays.finish(bary, shape + (job.mesh.world_dim,), job.as_numpy))


def _shape(job: _Render) -> tuple[int, ...]:
    """The result buffers' shape ([M,] [H,] W)."""
    return job.args.shape(with_k=False)
