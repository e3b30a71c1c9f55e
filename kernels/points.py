"""Warp point kernels: bulk projection and depth/index (k-)buffers, one specialisation per camera
kind and point dtype (generated at import, compiled together on first use).

Ownership is decided by the int64 keys of ``keys.py`` and ``atomic_min``. A k-buffer keeps the k
smallest keys per pixel with an atomic-min cascade: each slot keeps the smaller of its value and
the carried key and passes the larger on. The final contents do not depend on the order of the
atomics, so every device gives the same buffers.
"""

import warp as wp

from camkernels.cameras.registry import MODELS

from .cameras import KINDS
from .keys import EMPTY, EMPTY_KEY, HALF, ONE, ZERO, depth_key, finite, finite32, key_depth, key_index

# IEEE operations exactly as written, no fused multiply-add: CPU and CUDA (and the numpy
# reference, which evaluates the same expressions in the same order) agree bit for bit.
wp.set_module_options({"fuse_fp": False})


@wp.func
def insert(keys: wp.array(dtype=wp.int64), base: int, k: int, key: wp.int64):
    """Keep the k smallest keys of a pixel, sorted, in keys[base : base + k]."""
    if k == 1:
        if key < keys[base]:
            wp.atomic_min(keys, base, key)
        return
    last = base + k - 1
    if key >= keys[last]:
        return
    carry = key
    for j in range(k):
        old = wp.atomic_min(keys, base + j, carry)
        if old == EMPTY:
            return
        if old > carry:
            carry = old
        if carry >= keys[last]:
            return


@wp.func
def point_key(d: wp.float64, i: int, near: wp.float64, far: wp.float64) -> wp.int64:
    """Point i's key at depth d; EMPTY when d is outside [near, far] (NaN too) or beyond float32."""
    if not (d >= near and d <= far):
        return EMPTY
    d32 = wp.float32(d)
    if not finite32(d32):
        return EMPTY
    if d32 == wp.float32(0.0):
        d32 = wp.float32(0.0)  # -0.0 counts as +0.0
    return depth_key(d32, i)


@wp.func
def draw(u: wp.float64, v: wp.float64, d: wp.float64, ci: int, i: int, width: int, height: int,
         k: int, radius: wp.float64, near: wp.float64, far: wp.float64,
         keys: wp.array(dtype=wp.int64)):
    """Insert point i's key (projection u, v, depth d, camera ci) into the pixels it covers;
    nothing for a non-finite u, v or d (each test below is false for NaN and rejects infinities;
    the FP64 units are the limit of a render of a spatially sorted cloud, so none is repeated)."""
    key = point_key(d, i, near, far)
    if key == EMPTY:
        return
    base = ci * height * width
    if radius == ZERO:
        if u >= ZERO and u < wp.float64(width) and v >= ZERO and v < wp.float64(height):
            # truncation is floor here, u and v being in [0, size)
            insert(keys, (base + int(v) * width + int(u)) * k, k, key)
        return
    if finite(u) and finite(v):
        disk(u, v, key, base, width, height, k, radius, keys)


@wp.func
def pixel(u: wp.float64, v: wp.float64, width: int, height: int) -> int:
    """The pixel (row-major slot) containing (u, v); -1 outside the image (NaN too)."""
    if u >= ZERO and u < wp.float64(width) and v >= ZERO and v < wp.float64(height):
        return int(v) * width + int(u)  # truncation is floor here
    return -1


@wp.func
def keep_smaller(keys: wp.array(dtype=wp.int64), p: int, key: wp.int64):
    """Slot p keeps the smaller of its key and ``key`` (nothing for p < 0)."""
    if p >= 0:
        if key < keys[p]:  # the early depth test
            wp.atomic_min(keys, p, key)


@wp.func
def original(order: wp.array(dtype=wp.int32), i: int) -> int:
    """The caller's index of point i: ``order[i]`` for a prepared cloud, else i."""
    if order.shape[0] > 0:
        return order[i]
    return i


@wp.func
def insert_run(keys: wp.array(dtype=wp.int64), order: wp.array(dtype=wp.int32), p: int,
               dk: wp.int64, at: int):
    """Slot p keeps the smaller of its key and point ``at``'s (depth key dk, index 0); the
    index is read only when the depth can win (nothing for p < 0)."""
    if p >= 0:
        cur = keys[p]
        if dk <= cur:  # the early depth test: dk's low word is 0
            key = dk + wp.int64(original(order, at))
            if key < cur:
                wp.atomic_min(keys, p, key)


