"""Point clouds through the Warp kernels: bulk projection and depth/index (k-)buffers.

``project_points`` and ``render_points`` take the arguments of their numpy twins
(``camera.project``, ``camkernels.reference.render_points``) and return the same result types with
the same contents: bit for bit, except at the pixels ``reference.ambiguous_points`` marks. The
conventions (pixels, depth, ownership, buffer layout) are in README and ``camkernels.conventions``.

Inputs. ``points`` is (N, 3) ((N, 2) for the line camera) float16, float32 or float64: a numpy
array (read in place on the CPU, copied to a GPU a chunk at a time), a Warp array (2D, or
``vec3f`` / ``vec3d``) or any DLPack tensor (torch, JAX, CuPy), shared without a copy when it lives
on ``device`` (else copied a chunk at a time), or a ``DevicePoints``. float16 is converted exactly to a float32 copy; wider floats
(numpy ``longdouble``) raise TypeError, as float64 would round them. Points with a non-finite
coordinate are skipped. ``device`` defaults to the input's device, else "cpu".

Batches. A sequence of M cameras of one model is one launch over (M, N): the points are read
once per chunk, never copied per camera, and every output gains a leading M.

Chunks. One launch takes at most ``MAX_CHUNK`` = 2**31 - 1 points (the key's index word and
Warp's launch size); ``chunk_size`` sets fewer. numpy clouds stream to the device chunk by chunk,
so clouds larger than device memory or beyond 2**32 points work, and DLPack tensors that slice
(torch, JAX, CuPy) are shared a chunk at a time; a Warp array holds at most 2**31 - 1 rows.
``index`` is the global int64 index, and chunks merge by (depth, global index), so chunked and
single-pass results are identical.

Outputs. Read-only numpy arrays by default; ``as_numpy=False`` returns Warp arrays on ``device``,
so GPU pipelines do not round-trip. Warp keeps byte strides as int32, so a Warp result whose
stride would reach 2**31 bytes (a batch of M >= 2 with H * W * k >= 2**28; ``project_points`` of a
list of cameras with N >= 2**27) raises ValueError before any work. numpy results have no such
limit (``project_points`` then projects camera by camera).

Prepared clouds. ``prepare_points`` uploads a cloud (N <= ``MAX_PREPARED`` = 2**30 - 1) once and
stores it sorted along a Morton curve (``DevicePoints``); pass it as ``points`` to any number of
renders and projections through any camera. Each stored point keeps its original index, which
keys, ties and outputs use, so the results are the array's, bit for bit. It pays when many points
share pixels: neighbouring threads then project to neighbouring pixels, so the key buffer's reads
hit the caches, and a thread's run of consecutive points often lands in one pixel. A cloud
already in spatial order (as scans often are) gets most of this as a plain array.
``DevicePoints.prepare_ms`` reports the upload and sort (figures: bench/RESULTS.md).

How it works (``camkernels.kernels.points``, ``keys``). One thread per (camera, point)
evaluates the model's two stages (``kernels/cameras/<model>.py``, mirroring
``camkernels/cameras/<model>.py``) in float64, rounds the depth to float32 and forms an int64 key:
the float32 depth's bits made order-preserving (negative depths of affine cameras included) times
2**32 plus the point's index. An early depth test (read, compare, skip) precedes ``atomic_min``
into each covered pixel; a k-buffer (k <= 64) is an atomic-min cascade (each slot keeps the
smaller key and passes the larger on), so its contents, sorted by (depth, index) and padded with
+inf / -1, do not depend on the order of the atomics. One camera with k = 1 and radius 0 has
kernels of their own (``RENDER1``): each thread takes a run of ``POINTS_PER_THREAD`` consecutive
points, and those of a run that land in one pixel cost one early test and one insert; for a
prepared cloud
(``RENDER1_PREPARED``) a point's original index is read only when its depth can win the pixel's
early test or breaks a tie inside a run. A resolve pass decodes the keys into depth and index.
The kernels compile without floating-point contraction and evaluate the same expressions in the
same order as numpy, so CPU, CUDA and the reference agree bit for bit.

CPU. Warp runs a CPU launch on one thread, so on ``device="cpu"`` every large launch is split
into ranges run concurrently on all cores (``CAMKERNELS_CPU_THREADS=n`` sets how many). A range
gets its own key buffer once it has about a point per pixel slot (the extra buffers at most 1 GiB
together), and the buffers merge by elementwise min, so the results do not depend on the number
of threads. GPU launches are never split.
"""

