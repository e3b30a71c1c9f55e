"""The Warp mesh kernels (rasterizer and ray casters) against the numpy reference on random meshes,
trimesh primitives and every camera model; watertightness; batches; bad input."""

import numpy as np
import pytest
import trimesh
import warp as wp
from hypothesis import given
from hypothesis import strategies as st

import camkernels as ck
from camkernels import raycast, reference
from camkernels.kernels import raster as kraster
from camkernels.kernels import raycast as kraycast
from camkernels.kernels import raycast_filtered as kfilter
from camkernels.raster import raster_params

from _compare import assert_mesh_matches
from _impls import DEVICES
from _strategies import MODELS, cameras, rotations, scale_for

pytestmark = pytest.mark.skipif(not DEVICES, reason="no Warp device can compile kernels here")

#: The devices, and the CPU once more with the exact ray caster alone (the float32-filtered one
#: off, ``camkernels.raycast.RAY_FILTER``), for the tests that ray cast.
RAY_DEVICES = [*DEVICES, *([pytest.param("cpu", id="cpu-exact")] if "cpu" in DEVICES else [])]


@pytest.fixture(autouse=True)
def _ray_filter(request, monkeypatch):
    """Turn the filtered ray caster off on the CPU for the ``cpu-exact`` parameter."""
    callspec = getattr(request.node, "callspec", None)
    if callspec is not None and "cpu-exact" in callspec.id:
        monkeypatch.setitem(raycast.RAY_FILTER, "cpu", False)


def methods_for(cam):
    return ["raster", "raycast"] if cam.model.raster else ["raycast"]


def random_mesh(rng, n, dim, scale):
    """n faces: a mix of random triangles and a connected strip (shared edges)."""
    k = n // 2
    V1 = rng.uniform(-1, 1, (dim * k, dim)) * scale
    F1 = np.arange(dim * k).reshape(k, dim)
    m = n - k
    P = rng.uniform(-1, 1, (m + dim, dim)) * scale
    F2 = np.array([[i + j for j in range(dim)] for i in range(m)]).reshape(-1, dim) + len(V1)
    return np.vstack([V1, P]), np.vstack([F1, F2]).astype(np.int64)


@pytest.mark.parametrize("device", RAY_DEVICES)
@pytest.mark.parametrize("model", MODELS)
@given(data=st.data())
def test_matches_reference_random_meshes(model, device, data):
    W, H = data.draw(st.integers(1, 20)), data.draw(st.integers(1, 20))
    cam = data.draw(cameras(model, W, H))
    rng = np.random.default_rng(data.draw(st.integers(0, 2**31 - 1)))
    n = data.draw(st.integers(0, 30))
    V, F = random_mesh(rng, n, cam.world_dim, scale_for(cam))
    if n and data.draw(st.booleans()):
        V[rng.integers(len(V))] = np.nan  # a non-finite vertex: its faces are skipped
    near = data.draw(st.none() | st.floats(-3, 6))
    far = data.draw(st.none() | st.floats(0, 20))
    if near is not None and far is not None and near > far:
        near, far = far, near
    cull = data.draw(st.booleans())
    h = None if cam.world_dim == 2 else H
    for method in methods_for(cam):
        assert_mesh_matches(V, F, cam, W, h, device, method, near=near, far=far, cull_backfaces=cull)


PRIMITIVES = {
    "icosphere": lambda: trimesh.creation.icosphere(subdivisions=2, radius=0.8),
    "box": lambda: trimesh.creation.box(extents=(1.2, 0.9, 1.4)),
    "torus": lambda: trimesh.creation.torus(major_radius=0.6, minor_radius=0.25,
                                            major_sections=24, minor_sections=12),
}


@pytest.mark.parametrize("device", RAY_DEVICES)
@pytest.mark.parametrize("prim", list(PRIMITIVES))
@pytest.mark.parametrize("model", [m for m in MODELS if m != "LineCamera"])
def test_primitives_every_model(model, prim, device):
    mesh = PRIMITIVES[prim]()
    cam = ck.scenes.default_cameras(40, 30)[model]
    V = np.asarray(mesh.vertices) * (12.0 if model == "Orthographic" else 1.0)
    F = np.asarray(mesh.faces)
    for method in methods_for(cam):
        for cull in (False, True):
            got, want, amb = assert_mesh_matches(V, F, cam, 40, 30, device, method, cull_backfaces=cull)
            assert (want.face >= 0).sum() > 50
            assert amb.mean() < 0.05


@pytest.mark.parametrize("device", RAY_DEVICES)
def test_closed_mesh_seen_from_inside(device):
    sphere = trimesh.creation.icosphere(subdivisions=3, radius=3.0)
    R, t = ck.geometry.look_at([0.2, -0.1, 0.3], [1.0, 0.5, 2.0])
    cam = ck.Pinhole.from_intrinsics(f=20, cx=16, cy=12, R=R, t=t)
    for method in ("raster", "raycast"):
        got, want, amb = assert_mesh_matches(sphere, None, cam, 32, 24, device, method)
        assert (want.face >= 0).all()  # every ray leaves through the sphere
    # from inside every face is a back face
    got = ck.render_mesh(sphere, None, cam, 32, 24, device=device, cull_backfaces=True)
    assert (got.face == -1).all()


def coverage(V, F, cam, W, H, device):
    """(front, back) raster coverage counts per pixel, (H, W, 2)."""
    count = wp.zeros((W * H, 2), dtype=wp.int32, device=device)
    wp.launch(kraster.raster_coverage, dim=W * H,
              inputs=[wp.array(V, dtype=wp.float64, device=device),
                      wp.array(np.asarray(F, dtype=np.int32), dtype=wp.int32, device=device),
                      raster_params(cam), W, H, count], device=device)
    return count.numpy().reshape(H, W, 2)


@pytest.mark.parametrize("device", DEVICES)
@pytest.mark.parametrize("prim", list(PRIMITIVES))
def test_rasterizer_is_watertight(prim, device):
    """Through a closed mesh every pixel's ray enters as often as it leaves: the rasterizer's own
    inside test counts as many front as back faces at every pixel centre, shared edges and vertices
    included, and once each inside a convex mesh's silhouette. A crack or a pixel owned twice
    breaks the balance."""
    mesh = PRIMITIVES[prim]()
    V, F = np.asarray(mesh.vertices), np.asarray(mesh.faces)
    for eye, f in (([0.0, 0.0, -4.0], 16.0), ([0.7, -0.4, -3.0], 13.0), ([0.0, -4.0, 0.0], 20.0)):
        R, t = ck.geometry.look_at(eye, [0, 0, 0], up=(0, 0, 1) if eye[1] else (0, 1, 0))
        for cam, Vs in ((ck.Pinhole.from_intrinsics(f=f, cx=12.0, cy=9.0, R=R, t=t), V),
                        (ck.Orthographic(R, [0, 0, 0], principal_point=(12.0, 9.0)), 8.0 * V)):
            c = coverage(Vs, F, cam, 24, 18, device)
            np.testing.assert_array_equal(c[..., 0], c[..., 1])
            if prim != "torus":
                assert set(np.unique(c)) <= {0, 1}
            ref = reference.render_mesh(Vs, F, cam, 24, 18)
            amb = reference.ambiguous_mesh(Vs, F, cam, 24, 18)
            np.testing.assert_array_equal((c[..., 0] > 0)[~amb], (ref.face >= 0)[~amb])
            assert (c[..., 0] > 0).sum() > 10


