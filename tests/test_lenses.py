"""The lens layer (``camkernels.cameras.lens``): valid domains, the Newton inverse across whole
images, depth kinds, ``from_colmap``'s checks and its depth choice, and strong fisheyes beyond 180
degrees through the kernels. The models' conformance with the reference is in
test_conformance.py; their agreement with OpenCV and COLMAP in test_lens_crosscheck.py."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import camkernels as ck
from camkernels import reference
from camkernels.cameras import lens

from _compare import assert_mesh_matches, assert_points_match
from _impls import DEVICES

pytestmark_devices = pytest.mark.skipif(not DEVICES, reason="no Warp device can compile kernels here")


def at_radius(r, n=64, seed=0):
    """Camera points in front whose perspective radius |(x, y)| / z is r (random azimuths and z)."""
    rng = np.random.default_rng(seed)
    phi = rng.uniform(0, 2 * np.pi, n)
    z = rng.uniform(0.5, 3.0, n)
    return np.column_stack([r * np.cos(phi) * z, r * np.sin(phi) * z, z])


def at_angle(theta, n=64, seed=0):
    """Camera points at ``theta`` off the optical axis (random azimuths and distances)."""
    rng = np.random.default_rng(seed)
    phi = rng.uniform(0, 2 * np.pi, n)
    d = rng.uniform(0.5, 3.0, n)
    return d[:, None] * np.column_stack([np.sin(theta) * np.cos(phi), np.sin(theta) * np.sin(phi),
                                         np.full(n, np.cos(theta))])


# --- valid domains ----------------------------------------------------------------------------

def test_opencv_domain_ends_where_the_radial_map_turns():
    """k1 = -0.5: r (1 - r^2 / 2) turns at r = sqrt(2/3); points just inside are imaged, just
    outside are not (they would fold back into the image), by the numpy model and the kernels."""
    cam = ck.OpenCVCamera(300, 300, 320, 240, k1=-0.5)
    assert cam.rho_max == pytest.approx(np.sqrt(2 / 3), rel=1e-12)
    inside, outside = at_radius(cam.rho_max * (1 - 1e-6)), at_radius(cam.rho_max * (1 + 1e-6))
    assert cam.project(inside).valid.all()
    assert not cam.project(outside).valid.any()
    for dev in DEVICES:
        assert ck.project_points(inside, cam, device=dev).valid.all()
        assert not ck.project_points(outside, cam, device=dev).valid.any()


def test_fisheye_domain_ends_where_theta_map_turns_and_at_pi():
    """k1 = -0.1: theta (1 - theta^2 / 10) turns at theta = sqrt(10/3); without distortion the
    domain is the whole sphere but the backward axis (range depth)."""
    cam = ck.FisheyeCamera(200, 200, 320, 240, k1=-0.1, depth="range")
    th = np.sqrt(10 / 3)
    assert cam.rho_max == pytest.approx(th, rel=1e-12)
    assert cam.project(at_angle(th * (1 - 1e-6))).valid.all()
    assert not cam.project(at_angle(th * (1 + 1e-6))).valid.any()
    free = ck.FisheyeCamera(100, 100, 320, 240, depth="range")
    assert free.rho_max == np.pi
    assert free.project(at_angle(np.pi * (1 - 1e-9))).valid.all()
    assert not free.project(np.array([[0.0, 0.0, -1.0]])).valid.any()
    # depth z images only the front half-space
    assert not free.with_depth("z").project(at_angle(np.pi / 2 + 1e-6)).valid.any()


def test_division_domain_for_a_positive_k():
    cam = ck.DivisionCamera(300, 300, 320, 240, k=0.2)
    r = 0.5 / np.sqrt(0.2)
    assert cam.project(at_radius(r * (1 - 1e-9))).valid.all()
    assert not cam.project(at_radius(r * (1 + 1e-6))).valid.any()


# --- the inverse across whole images ----------------------------------------------------------

STRONG = {
    "opencv barrel": ck.OpenCVCamera(250, 250, 32, 24, k1=-0.3, k2=0.08, p1=1e-3, p2=-2e-3, k3=-0.01,
                                     s1=1e-3, s3=-1e-3),
    "opencv rational": ck.OpenCVCamera(300, 290, 30, 25, k1=0.4, k2=0.1, k4=0.5, k5=0.05, k6=0.01),
    "fisheye 220 deg": ck.FisheyeCamera(16, 16, 32, 24, k1=0.02, k2=-3e-3, k3=2e-4, p1=1e-3, s2=-1e-3,
                                        depth="range"),
    "fisheye624": ck.from_colmap("RAD_TAN_THIN_PRISM_FISHEYE", 64, 48,
                                 [18, 18, 32, 24, 0.03, -0.01, 1e-3, -1e-4, 1e-5, -1e-6, 2e-3, -1e-3, 1e-3,
                                  -1e-4, 5e-4, 1e-4]),
    "fov": ck.FOVCamera(16, 16, 32, 24, omega=1.0),
    "division": ck.DivisionCamera(40, 40, 32, 24, k=-0.4),
    "eucm": ck.EUCMCamera(20, 20, 32, 24, alpha=0.6, beta=1.1, depth="range"),
    "equirectangular": ck.Equirectangular(64, 48),
}


@pytest.mark.parametrize("name", list(STRONG))
def test_every_pixel_round_trips_to_1e6_px(name):
    """pixel -> ray -> pixel over every pixel centre and the image's corners; pixels with no
    ray are NaN and back_project refuses them."""
    cam = STRONG[name]
    u, v = np.meshgrid(np.arange(64) + 0.5, np.arange(48) + 0.5)
    uv = np.vstack([np.column_stack([u.ravel(), v.ravel()]), [[0, 0], [64, 0], [0, 48], [64, 48]]])
    O, D = cam.rays(uv)
    has = np.all(np.isfinite(D), axis=1)
    assert has.mean() > 0.5
    p = cam.project(O[has] + 1.7 * D[has])
    assert p.valid.all()
    np.testing.assert_allclose(p.uv, uv[has], rtol=0, atol=1e-6)
    np.testing.assert_allclose(p.depth, 1.7, rtol=1e-12)
    if not has.all():
        with pytest.raises(ValueError, match="no ray"):
            cam.back_project(uv, 1.0)


def test_strong_fisheye_corners_see_behind_the_camera():
    """The 220-degree fisheye's corner pixels look more than 90 degrees off the axis."""
    cam = STRONG["fisheye 220 deg"]
    _, D = cam.rays(np.array([[0.5, 0.5], [32.0, 24.0]]))
    assert D[0, 2] < 0 < D[1, 2]