from __future__ import annotations

import time
from functools import partial
from dataclasses import dataclass
from typing import Any

import numpy as np

from . import _arrays, _checks, _cpu, _render_args
from .results import PointBuffers, Projection

#: Largest number of points one launch takes (the key's index word and Warp's launch size).
MAX_CHUNK = 2**31 - 1
#: Largest cloud ``prepare_points`` takes: its sort runs over twice as many slots, which one
#: Warp array (at most 2**31 - 1 elements) must hold.
MAX_PREPARED = 2**30 - 1
#: Points of the sample whose coordinate percentiles set the Morton grid of ``prepare_points``.
GRID_SAMPLE = 65536
#: Points each thread of a one-camera k = 1 render takes in a row, by device kind and input: a run
#: of them in one pixel (consecutive points of a spatially sorted cloud) costs one early depth test
#: and at most one atomic, instead of all of them at once passing the stale test and queueing
#: atomics on one key. On a GPU an array in random order takes 2 (its runs rarely share a pixel,
#: and longer ones coalesce worse); chosen by measurement, bench/RESULTS.md.
POINTS_PER_THREAD = {"cpu": {"array": 4, "prepared": 4}, "cuda": {"array": 2, "prepared": 4}}


def _device_kind(device: str) -> str:
    """"cuda" or "cpu": the key of the per-device settings above."""
    return "cuda" if device.startswith("cuda") else "cpu"


def _kernels():
    from .kernels import cameras as kc
    from .kernels import points as kp

    return kc, kp


def _resolve(keys, offset: int, depth, index, device: str) -> None:
    """Decode a key buffer into depth and global index (split over the CPU's threads)."""
    wp = _arrays.warp()
    _, kp = _kernels()
    _cpu.run([partial(wp.launch, kp.resolve, dim=b - a,
                      inputs=[keys, wp.int64(offset), a, depth, index], device=device)
              for a, b in _cpu.ranges(keys.shape[0], device)], [kp], device)


_NO_CAMERAS: dict = {}  # an empty parameter array per (kind, device): the single-camera launch
_NO_ORDER: dict = {}  # an empty order array per device: points in their own order


def _no_order(device: str):
    if device not in _NO_ORDER:
        wp = _arrays.warp()
        _NO_ORDER[device] = wp.empty(0, dtype=wp.int32, device=device)
    return _NO_ORDER[device]


