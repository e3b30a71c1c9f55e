"""The Warp point kernels against the numpy reference on random and adversarial inputs, on every
available device: index buffers equal except where the reference marks a pixel ambiguous, depths
equal bit for bit there."""

import importlib.util
import itertools

import numpy as np
import pytest
import warp as wp
from hypothesis import given
from hypothesis import strategies as st

import camkernels as ck
from camkernels import reference
from camkernels import testing as ckt
from camkernels.kernels import points as kp

from _compare import assert_points_match as assert_matches_reference
from _impls import DEVICES
from _strategies import MODELS, cameras, scale_for

pytestmark = pytest.mark.skipif(not DEVICES, reason="no Warp device can compile kernels here")


def adversarial(rng, n, scale, dim=3):
    """A cloud mixing uniform points with the hard cases: NaN/Inf, huge coordinates, exact
    duplicates (depth ties) and points on the camera's principal plane."""
    X = rng.uniform(-scale, scale, (n, dim))
    if n >= 8:
        X[0] = np.nan
        X[1, 0] = np.inf
        X[2] = 1e30
        X[3] = -1e30
        X[4] = X[5]            # exact tie
        X[6:8] = X[8 % n]      # more ties
    return X


@pytest.mark.parametrize("device", DEVICES)
@pytest.mark.parametrize("model", MODELS)
@given(data=st.data())
def test_matches_reference(model, device, data):
    W, H = data.draw(st.integers(1, 24)), data.draw(st.integers(1, 24))
    cam = data.draw(cameras(model, W, H))
    rng = np.random.default_rng(data.draw(st.integers(0, 2**31 - 1)))
    n = data.draw(st.integers(0, 400))
    X = adversarial(rng, n, scale_for(cam), cam.world_dim)
    X = X.astype(data.draw(st.sampled_from([np.float32, np.float64])))
    radius = data.draw(st.sampled_from([0.0, 0.5, 1.0, 1.5]) | st.floats(0.0, 3.0))
    k = data.draw(st.integers(1, 8))
    near = data.draw(st.none() | st.floats(-5, 8))
    far = data.draw(st.none() | st.floats(0, 20))
    if near is not None and far is not None and near > far:
        near, far = far, near
    assert_matches_reference(X, cam, W, 1 if cam.world_dim == 2 else H, device, radius=radius,
                             k=k, near=near, far=far)


@pytest.mark.parametrize("device", DEVICES)
@pytest.mark.parametrize("model", MODELS)
def test_default_scene_every_model(model, device):
    cams = ck.scenes.default_cameras(48, 36)
    cam = cams[model]
    X = ck.scenes.default_points_2d(3000) if cam.world_dim == 2 else ck.scenes.default_points(30000)
    h = None if cam.world_dim == 2 else 36
    for kw in ({}, {"k": 4}, {"radius": 1.3, "k": 2}):
        got, want, amb = assert_matches_reference(X, cam, 48, h, device, **kw)
        assert (want.index >= 0).any() or model == "Orthographic"
        assert amb.mean() < 0.01


@pytest.mark.parametrize("device", DEVICES)
def test_points_on_pixel_edges_and_borders(device):
    # integer and half-integer projections, exactly representable: both implementations decide
    # them the same way, and the reference's goldens say how
    cam = ck.Orthographic(principal_point=(0.0, 0.0))
    g = np.arange(-1, 9, 0.5)
    X = np.array([[x, y, 1.0 + 0.001 * i] for i, (x, y) in enumerate((x, y) for x in g for y in g)])
    got = ck.render_points(X, cam, 8, 8, device=device, k=3)
    want = reference.render_points(X, cam, 8, 8, k=3)
    np.testing.assert_array_equal(got.index, want.index)
    # the pixel (c, r) holds exactly the points with floor(x) == c and floor(y) == r
    first = got.index[..., 0]
    for r in range(8):
        for c in range(8):
            i = first[r, c]
            assert np.floor(X[i, 0]) == c and np.floor(X[i, 1]) == r
    got = ck.render_points(X, cam, 8, 8, device=device, radius=1.0, k=8)
    np.testing.assert_array_equal(got.index, reference.render_points(X, cam, 8, 8, radius=1.0, k=8).index)


@pytest.mark.parametrize("device", DEVICES)
def test_a_million_points_in_one_pixel(device):
    n = 1_000_000
    rng = np.random.default_rng(3)
    z = rng.integers(1, 1000, n).astype(np.float32)  # heavy exact ties
    X = np.zeros((n, 3), np.float32)
    X[:, 2] = z
    cam = ck.Orthographic(principal_point=(1.5, 1.5))
    got = ck.render_points(X, cam, 3, 3, device=device, k=8)
    want = np.lexsort((np.arange(n), z))[:8]
    assert got.index[1, 1].tolist() == want.tolist()
    assert (got.index[got.index[..., 0] < 0] == -1).all()
    assert (got.index >= 0).sum() == 8
    got1 = ck.render_points(X, cam, 3, 3, device=device)
    assert got1.index[1, 1] == want[0]


