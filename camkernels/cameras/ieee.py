"""Elementary functions from IEEE-exact operations only, mirrored by kernels/cameras/ieee.py, so numpy
and Warp on every device give the same bits (libm's and CUDA's own differ in the last bits). Error
below 1 ulp; sin, cos, tan for |x| <= 1e7 (finite but inaccurate beyond); NaN out is np.nan."""

import numpy as np

_NAN = np.float64(np.nan)
_SPLIT = 134217729.0  # 2^27 + 1: Veltkamp's split into two 26-bit halves
_RND = 6755399441055744.0  # 1.5 * 2^52: (v + _RND) - _RND is v rounded to an integer, |v| < 2^51

_PI_HI, _PI_LO = 3.141592653589793, 1.2246467991473532e-16
_PIO2_HI, _PIO2_LO = 1.5707963267948966, 6.123233995736766e-17

# atan on [0, 1]: atan(t) = atan(b) + atan(u), u = (t - b) / (1 + t b), for the breakpoint b of
# t's interval (lower edge, b, atan(b) as hi + lo); |u| < 0.13 and |atan(u)| < atan(t) / 4.
_ATAN_TABLE = (
    (0.1259765625, 0.154296875, 0.15308959839910466, -4.224806234642039e-18),
    (0.1826171875, 0.224609375, 0.2209426087604659, -8.993962824288568e-18),
    (0.267578125, 0.330078125, 0.3188180114834583, 5.5952415976126745e-18),
    (0.396484375, 0.49609375, 0.4605177287672711, -8.676149527392704e-18),
    (0.60546875, 0.78515625, 0.665624112284961, 4.2738860488085e-17),
)
# atan(u) = u + u z q(z), z = u^2, |u| <= 0.126 (least squares fit, relative error < 1e-20)
_Q0 = -0.3333333333333333
_Q1 = 0.199999999999958
_Q2 = -0.14285714283062861
_Q3 = 0.11111110366884508
_Q4 = -0.09090800505708971
_Q5 = 0.07683720936652619
_Q6 = -0.06316238366303949

# pi/2 = _P1 + _P2 + _P3 + _P4 (+ 5e-45); _P1.._P3 have 30 bits, so n _Pk is exact for |n| < 2^23
_TWO_OVER_PI = 0.6366197723675814
_P1 = 1.5707963276654482
_P2 = -8.705515692000731e-10
_P3 = -3.503434396954818e-19
_P4 = -1.1351118607522202e-28
# sin(r) = r + r z s(z), cos(r) = 1 - z/2 + z^2 c(z), z = r^2, |r| <= pi/4 (relative error < 1e-19)
_S0 = -0.16666666666666666
_S1 = 0.008333333333333097
_S2 = -0.0001984126984105174
_S3 = 2.755731912621585e-06
_S4 = -2.505208515228346e-08
_S5 = 1.6056144703419885e-10
_S6 = -7.479784561238305e-13
_C0 = 0.041666666666666595
_C1 = -0.0013888888888873461
_C2 = 2.480158728911982e-05
_C3 = -2.75573142586856e-07
_C4 = 2.0875711707973596e-09
_C5 = -1.1359097367079006e-11
_RMAX = 0.8  # |r| never exceeds it in range; beyond the range, r is clamped to stay finite


def _two_sum(a, b):
    """(s, e): s = fl(a + b) and a + b = s + e exactly."""
    s = a + b
    bb = s - a
    return s, (a - (s - bb)) + (b - bb)


def _split(a):
    c = _SPLIT * a
    hi = c - (c - a)
    return hi, a - hi


def _two_prod(a, b):
    """(p, e): p = fl(a b) and a b = p + e exactly (no overflow, no underflow)."""
    p = a * b
    ah, al = _split(a)
    bh, bl = _split(b)
    return p, (((ah * bh - p) + ah * bl) + al * bh) + al * bl


