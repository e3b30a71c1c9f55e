"""Bad input to camkernels.geometry and to the camera constructors (each a TypeError or ValueError
whose message names the argument), the scale invariance of everything computed from a
homogeneous P, and the affine cameras' ``from_matrix`` classmethods."""

import numpy as np
import pytest
from hypothesis import assume, given
from hypothesis import strategies as st

import camkernels as ck
from camkernels import geometry

from _strategies import cameras

R0, T0 = geometry.look_at([0.5, -1.0, -4.0], [0.0, 0.0, 0.0])
PIN = ck.Pinhole.from_intrinsics(fx=300, fy=280, cx=20, cy=10, skew=3, R=R0, t=T0)
P_FIN = PIN.matrix()
P_AFF = np.array([[1.0, 0, 0, 2], [0, 1, 0.5, 1], [0, 0, 0, 3]])
P_INF = np.array([[1.0, 0, 0], [0, 1, 0], [0.1, 0.2, 1]]) @ P_AFF   # a non-affine camera at infinity
K0 = PIN.K
STRAIGHT = ck.Pinhole.from_intrinsics(fx=300, fy=280, cx=20, cy=10, R=R0, t=T0)   # no skew
X3 = np.array([[0.1, 0.2, 0.3], [-0.5, 0.4, 1.0]])
X2 = np.array([[1.0, 2.0], [3.0, 4.0]])


def _with(a, value, idx=(0, 0)):
    a = np.array(a, dtype=np.float64)
    a[idx] = value
    return a


def _cases(rows):
    return [pytest.param(call, exc, match, id=name) for name, call, exc, match in rows]


def _bad_arrays(name, good, shape_re):
    """(label, value, exception, match) for the usual bad versions of an array argument."""
    good = np.asarray(good, dtype=np.float64)
    wrong = np.zeros(good.shape[:-1] + (good.shape[-1] + 1,))
    return [
        ("string", "oops", TypeError, rf"{name} must be a real"),
        ("string array", good.astype(str), TypeError, rf"{name} must be a real.*dtype <U"),
        ("bool", np.ones(good.shape, bool), TypeError, rf"{name} must be a real.*dtype bool"),
        ("object", good.astype(object), TypeError, rf"{name} must be a real.*dtype object"),
        ("None", None, TypeError, rf"{name} must be a real"),
        ("complex", good + 0j, TypeError, rf"{name} must be real, got a complex array"),
        ("NaN", _with(good, np.nan, (0,) * good.ndim), ValueError, rf"{name} must be finite"),
        ("Inf", _with(good, -np.inf, (0,) * good.ndim), ValueError, rf"{name} must be finite"),
        ("wrong shape", wrong, ValueError, rf"{name} must have shape {shape_re}"),
    ]


# --- geometry: the matrix P ---------------------------------------------------------------

P_FUNCTIONS = {
    "as_projection_matrix": geometry.as_projection_matrix,
    "classify": geometry.classify,
    "camera_center": geometry.camera_center,
    "viewing_direction": geometry.viewing_direction,
    "principal_plane": geometry.principal_plane,
    "axis_planes": geometry.axis_planes,
    "principal_point": geometry.principal_point,
    "principal_axis": geometry.principal_axis,
    "column_points": geometry.column_points,
    "pseudo_inverse": geometry.pseudo_inverse,
    "decompose": geometry.decompose,
    "affine_approximation": geometry.affine_approximation,
    "depth": lambda P: geometry.depth(P, X3),
    "back_project": lambda P: geometry.back_project(P, X2),
    "vanishing_point": lambda P: geometry.vanishing_point(P, [1.0, 0, 0]),
    "vanishing_line": lambda P: geometry.vanishing_line(P, [0, 0, 1.0]),
}

BAD_P = _bad_arrays("P", P_FIN, r"\(3, 4\)") + [
    ("shape (4, 3)", P_FIN.T, ValueError, r"P must have shape \(3, 4\), got shape \(4, 3\)"),
    ("flat", P_FIN.ravel(), ValueError, r"P must have shape \(3, 4\), got shape \(12,\)"),
    ("zero", np.zeros((3, 4)), ValueError, "P must have rank 3"),
    ("rank 2", np.ones((3, 4)), ValueError, "P must have rank 3"),
    ("rank 2 tiny", 1e-200 * np.vstack([P_FIN[:2], P_FIN[0] + P_FIN[1]]), ValueError,
     "P must have rank 3"),
]


@pytest.mark.parametrize("fn", list(P_FUNCTIONS))
@pytest.mark.parametrize("label, P, exc, match", BAD_P, ids=[b[0] for b in BAD_P])
def test_geometry_rejects_bad_P(fn, label, P, exc, match):
    with pytest.raises(exc, match=match):
        P_FUNCTIONS[fn](P)