class DevicePoints:
    """A point cloud stored once on a Warp device in spatial order, for many renders.

    The points are sorted by the Morton code of a 2^bits grid cell (10 bits an axis in 3D, 15 in
    2D; the grid spans the 0.1 and 99.9 percentiles of each coordinate over a sample of
    ``GRID_SAMPLE`` points, coordinates outside fall in the border cells, non-finite points
    last). Neighbouring threads then project to neighbouring pixels through any camera, so the
    key buffer's early depth tests and atomics hit the caches instead of one random memory sector
    each, and a thread's run of points (``POINTS_PER_THREAD``) often shares one pixel. Each stored
    point keeps its original index, which is what keys, ties and outputs use: ``render_points``
    and ``project_points`` give exactly the results of the original array. Pass it as
    ``points``; build it with :func:`prepare_points`.

    Attributes:
        points: (N, dim) Warp array (the input's float32 / float64) in storage order.
        order: (N,) int32 Warp array: the original index of each stored point.
        world_dim: 3, or 2 for line-camera clouds.
        device: the Warp device name.
        prepare_ms: time of the upload and sort in milliseconds.
    """

    def __init__(self, points: Any, *, dim: int = 3, device: str | None = None) -> None:
        wp = _arrays.warp()
        _, kp = _kernels()
        if dim not in (2, 3):
            raise ValueError(f"dim must be 2 or 3, got {dim!r}")
        if isinstance(points, DevicePoints):
            raise TypeError("points is already a DevicePoints")
        pts = _arrays.points_input(points, dim)
        dev = _arrays.resolve_device(device, points)
        n = _arrays.n_rows(pts)
        if n > MAX_PREPARED:
            raise ValueError(f"points: prepare_points takes at most 2**30 - 1 points, got {n}: "
                             "render larger clouds from arrays with chunk_size")
        t = time.perf_counter()
        arr = _arrays.rows(pts, 0, n, dev)
        codes = wp.empty(2 * n, dtype=wp.int32, device=dev)
        ids = wp.empty(2 * n, dtype=wp.int32, device=dev)
        lo, scale = self._grid(arr, n, 10 if dim == 3 else 15, dev)
        out = wp.empty((n, dim), dtype=arr.dtype, device=dev)
        if n:
            _cpu.run([partial(wp.launch, kp.MORTON[arr.dtype], dim=b - a,
                              inputs=[arr, lo, scale, a, codes, ids], device=dev)
                      for a, b in _cpu.ranges(n, dev)], [kp], dev)
            wp.utils.radix_sort_pairs(codes, ids, n, 0, 31)
            _gather(arr, ids, out, n, dev)
        self._points = out
        self._order = wp.clone(ids[:n]) if n else wp.empty(0, dtype=wp.int32, device=dev)
        self.world_dim = dim
        self.device = dev
        wp.synchronize_device(dev)
        self.prepare_ms = 1e3 * (time.perf_counter() - t)

    @staticmethod
    def _grid(arr, n: int, bits: int, dev: str):
        """(lo, scale) as float64 3-vectors: the Morton grid of cells 1/scale wide from lo."""
        wp = _arrays.warp()
        dim = arr.shape[1]
        m = min(n, GRID_SAMPLE)
        lo, scale = np.zeros(3), np.zeros(3)
        if m:
            pick = wp.array(np.linspace(0, n - 1, m).astype(np.int32), dtype=wp.int32, device=dev)
            sample = wp.empty((m, dim), dtype=arr.dtype, device=dev)
            _gather(arr, pick, sample, m, dev)
            S = sample.numpy().astype(np.float64)
            S = S[np.all(np.isfinite(S), axis=1)]
            if len(S):
                with np.errstate(divide="ignore", over="ignore", invalid="ignore"):
                    a, b = np.percentile(S, [0.1, 99.9], axis=0)
                    span = b - a
                    cells = np.where(span > 0, 2.0**bits / span, 0.0)
                ok = np.isfinite(a) & np.isfinite(cells)  # else that axis is one cell
                lo[:dim] = np.where(ok, a, 0.0)
                scale[:dim] = np.where(ok, cells, 0.0)
        return wp.vec3d(*lo), wp.vec3d(*scale)

    @property
    def points(self):
        """(N, dim) Warp array in storage order (read-only attribute: the kernels index ``order``
        by it)."""
        return self._points

    @property
    def order(self):
        """(N,) int32 Warp array: the original index of each stored point (read-only attribute)."""
        return self._order

    @property
    def n(self) -> int:
        """Number of points."""
        return int(self._points.shape[0])


def _gather(src, ids, out, n: int, dev: str) -> None:
    """out[j] = src[ids[j]] for j < n (split over the CPU's threads)."""
    wp = _arrays.warp()
    _, kp = _kernels()
    _cpu.run([partial(wp.launch, kp.GATHER[src.dtype], dim=b - a, inputs=[src, ids, a, out],
                      device=dev) for a, b in _cpu.ranges(n, dev)], [kp], dev)