@settings(max_examples=60, deadline=None)
@given(st.floats(-0.6, 0.6), st.floats(-0.2, 0.2), st.floats(-0.05, 0.05), st.floats(-5e-3, 5e-3),
       st.floats(-5e-3, 5e-3), st.floats(0.0, 0.9), st.floats(0.0, 0.9))
def test_newton_inverts_the_polynomial_wherever_it_converges(k1, k2, k3, p1, p2, x, y):
    """Random coefficients and points inside the valid domain: the iteration returns the point
    (to 1e-9) or NaN (never another value)."""
    cam = ck.OpenCVCamera(1, 1, 0, 0, k1=k1, k2=k2, k3=k3, p1=p1, p2=p2)
    if x * x + y * y >= cam.rho_max ** 2 * 0.99:
        return
    ad, bd = cam.distorted(np.array([x]), np.array([y]))
    a, b = lens.newton(cam.coeffs, cam.rho_max ** 2, ad, bd)
    if np.isfinite(a[0]):
        fa, fb = cam.distorted(a, b)
        assert abs(fa[0] - ad[0]) <= 1e-11 and abs(fb[0] - bd[0]) <= 1e-11
        assert a[0] ** 2 + b[0] ** 2 <= cam.rho_max ** 2


# --- depth kinds --------------------------------------------------------------------------------

@pytestmark_devices
@pytest.mark.parametrize("device", DEVICES)
def test_the_owner_follows_the_depth_kind_asked_for(device):
    """Two splats over the centre pixel: the off-axis one is nearer in z, the on-axis one nearer
    in range; each depth kind keeps its nearest, in the kernels as in the reference."""
    X = np.array([[0.0, 0.0, 2.0], [0.7, 0.0, 1.9]])  # ranges 2.0 and 2.02
    for depth, owner in (("z", 1), ("range", 0)):
        cam = ck.OpenCVCamera(10, 10, 16, 16, depth=depth)
        got, want, _ = assert_points_match(X, cam, 32, 32, device, radius=5.0)
        assert want.index[16, 16] == owner == got.index[16, 16]
        assert want.depth[16, 16] == np.float32(2.0 if depth == "range" else 1.9)


def test_a_pinhole_reporting_range_is_the_distortion_free_lens():
    cam = ck.from_colmap("PINHOLE", 64, 48, [50, 55, 32, 24], depth="range")
    pin = ck.from_colmap("PINHOLE", 64, 48, [50, 55, 32, 24])
    assert isinstance(pin, ck.Pinhole) and cam.depth == "range"
    X = at_radius(0.3)
    np.testing.assert_allclose(cam.project(X).uv, pin.project(X).uv, rtol=0, atol=1e-12)
    np.testing.assert_allclose(cam.project(X).depth, np.linalg.norm(X, axis=1), rtol=1e-15)


# --- strong lenses through the kernels ------------------------------------------------------------

def room():
    """A closed box around the origin (a room), faces inward."""
    import trimesh

    box = trimesh.creation.box(extents=(6.0, 5.0, 4.0))
    return box.vertices + [0.3, -0.2, 0.1], box.faces[:, ::-1]


