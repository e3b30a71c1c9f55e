"""Warp twin of camkernels/cameras/ieee.py, operation for operation (compile with ``fuse_fp`` off), so
every device gives numpy's bits where libm and CUDA differ. Error below 1 ulp; sin, cos, tan for
|x| <= 1e7; NaN out is np.nan."""

import warp as wp

from ._common import nan64


def _c(v):
    return wp.constant(wp.float64(v))


ZERO = _c(0.0)
ONE = _c(1.0)
_M1 = _c(-1.0)
HALF = _c(0.5)
QUARTER = _c(0.25)
TWO = _c(2.0)
FOUR = _c(4.0)
_MAXF = _c(1.7976931348623157e308)  # x > _MAXF: x is +inf
_SPLIT = _c(134217729.0)
_RND = _c(6755399441055744.0)
_BIG = _c(2.0**500)
_SMALL = _c(2.0**-500)
_DOWN = _c(2.0**-600)
_UP = _c(2.0**600)
_TINY_T = _c(2.0**-400)
_TAIL_MAX = _c(2.0**-40)

_PI_HI = _c(3.141592653589793)
_PI_LO = _c(1.2246467991473532e-16)
_PIO2_HI = _c(1.5707963267948966)
_PIO2_LO = _c(6.123233995736766e-17)

# the numpy twin's _ATAN_TABLE: (lower edge, b, atan(b) hi, lo)
_A1_T, _A1_B, _A1_H, _A1_L = (_c(0.1259765625), _c(0.154296875), _c(0.15308959839910466),
                              _c(-4.224806234642039e-18))
_A2_T, _A2_B, _A2_H, _A2_L = (_c(0.1826171875), _c(0.224609375), _c(0.2209426087604659),
                              _c(-8.993962824288568e-18))
_A3_T, _A3_B, _A3_H, _A3_L = (_c(0.267578125), _c(0.330078125), _c(0.3188180114834583),
                              _c(5.5952415976126745e-18))
_A4_T, _A4_B, _A4_H, _A4_L = (_c(0.396484375), _c(0.49609375), _c(0.4605177287672711),
                              _c(-8.676149527392704e-18))
_A5_T, _A5_B, _A5_H, _A5_L = (_c(0.60546875), _c(0.78515625), _c(0.665624112284961),
                              _c(4.2738860488085e-17))
_Q0 = _c(-0.3333333333333333)
_Q1 = _c(0.199999999999958)
_Q2 = _c(-0.14285714283062861)
_Q3 = _c(0.11111110366884508)
_Q4 = _c(-0.09090800505708971)
_Q5 = _c(0.07683720936652619)
_Q6 = _c(-0.06316238366303949)

_TWO_OVER_PI = _c(0.6366197723675814)
_P1 = _c(1.5707963276654482)
_P2 = _c(-8.705515692000731e-10)
_P3 = _c(-3.503434396954818e-19)
_P4 = _c(-1.1351118607522202e-28)
_S0 = _c(-0.16666666666666666)
_S1 = _c(0.008333333333333097)
_S2 = _c(-0.0001984126984105174)
_S3 = _c(2.755731912621585e-06)
_S4 = _c(-2.505208515228346e-08)
_S5 = _c(1.6056144703419885e-10)
_S6 = _c(-7.479784561238305e-13)
_C0 = _c(0.041666666666666595)
_C1 = _c(-0.0013888888888873461)
_C2 = _c(2.480158728911982e-05)
_C3 = _c(-2.75573142586856e-07)
_C4 = _c(2.0875711707973596e-09)
_C5 = _c(-1.1359097367079006e-11)
_RMAX = _c(0.8)


@wp.func
def signbit(x: wp.float64) -> bool:
    """x's sign bit (set for -0)."""
    return wp.cast(x, wp.int64) < wp.int64(0)


@wp.func
def _neg(x: wp.float64) -> wp.float64:
    """numpy's -x: Warp's unary minus is 0 - x, which turns -0 into +0 (and +0 stays +0)."""
    return x * _M1


