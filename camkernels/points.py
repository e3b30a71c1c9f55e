"""Point clouds through the Warp kernels: bulk projection and depth/index buffers.

Same arguments, results and semantics as ``camkernels.reference`` (the tests hold the two
pixel-equal); see the README's conventions.
"""

from __future__ import annotations

from functools import partial
from typing import Any

import numpy as np

from . import _arrays, _checks, _cpu, _render_args
from .results import PointBuffers, Projection

#: Largest number of points one launch takes (the key's index word and Warp's launch size).
MAX_CHUNK = 2**31 - 1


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


def project_points(points: Any, camera: Any, *, near: float | None = None,
                   far: float | None = None, device: str | None = None,
                   as_numpy: bool = True) -> Projection:
    """Project world points through a camera (or a batch of cameras of one model) on a Warp
    device. The numpy twin is ``camera.project``.

    Args:
        points: (N, 3) float32/float64 world points ((N, 2) for the line camera): a numpy array,
            a Warp array, or a DLPack tensor such as a torch tensor (shared, not copied, when it
            is on ``device``).
        camera: a camera model or a sequence of cameras of one model.
        near, far: optional inclusive depth range for ``valid``.
        device: Warp device ("cpu", "cuda:0"); default: the input's device, else "cpu".
        as_numpy: return numpy arrays (default) or Warp arrays on ``device``.

    Returns:
        ``Projection``: uv float64 (N, 2) (line camera (N,)), depth float64 (N,) in the model's
        depth, valid bool (N,); a leading M for a batch. uv is NaN where the model does not
        image the point.
    """
    cams, batched = _render_args.cameras_arg(camera)
    lo, hi = _checks.near_far(near, far)
    dim = cams[0].world_dim
    pts = _arrays.points_input(points, dim)
    dev = _arrays.resolve_device(device, points)
    wp = _arrays.warp()
    kc, kp = _kernels()
    n, m = _arrays.n_rows(pts), len(cams)
    if n > 2**31 - 1:
        raise ValueError(f"points: at most 2**31 - 1 points per call to project_points, got {n}")
    line = cams[0].image_dim == 1
    uv = wp.empty((m, n, 1 if line else 2), dtype=wp.float64, device=dev)
    depth = wp.empty((m, n), dtype=wp.float64, device=dev)
    valid = wp.empty((m, n), dtype=wp.bool, device=dev)
    cam_arr = _camera_array(cams, dev)
    chunk = max(1, MAX_CHUNK // m)
    for start in range(0, n, chunk):
        stop = min(n, start + chunk)
        tasks = []
        for a, b in _cpu.ranges(stop - start, dev, min_work=max(1, _cpu.MIN_WORK // m)):
            arr = _arrays.rows(pts, start + a, start + b, dev)
            tasks.append(partial(wp.launch, kp.PROJECT[cams[0].kind, arr.dtype], dim=(m, b - a),
                                 inputs=[arr, cam_arr, lo, hi, start + a, uv, depth, valid],
                                 device=dev))
        _cpu.run(tasks, [kp], dev)
    lead = (m,) if batched else ()
    return Projection(uv=_arrays.finish(uv, lead + ((n,) if line else (n, 2)), as_numpy),
                      depth=_arrays.finish(depth, lead + (n,), as_numpy),
                      valid=_arrays.finish(valid, lead + (n,), as_numpy))


def render_points(points: Any, camera: Any, width: int, height: int | None, *,
                  radius: float = 0.0, k: int = 1, near: float | None = None,
                  far: float | None = None, device: str | None = None,
                  chunk_size: int | None = None, as_numpy: bool = True) -> PointBuffers:
    """Depth and index buffers of a point cloud, on a Warp device (CPU or CUDA).

    One pass per chunk: each drawable point's key ``(depth32, index)`` goes into the pixels it
    covers by ``atomic_min`` (an atomic-min cascade for k > 1) after an early depth test, then a
    resolve pass decodes the keys. Chunks are merged by (depth, global index), so results are
    identical to a single pass. Semantics as ``reference.render_points``.

    Args:
        points: (N, 3) float32/float64 world points ((N, 2) for the line camera): numpy, Warp
            array or DLPack tensor (torch); non-finite points are skipped.
        camera: a camera model, or a sequence of M cameras of one model (one launch over (M, N),
            the points read once per chunk, never copied per camera).
        width, height: image size in pixels (line camera: ``height`` None or 1).
        radius: splat radius in pixels (0: the pixel containing the projection).
        k: points kept per pixel, nearest first (1 to 64).
        near, far: inclusive depth clip range.
        device: Warp device; default the input's device, else "cpu".
        chunk_size: points per launch (default: all, at most 2**31 - 1); numpy input is copied
            to the device chunk by chunk, so clouds larger than device memory stream through.
        as_numpy: numpy results (default) or Warp arrays on ``device``.

    Returns:
        ``PointBuffers``: depth float32 ``+inf`` empty, index int64 (global point index) ``-1``
        empty, shape ``([M,] H, W[, k])`` (line camera ``([M,] W[, k])``).
    """
    args = _render_args.render_args(camera, width, height, radius=radius, k=k, near=near, far=far)
    dim = args.cameras[0].world_dim
    pts = _arrays.points_input(points, dim)
    dev = _arrays.resolve_device(device, points)
    n, m = _arrays.n_rows(pts), len(args.cameras)
    slots = m * args.height * args.width * args.k
    if slots > 2**31 - 1:
        raise ValueError(f"cameras x height x width x k must be < 2**31 slots, got {slots}: "
                         "render the batch in parts")
    chunk = MAX_CHUNK if chunk_size is None else _checks.positive_int(chunk_size, "chunk_size",
                                                                       maximum=MAX_CHUNK)
    chunk = max(1, min(chunk, MAX_CHUNK // m))
    wp = _arrays.warp()
    kc, kp = _kernels()
    # one camera goes by value (its parameters then sit in the kernel's constant bank)
    cam0 = kernel_params(args.cameras[0])
    cams = _camera_array(args.cameras if m > 1 else (), dev, args.cameras[0].kind)
    keys = kp.empty_keys(slots, dev)
    depth = wp.empty(slots, dtype=wp.float32, device=dev)
    index = wp.empty(slots, dtype=wp.int64, device=dev)
    if n == 0:
        _resolve(keys, 0, depth, index, dev)
    tmp = None
    bufs = [keys]
    spare = None
    for start in range(0, n, chunk):
        stop = min(n, start + chunk)
        arr = _arrays.rows(pts, start, stop, dev)
        # on the CPU, ranges of the launch run on all cores, each into its own key buffer
        # (worth it once each range has about a point per slot; extra keys within EXTRA_KEY_BYTES)
        parts = _cpu.ranges(m * (stop - start), dev, min_work=max(_cpu.MIN_WORK, slots),
                            most=_cpu.most_key_buffers(slots))
        while len(bufs) < len(parts):
            bufs.append(kp.empty_keys(slots, dev))
        if start > 0:
            for b in bufs:
                b.fill_(int(np.iinfo(np.int64).max))
        if len(parts) > 1 and args.k > 1 and spare is None:
            spare = wp.empty_like(keys)
        kern = kp.RENDER[args.cameras[0].kind, arr.dtype]
        _cpu.run([partial(wp.launch, kern, dim=b - a,
                          inputs=[arr, cam0, cams, args.width, args.height, args.k, args.radius,
                                  args.near, args.far, a, buf], device=dev)
                  for (a, b), buf in zip(parts, bufs)], [kp], dev)
        _cpu.merge_keys(bufs[:len(parts)], args.k, spare, dev)
        if start == 0:
            _resolve(keys, 0, depth, index, dev)
            continue
        if tmp is None:
            tmp = (wp.empty_like(depth), wp.empty_like(index), wp.empty_like(depth),
                   wp.empty_like(index))
        cd, ci, od, oi = tmp
        _resolve(keys, start, cd, ci, dev)
        wp.launch(kp.merge, dim=slots // args.k, inputs=[depth, index, cd, ci, args.k, od, oi],
                  device=dev)
        depth, index, tmp = od, oi, (cd, ci, depth, index)
    shape = args.shape()
    return PointBuffers(depth=_arrays.finish(depth, shape, as_numpy),
                        index=_arrays.finish(index, shape, as_numpy))