def prepare_points(points: Any, *, dim: int = 3, device: str | None = None) -> DevicePoints:
    """Upload and spatially sort a point cloud once for many renders (``DevicePoints``).

    The points are stored along a Morton curve (a 1024^3 grid, 32768^2 for 2D clouds, over the
    0.1-99.9 percentile box of a ``GRID_SAMPLE``-point sample; non-finite points last), each with
    its original index (``DevicePoints.order``), which keys, ties and outputs use. Pass the result
    as ``points`` to ``render_points`` / ``project_points`` (any camera, batch, k, radius or
    chunk size): the buffers are the array's, bit for bit, and faster when many points share
    pixels, since neighbouring threads then write neighbouring pixels. ``DevicePoints.prepare_ms``
    reports the upload and sort (figures: bench/RESULTS.md).

    Args:
        points: (N, 3) float32/float64 world points ((N, 2) with ``dim=2`` for the line
            camera), N <= 2**30 - 1: numpy, Warp array or DLPack tensor (float16 is converted
            exactly to float32).
        dim: 3, or 2 for line-camera clouds.
        device: Warp device; default the input's device, else "cpu".

    Returns:
        ``DevicePoints`` on ``device``, kept there for any number of calls.
    """
    return DevicePoints(points, dim=dim, device=device)


def _camera_array(cams, device: str, kind: str | None = None):
    """The cameras' kernel parameters as a Warp struct array (possibly empty)."""
    wp = _arrays.warp()
    kc, _ = _kernels()
    mod = kc.KINDS[kind or cams[0].kind]
    if not cams:
        key = (mod.__name__, device)
        if key not in _NO_CAMERAS:
            _NO_CAMERAS[key] = wp.empty(0, dtype=mod.Params, device=device)
        return _NO_CAMERAS[key]
    return wp.array([kernel_params(c) for c in cams], dtype=mod.Params, device=device)


def kernel_params(camera):
    """The point kernels' parameters (a ``Params`` struct of its kind) of a camera, made once."""
    kc, _ = _kernels()
    return camera._memo("point_params", lambda: kc.KINDS[camera.kind].params(camera))


def _points_arg(points: Any, dim: int, device: Any, camera):
    """(points input, order array or None, device name) of an array or a ``DevicePoints``."""
    if not isinstance(points, DevicePoints):
        return _arrays.points_input(points, dim), None, _arrays.resolve_device(device, points)
    if points.world_dim != dim:
        raise ValueError(f"points: a {type(camera).__name__} needs {dim}D points, the DevicePoints "
                         f"holds {points.world_dim}D")
    if device is not None and _arrays.resolve_device(device, None) != points.device:
        raise ValueError(f"device {device!r} differs from the DevicePoints' {points.device!r}")
    return points.points, points.order, points.device