def _parts(r):
    return [np.asarray(v) for v in (r if isinstance(r, tuple) else (r,))]


@pytest.mark.parametrize("fn", [f for f in P_FUNCTIONS if f != "viewing_direction"])
def test_geometry_accepts_integer_and_list_P(fn):
    """Integer and nested-list matrices are real matrices (the rejections above do not reject
    every input): the result is that of the float64 matrix."""
    Pi = np.array([[300, 3, 20, 5], [0, 280, 10, 7], [0, 0, 1, 4]])
    ref = _parts(P_FUNCTIONS[fn](Pi.astype(np.float64)))
    for P in (Pi, Pi.astype(np.int32), Pi.tolist()):
        got = _parts(P_FUNCTIONS[fn](P))
        assert len(got) == len(ref)
        for g, r in zip(got, ref):
            np.testing.assert_array_equal(g, r)


# --- geometry: the other arguments --------------------------------------------------------

def _arg_cases(fname, call, name, good, shape_re, skip=()):
    """The bad versions of one array argument; ``skip`` lists those the argument accepts (None
    where None means the default, non-finite values where they are allowed)."""
    return [(f"{fname}({name}: {label})", (lambda v=v: call(v)), exc, match)
            for label, v, exc, match in _bad_arrays(name, good, shape_re) if label not in skip]


DEFAULT = ("None",)   # arguments whose None means "the default"


