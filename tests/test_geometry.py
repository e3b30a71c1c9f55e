"""camkernels.geometry against the theory (H&Z ch. 6), on random cameras."""

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

import camkernels as ck
from camkernels import geometry

from _strategies import cameras, rotations


def homog(X):
    return np.column_stack([X, np.ones(len(X))])


@st.composite
def finite_P(draw):
    cam = draw(cameras("Pinhole", 40, 30))
    lam = draw(st.sampled_from([-1.0, 1.0])) * draw(st.floats(0.01, 100.0))
    return lam * cam.matrix(), cam


@st.composite
def infinite_P(draw, affine: bool):
    cam = draw(cameras("ProjectiveCamera(at infinity)" if not affine else "AffineCamera", 40, 30))
    P = cam.matrix()
    if affine:
        P = draw(st.floats(0.1, 10.0)) * P
    return P


@given(finite_P())
def test_centre_is_null_vector_and_matches_all_forms(Pc):
    P, cam = Pc
    C = geometry.camera_center(P)
    assert C[3] == 1.0
    np.testing.assert_allclose(P @ C, 0, atol=1e-9 * np.abs(P).max() * np.abs(C).max())
    np.testing.assert_allclose(C[:3], -np.linalg.solve(P[:, :3], P[:, 3]), rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(C[:3], cam.center, rtol=1e-8, atol=1e-8)
    null = np.linalg.svd(P)[2][-1]
    np.testing.assert_allclose(C[:3], null[:3] / null[3], rtol=1e-8, atol=1e-8)


@given(infinite_P(affine=False))
def test_centre_of_camera_at_infinity(P):
    C = geometry.camera_center(P)
    assert C[3] == 0 and np.linalg.norm(C[:3]) == pytest.approx(1.0)
    np.testing.assert_allclose(P @ C, 0, atol=1e-10 * np.abs(P).max())
    # the determinant form gives the same direction up to sign and scale
    cols = P.T
    dets = np.array([np.linalg.det(np.column_stack([cols[i] for i in idx]))
                     for idx in ((1, 2, 3), (0, 2, 3), (0, 1, 3), (0, 1, 2))]) * [1, -1, 1, -1]
    assert abs(dets[3]) < 1e-9 * np.abs(dets).max()
    d = dets[:3] / np.linalg.norm(dets[:3])
    assert abs(abs(d @ C[:3]) - 1) < 1e-9
    assert geometry.classify(P) == "infinite"


def test_classify():
    pin = ck.Pinhole.from_intrinsics(f=100, cx=10, cy=10, t=[0, 0, 5])
    assert geometry.classify(pin.matrix()) == "finite"
    aff = ck.AffineCamera(np.array([[1.0, 0, 0, 2], [0, 1, 0.5, 1], [0, 0, 0, 3]]))
    assert geometry.classify(aff.matrix()) == "affine"
    H = np.array([[1, 0, 0], [0, 1, 0], [0.1, 0.2, 1.0]])
    assert geometry.classify(H @ aff.matrix()) == "infinite"
    with pytest.raises(ValueError, match="rank 3"):
        geometry.classify(np.zeros((3, 4)))


@given(finite_P())
def test_principal_plane_axis_planes_and_column_points(Pc):
    P, cam = Pc
    C = geometry.camera_center(P)
    for plane in (geometry.principal_plane(P), *geometry.axis_planes(P)):
        assert abs(plane @ C) < 1e-9 * np.abs(plane).max() * np.abs(C).max()
    # points of the principal plane map to the line at infinity
    n = geometry.principal_plane(P)
    X = cam.back_project(np.array([[3.0, 4.0]]), 1.0)[0]
    Xp = X - (n @ np.append(X, 1)) / (n[:3] @ n[:3]) * n[:3]
    assert abs((P @ np.append(Xp, 1))[2]) < 1e-9 * np.abs(P).max() * max(1, np.abs(Xp).max())
    # axis plane P^1: points on it map to the image line x = 0
    p1 = geometry.axis_planes(P)[0]
    Y = X - (p1 @ np.append(X, 1)) / (p1[:3] @ p1[:3]) * p1[:3]
    x = P @ np.append(Y, 1)
    assert abs(x[0] / x[2]) < 1e-6
    cp = geometry.column_points(P)
    for i in range(3):
        e = np.zeros(4)
        e[i] = 1
        np.testing.assert_allclose(cp[i], P @ e)
        np.testing.assert_allclose(cp[i], geometry.vanishing_point(P, e[:3]))
    np.testing.assert_allclose(cp[3], P @ [0, 0, 0, 1])


@given(finite_P())
def test_principal_point_and_axis(Pc):
    P, cam = Pc
    np.testing.assert_allclose(geometry.principal_point(P), [cam.cx, cam.cy], rtol=1e-9, atol=1e-7)
    v = geometry.principal_axis(P)
    np.testing.assert_allclose(v, cam.R[2], atol=1e-9)   # the camera z axis, whatever P's sign
    # points ahead along the axis have positive depth and image at the principal point
    X = cam.center + 2.0 * v
    assert geometry.depth(P, X) == pytest.approx(2.0)
    x = P @ np.append(X, 1)
    np.testing.assert_allclose(x[:2] / x[2], geometry.principal_point(P), atol=1e-6)


def test_principal_point_undefined_for_affine():
    aff = ck.AffineCamera(np.array([[1.0, 0, 0, 2], [0, 1, 0.5, 1], [0, 0, 0, 3]]))
    with pytest.raises(ValueError, match="undefined"):
        geometry.principal_point(aff.matrix())
    with pytest.raises(ValueError, match="finite camera"):
        geometry.principal_axis(aff.matrix())


@given(finite_P(), st.floats(0.1, 10), st.floats(-3, 3))
def test_depth_formula(Pc, scale, T):
    P, cam = Pc
    X = np.random.default_rng(0).uniform(-1, 1, (20, 3))
    z = (X @ cam.R.T + cam.t)[:, 2]
    np.testing.assert_allclose(geometry.depth(P, X), z, rtol=1e-9, atol=1e-9)
    # homogeneous points with any T give the same depth
    if abs(T) > 1e-3:
        np.testing.assert_allclose(geometry.depth(P, T * homog(X)), z, rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(geometry.depth(scale * P, X), z, rtol=1e-9, atol=1e-9)


@given(finite_P())
def test_decompose_round_trip(Pc):
    P, cam = Pc
    K, R, t = geometry.decompose(P)
    assert K[1, 0] == K[2, 0] == K[2, 1] == 0 and K[2, 2] == 1
    assert K[0, 0] > 0 and K[1, 1] > 0
    np.testing.assert_allclose(R @ R.T, np.eye(3), atol=1e-12)
    assert np.linalg.det(R) == pytest.approx(1.0)
    Q = K @ np.column_stack([R, t])
    lam = np.linalg.norm(P) / np.linalg.norm(Q)
    lam *= np.sign(np.sum(P * Q))
    np.testing.assert_allclose(lam * Q, P, atol=1e-9 * np.abs(P).max())
    np.testing.assert_allclose(K, cam.K, rtol=1e-9, atol=1e-9 * np.abs(cam.K).max())
    np.testing.assert_allclose(t, -R @ geometry.camera_center(P)[:3], atol=1e-8)


def test_decompose_rejects_cameras_at_infinity():
    with pytest.raises(ValueError, match="finite camera"):
        geometry.decompose(np.array([[1.0, 0, 0, 2], [0, 1, 0.5, 1], [0, 0, 0, 3]]))


@given(finite_P())
def test_back_projection_forms(Pc):
    P, cam = Pc
    rng = np.random.default_rng(1)
    x = rng.uniform(0, 40, (10, 2))
    o, d = geometry.back_project(P, x)
    np.testing.assert_allclose(o, np.broadcast_to(cam.center, o.shape), rtol=1e-9, atol=1e-8)
    Pp = geometry.pseudo_inverse(P)
    np.testing.assert_allclose(P @ Pp, np.eye(3), atol=1e-9)
    C = geometry.camera_center(P)
    xh = homog(x)
    for lam in (-2.0, 0.5, 3.0):
        X = xh @ Pp.T + lam * C  # X(lam) = P+ x + lam C
        y = X @ P.T
        np.testing.assert_allclose(y[:, :2] / y[:, 2:], x, rtol=1e-7, atol=1e-6)
    # finite form X(mu) = (M^-1 (mu x - p4), 1) lies on the ray and in front for mu of sign(det M)
    M = P[:, :3]
    mu = 2.0 * np.sign(np.linalg.det(M))
    Xf = np.linalg.solve(M, (mu * xh - P[:, 3]).T).T
    np.testing.assert_allclose(np.cross(Xf - o, d), 0, atol=1e-6 * np.abs(Xf - o).max())
    assert (geometry.depth(P, Xf) > 0).all()
    assert (np.einsum("nk,nk->n", Xf - o, d) > 0).all()
    np.testing.assert_allclose(np.linalg.norm(d, axis=1), 1.0)


@given(infinite_P(affine=False))
def test_back_projection_at_infinity(P):
    x = np.random.default_rng(2).uniform(0, 40, (10, 2))
    o, d = geometry.back_project(P, x)
    for s in (-1.0, 0.0, 2.0):
        y = homog(o + s * d) @ P.T
        np.testing.assert_allclose(y[:, :2] / y[:, 2:], x, rtol=1e-6, atol=1e-5)


@given(finite_P(), rotations())
def test_vanishing_points_and_lines(Pc, Rd):
    P, cam = Pc
    n = Rd[2]
    line = geometry.vanishing_line(P, n)
    for d in (Rd[0], Rd[1], Rd[0] + 0.3 * Rd[1]):
        v = geometry.vanishing_point(P, d)
        assert abs(line @ v) < 1e-9 * np.linalg.norm(line) * np.linalg.norm(v)
        # images of points far along d converge to the vanishing point
        X = np.array([0.1, 0.2, 0.3]) + 1e9 * d
        x = P @ np.append(X, 1)
        if abs(v[2]) > 1e-3 * np.linalg.norm(v):
            np.testing.assert_allclose(x[:2] / x[2], v[:2] / v[2], rtol=1e-5, atol=1e-3)


@given(finite_P(), st.floats(-0.5, 0.5))
def test_affine_approximation_and_its_error(Pc, delta_rel):
    P, cam = Pc
    K, R, t = geometry.decompose(P)
    Pinf = geometry.affine_approximation(P)
    assert np.all(Pinf[2, :3] == 0)
    d0 = t[2]
    x0 = np.array([K[0, 2], K[1, 2]])
    # exact on the plane through the origin parallel to the principal plane
    a, b = 0.3, -0.2
    X0 = a * R[0] + b * R[1]
    y, z = P @ np.append(X0, 1), Pinf @ np.append(X0, 1)
    np.testing.assert_allclose(y[:2] / y[2], z[:2] / z[2], rtol=1e-9)
    # error (D / d0) (x_proj - x0) off that plane
    D = delta_rel * d0
    X = X0 + D * R[2]
    y, z = P @ np.append(X, 1), Pinf @ np.append(X, 1)
    xp, xa = y[:2] / y[2], z[:2] / z[2]
    np.testing.assert_allclose(xa - xp, (D / d0) * (xp - x0), rtol=1e-7, atol=1e-7 * np.abs(xp).max())
    # with zbar it is the zero-order approximation AffineCamera.from_pinhole
    zbar = 1.3 * d0
    A = ck.AffineCamera.from_pinhole(ck.Pinhole(K, R, t), zbar)
    Pz = geometry.affine_approximation(P, zbar)
    np.testing.assert_allclose(Pz / Pz[2, 3], A.matrix(), rtol=1e-9, atol=1e-9)


@given(finite_P(), st.floats(2, 1000))
def test_large_focal_length_scales_the_image(Pc, N):
    P, cam = Pc
    K, R, t = geometry.decompose(P)
    KN = K.copy()
    KN[:2] *= N  # [[N f, N s, N x0], [0, N f, N y0], [0, 0, 1]]
    X = np.random.default_rng(3).uniform(-1, 1, (10, 3))
    uv = ck.Pinhole(K, R, t).project(X).uv
    uvN = ck.Pinhole(KN, R, t).project(X).uv
    np.testing.assert_allclose(uvN, N * uv, rtol=1e-10, atol=1e-8 * N)


def test_look_at():
    R, t = geometry.look_at([0, 0, -5.0], [0, 0, 0], up=(0, -1, 0))
    np.testing.assert_allclose(R, np.eye(3), atol=1e-12)
    np.testing.assert_allclose(t, [0, 0, 5.0])
    with pytest.raises(ValueError, match="up must not be parallel"):
        geometry.look_at([0, 0, -5.0], [0, 0, 0], up=(0, 0, 1))
    with pytest.raises(ValueError, match="target must differ"):
        geometry.look_at([1, 1, 1], [1, 1, 1])


def _on_plane(X, plane):
    """The feet of the perpendiculars from X (N, 3) onto a homogeneous plane (4,)."""
    n = plane[:3]
    return X - ((X @ n + plane[3]) / (n @ n))[:, None] * n


@given(finite_P(), st.integers(0, 2**31))
def test_points_on_the_principal_and_axis_planes(Pc, seed):
    """H&Z 6.2.1: points of the axis plane P^1 image on the line x = 0, of P^2 on y = 0, of the
    principal plane P^3 on the line at infinity (w = 0); conversely the rays of the pixels on
    x = 0 (y = 0) sweep P^1 (P^2), and P^3 is the plane through C orthogonal to the principal
    axis."""
    P, cam = Pc
    rng = np.random.default_rng(seed)
    X = rng.uniform(-10, 10, (20, 3))
    planes = (*geometry.axis_planes(P), geometry.principal_plane(P))
    for k, plane in enumerate(planes):
        Y = _on_plane(X, plane)
        x = homog(Y) @ P.T
        size = np.abs(P).max() * (1 + np.abs(Y).max(axis=1))
        assert (np.abs(x[:, k]) <= 1e-9 * size).all()
        # the other two coordinates are generic: the points are not all on the other lines
        others = np.delete(x, k, axis=1)
        assert (np.abs(others).max(axis=1) > 1e-6 * size).all()
    # pixels on the image lines x = 0 and y = 0 back-project into P^1 and P^2
    t = rng.uniform(-50, 50, 6)
    for k, pix in ((0, np.column_stack([np.zeros(6), t])), (1, np.column_stack([t, np.zeros(6)]))):
        o, d = geometry.back_project(P, pix)
        for s in (0.5, 2.0, 7.0):
            Y = o + s * d
            plane = planes[k] / np.linalg.norm(planes[k][:3])
            np.testing.assert_allclose(homog(Y) @ plane, 0, atol=1e-9 * (1 + np.abs(Y).max()))
    n = planes[2][:3] / np.linalg.norm(planes[2][:3])
    assert abs(abs(n @ geometry.principal_axis(P)) - 1) < 1e-12
    C = geometry.camera_center(P)
    assert abs(planes[2] @ C) < 1e-9 * np.abs(planes[2]).max() * np.abs(C).max()


@given(finite_P())
def test_column_points_are_axis_vanishing_points_and_origin_image(Pc):
    """H&Z 6.2.1: the columns p1, p2, p3 of P are the vanishing points of the world axes, the
    limits of the images of (t, 0, 0) etc. as t -> infinity (error O(1/t)); p4 is the image of the
    world origin."""
    P, cam = Pc
    cp = geometry.column_points(P)
    np.testing.assert_allclose(cp[3][:2] / cp[3][2], cam.project(np.zeros((1, 3))).uv[0],
                               rtol=1e-12, atol=1e-9)
    tested = 0
    for i in range(3):
        rate = cam.R[2, i]              # camera z per unit along the world axis
        if abs(rate) < 0.05:            # vanishing point (nearly) at infinity
            continue
        tested += 1
        v = cp[i][:2] / cp[i][2]
        errs = []
        for T in (1e3, 1e5, 1e7):
            X = np.zeros((1, 3))
            X[0, i] = np.sign(rate) * T   # towards the front, where the camera images it
            pr = cam.project(X)
            assert pr.valid[0]
            errs.append(np.linalg.norm(pr.uv[0] - v))
        assert errs[2] < errs[1] < errs[0] or errs[0] < 1e-9
        if errs[0] > 1e-6:
            assert 90 < errs[1] / errs[2] < 110     # O(1/t)
        assert errs[2] <= 1e-2 * (1 + np.linalg.norm(v))
    assert tested >= 1   # the three axes cannot all be parallel to the image plane


@given(finite_P(), st.integers(0, 2**31))
def test_moving_back_and_zooming_converges_to_the_affine_camera(Pc, seed):
    """H&Z 6.3.1: move the camera back along its principal axis by t while scaling the focal
    length by (d0 + t) / d0 (keeping the size of the image of the plane through the origin):
    the images converge to those of P_inf = affine_approximation(P), with error
    ~ (d0 - z) / t times the affine image's offset from the principal point."""
    P, cam = Pc
    K, R, t = geometry.decompose(P)
    d0 = t[2]
    C = geometry.camera_center(P)[:3]
    axis = geometry.principal_axis(P)
    A = geometry.affine_approximation(P)
    X = np.random.default_rng(seed).uniform(-1, 1, (15, 3))
    xa = homog(X) @ A.T
    uv_inf = xa[:, :2] / xa[:, 2:]
    z = X @ R[2] + d0
    x0 = K[:2, 2]
    errs = []
    for tau in (10.0, 100.0, 1e3, 1e4, 1e5):
        Kt = K.copy()
        Kt[:2, :2] *= (d0 + tau * d0) / d0
        moved = ck.Pinhole(Kt, R, C=C - tau * d0 * axis)
        np.testing.assert_allclose(moved.t, t + [0, 0, tau * d0], rtol=1e-12, atol=1e-12 * tau * d0)
        # the same camera, its t written exactly (t - R (-tau axis) rounds t1, t2 by ~ eps tau)
        moved = ck.Pinhole(Kt, R, t + [0, 0, tau * d0])
        uv = moved.project(X).uv
        errs.append(np.abs(uv - uv_inf).max())
        if tau >= 1e3:
            # the first-order term: x_t - x_inf = (x_inf - x0) (d0 - z) / (z + tau d0)
            expect = (uv_inf - x0) * ((d0 - z) / (z + tau * d0))[:, None]
            np.testing.assert_allclose(uv - uv_inf, expect, rtol=1e-6,
                                       atol=1e-12 * (1 + np.abs(uv).max()))
    errs = np.array(errs)
    assert (np.diff(errs) < 0).all()
    np.testing.assert_allclose(errs[2:-1] / errs[3:], 10.0, rtol=0.05)   # ~ 1 / t
    assert errs[-1] < 1e-3 * (1 + np.abs(uv_inf).max())


@given(infinite_P(affine=True), st.sampled_from([1.0, -1.0]), st.integers(0, 2**31))
def test_random_affine_P_is_affine_with_centre_at_infinity(P, sign, seed):
    """For affine P (last row (0, 0, 0, p34)): classify says "affine", the centre is the point
    at infinity (d, 0) with M d = 0 (the viewing direction r1 x r2), the principal point is
    undefined, and the back-projected (parallel) rays of pixels project back onto them."""
    P = sign * P
    assert geometry.classify(P) == "affine"
    C = geometry.camera_center(P)
    assert C[3] == 0 and np.linalg.norm(C[:3]) == pytest.approx(1.0, abs=1e-12)
    np.testing.assert_allclose(P[:, :3] @ C[:3], 0, atol=1e-12 * np.abs(P).max())
    np.testing.assert_allclose(P @ C, 0, atol=1e-12 * np.abs(P).max())
    np.testing.assert_allclose(C[:3], ck.AffineCamera(P).viewing_direction, atol=1e-9)
    m = np.cross(P[0, :3], P[1, :3])
    np.testing.assert_allclose(C[:3], m / np.linalg.norm(m), atol=1e-9)
    with pytest.raises(ValueError, match="undefined"):
        geometry.principal_point(P)
    x = np.random.default_rng(seed).uniform(0, 40, (10, 2))
    o, d = geometry.back_project(P, x)
    np.testing.assert_allclose(d, np.broadcast_to(C[:3], d.shape), atol=1e-12)
    for s in (-3.0, 0.0, 2.5):
        y = homog(o + s * d) @ P.T
        np.testing.assert_allclose(y[:, :2] / y[:, 2:], x, rtol=1e-9, atol=1e-9)
    # distinct pixels have distinct (parallel) rays
    assert np.linalg.norm(np.cross(o[1] - o[0], d[0])) > 1e-9
