"""Conformance of every registered camera model (``camkernels.cameras.registry``): a model added
by the registry's recipe is tested here against the reference without a new test.

Each model's own ``examples`` give the cameras; clouds and meshes are made from the camera's
``back_project`` (pixels spread over and beyond the image, at the depths the unit ball has in
it), so every model sees a scene that fills its image, whatever its units.
"""

import numpy as np
import pytest

import camkernels as ck
from camkernels import reference
from camkernels.cameras import registry
from camkernels.cameras.base import apply_linear

from _compare import assert_mesh_matches, assert_points_match
from _impls import DEVICES

W, H = 40, 30
SEEDS = (0, 1)


def examples(kind: str, seed: int) -> list:
    """The registered classes' example cameras of ``kind``."""
    rng = np.random.default_rng(seed)
    cams = [c for cls in registry.MODELS[kind].classes for c in cls.examples(rng, W, H)]
    return [c for c in cams if c.kind == kind]


CASES = [pytest.param((kind, seed, j), id=f"{kind}-{seed}-{j}")
         for kind in registry.MODELS for seed in SEEDS for j in range(len(examples(kind, seed)))]


@pytest.fixture
def cam(request):
    kind, seed, j = request.param
    return examples(kind, seed)[j]


def size(cam) -> tuple[int, int | None]:
    return W, (None if cam.image_dim == 1 else H)


def image_points(cam, rng, n, margin=0.2):
    """n image coordinates spread over the image and ``margin`` beyond it ((n,) for 1D images)."""
    u = rng.uniform(-margin * W, (1 + margin) * W, n)
    if cam.image_dim == 1:
        return u
    return np.column_stack([u, rng.uniform(-margin * H, (1 + margin) * H, n)])


def depth_range(cam) -> tuple[float, float]:
    """The depths the unit ball around the origin has in the camera (its visible part), cut to
    the model's domain."""
    rng = np.random.default_rng(7)
    X = rng.normal(size=(4000, cam.world_dim))
    X /= np.linalg.norm(X, axis=1)[:, None]
    p = cam.project(X)
    lo, hi = cam.depth_domain
    d = p.depth[p.valid & (p.depth > lo) & (p.depth < hi)]
    assert len(d), "an example camera must see the unit ball"
    return float(d.min()), float(d.max())


def cloud(cam, rng, n=3000):
    """Points seen through the image (back-projected at the unit ball's depths), some behind or
    beyond the depth domain, exact duplicates (depth ties) and non-finite points."""
    d0, d1 = depth_range(cam)
    X = cam.back_project(image_points(cam, rng, n), rng.uniform(d0, d1, n))
    X[:50] = cam.back_project(image_points(cam, rng, 50), rng.uniform(-2 * d1 - 1, -d1 - 1, 50))
    X[50:60] = X[60:70]
    X[70] = np.nan
    X[71, 0] = np.inf
    return X


def height_field(cam, rng, gw=9, gh=7):
    """A depth-map mesh: a grid of image points back-projected at a smooth random depth, two
    triangles a cell (segments along the image for 1D images)."""
    d0, d1 = depth_range(cam)
    a, b = rng.uniform(0, 2 * np.pi, 2)
    if cam.image_dim == 1:
        u = np.linspace(-0.1 * W, 1.1 * W, gw * gh)
        V = cam.back_project(u, d0 + (d1 - d0) * (0.5 + 0.4 * np.sin(u / W * 5 + a)))
        F = np.column_stack([np.arange(len(u) - 1), np.arange(1, len(u))])
        return V, F
    u, v = np.meshgrid(np.linspace(-0.1 * W, 1.1 * W, gw), np.linspace(-0.1 * H, 1.1 * H, gh))
    uv = np.column_stack([u.ravel(), v.ravel()])
    z = d0 + (d1 - d0) * (0.5 + 0.25 * np.sin(uv[:, 0] / W * 4 + a) + 0.2 * np.cos(uv[:, 1] / H * 3 + b))
    V = cam.back_project(uv, z)
    i = np.arange(gw * gh).reshape(gh, gw)[:-1, :-1].ravel()
    F = np.vstack([np.column_stack([i, i + 1, i + gw]), np.column_stack([i + 1, i + gw + 1, i + gw])])
    return V, F