GEOMETRY_ARGS = (
    # depth: X may be non-finite (its depth is NaN, documented), the rest is rejected
    _arg_cases("depth", lambda v: geometry.depth(P_FIN, v), "X", X3,
               r"\(N, 3\) or \(N, 4\)", skip=("NaN", "Inf", "wrong shape"))
    + [("depth(X: (N, 2))", lambda: geometry.depth(P_FIN, np.zeros((2, 2))), ValueError,
        r"X must have shape \(N, 3\) or \(N, 4\)"),
       ("depth(X: (N, 5))", lambda: geometry.depth(P_FIN, np.zeros((2, 5))), ValueError,
        r"X must have shape \(N, 3\) or \(N, 4\)"),
       ("depth(X: 3-d)", lambda: geometry.depth(P_FIN, np.zeros((2, 3, 1))), ValueError,
        r"X must have shape"),
       ("depth(camera at infinity)", lambda: geometry.depth(P_INF, X3), ValueError,
        "depth needs a finite camera"),
       ("depth(affine camera)", lambda: geometry.depth(P_AFF, X3), ValueError,
        "depth needs a finite camera")]
    # back_project: pixels x
    + _arg_cases("back_project", lambda v: geometry.back_project(P_FIN, v), "x", X2, r"\(N, 2\)")
    + _arg_cases("back_project at infinity", lambda v: geometry.back_project(P_INF, v), "x", X2,
                 r"\(N, 2\)")
    + [("back_project(x: (2,))", lambda: geometry.back_project(P_FIN, np.zeros(2)), ValueError,
        r"x must have shape \(N, 2\)")]
    # vanishing_point: direction (3,) or (N, 3), finite, non-zero
    + _arg_cases("vanishing_point", lambda v: geometry.vanishing_point(P_FIN, v), "direction",
                 np.array([1.0, 2.0, 3.0]), r"\(3,\) or \(N, 3\)")
    + [("vanishing_point(direction: zero)", lambda: geometry.vanishing_point(P_FIN, [0.0, 0, 0]),
        ValueError, "direction must be non-zero"),
       ("vanishing_point(direction: -0.0)", lambda: geometry.vanishing_point(P_FIN, [-0.0, 0, 0]),
        ValueError, "direction must be non-zero"),
       ("vanishing_point(direction: a zero row)",
        lambda: geometry.vanishing_point(P_FIN, [[1.0, 0, 0], [0, 0, 0]]), ValueError,
        "direction must be non-zero"),
       ("vanishing_point(direction: NaN row)",
        lambda: geometry.vanishing_point(P_FIN, [[1.0, 0, 0], [0, np.nan, 0]]), ValueError,
        "direction must be finite"),
       ("vanishing_point(direction: 3-d)",
        lambda: geometry.vanishing_point(P_FIN, np.ones((1, 1, 3))), ValueError,
        r"direction must have shape \(3,\) or \(N, 3\)")]
    # vanishing_line: normal (3,), finite, non-zero; finite cameras only
    + _arg_cases("vanishing_line", lambda v: geometry.vanishing_line(P_FIN, v), "normal",
                 np.array([0.0, 0.0, 1.0]), r"\(3,\)")
    + [("vanishing_line(normal: zero)", lambda: geometry.vanishing_line(P_FIN, [0.0, 0, 0]),
        ValueError, "normal must be non-zero"),
       ("vanishing_line(camera at infinity)", lambda: geometry.vanishing_line(P_AFF, [0, 0, 1.0]),
        ValueError, "vanishing_line needs a finite camera")]
    # affine_approximation: zbar > 0, or the world origin in front of the camera
    + [(f"affine_approximation(zbar={label})", (lambda z=z: geometry.affine_approximation(P_FIN, z)),
        exc, match) for label, z, exc, match in [
            ("0", 0.0, ValueError, "zbar must be > 0"),
            ("-0.0", -0.0, ValueError, "zbar must be > 0"),
            ("-2", -2.0, ValueError, "zbar must be > 0"),
            ("NaN", np.nan, ValueError, "zbar must be finite"),
            ("inf", np.inf, ValueError, "zbar must be finite"),
            ("str", "2", TypeError, "zbar must be a real number"),
            ("bool", True, TypeError, "zbar must be a real number"),
            ("complex", 2 + 0j, TypeError, "zbar must be a real number"),
            ("array", np.array([2.0]), TypeError, "zbar must be a real number")]]
    + [("affine_approximation(origin behind)",
        lambda: geometry.affine_approximation(ck.Pinhole(K0, R0, [0, 0, -3.0]).matrix()), ValueError,
        r"zbar defaults to d0 = t3.*-3.*not in front of the camera; pass zbar > 0"),
       ("affine_approximation(origin on the principal plane)",
        lambda: geometry.affine_approximation(ck.Pinhole(K0, R0, [1.0, 2.0, 0.0]).matrix()),
        ValueError, r"zbar defaults to d0 = t3.*not in front of the camera"),
       ("affine_approximation(camera at infinity)", lambda: geometry.affine_approximation(P_AFF),
        ValueError, "needs a finite camera")]
    # finite-only and infinite-only functions
    + [("decompose(affine)", lambda: geometry.decompose(P_AFF), ValueError,
        "decompose needs a finite camera"),
       ("decompose(at infinity)", lambda: geometry.decompose(P_INF), ValueError,
        "decompose needs a finite camera"),
       ("principal_axis(at infinity)", lambda: geometry.principal_axis(P_INF), ValueError,
        "principal_axis needs a finite camera"),
       ("principal_point(affine)", lambda: geometry.principal_point(P_AFF), ValueError,
        "the principal point is undefined for an affine camera"),
       ("viewing_direction(finite)", lambda: geometry.viewing_direction(P_FIN), ValueError,
        "viewing_direction needs a camera at infinity")]
    # rq and look_at
    + _arg_cases("rq", geometry.rq, "M", np.eye(3), r"\(3, 3\)")
    + _arg_cases("look_at", lambda v: geometry.look_at(v, [0, 0, 0]), "eye", [0, 0, -5.0], r"\(3,\)")
    + _arg_cases("look_at", lambda v: geometry.look_at([0, 0, -5.0], v), "target", [0, 0, 0.0],
                 r"\(3,\)")
    + _arg_cases("look_at", lambda v: geometry.look_at([0, 0, -5.0], [0, 0, 0], v), "up",
                 [0, 1.0, 0], r"\(3,\)")
    + [("look_at(up: zero)", lambda: geometry.look_at([0, 0, -5.0], [0, 0, 0], [0, 0, 0]),
        ValueError, "up must not be parallel"),
       ("look_at(target == eye)", lambda: geometry.look_at([1, 2, 3.0], [1, 2, 3.0]), ValueError,
        "target must differ from eye")]
)


@pytest.mark.parametrize("call, exc, match", _cases(GEOMETRY_ARGS))
def test_geometry_rejects_bad_arguments(call, exc, match):
    with pytest.raises(exc, match=match):
        call()


def test_geometry_good_edge_inputs():
    """The accepted neighbours of the rejected inputs: integer directions and normals, a single
    point, homogeneous points, zbar given although the origin is behind, the origin exactly in
    front by a hair, non-finite X (NaN depth, documented)."""
    np.testing.assert_array_equal(geometry.vanishing_point(P_FIN, [1, 0, 0]), P_FIN[:, 0])
    np.testing.assert_allclose(geometry.vanishing_line(P_FIN, [0, 0, 2]),
                               np.linalg.solve(P_FIN[:, :3].T, [0, 0, 2.0]))
    z = PIN.project(X3[:1]).depth[0]
    assert geometry.depth(P_FIN, X3[0]) == pytest.approx(z)
    assert geometry.depth(P_FIN, np.append(2 * X3[0], 2.0)) == pytest.approx(z)
    assert np.isnan(geometry.depth(P_FIN, [[np.nan, 0, 1]])[0])
    behind = ck.Pinhole(K0, R0, [0, 0, -3.0]).matrix()
    A = geometry.affine_approximation(behind, 2.0)
    np.testing.assert_array_equal(A[2], [0, 0, 0, 2.0])
    hair = geometry.affine_approximation(ck.Pinhole(K0, R0, [0, 0, 1e-300]).matrix())
    assert hair[2, 3] == pytest.approx(1e-300)


