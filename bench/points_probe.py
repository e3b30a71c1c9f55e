"""Where the GPU time of a point render goes: camkernels' render beside stripped-down kernels on the
same points, so the gap to the memory floor can be attributed (reading, projecting in float64 vs
float32, the early depth test, the atomics, the resolve).

    python bench/points_probe.py --device cuda:0 --n 100000000 --width 1920 --height 1080

Kernels (all 1D over the points, pinhole, keys in one int64 buffer, no resolve unless named):
  read       sum of x + y + z per thread into one float (the read floor with this access pattern)
  project64  float64 projection as camkernels does it, count the points in view (no key buffer)
  project32  the same in float32
  key32      float32 projection, early depth test, atomic_min of the packed key
  key32x4    key32 with four points per thread, loads first (memory-level parallelism)
  key64      float64 projection, early depth test, atomic_min of the packed key
  key64_pre  key64 behind a float32 pre-test (skip when clearly behind the pixel's current depth)
  rounds     key32 in rounds (4, 8, 16, ... points a pixel): between rounds ``tile_max`` takes
             per 16 x 8 tile the largest depth word, each block of ``key32_shared`` loads these
             64 KB of bounds into shared memory and drops a point above its tile's bound before
             it reads the key buffer (the library's rounds, since removed, kept them in global memory)
With --sorted, the cloud also goes through ``prepare_points`` (Morton order), and on it:
  key64_order   key64 with the key's index read from the order array (what a sorted cloud needs)
  key64_packed  key64 on (x, y, z, index bits) records, one 16-byte load a point
  lib_draw      key64's projection, then the library's ``draw``
  lib_image     the library's pinhole ``image``, then key64's key logic
  the library's render kernel compiled at each register cap of --caps, the library's RENDER1
  kernel at each cap of --render1-caps, and ``render_points`` (with --per, each at each number
  of points a thread)
On a GPU each case also reports the GPU time of its kernels (``kernels_ms``).
Results are printed (median of --repeats); --json writes them. Not a test.
"""

from __future__ import annotations

import argparse
import json
import sys

import numpy as np
import warp as wp

sys.path.insert(0, __file__.rsplit("/", 1)[0])
from points import cloud, report, timed  # noqa: E402

import camkernels as ck  # noqa: E402
from camkernels import scenes  # noqa: E402

wp.set_module_options({"fuse_fp": False})


@wp.func
def key_of(z: wp.float32, i: int) -> wp.int64:
    """Packed (depth32, index) key of a positive depth."""
    return wp.int64(wp.cast(z, wp.int32)) * wp.int64(0x100000000) + wp.int64(i)


@wp.kernel(enable_backward=False)
def read(p: wp.array2d(dtype=wp.float32), out: wp.array(dtype=wp.float32)):
    """Read the point; keep the compiler from dropping the load."""
    i = wp.tid()
    s = p[i, 0] + p[i, 1] + p[i, 2]
    if s == wp.float32(12345.678):
        out[0] = s


@wp.kernel(enable_backward=False)
def project64(p: wp.array2d(dtype=wp.float32), M: wp.mat44d, f: wp.vec4d, w: int, h: int,
              count: wp.array(dtype=wp.int32)):
    """float64 projection; count in-view points (one atomic per 1024 points at most)."""
    i = wp.tid()
    c = M * wp.vec4d(wp.float64(p[i, 0]), wp.float64(p[i, 1]), wp.float64(p[i, 2]), wp.float64(1.0))
    z = c[2]
    if z > wp.float64(0.0):
        iz = wp.float64(1.0) / z
        u = f[0] * (c[0] * iz) + f[2]
        v = f[1] * (c[1] * iz) + f[3]
        if u >= wp.float64(0.0) and u < wp.float64(w) and v >= wp.float64(0.0) and v < wp.float64(h):
            if (int(u) + int(v) * w) == -7:
                count[0] = 1