# --- the registry and the declarations -----------------------------------------------------

@pytest.mark.parametrize("kind", list(registry.MODELS))
def test_registry_entry_is_complete(kind):
    """Each model has examples, a Warp twin with the protocol's names, a ray family exactly when
    its pixels are rays, and an exported numpy class."""
    model = registry.MODELS[kind]
    assert examples(kind, 0), f"no class of {kind!r} gives an example camera"
    twin = model.kernels()
    for name in ("Params", "params", "cam_from_world", "img_from_cam", "RAYS"):
        assert hasattr(twin, name), f"the Warp twin of {kind!r} lacks {name}"
    assert (twin.RAYS is None) == (model.pixels == "curves")
    for cls in model.classes:
        assert getattr(ck, cls.__name__) is cls
        assert cls.__name__ in ck.__all__


@pytest.mark.parametrize("cam", CASES, indirect=True)
def test_declared_depth_row_is_the_depth(cam):
    """``depth_row`` of the camera coordinates is the depth the model reports, bit for bit (the
    range from the centre, for a camera whose ``depth`` is "range")."""
    X = cloud(cam, np.random.default_rng(1))
    p = cam.project(X)
    c = apply_linear(cam.linear_stage(), X[np.all(np.isfinite(X), axis=1)])
    d = c[:, cam.model.depth_row]
    if getattr(cam, "depth", "z") == "range":  # a lens camera reporting the distance from its centre
        d = np.sqrt((c[:, 0] * c[:, 0] + c[:, 1] * c[:, 1]) + c[:, 2] * c[:, 2])
    assert np.array_equal(p.depth[np.all(np.isfinite(X), axis=1)], d)