@wp.func
def _two_sum(a: wp.float64, b: wp.float64):
    s = a + b
    bb = s - a
    return s, (a - (s - bb)) + (b - bb)


@wp.func
def _split(a: wp.float64):
    c = _SPLIT * a
    hi = c - (c - a)
    return hi, a - hi


@wp.func
def _two_prod(a: wp.float64, b: wp.float64):
    p = a * b
    ah, al = _split(a)
    bh, bl = _split(b)
    return p, (((ah * bh - p) + ah * bl) + al * bh) + al * bl


@wp.func
def _angle(t: wp.float64, tlo: wp.float64, swap: bool, negx: bool, negy: bool) -> wp.float64:
    b = ZERO
    ch = ZERO
    cl = ZERO
    s1 = t >= _A1_T
    b = wp.where(s1, _A1_B, b)
    ch = wp.where(s1, _A1_H, ch)
    cl = wp.where(s1, _A1_L, cl)
    s2 = t >= _A2_T
    b = wp.where(s2, _A2_B, b)
    ch = wp.where(s2, _A2_H, ch)
    cl = wp.where(s2, _A2_L, cl)
    s3 = t >= _A3_T
    b = wp.where(s3, _A3_B, b)
    ch = wp.where(s3, _A3_H, ch)
    cl = wp.where(s3, _A3_L, cl)
    s4 = t >= _A4_T
    b = wp.where(s4, _A4_B, b)
    ch = wp.where(s4, _A4_H, ch)
    cl = wp.where(s4, _A4_L, cl)
    s5 = t >= _A5_T
    b = wp.where(s5, _A5_B, b)
    ch = wp.where(s5, _A5_H, ch)
    cl = wp.where(s5, _A5_L, cl)
    far = b > ZERO
    tf = wp.where(far, tlo, ZERO)
    nh, nl = _two_sum(t - b, tf)
    p = t * b
    ts, tl = _split(t)
    e = (ts * b - p) + tl * b
    dh, de = _two_sum(ONE, p)
    dl = de + (e + tf * b)
    rd = ONE / dh
    u = nh * rd
    p2, e2 = _two_prod(u, dh)
    ulo = wp.where(far, ((((nh - p2) - e2) + nl) - u * dl) * rd, wp.where(t < _TINY_T, ZERO, tlo))
    z = u * u
    z2 = z * z
    q = ((_Q0 + _Q1 * z) + z2 * (_Q2 + _Q3 * z)) + (z2 * z2) * ((_Q4 + _Q5 * z) + z2 * _Q6)
    kh = wp.where(swap, _PIO2_HI, wp.where(negx, _PI_HI, ZERO))
    kl = wp.where(swap, _PIO2_LO, wp.where(negx, _PI_LO, ZERO))
    sg = wp.where(swap != negx, _M1, ONE)
    ah, ae = _two_sum(kh, sg * ch)
    al = ae + (kl + sg * cl)
    sh, se = _two_sum(ah, sg * u)
    th = sh + ((al + sg * (ulo + u * z * q)) + se)
    return wp.where(negy, _neg(th), th)


@wp.func
def atan2(y: wp.float64, x: wp.float64) -> wp.float64:
    """numpy.arctan2, bit for bit."""
    ay = wp.abs(y)
    ax = wp.abs(x)
    swap = ay > ax
    num = wp.where(swap, ax, ay)
    den = wp.where(swap, ay, ax)
    inf = den > _MAXF
    if inf:
        if num > _MAXF:
            num = ONE
        else:
            num = ZERO
    if inf or den == ZERO:
        den = ONE
    t = num / den
    s = ONE
    if den > _BIG:
        s = _DOWN
    elif den < _SMALL:
        s = _UP
    ns = num * s
    ds = den * s
    rd = ONE / ds
    p, e = _two_prod(t, ds)
    tlo = ((ns - p) - e) * rd
    th = _angle(t, tlo, swap, signbit(x), signbit(y))
    if x != x or y != y:
        return nan64()
    return th