@wp.kernel(enable_backward=False)
def project32(p: wp.array2d(dtype=wp.float32), M: wp.mat44f, f: wp.vec4f, w: int, h: int,
              count: wp.array(dtype=wp.int32)):
    """float32 twin of project64."""
    i = wp.tid()
    c = M * wp.vec4f(p[i, 0], p[i, 1], p[i, 2], wp.float32(1.0))
    z = c[2]
    if z > wp.float32(0.0):
        iz = wp.float32(1.0) / z
        u = f[0] * (c[0] * iz) + f[2]
        v = f[1] * (c[1] * iz) + f[3]
        if u >= wp.float32(0.0) and u < wp.float32(w) and v >= wp.float32(0.0) and v < wp.float32(h):
            if (int(u) + int(v) * w) == -7:
                count[0] = 1


@wp.kernel(enable_backward=False)
def key32(p: wp.array2d(dtype=wp.float32), M: wp.mat44f, f: wp.vec4f, w: int, h: int,
          keys: wp.array(dtype=wp.int64)):
    """float32 projection, early depth test, atomic_min."""
    i = wp.tid()
    c = M * wp.vec4f(p[i, 0], p[i, 1], p[i, 2], wp.float32(1.0))
    z = c[2]
    if z > wp.float32(0.0):
        iz = wp.float32(1.0) / z
        u = f[0] * (c[0] * iz) + f[2]
        v = f[1] * (c[1] * iz) + f[3]
        if u >= wp.float32(0.0) and u < wp.float32(w) and v >= wp.float32(0.0) and v < wp.float32(h):
            pix = int(v) * w + int(u)
            k = key_of(z, i)
            if k < keys[pix]:
                wp.atomic_min(keys, pix, k)


@wp.func
def key64_at(c: wp.vec4d, f: wp.vec4d, w: int, h: int, index: int, keys: wp.array(dtype=wp.int64)):
    """Camera point c: float64 pinhole projection, early depth test, atomic_min of (z, index)."""
    z = c[2]
    if z > wp.float64(0.0):
        iz = wp.float64(1.0) / z
        u = f[0] * (c[0] * iz) + f[2]
        v = f[1] * (c[1] * iz) + f[3]
        if u >= wp.float64(0.0) and u < wp.float64(w) and v >= wp.float64(0.0) and v < wp.float64(h):
            pix = int(v) * w + int(u)
            k = key_of(wp.float32(z), index)
            if k < keys[pix]:
                wp.atomic_min(keys, pix, k)


@wp.kernel(enable_backward=False)
def key64(p: wp.array2d(dtype=wp.float32), M: wp.mat44d, f: wp.vec4d, w: int, h: int,
          keys: wp.array(dtype=wp.int64)):
    """float64 projection, early depth test, atomic_min."""
    i = wp.tid()
    c = M * wp.vec4d(wp.float64(p[i, 0]), wp.float64(p[i, 1]), wp.float64(p[i, 2]), wp.float64(1.0))
    key64_at(c, f, w, h, i, keys)


from camkernels.kernels import points as _kpl  # noqa: E402
from camkernels.kernels.cameras import pinhole as _kph  # noqa: E402


@wp.kernel(enable_backward=False)
def lib_draw(p: wp.array2d(dtype=wp.float32), order: wp.array(dtype=wp.int32), M: wp.mat44d,
             f: wp.vec4d, w: int, h: int, k: int, radius: wp.float64, near: wp.float64,
             far: wp.float64, keys: wp.array(dtype=wp.int64)):
    """key64_order's projection, then the library's ``draw`` (checks, key, k-insert, disk)."""
    i = wp.tid()
    c = M * wp.vec4d(wp.float64(p[i, 0]), wp.float64(p[i, 1]), wp.float64(p[i, 2]), wp.float64(1.0))
    z = c[2]
    u = wp.float64(wp.nan)
    v = wp.float64(wp.nan)
    if z > wp.float64(0.0):
        iz = wp.float64(1.0) / z
        u = f[0] * (c[0] * iz) + f[2]
        v = f[1] * (c[1] * iz) + f[3]
    _kpl.draw(u, v, z, 0, order[i], w, h, k, radius, near, far, keys)


