"""camkernels.cameras.ieee: error in ulps against a high-precision reference (the platform's
extended long double, else mpmath), numpy's conventions at the special values, and its Warp twin
(kernels/cameras/ieee.py) against it byte for byte on every device under test."""

import math

import numpy as np
import pytest
import warp as wp
from hypothesis import given
from hypothesis import strategies as st

from _impls import DEVICES
from camkernels.cameras import ieee
from camkernels.kernels.cameras import ieee as wieee

wp.set_module_options({"fuse_fp": False, "enable_backward": False})

UNARY = ("atan", "asin", "sin", "cos", "tan")
NAN_BITS = np.float64(np.nan).tobytes()
EXTENDED = np.finfo(np.longdouble).nmant >= 63
LIMIT = 1.0  # every function is documented below 1 ulp over its range


# ---------------------------------------------------------------- reference and ulps


def _mp():
    try:
        import mpmath
    except ImportError:
        pytest.skip("no reference: long double is double here and mpmath is not installed")
    mpmath.mp.prec = 160
    return mpmath


def ulps(name: str, got: np.ndarray, *args: np.ndarray) -> np.ndarray:
    """|got - f(args)| in ulps of the exact f(args) (the ulp of its binade, 2^-1074 at least)."""
    if EXTENDED:
        L = [a.astype(np.longdouble) for a in args]
        ref = {"atan2": np.arctan2, "atan": np.arctan, "asin": np.arcsin, "sin": np.sin,
               "cos": np.cos, "tan": np.tan}[name](*L)
        _, e = np.frexp(ref)
        ulp = np.maximum(np.ldexp(np.longdouble(1), e - 53), np.ldexp(np.longdouble(1), -1074))
        return np.asarray(np.abs(got.astype(np.longdouble) - ref) / ulp, dtype=np.float64)
    mp = _mp()
    f = getattr(mp, name)
    out = np.empty(got.shape)
    for i, vals in enumerate(zip(*args)):
        ref = f(*[mp.mpf(float(v)) for v in vals])
        ulp = mp.mpf(2) ** max(mp.floor(mp.log(abs(ref), 2)) - 52, -1074) if ref else mp.mpf(2) ** -1074
        out[i] = float(abs(mp.mpf(float(got[i])) - ref) / ulp)
    return out


def _n(n: int) -> int:
    return n if EXTENDED else n // 20  # the mpmath fallback is slow


RNG = np.random.default_rng(20240611)


def _uniform(lo, hi, n):
    return RNG.uniform(lo, hi, _n(n))


def _logsym(lo, hi, n):
    """Signed, log-uniform magnitudes in [lo, hi]."""
    n = _n(n)
    return np.exp(RNG.uniform(math.log(lo), math.log(hi), n)) * RNG.choice([-1.0, 1.0], n)


def _near(values, k=2):
    """values and their k neighbours on either side."""
    v = np.asarray(values, dtype=np.float64)
    out = [v]
    lo = hi = v
    for _ in range(k):
        lo, hi = np.nextafter(lo, -np.inf), np.nextafter(hi, np.inf)
        out += [lo, hi]
    return np.concatenate(out)


def _pio2_multiples(nmax):
    """The doubles nearest to n pi/2 for 1 <= n <= nmax, where the reduction cancels most."""
    n = np.arange(1, nmax + 1, dtype=np.float64)
    if EXTENDED:
        return (n * (np.arctan(np.longdouble(1)) * 2)).astype(np.float64)
    hi, lo = 1.5707963267948966, 6.123233995736766e-17
    return n * hi + n * lo


# the atan breakpoints (t = min / max of |x|, |y|) and the reduction's worst case 29 pi/2 at scales
ATAN_EDGES = _near([0.125, 0.1259765625, 0.1826171875, 0.267578125, 0.396484375, 0.60546875,
                    0.154296875, 0.224609375, 0.330078125, 0.49609375, 0.78515625, 1.0], 3)
WORST_TRIG = _near(np.float64(29 * np.pi / 2) * 2.0 ** np.arange(0, 8), 2)

UNARY_CASES = {
    "atan": {
        "|x|<=1": _uniform(-1, 1, 40000),
        "edges": np.concatenate([ATAN_EDGES, -ATAN_EDGES, 1 / ATAN_EDGES]),
        "1<|x|<1e300": _logsym(1, 1e300, 20000),
        "1e-300<|x|<1": _logsym(1e-300, 1, 20000),
    },
    "asin": {
        "|x|<=1": _uniform(-1, 1, 40000),
        "near +-1": np.concatenate([1 - _logsym(1e-16, 1e-2, 10000) ** 2,
                                    -1 + _logsym(1e-16, 1e-2, 10000) ** 2]),
        "tiny": _logsym(1e-300, 1e-3, 10000),
        "edges": _near(np.sin(np.arctan(ATAN_EDGES[:12])), 3),
    },
}
for _f in ("sin", "cos", "tan"):
    UNARY_CASES[_f] = {
        "|x|<=pi/4": _uniform(-math.pi / 4, math.pi / 4, 20000),
        "|x|<=10": _uniform(-10, 10, 20000),
        "|x|<=1e5": _uniform(-1e5, 1e5, 20000),
        "|x|<=1e7": _uniform(-1e7, 1e7, 5000),
        "tiny": _logsym(1e-300, 1e-3, 5000),
        "n pi/2, |x|<=1e5": _near(_pio2_multiples(63661 if EXTENDED else 2000), 1),
        "n pi/4 +- ulps": _near(np.arange(-40, 41) * (math.pi / 4), 3),
        "29 pi/2 2^k": WORST_TRIG,
    }