def _angle(t, tlo, swap, negx, negy):
    """The angle of (x, y) from t + tlo = min(|x|, |y|) / max(|x|, |y|) in [0, 1], swap = |y| > |x|
    and the signs of x and y."""
    b = np.zeros_like(t)
    ch = np.zeros_like(t)
    cl = np.zeros_like(t)
    for lower, bk, chk, clk in _ATAN_TABLE:
        sel = t >= lower
        b = np.where(sel, bk, b)
        ch = np.where(sel, chk, ch)
        cl = np.where(sel, clk, cl)
    # u + ulo = (t + tlo - b) / (1 + (t + tlo) b) to twice the precision (u = t and ulo = tlo for b = 0,
    # tlo dropped for t < 2^-400, where its residual may have underflowed)
    far = b > 0.0
    tf = np.where(far, tlo, 0.0)
    nh, nl = _two_sum(t - b, tf)
    p = t * b  # b has 9 bits, so b is its own high half (Dekker, 2 products fewer)
    ts, tl = _split(t)
    e = (ts * b - p) + tl * b
    dh, de = _two_sum(1.0, p)
    dl = de + (e + tf * b)
    rd = 1.0 / dh  # u and its residual by one reciprocal (off the critical path)
    u = nh * rd
    p, e = _two_prod(u, dh)
    ulo = np.where(far, ((((nh - p) - e) + nl) - u * dl) * rd, np.where(t < 2.0**-400, 0.0, tlo))
    z = u * u
    z2 = z * z
    q = ((_Q0 + _Q1 * z) + z2 * (_Q2 + _Q3 * z)) + (z2 * z2) * ((_Q4 + _Q5 * z) + z2 * _Q6)
    # angle = k + sg (atan(b) + atan(u)): k = 0, pi/2 (swapped) or pi (x < 0, not swapped)
    kh = np.where(swap, _PIO2_HI, np.where(negx, _PI_HI, 0.0))
    kl = np.where(swap, _PIO2_LO, np.where(negx, _PI_LO, 0.0))
    sg = np.where(swap != negx, -1.0, 1.0)
    ah, ae = _two_sum(kh, sg * ch)
    al = ae + (kl + sg * cl)
    sh, se = _two_sum(ah, sg * u)
    th = sh + ((al + sg * (ulo + u * z * q)) + se)
    return np.where(negy, -th, th)


def atan2(y, x):
    """numpy.arctan2: the angle of (x, y) in [-pi, pi], with its signed zeros and infinities."""
    y = np.asarray(y, dtype=np.float64)
    x = np.asarray(x, dtype=np.float64)
    with np.errstate(all="ignore"):
        ay = np.abs(y)
        ax = np.abs(x)
        swap = ay > ax
        num = np.where(swap, ax, ay)
        den = np.where(swap, ay, ax)
        # infinities -> 1 and the other side -> 0 (or both 1); 0 / 0 -> 0 / 1
        inf = den == np.inf
        num = np.where(inf, np.where(num == np.inf, 1.0, 0.0), num)
        den = np.where(inf | (den == 0.0), 1.0, den)
        t = num / den
        # tlo = num / den - t, from the exact residual (scaled so that its products stay exact)
        s = np.where(den > 2.0**500, 2.0**-600, np.where(den < 2.0**-500, 2.0**600, 1.0))
        ns = num * s
        ds = den * s
        rd = 1.0 / ds
        p, e = _two_prod(t, ds)
        tlo = ((ns - p) - e) * rd
        th = _angle(t, tlo, swap, np.signbit(x), np.signbit(y))
        th = np.where((x != x) | (y != y), _NAN, th)
    return th[()]


def atan(x):
    """numpy.arctan (atan2(x, 1))."""
    return atan2(x, 1.0)