@wp.kernel(enable_backward=False)
def lib_image(p: wp.array2d(dtype=wp.float32), order: wp.array(dtype=wp.int32), cam: _kph.Params,
              w: int, h: int, keys: wp.array(dtype=wp.int64)):
    """The library's pinhole ``img_from_cam(cam_from_world(.))``, then key64_order's key logic."""
    i = wp.tid()
    r = _kph.img_from_cam(cam, _kph.cam_from_world(cam, wp.vec4d(
        wp.float64(p[i, 0]), wp.float64(p[i, 1]), wp.float64(p[i, 2]), wp.float64(1.0))))
    u = r[0]
    v = r[1]
    if u >= wp.float64(0.0) and u < wp.float64(w) and v >= wp.float64(0.0) and v < wp.float64(h):
        pix = int(v) * w + int(u)
        kk = key_of(wp.float32(r[2]), order[i])
        if kk < keys[pix]:
            wp.atomic_min(keys, pix, kk)


RENDER_CAPS: dict = {}


def render_cap(cap: int):
    """The library's pinhole float32 render kernel compiled with at most ``cap`` registers."""
    from camkernels.kernels import points as kp

    if cap not in RENDER_CAPS:
        RENDER_CAPS[cap] = kp._make("pinhole", wp.float32, module=f"points_probe_render_cap{cap}",
                                    cuda_max_registers=cap)[1]
    return RENDER_CAPS[cap]


RENDER1_CAPS: dict = {}


def render1_cap(cap: int, lazy: bool = True):
    """The library's pinhole float32 ``RENDER1_PREPARED`` kernel compiled with at most ``cap``
    registers (lazy=False: ``RENDER1``, which reads every point's index from the order array)."""
    from camkernels.kernels import points as kp

    if (cap, lazy) not in RENDER1_CAPS:
        RENDER1_CAPS[cap, lazy] = kp._make("pinhole", wp.float32, simple=True, lazy=lazy,
                                           module=f"points_probe_render1_cap{cap}{'' if lazy else '_eager'}",
                                           cuda_max_registers=cap)[1]
    return RENDER1_CAPS[cap, lazy]


@wp.kernel(enable_backward=False)
def key64_order(p: wp.array2d(dtype=wp.float32), order: wp.array(dtype=wp.int32), M: wp.mat44d,
                f: wp.vec4d, w: int, h: int, keys: wp.array(dtype=wp.int64)):
    """key64 with the key's index read from an order array (a sorted cloud's original index)."""
    i = wp.tid()
    c = M * wp.vec4d(wp.float64(p[i, 0]), wp.float64(p[i, 1]), wp.float64(p[i, 2]), wp.float64(1.0))
    key64_at(c, f, w, h, order[i], keys)


@wp.kernel(enable_backward=False)
def key64_packed(p: wp.array(dtype=wp.vec4f), M: wp.mat44d, f: wp.vec4d, w: int, h: int,
                 keys: wp.array(dtype=wp.int64)):
    """key64 on records (x, y, z, index bits) read in one 16-byte load."""
    q = p[wp.tid()]
    c = M * wp.vec4d(wp.float64(q[0]), wp.float64(q[1]), wp.float64(q[2]), wp.float64(1.0))
    key64_at(c, f, w, h, wp.cast(q[3], wp.int32), keys)


@wp.kernel(enable_backward=False)
def pack(p: wp.array2d(dtype=wp.float32), order: wp.array(dtype=wp.int32), out: wp.array(dtype=wp.vec4f)):
    """Record i: (x, y, z, the bits of order[i])."""
    i = wp.tid()
    out[i] = wp.vec4f(p[i, 0], p[i, 1], p[i, 2], wp.cast(order[i], wp.float32))


@wp.kernel(enable_backward=False)
def key64_pre(p: wp.array2d(dtype=wp.float32), M: wp.mat44d, f: wp.vec4d, M32: wp.mat44f,
              f32: wp.vec4f, w: int, h: int, keys: wp.array(dtype=wp.int64)):
    """key64 behind a float32 pre-test: skip a point early when its float32 depth, less an error
    margin, is beyond the pixel's current depth and its float32 pixel is clear of the edges."""
    i = wp.tid()
    x = p[i, 0]
    y = p[i, 1]
    zz = p[i, 2]
    c32 = M32 * wp.vec4f(x, y, zz, wp.float32(1.0))
    z32 = c32[2]
    if z32 > wp.float32(0.0):
        iz32 = wp.float32(1.0) / z32
        u32 = f32[0] * (c32[0] * iz32) + f32[2]
        v32 = f32[1] * (c32[1] * iz32) + f32[3]
        m = wp.float32(1e-3)
        if u32 >= m and u32 < wp.float32(w) - m and v32 >= m and v32 < wp.float32(h) - m:
            cu = int(u32)
            cv = int(v32)
            fu = u32 - wp.float32(cu)
            fv = v32 - wp.float32(cv)
            if fu > m and fu < wp.float32(1.0) - m and fv > m and fv < wp.float32(1.0) - m:
                cur = keys[cv * w + cu]
                dcur = wp.cast(wp.int32(cur >> wp.int64(32)), wp.float32)
                if z32 * wp.float32(0.9999) > dcur:
                    return
    key64_at(M * wp.vec4d(wp.float64(x), wp.float64(y), wp.float64(zz), wp.float64(1.0)), f, w, h, i, keys)