def project_points(points: Any, camera: Any, *, near: float | None = None,
                   far: float | None = None, device: str | None = None,
                   as_numpy: bool = True) -> Projection:
    """Project world points through a camera (or a batch of cameras of one model) on a Warp
    device: the same numbers as the numpy twin ``camera.project``, bit for bit.

    Args:
        points: (N, 3) float16/float32/float64 world points ((N, 2) for the line camera),
            N <= 2**31 - 1: a numpy array, a Warp array, or a DLPack tensor such as a torch
            tensor (shared, not copied, when it is on ``device``; float16 ones are converted
            exactly to a float32 copy), or a ``DevicePoints`` (results in the original order).
        camera: a camera model, or a sequence of M cameras of one model (one launch over (M, N)).
        near, far: optional inclusive depth range for ``valid``.
        device: Warp device ("cpu", "cuda:0"); default: the input's device, else "cpu".
        as_numpy: read-only numpy arrays (default) or Warp arrays on ``device``.

    Returns:
        ``Projection``: uv float64 (N, 2) pixels (line camera (N,)), NaN where the model does not
        image the point; depth float64 (N,) in the model's depth; valid bool (N,); a leading M
        for a batch (``uv[m, n]`` is point n through camera m).

    Raises:
        ValueError: with ``as_numpy=False``, for a batch whose (M, N, 2) uv array would have a
            leading stride of 2**31 bytes or more (N >= 2**27; line camera N >= 2**28), which
            Warp cannot index (its strides are int32): pass ``as_numpy=True`` (each camera is
            then projected on its own into the numpy result) or one camera per call.
    """
    cams, batched = _render_args.cameras_arg(camera)
    lo, hi = _checks.near_far(near, far)
    as_numpy = _checks.flag(as_numpy, "as_numpy")
    dim = cams[0].world_dim
    pts, order, dev = _points_arg(points, dim, device, cams[0])
    wp = _arrays.warp()
    n, m = _arrays.n_rows(pts), len(cams)
    if n > 2**31 - 1:
        raise ValueError(f"points: at most 2**31 - 1 points per call to project_points, got {n}")
    line = cams[0].image_dim == 1
    c = 1 if line else 2
    uv_shape = (n,) if line else (n, 2)
    lead = (m,) if batched else ()
    if batched and _per_camera(m, n, c):
        if not as_numpy:
            raise ValueError(
                f"project_points: {m} cameras x {n} points give Warp outputs of shape "
                f"{(m,) + uv_shape} with a leading stride of {n * c * 8} bytes, and Warp cannot index "
                "2**31 bytes or more (its strides are int32): pass as_numpy=True, or one camera per "
                "call (not in a list)")
        return _project_each(pts, order, cams, lo, hi, uv_shape, dev)
    # one launch: a batch's (M, N, c) outputs, or one camera's (N, c) ones handed to the kernel as a
    # batch of one (leading stride 0, so that any N fits)
    outs = [wp.empty(lead + (n, c), dtype=wp.float64, device=dev), wp.empty(lead + (n,), dtype=wp.float64, device=dev),
            wp.empty(lead + (n,), dtype=wp.bool, device=dev)]
    _project(pts, order, cams[0].kind, _camera_array(cams, dev), m, lo, hi,
             *(outs if batched else [_arrays.leading_one(o) for o in outs]), dev)
    return Projection(uv=_arrays.finish(outs[0], lead + uv_shape, as_numpy),
                      depth=_arrays.finish(outs[1], lead + (n,), as_numpy),
                      valid=_arrays.finish(outs[2], lead + (n,), as_numpy))


def _project_each(pts, order, cams, lo: float, hi: float, uv_shape: tuple[int, ...], dev: str) -> Projection:
    """``project_points`` of a batch whose (M, N, c) Warp outputs Warp cannot index: one launch
    per camera into the numpy results (on a GPU through one camera's buffers)."""
    wp = _arrays.warp()
    if isinstance(pts, np.ndarray):  # uploaded once for all the cameras (shared on the CPU)
        pts = _arrays.rows(pts, 0, len(pts), dev)
    m, n = len(cams), uv_shape[0]
    c = 1 if len(uv_shape) == 1 else 2
    host = [np.empty((m, n, c)), np.empty((m, n)), np.empty((m, n), dtype=np.bool_)]
    dtypes = (wp.float64, wp.float64, wp.bool)
    on_cpu = dev.startswith("cpu")
    work = None if on_cpu else [wp.empty(h.shape[1:], dtype=t, device=dev)
                                for h, t in zip(host, dtypes)]
    for ci, cam in enumerate(cams):
        # on the CPU the kernel writes into the numpy result; on a GPU into one camera's buffers,
        # copied out before the next camera
        views = [wp.array(h[ci], dtype=t, device="cpu", copy=False) for h, t in zip(host, dtypes)]
        outs = views if on_cpu else work
        _project(pts, order, cam.kind, _camera_array([cam], dev), 1, lo, hi,
                 *[_arrays.leading_one(o) for o in outs], dev)
        if not on_cpu:
            for v, o in zip(views, outs):
                wp.copy(v, o)
    wp.synchronize_device(dev)
    uv, depth, valid = host
    res = [uv.reshape((m,) + uv_shape), depth, valid]
    for r in res:
        r.setflags(write=False)
    return Projection(*res)