@wp.func
def disk(u: wp.float64, v: wp.float64, key: wp.int64, base: int, width: int, height: int, k: int,
         radius: wp.float64, keys: wp.array(dtype=wp.int64)):
    """Insert a key into every pixel whose centre lies within radius of (u, v)."""
    w = wp.float64(width)
    h = wp.float64(height)
    c0 = wp.max(wp.ceil(u - radius - HALF) - ONE, ZERO)
    c1 = wp.min(wp.floor(u + radius - HALF) + ONE, w - ONE)
    r0 = wp.max(wp.ceil(v - radius - HALF) - ONE, ZERO)
    r1 = wp.min(wp.floor(v + radius - HALF) + ONE, h - ONE)
    if c0 > c1 or r0 > r1:
        return
    rr = radius * radius
    for row in range(int(r0), int(r1) + 1):
        dy = wp.float64(row) + HALF - v
        for col in range(int(c0), int(c1) + 1):
            dx = wp.float64(col) + HALF - u
            if dx * dx + dy * dy <= rr:
                insert(keys, (base + row * width + col) * k, k, key)


def _point_loader(dtype, dim):
    if dim == 3:
        @wp.func
        def load(points: wp.array2d(dtype=dtype), i: int) -> wp.vec4d:
            """Point i as homogeneous float64 (X, Y, Z, 1)."""
            return wp.vec4d(wp.float64(points[i, 0]), wp.float64(points[i, 1]),
                            wp.float64(points[i, 2]), ONE)
    else:
        @wp.func
        def load(points: wp.array2d(dtype=dtype), i: int) -> wp.vec4d:
            """2D point i as homogeneous float64 (X, Y, 0, 1)."""
            return wp.vec4d(wp.float64(points[i, 0]), wp.float64(points[i, 1]), ZERO, ONE)
    return load


def _image(kind: str, dtype):
    """The Warp function (cam, points, i) -> (u, v, depth) of point i through a camera of ``kind``:
    the model's two stages on the point loaded as float64."""
    mod = KINDS[kind]
    Params, cam_from_world, img_from_cam = mod.Params, mod.cam_from_world, mod.img_from_cam
    load = _point_loader(dtype, MODELS[kind].world_dim)

    @wp.func
    def image(cam: Params, points: wp.array2d(dtype=dtype), i: int) -> wp.vec3d:
        """(u, v, depth) of point i: the model's two stages."""
        return img_from_cam(cam, cam_from_world(cam, load(points, i)))

    return image


def _make_project(kind: str, dtype):
    """The projection kernel of a camera kind and point dtype."""
    Params, image = KINDS[kind].Params, _image(kind, dtype)

    @wp.kernel(enable_backward=False)
    def project(points: wp.array2d(dtype=dtype), order: wp.array(dtype=wp.int32),
                cams: wp.array(dtype=Params), near: wp.float64, far: wp.float64, offset: int,
                uv: wp.array3d(dtype=wp.float64), depth: wp.array2d(dtype=wp.float64),
                valid: wp.array2d(dtype=wp.bool)):
        """Per-point image coordinates, depth and validity (point i goes to slot offset + i, or
        to slot order[i] of a spatially sorted cloud)."""
        ci, i = wp.tid()
        r = image(cams[ci], points, i)
        o = offset + i
        if order.shape[0] > 0:
            o = order[i]
        uv[ci, o, 0] = r[0]
        if uv.shape[2] == 2:
            uv[ci, o, 1] = r[1]
        depth[ci, o] = r[2]
        valid[ci, o] = finite(r[0]) and finite(r[1]) and finite(r[2]) and r[2] >= near and r[2] <= far

    return project