def _binary_cases():
    n = _n(20000)
    g = RNG.standard_normal
    t = ATAN_EDGES[None, :] * np.ones((3, 1))
    return {
        "normal": (g(n), g(n)),
        "wide": (g(n) * np.exp(RNG.uniform(-40, 40, n)), g(n) * np.exp(RNG.uniform(-40, 40, n))),
        "huge": (RNG.uniform(-1, 1, n) * 1.7e308, RNG.uniform(-1, 1, n) * 1.7e308),
        "tiny": (RNG.uniform(-1, 1, n) * 1e-305, RNG.uniform(-1, 1, n) * 1e-305),
        "subnormal": (RNG.uniform(-1, 1, n) * 1e-310, RNG.uniform(-1, 1, n) * 1e-310),
        "edges": ((t * [[1.0], [3e200], [7e-300]]).ravel(), np.repeat([1.0, 3e200, 7e-300], t.shape[1])),
    }


BINARY_CASES = _binary_cases()
CASES = [(f, r) for f, d in UNARY_CASES.items() for r in d] + [("atan2", r) for r in BINARY_CASES]


@pytest.mark.parametrize("name, case", CASES, ids=[f"{f}-{r}" for f, r in CASES])
def test_accuracy(name, case):
    if name == "atan2":
        y, x = BINARY_CASES[case]
        args = [(y, x), (x, y), (-y, x), (y, -x)]  # every quadrant and octant
    else:
        args = [(UNARY_CASES[name][case],)]
    for a in args:
        got = np.asarray(getattr(ieee, name)(*a))
        err = ulps(name, got, *a)
        worst = int(np.argmax(err))
        assert err[worst] < LIMIT, (name, case, [float(v[worst]) for v in a], float(err[worst]))


# ---------------------------------------------------------------- special values

SPECIAL = np.array([0.0, -0.0, 5e-324, -5e-324, 2.2250738585072014e-308, 1e-300, -1e-300, 0.5, -0.5,
                    1.0, -1.0, 2.0, -3.0, 1e300, -1e300, 1.7976931348623157e308,
                    -1.7976931348623157e308, np.inf, -np.inf, np.nan])


def _same(a, b):
    """Equal bits, any NaN equal to any NaN."""
    a, b = np.asarray(a, dtype=np.float64), np.asarray(b, dtype=np.float64)
    return bool(np.all((a.view(np.int64) == b.view(np.int64)) | (np.isnan(a) & np.isnan(b))))


def test_atan2_special_values_are_numpys():
    y, x = (a.ravel() for a in np.meshgrid(SPECIAL, SPECIAL))
    got = ieee.atan2(y, x)
    exact = (y == 0) | (x == 0) | np.isinf(y) | np.isinf(x) | np.isnan(y) | np.isnan(x)
    assert _same(got[exact], np.arctan2(y[exact], x[exact]))
    err = ulps("atan2", got[~exact], y[~exact], x[~exact])
    assert err.max() < LIMIT


@pytest.mark.parametrize("name", UNARY)
def test_unary_special_values(name):
    np_f = {"atan": np.arctan, "asin": np.arcsin, "sin": np.sin, "cos": np.cos, "tan": np.tan}[name]
    with np.errstate(invalid="ignore"):
        want = np_f(SPECIAL)
    got = getattr(ieee, name)(SPECIAL)
    exact = (SPECIAL == 0) | ~np.isfinite(SPECIAL) | ~np.isfinite(want)
    if name == "asin":
        exact |= np.abs(SPECIAL) == 1
    assert _same(got[exact], want[exact]), (SPECIAL[exact], got[exact], want[exact])
    rest = ~exact & (np.abs(SPECIAL) <= (1e7 if name in ("sin", "cos", "tan") else np.inf))
    assert ulps(name, got[rest], SPECIAL[rest]).max() < LIMIT


@pytest.mark.parametrize("name", UNARY + ("atan2",))
def test_nan_is_numpys_nan_and_scalars_stay_scalars(name):
    f = getattr(ieee, name)
    args = (np.nan,) * (2 if name == "atan2" else 1)
    assert np.asarray(f(*args)).tobytes() == NAN_BITS
    neg_nan = -np.float64(np.nan)
    assert np.asarray(f(*((neg_nan,) * len(args)))).tobytes() == NAN_BITS
    assert isinstance(f(*((0.25,) * len(args))), np.float64)