# --- camera constructors ------------------------------------------------------------------

def _scalar_cases(fname, call, name, skip=()):
    return [(f"{fname}({name}={label})", (lambda v=v: call(v)), exc, match.format(name))
            for label, v, exc, match in [
                ("str", "1", TypeError, "{} must be a real number"),
                ("bool", True, TypeError, "{} must be a real number"),
                ("complex", 1 + 1j, TypeError, "{} must be a real number"),
                ("array", np.array([1.0]), TypeError, "{} must be a real number"),
                ("None", None, TypeError, "{} must be a real number"),
                ("NaN", np.nan, ValueError, "{} must be finite"),
                ("inf", np.inf, ValueError, "{} must be finite")] if label not in skip]


def _positive_cases(fname, call, name, skip=()):
    return _scalar_cases(fname, call, name, skip) + [
        (f"{fname}({name}=0)", lambda: call(0.0), ValueError, f"{name} must be > 0"),
        (f"{fname}({name}=-1)", lambda: call(-1.0), ValueError, f"{name} must be > 0")]


def _push(**kw):
    args = {"C0": [0, 0, -5.0], "V": [0.1, 0, 0], "R": None, "f": 100.0, "cv": 0.0}
    args.update(kw)
    return ck.LinearPushbroom.from_motion(args.pop("C0"), args.pop("V"), args.pop("R"), **args)


LINE_P = np.array([[2.0, 2.5, 0.0], [0.0, 1.0, 0.0]])
PUSH_P = np.array([[1.0, 0, 0, 2.5], [0, 1.0, 0, 0], [0, 0, 1.0, 0]])