def _make_render1(kind: str, dtype, prepared: bool, **render_options):
    """The one-camera, k = 1, radius 0 render kernel: ``prepared`` reads a prepared cloud's
    ``order`` lazily (``RENDER1_PREPARED``), else for every point (``RENDER1``)."""
    Params, image = KINDS[kind].Params, _image(kind, dtype)
    if prepared:
        @wp.kernel(enable_backward=False, **render_options)
        def render1(points: wp.array2d(dtype=dtype), order: wp.array(dtype=wp.int32), cam: Params,
                    width: int, height: int, near: wp.float64, far: wp.float64, t0: int,
                    end: int, per: int, keys: wp.array(dtype=wp.int64)):
            """k = 1, radius 0, one camera: thread t draws points t0 + t per ... up to end,
            keeping the nearest point of a run of points in one pixel and inserting it when the
            run ends (consecutive points of a spatially sorted cloud share pixels); a prepared
            cloud's index (``order``) is read only for a run's winner and for depth ties."""
            i0 = t0 + wp.tid() * per
            run = int(-1)  # the pixel of the current run, its smallest depth key, that point
            near_key = EMPTY
            at = int(-1)
            for i in range(i0, i0 + wp.min(per, end - i0)):  # no int32 overflow near 2^31
                r = image(cam, points, i)
                dk = point_key(r[2], 0, near, far)  # the depth word alone (index 0)
                p = pixel(r[0], r[1], width, height)
                if p >= 0 and dk != EMPTY:
                    if p != run:
                        insert_run(keys, order, run, near_key, at)
                        run = p
                        near_key = dk
                        at = i
                    elif dk < near_key:
                        near_key = dk
                        at = i
                    elif dk == near_key:
                        if original(order, i) < original(order, at):
                            at = i
            insert_run(keys, order, run, near_key, at)
        return render1

    @wp.kernel(enable_backward=False, **render_options)
    def render1(points: wp.array2d(dtype=dtype), order: wp.array(dtype=wp.int32), cam: Params,
                width: int, height: int, near: wp.float64, far: wp.float64, t0: int,
                end: int, per: int, keys: wp.array(dtype=wp.int64)):
        """k = 1, radius 0, one camera: thread t draws points t0 + t per ... up to end,
        keeping the smallest key of a run of points in one pixel and inserting it when the
        run ends (consecutive points of a spatially sorted cloud share pixels)."""
        i0 = t0 + wp.tid() * per
        run = int(-1)  # the pixel of the current run, its smallest key
        best = EMPTY
        for i in range(i0, i0 + wp.min(per, end - i0)):  # no int32 overflow near 2^31
            r = image(cam, points, i)
            j = i
            if order.shape[0] > 0:
                j = order[i]
            key = point_key(r[2], j, near, far)
            p = pixel(r[0], r[1], width, height)
            if p >= 0 and key != EMPTY:
                if p != run:
                    keep_smaller(keys, run, best)
                    run = p
                    best = key
                elif key < best:
                    best = key
        keep_smaller(keys, run, best)

    return render1


def _make_render(kind: str, dtype, **render_options):
    """The general render kernel (any k, radius, a batch of cameras) of a kind and point dtype."""
    Params, image = KINDS[kind].Params, _image(kind, dtype)

    @wp.kernel(enable_backward=False, **render_options)
    def render(points: wp.array2d(dtype=dtype), order: wp.array(dtype=wp.int32), cam0: Params,
               cams: wp.array(dtype=Params), width: int, height: int, k: int,
               radius: wp.float64, near: wp.float64, far: wp.float64, t0: int,
               keys: wp.array(dtype=wp.int64)):
        """Insert every drawable point's key into the pixels it covers; thread t (from t0) is
        point t % N of camera t // N (a single camera comes by value, ``cams`` then empty); the
        key holds order[i] for a spatially sorted cloud, else i."""
        t = wp.tid() + t0
        ci = int(0)
        i = t
        r = wp.vec3d()
        if cams.shape[0] == 0:
            r = image(cam0, points, i)
        else:
            ci = t / points.shape[0]
            i = t - ci * points.shape[0]
            r = image(cams[ci], points, i)
        j = i
        if order.shape[0] > 0:
            j = order[i]
        draw(r[0], r[1], r[2], ci, j, width, height, k, radius, near, far, keys)

    return render


@wp.func
def spread(q: int, dim: int) -> int:
    """The bits of q (< 2^10 in 3D, < 2^15 in 2D) moved to every dim-th bit position."""
    x = q
    if dim == 3:
        x = (x | (x << 16)) & 0x030000FF
        x = (x | (x << 8)) & 0x0300F00F
        x = (x | (x << 4)) & 0x030C30C3
        x = (x | (x << 2)) & 0x09249249
    else:
        x = (x | (x << 8)) & 0x00FF00FF
        x = (x | (x << 4)) & 0x0F0F0F0F
        x = (x | (x << 2)) & 0x33333333
        x = (x | (x << 1)) & 0x55555555
    return x


def _make_sorting(dtype):
    @wp.kernel(enable_backward=False)
    def morton(points: wp.array2d(dtype=dtype), lo: wp.vec3d, scale: wp.vec3d, t0: int,
               codes: wp.array(dtype=wp.int32), ids: wp.array(dtype=wp.int32)):
        """Sort key of point i = t0 + tid: the Morton code of its cell, q_a = clamp(floor((X_a -
        lo_a) scale_a), 0, 2^bits - 1) interleaved (10 bits an axis in 3D, 15 in 2D); 2^30 (last)
        if not finite."""
        i = wp.tid() + t0
        dim = points.shape[1]
        ids[i] = i
        bad = int(0)
        for a in range(dim):
            if not finite(wp.float64(points[i, a])):
                bad = 1
        code = int(1 << 30)
        if bad == 0:
            code = int(0)
            top = wp.float64(1023.0)
            if dim == 2:
                top = wp.float64(32767.0)
            for a in range(dim):
                f = (wp.float64(points[i, a]) - lo[a]) * scale[a]
                if not (f >= ZERO):  # also NaN from an overflowed difference
                    f = ZERO
                code = code | (spread(int(wp.min(wp.floor(f), top)), dim) << a)
        codes[i] = code

    @wp.kernel(enable_backward=False)
    def gather(points: wp.array2d(dtype=dtype), ids: wp.array(dtype=wp.int32), t0: int,
               out: wp.array2d(dtype=dtype)):
        """Row j = t0 + tid of out is row ids[j] of points."""
        j = wp.tid() + t0
        r = ids[j]
        for a in range(points.shape[1]):
            out[j, a] = points[r, a]

    return morton, gather