@wp.func
def pixel32(M: wp.mat44f, f: wp.vec4f, w: int, h: int, x: wp.float32, y: wp.float32,
            z: wp.float32) -> wp.vec2i:
    """(pixel, depth bits) of a point in float32, pixel -1 when out of view."""
    c = M * wp.vec4f(x, y, z, wp.float32(1.0))
    d = c[2]
    pix = int(-1)
    if d > wp.float32(0.0):
        iz = wp.float32(1.0) / d
        u = f[0] * (c[0] * iz) + f[2]
        v = f[1] * (c[1] * iz) + f[3]
        if u >= wp.float32(0.0) and u < wp.float32(w) and v >= wp.float32(0.0) and v < wp.float32(h):
            pix = int(v) * w + int(u)
    return wp.vec2i(pix, wp.cast(d, wp.int32))


@wp.kernel(enable_backward=False)
def key32x4(p: wp.array2d(dtype=wp.float32), M: wp.mat44f, f: wp.vec4f, w: int, h: int,
            q: int, keys: wp.array(dtype=wp.int64)):
    """key32 with four points per thread (t + j q), all loads issued before the tests."""
    t = wp.tid()
    i1 = t + q
    i2 = t + 2 * q
    i3 = t + 3 * q
    n = p.shape[0]
    a0 = pixel32(M, f, w, h, p[t, 0], p[t, 1], p[t, 2])
    a1 = wp.vec2i(-1, 0)
    a2 = wp.vec2i(-1, 0)
    a3 = wp.vec2i(-1, 0)
    if i3 < n:
        a1 = pixel32(M, f, w, h, p[i1, 0], p[i1, 1], p[i1, 2])
        a2 = pixel32(M, f, w, h, p[i2, 0], p[i2, 1], p[i2, 2])
        a3 = pixel32(M, f, w, h, p[i3, 0], p[i3, 1], p[i3, 2])
    big = wp.int64(0x7FFFFFFFFFFFFFFF)
    c0 = big
    c1 = big
    c2 = big
    c3 = big
    if a0[0] >= 0:
        c0 = keys[a0[0]]
    if a1[0] >= 0:
        c1 = keys[a1[0]]
    if a2[0] >= 0:
        c2 = keys[a2[0]]
    if a3[0] >= 0:
        c3 = keys[a3[0]]
    k0 = wp.int64(a0[1]) * wp.int64(0x100000000) + wp.int64(t)
    k1 = wp.int64(a1[1]) * wp.int64(0x100000000) + wp.int64(i1)
    k2 = wp.int64(a2[1]) * wp.int64(0x100000000) + wp.int64(i2)
    k3 = wp.int64(a3[1]) * wp.int64(0x100000000) + wp.int64(i3)
    if a0[0] >= 0 and k0 < c0:
        wp.atomic_min(keys, a0[0], k0)
    if a1[0] >= 0 and k1 < c1:
        wp.atomic_min(keys, a1[0], k1)
    if a2[0] >= 0 and k2 < c2:
        wp.atomic_min(keys, a2[0], k2)
    if a3[0] >= 0 and k3 < c3:
        wp.atomic_min(keys, a3[0], k3)


TABLE = 16384  # tile bounds a block of key32_shared keeps in shared memory (64 KB)
BLOCK = 256


