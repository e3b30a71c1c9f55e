"""CPU launches split over threads (``camkernels.testing.cpu``): the buffers are bit-identical to one
thread's, for every kind of kernel that is split (point keys, raster keys, per-pixel casters,
bulk projection), and the split really happens in these tests."""

import numpy as np
import pytest

import camkernels as ck
from camkernels import reference
from camkernels.testing import cpu as _cpu

from _impls import DEVICES

pytestmark = pytest.mark.skipif(
    "cpu" not in DEVICES, reason="the cpu device is not under test (CAMKERNELS_DEVICES, or no CPU compiler)")

W, H = 24, 18


class Seen(list):
    names: set


def task_name(task) -> str:
    """The kernel a split task launches (its key), or the task function's name."""
    args = getattr(task, "args", ())
    if args and hasattr(args[0], "key"):
        return args[0].key.rsplit("__", 1)[-1]
    return getattr(getattr(task, "func", task), "__name__", "")


@pytest.fixture
def splits(monkeypatch):
    """Run under 3 CPU threads with no minimum work per thread; count the concurrent tasks."""
    seen = Seen()
    run = _cpu.run

    def counting(tasks, modules=(), device="cpu"):
        seen.append(len(tasks))
        if len(tasks) > 1:
            names.update(task_name(t) for t in tasks)
        return run(tasks, modules, device)

    names = set()
    seen.names = names
    monkeypatch.setattr(_cpu, "MIN_WORK", 1)
    monkeypatch.setattr(ck.raster, "PIXELS_PER_SPLIT_FACE", 10**9)
    monkeypatch.setattr(_cpu, "run", counting)
    monkeypatch.setenv("CAMKERNELS_CPU_THREADS", "3")
    return seen


def one_thread(monkeypatch, fn):
    monkeypatch.setenv("CAMKERNELS_CPU_THREADS", "1")
    try:
        return fn()
    finally:
        monkeypatch.setenv("CAMKERNELS_CPU_THREADS", "3")


def assert_identical(a, b):
    for name in a.__dataclass_fields__:
        x, y = getattr(a, name), getattr(b, name)
        assert x.dtype == y.dtype and x.shape == y.shape, name
        assert x.tobytes() == y.tobytes(), name


@pytest.mark.parametrize("model,k,radius", [("Pinhole", 1, 0.0), ("Pinhole", 4, 1.5),
                                            ("AffineCamera", 3, 0.0), ("LineCamera", 2, 0.7)])
def test_points_split_over_threads_equal_one_thread(splits, monkeypatch, model, k, radius):
    cam = ck.scenes.default_cameras(W, H)[model]
    if cam.world_dim == 2:
        X, h = ck.scenes.default_points_2d(6000), None
    else:
        X, h = ck.scenes.default_points(6000), H
    X = np.vstack([X, X[:700]])  # exact duplicates in other threads' ranges: the tie rule
    X[5] = np.nan
    got = ck.render_points(X, cam, W, h, k=k, radius=radius, device="cpu")
    assert max(splits) == 3 and ("render1" if (k, radius) == (1, 0.0) else "render") in splits.names
    want = one_thread(monkeypatch, lambda: ck.render_points(X, cam, W, h, k=k, radius=radius,
                                                            device="cpu"))
    assert_identical(got, want)
    ref = reference.render_points(X, cam, W, h, k=k, radius=radius)
    ok = ~reference.ambiguous_points(X, cam, W, h, k=k, radius=radius)
    np.testing.assert_array_equal(got.index[ok], ref.index[ok])


def test_point_chunks_and_batches_split_over_threads(splits, monkeypatch):
    cams = ck.scenes.default_cameras(W, H)
    batch = [cams["Pinhole"], cams["ProjectiveCamera"]]
    X = ck.scenes.default_points(8000)
    got = ck.render_points(X, batch, W, H, k=2, chunk_size=3000, device="cpu")
    assert max(splits) == 3 and "render" in splits.names
    want = one_thread(monkeypatch, lambda: ck.render_points(X, batch, W, H, k=2, device="cpu"))
    assert_identical(got, want)


def test_project_points_split_over_threads(splits, monkeypatch):
    cam = ck.scenes.default_cameras(W, H)["LinearPushbroom"]
    X = ck.scenes.default_points(1000)
    got = ck.project_points(X, cam, device="cpu")
    assert max(splits) == 3 and "project" in splits.names
    want = one_thread(monkeypatch, lambda: ck.project_points(X, cam, device="cpu"))
    assert_identical(got, want)


@pytest.mark.parametrize("model,method", [("Pinhole", "raster"), ("Pinhole", "raycast"),
                                          ("ProjectiveCamera(at infinity)", "raster"),
                                          ("LinearPushbroom", "raycast"),
                                          ("ParaPerspective", "raycast"),
                                          ("LineCamera", "raycast"), ("batch", "raycast")])
def test_mesh_split_over_threads_equal_one_thread(splits, monkeypatch, model, method):
    cams = ck.scenes.default_cameras(W, H)
    V, F = ck.scenes.default_mesh()
    h = H
    if model == "batch":  # two cameras, the threads' ranges across the camera boundary
        cam = [cams["Pinhole"], ck.scenes.default_cameras(W + 5, H + 3)["Pinhole"]]
    else:
        cam = cams[model]
    if model == "LineCamera":
        (V, F), h = ck.scenes.default_polygon_2d(), None
    got = ck.render_mesh(V, F, cam, W, h, method=method, device="cpu")
    assert max(splits) == 3
    launched = {"share"} if method == "raster" else {"curvecast"} if model == "ParaPerspective" else (
        {"raycast"} if model == "LineCamera" or ck.raycast.ray_caster("cpu") == "exact" else {"raycast_filtered", "raycast_resolve"})
    assert launched <= splits.names
    want = one_thread(monkeypatch, lambda: ck.render_mesh(V, F, cam, W, h, method=method,
                                                          device="cpu"))
    assert_identical(got, want)
    assert (got.face >= 0).sum() > (10 if model == "LineCamera" else 20)