def test_period_quadrants():
    """sin, cos, tan at the quadrant edges keep numpy's signs and exact values."""
    x = np.array([0.0, -0.0, 1e-310, -1e-310])
    assert _same(ieee.sin(x), x) and _same(ieee.tan(x), x) and _same(ieee.cos(x), np.ones(4))
    assert _same(ieee.atan(x), x) and _same(ieee.asin(x), x)
    assert _same(ieee.atan(np.array([np.inf, -np.inf, 1e300])), np.arctan([np.inf, -np.inf, 1e300]))
    assert _same(ieee.asin(np.array([1.0, -1.0])), np.arcsin([1.0, -1.0]))


def test_far_arguments_stay_finite():
    x = np.array([1e8, -3e12, 2.0**52 + 1, 1e19, -1e300, 1.7976931348623157e308])
    for name in ("sin", "cos"):
        v = getattr(ieee, name)(x)
        assert np.all(np.abs(v) <= 1)


# ---------------------------------------------------------------- Warp, bit for bit


@wp.kernel
def _unary_kernel(x: wp.array(dtype=wp.float64), out: wp.array2d(dtype=wp.float64)):
    i = wp.tid()
    v = x[i]
    out[0, i] = wieee.atan(v)
    out[1, i] = wieee.asin(v)
    out[2, i] = wieee.sin(v)
    out[3, i] = wieee.cos(v)
    out[4, i] = wieee.tan(v)


@wp.kernel
def _atan2_kernel(y: wp.array(dtype=wp.float64), x: wp.array(dtype=wp.float64),
                  out: wp.array(dtype=wp.float64)):
    i = wp.tid()
    out[i] = wieee.atan2(y[i], x[i])


def warp_unary(x: np.ndarray, device: str) -> np.ndarray:
    x = np.ascontiguousarray(x, dtype=np.float64)
    xa = wp.array(x, dtype=wp.float64, device=device)
    out = wp.empty((len(UNARY), len(x)), dtype=wp.float64, device=device)
    wp.launch(_unary_kernel, dim=len(x), inputs=[xa, out], device=device)
    return out.numpy()


def warp_atan2(y: np.ndarray, x: np.ndarray, device: str) -> np.ndarray:
    y, x = (np.ascontiguousarray(a, dtype=np.float64) for a in (y, x))
    ya, xa = (wp.array(a, dtype=wp.float64, device=device) for a in (y, x))
    out = wp.empty(len(x), dtype=wp.float64, device=device)
    wp.launch(_atan2_kernel, dim=len(x), inputs=[ya, xa, out], device=device)
    return out.numpy()


def assert_bits(x: np.ndarray, device: str, y: np.ndarray | None = None):
    """Warp on device gives numpy's bytes for every unary function at x (and atan2 at (y, x))."""
    if len(x) == 0:
        return
    got = warp_unary(x, device)
    for k, name in enumerate(UNARY):
        want = np.asarray(getattr(ieee, name)(x))
        if got[k].tobytes() != want.tobytes():
            bad = np.flatnonzero(got[k].view(np.int64) != want.view(np.int64))[0]
            pytest.fail(f"{name}({x[bad]!r}) on {device}: warp {got[k][bad]!r}, numpy {want[bad]!r}")
    if y is not None:
        got = warp_atan2(y, x, device)
        want = np.asarray(ieee.atan2(y, x))
        if got.tobytes() != want.tobytes():
            bad = np.flatnonzero(got.view(np.int64) != want.view(np.int64))[0]
            pytest.fail(f"atan2({y[bad]!r}, {x[bad]!r}) on {device}: warp {got[bad]!r}, numpy {want[bad]!r}")


def _adversarial():
    rng = np.random.default_rng(7)
    bits = rng.integers(0, 2**64, 20000, dtype=np.uint64, endpoint=False).view(np.float64)  # any double
    parts = [SPECIAL, bits, ATAN_EDGES, -ATAN_EDGES, 1 / ATAN_EDGES, WORST_TRIG,
             _near(_pio2_multiples(3000), 1), _near(np.arange(-40, 41) * (math.pi / 4), 3),
             rng.uniform(-1, 1, 5000), rng.uniform(-1e5, 1e5, 5000),
             np.array([-np.float64(np.nan), np.uint64(0x7FF0000000000001).view(np.float64)])]  # sNaN
    x = np.concatenate([np.ravel(p) for p in parts])
    y = np.concatenate([rng.permutation(x), x[::-1]])
    return np.concatenate([x, x]), y


devices = pytest.mark.skipif(not DEVICES, reason="no Warp device can compile kernels here")


@devices
@pytest.mark.parametrize("device", DEVICES)
def test_warp_bits_adversarial(device):
    x, y = _adversarial()
    assert_bits(x, device, y)
    sy, sx = (a.ravel() for a in np.meshgrid(SPECIAL, SPECIAL))
    assert_bits(sx, device, sy)


floats = st.floats(allow_nan=True, allow_infinity=True)


@devices
@pytest.mark.parametrize("device", DEVICES)
@given(pairs=st.lists(st.tuples(floats, floats), min_size=1, max_size=50))
def test_warp_bits_hypothesis(device, pairs):
    y, x = (np.array(v, dtype=np.float64) for v in zip(*pairs))
    assert_bits(x, device, y)