@pytest.mark.parametrize("device", DEVICES)
def test_no_write_outside_the_buffers(device):
    """Launch the render kernel on a view into a larger canary-filled buffer with points aimed at
    every border, huge splats and k up to 8: the canaries survive."""
    W, H, pad = 7, 5, 64
    cam = ck.Pinhole.from_intrinsics(f=3.0, cx=3.5, cy=2.5)
    rng = np.random.default_rng(4)
    X = np.column_stack([rng.uniform(-4, 4, 5000), rng.uniform(-4, 4, 5000), rng.uniform(0.5, 2, 5000)])
    X[:8] = [[-3.5, 0, 1], [3.5, 0, 1], [0, -2.5, 1], [0, 2.5, 1],
             [1e30, 1e30, 1], [-1e30, 1e30, 1], [np.nan, 0, 1], [0, 0, 1e-300]]
    from camkernels.kernels import cameras as kc
    for k in (1, 3, 8):
        for radius in (0.0, 1.0, 4.0, 50.0):
            n_slots = W * H * k
            big = wp.full(n_slots + 2 * pad, 12345, dtype=wp.int64, device=device)
            keys = big[pad:pad + n_slots]
            keys.fill_(int(np.iinfo(np.int64).max))
            cams = wp.empty(0, dtype=kc.pinhole.Params, device=device)
            pts = wp.array(X, dtype=wp.float64, device=device)
            # RENDER, then (k = 1, radius 0) RENDER1 with runs of 1, 3 and 8 points a thread,
            # in one launch and in two ranges (t0 > 0): the same keys as RENDER
            runs = [None] + ([1, 3, 8] if k == 1 and radius == 0.0 else [])
            for order in (np.zeros(0, np.int32), np.arange(len(X), dtype=np.int32)[::-1]):
                perm = wp.array(order, dtype=wp.int32, device=device)
                first = None
                for per, cut in itertools.product(runs, (0, 1777)):
                    if per is None and cut:
                        continue
                    keys.fill_(int(np.iinfo(np.int64).max))
                    if per is None:
                        wp.launch(kp.RENDER["pinhole", wp.float64], dim=len(X),
                                  inputs=[pts, perm, kc.pinhole.params(cam), cams, W, H, k, radius,
                                          -np.inf, np.inf, 0, keys], device=device)
                    for a, b in ([] if per is None else [(0, cut), (cut, len(X))] if cut else [(0, len(X))]):
                        for family in (kp.RENDER1, kp.RENDER1_PREPARED):
                            wp.launch(family["pinhole", wp.float64], dim=-(-(b - a) // per),
                                      inputs=[pts, perm, kc.pinhole.params(cam), W, H, -np.inf, np.inf,
                                              a, b, per, keys], device=device)
                    big_np = big.numpy()
                    assert (big_np[:pad] == 12345).all() and (big_np[pad + n_slots:] == 12345).all()
                    if first is None:
                        first = keys.numpy()
                        assert (first != np.iinfo(np.int64).max).any()
                    else:
                        np.testing.assert_array_equal(keys.numpy(), first)


@pytest.mark.parametrize("device", DEVICES)
def test_runs_of_points_near_the_int32_limit(device):
    """RENDER1's run of a thread ends at ``end`` without int32 overflow: the last points of a
    launch range ending at 2^31 - 1 (one point repeated by a zero row stride) are drawn."""
    from camkernels.kernels import cameras as kc

    cam = ck.Pinhole.from_intrinsics(f=3.0, cx=3.5, cy=2.5)
    base = wp.array(np.array([[0.0, 0.0, 1.0]]), dtype=wp.float64, device=device)
    n = 2**31 - 1
    pts = wp.array(ptr=base.ptr, dtype=wp.float64, shape=(n, 3), strides=(0, 8), device=device)
    keys = kp.empty_keys(35, device)
    for (t0, per), family in itertools.product(((n - 1, 1), (n - 1, 2), (n - 1, 4), (n - 3, 4), (n - 5, 4),
                                                (n - 7, 3)), (kp.RENDER1, kp.RENDER1_PREPARED)):
        keys.fill_(int(np.iinfo(np.int64).max))
        wp.launch(family["pinhole", wp.float64], dim=-(-(n - t0) // per),
                  inputs=[pts, wp.empty(0, dtype=wp.int32, device=device), kc.pinhole.params(cam), 7,
                          5, -np.inf, np.inf, t0, n, per, keys], device=device)
        drawn = keys.numpy()[keys.numpy() != np.iinfo(np.int64).max]
        assert (drawn & 0xFFFFFFFF).tolist() == [t0], (t0, per)  # the lowest index of the pixel


@pytest.mark.parametrize("device", DEVICES)
@pytest.mark.parametrize("model", ["Pinhole", "AffineCamera", "LinearPushbroom", "LineCamera"])
def test_chunks_and_batches_equal_a_single_pass(model, device):
    cams = ck.scenes.default_cameras(32, 24)
    cam = cams[model]
    if cam.world_dim == 2:
        X, h = ck.scenes.default_points_2d(5000), None
    else:
        X, h = ck.scenes.default_points(20000), 24
    X = np.vstack([X, X[:500]])  # duplicates across chunks: ties must go to the lower index
    for kw in ({}, {"k": 5, "radius": 1.2}):
        one = ck.render_points(X, cam, 32, h, device=device, **kw)
        for chunk in (1000, 7777):
            part = ck.render_points(X, cam, 32, h, device=device, chunk_size=chunk, **kw)
            np.testing.assert_array_equal(part.index, one.index)
            np.testing.assert_array_equal(part.depth, one.depth)
        other = type(cam)(cam.matrix()) if hasattr(cam, "P") else cam
        batch = ck.render_points(X, [cam, other, cam], 32, h, device=device, chunk_size=6000, **kw)
        assert batch.index.shape == (3,) + one.index.shape
        for i in range(3):
            np.testing.assert_array_equal(batch.index[i], ck.render_points(
                X, [cam, other, cam][i], 32, h, device=device, **kw).index)


@pytest.mark.parametrize("device", DEVICES)
def test_empty_cloud_and_single_point(device):
    cam = ck.Pinhole.from_intrinsics(f=2, cx=2.5, cy=2.5)
    for X in (np.zeros((0, 3)), np.zeros((0, 3), np.float32)):
        res = ck.render_points(X, cam, 5, 5, device=device, k=3)
        assert res.index.shape == (5, 5, 3) and (res.index == -1).all() and np.isposinf(res.depth).all()
        pr = ck.project_points(X, cam, device=device)
        assert pr.uv.shape == (0, 2) and pr.valid.shape == (0,)
    res = ck.render_points(np.array([[0, 0, 1.0]]), cam, 5, 5, device=device)
    assert res.index[2, 2] == 0 and (res.index >= 0).sum() == 1


@pytest.mark.parametrize("device", DEVICES)
def test_negative_depths_order_correctly(device):
    cam = ck.Orthographic(principal_point=(0.5, 0.5))
    z = np.array([3.0, -1e-30, -2.5, 0.0, -0.0, -1e30, 1e-40, -7.25, 2.5, -np.float32(1e-45)])
    X = np.column_stack([np.zeros_like(z), np.zeros_like(z), z])
    res = ck.render_points(X, cam, 1, 1, device=device, k=len(z))
    d32 = z.astype(np.float32) + np.float32(0)
    want = np.lexsort((np.arange(len(z)), d32))
    assert res.index[0, 0].tolist() == want.tolist()
    np.testing.assert_array_equal(res.depth[0, 0], d32[want])


@pytest.mark.parametrize("device", DEVICES)
@pytest.mark.parametrize("model", MODELS)
def test_project_points_matches_camera_project(model, device):
    cam = ck.scenes.default_cameras(64, 48)[model]
    rng = np.random.default_rng(5)
    X = adversarial(rng, 2000, 3.0, cam.world_dim)
    got = ck.project_points(X, cam, device=device, near=-1.0, far=4.0)
    want = cam.project(X, near=-1.0, far=4.0)
    # the kernels evaluate the numpy expressions in the same order without FMA: bit-equal float64
    np.testing.assert_array_equal(got.valid, want.valid)
    np.testing.assert_array_equal(got.uv, want.uv)
    np.testing.assert_array_equal(got.depth, want.depth)
    assert got.uv.shape == want.uv.shape and got.uv.dtype == np.float64
    batch = ck.project_points(X, [cam, cam], device=device)
    assert batch.depth.shape == (2, len(X))


@pytest.mark.parametrize("device", DEVICES)
def test_input_types_and_warp_outputs(device):
    cam = ck.Pinhole.from_intrinsics(f=20, cx=8, cy=6, t=[0, 0, 3])
    X = np.random.default_rng(6).uniform(-1, 1, (3000, 3))
    want = ck.render_points(X, cam, 16, 12, device=device, k=2)
    for inp in (X.astype(np.float32), wp.array(X, dtype=wp.float64, device=device),
                wp.array(X.astype(np.float32), dtype=wp.vec3f, device=device),
                np.asfortranarray(X), X[::1].tolist()):
        x32 = isinstance(inp, np.ndarray) and inp.dtype == np.float32
        got = ck.render_points(inp, cam, 16, 12, device=device, k=2)
        if not x32 and not (isinstance(inp, wp.array) and inp.dtype == wp.vec3f):
            np.testing.assert_array_equal(got.index, want.index)
        else:
            np.testing.assert_array_equal(got.index, ck.render_points(
                X.astype(np.float32), cam, 16, 12, device=device, k=2).index)
    out = ck.render_points(X, cam, 16, 12, device=device, k=2, as_numpy=False)
    assert isinstance(out.index, wp.array) and out.index.shape == (12, 16, 2)
    assert str(out.index.device) == device
    np.testing.assert_array_equal(out.index.numpy(), want.index)
    pr = ck.project_points(wp.array(X, dtype=wp.float64, device=device), cam, as_numpy=False)
    assert isinstance(pr.uv, wp.array) and pr.uv.shape == (3000, 2)


class _DLPackOnly:
    """A tensor seen only through the DLPack protocol (as torch, JAX or CuPy tensors are)."""

    def __init__(self, a):
        self._a = a

    def __dlpack__(self, **kw):
        return self._a.__dlpack__(**kw)

    def __dlpack_device__(self):
        return self._a.__dlpack_device__()


@pytest.mark.parametrize("device", DEVICES)
def test_dlpack_tensors_are_shared(device):
    cam = ck.Pinhole.from_intrinsics(f=20, cx=8, cy=6, t=[0, 0, 3])
    X = np.random.default_rng(7).uniform(-1, 1, (3000, 3)).astype(np.float32)
    want = ck.render_points(X, cam, 16, 12, device=device, k=2).index
    src = wp.array(X, dtype=wp.float32, device=device)
    got = ck.render_points(_DLPackOnly(src), cam, 16, 12, device=device, k=2)
    np.testing.assert_array_equal(got.index, want)
    view = ckt.arrays.points_input(_DLPackOnly(src), 3)
    assert view.ptr == src.ptr  # zero-copy
    if importlib.util.find_spec("torch") is not None:  # torch, where installed (the GPU machine)
        import torch

        if device == "cpu" or torch.cuda.is_available():
            t = torch.from_numpy(X).to("cuda" if device.startswith("cuda") else "cpu")
            np.testing.assert_array_equal(ck.render_points(t, cam, 16, 12, k=2).index, want)
            tv = ckt.arrays.points_input(t, 3)
            assert tv.ptr == t.data_ptr() and str(tv.device) == device  # zero-copy
            # a half tensor: converted exactly, the float16 values' buffers
            half = X.astype(np.float16)
            want16 = ck.render_points(half.astype(np.float32), cam, 16, 12, device=device, k=2).index
            th = torch.from_numpy(half).to(t.device)
            np.testing.assert_array_equal(ck.render_points(th, cam, 16, 12, k=2).index, want16)


@pytest.mark.parametrize("device", DEVICES)
def test_repeated_runs_are_identical(device):
    cam = ck.scenes.default_cameras(64, 48)["Pinhole"]
    X = ck.scenes.default_points(100_000)
    X = np.vstack([X, X])  # every depth tied twice
    runs = [ck.render_points(X, cam, 64, 48, device=device, k=3, radius=1.5) for _ in range(3)]
    for r in runs[1:]:
        np.testing.assert_array_equal(r.index, runs[0].index)
        np.testing.assert_array_equal(r.depth.view(np.uint32), runs[0].depth.view(np.uint32))


def test_devices_agree_bit_for_bit():
    """Every available device gives the same buffers, bit for bit (cpu and cuda:0 on a GPU
    machine), and they equal the reference on its unambiguous pixels."""
    cams = ck.scenes.default_cameras(96, 72)
    X3, X2 = ck.scenes.default_points(200_000), ck.scenes.default_points_2d(20_000)
    for name, cam in cams.items():
        X, h = (X2, None) if cam.world_dim == 2 else (X3, 72)
        for kw in ({}, {"k": 4, "radius": 1.5}):
            first = assert_matches_reference(X, cam, 96, h, DEVICES[0], **kw)[0]
            for dev in DEVICES[1:]:
                b = ck.render_points(X, cam, 96, h, device=dev, **kw)
                np.testing.assert_array_equal(b.index, first.index, err_msg=f"{name} {dev}")
                np.testing.assert_array_equal(b.depth.view(np.uint32), first.depth.view(np.uint32))
                dp = ck.prepare_points(X, dim=cam.world_dim, device=dev)
                c = ck.render_points(dp, cam, 96, h, **kw)
                assert c.index.tobytes() == first.index.tobytes(), f"{name} {dev} prepared"
                assert c.depth.tobytes() == first.depth.tobytes()


@pytest.mark.parametrize("device", DEVICES)
@pytest.mark.parametrize("model", ["Pinhole", "AffineCamera", "LinearPushbroom", "LineCamera"])
def test_prepared_points_give_the_array_results(model, device, monkeypatch):
    """A DevicePoints (points sorted by Morton code, original indices kept) renders and projects
    exactly as its array: batches, chunks, runs of points a thread, k, radius, ties, non-finite
    points."""
    cam = ck.scenes.default_cameras(32, 24)[model]
    dim = cam.world_dim
    X = ck.scenes.default_points_2d(4000) if dim == 2 else ck.scenes.default_points(20000)
    X = np.vstack([X, X[:700]])  # exact ties between far-apart indices
    X[5] = np.nan
    X[9, 0] = np.inf
    h = None if dim == 2 else 24
    dp = ck.prepare_points(X.astype(np.float32), dim=dim, device=device)
    assert isinstance(dp, ck.DevicePoints) and dp.n == len(X) and dp.points.dtype == wp.float32
    order = dp.order.numpy()
    assert sorted(order.tolist()) == list(range(len(X)))  # a permutation
    assert set(order[-2:].tolist()) == {5, 9}  # non-finite points last
    np.testing.assert_array_equal(dp.points.numpy(), X.astype(np.float32)[order])
    assert (np.diff(order) != 1).mean() > 0.5  # really reordered
    X32 = X.astype(np.float32)
    other = ck.scenes.default_cameras(40, 30)[model]  # other intrinsics, same model
    for kw in ({}, {"k": 5, "radius": 1.2}, {"near": 0.5, "far": 3.0}):
        for kind in ("cpu", "cuda"):
            monkeypatch.setitem(ck.points.POINTS_PER_THREAD, kind, {"array": 1, "prepared": 1})
        want = ck.render_points(X32, cam, 32, h, device=device, **kw)
        for chunk, per in ((None, 1), (3001, 1), (None, 3), (3001, 16), (None, 4)):  # points a thread
            for kind in ("cpu", "cuda"):
                monkeypatch.setitem(ck.points.POINTS_PER_THREAD, kind, {"array": per, "prepared": per})
            got = ck.render_points(dp, cam, 32, h, chunk_size=chunk, **kw)
            assert got.index.tobytes() == want.index.tobytes()
            assert got.depth.tobytes() == want.depth.tobytes()
            arr = ck.render_points(X32, cam, 32, h, device=device, chunk_size=chunk, **kw)
            assert arr.index.tobytes() == want.index.tobytes()
            assert arr.depth.tobytes() == want.depth.tobytes()
        batch = ck.render_points(dp, [cam, other], 32, h, **kw)
        wb = ck.render_points(X32, [cam, other], 32, h, device=device, **kw)
        assert batch.index.tobytes() == wb.index.tobytes() and batch.depth.tobytes() == wb.depth.tobytes()
        assert batch.index[0].tobytes() != batch.index[1].tobytes()  # two different cameras
    a = ck.project_points(dp, [cam, other], near=0.0, far=5.0)
    b = ck.project_points(X32, [cam, other], device=device, near=0.0, far=5.0)
    for f in ("uv", "depth", "valid"):
        assert getattr(a, f).tobytes() == getattr(b, f).tobytes()
    for zero in (np.zeros((0, dim)), wp.empty((0, dim), dtype=wp.float32, device=device)):
        empty = ck.prepare_points(zero, dim=dim, device=device)
        assert empty.n == 0 and (ck.render_points(empty, cam, 32, h).index == -1).all()
        assert ck.project_points(empty, cam).depth.shape == (0,)


@pytest.mark.parametrize("device", DEVICES)
def test_prepared_depth_ties_in_one_run_go_to_the_lower_index(device, monkeypatch):
    """Two points of one pixel at one depth, the higher index first in Morton order: a thread's
    run meets the lower index second and must still keep it (the index is read on ties)."""
    cam = ck.Orthographic(principal_point=(0.0, 0.0))  # pixel (c, r) covers [c, c + 1) x [r, r + 1)
    n = 40
    cx = 3.0 * np.arange(n) % 60 + 0.5
    cy = 3.0 * (3 * np.arange(n) // 60) + 0.5
    X = np.zeros((2 * n, 3))
    X[0::2] = np.column_stack([cx + 0.25, cy, np.full(n, 2.0)])  # index 2k: the larger x
    X[1::2] = np.column_stack([cx - 0.25, cy, np.full(n, 2.0)])  # index 2k + 1, sorted first
    dp = ck.prepare_points(X.astype(np.float32), device=device)
    order = dp.order.numpy().tolist()
    pos = {j: p for p, j in enumerate(order)}
    assert all(pos[2 * k + 1] + 1 == pos[2 * k] for k in range(n))  # consecutive, higher index first
    want = reference.render_points(X.astype(np.float32), cam, 60, 6)
    assert set(want.index[want.index >= 0].tolist()) == set(range(0, 2 * n, 2))
    for per in (2, 4, 16):
        for kind in ("cpu", "cuda"):
            monkeypatch.setitem(ck.points.POINTS_PER_THREAD, kind, {"array": per, "prepared": per})
        got = ck.render_points(dp, cam, 60, 6)
        assert got.index.tobytes() == want.index.tobytes(), per


@pytest.mark.parametrize("device", DEVICES)
def test_non_finite_and_overflowing_depths_inside_the_image(device):
    """Points that land in the image with a NaN, infinite or beyond-float32 depth are never drawn,
    whatever near and far (infinite included); -0.0 draws as +0.0; arrays and prepared clouds alike."""
    cam = ck.Orthographic(principal_point=(1.5, 1.5))
    z = np.array([np.nan, np.inf, -np.inf, 1e39, -1e39, 3.4028236e38, -3.4028236e38, -0.0, 2.0,
                  1e-320, -1e-320, 3.4028235e38])
    X = np.column_stack([np.zeros_like(z), np.zeros_like(z), z])
    X = np.vstack([X, [[np.nan, 0.0, 1.0], [np.inf, 0.0, 1.0], [0.0, -np.inf, 1.0]]])
    for near, far in ((None, None), (-np.inf, np.inf), (-np.inf, -np.inf), (np.inf, np.inf),
                      (-0.0, 0.0), (0.0, np.inf)):
        for kw in ({}, {"k": 20}, {"radius": 0.6, "k": 3}):
            want = reference.render_points(X, cam, 3, 3, near=near, far=far, **kw)
            for pts in (X, ck.prepare_points(X, device=device)):
                got = ck.render_points(pts, cam, 3, 3, device=None if isinstance(pts, ck.DevicePoints)
                                       else device, near=near, far=far, **kw)
                assert got.index.tobytes() == want.index.tobytes(), (near, far, kw)
                assert got.depth.tobytes() == want.depth.tobytes()
            drawn = set(want.index[want.index >= 0].tolist())
            assert not drawn & {0, 1, 2, 3, 4, 12, 13, 14}  # never the non-finite or overflowing ones


@pytest.mark.parametrize("device", DEVICES)
def test_prepared_grid_edge_cases_and_cpu_ranges(device, monkeypatch):
    """The Morton grid of all-NaN, identical, huge and single-point clouds; on the CPU a cloud big
    enough for several threads' ranges (the sorting kernels' offsets, project_points' order slices)."""
    cam = ck.scenes.default_cameras(24, 18)["Pinhole"]
    rng = np.random.default_rng(11)
    clouds = [np.full((50, 3), np.nan), np.tile([[0.1, 0.2, 2.0]], (60, 1)),
              rng.uniform(-1, 1, (80, 3)) * 1e308, np.array([[0.0, 0.0, 2.0]]),
              ck.scenes.default_points(70000)]
    monkeypatch.setenv("CAMKERNELS_CPU_THREADS", "3")
    import warnings
    for X in clouds:
        with warnings.catch_warnings():
            warnings.simplefilter("error")  # no overflow warnings from the grid
            dp = ck.prepare_points(X, device=device)
        assert sorted(dp.order.numpy().tolist()) == list(range(len(X)))
        for kw in ({}, {"k": 2, "radius": 1.0}):
            a = ck.render_points(dp, cam, 24, 18, **kw)
            b = ck.render_points(X, cam, 24, 18, device=device, **kw)
            assert a.index.tobytes() == b.index.tobytes() and a.depth.tobytes() == b.depth.tobytes()
        pa, pb = ck.project_points(dp, cam), ck.project_points(X, cam, device=device)
        assert pa.uv.tobytes() == pb.uv.tobytes() and pa.valid.tobytes() == pb.valid.tobytes()
    with pytest.raises(AttributeError):
        dp.order = dp.order  # read-only: the kernels trust it


def test_prepared_points_bad_arguments():
    pin = ck.Pinhole.from_intrinsics(f=1)
    with pytest.raises(ValueError, match=r"points must have shape \(N, 3\)"):
        ck.prepare_points(np.zeros((4, 2)))
    with pytest.raises(ValueError, match="dim must be 2 or 3"):
        ck.prepare_points(np.zeros((4, 3)), dim=4)
    dp = ck.prepare_points(np.zeros((4, 3)), device=DEVICES[0])
    with pytest.raises(TypeError, match="already a DevicePoints"):
        ck.prepare_points(dp)
    with pytest.raises(ValueError, match="needs 2D points"):
        ck.render_points(dp, ck.scenes.default_cameras(4, 4)["LineCamera"], 4, None)
    with pytest.raises(ValueError, match="device must be a Warp device"):
        ck.render_points(dp, pin, 4, 4, device="tpu:3")
    for dev in DEVICES[1:]:  # a GPU machine: the cloud lives on DEVICES[0]
        with pytest.raises(ValueError, match="differs from the DevicePoints"):
            ck.render_points(dp, pin, 4, 4, device=dev)


@pytest.mark.parametrize("bad, exc, match", [
    (dict(chunk_size=0), ValueError, "chunk_size must be >= 1"),
    (dict(device="tpu:3"), ValueError, "device must be a Warp device"),
    (dict(points="x"), TypeError, "points must be a numpy array, a Warp array or a DLPack"),
    (dict(points=np.zeros((4, 3), np.int64)), TypeError, "floating-point"),
    (dict(width=4096, height=4096, k=64, camera=[ck.Pinhole.from_intrinsics(f=1)] * 3), ValueError,
     "slots"),
    (dict(as_numpy="no"), TypeError, "as_numpy must be a bool"),
])
def test_api_bad_arguments(bad, exc, match):
    args = dict(points=np.zeros((4, 3)), camera=ck.Pinhole.from_intrinsics(f=1), width=4, height=4)
    args.update(bad)
    with pytest.raises(exc, match=match):
        ck.render_points(args.pop("points"), args.pop("camera"), args.pop("width"), args.pop("height"),
                         **args)
    if "points" in bad or "as_numpy" in bad:
        with pytest.raises(exc, match=match):
            ck.project_points(bad.get("points", np.zeros((4, 3))), ck.Pinhole.from_intrinsics(f=1),
                              as_numpy=bad.get("as_numpy", True))


# Warp keeps shapes and byte strides as int32 (warp/native/array.h): what camkernels hands to a
# kernel or returns must fit, whatever the cloud and batch sizes.


def _zero_stride(row, n, device):
    """An (n, len(row)) float64 Warp array repeating one row (row stride 0: no memory)."""
    base = wp.array(np.asarray([row], np.float64), dtype=wp.float64, device=device)
    pts = wp.array(ptr=base.ptr, dtype=wp.float64, shape=(n, len(row)), strides=(0, 8), device=device)
    pts._ref = base
    return pts


def test_int32_stride_rule():
    assert ckt.arrays.fits((2, 2**27 - 1, 2), 8) and not ckt.arrays.fits((2, 2**27, 2), 8)
    assert ckt.arrays.fits((2**31 - 1,), 8) and not ckt.arrays.fits((2**31,), 1)
    assert not ckt.per_camera(2, 2**27 - 1, 2) and ckt.per_camera(2, 2**27, 2)
    assert not ckt.per_camera(2, 2**28 - 1, 1) and ckt.per_camera(2, 2**28, 1)
    assert ckt.per_camera(1, 2**27, 2)  # (1, N, 2): its leading stride too
    with pytest.raises(ValueError, match=r"strides .*2\*\*31 bytes.*as_numpy=True"):
        ckt.arrays.check_output((2, 2**14, 2**14), 8, "render_points")


@pytest.mark.parametrize("device", DEVICES)
def test_project_points_batch_beyond_int32_strides(device):
    """A batch of one camera, N = 2^27 + 8 points (a zero-stride cloud): its (1, N, 2) float64 uv
    would have a leading stride of 2^31 + 128 bytes, which Warp cannot hold. numpy results come
    camera by camera and equal camera.project at every row (the points a zero-stride Warp array,
    compared a slice at a time, so the test's memory is the 3.4 GB of the results); Warp results
    refuse the batch before
    any work. (Several cameras on the per-camera path: test_per_camera_projection_and_warp_output_checks,
    with the stride limit lowered.)"""
    n = 2**27 + 8
    row = np.array([[0.1, -0.2, 2.0]], np.float32)
    pts = _zero_stride(row[0], n, device)  # no copy: a Warp array of N rows
    c1 = ck.Pinhole.from_intrinsics(f=10, cx=8, cy=6)
    c2 = ck.Pinhole.from_intrinsics(f=20, cx=4, cy=3, t=[0.5, 0, 1])
    assert ckt.per_camera(1, n, 2)
    pr = ck.project_points(pts, [c2], device=device, near=0.0, far=5.0)
    assert pr.uv.shape == (1, n, 2) and pr.depth.shape == (1, n) and pr.valid.shape == (1, n)
    want = c2.project(row, near=0.0, far=5.0)
    assert want.valid[0]
    for r in (0, 1, 2**26, n - 2, n - 1):
        assert pr.uv[0, r].tolist() == want.uv[0].tolist(), r
        assert pr.depth[0, r] == want.depth[0] and pr.valid[0, r], r
    step = 1 << 22
    for a in range(0, n, step):
        assert (pr.uv[0, a:a + step] == want.uv[0]).all(), a
        assert (pr.depth[0, a:a + step] == want.depth[0]).all() and pr.valid[0, a:a + step].all(), a
    del pr
    with pytest.raises(ValueError, match=r"2 cameras x 134217736 points.*as_numpy=True"):
        ck.project_points(pts, [c1, c2], as_numpy=False)
    with pytest.raises(ValueError, match="as_numpy=True"):
        ck.project_points(pts, [c2], as_numpy=False)  # (1, N, 2) too: the camera alone instead
    # (the camera alone gives (N, 2) Warp arrays through the same per-camera launch:
    # test_per_camera_projection_and_warp_output_checks)


@pytest.mark.parametrize("device", DEVICES)
@pytest.mark.parametrize("model", ["Pinhole", "LinearPushbroom", "LineCamera"])
def test_per_camera_projection_and_warp_output_checks(model, device, monkeypatch):
    """With Warp's stride limit lowered to 4 KiB, project_points takes the per-camera path (numpy
    results, arrays and prepared clouds, several CPU ranges) and gives the batch's results bit for
    bit; Warp results that would exceed the limit raise ValueError, in project_points and
    render_points, before any work."""
    cam = ck.scenes.default_cameras(32, 24)[model]
    other = ck.scenes.default_cameras(40, 30)[model]
    dim = cam.world_dim
    X = ck.scenes.default_points_2d(70000) if dim == 2 else ck.scenes.default_points(70000)
    X = adversarial(np.random.default_rng(12), 70000, 3.0, dim) * 0.5 + X
    cams = [cam, other, cam]
    want = ck.project_points(X, cams, device=device, near=0.5, far=4.0)
    h = None if dim == 2 else 24
    want_r = ck.render_points(X, [cam, other], 32, h, device=device, k=2)
    dp = ck.prepare_points(X, dim=dim, device=device)
    monkeypatch.setattr(ckt.arrays, "MAX_STRIDE", 4096)
    monkeypatch.setenv("CAMKERNELS_CPU_THREADS", "3")
    assert ckt.per_camera(3, len(X), 2) and ckt.per_camera(1, len(X), 1)
    for pts in (X, dp):
        got = ck.project_points(pts, cams, device=None if pts is dp else device, near=0.5, far=4.0)
        for f in ("uv", "depth", "valid"):
            assert getattr(got, f).shape == getattr(want, f).shape
            assert getattr(got, f).tobytes() == getattr(want, f).tobytes(), f
            assert not getattr(got, f).flags.writeable
        with pytest.raises(ValueError, match="project_points: 3 cameras x 70000 points"):
            ck.project_points(pts, cams, device=None if pts is dp else device, as_numpy=False)
        one = ck.project_points(pts, other, device=None if pts is dp else device, near=0.5, far=4.0,
                                as_numpy=False)
        assert isinstance(one.uv, wp.array) and one.uv.shape == want.uv.shape[1:]
        assert one.uv.numpy().tobytes() == want.uv[1].tobytes()
        assert one.depth.numpy().tobytes() == want.depth[1].tobytes()
        assert one.valid.numpy().tobytes() == want.valid[1].tobytes()
    # render_points: refused before any work as Warp arrays, right as numpy (the line camera's
    # (2, 32, 2) index has a leading stride of 512 bytes)
    monkeypatch.setattr(ckt.arrays, "MAX_STRIDE", 256)
    with pytest.raises(ValueError, match="render_points: a Warp array of shape"):
        ck.render_points(X, [cam, other], 32, h, device=device, k=2, as_numpy=False)
    got_r = ck.render_points(X, [cam, other], 32, h, device=device, k=2)
    assert got_r.index.tobytes() == want_r.index.tobytes() and got_r.depth.tobytes() == want_r.depth.tobytes()


def test_render_points_batch_beyond_int32_strides_raises():
    """Two cameras at 16384 x 16384: the (2, H, W) int64 index would have a leading stride of
    2^31 bytes. as_numpy=False raises before allocating anything (the numpy path converts the
    flat buffers, then reshapes in numpy)."""
    cam = ck.Orthographic(principal_point=(0.0, 0.0))
    X = np.array([[0.5, 0.5, 1.0], [5.5, 7.5, 2.0]])
    with pytest.raises(ValueError, match=r"\(2, 16384, 16384\).*2147483648.*as_numpy=True"):
        ck.render_points(X, [cam, cam], 16384, 16384, device=DEVICES[0], as_numpy=False)
    with pytest.raises(ValueError, match=r"\(2, 8192, 8192, 4\)"):
        ck.render_points(X, [cam, cam], 8192, 8192, k=4, device=DEVICES[0], as_numpy=False)
    # a batch whose strides fit stays a Warp array
    out = ck.render_points(X, [cam, cam], 64, 64, device=DEVICES[0], as_numpy=False)
    assert out.index.shape == (2, 64, 64) and out.index.numpy()[1, 7, 5] == 1


@pytest.mark.parametrize("device", DEVICES)
def test_global_indices_beyond_2_32(device, monkeypatch):
    """The resolve pass adds a chunk's int64 offset beyond 2^32 to every key's index (in several
    CPU ranges), and the chunk merge orders such indices by (depth, index), empty entries last."""
    monkeypatch.setenv("CAMKERNELS_CPU_THREADS", "3")
    rng = np.random.default_rng(13)
    slots = 3 * 2**15 + 7  # several resolve ranges on the CPU (t0 > 0)
    local = rng.integers(0, 2**32, slots)  # the key's whole 32-bit index word
    d = rng.uniform(-10, 10, slots).astype(np.float32)
    bits = d.view(np.int32).astype(np.int64)
    keys = np.where(bits < 0, bits ^ 0x7FFFFFFF, bits) * 2**32 + local
    empty = rng.random(slots) < 0.2
    keys[empty] = np.iinfo(np.int64).max
    off = 2**32 + 5
    depth = wp.empty(slots, dtype=wp.float32, device=device)
    index = wp.empty(slots, dtype=wp.int64, device=device)
    ckt.resolve_keys(wp.array(keys, dtype=wp.int64, device=device), off, depth, index, device)
    want = np.where(empty, -1, local + off)
    np.testing.assert_array_equal(index.numpy(), want)
    np.testing.assert_array_equal(depth.numpy(), np.where(empty, np.float32(np.inf), d))
    assert index.numpy().max() > 2**32 + 2**31
    # the merge of two chunks' sorted k-lists: (depth, global index), ties on depth included
    k, pixels = 3, 5000
    lists = []
    for base in (2**32 + 7, 2**33 + 3):
        dd = rng.integers(0, 4, (pixels, k)).astype(np.float32)
        ii = base + rng.integers(0, 2**31, (pixels, k))
        pad = rng.random((pixels, k)) < 0.3
        dd[pad], ii[pad] = np.inf, -1
        o = np.lexsort((ii, dd, pad), axis=1)  # empties last
        lists.append((np.take_along_axis(dd, o, 1), np.take_along_axis(ii, o, 1)))
    (ad, ai), (bd, bi) = lists
    arrs = [wp.array(x.ravel(), dtype=t, device=device) for x, t in
            ((ad, wp.float32), (ai, wp.int64), (bd, wp.float32), (bi, wp.int64))]
    od = wp.empty(pixels * k, dtype=wp.float32, device=device)
    oi = wp.empty(pixels * k, dtype=wp.int64, device=device)
    wp.launch(kp.merge, dim=pixels, inputs=[*arrs, k, od, oi], device=device)
    cd, ci = np.hstack([ad, bd]), np.hstack([ai, bi])
    o = np.lexsort((ci, cd, ci < 0), axis=1)[:, :k]
    np.testing.assert_array_equal(oi.numpy().reshape(pixels, k), np.take_along_axis(ci, o, 1))
    np.testing.assert_array_equal(od.numpy().reshape(pixels, k), np.take_along_axis(cd, o, 1))


class _SlicingDLPack(_DLPackOnly):
    """A DLPack tensor with a shape that slices (as torch, JAX and CuPy tensors do); records the
    row slices taken."""

    def __init__(self, a, log):
        super().__init__(a)
        self.log = log

    @property
    def shape(self):
        return tuple(self._a.shape)

    def __getitem__(self, sl):
        self.log.append((sl.start, sl.stop))
        return _SlicingDLPack(self._a[sl], self.log)


@pytest.mark.parametrize("device", DEVICES)
def test_dlpack_tensors_beyond_a_warp_array_go_in_slices(device, monkeypatch):
    """A DLPack tensor of more rows than a Warp array holds (the limit lowered to 1000 here) is
    shared a slice at a time (each a view of its rows): renders, projections and prepared clouds
    equal the numpy array's, float16 ones converted per slice."""
    cam = ck.scenes.default_cameras(32, 24)["Pinhole"]
    X = ck.scenes.default_points(5000).astype(np.float32)
    want = ck.render_points(X, cam, 32, 24, device=device, k=2)
    want_p = ck.project_points(X, cam, device=device)
    src = wp.array(X, dtype=wp.float32, device=device)
    monkeypatch.setattr(ckt.arrays, "MAX_ROWS", 1000)
    log = []
    pts = ckt.arrays.points_input(_SlicingDLPack(src, log), 3)
    assert isinstance(pts, ckt.SlicedPoints) and ckt.arrays.n_rows(pts) == 5000
    part = ckt.arrays.rows(pts, 1000, 2000, device)
    assert part.ptr == src.ptr + 1000 * 12 and part.shape == (1000, 3)  # a view, no copy
    for chunk in (1000, 777):
        log.clear()
        got = ck.render_points(_SlicingDLPack(src, log), cam, 32, 24, k=2, chunk_size=chunk)
        assert got.index.tobytes() == want.index.tobytes() and got.depth.tobytes() == want.depth.tobytes()
        spans = sorted(s for s in log if s != (0, 1))  # (0, 1): the row that checks the dtype
        assert [a for a, _ in spans] == list(range(0, 5000, chunk))
        assert all(b - a <= chunk for a, b in spans) and spans[-1][1] == 5000
    got_p = ck.project_points(_SlicingDLPack(src, []), cam)
    assert got_p.uv.tobytes() == want_p.uv.tobytes() and got_p.valid.tobytes() == want_p.valid.tobytes()
    dp = ck.prepare_points(_SlicingDLPack(src, []))
    assert ck.render_points(dp, cam, 32, 24, k=2).index.tobytes() == want.index.tobytes()
    half = X.astype(np.float16)
    want16 = ck.render_points(half.astype(np.float32), cam, 32, 24, device=device, k=2)
    src16 = wp.array(half, dtype=wp.float16, device=device)
    got16 = ck.render_points(_SlicingDLPack(src16, []), cam, 32, 24, k=2, chunk_size=1000)
    assert got16.index.tobytes() == want16.index.tobytes()
    with pytest.raises(ValueError, match=r"points must have shape \(N, 2\)"):
        ck.render_points(_SlicingDLPack(src, []), ck.scenes.default_cameras(8, 8)["LineCamera"], 8, None)
    with pytest.raises(TypeError, match="float16, float32 or float64"):
        ckt.arrays.points_input(_SlicingDLPack(wp.array(X.astype(np.int32), dtype=wp.int32,
                                                     device=device), []), 3)


@pytest.mark.parametrize("device", DEVICES)
def test_float16_everywhere_and_longdouble_refused(device):
    """float16 points give the buffers of their (exact) float32 values whether numpy, Warp
    (scalar or vec3h) or DLPack; numpy longdouble, which float64 would round, raises TypeError
    (where it is wider than float64)."""
    cam = ck.Pinhole.from_intrinsics(f=20, cx=8, cy=6, t=[0, 0, 3])
    X = np.random.default_rng(14).uniform(-1, 1, (3000, 3))
    half = X.astype(np.float16)
    exact = half.astype(np.float32)
    want = ck.render_points(exact, cam, 16, 12, device=device, k=2)
    want_p = ck.project_points(exact, cam, device=device)
    assert want_p.uv.tobytes() == cam.project(half).uv.tobytes()
    for inp in (half, wp.array(half, dtype=wp.float16, device=device),
                wp.array(half, dtype=wp.vec3h, device=device),
                _DLPackOnly(wp.array(half, dtype=wp.float16, device=device)), half.tolist()):
        exp, exp_p = want, want_p
        if isinstance(inp, list):  # a list is float64: the same values here
            exp = ck.render_points(exact.astype(np.float64), cam, 16, 12, device=device, k=2)
        got = ck.render_points(inp, cam, 16, 12, device=device, k=2)
        assert got.index.tobytes() == exp.index.tobytes() and got.depth.tobytes() == exp.depth.tobytes()
        pr = ck.project_points(inp, cam, device=device)
        assert pr.uv.tobytes() == exp_p.uv.tobytes() and pr.valid.tobytes() == exp_p.valid.tobytes()
        if not isinstance(inp, list):
            dp = ck.prepare_points(inp, device=device)
            assert dp.points.dtype == wp.float32
            assert ck.render_points(dp, cam, 16, 12, k=2).index.tobytes() == want.index.tobytes()
    assert ckt.arrays.points_input(half, 3).dtype == np.float32
    ld = X.astype(np.longdouble)
    if ld.dtype.itemsize > 8:
        for f in (lambda p: ck.render_points(p, cam, 16, 12, device=device),
                  lambda p: ck.project_points(p, cam, device=device), cam.project,
                  lambda p: reference.render_points(p, cam, 16, 12)):
            with pytest.raises(TypeError, match=r"float16, float32 or float64, got float(96|128)"):
                f(ld)
            with pytest.raises(TypeError, match="float16, float32 or float64"):
                f(list(ld))  # numpy scalars of that dtype in a list
    else:  # longdouble is float64 here
        assert ck.render_points(ld, cam, 16, 12, device=device).index.tobytes() == ck.render_points(
            X, cam, 16, 12, device=device).index.tobytes()
    for bad in (wp.array(X.astype(np.int32), dtype=wp.int32, device=device),
                wp.zeros(4, dtype=wp.vec3i, device=device)):
        with pytest.raises(TypeError, match="float16, float32 or float64"):
            ck.render_points(bad, cam, 16, 12)


@pytest.mark.parametrize("device", DEVICES)
def test_inputs_warp_cannot_index_are_refused(device):
    """A Warp array whose byte stride reaches 2^31 (Warp would wrap it) raises ValueError;
    prepare_points refuses 2^30 points (its sort needs 2^31 slots, more than a Warp array)."""
    base = wp.zeros(4, dtype=wp.float64, device=device)
    wide = wp.array(ptr=base.ptr, dtype=wp.float64, shape=(2, 3), strides=(2**31, 8), device=device)
    with pytest.raises(ValueError, match=r"byte strides \(2147483648, 8\).*contiguous"):
        ck.render_points(wide, ck.Pinhole.from_intrinsics(f=1), 4, 4)
    big = _zero_stride([0.0, 0.0, 1.0], 2**30, device)
    with pytest.raises(ValueError, match=r"at most 2\*\*30 - 1 points, got 1073741824"):
        ck.prepare_points(big)