@pytest.mark.parametrize("copies", [3, 8])
def test_crowded_ray_cast_batch_split_over_threads(splits, monkeypatch, copies):
    """Coincident copies of the mesh (3: FILTER_SLOTS slots kept in the pixel's buffers between
    the filtered caster's launches; 8: more, cast exactly) in a batch of two cameras whose
    threads' ranges cross the camera boundary: equal to one thread, and each camera to its own
    render."""
    V0, F0 = ck.scenes.default_mesh()
    V = np.concatenate([V0] * copies)
    F = np.concatenate([F0 + k * len(V0) for k in range(copies)])
    cams = [ck.scenes.default_cameras(W, H)["Pinhole"], ck.scenes.default_cameras(W, H)["ProjectiveCamera"]]
    got = ck.render_mesh(V, F, cams, W, H, method="raycast", device="cpu")
    assert max(splits) == 3
    want = one_thread(monkeypatch, lambda: ck.render_mesh(V, F, cams, W, H, method="raycast", device="cpu"))
    assert_identical(got, want)
    for c, cam in enumerate(cams):
        alone = one_thread(monkeypatch, lambda: ck.render_mesh(V, F, cam, W, H, method="raycast",  # noqa: B023
                                                               device="cpu"))
        for name in ("depth", "face", "bary"):
            assert getattr(got, name)[c].tobytes() == getattr(alone, name).tobytes(), (c, name)
        assert (alone.face >= 0).sum() > 50 and (alone.face < len(F0)).all()


def test_thread_count_from_the_environment(monkeypatch):
    monkeypatch.setenv("CAMKERNELS_CPU_THREADS", "5")
    assert _cpu.threads() == 5
    assert _cpu.ranges(10, "cuda:0") == [(0, 10)]
    monkeypatch.setattr(_cpu, "MIN_WORK", 1)
    r = _cpu.ranges(12, "cpu")
    assert len(r) == 5 and r[0][0] == 0 and r[-1][1] == 12
    assert all(a < b and b == c for (a, b), (c, _) in zip(r, r[1:] + [(r[-1][1], 0)]))
    assert _cpu.ranges(0, "cpu") == [(0, 0)]
    for bad in ("0", "-2", "two"):
        monkeypatch.setenv("CAMKERNELS_CPU_THREADS", bad)
        with pytest.raises(ValueError, match="CAMKERNELS_CPU_THREADS"):
            _cpu.threads()


def test_large_faces_split_over_threads(splits, monkeypatch):
    """Faces of many 8x8 tiles: the extra tiles are strided over the threads."""
    cam = ck.scenes.default_cameras(64, 48)["Pinhole"]
    V = np.array([[-6, -6, 0], [6, -6, 0], [6, 6, 0], [-6, 6, 0],
                  [-1, -1, -0.3], [1.5, -0.5, 0.2], [0, 1.2, -0.1]], float)
    F = np.array([[0, 1, 2], [0, 2, 3], [4, 5, 6]])
    got = ck.render_mesh(V, F, cam, 64, 48, method="raster", device="cpu")
    assert max(splits) == 3 and "share" in splits.names
    want = one_thread(monkeypatch, lambda: ck.render_mesh(V, F, cam, 64, 48, method="raster",
                                                          device="cpu"))
    assert_identical(got, want)
    ref = reference.render_mesh(V, F, cam, 64, 48)
    ok = ~reference.ambiguous_mesh(V, F, cam, 64, 48)
    np.testing.assert_array_equal(got.face[ok], ref.face[ok])
    assert set(np.unique(got.face)) >= {0, 1, 2}


def test_renders_from_several_user_threads(splits, monkeypatch):
    """User threads sharing the pool: every render is whole and equal to one thread's."""
    from concurrent.futures import ThreadPoolExecutor

    cam = ck.scenes.default_cameras(W, H)["Pinhole"]
    X = ck.scenes.default_points(6000)
    want = one_thread(monkeypatch, lambda: ck.render_points(X, cam, W, H, k=3, device="cpu"))
    with ThreadPoolExecutor(4) as ex:
        got = list(ex.map(lambda _: ck.render_points(X, cam, W, H, k=3, device="cpu"), range(8)))
    assert max(splits) == 3
    for g in got:
        assert_identical(g, want)


def test_a_failing_task_is_raised_after_all_tasks_end():
    done = []

    def ok():
        done.append(1)

    def bad():
        raise RuntimeError("task failed")

    with pytest.raises(RuntimeError, match="task failed"):
        _cpu.run([bad, ok, ok, ok])
    assert len(done) == 3


def _child_render(q):
    cam = ck.scenes.default_cameras(W, H)["Pinhole"]
    q.put(ck.render_points(ck.scenes.default_points(6000), cam, W, H, device="cpu").index)


def test_a_forked_child_renders(splits, monkeypatch):
    """A child forked after the pool started must not wait on the parent's (absent) threads."""
    import multiprocessing as mp

    cam = ck.scenes.default_cameras(W, H)["Pinhole"]
    want = ck.render_points(ck.scenes.default_points(6000), cam, W, H, device="cpu").index
    assert max(splits) == 3
    ctx = mp.get_context("fork")
    q = ctx.Queue()
    p = ctx.Process(target=_child_render, args=(q,))
    p.start()
    try:
        got = q.get(timeout=60)
    finally:
        p.join(10)
        if p.is_alive():
            p.kill()
    np.testing.assert_array_equal(got, want)