def asin(x):
    """numpy.arcsin: the angle of (sqrt(1 - x^2), x), the root to twice the precision; NaN outside
    [-1, 1]."""
    x = np.asarray(x, dtype=np.float64)
    with np.errstate(all="ignore"):
        ay = np.abs(x)
        p, e = _two_prod(ay, ay)
        wh, we = _two_sum(1.0, -p)
        wl = we - e
        d = np.sqrt(wh)
        p, e = _two_prod(d, d)
        dl = np.where(d > 0.0, (((wh - p) - e) + wl) / (2.0 * d), 0.0)
        swap = ay > d
        num = np.where(swap, d, ay)
        den = np.where(swap, ay, d)
        t = num / den
        p, e = _two_prod(t, den)
        tlo = (((num - p) - e) + np.where(swap, dl, -(t * dl))) / den
        th = _angle(t, tlo, swap, False, np.signbit(x))
        th = np.where(d == d, th, _NAN)
    return th[()]


def _sincos(x):
    """(sh, sl, ch, cl, m): sin(r) = sh + sl and cos(r) = ch + cl for x = r + n pi/2, m = n mod 4 in
    -2..2."""
    n = (x * _TWO_OVER_PI + _RND) - _RND
    a = x - n * _P1
    b, eb = _two_sum(a, -(n * _P2))
    c, ec = _two_sum(b, -(n * _P3))
    lo = (eb + ec) - n * _P4
    rh = c + lo
    rl = lo - (rh - c)
    ok = np.abs(rh) <= _RMAX
    rh = np.where(ok, rh, 0.5)
    rl = np.where(ok & (np.abs(rl) <= 2.0**-40), rl, 0.0)
    m = n - 4.0 * ((n * 0.25 + _RND) - _RND)
    z, zl = _two_prod(rh, rh)
    S = (((((_S6 * z + _S5) * z + _S4) * z + _S3) * z + _S2) * z + _S1) * z + _S0
    st = rh * (z * S) + ((rl - rl * (0.5 * z)) + rh * (zl * S))
    sh = rh + st
    sl = st - (sh - rh)
    C = ((((_C5 * z + _C4) * z + _C3) * z + _C2) * z + _C1) * z + _C0
    hz = 0.5 * z
    w = 1.0 - hz
    ct = (((1.0 - w) - hz) - 0.5 * zl) + (z * (z * C) - rh * rl)
    ch = w + ct
    cl = ct - (ch - w)
    return sh, sl, ch, cl, m


def _finish(x, v):
    """v, NaN (np.nan's bits) for non-finite x and for NaN v."""
    return np.where((x - x == 0.0) & (v == v), v, _NAN)[()]


def sin(x):
    """numpy.sin."""
    x = np.asarray(x, dtype=np.float64)
    with np.errstate(all="ignore"):
        sh, sl, ch, cl, m = _sincos(x)
        v = np.where(m == 0.0, sh, np.where(m == 1.0, ch, np.where(m == -1.0, -ch, -sh)))
        return _finish(x, np.where(x == 0.0, x, v))


def cos(x):
    """numpy.cos."""
    x = np.asarray(x, dtype=np.float64)
    with np.errstate(all="ignore"):
        sh, sl, ch, cl, m = _sincos(x)
        v = np.where(m == 0.0, ch, np.where(m == 1.0, -sh, np.where(m == -1.0, sh, -ch)))
        return _finish(x, v)


def tan(x):
    """numpy.tan: sin / cos (or -cos / sin in odd quadrants) divided to twice the precision."""
    x = np.asarray(x, dtype=np.float64)
    with np.errstate(all="ignore"):
        sh, sl, ch, cl, m = _sincos(x)
        odd = (m == 1.0) | (m == -1.0)
        nh = np.where(odd, ch, sh)
        nl = np.where(odd, cl, sl)
        dh = np.where(odd, sh, ch)
        dl = np.where(odd, sl, cl)
        q = nh / dh
        p, e = _two_prod(q, dh)
        v = q + ((((nh - p) - e) + nl) - q * dl) / dh
        v = np.where(odd, -v, v)
        return _finish(x, np.where(x == 0.0, x, v))
