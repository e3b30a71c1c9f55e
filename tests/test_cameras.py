"""Every camera model against its defining formula, its inverse, and its validation."""

import numpy as np
import pytest
from hypothesis import assume, given
from hypothesis import strategies as st

import camkernels as ck
from camkernels import geometry

from _strategies import MODELS, cameras, rotation2, rotations, scale_for


def homog(X):
    return np.column_stack([X, np.ones(len(X))])


def sample(camera, n=64, seed=0):
    rng = np.random.default_rng(seed)
    return rng.uniform(-1, 1, (n, camera.world_dim)) * scale_for(camera)


# --- each model against its own formula --------------------------------------------------

@given(data=st.data())
def test_pinhole_is_K_R_t(data):
    cam = data.draw(cameras("Pinhole", 32, 24))
    X = sample(cam)
    P = cam.K @ np.column_stack([cam.R, cam.t])
    x = homog(X) @ P.T
    pr = cam.project(X)
    np.testing.assert_allclose(pr.uv, x[:, :2] / x[:, 2:], rtol=1e-12, atol=1e-9)
    np.testing.assert_allclose(pr.depth, (X @ cam.R.T + cam.t)[:, 2], rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(pr.depth, geometry.depth(P, X), rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(cam.matrix(), P)
    np.testing.assert_allclose(cam.matrix(), cam.K @ cam.R @ np.column_stack([np.eye(3), -cam.center]),
                               atol=1e-9 * np.abs(P).max())
    assert pr.valid.all()


def test_pinhole_constructors_agree():
    R, t = geometry.look_at([1.0, 2.0, -5.0], [0.0, 0.0, 0.0])
    a = ck.Pinhole.from_intrinsics(fx=500, fy=510, cx=320, cy=240, skew=2.0, R=R, t=t)
    b = ck.Pinhole(a.K, R, C=a.center)
    c = ck.Pinhole.from_matrix(-3.0 * a.matrix())
    d = ck.Pinhole.from_intrinsics(f=500, cx=320, cy=240, R=R, C=a.center)
    for o in (b, c):
        np.testing.assert_allclose(o.K, a.K, atol=1e-9)
        np.testing.assert_allclose(o.R, a.R, atol=1e-12)
        np.testing.assert_allclose(o.t, a.t, atol=1e-9)
    assert d.fx == d.fy == 500 and d.skew == 0
    assert (a.fx, a.fy, a.cx, a.cy, a.skew) == (500, 510, 320, 240, 2.0)


def test_pinhole_validity_behind_and_on_principal_plane():
    cam = ck.Pinhole.from_intrinsics(f=10, cx=5, cy=5)
    pr = cam.project(np.array([[0, 0, 1.0], [0, 0, 0.0], [0, 0, -1.0], [1, 1, 0.0], [np.inf, 0, 1]]))
    assert pr.valid.tolist() == [True, False, False, False, False]
    assert np.isnan(pr.uv[1:]).all()
    assert pr.depth[2] == -1.0


def test_projective_finite_matches_P_and_hz_depth():
    R, t = geometry.look_at([0.5, -1.0, -4.0], [0.0, 0.0, 0.0])
    pin = ck.Pinhole.from_intrinsics(fx=300, fy=280, cx=20, cy=10, skew=3, R=R, t=t)
    for lam in (1.0, -0.01, 7.5):
        P = lam * pin.matrix()
        cam = ck.ProjectiveCamera(P)
        assert cam.is_finite and cam.classification == "finite" and cam.kind == "pinhole"
        X = sample(cam, seed=1)
        x = homog(X) @ P.T
        pr = cam.project(X)
        np.testing.assert_allclose(pr.uv, x[:, :2] / x[:, 2:], rtol=1e-11)
        np.testing.assert_allclose(pr.depth, geometry.depth(P, X), rtol=1e-11)
        np.testing.assert_allclose(pr.depth, pin.project(X).depth, rtol=1e-11)


@given(data=st.data())
def test_projective_at_infinity(data):
    cam = data.draw(cameras("ProjectiveCamera(at infinity)", 32, 24))
    assert not cam.is_finite and cam.kind == "projective_at_infinity"
    P = cam.P
    X = sample(cam, seed=2)
    x = homog(X) @ P.T
    pr = cam.project(X)
    np.testing.assert_allclose(pr.uv, x[:, :2] / x[:, 2:], rtol=1e-10, atol=1e-9)
    d = geometry.viewing_direction(P)
    np.testing.assert_allclose(P[:, :3] @ d, 0, atol=1e-12 * np.abs(P).max())
    np.testing.assert_allclose(pr.depth, X @ d, atol=1e-12)
    # parallel projection: moving along d changes depth, not the image
    pr2 = cam.project(X + 0.3 * d)
    np.testing.assert_allclose(pr2.uv, pr.uv, rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(pr2.depth, pr.depth + 0.3, atol=1e-12)


def test_projective_camera_on_affine_matrix_equals_affine_camera():
    aff = ck.AffineCamera(np.array([[2.0, 0.1, 0.3, 1.0], [0.0, 1.5, -0.2, 2.0], [0, 0, 0, 1]]))
    cam = ck.ProjectiveCamera(-4.0 * aff.matrix())
    assert cam.classification == "affine"
    X = sample(aff, seed=3)
    a, b = aff.project(X), cam.project(X)
    np.testing.assert_allclose(a.uv, b.uv, rtol=1e-12)
    np.testing.assert_allclose(a.depth, b.depth, atol=1e-12)


@pytest.mark.parametrize("model", ["Orthographic", "ScaledOrthographic", "WeakPerspective", "AffineCamera"])
@given(data=st.data())
def test_affine_family_matrix_forms(model, data):
    cam = data.draw(cameras(model, 32, 24))
    P = cam.matrix()
    assert np.all(P[2] == [0, 0, 0, 1])
    X = sample(cam, seed=4)
    pr = cam.project(X)
    np.testing.assert_allclose(pr.uv, homog(X) @ P[:2].T, rtol=1e-12, atol=1e-9)
    np.testing.assert_allclose(pr.depth, X @ cam.R[2] + cam.t[2], atol=1e-12)
    r1, r2 = cam.R[0], cam.R[1]
    pp = cam.x0
    rows = np.array([np.append(r1, cam.t[0]), np.append(r2, cam.t[1])])
    if model == "Orthographic":
        expect = rows
    elif model == "ScaledOrthographic":
        expect = cam.k * rows
    elif model == "WeakPerspective":
        expect = np.diag([cam.alpha_x, cam.alpha_y]) @ rows
    else:
        expect = cam.K2 @ rows
    expect[:, 3] += pp
    np.testing.assert_allclose(P[:2], expect, atol=1e-12 * np.abs(P).max())
    # the class each model belongs to, known from how it was built (not from K2 by the rule
    # affine_class applies): the strategy draws k = f / dist >= 4.8 != 1; a weak perspective
    # camera is only "weak_perspective" when its two scales differ and the affine one only
    # "affine" when it has skew, so draws without (measure zero, but hypothesis tries round
    # numbers) are skipped
    if model == "WeakPerspective":
        assume(abs(cam.alpha_x - cam.alpha_y) > 1e-6 * cam.alpha_x)
    if model == "AffineCamera":
        assume(abs(cam.K2[0, 1]) > 1e-6 * cam.K2[0, 0])
    known = {"Orthographic": "orthographic", "ScaledOrthographic": "scaled_orthographic",
             "WeakPerspective": "weak_perspective", "AffineCamera": "affine"}[model]
    assert cam.affine_class() == known
    assert cam.is_orthographic() == (model == "Orthographic")
    # the raw matrix, at any scale, lands in the same class
    assert ck.AffineCamera(-2.5 * P).affine_class() == known


def test_affine_classes_of_known_cameras():
    """Each rung of the hierarchy (H&Z 6.3.4) from parameters whose class is known, including the
    boundary cases: equal weak-perspective scales are scaled orthographic, k = 1 is orthographic,
    an AffineCamera without skew is weak perspective."""
    R = geometry.look_at([1, 2, 3], [0, 0, 0])[0]
    t = np.array([0.1, 0.2, 0.3])
    cases = [
        (ck.Orthographic(R, t, principal_point=(3, 4)), "orthographic"),
        (ck.ScaledOrthographic(R, t, 1.0), "orthographic"),
        (ck.ScaledOrthographic(R, t, 0.5), "scaled_orthographic"),
        (ck.WeakPerspective(R, t, 2.0, 2.0), "scaled_orthographic"),
        (ck.WeakPerspective(R, t, 1.0, 1.0), "orthographic"),
        (ck.WeakPerspective(R, t, 2.0, 2.5), "weak_perspective"),
        (ck.AffineCamera.from_pinhole(ck.Pinhole.from_intrinsics(fx=3, fy=4, R=R, t=t), 1.0),
         "weak_perspective"),
        (ck.AffineCamera.from_pinhole(ck.Pinhole.from_intrinsics(fx=3, fy=3, skew=0.5, R=R, t=t),
                                      1.0), "affine"),
        (ck.AffineCamera(np.array([[1.0, 0, 0, 5], [0, 1, 0, 6], [0, 0, 0, 1]])), "orthographic"),
        (ck.AffineCamera(np.array([[0, 3.0, 0, 5], [0, 0, 3, 6], [0, 0, 0, 1]])), "scaled_orthographic"),
        (ck.AffineCamera(np.array([[0, 3.0, 0, 5], [0, 0, 3, 6], [0, 0, 0, 3]])), "orthographic"),
        (ck.AffineCamera(np.array([[2.0, 0, 0, 5], [0, 3, 0, 6], [0, 0, 0, 1]])), "weak_perspective"),
        (ck.AffineCamera(np.array([[2.0, 1, 0, 5], [0, 3, 0, 6], [0, 0, 0, 1]])), "affine"),
        # rows orthogonal but of different lengths after a rotation: weak perspective
        (ck.AffineCamera(np.vstack([np.append(2 * R[0], 0), np.append(3 * R[1], 0), [0, 0, 0, 1]])),
         "weak_perspective"),
    ]
    for cam, known in cases:
        assert cam.affine_class() == known, (cam, known)
        assert ck.AffineCamera(cam.matrix()).affine_class() == known


def test_affine_hierarchy_and_decomposition():
    R = geometry.look_at([1, 2, 3], [0, 0, 0])[0]
    t = np.array([0.1, 0.2, 0.3])
    assert ck.Orthographic(R, t).affine_class() == "orthographic"
    assert ck.Orthographic(R, t).is_orthographic()
    assert ck.ScaledOrthographic(R, t, 2.0).affine_class() == "scaled_orthographic"
    assert ck.WeakPerspective(R, t, 2.0, 3.0).affine_class() == "weak_perspective"
    K = np.array([[2.0, 0.5, 0], [0, 3.0, 0], [0, 0, 1]])
    pin = ck.Pinhole(K, R, t)
    aff = ck.AffineCamera.from_pinhole(pin, 1.0)
    assert aff.affine_class() == "affine" and not aff.is_orthographic()
    # Gram-Schmidt decomposition of a raw matrix reproduces it
    P = np.array([[1.0, 2.0, 3.0, 4.0], [-1.0, 0.5, 2.0, 1.0], [0, 0, 0, 2.0]])
    cam = ck.AffineCamera(P)
    K2, Rr, t2 = cam.decompose()
    assert K2[1, 0] == 0 and K2[0, 0] > 0 and K2[1, 1] > 0
    np.testing.assert_allclose(Rr @ Rr.T, np.eye(3), atol=1e-12)
    assert np.linalg.det(Rr) == pytest.approx(1.0)
    np.testing.assert_allclose(K2 @ Rr[:2], P[:2, :3] / 2.0, atol=1e-12)
    np.testing.assert_allclose(K2 @ t2, P[:2, 3] / 2.0, atol=1e-12)
    np.testing.assert_allclose(cam.matrix(), P / 2.0, atol=1e-12)
    # depth: distance along r1 x r2 from the plane through the origin, shifted by depth_offset
    X = np.array([[0.3, -0.2, 0.9]])
    d = np.cross(P[0, :3], P[1, :3])
    d /= np.linalg.norm(d)
    assert cam.project(X).depth[0] == pytest.approx(X[0] @ d)
    assert ck.AffineCamera(P, depth_offset=2.0).project(X).depth[0] == pytest.approx(X[0] @ d + 2)


def test_affine_keeps_parallel_lines_parallel_and_sees_negative_depth():
    cam = ck.AffineCamera(np.array([[1.0, 2.0, 3.0, 4.0], [-1.0, 0.5, 2.0, 1.0], [0, 0, 0, 1.0]]))
    rng = np.random.default_rng(5)
    d = rng.normal(size=3)
    a, b = rng.normal(size=(2, 3))
    ia = cam.project(np.array([a, a + d])).uv
    ib = cam.project(np.array([b, b + 2.5 * d])).uv
    da, db = ia[1] - ia[0], ib[1] - ib[0]
    assert abs(da[0] * db[1] - da[1] * db[0]) < 1e-12 * np.linalg.norm(da) * np.linalg.norm(db)
    pr = cam.project(np.array([-100 * cam.viewing_direction]))
    assert pr.valid[0] and pr.depth[0] == pytest.approx(-100)


def test_weak_perspective_from_pinhole_equals_pinhole_on_plane_zbar():
    R, t = geometry.look_at([0.3, -0.4, -6.0], [0.0, 0.0, 0.0])
    pin = ck.Pinhole.from_intrinsics(fx=400, fy=380, cx=50, cy=40, R=R, t=t)
    zbar = 5.5
    wp_ = ck.WeakPerspective.from_pinhole(pin, zbar)
    assert wp_.alpha_x == pytest.approx(400 / zbar) and wp_.alpha_y == pytest.approx(380 / zbar)
    rng = np.random.default_rng(6)
    uv = rng.uniform(0, 100, (50, 2))
    X = pin.back_project(uv, zbar)  # points on the plane z = zbar
    np.testing.assert_allclose(wp_.project(X).uv, uv, rtol=1e-12)
    np.testing.assert_allclose(pin.project(X).uv, uv, rtol=1e-12)
    with pytest.raises(ValueError, match="skew"):
        ck.WeakPerspective.from_pinhole(ck.Pinhole.from_intrinsics(f=1, skew=0.1), 1.0)
    skewed = ck.Pinhole.from_intrinsics(fx=400, fy=380, cx=50, cy=40, skew=7, R=R, t=t)
    np.testing.assert_allclose(ck.AffineCamera.from_pinhole(skewed, zbar).project(
        skewed.back_project(uv, zbar)).uv, uv, rtol=1e-12)


def test_paraperspective_formula_and_second_order_error():
    R, t = geometry.look_at([0.3, -0.4, -6.0], [0.0, 0.0, 0.0])
    pin = ck.Pinhole.from_intrinsics(fx=400, fy=380, cx=50, cy=40, skew=5, R=R, t=t)
    zbar = 6.0
    para = ck.ParaPerspective.from_pinhole(pin, zbar)
    rng = np.random.default_rng(7)
    X = rng.uniform(-1, 1, (40, 3))
    c = X @ R.T + t
    g = (2 * zbar - c[:, 2]) / zbar**2
    u = (400 * c[:, 0] + 5 * c[:, 1]) * g + 50
    v = 380 * c[:, 1] * g + 40
    np.testing.assert_allclose(para.project(X).uv, np.column_stack([u, v]), rtol=1e-12)
    # error against the pinhole is O((dZ/Z)^2): halving dZ quarters it (weak perspective: halves)
    uv0 = np.array([[60.0, 30.0]])
    weak = ck.AffineCamera.from_pinhole(pin, zbar)
    errs_p, errs_w = [], []
    for dz in (0.4, 0.2, 0.1, 0.05):
        Xd = pin.back_project(uv0, zbar + dz)
        errs_p.append(np.linalg.norm(para.project(Xd).uv - uv0))
        errs_w.append(np.linalg.norm(weak.project(Xd).uv - uv0))
    rp = np.array(errs_p[:-1]) / np.array(errs_p[1:])
    rw = np.array(errs_w[:-1]) / np.array(errs_w[1:])
    np.testing.assert_allclose(rp, 4.0, rtol=0.1)
    np.testing.assert_allclose(rw, 2.0, rtol=0.1)


def test_paraperspective_domain_and_no_rays():
    para = ck.ParaPerspective(np.diag([10.0, 10.0, 1.0]), zbar=2.0)
    pr = para.project(np.array([[0, 0, 1.0], [0, 0, 3.9], [0, 0, 4.0], [0, 0, 4.5], [0, 0, 0.0]]))
    assert pr.valid.tolist() == [True, True, False, False, False]
    with pytest.raises(TypeError, match="curves"):
        para.rays(np.zeros((1, 2)))


def test_paraperspective_images_lines_as_parabolas():
    para = ck.ParaPerspective(np.diag([10.0, 10.0, 1.0]), zbar=2.0)
    s = np.linspace(-0.5, 0.5, 7)
    X = np.array([0.1, 0.2, 2.0]) + s[:, None] * np.array([0.3, -0.1, 0.5])
    uv = para.project(X).uv
    # u(s) and v(s) are quadratics in s: third differences vanish, second do not
    for k in (0, 1):
        d3 = np.diff(uv[:, k], 3)
        np.testing.assert_allclose(d3, 0, atol=1e-10)
    assert np.abs(np.diff(uv[:, 0], 2)).max() > 1e-4


@given(data=st.data())
def test_pushbroom_from_motion_is_the_moving_sensor(data):
    R = data.draw(rotations())
    C0 = np.array(data.draw(st.lists(st.floats(-3, 3), min_size=3, max_size=3)))
    V = R.T @ np.array([data.draw(st.floats(0.1, 2.0)) * data.draw(st.sampled_from([-1, 1])),
                        data.draw(st.floats(-1, 1)), data.draw(st.floats(-1, 1))])
    f, cv = data.draw(st.floats(1, 500)), data.draw(st.floats(-50, 50))
    cam = ck.LinearPushbroom.from_motion(C0, V, R, f=f, cv=cv)
    rng = np.random.default_rng(8)
    X = rng.uniform(-5, 5, (30, 3))
    r1, r2, r3 = R
    u = ((X - C0) @ r1) / (r1 @ V)
    Cu = C0 + u[:, None] * V
    np.testing.assert_allclose(np.einsum("nk,k->n", X - Cu, r1), 0, atol=1e-9)
    y, z = (X - Cu) @ r2, (X - Cu) @ r3
    pr = cam.project(X)
    front = z > 1e-9
    np.testing.assert_allclose(pr.uv[front, 0], u[front], rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(pr.uv[front, 1], f * y[front] / z[front] + cv, rtol=1e-8, atol=1e-7)
    np.testing.assert_allclose(pr.depth, z, rtol=1e-9, atol=1e-9)
    assert (pr.valid == (z > 0)).all() or np.min(np.abs(z)) < 1e-9
    np.testing.assert_allclose(cam.sensor_center(u), Cu, atol=1e-8)


def test_pushbroom_images_lines_as_hyperbolas():
    R, _ = geometry.look_at([0, 0, -5.0], [0.0, 0.0, 0.0])
    cam = ck.LinearPushbroom.from_motion([0, 0, -5.0], [0.02, 0.005, 0.01], R, f=100, cv=20)
    s = np.linspace(-1, 1, 9)
    X = np.array([0.2, -0.1, 0.3]) + s[:, None] * np.array([0.5, 0.7, 0.4])
    uv = cam.project(X).uv
    u, v = uv[:, 0], uv[:, 1]
    A = np.column_stack([u * v, u, v, np.ones_like(u)])
    sv = np.linalg.svd(A / np.abs(A).max(axis=0), compute_uv=False)
    assert sv[-1] < 1e-10 * sv[0]          # a u v + b u + c v + d = 0 holds on the line
    assert np.abs(np.diff(v, 2)).max() > 1e-3  # and the image is not a straight line
    B = np.column_stack([u, v, np.ones_like(u)])
    assert np.linalg.svd(B / np.abs(B).max(axis=0), compute_uv=False)[-1] > 1e-6


def test_line_camera_from_params():
    th, c = 0.4, np.array([0.5, -3.0])
    cam = ck.LineCamera.from_params(50.0, 10.0, theta=th, c=c)
    R2 = rotation2(th)
    X = np.random.default_rng(9).uniform(-1, 1, (20, 2))
    xc = (X - c) @ R2.T
    pr = cam.project(X)
    np.testing.assert_allclose(pr.uv, 50 * xc[:, 0] / xc[:, 1] + 10, rtol=1e-12)
    np.testing.assert_allclose(pr.depth, xc[:, 1], rtol=1e-12)
    np.testing.assert_allclose(cam.center, c, atol=1e-12)
    K2, Rd, cd = cam.decompose()
    np.testing.assert_allclose(K2, [[50, 10], [0, 1]], atol=1e-12)
    np.testing.assert_allclose(Rd, R2, atol=1e-12)
    np.testing.assert_allclose(K2 @ Rd @ np.column_stack([np.eye(2), -cd]), cam.matrix(), atol=1e-12)
    # -P is the camera turned around: same coordinate, opposite depth
    flipped = ck.LineCamera(-cam.matrix())
    np.testing.assert_allclose(flipped.project(X).depth, -pr.depth)
    assert not flipped.project(X).valid.any()


# --- the same theory on random cameras ---------------------------------------------------

def _pixels(rng, n=12):
    return rng.uniform([0, 0], [32, 24], (n, 2))


@given(data=st.data())
def test_weak_perspective_equals_pinhole_on_plane_zbar_random(data):
    """H&Z 6.3.3: the weak perspective camera of a pinhole about Z̄ images every point of the
    plane z = Z̄ exactly where the pinhole does; off it, at depth z, it scales the pinhole image
    about the principal point by z / Z̄."""
    pin = data.draw(cameras("Pinhole", 32, 24))
    zbar = pin.t[2] * data.draw(st.floats(0.25, 4.0))
    rng = np.random.default_rng(data.draw(st.integers(0, 2**31)))
    uv = _pixels(rng)
    pp = np.array([pin.cx, pin.cy])
    straight = ck.Pinhole.from_intrinsics(fx=pin.fx, fy=pin.fy, cx=pin.cx, cy=pin.cy, R=pin.R, t=pin.t)
    weak = ck.WeakPerspective.from_pinhole(straight, zbar)
    assert weak.alpha_x == pytest.approx(pin.fx / zbar, rel=1e-14)
    assert weak.alpha_y == pytest.approx(pin.fy / zbar, rel=1e-14)
    # the skewed pinhole's zero-order approximation is a general affine camera
    affine = ck.AffineCamera.from_pinhole(pin, zbar)
    for cam, approx in ((straight, weak), (pin, affine)):
        X = cam.back_project(uv, zbar)
        np.testing.assert_allclose(cam.project(X).depth, zbar, rtol=1e-12)
        np.testing.assert_allclose(cam.project(X).uv, uv, rtol=1e-12, atol=1e-9)
        pr = approx.project(X)
        np.testing.assert_allclose(pr.uv, uv, rtol=1e-12, atol=1e-9)
        np.testing.assert_allclose(pr.depth, zbar, rtol=1e-12)   # same frame: depth is z
        for z in (0.5 * zbar, 1.7 * zbar):
            Xz = cam.back_project(uv, z)
            np.testing.assert_allclose(approx.project(Xz).uv, pp + (uv - pp) * (z / zbar),
                                       rtol=1e-11, atol=1e-9)
    if pin.skew != 0:
        with pytest.raises(ValueError, match="skew"):
            ck.WeakPerspective.from_pinhole(pin, zbar)


@given(data=st.data())
def test_paraperspective_error_is_second_order_random(data):
    """The para-perspective image of a point at depth Z̄ (1 + e) on the pinhole ray of pixel x
    misses x by O(e^2): error / e^2 stays bounded as e -> 0 (here it is |x - x0| exactly, since
    z (2 Z̄ - z) / Z̄^2 = 1 - e^2), while the weak perspective error is first order."""
    pin = data.draw(cameras("Pinhole", 32, 24))
    zbar = pin.t[2] * data.draw(st.floats(0.8, 1.25))
    para = ck.ParaPerspective.from_pinhole(pin, zbar)
    weak = ck.AffineCamera.from_pinhole(pin, zbar)
    rng = np.random.default_rng(data.draw(st.integers(0, 2**31)))
    uv = _pixels(rng, 8)
    dist = np.linalg.norm(uv - [pin.cx, pin.cy], axis=1)
    for sign in (1.0, -1.0):
        ratios_p, ratios_w = [], []
        for e in (0.2, 0.1, 0.05, 0.025, 0.0125):
            X = pin.back_project(uv, zbar * (1 + sign * e))
            err_p = np.linalg.norm(para.project(X).uv - uv, axis=1)
            err_w = np.linalg.norm(weak.project(X).uv - uv, axis=1)
            ratios_p.append(err_p / e**2)
            ratios_w.append(err_w / e**2)
        ratios_p, ratios_w = np.array(ratios_p), np.array(ratios_w)
        # bounded, in fact constant: the second-order coefficient |x - x0|
        np.testing.assert_allclose(ratios_p, np.broadcast_to(dist, ratios_p.shape),
                                   rtol=1e-6, atol=1e-6)
        assert (ratios_p[-1] <= ratios_p[0] * (1 + 1e-6) + 1e-6).all()
        # the weak perspective error / e^2 grows like 1 / e (16x over these steps)
        far = dist > 1.0
        np.testing.assert_allclose(ratios_w[-1][far] / ratios_w[0][far], 16.0, rtol=1e-6)


@st.composite
def raw_affine(draw):
    """A raw affine matrix ``p34 [[K2 r1, K2 r2 | t], [0, 0, 0, 1]]`` (any rank-2 2x3 block is
    K2 R2 with K2 upper triangular with positive diagonal), with its known K2 and R2."""
    R = draw(rotations())
    a11, a22 = draw(st.floats(0.2, 50.0)), draw(st.floats(0.2, 50.0))
    a12 = draw(st.floats(-2.0, 2.0)) * max(a11, a22)
    K2 = np.array([[a11, a12], [0.0, a22]])
    t = np.array(draw(st.lists(st.floats(-100, 100), min_size=2, max_size=2)))
    p34 = draw(st.sampled_from([-1.0, 1.0])) * draw(st.floats(0.01, 100.0))
    P = np.zeros((3, 4))
    P[:2, :3] = K2 @ R[:2]
    P[:2, 3] = t
    P[2, 3] = 1.0
    return p34 * P, K2, R


@given(raw_affine(), st.integers(0, 2**31))
def test_affine_keeps_parallel_lines_parallel_random(PKR, seed):
    """An affine camera maps parallel world lines to parallel image lines (H&Z 6.3.4); more,
    equal parallel segments to equal image vectors M d."""
    P, _, _ = PKR
    cam = ck.AffineCamera(P)
    rng = np.random.default_rng(seed)
    d = rng.normal(size=3)
    a, b, c = rng.uniform(-5, 5, (3, 3))
    la, lb = rng.uniform(0.5, 3.0, 2)
    ia = cam.project(np.array([a, a + la * d, a + 2 * la * d])).uv
    ib = cam.project(np.array([b, b + lb * d])).uv
    ic = cam.project(np.array([c, c + la * d])).uv
    da, db = ia[1] - ia[0], ib[1] - ib[0]
    scale = np.linalg.norm(da) * np.linalg.norm(db)
    assert abs(da[0] * db[1] - da[1] * db[0]) <= 1e-9 * scale + 1e-12
    # a line stays a line, and equal segments of parallel lines image to equal vectors
    np.testing.assert_allclose(ia[2] - ia[1], da, rtol=1e-9, atol=1e-9 * np.abs(ia).max())
    np.testing.assert_allclose(ic[1] - ic[0], da, rtol=1e-9, atol=1e-9 * np.abs(ia).max())
    np.testing.assert_allclose(da, la * (P[:2, :3] @ d) / P[2, 3], rtol=1e-9,
                               atol=1e-9 * np.abs(ia).max())


@given(raw_affine(), st.floats(-5, 5))
def test_raw_affine_decomposition_round_trip_random(PKR, offset):
    """AffineCamera(P) of a raw matrix: the Gram-Schmidt decomposition M2x3 = K2 [r1; r2]
    recovers the K2 and rows of R that built P (the decomposition is unique), and reproduces
    P up to its scale; depth is the signed distance along r1 x r2 plus depth_offset."""
    P, K2_true, R_true = PKR
    cam = ck.AffineCamera(P, depth_offset=offset)
    K2, R, t2 = cam.decompose()
    assert K2[1, 0] == 0 and K2[0, 0] > 0 and K2[1, 1] > 0
    np.testing.assert_allclose(R @ R.T, np.eye(3), atol=1e-12)
    assert np.linalg.det(R) == pytest.approx(1.0)
    np.testing.assert_allclose(K2, K2_true, rtol=1e-9, atol=1e-9 * np.abs(K2_true).max())
    np.testing.assert_allclose(R[:2], R_true[:2], atol=1e-9)
    np.testing.assert_allclose(R[2], R_true[2], atol=1e-9)      # r1 x r2
    Pn = P / P[2, 3]
    np.testing.assert_allclose(K2 @ R[:2], Pn[:2, :3], rtol=1e-12, atol=1e-12 * np.abs(Pn).max())
    np.testing.assert_allclose(K2 @ t2, Pn[:2, 3], rtol=1e-12, atol=1e-12 * np.abs(Pn).max())
    np.testing.assert_allclose(cam.matrix(), Pn, rtol=1e-12, atol=1e-12 * np.abs(Pn).max())
    np.testing.assert_allclose(cam.K2, K2, rtol=1e-12, atol=1e-12 * np.abs(K2).max())
    np.testing.assert_allclose(cam.R, R, atol=1e-12)
    X = np.random.default_rng(0).uniform(-3, 3, (10, 3))
    pr = cam.project(X)
    np.testing.assert_allclose(pr.uv, homog(X) @ Pn[:2].T, rtol=1e-12, atol=1e-9 * np.abs(Pn).max())
    n = np.cross(Pn[0, :3], Pn[1, :3])
    np.testing.assert_allclose(pr.depth, X @ (n / np.linalg.norm(n)) + offset, atol=1e-9)
    assert pr.valid.all()


@given(data=st.data())
def test_pushbroom_images_lines_as_hyperbolas_random(data):
    """On the line X(s) = A + s D, u = P1.X(s) is linear in s and v = P2.X(s) / P3.X(s) a
    ratio of linear functions: eliminating s gives the hyperbola
    c3 u v + (c1 b1 - c3 a1) v - b2 u + (b2 a1 - a2 b1) = 0 with (a_i, b_i) = (P^i A, P^i D)."""
    cam = data.draw(cameras("LinearPushbroom", 32, 24))
    rng = np.random.default_rng(data.draw(st.integers(0, 2**31)))
    A = rng.uniform(-0.5, 0.5, 3)
    D = rng.normal(size=3)
    D /= np.linalg.norm(D)
    s = np.linspace(-0.8, 0.8, 11)
    X = A + s[:, None] * D
    pr = cam.project(X)
    assume(pr.valid.sum() >= 6)
    u, v = pr.uv[pr.valid, 0], pr.uv[pr.valid, 1]
    P = cam.matrix()
    (a1, a2, a3), (b1, b2, b3) = P @ np.append(A, 1), P[:, :3] @ D
    terms = np.array([b3 * u * v, (a3 * b1 - b3 * a1) * v, -b2 * u,
                      np.full_like(u, b2 * a1 - a2 * b1)])
    assert (np.abs(terms.sum(axis=0)) <= 1e-9 * np.abs(terms).sum(axis=0) + 1e-300).all()
    # and, from the image points alone, one relation a u v + b u + c v + d = 0 fits them all
    F = np.column_stack([u * v, u, v, np.ones_like(u)])
    sv = np.linalg.svd(F / np.abs(F).max(axis=0), compute_uv=False)
    assert sv[-1] <= 1e-8 * sv[0]


# --- inverses ---------------------------------------------------------------------------

@pytest.mark.parametrize("model", MODELS)
@given(data=st.data())
def test_back_project_inverts_project(model, data):
    cam = data.draw(cameras(model, 32, 24))
    X = sample(cam, seed=data.draw(st.integers(0, 1000)))
    pr = cam.project(X)
    ok = pr.valid
    Xb = cam.back_project(pr.uv[ok], pr.depth[ok])
    np.testing.assert_allclose(Xb, X[ok], atol=1e-8 * scale_for(cam))
    # and the other way round, from pixels and depths
    n = int(ok.sum())
    if n:
        pr2 = cam.project(Xb)
        np.testing.assert_allclose(pr2.uv, pr.uv[ok], atol=1e-7)
        np.testing.assert_allclose(pr2.depth, pr.depth[ok], atol=1e-8 * scale_for(cam))


@pytest.mark.parametrize("model", [m for m in MODELS if m != "ParaPerspective"])
@given(data=st.data())
def test_rays_are_parametrised_by_depth(model, data):
    cam = data.draw(cameras(model, 32, 24))
    rng = np.random.default_rng(data.draw(st.integers(0, 1000)))
    uv = rng.uniform(0, 32, (20,)) if cam.image_dim == 1 else rng.uniform(0, 24, (20, 2))
    o, d = cam.rays(uv)
    lo = max(cam.depth_domain[0], -5.0)
    for s in (lo + 0.5, 1.0, 3.0):
        pr = cam.project(o + s * d)
        ok = pr.valid
        assert ok.all()
        np.testing.assert_allclose(pr.uv, uv, atol=1e-7)
        np.testing.assert_allclose(pr.depth, s, atol=1e-9 * max(1, abs(s)))


# --- validation -------------------------------------------------------------------------

def test_cameras_are_immutable():
    cam = ck.Pinhole.from_intrinsics(f=1)
    with pytest.raises(AttributeError, match="immutable"):
        cam.K = np.eye(3)
    with pytest.raises(ValueError):
        cam.K[0, 0] = 3.0


@pytest.mark.parametrize("build, exc, match", [
    (lambda: ck.Pinhole(np.eye(3) * np.nan), ValueError, "K must be finite"),
    (lambda: ck.Pinhole(np.eye(2)), ValueError, r"K must have shape \(3, 3\)"),
    (lambda: ck.Pinhole("K"), TypeError, "K must be a real array"),
    (lambda: ck.Pinhole(np.diag([-1.0, 1, 1])), ValueError, "positive diagonal"),
    (lambda: ck.Pinhole(np.array([[1.0, 0, 0], [1, 1, 0], [0, 0, 1]])), ValueError, "upper triangular"),
    (lambda: ck.Pinhole(np.eye(3), np.eye(3) * 2), ValueError, "R must be orthonormal"),
    (lambda: ck.Pinhole(np.eye(3), np.diag([1.0, 1, -1])), ValueError, "det"),
    (lambda: ck.Pinhole(np.eye(3), t=[0, 0]), ValueError, r"t must have shape \(3,\)"),
    (lambda: ck.Pinhole(np.eye(3), t=[0, 0, 1], C=[0, 0, 0]), ValueError, "either t or C"),
    (lambda: ck.Pinhole.from_intrinsics(f=0), ValueError, "f must be > 0"),
    (lambda: ck.Pinhole.from_intrinsics(fx=1), ValueError, "focal length"),
    (lambda: ck.Pinhole.from_intrinsics(f=1, cx=np.inf), ValueError, "cx must be finite"),
    (lambda: ck.Pinhole.from_intrinsics(f=True), TypeError, "f must be a real number"),
    (lambda: ck.ProjectiveCamera(np.zeros((3, 4))), ValueError, "P must have rank 3"),
    (lambda: ck.ProjectiveCamera(np.ones((3, 4))), ValueError, "rank 3"),
    (lambda: ck.ProjectiveCamera(np.eye(3)), ValueError, r"P must have shape \(3, 4\)"),
    (lambda: ck.AffineCamera(np.eye(3, 4)), ValueError, "last row"),
    (lambda: ck.AffineCamera(np.array([[1.0, 0, 0, 0], [2, 0, 0, 0], [0, 0, 0, 1]])), ValueError, "rank 2"),
    (lambda: ck.ScaledOrthographic(k=-1), ValueError, "k must be > 0"),
    (lambda: ck.WeakPerspective(alpha_x=0), ValueError, "alpha_x"),
    (lambda: ck.Orthographic(principal_point=[1, 2, 3]), ValueError, "principal_point"),
    (lambda: ck.ParaPerspective(np.eye(3), zbar=0), ValueError, "zbar must be > 0"),
    (lambda: ck.LinearPushbroom(np.array([[1.0, 0, 0, 0], [0, 1, 0, 0], [1, 0, 0, 1]])), ValueError, "invertible"),
    (lambda: ck.LinearPushbroom.from_motion([0, 0, 0], [0, 1, 0], f=1), ValueError, "cross the view plane"),
    (lambda: ck.LineCamera(np.array([[1.0, 2, 0], [2, 4, 1]])), ValueError, "invertible"),
    (lambda: ck.LineCamera.from_params(-1.0), ValueError, "alpha must be > 0"),
    (lambda: ck.AffineCamera.from_pinhole("cam", 1.0), TypeError, "Pinhole"),
])
def test_bad_parameters_raise_naming_the_argument(build, exc, match):
    with pytest.raises(exc, match=match):
        build()


@pytest.mark.parametrize("points, exc, match", [
    (np.zeros((4, 2)), ValueError, r"points must have shape \(N, 3\)"),
    (np.zeros(3), ValueError, r"points must have shape"),
    (np.zeros((4, 3), dtype=np.int32), TypeError, "floating-point dtype"),
    (np.zeros((4, 3), dtype=bool), TypeError, "floating-point dtype"),
    ("points", TypeError, "points must be a floating-point array"),
])
def test_bad_points_raise(points, exc, match):
    with pytest.raises(exc, match=match):
        ck.Pinhole.from_intrinsics(f=1).project(points)


def test_empty_and_float16_points():
    cam = ck.Pinhole.from_intrinsics(f=1)
    pr = cam.project(np.zeros((0, 3)))
    assert pr.uv.shape == (0, 2) and pr.depth.shape == (0,) and pr.valid.shape == (0,)
    pr = cam.project(np.array([[0, 0, 1]], dtype=np.float16))
    assert pr.valid[0]