@wp.kernel(enable_backward=False)
def tile_max(keys: wp.array(dtype=wp.int64), w: int, h: int, sx: int, sy: int, cols: int,
             bound: wp.array(dtype=wp.int32)):
    """Largest depth word of tile t's keys."""
    t = wp.tid()
    ty = t / cols
    tx = t - ty * cols
    hi = wp.int32(-2147483648)
    for r in range(ty << sy, wp.min((ty + 1) << sy, h)):
        for c in range(tx << sx, wp.min((tx + 1) << sx, w)):
            hi = wp.max(hi, wp.int32(keys[r * w + c] >> wp.int64(32)))
    bound[t] = hi


@wp.kernel(enable_backward=False)
def key32_shared(p: wp.array2d(dtype=wp.float32), M: wp.mat44f, f: wp.vec4f, w: int, h: int,
                 p0: int, p1: int, blocks: int, sx: int, sy: int, cols: int,
                 bound: wp.array(dtype=wp.int32), keys: wp.array(dtype=wp.int64)):
    """key32 over points p0..p1 (grid-stride), behind the tile bounds held in shared memory."""
    b, lane = wp.tid()
    table = wp.tile_load(bound, shape=TABLE, storage="shared")
    i = p0 + b * BLOCK + lane
    while i < p1:
        c = M * wp.vec4f(p[i, 0], p[i, 1], p[i, 2], wp.float32(1.0))
        z = c[2]
        if z > wp.float32(0.0):
            iz = wp.float32(1.0) / z
            u = f[0] * (c[0] * iz) + f[2]
            v = f[1] * (c[1] * iz) + f[3]
            if u >= wp.float32(0.0) and u < wp.float32(w) and v >= wp.float32(0.0) and v < wp.float32(h):
                cu = int(u)
                cv = int(v)
                if wp.cast(z, wp.int32) <= table[(cv >> sy) * cols + (cu >> sx)]:
                    pix = cv * w + cu
                    k = key_of(z, i)
                    if k < keys[pix]:
                        wp.atomic_min(keys, pix, k)
        i += blocks * BLOCK


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--device", default="cuda:0")
    ap.add_argument("--n", type=int, default=100_000_000)
    ap.add_argument("--width", type=int, default=1920)
    ap.add_argument("--height", type=int, default=1080)
    ap.add_argument("--cloud", default="uniform", choices=["uniform", "scene"])
    ap.add_argument("--repeats", type=int, default=20)
    ap.add_argument("--warmup", type=int, default=3)
    ap.add_argument("--blocks", default="264,396,1056",
                    help="block counts of key32_shared (the H100 has 132 SMs)")
    ap.add_argument("--sorted", action="store_true",
                    help="also the cloud in prepare_points' Morton order (the minimal kernel and the library)")
    ap.add_argument("--caps", default="",
                    help="with --sorted: register caps of the library's render kernel to try (e.g. 32,40,48)")
    ap.add_argument("--render1-caps", default="",
                    help="with --sorted: register caps of the library's RENDER1 kernel to try "
                         "(e.g. 32,40), at each number of points a thread of --per")
    ap.add_argument("--per", default="",
                    help="points a thread (POINTS_PER_THREAD) to try in the library's renders, "
                         "e.g. 1,4,8 (default: the library's)")
    ap.add_argument("--only", help="run only the cases whose names contain one of these |-separated parts")
    ap.add_argument("--json")
    a = ap.parse_args(argv)
    wp.config.log_level = wp.LOG_WARNING
    wp.init()
    dev = str(wp.get_device(a.device))
    cam = scenes.default_cameras(a.width, a.height)["Pinhole"]
    X = cloud(a.n, a.cloud)
    Xd = wp.array(X, dtype=wp.float32, device=dev)
    M = np.eye(4)
    M[:3] = cam.linear_stage()
    K = cam.K
    f = np.array([K[0, 0], K[1, 1], K[0, 2], K[1, 2]])
    W, H = a.width, a.height
    keys = wp.empty(W * H, dtype=wp.int64, device=dev)
    flt = wp.zeros(1, dtype=wp.float32, device=dev)
    cnt = wp.zeros(1, dtype=wp.int32, device=dev)
    big = int(np.iinfo(np.int64).max)
    rows: list[dict] = []
    print({"device": wp.get_device(dev).name, "warp": wp.__version__, "argv": sys.argv[1:]}, flush=True)

    def sync():
        wp.synchronize_device(dev)

    def launch(kern, *inputs):
        return lambda: wp.launch(kern, dim=a.n, inputs=[Xd, *inputs], device=dev)

    def with_fill(run):
        def go():
            keys.fill_(big)
            run()
        return go

    M64, f64 = wp.mat44d(M), wp.vec4d(f)
    M32, f32 = wp.mat44f(M.astype(np.float32)), wp.vec4f(f.astype(np.float32))
    cases = [
        ("read (x+y+z)", launch(read, flt)),
        ("project64 (no keys)", launch(project64, M64, f64, W, H, cnt)),
        ("project32 (no keys)", launch(project32, M32, f32, W, H, cnt)),
        ("fill keys + key32", with_fill(launch(key32, M32, f32, W, H, keys))),
        ("fill keys + key32, 4 points a thread", with_fill(
            lambda: wp.launch(key32x4, dim=a.n // 4, inputs=[Xd, M32, f32, W, H, a.n // 4, keys],
                              device=dev))),
        ("fill keys + key64", with_fill(launch(key64, M64, f64, W, H, keys))),
        ("fill keys + key64 behind a float32 pre-test",
         with_fill(launch(key64_pre, M64, f64, M32, f32, W, H, keys))),
        ("camkernels render_points (depth+index)",
         lambda: ck.render_points(Xd, cam, W, H, device=dev, as_numpy=False)),
    ]
    if a.sorted:
        cam0 = ck.points.kernel_params(cam)
        no_cams = ck.points._camera_array((), dev, cam.kind)
        for cap in [int(c) for c in a.caps.split(",") if c]:
            cases.append((f"fill keys + the library's render kernel at {cap} registers (random order)",
                          with_fill(lambda cap=cap: wp.launch(
                              render_cap(cap), dim=a.n,
                              inputs=[Xd, ck.points._no_order(dev), cam0, no_cams, W, H, 1, 0.0, -np.inf,
                                      np.inf, 0, keys], device=dev))))
        dp = ck.prepare_points(Xd)
        what = "Morton order"
        cases += [
            (f"fill keys + key32 on the sorted xyz ({what})",
             with_fill(lambda p=dp.points: wp.launch(key32, dim=a.n, inputs=[p, M32, f32, W, H, keys],
                                                     device=dev))),
            (f"fill keys + key64 on the sorted xyz ({what})",
             with_fill(lambda p=dp.points: wp.launch(key64, dim=a.n, inputs=[p, M64, f64, W, H, keys],
                                                     device=dev))),
            (f"fill keys + key64 on the sorted xyz, index from the order array ({what})",
             with_fill(lambda p=dp.points, o=dp.order: wp.launch(
                 key64_order, dim=a.n, inputs=[p, o, M64, f64, W, H, keys], device=dev))),
        ]
        cases += [
            (f"fill keys + key64_order's projection, the library's draw() ({what})",
             with_fill(lambda d=dp: wp.launch(lib_draw, dim=a.n, inputs=[
                 d.points, d.order, M64, f64, W, H, 1, 0.0, -np.inf, np.inf, keys], device=dev))),
            (f"fill keys + the library's pinhole image(), key64_order's key ({what})",
             with_fill(lambda d=dp: wp.launch(lib_image, dim=a.n, inputs=[
                 d.points, d.order, cam0, W, H, keys], device=dev))),
        ]
        packed = wp.empty(a.n, dtype=wp.vec4f, device=dev)
        wp.launch(pack, dim=a.n, inputs=[dp.points, dp.order, packed], device=dev)
        cases += [
            (f"fill keys + key64 on packed (x, y, z, index) records ({what})",
             with_fill(lambda p=packed: wp.launch(key64_packed, dim=a.n, inputs=[p, M64, f64, W, H, keys],
                                                  device=dev))),
            (f"camkernels render_points(prepare_points(xyz)) ({what})",
             lambda d=dp: ck.render_points(d, cam, W, H, as_numpy=False)),
        ]
        for cap in [int(c) for c in a.caps.split(",") if c]:
            kern = render_cap(cap)
            cases.append((f"fill keys + the library's render kernel at {cap} registers ({what})",
                          with_fill(lambda d=dp, kern=kern: wp.launch(
                              kern, dim=a.n, inputs=[d.points, d.order, cam0, no_cams, W, H, 1, 0.0,
                                                     -np.inf, np.inf, 0, keys], device=dev))))
        for cap in [int(c) for c in a.render1_caps.split(",") if c]:
            for per in [int(p) for p in a.per.split(",") if p] or [ck.points.POINTS_PER_THREAD[
                    "cuda" if dev.startswith("cuda") else "cpu"]["prepared"]]:
                for lazy in (True, False):
                    cases.append((f"fill keys + RENDER1{'' if lazy else ' (every index read)'} at {cap} "
                                  f"registers, {per} points a thread ({what})",
                                  with_fill(lambda d=dp, kern=render1_cap(cap, lazy), per=per: wp.launch(
                                      kern, dim=-(-a.n // per), inputs=[
                                          d.points, d.order, cam0, W, H, -np.inf, np.inf, 0, a.n, per,
                                          keys], device=dev))))
        cases.append(("camkernels render_points, sorted xyz as an array (no order array)",
                      lambda p=dp.points: ck.render_points(p, cam, W, H, device=dev, as_numpy=False)))

    def runs_of(run, per):
        def go():
            saved = dict(ck.points.POINTS_PER_THREAD)
            ck.points.POINTS_PER_THREAD.update(cpu={"array": per, "prepared": per},
                                               cuda={"array": per, "prepared": per})
            try:
                run()
            finally:
                ck.points.POINTS_PER_THREAD.update(saved)
        return go

    pers = [int(p) for p in a.per.split(",") if p]
    if pers:
        cases = [(f"{name} [{p} points a thread]", runs_of(run, p)) if "render_points" in name
                 else (name, run) for name, run in cases for p in pers if p == pers[0] or
                 "render_points" in name]
    if a.only:
        cases = [c for c in cases if any(o in c[0] for o in a.only.split("|"))]
    sx, sy = 4, 3
    cols = -(-W >> sx)
    ntiles = cols * -(-H >> sy)
    bound = wp.full(TABLE, 2**31 - 1, dtype=wp.int32, device=dev)

    def rounds(blocks):
        def go():
            keys.fill_(big)
            p0, size = 0, 4 * W * H
            while p0 < a.n:
                p1 = min(a.n, p0 + size)
                if p0 == 0:
                    wp.launch(key32, dim=p1, inputs=[Xd, M32, f32, W, H, keys], device=dev)
                else:
                    wp.launch(tile_max, dim=ntiles, inputs=[keys, W, H, sx, sy, cols, bound], device=dev)
                    wp.launch_tiled(key32_shared, dim=[blocks], block_dim=BLOCK, device=dev,
                                    inputs=[Xd, M32, f32, W, H, p0, p1, blocks, sx, sy, cols, bound, keys])
                p0, size = p1, 2 * size
        return go

    if ntiles <= TABLE:
        with_fill(launch(key32, M32, f32, W, H, keys))()
        want = keys.numpy()
        for blocks in [int(x) for x in a.blocks.split(",") if x]:
            rounds(blocks)()
            same = bool((keys.numpy() == want).all())
            cases.append((f"rounds, bounds in shared memory, {blocks} blocks (same keys: {same})",
                          rounds(blocks)))
    for name, fn in cases:
        t = timed(fn, a.repeats, a.warmup, sync)
        extra = {}
        if dev.startswith("cuda"):  # the GPU time of the call's kernels (fill included), apart from host work
            ks = []
            for _ in range(a.repeats):
                with wp.ScopedTimer("k", cuda_filter=wp.TIMING_ALL, synchronize=True,
                                    print=False) as st:
                    fn()
                ks.append(sum(r.elapsed for r in st.timing_results))
            extra["kernels_ms"] = round(float(np.median(ks)), 4)
        report(rows, name, a.n, t, **extra)
    tmp = wp.empty_like(Xd)
    t = timed(lambda: wp.copy(tmp, Xd), a.repeats, a.warmup, sync)
    report(rows, "device copy of the xyz (floor)", a.n, t)
    if a.json:
        with open(a.json, "w") as fh:
            json.dump({"argv": sys.argv[1:], "rows": rows}, fh, indent=1)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