CONSTRUCTORS = (
    _arg_cases("Pinhole", ck.Pinhole, "K", K0, r"\(3, 3\)")
    + _arg_cases("Pinhole", lambda v: ck.Pinhole(K0, v), "R", R0, r"\(3, 3\)", DEFAULT)
    + _arg_cases("Pinhole", lambda v: ck.Pinhole(K0, R0, v), "t", T0, r"\(3,\)", DEFAULT)
    + _arg_cases("Pinhole", lambda v: ck.Pinhole(K0, R0, C=v), "C", PIN.center, r"\(3,\)", DEFAULT)
    + [("Pinhole(R: not orthonormal)", lambda: ck.Pinhole(K0, 2 * R0), ValueError,
        "R must be orthonormal"),
       ("Pinhole(R: reflection)", lambda: ck.Pinhole(K0, -R0), ValueError, "R must be a rotation"),
       ("Pinhole(K: lower triangular)", lambda: ck.Pinhole(K0.T), ValueError,
        "K must be upper triangular"),
       ("Pinhole(K: negative focal length)", lambda: ck.Pinhole(np.diag([1.0, -1, 1])), ValueError,
        "K must have a positive diagonal")]
    + [c for kw in ("fx", "fy") for c in _positive_cases(
        "from_intrinsics", lambda v, kw=kw: ck.Pinhole.from_intrinsics(**{"fx": 1.0, "fy": 1.0, kw: v}),
        kw, DEFAULT)]   # (fx=None: "give the focal length")
    + _positive_cases("from_intrinsics", lambda v: ck.Pinhole.from_intrinsics(f=v), "f", DEFAULT)
    + [("from_intrinsics(no focal length)", lambda: ck.Pinhole.from_intrinsics(fx=1.0), ValueError,
        "give the focal length"),
       ("from_intrinsics(f and fx)", lambda: ck.Pinhole.from_intrinsics(f=1.0, fx=1.0), ValueError,
        "give either f or fx/fy")]
    + [c for kw in ("cx", "cy", "skew") for c in _scalar_cases(
        "from_intrinsics", lambda v, kw=kw: ck.Pinhole.from_intrinsics(f=1.0, **{kw: v}), kw)]
    # the 3x4 matrix of every model that takes one
    + [c for fname, ctor, good in [
        ("ProjectiveCamera", ck.ProjectiveCamera, P_FIN),
        ("ProjectiveCamera at infinity", ck.ProjectiveCamera, P_INF),
        ("Pinhole.from_matrix", ck.Pinhole.from_matrix, P_FIN),
        ("AffineCamera", ck.AffineCamera, P_AFF),
        ("Orthographic.from_matrix", ck.Orthographic.from_matrix, P_AFF),
        ("ScaledOrthographic.from_matrix", ck.ScaledOrthographic.from_matrix, P_AFF),
        ("WeakPerspective.from_matrix", ck.WeakPerspective.from_matrix, P_AFF),
        ("AffineCamera.from_matrix", ck.AffineCamera.from_matrix, P_AFF),
        ("LinearPushbroom", ck.LinearPushbroom, PUSH_P)]
       for c in _arg_cases(fname, ctor, "P", good, r"\(3, 4\)")]
    + [("ProjectiveCamera(rank 2)", lambda: ck.ProjectiveCamera(np.ones((3, 4))), ValueError,
        "P must have rank 3"),
       ("Pinhole.from_matrix(at infinity)", lambda: ck.Pinhole.from_matrix(P_INF), ValueError,
        "needs a finite camera"),
       ("AffineCamera(not affine)", lambda: ck.AffineCamera(P_FIN), ValueError,
        r"P of an affine camera must have last row \(0, 0, 0, p34\)"),
       ("AffineCamera(p34 = 0)", lambda: ck.AffineCamera(_with(P_AFF, 0.0, (2, 3))), ValueError,
        "p34 != 0"),
       ("AffineCamera(rank 1 block)",
        lambda: ck.AffineCamera(np.array([[1.0, 2, 3, 0], [2, 4, 6, 0], [0, 0, 0, 1]])), ValueError,
        "P's left 2x3 block must have rank 2"),
       ("Orthographic.from_matrix(not affine)", lambda: ck.Orthographic.from_matrix(P_INF),
        ValueError, "last row"),
       ("LinearPushbroom(singular)", lambda: ck.LinearPushbroom(_with(PUSH_P, 0.0, (2, 2))),
        ValueError, "P's left 3x3 block must be invertible"),
       ("LinearPushbroom(first row 0 on X)",
        lambda: ck.LinearPushbroom(np.array([[0, 0, 0, 1.0], [0, 1, 0, 0], [0, 0, 1, 0]])),
        ValueError, "P's first row must not vanish")]
    + _scalar_cases("AffineCamera", lambda v: ck.AffineCamera(P_AFF, depth_offset=v), "depth_offset")
    + _scalar_cases("from_matrix", lambda v: ck.WeakPerspective.from_matrix(P_AFF, tol=v), "tol")
    + [("from_matrix(tol=-1)", lambda: ck.WeakPerspective.from_matrix(P_AFF, tol=-1.0), ValueError,
        "tol must be >= 0")]
    # the affine hierarchy's parameters
    + _arg_cases("Orthographic", ck.Orthographic, "R", R0, r"\(3, 3\)", DEFAULT)
    + _arg_cases("Orthographic", lambda v: ck.Orthographic(R0, v), "t", T0, r"\(3,\)", DEFAULT)
    + _arg_cases("Orthographic", lambda v: ck.Orthographic(principal_point=v), "principal_point",
                 [1.0, 2.0], r"\(2,\)")
    + _positive_cases("ScaledOrthographic", lambda v: ck.ScaledOrthographic(R0, T0, v), "k")
    + _arg_cases("ScaledOrthographic", lambda v: ck.ScaledOrthographic(R0, v, 2.0), "t", T0, r"\(3,\)",
                 DEFAULT)
    + _positive_cases("WeakPerspective", lambda v: ck.WeakPerspective(R0, T0, v, 1.0), "alpha_x")
    + _positive_cases("WeakPerspective", lambda v: ck.WeakPerspective(R0, T0, 1.0, v), "alpha_y")
    + _arg_cases("WeakPerspective", lambda v: ck.WeakPerspective(v, T0, 1.0, 1.0), "R", R0, r"\(3, 3\)",
                 DEFAULT)
    + _positive_cases("AffineCamera.from_pinhole", lambda v: ck.AffineCamera.from_pinhole(PIN, v), "zbar")
    + _positive_cases("WeakPerspective.from_pinhole",
                      lambda v: ck.WeakPerspective.from_pinhole(STRAIGHT, v), "zbar")
    + [("AffineCamera.from_pinhole(camera=str)", lambda: ck.AffineCamera.from_pinhole("pin", 1.0),
        TypeError, "camera must be a Pinhole"),
       ("WeakPerspective.from_pinhole(camera=ortho)",
        lambda: ck.WeakPerspective.from_pinhole(ck.Orthographic(), 1.0), TypeError,
        "camera must be a Pinhole"),
       ("WeakPerspective.from_pinhole(skew)", lambda: ck.WeakPerspective.from_pinhole(PIN, 1.0),
        ValueError, "camera has skew")]
    # para-perspective
    + _positive_cases("ParaPerspective", lambda v: ck.ParaPerspective(K0, R0, T0, zbar=v), "zbar")
    + _arg_cases("ParaPerspective", lambda v: ck.ParaPerspective(v, zbar=1.0), "K", K0, r"\(3, 3\)")
    + _arg_cases("ParaPerspective", lambda v: ck.ParaPerspective(K0, R0, v, zbar=1.0), "t", T0,
                 r"\(3,\)", DEFAULT)
    + _positive_cases("ParaPerspective.from_pinhole",
                      lambda v: ck.ParaPerspective.from_pinhole(PIN, v), "zbar")
    + [("ParaPerspective.from_pinhole(camera=affine)",
        lambda: ck.ParaPerspective.from_pinhole(ck.AffineCamera(P_AFF), 1.0), TypeError,
        "camera must be a Pinhole")]
    # pushbroom
    + _arg_cases("from_motion", lambda v: _push(C0=v), "C0", [0, 0, -5.0], r"\(3,\)")
    + _arg_cases("from_motion", lambda v: _push(V=v), "V", [0.1, 0, 0], r"\(3,\)")
    + _arg_cases("from_motion", lambda v: _push(R=v), "R", np.eye(3), r"\(3, 3\)", DEFAULT)
    + _positive_cases("from_motion", lambda v: _push(f=v), "f")
    + _scalar_cases("from_motion", lambda v: _push(cv=v), "cv")
    + [("from_motion(V in the view plane)", lambda: _push(V=[0, 1.0, 0]), ValueError,
        "V must cross the view plane"),
       ("from_motion(V = 0)", lambda: _push(V=[0, 0, 0.0]), ValueError, "V must cross the view plane")]
    + _scalar_cases("sensor_center", lambda v: ck.LinearPushbroom(PUSH_P).sensor_center(v), "u",
                    ("array", "complex"))   # an array of columns is accepted
    + [("sensor_center(u=complex)", lambda: ck.LinearPushbroom(PUSH_P).sensor_center(1 + 1j),
        TypeError, "u must be real")]
    + [("sensor_center(u: string array)",
        lambda: ck.LinearPushbroom(PUSH_P).sensor_center(np.array(["1"])), TypeError, "u must be a real"),
       ("sensor_center(u: bool array)",
        lambda: ck.LinearPushbroom(PUSH_P).sensor_center(np.array([True, False])), TypeError,
        "u must be a real"),
       ("sensor_center(u: complex array)",
        lambda: ck.LinearPushbroom(PUSH_P).sensor_center(np.array([1j])), TypeError, "u must be real"),
       ("sensor_center(u: NaN in array)",
        lambda: ck.LinearPushbroom(PUSH_P).sensor_center(np.array([1.0, np.nan])), ValueError,
        "u must be finite"),
       ("sensor_center(u: 2-d)", lambda: ck.LinearPushbroom(PUSH_P).sensor_center(np.zeros((2, 2))),
        ValueError, r"u must be a scalar or have shape \(N,\)")]
    # line camera
    + _arg_cases("LineCamera", ck.LineCamera, "P", LINE_P, r"\(2, 3\)")
    + [("LineCamera(singular)", lambda: ck.LineCamera(np.array([[1.0, 2, 0], [2, 4, 1]])), ValueError,
        "P's left 2x2 block must be invertible")]
    + _positive_cases("LineCamera.from_params", ck.LineCamera.from_params, "alpha")
    + _scalar_cases("LineCamera.from_params", lambda v: ck.LineCamera.from_params(1.0, v), "x0")
    + _scalar_cases("LineCamera.from_params", lambda v: ck.LineCamera.from_params(1.0, theta=v), "theta")
    + _arg_cases("LineCamera.from_params", lambda v: ck.LineCamera.from_params(1.0, c=v), "c",
                 [0.0, -3.0], r"\(2,\)")
)