@wp.func
def atan(x: wp.float64) -> wp.float64:
    """numpy.arctan, bit for bit."""
    return atan2(x, ONE)


@wp.func
def asin(x: wp.float64) -> wp.float64:
    """numpy.arcsin, bit for bit; NaN outside [-1, 1]."""
    ay = wp.abs(x)
    p, e = _two_prod(ay, ay)
    wh, we = _two_sum(ONE, _neg(p))
    wl = we - e
    d = wp.sqrt(wh)
    if not (d == d):
        return nan64()
    p2, e2 = _two_prod(d, d)
    dl = ZERO
    if d > ZERO:
        dl = (((wh - p2) - e2) + wl) / (TWO * d)
    swap = ay > d
    num = ay
    den = d
    if swap:
        num = d
        den = ay
    t = num / den
    p3, e3 = _two_prod(t, den)
    corr = _neg(t * dl)
    if swap:
        corr = dl
    tlo = (((num - p3) - e3) + corr) / den
    return _angle(t, tlo, swap, False, signbit(x))


@wp.func
def _sincos(x: wp.float64):
    n = (x * _TWO_OVER_PI + _RND) - _RND
    a = x - n * _P1
    b, eb = _two_sum(a, _neg(n * _P2))
    c, ec = _two_sum(b, _neg(n * _P3))
    lo = (eb + ec) - n * _P4
    rh = c + lo
    rl = lo - (rh - c)
    ok = wp.abs(rh) <= _RMAX
    rh = wp.where(ok, rh, HALF)
    rl = wp.where(ok and wp.abs(rl) <= _TAIL_MAX, rl, ZERO)
    m = n - FOUR * ((n * QUARTER + _RND) - _RND)
    z, zl = _two_prod(rh, rh)
    S = (((((_S6 * z + _S5) * z + _S4) * z + _S3) * z + _S2) * z + _S1) * z + _S0
    st = rh * (z * S) + ((rl - rl * (HALF * z)) + rh * (zl * S))
    sh = rh + st
    sl = st - (sh - rh)
    C = ((((_C5 * z + _C4) * z + _C3) * z + _C2) * z + _C1) * z + _C0
    hz = HALF * z
    w = ONE - hz
    ct = (((ONE - w) - hz) - HALF * zl) + (z * (z * C) - rh * rl)
    ch = w + ct
    cl = ct - (ch - w)
    return sh, sl, ch, cl, m


@wp.func
def sin(x: wp.float64) -> wp.float64:
    """numpy.sin, bit for bit."""
    sh, sl, ch, cl, m = _sincos(x)
    v = wp.where(m == ZERO, sh, wp.where(m == ONE, ch, wp.where(m == _M1, _neg(ch), _neg(sh))))
    v = wp.where(x == ZERO, x, v)
    if not (x - x == ZERO) or v != v:
        return nan64()
    return v


@wp.func
def cos(x: wp.float64) -> wp.float64:
    """numpy.cos, bit for bit."""
    if not (x - x == ZERO):
        return nan64()
    sh, sl, ch, cl, m = _sincos(x)
    v = wp.where(m == ZERO, ch, wp.where(m == ONE, _neg(sh), wp.where(m == _M1, sh, _neg(ch))))
    if v != v:
        return nan64()
    return v


@wp.func
def tan(x: wp.float64) -> wp.float64:
    """numpy.tan, bit for bit."""
    sh, sl, ch, cl, m = _sincos(x)
    odd = m == ONE or m == _M1
    nh = sh
    nl = sl
    dh = ch
    dl = cl
    if odd:
        nh = ch
        nl = cl
        dh = sh
        dl = sl
    q = nh / dh
    p, e = _two_prod(q, dh)
    v = q + ((((nh - p) - e) + nl) - q * dl) / dh
    v = wp.where(odd, _neg(v), v)
    v = wp.where(x == ZERO, x, v)
    if not (x - x == ZERO) or v != v:
        return nan64()
    return v