#: Register cap of the render kernels on CUDA: uncapped they take about 50 registers, which leaves
#: 62.5% occupancy; at 40 (75%) the pinhole kernels do not spill and run fastest, at 32 they spill
#: (bench/RESULTS.md).
RENDER_MAX_REGISTERS = 40
#: The ``RENDER1`` kernels (one camera, k = 1, radius 0) take the cap their camera twin declares
#: (``RENDER1_MAX_REGISTERS``: 32, full occupancy, where the model's kernel fits), else this one.
#: The register cap of the ``RENDER1_PREPARED`` kernels: at 32 the pinhole kernel keeps a 32-byte
#: stack frame and runs slower than the index-reading ``RENDER1``; at 40 it keeps none and runs
#: fastest (bench/RESULTS.md).
RENDER1_PREPARED_MAX_REGISTERS = 40
PROJECT = {}
RENDER = {}
#: The render kernels specialised for one camera, k = 1 and radius 0 (the common case): no
#: k-buffer, disk or batch code, and a run of ``per`` consecutive points a thread. ``RENDER1``
#: for arrays (it reads ``order`` for every point when given one), ``RENDER1_PREPARED`` for
#: prepared clouds (it reads ``order`` only for a run's nearest point that passes the early depth
#: test, and on depth ties).
RENDER1 = {}
RENDER1_PREPARED = {}
MORTON = {}
GATHER = {}
for _dt in (wp.float32, wp.float64):
    for _kind in KINDS:
        PROJECT[_kind, _dt] = _make_project(_kind, _dt)
        RENDER[_kind, _dt] = _make_render(_kind, _dt, cuda_max_registers=RENDER_MAX_REGISTERS)
        RENDER1[_kind, _dt] = _make_render1(_kind, _dt, False,
                                            cuda_max_registers=getattr(KINDS[_kind], "RENDER1_MAX_REGISTERS",
                                                                       RENDER_MAX_REGISTERS))
        RENDER1_PREPARED[_kind, _dt] = _make_render1(_kind, _dt, True,
                                                     cuda_max_registers=RENDER1_PREPARED_MAX_REGISTERS)
    MORTON[_dt], GATHER[_dt] = _make_sorting(_dt)


@wp.kernel(enable_backward=False)
def resolve(keys: wp.array(dtype=wp.int64), offset: wp.int64, t0: int,
            depth: wp.array(dtype=wp.float32), index: wp.array(dtype=wp.int64)):
    """Keys to (depth, global index) from slot t0 + thread; +inf / -1 where empty."""
    i = wp.tid() + t0
    key = keys[i]
    if key == EMPTY:
        depth[i] = wp.float32(wp.inf)
        index[i] = wp.int64(-1)
    else:
        depth[i] = key_depth(key)
        index[i] = key_index(key) + offset


@wp.func
def _before(da: wp.float32, ia: wp.int64, db: wp.float32, ib: wp.int64) -> bool:
    """(da, ia) < (db, ib), with empty entries (index -1) last."""
    if ib < wp.int64(0):
        return ia >= wp.int64(0)
    if ia < wp.int64(0):
        return False
    if da != db:
        return da < db
    return ia < ib


@wp.kernel(enable_backward=False)
def merge(ad: wp.array(dtype=wp.float32), ai: wp.array(dtype=wp.int64),
          bd: wp.array(dtype=wp.float32), bi: wp.array(dtype=wp.int64), k: int,
          od: wp.array(dtype=wp.float32), oi: wp.array(dtype=wp.int64)):
    """Merge two sorted k-lists per pixel into the k smallest (depth, index) pairs."""
    p = wp.tid()
    base = p * k
    x = int(0)
    y = int(0)
    for j in range(k):
        # x + y == j < k, so both lists still have an entry
        if _before(ad[base + x], ai[base + x], bd[base + y], bi[base + y]):
            od[base + j] = ad[base + x]
            oi[base + j] = ai[base + x]
            x += 1
        else:
            od[base + j] = bd[base + y]
            oi[base + j] = bi[base + y]
            y += 1


def empty_keys(n: int, device) -> wp.array:
    """A key buffer of n empty slots."""
    return wp.full(n, EMPTY_KEY, dtype=wp.int64, device=device)