@pytest.mark.parametrize("call, exc, match", _cases(CONSTRUCTORS))
def test_constructors_reject_bad_arguments(call, exc, match):
    with pytest.raises(exc, match=match):
        call()


def test_constructors_accept_integer_and_list_parameters():
    """The accepted neighbours: integer arrays, lists, numpy scalars and 0-d arrays."""
    a = ck.Pinhole(np.array([[300, 3, 20], [0, 280, 10], [0, 0, 1]]), np.eye(3, dtype=int), [0, 0, 5])
    b = ck.Pinhole.from_intrinsics(fx=np.float32(300), fy=np.int64(280), cx=np.array(20.0), cy=10,
                                   skew=3, t=(0, 0, 5))
    np.testing.assert_array_equal(a.matrix(), b.matrix())
    assert ck.ScaledOrthographic(k=np.int32(2)).k == 2.0
    np.testing.assert_array_equal(ck.LinearPushbroom(PUSH_P).sensor_center(3),
                                  ck.LinearPushbroom(PUSH_P).sensor_center([3.0]))
    np.testing.assert_array_equal(ck.AffineCamera(P_AFF.astype(int) * 2).matrix(),
                                  ck.AffineCamera(P_AFF.astype(int) * 2.0).matrix())


# --- scale invariance of the geometry of P ------------------------------------------------