def _per_camera(m: int, n: int, c: int) -> bool:
    """Whether project_points launches a batch camera by camera: its (m, n, c) float64 uv, the
    widest output (depth (m, n) float64, valid (m, n) bool), has a stride Warp cannot hold."""
    return not _arrays.fits((m, n, c), 8)


def _project(pts, order, kind: str, cam_arr, m: int, lo: float, hi: float, uv, depth, valid,
             dev: str) -> None:
    """The projection kernel over (m cameras of ``cam_arr``, all points), chunked to Warp's launch
    size and split over the CPU's threads, into uv (m, N, c), depth and valid (m, N)."""
    wp = _arrays.warp()
    _, kp = _kernels()
    n = _arrays.n_rows(pts)
    chunk = max(1, MAX_CHUNK // m)
    for start in range(0, n, chunk):
        stop = min(n, start + chunk)
        tasks = []
        for a, b in _cpu.ranges(stop - start, dev, min_work=max(1, _cpu.MIN_WORK // m)):
            arr = _arrays.rows(pts, start + a, start + b, dev)
            perm = order[start + a:start + b] if order is not None else _no_order(dev)
            tasks.append(partial(wp.launch, kp.PROJECT[kind, arr.dtype], dim=(m, b - a),
                                 inputs=[arr, perm, cam_arr, lo, hi, start + a, uv, depth, valid],
                                 device=dev))
        _cpu.run(tasks, [kp], dev)


def render_points(points: Any, camera: Any, width: int, height: int | None, *,
                  radius: float = 0.0, k: int = 1, near: float | None = None,
                  far: float | None = None, device: str | None = None,
                  chunk_size: int | None = None, as_numpy: bool = True) -> PointBuffers:
    """Depth and index buffers of a point cloud, on a Warp device (CPU or CUDA).

    Each drawable point's key ``(depth32, index)`` goes by ``atomic_min`` into the pixels it
    covers (the k smallest for k > 1), then a resolve pass decodes the keys: nearest float32 depth
    wins, ties go to the lower index, on every device. Semantics and results as
    ``reference.render_points`` (bit for bit outside ``reference.ambiguous_points``); how the
    kernels work, and the CPU thread split (``CAMKERNELS_CPU_THREADS``): ``help(camkernels.points)``.

    Args:
        points: (N, 3) float16/float32/float64 world points ((N, 2) for the line camera); points
            with a non-finite coordinate are skipped.

            * numpy array: read in place on the CPU, copied to a GPU a chunk at a time; N
              unbounded.
            * Warp array (2D, or ``vec3f`` / ``vec3d``), at most 2**31 - 1 rows, or any DLPack
              tensor (torch, JAX, CuPy): shared without a copy when it lives on ``device``, else
              copied a chunk at a time; a DLPack tensor that slices may exceed 2**31 - 1 rows.
            * ``DevicePoints`` from :func:`prepare_points`: uploaded and spatially sorted once;
              the same buffers bit for bit, faster when many points share pixels.

            float16 is converted exactly to a float32 copy; wider floats (numpy ``longdouble``)
            raise TypeError.
        camera: a camera model, or a sequence of M cameras of one model: one launch over (M, N),
            the points read once per chunk and never copied per camera; outputs gain a leading M.
        width, height: image size in pixels (line camera: ``height`` None or 1).
        radius: splat radius in pixels. 0: the pixel containing the projection,
            ``(floor(u), floor(v))``; > 0: every pixel whose centre is within ``radius``.
        k: points kept per pixel, 1 to 64: the k nearest, sorted by (depth32, index), empty slots
            (``+inf`` / ``-1``) last; never a silent overflow.
        near, far: inclusive depth clip range (default unbounded).
        device: Warp device ("cpu", "cuda:0"); default the input's device, else "cpu".
        chunk_size: points per launch (default all, at most 2**31 - 1). Chunks merge by (depth,
            global index): the buffers equal a single pass's, and clouds larger than device
            memory stream through.
        as_numpy: read-only numpy results (default), or Warp arrays on ``device`` (no round trip
            to the host for GPU pipelines).

    Returns:
        ``PointBuffers``: ``depth`` float32 (``+inf`` empty) and ``index`` int64 (the point's
        global index in ``points``, ``-1`` empty), shape ``([M,] H, W[, k])`` (line camera
        ``([M,] W[, k])``): ``index[m, y, x, j]`` is the j-th nearest point in row y, column x of
        camera m.

    Raises:
        ValueError: bad arguments (named); M * H * W * k of 2**31 slots or more; with
            ``as_numpy=False``, a shape whose int64 index array would have a stride of 2**31
            bytes or more (a batch of M >= 2 with H * W * k >= 2**28), which Warp cannot index
            (its strides are int32). Both are checked before any work: pass ``as_numpy=True`` or
            fewer cameras per call.
        TypeError: points of an unsupported kind or dtype.
    """
    args, pts, order, dev, chunk = _validate_render(points, camera, width, height, radius, k, near, far,
                                                    device, chunk_size, as_numpy)
    plan = _plan_render(args, order, dev)
    n = _arrays.n_rows(pts)
    depth = index = None
    for start in range(0, n, chunk):
        stop = min(n, start + chunk)
        keys = _draw_chunk(plan, pts, order, start, stop)
        # a chunk's keys hold launch-local indices, a prepared cloud's global ones already
        depth, index = _resolve_chunk(plan, keys, start if order is None else 0, depth, index)
    if depth is None:  # no points: empty buffers
        depth, index = _resolve_chunk(plan, plan.bufs[0], 0, None, None)
    shape = args.shape()
    return PointBuffers(depth=_arrays.finish(depth, shape, as_numpy, "render_points"),
                        index=_arrays.finish(index, shape, as_numpy, "render_points"))


def _validate_render(points, camera, width, height, radius, k, near, far, device, chunk_size, as_numpy):
    """render_points' arguments checked before any work: (RenderArgs, points input, order or
    None, device, points per chunk)."""
    args = _render_args.render_args(camera, width, height, radius=radius, k=k, near=near, far=far)
    if not _checks.flag(as_numpy, "as_numpy"):  # the int64 index buffer is the widest
        _arrays.check_output(args.shape(), 8, "render_points")
    pts, order, dev = _points_arg(points, args.cameras[0].world_dim, device, args.cameras[0])
    m = len(args.cameras)
    slots = m * args.height * args.width * args.k
    if slots > 2**31 - 1:
        raise ValueError(f"cameras x height x width x k must be < 2**31 slots, got {slots}: "
                         "render the batch in parts")
    chunk = MAX_CHUNK if chunk_size is None else _checks.positive_int(chunk_size, "chunk_size",
                                                                       maximum=MAX_CHUNK)
    return args, pts, order, dev, max(1, min(chunk, MAX_CHUNK // m))


@dataclass
class _RenderPlan:
    """What every chunk of a render_points call shares: the arguments, device, kernel and its
    camera parameters, and the key buffers (one per CPU range; the first is the result)."""

    args: _render_args.RenderArgs
    device: str
    slots: int
    kernel: Any
    per: int  # points a thread takes (RENDER1 kernels), 0 for the general kernel
    cam0: Any  # one camera's parameters, by value
    cams: Any  # a batch's parameter array (empty for one camera)
    bufs: list
    spare: Any = None  # the k-buffer merge's scratch buffer
    tmp: Any = None  # (chunk depth, chunk index, merged depth, merged index) of chunked renders


def _plan_render(args, order, dev: str) -> _RenderPlan:
    """The kernel for this render (``RENDER1`` for one camera, k = 1 and radius 0, else the
    general ``RENDER``) and the first key buffer."""
    _, kp = _kernels()
    m = len(args.cameras)
    slots = m * args.height * args.width * args.k
    simple = args.k == 1 and args.radius == 0.0 and m == 1
    per = POINTS_PER_THREAD[_device_kind(dev)]["array" if order is None else "prepared"] if simple else 0
    kernels = (kp.RENDER1 if order is None else kp.RENDER1_PREPARED) if simple else kp.RENDER
    # one camera goes by value (its parameters then sit in the kernel's constant bank)
    return _RenderPlan(args=args, device=dev, slots=slots, kernel=kernels, per=per,
                       cam0=kernel_params(args.cameras[0]),
                       cams=_camera_array(args.cameras if m > 1 else (), dev, args.cameras[0].kind),
                       bufs=[kp.empty_keys(slots, dev)])


def _draw_chunk(plan: _RenderPlan, pts, order, start: int, stop: int):
    """Draw points [start, stop) into the plan's key buffers and merge them into the first,
    which it returns. On the CPU, ranges of the launch run on all cores, each into its own key
    buffer (worth it once each range has about a point per slot; the extra buffers bounded by
    ``_cpu.EXTRA_KEY_BYTES``)."""
    wp = _arrays.warp()
    _, kp = _kernels()
    args, dev, m = plan.args, plan.device, len(plan.args.cameras)
    arr = _arrays.rows(pts, start, stop, dev)
    parts = _cpu.ranges(m * (stop - start), dev, min_work=max(_cpu.MIN_WORK, plan.slots),
                        most=_cpu.most_key_buffers(plan.slots))
    while len(plan.bufs) < len(parts):
        plan.bufs.append(kp.empty_keys(plan.slots, dev))
    if start > 0:
        for b in plan.bufs:
            b.fill_(kp.EMPTY_KEY)
    if len(parts) > 1 and args.k > 1 and plan.spare is None:
        plan.spare = wp.empty_like(plan.bufs[0])
    perm = _no_order(dev) if order is None else order if stop - start == order.shape[0] else order[start:stop]
    kern = plan.kernel[args.cameras[0].kind, arr.dtype]
    if plan.per:
        launches = [partial(wp.launch, kern, dim=-(-(b - a) // plan.per),
                            inputs=[arr, perm, plan.cam0, args.width, args.height, args.near,
                                    args.far, a, b, plan.per, buf], device=dev)
                    for (a, b), buf in zip(parts, plan.bufs)]
    else:
        launches = [partial(wp.launch, kern, dim=b - a,
                            inputs=[arr, perm, plan.cam0, plan.cams, args.width, args.height, args.k,
                                    args.radius, args.near, args.far, a, buf], device=dev)
                    for (a, b), buf in zip(parts, plan.bufs)]
    _cpu.run(launches, [kp], dev)
    _cpu.merge_keys(plan.bufs[:len(parts)], args.k, plan.spare, dev)
    return plan.bufs[0]


def _resolve_chunk(plan: _RenderPlan, keys, offset: int, depth, index):
    """(depth, index) of a chunk's keys (indices + offset), merged by (depth, global index) with
    the previous chunks' (depth, index), if any."""
    wp = _arrays.warp()
    _, kp = _kernels()
    dev = plan.device
    if depth is None:
        depth = wp.empty(plan.slots, dtype=wp.float32, device=dev)
        index = wp.empty(plan.slots, dtype=wp.int64, device=dev)
        _resolve(keys, offset, depth, index, dev)
        return depth, index
    if plan.tmp is None:
        plan.tmp = (wp.empty_like(depth), wp.empty_like(index), wp.empty_like(depth), wp.empty_like(index))
    cd, ci, od, oi = plan.tmp
    _resolve(keys, offset, cd, ci, dev)
    wp.launch(kp.merge, dim=plan.slots // plan.args.k, inputs=[depth, index, cd, ci, plan.args.k, od, oi],
              device=dev)
    plan.tmp = (cd, ci, depth, index)
    return od, oi
