"""The float32 ray filter's error bound (``kernels/raycast_filtered.py`` ``FILTER_KAPPA``), checked
against exact rational arithmetic: the filter's Moeller-Trumbore terms, evaluated in float32 in
the order of its leaf test (``kernels/raycast_filtered.cpp``), stay within the first-order bounds
derived at FILTER_KAPPA, and the filter's allowance covers each of those bounds with room to
spare; and, through the library's own float32 traversal, faces whose products underflow
(``FILTER_MIN_NORM``). (The kernels' other
tests cannot catch a bound that is too tight: on every scene of the suite and on bench/mesh.py's
height field, a factor of 0.25 still gives the same buffers, because rounding errors almost
never line up.)"""

from fractions import Fraction

import numpy as np
import pytest
import warp as wp

from camkernels import raycast
from camkernels.kernels import raycast_filtered as kfilter

from _impls import DEVICES

U = 2.0 ** -24
F32 = np.float32


def _midway(x: np.ndarray, rng) -> np.ndarray:
    """x moved to about half-way between two float32 values (the largest rounding error)."""
    lo = x.astype(F32).astype(np.float64)
    hi = np.nextafter(x.astype(F32), np.where(x >= lo, np.inf, -np.inf).astype(F32)).astype(np.float64)
    return lo + (hi - lo) * (0.5 + rng.uniform(-1e-3, 1e-3, x.shape))


def _case(rng):
    """(X0, X1, X2 relative to the centre, start point relative to the centre, unit direction):
    float64, a triangle of size s at up to 100 s from the centre, the ray from up to 100 s away
    aimed at a vertex, an edge or inside, inputs often half-way between float32 values."""
    s = 10.0 ** rng.uniform(-3, 3)
    off = rng.uniform(-1, 1, 3) * 10.0 ** rng.uniform(0, 2) * s
    X = off + rng.normal(size=(3, 3)) * s * 10.0 ** rng.uniform(-3, 0, (3, 1))
    start = rng.uniform(-1, 1, 3) * s * 10.0 ** rng.uniform(0, 2)
    if rng.uniform() < 0.5:
        X, start = _midway(X, rng), _midway(start, rng)
    w = rng.dirichlet([1.0, 1.0, 1.0])
    w[rng.integers(3)] = rng.choice([0.0, 1e-9, 1e-6, 1.0])
    D = (w / w.sum()) @ X - start
    return X, start, D * (1.0 / np.linalg.norm(D))


def _float32_terms(X, start, e64):
    """(det, U, V, S, W) as the filter computes them, and the norms (na, n1, n2, no)."""
    a, b, c = X[0].astype(F32), (X[1] - X[0]).astype(F32), (X[2] - X[0]).astype(F32)
    org, e = start.astype(F32), e64.astype(F32)
    px, py, pz = e[1] * c[2] - e[2] * c[1], e[2] * c[0] - e[0] * c[2], e[0] * c[1] - e[1] * c[0]
    det = (b[0] * px + b[1] * py) + b[2] * pz
    tx, ty, tz = org[0] - a[0], org[1] - a[1], org[2] - a[2]
    Uv = (tx * px + ty * py) + tz * pz
    qx, qy, qz = ty * b[2] - tz * b[1], tz * b[0] - tx * b[2], tx * b[1] - ty * b[0]
    V = (e[0] * qx + e[1] * qy) + e[2] * qz
    S = (c[0] * qx + c[1] * qy) + c[2] * qz
    W = (det - Uv) - V
    norms = [float(np.abs(v.astype(np.float64)).sum()) for v in (a, b, c, org)]
    return (det, Uv, V, S, W), norms


def _exact_terms(X, start, e64):
    """(det, U, V, S, W) in exact rational arithmetic on the float64 inputs."""
    q = [[Fraction(float(v)) for v in row] for row in (X[0], X[1] - X[0], X[2] - X[0], start, e64)]
    A, B, C, O, E = q
    T = [O[i] - A[i] for i in range(3)]

    def cross(x, y):
        return [x[1] * y[2] - x[2] * y[1], x[2] * y[0] - x[0] * y[2], x[0] * y[1] - x[1] * y[0]]

    def dot(x, y):
        return x[0] * y[0] + x[1] * y[1] + x[2] * y[2]

    p, r = cross(E, C), cross(T, B)
    det, Uv, V, S = dot(B, p), dot(T, p), dot(E, r), dot(C, r)
    return det, Uv, V, S, det - Uv - V


def _first_order(na, n1, n2, no):
    """FILTER_KAPPA's first-order bounds of (det, U, V, S, W), in units of u."""
    m = na + no
    return 8 * n1 * n2, 9 * m * n2, 9 * m * n1, 9 * m * n1 * n2, 10 * n1 * n2 + 11 * m * (n1 + n2)


#: A case found by a search climbing S's error: 0.896 of its first-order bound.
S_CLIMBED = (np.array([[6.4004695895100440e+01, 1.9072828046901686e-06, 7.4502992913291255e-09],
                       [6.4014451147450259e+01, 2.4440024142270483e-04, -5.0018676423328157e-01],
                       [6.4092547034708005e+01, -8.0061516762438565e+00, 9.7834520761164406e-04]]),
             np.array([-6.4056568146044498e+01, 2.4498056883405397e-04, 1.9552093639059478e-03]),
             np.array([-0.3120980368838597, -0.8315509192583543, 0.459475662090852]))