SCALES = (1e-300, 1e-120, 1e150, 1e200, -3.0)


@st.composite
def finite_P(draw):
    cam = draw(cameras("Pinhole", 40, 30))
    return cam.matrix() * draw(st.floats(0.5, 2.0)), cam


def _close(a, b, scale=1.0):
    np.testing.assert_allclose(a, b, rtol=1e-9, atol=1e-9 * scale)


@pytest.mark.parametrize("s", SCALES)
@given(finite_P())
def test_finite_camera_geometry_is_scale_invariant(s, Pc):
    """P and s P are the same camera: centre, principal point and axis, decomposition, depth
    and back-projection agree with the camera's own parameters for s from 1e-300 to 1e200 and
    negative s (where determinants and norms of s P would under- or overflow)."""
    P, cam = Pc
    Q = s * P
    assert np.all(np.isfinite(Q)) and np.abs(Q).max() > 0
    assert geometry.classify(Q) == "finite"
    C = geometry.camera_center(Q)
    assert C[3] == 1.0
    _close(C[:3], cam.center, 1 + np.abs(cam.center).max())
    _close(geometry.principal_point(Q), [cam.cx, cam.cy], 1 + abs(cam.cx) + abs(cam.cy))
    _close(geometry.principal_axis(Q), cam.R[2])
    K, R, t = geometry.decompose(Q)
    _close(K, cam.K, np.abs(cam.K).max())
    _close(R, cam.R)
    _close(t, cam.t, 1 + np.abs(cam.t).max())
    X = np.random.default_rng(0).uniform(-1, 1, (10, 3))
    _close(geometry.depth(Q, X), cam.project(X).depth, 1 + np.abs(cam.t).max())
    x = np.random.default_rng(1).uniform(0, 40, (10, 2))
    o, d = geometry.back_project(Q, x)
    o1, d1 = cam.rays(x)
    _close(o, o1, 1 + np.abs(o1).max())
    _close(d, d1 / np.linalg.norm(d1, axis=1, keepdims=True))
    A = geometry.affine_approximation(P)
    _close(geometry.affine_approximation(Q), A, np.abs(A).max())
    np.testing.assert_allclose(A[2], [0, 0, 0, cam.t[2]], rtol=1e-12)   # zbar = d0 = t3


@pytest.mark.parametrize("s", SCALES)
@given(st.sampled_from(["ProjectiveCamera(at infinity)", "AffineCamera"]).flatmap(
    lambda m: cameras(m, 40, 30)))
def test_camera_at_infinity_geometry_is_scale_invariant(s, cam):
    P = cam.matrix()
    Q = s * P
    kind = geometry.classify(P)
    assert kind == ("affine" if isinstance(cam, ck.AffineCamera) else "infinite")
    assert geometry.classify(Q) == kind
    C, CQ = geometry.camera_center(P), geometry.camera_center(Q)
    assert CQ[3] == 0
    _close(CQ, C)
    np.testing.assert_allclose(P[:, :3] @ CQ[:3], 0, atol=1e-12 * np.abs(P).max())
    if kind == "infinite":
        _close(geometry.principal_point(Q), geometry.principal_point(P),
               1 + np.abs(geometry.principal_point(P)).max())
    else:
        _close(CQ[:3], cam.viewing_direction)
        with pytest.raises(ValueError, match="undefined"):
            geometry.principal_point(Q)
    for fn in (geometry.principal_axis, geometry.decompose):
        with pytest.raises(ValueError, match="needs a finite camera"):
            fn(Q)
    x = np.random.default_rng(1).uniform(0, 40, (10, 2))
    o, d = geometry.back_project(Q, x)
    o1, d1 = geometry.back_project(P, x)
    _close(o, o1, 1 + np.abs(o1).max())
    _close(d, d1)
    y = np.column_stack([o + 2.0 * d, np.ones(len(o))]) @ P.T
    np.testing.assert_allclose(y[:, :2] / y[:, 2:], x, rtol=1e-8, atol=1e-8)


def test_scale_invariance_at_the_extremes():
    """One fixed camera, at scales whose determinants (~ s^3) and norms would overflow or
    underflow, also where P's entries themselves are subnormal-adjacent."""
    for s in (1e-300, 1e-305, 1e-150, 1e100, 1e300, -1e-300, -1e300):
        Q = s * P_FIN / np.abs(P_FIN).max()
        assert geometry.classify(Q) == "finite"
        _close(geometry.camera_center(Q)[:3], PIN.center, 10)
        _close(geometry.principal_point(Q), [20, 10], 100)
        _close(geometry.decompose(Q)[0], K0, 1e3)
        _close(geometry.depth(Q, X3), PIN.project(X3).depth, 10)
    for s in (1e-300, 1e300, -1e-300):
        assert geometry.classify(s * P_AFF) == "affine"
        assert geometry.classify(s * P_INF / np.abs(P_INF).max()) == "infinite"