@pytest.mark.parametrize("device", DEVICES)
def test_pixel_centres_on_shared_edges_and_vertices_have_one_owner(device):
    """A grid of unit squares split in two triangles, placed so that every pixel centre is a grid
    vertex (shared by up to six faces): the tie rule gives each exactly one face."""
    n = 6
    xs = np.arange(n + 1, dtype=np.float64)
    X, Y = np.meshgrid(xs, xs)
    V = np.column_stack([X.ravel(), Y.ravel(), np.ones(X.size)])
    F = []
    for r in range(n):
        for c in range(n):
            a, b, d, e = r * (n + 1) + c, r * (n + 1) + c + 1, (r + 1) * (n + 1) + c, (r + 1) * (n + 1) + c + 1
            F += [[a, b, e], [a, e, d]]
    F = np.array(F)
    cam = ck.Orthographic(principal_point=(0.5, 0.5))  # the centre of pixel (c, r) is (c, r)
    # every face is seen from behind (normal +z, viewing along +z): each centre in exactly one
    c = coverage(V, F, cam, n, n, device)
    np.testing.assert_array_equal(c[..., 0], 0)
    np.testing.assert_array_equal(c[..., 1], 1)
    got = ck.render_mesh(V, F, cam, n, n, device=device, method="raster")
    assert (got.face >= 0).all()


@pytest.mark.parametrize("device", DEVICES)
def test_big_triangles_crossing_the_principal_plane(device):
    # a huge ground plane under and behind the camera, and a wall through the camera's plane
    R, t = ck.geometry.look_at([0, -1.0, 0], [0, -0.8, 5.0])
    cam = ck.Pinhole.from_intrinsics(f=30, cx=20, cy=15, R=R, t=t)
    V = np.array([[-1e3, 0.0, -1e3], [1e3, 0.0, -1e3], [0.0, 0.0, 1e3],
                  [-0.5, -3.0, -1.0], [1.5, -3.0, -1.0], [0.5, 3.0, 4.0]])
    F = np.array([[0, 1, 2], [3, 4, 5]])
    for method in ("raster", "raycast"):
        got, want, amb = assert_mesh_matches(V, F, cam, 40, 30, device, method)
        assert (want.face == 0).sum() > 100 and (want.face == 1).sum() > 20
        got, want, amb = assert_mesh_matches(V, F, cam, 40, 30, device, method, near=2.0, far=50.0)


@pytest.mark.parametrize("device", RAY_DEVICES)
@pytest.mark.parametrize("model", ["Pinhole", "AffineCamera", "LinearPushbroom", "ParaPerspective",
                                   "ProjectiveCamera(at infinity)"])
def test_batches_and_device_mesh_reuse(model, device):
    V, F = ck.scenes.default_mesh()
    cams = [ck.scenes.default_cameras(32, 24)[model], ck.scenes.default_cameras(40, 30)[model]]
    dm = ck.prepare_mesh(V, F, device=device)
    for method in methods_for(cams[0]):
        batch = ck.render_mesh(dm, None, cams, 32, 24, device=device, method=method)
        assert batch.face.shape == (2, 24, 32) and batch.bary.shape == (2, 24, 32, 3)
        for i, c in enumerate(cams):
            one = ck.render_mesh(V, F, c, 32, 24, device=device, method=method)
            np.testing.assert_array_equal(batch.face[i], one.face)
            np.testing.assert_array_equal(batch.depth[i], one.depth)
            np.testing.assert_array_equal(batch.bary[i], one.bary)
    if cams[0].kind != "paraperspective" and "raycast" in methods_for(cams[0]):
        assert dm.bvh_build_ms is not None and dm.bvh_build_ms >= 0


@pytest.mark.parametrize("device", DEVICES)
def test_line_camera_segments(device):
    V, F = ck.scenes.default_polygon_2d(40)
    cam = ck.scenes.default_cameras(64, 48)["LineCamera"]
    got, want, amb = assert_mesh_matches(V, F, cam, 64, None, device, "raycast")
    assert got.face.shape == (64,) and got.bary.shape == (64, 2) and (want.face >= 0).sum() > 10
    with pytest.raises(ValueError, match="raster"):
        ck.render_mesh(V, F, cam, 64, None, device=device, method="raster")