def test_float32_terms_stay_within_the_first_order_bounds():
    """2,000 random triangles and rays (near vertices and edges, inputs half-way between float32
    values, triangles far from the centre) and S_CLIMBED: each term's error from its exact value
    is within the bound FILTER_KAPPA's comment derives (norms of the float32 inputs, hence the
    1 + 8u; no underflow: sizes 10^-6 to 10^5)."""
    rng = np.random.default_rng(20261213)
    worst = 0.0
    for case in [S_CLIMBED, *(_case(rng) for _ in range(2000))]:
        X, start, e64 = case
        got, norms = _float32_terms(X, start, e64)
        want = _exact_terms(X, start, e64)
        for g, w, bound in zip(got, want, _first_order(*norms), strict=True):
            err = abs(Fraction(float(g)) - w)
            assert err <= Fraction(U * bound * (1 + 8 * U)), (float(err) / (U * bound), X, start, e64)
            worst = max(worst, float(err) / (U * bound))
    assert 0.5 < worst < 1.0  # S_CLIMBED's S: 0.896


@pytest.mark.parametrize("term", ["det", "U", "V", "S", "W"])
def test_filter_allowance_covers_the_first_order_bounds(term):
    """The filter's allowance (``raycast_filtered.cpp``'s leaf test: ed, eU, eV, eS, eW from ka = FILTER_KAPPA (u32 +
    u64) and kb = FILTER_KAPPA u32 |org|_1 + ...) is at least 1.5 times each first-order bound,
    at any ratio of the norms."""
    k, r3 = kfilter.FILTER_KAPPA, np.sqrt(3.0)
    for na, n1, n2, no in [(1.0, 1.0, 1.0, 1.0), (1e3, 1e-3, 1.0, 0.0), (0.0, 1.0, 1e-3, 1e3), (1.0, 1e3, 1e3, 1.0)]:
        g = k * na + k * no
        allow = {"det": r3 * k * n1 * n2, "U": r3 * g * n2, "V": r3 * g * n1, "S": g * n1 * n2}
        allow["W"] = allow["det"] + allow["U"] + allow["V"]
        bound = dict(zip(["det", "U", "V", "S", "W"], _first_order(na, n1, n2, no), strict=True))
        assert allow[term] >= 1.5 * bound[term], (term, allow[term] / bound[term])


@pytest.fixture(scope="module")
def probe():
    """A kernel running the library's float32 ray set-up (``filter_ray``) and first-pass
    traversal (``filter_traverse``) for one ray O + s D, s in (0, s1), centre 0."""
    @wp.kernel(enable_backward=False, module="unique")
    def filter_probe(bvh: wp.uint64, rows32: wp.array(dtype=wp.vec4f), O: wp.vec3d, D: wp.vec3d,
                     s1: wp.float64, out: wp.array(dtype=wp.vec4i)):
        org, e, rcp, kb, maxd, m32, lim = kfilter.filter_ray(O, D, wp.float64(0.0), s1, wp.vec3d(0.0, 0.0, 0.0))
        out[0] = kfilter.filter_traverse(bvh, rows32, org, e, rcp, kb, 0, maxd, m32, lim)

    return filter_probe


@pytest.mark.parametrize("device", DEVICES)
@pytest.mark.parametrize("min_norm", [kfilter.FILTER_MIN_NORM, 0.0])
def test_filter_keeps_a_hit_face_whose_products_underflow(probe, device, min_norm, monkeypatch):
    """A face with an edge of 4e-43 next to one of 1.6e8, hit strictly inside (barycentrics 0.29,
    0.25) by a ray from 5.5e11 away: e x e2 underflows and |T| multiplies its absolute error
    beyond the constant pad. With the rows' norms at least FILTER_MIN_NORM the first pass keeps
    the face; with the norms as they are it drops it (the case is sharp)."""
    monkeypatch.setattr(kfilter, "FILTER_MIN_NORM", min_norm)
    X = np.array([[[0.0, 0.0, 0.0], [0.0, 0.0, 163362873.749874],
                   [3.82548689418083e-43, -2.2894088883765574e-43, 0.0]]])
    O = np.array([9.563717235452074e-44, -301427705502.71497, -459704976809.00854])
    D = np.array([0.0, 0.5482938022445796, 0.8362857803527346])
    rows = wp.array(raycast.filter_rows(X, np.zeros(3)).reshape(-1, 4), dtype=wp.vec4f, device=device)
    lo, hi = X[0].min(0) - 1.0, X[0].max(0) + 1.0
    bvh = wp.Bvh(wp.array(lo[None], dtype=wp.vec3f, device=device), wp.array(hi[None], dtype=wp.vec3f, device=device))
    out = wp.zeros(1, dtype=wp.vec4i, device=device)
    wp.launch(probe, dim=1, inputs=[bvh.id, rows, wp.vec3d(*O), wp.vec3d(*D), 1e12, out], device=device)
    c0, c1, over, _ = out.numpy()[0]
    assert over == 0 and c1 == -1
    assert (c0 == 0) == (min_norm > 0)  # kept, or (without the least norm) dropped