# --- the affine from_matrix classmethods --------------------------------------------------

CLASSES = {"Orthographic": ck.Orthographic, "ScaledOrthographic": ck.ScaledOrthographic,
           "WeakPerspective": ck.WeakPerspective, "AffineCamera": ck.AffineCamera}
ORDER = list(CLASSES)                     # least to most general
WORDS = {"Orthographic": "an orthographic", "ScaledOrthographic": "a scaled orthographic",
         "WeakPerspective": "a weak perspective", "AffineCamera": "an affine"}


def _known(model, cam):
    """Skip draws that sit on a lower rung than their model (equal weak-perspective scales, no
    skew), so that the class of each drawn camera is the model's."""
    if model == "WeakPerspective":
        assume(abs(cam.alpha_x - cam.alpha_y) > 1e-6 * cam.alpha_x)
    if model == "AffineCamera":
        assume(abs(cam.K2[0, 1]) > 1e-6 * cam.K2[0, 0])


@pytest.mark.parametrize("model", ORDER)
@given(data=st.data())
def test_from_matrix_round_trips_and_rejects_the_wrong_class(model, data):
    cam = data.draw(cameras(model, 32, 24))
    _known(model, cam)
    scale = data.draw(st.sampled_from([-1.0, 1.0])) * data.draw(st.floats(0.01, 100.0))
    P = scale * cam.matrix()
    ref = P / P[2, 3]
    X = np.random.default_rng(0).uniform(-12, 12, (10, 3))
    for name in ORDER[ORDER.index(model):]:       # the model's class and every more general one
        got = CLASSES[name].from_matrix(P, depth_offset=cam.t[2])
        assert type(got) is CLASSES[name]
        np.testing.assert_allclose(got.matrix(), ref, rtol=1e-12, atol=1e-12 * np.abs(ref).max())
        pr, pr0 = got.project(X), cam.project(X)
        np.testing.assert_allclose(pr.uv, pr0.uv, rtol=1e-12, atol=1e-12 * np.abs(ref).max() * 12)
        np.testing.assert_allclose(pr.depth, pr0.depth, atol=1e-10)   # depth_offset = t3
        np.testing.assert_allclose(got.R, cam.R, atol=1e-9)
        np.testing.assert_allclose(got.K2, cam.K2, rtol=1e-12, atol=1e-12 * cam.K2.max())
    if model == "ScaledOrthographic":
        assert ck.ScaledOrthographic.from_matrix(P).k == pytest.approx(cam.k, rel=1e-12)
    if model == "WeakPerspective":
        w = ck.WeakPerspective.from_matrix(P)
        assert (w.alpha_x, w.alpha_y) == (pytest.approx(cam.alpha_x, rel=1e-12),
                                          pytest.approx(cam.alpha_y, rel=1e-12))
    # depth_offset defaults to 0: depth measured from the plane through the world origin
    np.testing.assert_allclose(CLASSES[model].from_matrix(P).project(X).depth,
                               cam.project(X).depth - cam.t[2], atol=1e-10)
    for name in ORDER[:ORDER.index(model)]:       # every less general class refuses it
        with pytest.raises(ValueError, match=rf"P is {WORDS[model]} camera \(K2 = .*\), "
                                             rf"not {WORDS[name]} one"):
            CLASSES[name].from_matrix(P)


def test_from_matrix_tolerance():
    """tol is relative to K2: an orthographic matrix perturbed by 1e-7 is refused at the default
    1e-9 and accepted (snapped to K2 = I, image offset kept) at 1e-6."""
    R = geometry.look_at([1, 2, 3], [0, 0, 0])[0]
    P = ck.Orthographic(R, [0.5, -0.25, 3.0], principal_point=(7, 8)).matrix()
    Pp = P.copy()
    Pp[0, :3] *= 1 + 1e-7
    with pytest.raises(ValueError, match="P is a weak perspective camera"):
        ck.Orthographic.from_matrix(Pp)
    o = ck.Orthographic.from_matrix(Pp, tol=1e-6)
    np.testing.assert_array_equal(o.K2, np.eye(2))
    np.testing.assert_allclose(o.matrix(), P, atol=1e-6)
    np.testing.assert_allclose(o.project(np.zeros((1, 3))).uv, [P[:2, 3]], atol=1e-12)
    # an exact class member passes even at tol = 0 when its K2 is exact
    assert type(ck.Orthographic.from_matrix(np.array([[0, 1.0, 0, 2], [0, 0, 1, 3], [0, 0, 0, 1]]),
                                            tol=0.0)) is ck.Orthographic