@pytest.mark.parametrize("device", RAY_DEVICES)
def test_repeated_runs_and_devices_agree(device):
    V, F = ck.scenes.default_mesh()
    V = np.vstack([V, V])            # every face duplicated: exact depth ties everywhere
    F = np.vstack([F, F + len(V) // 2])
    cam = ck.scenes.default_cameras(64, 48)["Pinhole"]
    for method in ("raster", "raycast"):
        runs = [ck.render_mesh(V, F, cam, 64, 48, device=device, method=method) for _ in range(3)]
        for r in runs[1:]:
            np.testing.assert_array_equal(r.face, runs[0].face)
            np.testing.assert_array_equal(r.depth.view(np.uint32), runs[0].depth.view(np.uint32))
            np.testing.assert_array_equal(r.bary.view(np.uint32), runs[0].bary.view(np.uint32))
        assert (runs[0].face[runs[0].face >= 0] < len(F) // 2).all()  # ties: the lower face
        for other in DEVICES:
            o = ck.render_mesh(V, F, cam, 64, 48, device=other, method=method)
            np.testing.assert_array_equal(o.face, runs[0].face)
            np.testing.assert_array_equal(o.depth.view(np.uint32), runs[0].depth.view(np.uint32))
            np.testing.assert_array_equal(o.bary.view(np.uint32), runs[0].bary.view(np.uint32))


@pytest.mark.parametrize("device", DEVICES)
def test_outputs_as_warp_arrays(device):
    V, F = ck.scenes.default_mesh()
    cam = ck.scenes.default_cameras(32, 24)["Pinhole"]
    out = ck.render_mesh(V, F, cam, 32, 24, device=device, as_numpy=False)
    assert isinstance(out.face, wp.array) and out.face.shape == (24, 32) and out.bary.shape == (24, 32, 3)
    np.testing.assert_array_equal(out.face.numpy(), ck.render_mesh(V, F, cam, 32, 24, device=device).face)


@pytest.mark.parametrize("bad, exc, match", [
    (dict(method="splat"), ValueError, "method must be"),
    (dict(method="raster", camera=ck.scenes.default_cameras(8, 8)["LinearPushbroom"]), ValueError,
     "exact only"),
    (dict(faces=np.array([[0, 1, 99]])), ValueError, "faces must index vertices"),
    (dict(faces=np.array([[0, -1, 2]])), ValueError, "faces must index vertices"),
    (dict(faces=np.array([[0.0, 1.0, 2.0]])), TypeError, "integer dtype"),
    (dict(faces=[[0, 1, 2], [0, 1]]), TypeError, "faces must be an integer array"),
    (dict(cull_backfaces=1), TypeError, "cull_backfaces must be a bool"),
    (dict(as_numpy=0), TypeError, "as_numpy must be a bool"),
    (dict(device="gpu:9"), ValueError, "device must be a Warp device"),
])
def test_api_bad_arguments(bad, exc, match):
    args = dict(vertices=np.eye(3), faces=np.array([[0, 1, 2]]), camera=ck.Pinhole.from_intrinsics(f=1),
                width=4, height=4)
    args.update(bad)
    with pytest.raises(exc, match=match):
        ck.render_mesh(args.pop("vertices"), args.pop("faces"), args.pop("camera"), args.pop("width"),
                       args.pop("height"), **args)


def test_device_mesh_rules():
    dm = ck.prepare_mesh(np.eye(3), np.array([[0, 1, 2]]))
    with pytest.raises(TypeError, match="faces must be None"):
        ck.render_mesh(dm, np.array([[0, 1, 2]]), ck.Pinhole.from_intrinsics(f=1), 4, 4)
    with pytest.raises(ValueError, match="2D mesh"):
        ck.render_mesh(dm, None, ck.LineCamera.from_params(1.0), 4, None)
    with pytest.raises(ValueError, match="bvh must be"):
        ck.prepare_mesh(np.eye(3), np.array([[0, 1, 2]]), bvh="octree")
    for dim in (1, 4, True):
        with pytest.raises(ValueError, match="dim must be 2"):
            ck.prepare_mesh(np.eye(3), np.array([[0, 1, 2]]), dim=dim)
    with pytest.raises(ValueError, match=r"vertices must have shape \(N, 3\)"):
        ck.prepare_mesh(np.eye(2), np.array([[0, 1]]), dim=3)
    # the dimension follows the vertices: a 2D segment mesh for the line camera
    V2, F2 = ck.scenes.default_polygon_2d()
    dm2 = ck.prepare_mesh(V2, F2)
    line = ck.scenes.default_cameras(16, 1)["LineCamera"]
    assert dm2.world_dim == 2
    got = ck.render_mesh(dm2, None, line, 16, None).face
    assert (got >= 0).any() and got.tobytes() == ck.render_mesh(V2, F2, line, 16, None).face.tobytes()


@pytest.mark.parametrize("device", RAY_DEVICES)
@given(R=rotations(), seed=st.integers(0, 2**31 - 1))
def test_raster_and_raycast_agree_on_dense_meshes(device, R, seed):
    """The two paths against each other on a dense random height field (many shared edges)."""
    rng = np.random.default_rng(seed)
    n = 12
    xs = np.linspace(-1, 1, n)
    X, Y = np.meshgrid(xs, xs)
    Z = rng.uniform(-0.2, 0.2, X.shape)
    V = np.column_stack([X.ravel(), Y.ravel(), Z.ravel()])
    F = []
    for r in range(n - 1):
        for c in range(n - 1):
            a, b, d, e = r * n + c, r * n + c + 1, (r + 1) * n + c, (r + 1) * n + c + 1
            F += [[a, b, e], [a, e, d]]
    F = np.array(F)
    cam = ck.Pinhole.from_intrinsics(f=30, cx=16, cy=12, R=R, t=[0.05, -0.03, 4.0])
    a = ck.render_mesh(V, F, cam, 32, 24, device=device, method="raster")
    b = ck.render_mesh(V, F, cam, 32, 24, device=device, method="raycast")
    amb = reference.ambiguous_mesh(V, F, cam, 32, 24)
    np.testing.assert_array_equal(a.face[~amb], b.face[~amb])


# --- regressions ------------------------------------------------------------------------------

@pytest.mark.parametrize("device", DEVICES)
def test_paraperspective_faces_near_the_fold(device):
    """A face just before z = 2 Z, where the pixel curves run off to infinity, and a mesh box that
    reaches past the fold: the last curve piece must still see the face."""
    K = np.array([[100.0, 0, 32], [0, 100.0, 24], [0, 0, 1.0]])
    cam = ck.ParaPerspective(K, np.eye(3), np.zeros(3), zbar=5.0)
    V = np.array([[10, -1000, 9.9], [1000, -1000, 9.9], [10, 1000, 9.9],
                  [-30, -30, 1.0], [-29, -30, 1.0], [-30, -29, 1.0],
                  [-1000, -1000, 20.0], [-999, -1000, 20.0], [-1000, -999, 20.0]])
    F = np.arange(9).reshape(3, 3)
    got, want, amb = assert_mesh_matches(V, F, cam, 64, 48, device, "raycast")
    assert (want.face == 0).sum() > 1000


@pytest.mark.parametrize("device", RAY_DEVICES)
@pytest.mark.parametrize("seed", range(3))
def test_ray_caster_far_from_a_small_mesh(seed, device):
    """A camera ~1400 units from a 0.03-unit grid, and a tiny face near the camera widening the
    depth span: the float32 traversal must not lose faces (rays are clipped to the mesh box)."""
    rng = np.random.default_rng(seed)
    eye = np.array([1000.0, 300.0, -1000.0]) + rng.uniform(-5, 5, 3)
    R, t = ck.geometry.look_at(eye, np.zeros(3), up=(0.0, -1.0, 0.0))
    cam = ck.ScaledOrthographic(R, t, 2000.0, principal_point=(32, 32))
    n, s = 6, 0.005
    V, F = [], []
    for i in range(n):
        for j in range(n):
            b, x0, y0 = len(V), -0.015 + i * s, -0.015 + j * s
            V += [[x0, y0, 0], [x0 + s, y0, 0], [x0, y0 + s, 0], [x0 + s, y0 + s, 0]]
            F += [[b, b + 1, b + 2], [b + 1, b + 3, b + 2]]
    c = eye * 0.999 + np.array([5, 0, 0])
    b = len(V)
    V += [c, c + [1e-3, 0, 0], c + [0, 1e-3, 0]]
    F += [[b, b + 1, b + 2]]
    got, want, amb = assert_mesh_matches(np.array(V), np.array(F), cam, 64, 64, device, "raycast")
    assert (want.face >= 0).sum() > 2000


def test_device_mesh_keeps_its_own_copy():
    V, F = ck.scenes.default_mesh()
    F = np.array(F, dtype=np.int64)
    dm = ck.prepare_mesh(V, F)
    assert not np.shares_memory(dm.faces, F) and not dm.faces.flags.writeable
    want = ck.render_mesh(V, F.copy(), ck.scenes.default_cameras(40, 30)["Pinhole"], 40, 30, method="raycast")
    F[:] = F[::-1].copy()  # the caller reuses its buffer before the first ray cast
    got = ck.render_mesh(dm, None, ck.scenes.default_cameras(40, 30)["Pinhole"], 40, 30, method="raycast")
    np.testing.assert_array_equal(got.face, want.face)


def test_batch_size_guards():
    cam = ck.Pinhole.from_intrinsics(f=1)
    with pytest.raises(ValueError, match="2\\*\\*31 pixels"):
        ck.render_mesh(np.eye(3), np.array([[0, 1, 2]]), [cam] * 300, 4096, 2048)
    # Warp results of two 16384 x 11000 images: 3.6e8 pixels fit, but bary's per-camera stride
    # (2.2e9 bytes) does not fit Warp's int32 strides: refused before 8.6 GB are allocated
    with pytest.raises(ValueError, match="render_mesh: a Warp array of shape \\(2, 11000, 16384, 3\\)"):
        ck.render_mesh(np.eye(3), np.array([[0, 1, 2]]), [cam] * 2, 16384, 11000, as_numpy=False)


@pytest.mark.parametrize("device", RAY_DEVICES)
@pytest.mark.parametrize("tile", [(8, 4), (5, 3), (64, 2)])
def test_ray_caster_thread_tiles_give_the_same_buffers(device, tile, monkeypatch):
    """Threads walking the image in tiles (partial tiles at the borders, batches, the line
    camera, the para-perspective curve caster) give the row-major caster's buffers: every pixel
    once, none outside."""
    V, F = ck.scenes.default_mesh()
    P2, S2 = ck.scenes.default_polygon_2d()
    cams, others = ck.scenes.default_cameras(37, 23), ck.scenes.default_cameras(41, 29)
    for name in ("Pinhole", "LinearPushbroom", "ProjectiveCamera(at infinity)", "LineCamera",
                 "ParaPerspective"):
        batch = [cams[name], others[name]]  # two different cameras: each pixel's own ray
        two = batch[0].world_dim == 2
        Vx, Fx, h = (P2, S2, None) if two else (V, F, 23)
        monkeypatch.setattr(kraycast, "RAYCAST_TILE", None)
        want = ck.render_mesh(Vx, Fx, batch, 37, h, method="raycast", device=device)
        monkeypatch.setattr(kraycast, "RAYCAST_TILE", tile)
        got = ck.render_mesh(Vx, Fx, batch, 37, h, method="raycast", device=device)
        assert (want.face >= 0).any() and not np.array_equal(want.face[0], want.face[1])
        for a in ("face", "depth", "bary"):
            np.testing.assert_array_equal(getattr(got, a), getattr(want, a), err_msg=f"{name} {a}")
        for c in range(2):  # and each equals its camera alone
            one = ck.render_mesh(Vx, Fx, batch[c], 37, h, method="raycast", device=device)
            np.testing.assert_array_equal(got.face[c], one.face)


def test_ray_caster_tiles_are_cut_to_the_image_and_fall_back_before_overflow(monkeypatch):
    monkeypatch.setattr(kraycast, "RAYCAST_TILE", (8, 4))
    tiles, total = raycast.ray_tiles(1, 1000, 1)  # a line camera: 8 x 1 tiles, no padding
    assert tuple(tiles) == (8, 1, 125, 1000) and total == 1000
    tiles, total = raycast.ray_tiles(3, 37, 23)
    assert tuple(tiles) == (8, 4, 5, 5 * 6 * 32) and total == 3 * 960
    W = 2**29 - 7  # W x 4 pixels fit, padded to whole tiles they would not: row-major
    tiles, total = raycast.ray_tiles(1, W, 4)
    assert 4 * W < 2**31 and tuple(tiles) == (W, 1, 1, 4 * W) and total == 4 * W


@pytest.mark.parametrize("device", DEVICES)
def test_ray_caster_span_kept_on_the_camera_follows_mesh_and_clip_range(device):
    """A single camera keeps its last depth span of the mesh; another mesh box or another
    near/far gives a new one (a stale span would clip the rays wrongly)."""
    cam = ck.scenes.default_cameras(32, 24)["LinearPushbroom"]
    V, F = ck.scenes.default_mesh()
    far_copy = V + np.array([0.0, 0.0, 1.5])  # the same mesh, farther away: other depths
    for Vx, kw in ((V, {}), (far_copy, {}), (V, {"near": 3.3}), (V, {"far": 3.3}), (V, {})):
        got = ck.render_mesh(Vx, F, cam, 32, 24, method="raycast", device=device, **kw)
        want = reference.render_mesh(Vx, F, cam, 32, 24, **kw)
        ok = ~reference.ambiguous_mesh(Vx, F, cam, 32, 24, **kw)
        assert (want.face[ok] >= 0).sum() > 20
        np.testing.assert_array_equal(got.face[ok], want.face[ok])


@pytest.mark.parametrize("device", DEVICES)
def test_paraperspective_frame_bvh_follows_the_camera(device):
    """A mesh keeps the camera-frame BVHs of its last para-perspective cameras: the same camera
    reuses its own, another camera gets its own (a stale one would cast against the wrong frame)."""
    V, F = ck.scenes.default_mesh()
    c1 = ck.scenes.default_cameras(32, 24)["ParaPerspective"]
    pin = ck.scenes.default_cameras(32, 24)["Pinhole"]
    R, t = ck.geometry.look_at(pin.center + np.array([0.4, -0.3, 0.0]), [0.0, 0.0, 0.0])
    c2 = ck.ParaPerspective.from_pinhole(ck.Pinhole(pin.K, R, t), c1.zbar)
    dm = ck.prepare_mesh(V, F, device=device)
    for cam in (c1, c2, c1, c1):
        got = ck.render_mesh(dm, None, cam, 32, 24, method="raycast", device=device)
        want = reference.render_mesh(V, F, cam, 32, 24)
        ok = ~reference.ambiguous_mesh(V, F, cam, 32, 24)
        assert (want.face[ok] >= 0).sum() > 20
        np.testing.assert_array_equal(got.face[ok], want.face[ok])
        np.testing.assert_array_equal(got.depth[ok], want.depth[ok])
    kept = dm.frame_bvh(c1.linear_stage())
    assert dm.frame_bvh(c1.linear_stage()) is kept
    assert dm.frame_bvh(c2.linear_stage()) is not kept
    # the frame is the camera's linear stage [R | t] alone: another zbar shares it
    c3 = ck.ParaPerspective(c1.K, c1.R, c1.t, zbar=1.3 * c1.zbar)
    np.testing.assert_array_equal(c3.linear_stage(), c1.linear_stage())
    assert dm.frame_bvh(c3.linear_stage()) is dm.frame_bvh(c1.linear_stage())
    got = ck.render_mesh(dm, None, c3, 32, 24, method="raycast", device=device)
    ok = ~reference.ambiguous_mesh(V, F, c3, 32, 24)
    np.testing.assert_array_equal(got.face[ok], reference.render_mesh(V, F, c3, 32, 24).face[ok])
    # the last FRAME_BVH_KEEP frames are kept (a batch of cameras builds each once), the least
    # recently used goes first
    kept2 = dm.frame_bvh(c2.linear_stage())
    assert dm.frame_bvh(c1.linear_stage()) is kept and dm.frame_bvh(c2.linear_stage()) is kept2
    others = [np.column_stack([c1.R, c1.t + [0.0, 0.0, 0.1 * (i + 1)]])
              for i in range(ck.mesh.FRAME_BVH_KEEP - 1)]
    for A in others:
        dm.frame_bvh(A)
    assert dm.frame_bvh(c2.linear_stage()) is kept2      # still among the last FRAME_BVH_KEEP
    assert dm.frame_bvh(c1.linear_stage()) is not kept   # the least recently used went out


@pytest.mark.parametrize("device", RAY_DEVICES)
def test_axis_parallel_rays_on_box_faces(device):
    """An orthographic camera looking along +z through a grid whose face boxes start and end
    exactly on the rays' x and y (direction components exactly 0)."""
    cam = ck.Orthographic(principal_point=(0.0, 0.0))  # pixel centre (c + 0.5, r + 0.5): the ray x, y
    n = 12
    xs = np.arange(n + 1) * 0.5
    X, Y = np.meshgrid(xs, xs)
    Z = 3.0 + 0.1 * np.sin(X + 2 * Y)
    V = np.column_stack([X.ravel(), Y.ravel(), Z.ravel()])
    a = (np.arange(n)[:, None] * (n + 1) + np.arange(n)).ravel()
    F = np.concatenate([np.column_stack([a, a + 1, a + n + 2]), np.column_stack([a, a + n + 2, a + n + 1])])
    got, _, _ = assert_mesh_matches(V, F, cam, 6, 6, device, "raycast")
    assert (got.face >= 0).all()


@pytest.mark.parametrize("device", RAY_DEVICES)
def test_ray_caster_faces_beyond_float32_and_huge_ray_directions(device):
    """A ground plane with vertices at +-1e39 (finite float64, infinite float32 box bounds), and
    a pinhole with f = 1e-160 (ray directions of length ~1e160)."""
    R, t = ck.geometry.look_at([0, -1.0, 0], [0, -0.8, 5.0])
    cams = [ck.Pinhole.from_intrinsics(f=30, cx=20, cy=15, R=R, t=t)]
    S = 1e39
    meshes = [(np.array([[-S, 0.0, -S], [S, 0.0, -S], [0.0, 0.0, S], [-0.5, -3.0, -1.0],
                         [1.5, -3.0, -1.0], [0.5, 3.0, 4.0]]), np.array([[0, 1, 2], [3, 4, 5]]))]
    f = 1e-160
    cams.append(ck.Pinhole.from_intrinsics(f=f, cx=20.0, cy=15.0, R=np.eye(3), t=[0.0, 0.0, 0.0]))
    meshes.append((np.array([[-1e3, -1e3, f], [1e3, -1e3, f], [1e3, 1e3, 2 * f], [-1e3, 1e3, 2 * f]]),
                   np.array([[0, 1, 2], [0, 2, 3]])))
    for cam, (V, F) in zip(cams, meshes):
        _, want, amb = assert_mesh_matches(V, F, cam, 40, 30, device, "raycast")
        assert (want.face[~amb] >= 0).sum() > 150


def shifted_cameras(W, H, o):
    """Pinhole, ScaledOrthographic, LinearPushbroom and ParaPerspective cameras of the default
    scene moved by o."""
    R, t = ck.geometry.look_at(np.array([0.4, -1.6, -3.2]) + o, o, up=(0.0, -1.0, 0.0))
    f = 1.4 * W
    pin = ck.Pinhole.from_intrinsics(f=f, cx=W / 2, cy=H / 2, R=R, t=t)
    ortho = ck.ScaledOrthographic(R, t, f / 3.6, principal_point=(W / 2, H / 2))
    vx = 2.4 / W
    C0 = R.T @ np.array([-vx * W / 2, 0.0, -3.6]) + o
    push = ck.LinearPushbroom.from_motion(C0, R.T @ np.array([vx, 0.0, 0.0]), R, f=f, cv=H / 2)
    return [pin, ortho, push, ck.ParaPerspective.from_pinhole(pin, 3.6)]


@pytest.mark.parametrize("device", RAY_DEVICES)
def test_ray_caster_far_from_the_world_origin(device):
    """A mesh at UTM-like coordinates (4e6 from the origin): the float32 BVH boxes are relative to
    the mesh's centre, so they stay as tight as at the origin (a pad relative to the world
    coordinates would be larger than the faces and every ray would test every face), and the
    buffers match the reference."""
    V0, F = ck.scenes.default_mesh()
    o = np.array([3.2e5, 4.1e6, 150.0])
    V = V0 + o
    dm = ck.prepare_mesh(V, F, device=device)
    P = V[F]
    size = P.max(1) - P.min(1)
    lo, hi = dm.boxes()
    grow = (hi.astype(np.float64) - lo) - size
    assert np.all(grow >= 0) and grow.max() < 1e-4, grow.max()
    np.testing.assert_array_equal(dm.centre, 0.5 * V.min(0) + 0.5 * V.max(0))
    for cam in shifted_cameras(32, 24, o):
        for method in methods_for(cam):
            _, want, amb = assert_mesh_matches(V, F, cam, 32, 24, device, method)
            assert (want.face[~amb] >= 0).sum() > 100


def _filtered_only(dm, cam, W, H, device):
    """The filtered caster's first launch alone: face holds each pixel's two possible hits
    (``slots_key``, >= 0), the first two of FILTER_SLOTS (its complement), or REDO for more."""
    which, params = raycast.ray_params((cam,), device)
    bvh, _ = dm.bvh()
    box = raycast.ray_box(dm)
    span = raycast.ray_spans(dm, (cam,), -np.inf, np.inf)
    tiles, total = raycast.ray_tiles(1, W, H)
    out = (wp.zeros(W * H, dtype=wp.float32, device=device), wp.zeros(W * H, dtype=wp.int64, device=device),
           wp.zeros((W * H, 3), dtype=wp.float32, device=device))
    wp.launch(kraycast.RAYCAST_FILTERED[which], dim=total, device=device,
              inputs=[wp.uint64(bvh.id), dm.rows32(), params, span, box[0], box[1], box[2], W, H, 0, tiles, 0, *out])
    return out[1].numpy().reshape(H, W)


#: The first launch's face value of a pixel it leaves to the exact traversal.
REDO = int(kfilter.REDO.value)


def _slots(k):
    """The two BVH items (-1: none) packed in the filtered caster's face values k >= 0."""
    return (k & 0xFFFFFFFF) - 1, (k >> 32) - 1


@pytest.mark.parametrize("device", RAY_DEVICES)
@pytest.mark.parametrize("copies", [3, kfilter.FILTER_SLOTS + 2])
def test_filtered_ray_caster_leaves_crowded_pixels_to_the_exact_one(device, copies):
    """Coincident copies of a mesh (exact depth ties: every copy a possible hit): three overflow
    the first pass's two slots and fit the second pass's FILTER_SLOTS; more than FILTER_SLOTS are
    cast exactly. Either way the buffers equal the reference's, ties to the lowest face; and
    a soup of overlapping triangles."""
    V0, F0 = ck.scenes.default_mesh()
    V = np.concatenate([V0] * copies)
    F = np.concatenate([F0 + k * len(V0) for k in range(copies)])
    cam = ck.scenes.default_cameras(32, 24)["Pinhole"]
    dm = ck.prepare_mesh(V, F, device=device)
    first = _filtered_only(dm, cam, 32, 24, device)
    got, want, amb = assert_mesh_matches(V, F, cam, 32, 24, device, "raycast")
    # every hit pixel has copies possible hits: more than the first pass's two slots; up to
    # FILTER_SLOTS are kept for the second launch, more are left to the exact traversal (REDO)
    np.testing.assert_array_equal(first < 0, want.face >= 0)
    np.testing.assert_array_equal(first == REDO, (want.face >= 0) & (copies > kfilter.FILTER_SLOTS))
    assert (want.face >= 0).sum() > 100
    assert (got.face[~amb & (want.face >= 0)] < len(F0)).all()  # the first copy wins every tie
    rng = np.random.default_rng(5)
    Vs, Fs = rng.uniform(-1, 1, (300, 3)), rng.integers(0, 300, (400, 3))
    assert_mesh_matches(Vs, Fs, cam, 32, 24, device, "raycast")


@pytest.mark.parametrize("device", RAY_DEVICES)
def test_filtered_ray_caster_slots_hold_the_owner(device):
    """The first launch's two slots hold each hit pixel's owner (the float32 filter never drops
    it), and empty slots are empty pixels; the mesh seen from outside and from inside."""
    assert REDO < 0 and (~REDO & 0xFFFFFFFF) > 2**31  # neither a slots key nor its complement
    V, F = ck.scenes.default_mesh()
    dm = ck.prepare_mesh(V, F, device=device)
    _, items = dm.bvh()
    items = items.numpy()
    inside = ck.Pinhole.from_intrinsics(f=20.0, cx=16, cy=12, R=np.eye(3), t=-V.mean(0))
    for cam in (ck.scenes.default_cameras(32, 24)["Pinhole"], inside):
        first = _filtered_only(dm, cam, 32, 24, device)
        want = ck.reference.render_mesh(V, F, cam, 32, 24)
        assert (first >= 0).all() and (want.face >= 0).sum() > 100
        s0, s1 = _slots(first)
        owners = np.where(s0 >= 0, items[s0], -1), np.where(s1 >= 0, items[s1], -1)
        hit = want.face >= 0
        assert ((owners[0] == want.face) | (owners[1] == want.face))[hit].all()
        assert (first[~hit] == 0).sum() > 0 and (first[hit] != 0).all()


@pytest.mark.parametrize("device", RAY_DEVICES)
@given(data=st.data())
def test_filtered_ray_caster_on_pixel_edges_and_vertices(device, data):
    """A fronto-parallel grid whose vertices and edges lie exactly on pixel centres, at random
    depth, scale and offset (every ray on an edge or a vertex: the float32 test is unsure there
    and the float64 test decides, as in the reference)."""
    n = data.draw(st.integers(2, 9))
    f = data.draw(st.sampled_from([1.0, 7.0, 1e3]))
    z = data.draw(st.floats(0.5, 1e4))
    o = data.draw(st.sampled_from([0.0, 1e3, 4e6]))
    cam = ck.Pinhole.from_intrinsics(f=f, cx=n / 2, cy=n / 2, R=np.eye(3), t=[-o, -o, 0.0])
    xs = (np.arange(n + 1) - n / 2 + 0.5) / f * z + o  # the pixel centres' rays at depth z
    X, Y = np.meshgrid(xs, xs)
    V = np.column_stack([X.ravel(), Y.ravel(), np.full(X.size, z)])
    a = (np.arange(n)[:, None] * (n + 1) + np.arange(n)).ravel()
    F = np.concatenate([np.column_stack([a, a + 1, a + n + 2]), np.column_stack([a, a + n + 2, a + n + 1])])
    assert_mesh_matches(V, F, cam, n + 1, n + 1, device, "raycast")


@pytest.mark.parametrize("device", RAY_DEVICES)
@given(data=st.data())
def test_ray_casters_equal_the_reference_on_every_pixel_near_edges(device, data):
    """Triangles whose edges pass within 1e-12 .. 1e-2 pixels of pixel centres (a shared-edge fan
    around a vertex placed on a pixel centre, then moved), at scales 1e-3 .. 1e3 and offsets up to
    4e6 from the world origin, seen head-on or obliquely: the ray casters' float64 test is the
    reference's, so their buffers equal it on every pixel, ambiguous ones included (the filter's
    float32 test may only send the float64 test more candidates, never fewer)."""
    scale = data.draw(st.sampled_from([1e-3, 1.0, 1e3]))
    o = np.array(data.draw(st.sampled_from([(0.0, 0.0, 0.0), (3.2e5, 4.1e6, 150.0), (-7e3, 2e2, 5e3)])))
    W = H = 9
    f = 6.0
    tilt = data.draw(st.floats(0.0, 1.2))
    R, t = ck.geometry.look_at(o + scale * np.array([np.sin(tilt), 0.0, -np.cos(tilt)]) * 4.0, o)
    cam = ck.Pinhole.from_intrinsics(f=f, cx=W / 2, cy=H / 2, R=R, t=t)
    # a vertex on the ray of pixel centre (4.5, 4.5) at depth 4 scale, nudged by delta pixels
    rng = np.random.default_rng(data.draw(st.integers(0, 2**31 - 1)))
    delta = data.draw(st.sampled_from([0.0, 1e-12, 1e-9, 1e-6, 1e-4, 1e-2])) * rng.choice([-1.0, 1.0], 2)
    C = cam.center
    d = cam.back_project(np.array([[4.5 + delta[0], 4.5 + delta[1]]]), np.array([1.0]))[0] - C
    hub = C + d * (4.0 * scale / (R[2] @ d))
    k = data.draw(st.integers(3, 9))
    ang = (np.arange(k) + rng.uniform(-0.3, 0.3, k)) * (2 * np.pi / k)  # around the hub
    rim = hub + scale * 3.0 * (np.outer(np.cos(ang), R[0]) + np.outer(np.sin(ang), R[1])
                               + np.outer(rng.uniform(-0.3, 0.3, k), R[2]))
    V = np.vstack([hub, rim])
    F = np.array([[0, 1 + j, 1 + (j + 1) % k] for j in range(k)])
    cull = data.draw(st.booleans())
    got = ck.render_mesh(V, F, cam, W, H, device=device, method="raycast", cull_backfaces=cull)
    want = reference.render_mesh(V, F, cam, W, H, cull_backfaces=cull)
    assert cull or (want.face >= 0).sum() >= 9  # the fan covers the centre pixel and its neighbours
    np.testing.assert_array_equal(got.face, want.face)
    np.testing.assert_array_equal(got.depth, want.depth)
    np.testing.assert_array_equal(got.bary, want.bary)


@pytest.mark.parametrize("device", RAY_DEVICES)
def test_ray_casters_where_float32_terms_overflow(device):
    """The default mesh 1e20 times larger (coordinates within float32's range, but the filter's
    float32 products beyond it: such a term rejects nothing, the float64 test decides), and a
    pinhole with f ~ 2e-307 (ray directions of 1.1e308 whose sum overflows float64: cast all the
    same)."""
    W, H = 24, 18
    V0, F0 = ck.scenes.default_mesh()
    S = 1e20
    R, t = ck.geometry.look_at(np.array([0.4, -1.6, -3.2]) * S, np.zeros(3), up=(0.0, -1.0, 0.0))
    cam = ck.Pinhole.from_intrinsics(f=30.0, cx=W / 2, cy=H / 2, R=R, t=t)
    for cull in (False, True):
        _, want, amb = assert_mesh_matches(V0 * S, F0, cam, W, H, device, "raycast", cull_backfaces=cull)
        assert (want.face[~amb] >= 0).sum() > 50
    cam = ck.Pinhole.from_intrinsics(f=31.5 / 1.7e308, cx=0.0, cy=0.0, R=np.eye(3), C=[0.0, 0.0, 0.0])
    O, D = cam.rays(np.array([[20.5, 20.5]]))
    with np.errstate(over="ignore"):
        assert np.isfinite(D).all() and not np.isfinite(D.sum())
    P = O[0] + 4e-309 * D[0]
    V = P + np.array([[-0.05, -0.05, 0.0], [0.06, -0.04, 0.0], [0.0, 0.07, 0.0]])
    got, want, _ = assert_mesh_matches(V, np.array([[0, 1, 2]]), cam, 32, 32, device, "raycast")
    assert want.face[20, 20] == 0 and got.face[20, 20] == 0


@pytest.mark.parametrize("device", RAY_DEVICES)
@pytest.mark.parametrize("seed", range(4))
def test_faces_seen_edge_on_are_ambiguous(device, seed):
    """A floor whose plane contains the camera centre and the rays of pixel row 12 (seen exactly
    edge-on: its float64 'hits' there are rounding noise, outside the faces' boxes, so which face
    wins depends on the traversal) with a box on it: the reference marks those pixels ambiguous
    and the casters equal it everywhere else."""
    W, H = 32, 24
    rng = np.random.default_rng(seed)
    eye = rng.uniform(-2, 2, 3) - [0.0, 0.0, 4.0]
    R, t = ck.geometry.look_at(eye, rng.uniform(-0.5, 0.5, 3))
    cam = ck.Pinhole.from_intrinsics(f=30.0, cx=16.0, cy=12.0, R=R, t=t)
    O, D = cam.rays(np.array([[0.5, 12.5], [31.5, 12.5]]))
    n = np.cross(D[0], D[1])
    n /= np.linalg.norm(n)
    a = D[0] + D[1]
    a /= np.linalg.norm(a)
    b = np.cross(n, a)
    g = np.linspace(-6, 6, 3)
    S, T = np.meshgrid(g, g)
    P = O[0] + 7.0 * a + S.ravel()[:, None] * a + T.ravel()[:, None] * b
    k = (np.arange(2)[:, None] * 3 + np.arange(2)).ravel()
    Ff = np.concatenate([np.column_stack([k, k + 1, k + 4]), np.column_stack([k, k + 4, k + 3])])
    box = trimesh.creation.box(extents=[1.0, 1.0, 1.0])
    Vb = O[0] + 5.0 * a + rng.uniform(-1, 1) * b + np.asarray(box.vertices) @ np.array([a, b, n]) * 1.3
    V = np.concatenate([P, Vb])
    F = np.concatenate([Ff, np.asarray(box.faces) + len(P)])
    _, want, amb = assert_mesh_matches(V, F, cam, W, H, device, "raycast")
    assert amb[12].any() and not amb[:10].any()


def depth_map_mesh(cam, W, H, depth_of_uv, diagonal=None):
    """A grid whose vertices are the back-projected centres of pixels -1..W, -1..H (the common
    depth-map mesh): every pixel centre of the image is a vertex shared by up to six faces."""
    cs, rs = np.meshgrid(np.arange(-1, W + 1) + 0.5, np.arange(-1, H + 1) + 0.5)
    uv = np.column_stack([cs.ravel(), rs.ravel()])
    V = cam.back_project(uv, depth_of_uv(uv))
    nx = W + 2
    F = []
    for r in range(H + 1):
        for c in range(W + 1):
            a, b, d, e = r * nx + c, r * nx + c + 1, (r + 1) * nx + c, (r + 1) * nx + c + 1
            F += [[a, b, e], [a, e, d]] if (r + c + (diagonal or 0)) % 2 else [[a, b, d], [b, e, d]]
    return V, np.array(F)


@pytest.mark.parametrize("device", RAY_DEVICES)
@pytest.mark.parametrize("seed", range(3))
def test_depth_map_meshes_are_watertight_on_every_pixel(device, seed):
    """Vertices exactly on the rays of pixel centres (a depth map turned into a mesh and seen by
    its own camera), so every pixel is ambiguous and none may be left out: the rasterizer covers
    each centre exactly once (front plus back count 1 on every pixel, ambiguous ones included)
    and both methods leave no hole, so a backing plane behind never shows through (edge
    functions of the form c_i . p, or Moeller-Trumbore, would leave holes there)."""
    rng = np.random.default_rng(seed)
    W, H = 24, 18
    R, t = ck.geometry.look_at(rng.normal(size=3) * 3, rng.normal(size=3) * 0.1)
    pin = ck.Pinhole.from_intrinsics(fx=rng.uniform(20, 80), fy=rng.uniform(20, 80),
                                     cx=W / 2 + rng.uniform(-1, 1), cy=H / 2, skew=rng.uniform(-2, 2),
                                     R=R, t=t)
    ortho = ck.ScaledOrthographic(R, [0.0, 0.0, 5.0], k=rng.uniform(5, 20),
                                  principal_point=(W / 2 + 0.25, H / 2))
    for cam in (pin, ortho):
        V, F = depth_map_mesh(cam, W, H, lambda uv: 3 + 0.5 * np.sin(uv[:, 0] / 7) + 0.3 * np.cos(uv[:, 1] / 5),
                              diagonal=seed)
        np.testing.assert_array_equal(coverage(V, F, cam, W, H, device).sum(-1), 1)
        # a backing quad at depth 10 behind the whole surface
        quad = cam.back_project(np.array([[-50.0, -50], [W + 50, -50], [W + 50, H + 50], [-50, H + 50]]),
                                np.full(4, 10.0))
        Vb = np.vstack([V, quad])
        n = len(V)
        Fb = np.vstack([F, [[n, n + 1, n + 2], [n, n + 2, n + 3]]])
        for method in ("raster", "raycast"):
            got = ck.render_mesh(Vb, Fb, cam, W, H, device=device, method=method)
            assert (got.face >= 0).all() and (got.face < len(F)).all(), method
        want = reference.render_mesh(Vb, Fb, cam, W, H)
        assert (want.face >= 0).all() and (want.face < len(F)).all()


@pytest.mark.parametrize("device", RAY_DEVICES)
@given(data=st.data())
def test_fans_around_a_vertex_on_a_pixel_centre_cover_it_once(device, data):
    """A fan of k faces around a vertex within 0 to 1e-9 px of a pixel centre, in a random plane,
    far from or near the world origin: exactly one face of the rasterizer covers the centre, and
    both casters and the reference hit the fan there."""
    rng = np.random.default_rng(data.draw(st.integers(0, 2**31 - 1)))
    W = H = 9
    eye = rng.normal(size=3)
    eye *= rng.uniform(2, 10) / np.linalg.norm(eye)
    off = rng.normal(size=3) * 10.0 ** data.draw(st.sampled_from([0, 3, 6]))
    R, t = ck.geometry.look_at(eye + off, off + rng.normal(size=3) * 0.1)
    f = rng.uniform(5, 500)
    cam = ck.Pinhole.from_intrinsics(f=f, cx=4.5 + rng.uniform(-0.3, 0.3), cy=4.5 + rng.uniform(-0.3, 0.3),
                                     skew=rng.uniform(-1, 1), R=R, t=t)
    d = rng.uniform(1, 8)
    eps = data.draw(st.sampled_from([0.0, 1e-16, 1e-13, 1e-10]))
    hub = cam.back_project(np.array([[4.5 + eps * rng.normal(), 4.5 + eps * rng.normal()]]), np.array([d]))[0]
    n = rng.normal(size=3)
    n /= np.linalg.norm(n)
    if abs(n @ R[2]) < 0.2:  # keep the fan's plane well away from edge-on
        n = R[2]
    a = np.cross(n, rng.normal(size=3))
    a /= np.linalg.norm(a)
    b = np.cross(n, a)
    k = data.draw(st.sampled_from([3, 4, 6, 8, 12, 32]))
    ang = (np.arange(k) + rng.uniform(-0.3, 0.3, k)) * (2 * np.pi / k)  # gaps below pi: a true fan
    ring = hub + (10 ** rng.uniform(-2, 0) * d / f * 3) * (np.cos(ang)[:, None] * a + np.sin(ang)[:, None] * b)
    V = np.vstack([hub, ring])
    F = np.array([[0, 1 + i, 1 + (i + 1) % k] for i in range(k)])
    assert coverage(V, F, cam, W, H, device)[4, 4].sum() == 1
    for method in ("raster", "raycast"):
        assert ck.render_mesh(V, F, cam, W, H, device=device, method=method).face[4, 4] >= 0
    assert reference.render_mesh(V, F, cam, W, H).face[4, 4] >= 0


@pytest.mark.parametrize("device", RAY_DEVICES)
def test_polylines_through_pixel_centres_leave_no_gap(device):
    """A line camera's closed polygon whose vertices lie on the rays of pixel centres: every
    pixel whose ray crosses the polygon hits a segment (the watertight segment test). The two
    outer pixels are left out: the polygon's closing segments lie along their rays."""
    W = 40
    cam = ck.LineCamera.from_params(alpha=15.0, x0=W / 2)
    u = np.arange(W) + 0.5
    front = cam.back_project(u, 2.0 + 0.3 * np.sin(u / 3))
    back = cam.back_project(u[::-1], np.full(W, 6.0))
    V = np.vstack([front, back])
    F = np.array([[i, (i + 1) % (2 * W)] for i in range(2 * W)])
    for got in (ck.render_mesh(V, F, cam, W, None, device=device, method="raycast"),
                reference.render_mesh(V, F, cam, W, None)):
        assert (got.face[1:-1] >= 0).all() and (got.face[1:-1] < W - 1).all()


@pytest.mark.parametrize("device", DEVICES)
@pytest.mark.parametrize("near", [None, 0.05, 1.5])
def test_faces_crossing_the_principal_plane_get_tight_boxes(device, near):
    """Faces crossing the principal plane are boxed by the part in front of the camera (or
    beyond near), points on the principal plane opening the box towards their direction: the
    buffers still equal the reference (random faces around the camera, many crossing it), and a
    ground plane under and behind the camera does not make every crossing face test the whole
    image (the box of such a face lies in the lower part)."""
    rng = np.random.default_rng(7)
    W, H = 40, 30
    R, t = ck.geometry.look_at([0.0, 0.0, 0.0], [0.1, 0.2, 1.0], up=(0, -1, 0))
    cam = ck.Pinhole.from_intrinsics(f=35.0, cx=W / 2, cy=H / 2, R=R, t=t)
    V = rng.normal(size=(60, 3)) * 3.0
    F = rng.integers(0, 60, size=(40, 3))
    F = F[(F[:, 0] != F[:, 1]) & (F[:, 1] != F[:, 2]) & (F[:, 0] != F[:, 2])]
    Hm = cam.raster_stage()[0]
    w = (np.column_stack([V, np.ones(len(V))]) @ Hm.T)[:, 2][F]
    assert ((w.min(1) < 0) & (w.max(1) > 0)).sum() > 10
    assert_mesh_matches(V, F, cam, W, H, device, "raster", near=near)
    # a ground strip y = 1 under the camera from z = -5 to z = 5: boxes of the crossing faces
    G = np.array([[-5.0, 1.0, -5.0], [5.0, 1.0, -5.0], [5.0, 1.0, 5.0], [-5.0, 1.0, 5.0]])
    GF = np.array([[0, 1, 2], [0, 2, 3]])
    bbox = wp.zeros(len(GF), dtype=wp.vec4i, device=device)
    tiles = wp.zeros(len(GF), dtype=wp.int64, device=device)
    wp.launch(kraster.raster_setup, dim=len(GF),
              inputs=[wp.array(G, dtype=wp.float64, device=device),
                      wp.array(GF.astype(np.int32), dtype=wp.int32, device=device),
                      wp.array([raster_params(cam)], dtype=kraster.RasterCam, device=device), W, H,
                      -np.inf if near is None else near, np.inf, 0, 0, bbox, tiles], device=device)
    b = bbox.numpy()
    want = reference.render_mesh(G, GF, cam, W, H, near=near)
    rows = np.nonzero((want.face >= 0).any(axis=1))[0]
    assert len(rows) and rows.min() > 3
    for f in range(2):
        if tiles.numpy()[f]:
            assert b[f][2] >= rows.min() - 1  # not the whole image: the box starts near the horizon
    assert_mesh_matches(G, GF, cam, W, H, device, "raster", near=near)


def test_filtered_caster_runs_on_the_installed_warp():
    """The installed Warp's BVH layout is one the filtered traversal reads, and its self-test
    passes on every device: a Warp release that changes either fails here (in CI) instead of
    slowing every ray cast down."""
    assert raycast.bvh_layout() in raycast.FILTER_LAYOUTS
    for device in DEVICES:
        for bvh in ("sah", "lbvh", "median"):
            assert raycast.ray_caster(device, bvh) == "filtered", (device, bvh)


@pytest.mark.parametrize("device", DEVICES)
def test_filter_that_fails_its_self_test_is_switched_off_with_one_warning(device, monkeypatch):
    """A filter whose rows are wrong (every triangle moved) disagrees with the exact caster on
    the self-test scene: it is switched off for that device and constructor with one warning
    saying so, and renders come from the exact caster, right; an unknown BVH layout likewise."""
    monkeypatch.setattr(raycast, "SELF_TESTS", {})
    right = raycast.filter_rows
    monkeypatch.setattr(raycast, "filter_rows", lambda X, c: right(X + 0.25, c))
    monkeypatch.setattr(ck.mesh, "filter_rows", raycast.filter_rows)
    V, F = ck.scenes.default_mesh()
    cam = ck.scenes.default_cameras(32, 24)["Pinhole"]
    with pytest.warns(RuntimeWarning, match=r"filtered ray caster is off .*disagrees with the exact caster") as rec:
        got = ck.render_mesh(V, F, cam, 32, 24, method="raycast", device=device)
        again = ck.render_mesh(V, F, cam, 32, 24, method="raycast", device=device)
    assert len([w for w in rec if "filtered ray caster" in str(w.message)]) == 1
    assert raycast.ray_caster(device) == "exact"
    want = reference.render_mesh(V, F, cam, 32, 24)
    ok = ~reference.ambiguous_mesh(V, F, cam, 32, 24)
    assert (got.face[ok] == want.face[ok]).all() and again.face.tobytes() == got.face.tobytes()
    monkeypatch.setattr(raycast, "SELF_TESTS", {})
    monkeypatch.setattr(raycast, "filter_rows", right)
    monkeypatch.setattr(ck.mesh, "filter_rows", right)
    monkeypatch.setattr(raycast, "FILTER_LAYOUTS", ("0" * 16,))
    with pytest.warns(RuntimeWarning, match=r"BVH layout \(fingerprint [0-9a-f]{16}\) is not one it was built for"):
        assert raycast.ray_caster(device, "lbvh") == "exact"