@pytestmark_devices
@pytest.mark.parametrize("device", DEVICES)
@pytest.mark.parametrize("name", ["fisheye 220 deg", "equirectangular", "eucm"])
def test_strong_lenses_render_a_room_as_the_reference(name, device):
    """Every pixel sees the room, behind the camera plane too; kernels equal the reference."""
    cam = STRONG[name]
    V, F = room()
    got, want, _ = assert_mesh_matches(V, F, cam, 64, 48, device, "raycast")
    assert (want.face >= 0).mean() > 0.5
    rng = np.random.default_rng(2)
    X = rng.uniform(-2.5, 2.5, (4000, 3))
    assert_points_match(X, cam, 64, 48, device, k=2)


def test_method_auto_ray_casts_lens_cameras():
    V, F = room()
    cam = STRONG["opencv barrel"]
    with pytest.raises(ValueError, match="raycast"):
        ck.render_mesh(V, F, cam, 64, 48, method="raster", device=DEVICES[0] if DEVICES else None)
    if DEVICES:
        a = ck.render_mesh(V, F, cam, 64, 48, device=DEVICES[0])
        b = ck.render_mesh(V, F, cam, 64, 48, device=DEVICES[0], method="raycast")
        assert a.face.tobytes() == b.face.tobytes()


# --- from_colmap -----------------------------------------------------------------------------------

def test_from_colmap_refuses_bad_input_by_name():
    with pytest.raises(ValueError, match="unknown COLMAP camera model 'OPENCV5'"):
        ck.from_colmap("OPENCV5", 64, 48, [1, 1, 1, 1])
    with pytest.raises(ValueError, match="OPENCV takes 8 parameters"):
        ck.from_colmap("OPENCV", 64, 48, [1, 1, 1, 1])
    with pytest.raises(ValueError, match="finite"):
        ck.from_colmap("SIMPLE_RADIAL", 64, 48, [100, 32, 24, np.nan])
    with pytest.raises(ValueError, match="width"):
        ck.from_colmap("SIMPLE_PINHOLE", 0, 48, [100, 32, 24])
    with pytest.raises(ValueError, match="fx"):
        ck.from_colmap("PINHOLE", 64, 48, [-1, 1, 32, 24])
    assert isinstance(ck.from_colmap(4, 64, 48, [50, 50, 32, 24, 0, 0, 0, 0]), ck.OpenCVCamera)


def test_from_colmap_picks_range_depth_beyond_180_degrees():
    narrow = ck.from_colmap("OPENCV_FISHEYE", 640, 480, [300, 300, 320, 240, 0.01, 0, 0, 0])
    wide = ck.from_colmap("OPENCV_FISHEYE", 640, 480, [100, 100, 320, 240, 0.01, 0, 0, 0])
    assert narrow.depth == "z" and wide.depth == "range"
    assert ck.from_colmap("EQUIRECTANGULAR", 640, 320, [640, 320]).depth == "range"
    assert ck.from_colmap("OPENCV_FISHEYE", 640, 480, [100, 100, 320, 240, 0.01, 0, 0, 0], depth="z").depth == "z"


def test_reference_and_numpy_agree_on_lens_depths():
    cam = STRONG["fisheye 220 deg"]
    X = np.random.default_rng(5).uniform(-2, 2, (500, 3))
    p = cam.project(X)
    b = reference.render_points(X, cam, 64, 48)
    hit = b.index >= 0
    np.testing.assert_array_equal(b.depth[hit], p.depth[b.index[hit]].astype(np.float32))


@pytestmark_devices
@pytest.mark.parametrize("device", DEVICES)
def test_ray_tables_are_shared_by_intrinsics_and_kept_while_used(device):
    """Cameras of one lens at other poses share one ray table per image size; a camera whose
    table left the cache still renders as the reference (its parameters hold their table)."""
    from camkernels import raycast

    V, F = room()
    base = STRONG["fisheye 220 deg"]
    moved = base.with_pose(C=[0.2, -0.1, 0.3])
    raycast.RAY_TABLES.clear()
    first = ck.render_mesh(V, F, base, 64, 48, device=device)
    ck.render_mesh(V, F, moved, 64, 48, device=device)
    assert len(raycast.RAY_TABLES) == 1
    for w in range(30, 30 + raycast.RAY_TABLES_KEEP + 1):  # other sizes push the first table out
        ck.render_mesh(V, F, base.with_pose(C=[0.1, 0, 0]), w, 20, device=device)
    assert len(raycast.RAY_TABLES) == raycast.RAY_TABLES_KEEP
    again = ck.render_mesh(V, F, base, 64, 48, device=device)  # kept on the camera: same table
    assert again.face.tobytes() == first.face.tobytes() and again.depth.tobytes() == first.depth.tobytes()
    assert_mesh_matches(V, F, moved, 64, 48, device, "raycast")