@pytest.mark.parametrize("cam", CASES, indirect=True)
def test_declared_raster_means_straight_lines_stay_straight(cam):
    """A model declared ``raster`` images collinear points to collinear pixels and has a
    ``raster_stage`` giving its pixels and depth; one that is not refuses method='raster'."""
    rng = np.random.default_rng(2)
    V, F = height_field(cam, rng)
    if not cam.model.raster:
        with pytest.raises(ValueError, match="raycast"):
            ck.render_mesh(V, F, cam, *size(cam), method="raster", device=DEVICES[0] if DEVICES else None)
        return
    X0, X1 = cloud(cam, rng, 200)[100:102]
    Xs = X0 + np.linspace(0, 1, 7)[:, None] * (X1 - X0)
    p = cam.project(Xs)
    assert p.valid.all()
    q = p.uv - p.uv[0]
    cross = q[:, 0] * q[-1, 1] - q[:, 1] * q[-1, 0]
    assert np.all(np.abs(cross) <= 1e-7 * (1 + np.abs(q).max() ** 2))
    Hm, _, _ = cam.raster_stage()
    x = apply_linear(Hm, Xs)
    np.testing.assert_allclose(x[:, :2] / x[:, 2:3], p.uv, rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(x[:, 3], p.depth, rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("cam", CASES, indirect=True)
def test_back_projection_and_rays_invert_the_projection(cam):
    """project(back_project(uv, d)) = (uv, d); for ray models every point of ``rays(uv)`` at
    parameter s projects to uv with depth s; curve models have no rays."""
    rng = np.random.default_rng(3)
    d0, d1 = depth_range(cam)
    uv = image_points(cam, rng, 200, margin=0.0)
    d = rng.uniform(d0, d1, 200)
    p = cam.project(cam.back_project(uv, d))
    assert p.valid.all()
    np.testing.assert_allclose(p.uv, uv, rtol=1e-9, atol=1e-7 * (W + H))
    np.testing.assert_allclose(p.depth, d, rtol=1e-9, atol=1e-12)
    if cam.model.pixels == "curves":
        with pytest.raises(TypeError, match="curves"):
            cam.rays(uv)
        return
    o, dirn = cam.rays(uv)
    q = cam.project(o + d[:, None] * dirn)
    np.testing.assert_allclose(q.uv, uv, rtol=1e-9, atol=1e-7 * (W + H))
    np.testing.assert_allclose(q.depth, d, rtol=1e-9, atol=1e-12)


# --- the kernels against the reference -----------------------------------------------------

pytestmark_devices = pytest.mark.skipif(not DEVICES, reason="no Warp device can compile kernels here")


@pytestmark_devices
@pytest.mark.parametrize("device", DEVICES)
@pytest.mark.parametrize("cam", CASES, indirect=True)
def test_project_points_is_the_numpy_model(cam, device):
    X = cloud(cam, np.random.default_rng(4))
    want = cam.project(X, near=0.1 * depth_range(cam)[0])
    got = ck.project_points(X, cam, device=device, near=0.1 * depth_range(cam)[0])
    for f in ("uv", "depth", "valid"):
        assert getattr(got, f).tobytes() == getattr(want, f).tobytes(), f


@pytestmark_devices
@pytest.mark.parametrize("device", DEVICES)
@pytest.mark.parametrize("kw", [{}, {"k": 3}, {"radius": 1.5}, {"k": 2, "radius": 0.8}],
                         ids=["k1", "k3", "splat", "k2-splat"])
@pytest.mark.parametrize("cam", CASES, indirect=True)
def test_render_points_matches_the_reference(cam, device, kw):
    X = cloud(cam, np.random.default_rng(5))
    d0, d1 = depth_range(cam)
    assert_points_match(X, cam, *size(cam), device, near=d0 + 0.1 * (d1 - d0), **kw)


@pytestmark_devices
@pytest.mark.parametrize("device", DEVICES)
@pytest.mark.parametrize("cam", CASES, indirect=True)
def test_render_points_batch_equals_each_camera(cam, device):
    """A batch of the model's cameras equals each camera's own render, and the reference."""
    other = [c for c in examples(cam.kind, 99)][0]
    X = cloud(cam, np.random.default_rng(6))
    both = ck.render_points(X, [cam, other], *size(cam), device=device, k=2)
    for i, c in enumerate((cam, other)):
        one = ck.render_points(X, c, *size(cam), device=device, k=2)
        assert both.index[i].tobytes() == one.index.tobytes() and both.depth[i].tobytes() == one.depth.tobytes()
    assert_points_match(X, [cam, other], *size(cam), device, k=2)


@pytestmark_devices
@pytest.mark.parametrize("device", DEVICES)
@pytest.mark.parametrize("cull", [False, True], ids=["both-sides", "cull"])
@pytest.mark.parametrize("cam", CASES, indirect=True)
def test_render_mesh_matches_the_reference_by_every_method(cam, device, cull):
    """Every method that applies (the rasterizer where the model is declared ``raster``, the ray
    or curve caster always) on a depth-map mesh covering the image."""
    V, F = height_field(cam, np.random.default_rng(8))
    methods = ["raster", "raycast"] if cam.model.raster else ["raycast"]
    for method in methods:
        got, want, amb = assert_mesh_matches(V, F, cam, *size(cam), device, method, cull_backfaces=cull)
        if not cull:  # the mesh covers the image: something is drawn
            assert (want.face >= 0).mean() > 0.5


@pytestmark_devices
@pytest.mark.parametrize("cam", CASES, indirect=True)
def test_bad_input_is_refused_with_the_argument_named(cam):
    """Points and meshes of the wrong dimension, and a batch mixing models, raise ValueError
    naming what is wrong, before any work."""
    dev = DEVICES[0]
    wrong = np.zeros((5, 5 - cam.world_dim))
    with pytest.raises(ValueError, match="points"):
        ck.render_points(wrong, cam, *size(cam), device=dev)
    with pytest.raises(ValueError, match="points"):
        ck.project_points(wrong, cam, device=dev)
    with pytest.raises(ValueError, match="points"):
        reference.render_points(wrong, cam, *size(cam))
    V, F = height_field(cam, np.random.default_rng(9))
    with pytest.raises(ValueError, match="vertices"):
        ck.render_mesh(np.zeros((4, 5 - cam.world_dim)), F[:1], cam, *size(cam), device=dev)
    other_kind = next(k for k in registry.MODELS if k != cam.kind)
    other = examples(other_kind, 0)[0]
    with pytest.raises(ValueError, match="one model"):
        ck.render_points(np.zeros((3, cam.world_dim)), [cam, other], *size(cam), device=dev)
