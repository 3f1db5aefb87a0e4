"""numba twins of :mod:`phongref.elementary`: the same operations, in the same order, one element at a time.

:mod:`phongref.elementary` evaluates every branch of a function on whole
blocks and picks with ``np.where``; a twin takes the branch each element
needs, with the same formulas and constants, so the results are the same
bits (``tests/test_elementary.py`` compares them on ~400 000 random and
edge arguments per function). The renderer's hot ones — the specular
lobe's power (:func:`powf_array`), a sphere's ``atan2`` and the tangents'
``hypot`` — first run a loop without branches over the arguments of their
common case (selects only, which LLVM vectorises: 2–4 ns an element here,
against ~100–300 for the numpy form and ~40 for the branching twin), and
redo the rest with the full function. numba compiles without ``fastmath``:
LLVM then neither reassociates nor contracts a multiply and an add into an
FMA, and ``sqrt`` is the correctly rounded instruction; ``frexp``,
``ldexp``, ``trunc``, ``floor`` and ``rint`` are exact (``frexp`` and
``ldexp`` of normal numbers, and fdlibm's low-word clearing, are bit
operations here: the library calls cost ~10 ns each). Every NaN result is
the canonical quiet NaN, as :func:`phongref.elementary._elementwise` makes
its own.

:mod:`phongref.elementary` calls these for arrays of at least
``elementary.TWIN_MIN`` elements once numba is loaded in the process (the
renderer's kernels path loads it); nothing else needs to import this module.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, types
from numba.core.extending import intrinsic

from phongref import elementary as el

__all__ = ["sincos_array", "tan_array", "atan_array", "atan2_array", "asin_array", "acos_array",
           "exp_array", "log_array", "pow_array", "powf_array", "hypot_array"]

_NAN = math.nan
_INF = math.inf
# numba reads el's constants as compile-time constants; tuples of them, not lists
_T, _AT, _PS, _QS, _LG, _L = (tuple(el._T), tuple(el._AT), tuple(el._PS), tuple(el._QS), tuple(el._LG),
                              tuple(el._L))
_ATAN_HI = tuple(float(v) for v in el._ATAN_HI)
_ATAN_LO = tuple(float(v) for v in el._ATAN_LO)

_jit = njit(inline="always", error_model="numpy")
_kernel = njit(cache=True, nogil=True, error_model="numpy")


# --------------------------------------------------------------------------- exact building blocks

@intrinsic
def _as_bits(typingctx, x):
    """The int64 with ``x``'s bit pattern (an LLVM bitcast)."""
    def codegen(context, builder, signature, args):
        return builder.bitcast(args[0], context.get_value_type(types.int64))

    return types.int64(types.float64), codegen


@intrinsic
def _from_bits(typingctx, b):
    """The float64 with bit pattern ``b``."""
    def codegen(context, builder, signature, args):
        return builder.bitcast(args[0], context.get_value_type(types.float64))

    return types.float64(types.int64), codegen


@_jit
def _high_word(x):
    return _from_bits(_as_bits(x) & -4294967296)


@_jit
def _frexp(x):
    """``math.frexp``, without its call for a normal ``x``."""
    b = _as_bits(x)
    biased = (b >> 52) & 0x7FF
    if biased == 0 or biased == 0x7FF:
        return math.frexp(x)
    return _from_bits((b & ~(0x7FF << 52)) | (0x3FE << 52)), biased - 1022


@_jit
def _ldexp(y, k):
    """``math.ldexp``, without its call where ``y`` and the result are normal."""
    b = _as_bits(y)
    biased = ((b >> 52) & 0x7FF) + k
    if ((b >> 52) & 0x7FF) == 0 or biased <= 0 or biased >= 0x7FF:
        return math.ldexp(y, k)
    return _from_bits(b + (k << 52))


@_jit
def _two_sum(a, b):
    s = a + b
    bb = s - a
    return s, (a - (s - bb)) + (b - bb)


@_jit
def _split(a):
    c = 134217729.0 * a
    hi = c - (c - a)
    return hi, a - hi


@_jit
def _two_prod(a, b):
    p = a * b
    ah, al = _split(a)
    bh, bl = _split(b)
    return p, ((ah * bh - p) + ah * bl + al * bh) + al * bl


@_jit
def _canonical(v):
    return _NAN if v != v else v


# --------------------------------------------------------------------------- sin, cos, tan

@_jit
def _reduce(x):
    fn = np.rint(x * el._INVPIO2)
    a = x - fn * el._PIO2_1
    r1, e1 = _two_sum(a, -(fn * el._PIO2_2))
    r2, e2 = _two_sum(r1, -(fn * el._PIO2_3))
    y0, y1 = _two_sum(r2, (e1 + e2) - fn * el._PIO2_3T)
    return y0, y1, fn - 4.0 * np.floor(0.25 * fn)


@_jit
def _kernel_sin(x, y):
    z = x * x
    v = z * x
    r = el._S2 + z * (el._S3 + z * (el._S4 + z * (el._S5 + z * el._S6)))
    return x - ((z * (0.5 * y - v * r) - y) - v * el._S1)


@_jit
def _kernel_cos(x, y):
    z = x * x
    r = z * (el._C1 + z * (el._C2 + z * (el._C3 + z * (el._C4 + z * (el._C5 + z * el._C6)))))
    ax = abs(x)
    if ax < el._COS_SMALL:
        return 1.0 - (0.5 * z - (z * r - x * y))
    qx = 0.28125 if ax >= el._COS_LARGE else 0.25 * _high_word(ax)
    return (1.0 - qx) - ((0.5 * z - qx) - (z * r - x * y))


@_jit
def _sincos(x):
    if not math.isfinite(x):
        return _NAN, _NAN
    y0, y1, n = _reduce(x)
    s, c = _kernel_sin(y0, y1), _kernel_cos(y0, y1)
    odd = n == 1.0 or n == 3.0
    sin_x = (c if odd else s) * (-1.0 if n >= 2.0 else 1.0)
    cos_x = (s if odd else c) * (-1.0 if n == 1.0 or n == 2.0 else 1.0)
    if x == 0:
        sin_x = x
    return sin_x, cos_x


@_jit
def _kernel_tan(x, y, odd):
    big = abs(x) >= el._TAN_BIG
    sign = -1.0 if x < 0 else 1.0
    if big:
        x = (el._PIO4 - sign * x) + (el._PIO4_LO - sign * y)
        y = 0.0
    z = x * x
    w = z * z
    T = _T
    r = T[1] + w * (T[3] + w * (T[5] + w * (T[7] + w * (T[9] + w * T[11]))))
    v = z * (T[2] + w * (T[4] + w * (T[6] + w * (T[8] + w * (T[10] + w * T[12])))))
    s = z * x
    r = y + z * (s * (r + v) + y)
    r = r + T[0] * s
    w = x + r
    if big:
        iy = -1.0 if odd else 1.0
        return sign * (iy - 2.0 * (x - (w * w / (w + iy) - r)))
    if not odd:
        return w
    zh = _high_word(w)
    v = r - (zh - x)
    a = -1.0 / w
    t = _high_word(a)
    s = 1.0 + t * zh
    return t + a * (s + t * v)


@_jit
def _tan(x):
    if not math.isfinite(x):
        return _NAN
    if x == 0:
        return x
    y0, y1, n = _reduce(x)
    return _kernel_tan(y0, y1, n == 1.0 or n == 3.0)


# --------------------------------------------------------------------------- atan, atan2

@_jit
def _atan_parts(ax, delta):
    # Selects, not branches: the interval is unpredictable from one element to the next.
    c0, c1, c2, c3 = ax < 0.4375, ax < 0.6875, ax < 1.1875, ax < 2.4375
    t = ax if c0 else ((2.0 * ax - 1.0) / (2.0 + ax) if c1 else (
        (ax - 1.0) / (ax + 1.0) if c2 else ((ax - 1.5) / (1.0 + 1.5 * ax) if c3 else -1.0 / ax)))
    H, O = _ATAN_HI, _ATAN_LO
    hi = 0.0 if c0 else (H[1] if c1 else (H[2] if c2 else (H[3] if c3 else H[4])))
    lo = 0.0 if c0 else (O[1] if c1 else (O[2] if c2 else (O[3] if c3 else O[4])))
    z = t * t
    w = z * z
    A = _AT
    s1 = z * (A[0] + w * (A[2] + w * (A[4] + w * (A[6] + w * (A[8] + w * A[10])))))
    s2 = w * (A[1] + w * (A[3] + w * (A[5] + w * (A[7] + w * A[9]))))
    return hi, ((t * (s1 + s2) - lo) - delta) - t


@_jit
def _atan2_normal(y, x):
    """:func:`_atan2` without a branch, and whether it holds: ``x`` and ``y`` finite and normal."""
    ax, ay = abs(x), abs(y)
    q = ay / ax
    bx, by = _as_bits(ax), _as_bits(ay)
    ex, ey = ((bx >> 52) & 0x7FF) - 1022, ((by >> 52) & 0x7FF) - 1022
    mid = abs(ey - ex) <= 60
    e = max(ex, ey) if mid else 0
    xs, ys = _from_bits(bx - (e << 52)), _from_bits(by - (e << 52))  # ldexp by −e: both stay normal
    p, pe = _two_prod(q, xs)
    q_lo = ((ys - p) - pe) / xs
    delta = q_lo / (1.0 + q * q) if mid else 0.0
    hi, u = _atan_parts(q, delta)
    s, e_s = _two_sum(el._PI, -hi)
    r = math.copysign(s + (u + (e_s + el._PI_LO)) if x < 0 else hi - u, y)
    ok = (ax >= 2.0**-1022) & (ax < _INF) & (ay >= 2.0**-1022) & (ay < _INF)
    return r, ok


@_jit
def _atan(x):
    if x != x:
        return _NAN
    ax = abs(x)
    if ax >= 2.0**66:
        return math.copysign(_ATAN_HI[4] + _ATAN_LO[4], x)
    hi, u = _atan_parts(ax, 0.0)
    return math.copysign(hi - u, x)


@_jit
def _atan2(y, x):
    if x != x or y != y:
        return _NAN
    ax, ay = abs(x), abs(y)
    neg_x = math.copysign(1.0, x) < 0
    if ay == 0:
        return math.copysign(el._PI, y) if neg_x else y
    if ax == 0:
        return math.copysign(_ATAN_HI[4], y)
    if math.isinf(ax) and math.isinf(ay):
        return math.copysign(3.0 * el._PIO4 if neg_x else el._PIO4, y)
    q = ay / ax
    ex, ey = _frexp(ax)[1], _frexp(ay)[1]
    delta = 0.0
    if abs(ey - ex) <= 60 and math.isfinite(q) and math.isfinite(ax):
        e = max(ex, ey)
        xs, ys = _ldexp(ax, -e), _ldexp(ay, -e)
        p, pe = _two_prod(q, xs)
        q_lo = ((ys - p) - pe) / xs
        delta = q_lo / (1.0 + q * q)
    hi, u = _atan_parts(q, delta)
    if neg_x:
        s, e_s = _two_sum(el._PI, -hi)
        return math.copysign(s + (u + (e_s + el._PI_LO)), y)
    return math.copysign(hi - u, y)


# --------------------------------------------------------------------------- asin, acos

@_jit
def _asin_pq(t):
    P, Q = _PS, _QS
    p = t * (P[0] + t * (P[1] + t * (P[2] + t * (P[3] + t * (P[4] + t * P[5])))))
    q = 1.0 + t * (Q[0] + t * (Q[1] + t * (Q[2] + t * Q[3])))
    return p, q


@_jit
def _asin(x):
    ax = abs(x)
    if ax > 1.0 or x != x:
        return _NAN
    if x == 0:
        return x
    if ax == 1.0:
        return x * el._PIO2_HI + x * el._PIO2_LO
    if ax < 0.5:
        p, q = _asin_pq(x * x)
        return x + x * (p / q)
    w = 1.0 - ax
    t = w * 0.5
    p, q = _asin_pq(t)
    s = math.sqrt(t)
    if ax >= el._ASIN_NEAR_ONE:
        w = p / q
        big = el._PIO2_HI - (2.0 * (s + s * w) - el._PIO2_LO)
    else:
        w = _high_word(s)
        c = (t - w * w) / (s + w)
        r = p / q
        p = 2.0 * s * r - (el._PIO2_LO - 2.0 * c)
        q = el._PIO4 - 2.0 * w
        big = el._PIO4 - (p - q)
    return math.copysign(big, x)


@_jit
def _acos(x):
    if abs(x) > 1.0 or x != x:
        return _NAN
    if x == 1.0:
        return 0.0
    if x == -1.0:
        return el._PI + 2.0 * el._PIO2_LO
    if abs(x) < 0.5:
        p, q = _asin_pq(x * x)
        return el._PIO2_HI - (x - (el._PIO2_LO - x * (p / q)))
    if x < 0:
        z = (1.0 + x) * 0.5
        p, q = _asin_pq(z)
        s = math.sqrt(z)
        return el._PI - 2.0 * (s + ((p / q) * s - el._PIO2_LO))
    z = (1.0 - x) * 0.5
    s = math.sqrt(z)
    df = _high_word(s)
    c = (z - df * df) / (s + df)
    p, q = _asin_pq(z)
    return 2.0 * (df + ((p / q) * s + c))


# --------------------------------------------------------------------------- exp, log

@_jit
def _exp_rational(r):
    t = r * r
    return r - t * (el._P1 + t * (el._P2 + t * (el._P3 + t * (el._P4 + t * el._P5))))


@_jit
def _exp(x):
    if x != x:
        return _NAN
    if x > el._EXP_OVER:
        return _INF
    if x < el._EXP_UNDER:
        return 0.0
    k = np.trunc(el._INVLN2 * x + math.copysign(0.5, x)) if abs(x) >= el._EXP_HALF_LN2 else 0.0
    hi = x - k * el._LN2_HI
    lo = k * el._LN2_LO
    r = hi - lo
    c = _exp_rational(r)
    y = 1.0 - ((lo - (r * c) / (2.0 - c)) - hi)
    return _ldexp(y, int(k))


@_jit
def _log(x):
    if x != x or x < 0:
        return _NAN
    if x == 0:
        return -_INF
    if x == _INF:
        return _INF
    m, e = _frexp(x)
    m = 2.0 * m
    hx = np.floor((m - 1.0) * 2.0**20)
    up = hx >= 0x6A09C
    k = (e - 1) + (1 if up else 0)
    f = (0.5 * m if up else m) - 1.0
    dk = float(k)
    if hx == 0 or hx >= 0xFFFFE:
        R = f * f * (0.5 - 0.33333333333333333 * f)
        return dk * el._LN2_HI - ((R - dk * el._LN2_LO) - f)
    s = f / (2.0 + f)
    z = s * s
    w = z * z
    L = _LG
    t1 = w * (L[1] + w * (L[3] + w * L[5]))
    t2 = z * (L[0] + w * (L[2] + w * (L[4] + w * L[6])))
    R = t2 + t1
    if hx >= 0x6147A and hx <= 0x6B851:
        hfsq = 0.5 * f * f
        return dk * el._LN2_HI - ((hfsq - (s * (hfsq + R) + dk * el._LN2_LO)) - f)
    return dk * el._LN2_HI - ((s * (f - R) - dk * el._LN2_LO) - f)


# --------------------------------------------------------------------------- pow

@_jit
def _frexp_normal(x):
    """``frexp`` of a normal ``x``: bit operations only, no branch (the lobe's vectorised loop)."""
    b = _as_bits(x)
    return _from_bits((b & ~(0x7FF << 52)) | (0x3FE << 52)), ((b >> 52) & 0x7FF) - 1022


@_jit
def _log2_parts(ax):
    m, e = _frexp(ax)
    return _log2_from(m, e)


@_jit
def _log2_from(m, e):
    """:func:`_log2_parts` of ``ax = m·2**e``."""
    m = 2.0 * m
    j = np.floor((m - 1.0) * 2.0**20)
    k1 = j > 0x3988E and j < 0xBB67A
    up = j >= 0xBB67A
    n = float(e - 1 + (1 if up else 0))
    mn = 0.5 * m if up else m
    bp = el._BP1 if k1 else 1.0
    head = 1.0 + np.floor(0.5 * j) * 2.0**-19
    t_h = (0.5 * head if up else head) + bp
    t_l = mn - (t_h - bp)
    u = mn - bp
    v = 1.0 / (mn + bp)
    ss = u * v
    s_h = _high_word(ss)
    s_l = v * ((u - s_h * t_h) - s_h * t_l)
    s2 = ss * ss
    L = _L
    r = s2 * s2 * (L[0] + s2 * (L[1] + s2 * (L[2] + s2 * (L[3] + s2 * (L[4] + s2 * L[5])))))
    r = r + s_l * (s_h + ss)
    s2 = s_h * s_h
    t_h = _high_word(3.0 + s2 + r)
    t_l = r - ((t_h - 3.0) - s2)
    u = s_h * t_h
    v = s_l * t_h + t_l * ss
    p_h = _high_word(u + v)
    p_l = v - (p_h - u)
    z_h = el._CP_H * p_h
    z_l = el._CP_L * p_h + p_l * el._CP + (el._DP_L1 if k1 else 0.0)
    dp_h = el._DP_H1 if k1 else 0.0
    t1 = _high_word(((z_h + z_l) + dp_h) + n)
    t2 = z_l - (((t1 - n) - dp_h) - z_h)
    return t1, t2


@_jit
def _log2_near_one(ax):
    t = ax - 1.0
    w = (t * t) * (0.5 - t * (0.3333333333333333333333 - t * 0.25))
    u = el._IVLN2_H * t
    v = t * el._IVLN2_L - w * el._IVLN2
    t1 = _high_word(u + v)
    return t1, v - (t1 - u)


@_jit
def _exp2_scaled(t1, t2, y, sign):
    p_l, p_h, z = _exp2_product(t1, t2, y)
    if z > 1024.0 or (z == 1024.0 and p_l + el._OVT > z - p_h):
        return sign * _INF
    if z < -1075.0 or (z == -1075.0 and p_l <= z - p_h):
        return sign * 0.0
    v, nn = _exp2_mantissa(p_l, p_h, z)
    return sign * _ldexp(v, int(nn))


@_jit
def _exp2_product(t1, t2, y):
    """``y·(t1 + t2) = p_h + p_l`` (``p_h`` exact) and its sum ``z``."""
    y1 = _high_word(y)
    p_l = (y - y1) * t1 + y * t2
    p_h = y1 * t1
    return p_l, p_h, p_l + p_h


@_jit
def _exp2_mantissa(p_l, p_h, z):
    """``2**(p_h + p_l) = v·2**nn``, ``v`` in [~0.7, ~1.4]."""
    nn = np.rint(z)
    p_h = p_h - nn
    t = _high_word(p_l + p_h)
    u = t * el._LG2_H
    v = (p_l - (t - p_h)) * el._LG2 + t * el._LG2_L
    z = u + v
    w = v - (z - u)
    t1 = _exp_rational(z)
    r = (z * t1) / (t1 - 2.0) - (w + z * w)
    return 1.0 - (r - z), nn


@_jit
def _pow_lobe(x, y):
    """:func:`_pow` without a branch, and whether it holds: ``x`` normal in (0, 1), ``0 < y < 2**31``,
    ``|y·log2 x| <= 1000`` (no special case but y = 2, 1, 0.5; no overflow; a normal result).

    The same operations as :func:`_pow` takes there, so the same bits; a loop of these vectorises
    (LLVM if-converts the selects), ~10× the speed of :func:`_pow`'s branches.
    """
    m, e = _frexp_normal(x)
    t1, t2 = _log2_from(m, e)
    p_l, p_h, z = _exp2_product(t1, t2, y)
    v, nn = _exp2_mantissa(p_l, p_h, z)
    r = _from_bits(_as_bits(v) + (np.int64(nn) << 52))  # ldexp of a normal v to a normal result
    r = math.sqrt(x) if y == 0.5 else r
    r = x * x if y == 2.0 else r
    r = x if y == 1.0 else r
    ok = (x >= 2.0**-1022) & (x < 1.0) & (y > 0.0) & (y < 2.0**31) & (z >= -1000.0) & (z <= 1000.0)
    return r, ok


@_jit
def _pow(x, y):
    ax, ay = abs(x), abs(y)
    if y == 0:
        return 1.0
    if x != x or y != y:
        return 1.0 if x == 1.0 else _NAN
    if math.isinf(y):
        if ax == 1.0:
            return 1.0
        if ax > 1.0:
            return _INF if y > 0 else 0.0
        return _INF if y < 0 else 0.0
    if y == 2.0:
        return x * x
    if y == 1.0:
        return x
    if y == -1.0:
        return 1.0 / x
    negative = math.copysign(1.0, x) < 0
    if y == 0.5 and not negative:
        return math.sqrt(x)
    integer = np.floor(ay) == ay
    half = (ay if ay < 2.0**53 else 0.0) * 0.5
    odd = integer and np.floor(half) != half
    if ax == 0 or math.isinf(ax) or ax == 1.0:
        z = 1.0 / ax if y < 0 else ax
        if negative and ax == 1.0 and not integer:
            return _NAN
        return -z if negative and odd else z
    if negative and not integer:
        return _NAN
    sign = -1.0 if negative and odd else 1.0
    if ay >= el._POW_BIG_Y:
        huge_y = ay >= el._POW_HUGE_Y
        below = ax < 1.0 if huge_y else ax < el._POW_BELOW_ONE
        above = ax > 1.0 if huge_y else ax >= el._POW_ABOVE_ONE
        if below:
            return sign * (_INF if y < 0 else 0.0)
        if above:
            return sign * (_INF if y > 0 else 0.0)
        t1, t2 = _log2_near_one(ax)
    else:
        t1, t2 = _log2_parts(ax)
    return _exp2_scaled(t1, t2, y, sign)


# --------------------------------------------------------------------------- hypot

@_jit
def _hypot(x, y):
    ax, ay = abs(x), abs(y)
    if math.isinf(ax) or math.isinf(ay):
        return _INF
    if ax != ax or ay != ay:
        return _NAN
    a, b = max(ax, ay), min(ax, ay)
    if a > b * 2.0**60:
        return ax + ay
    if a == 0:
        return 0.0
    e = _frexp(a)[1]
    a, b = _ldexp(a, -e), _ldexp(b, -e)
    w = a - b
    if w > b:
        t1 = _high_word(a)
        t2 = a - t1
        out = math.sqrt(t1 * t1 - (b * (-b) - t2 * (a + t1)))
    else:
        a2 = a + a
        y1 = _high_word(b)
        y2 = b - y1
        t1 = _high_word(a2)
        t2 = a2 - t1
        out = math.sqrt(t1 * y1 - (w * (-w) - (t1 * y2 + t2 * b)))
    return _ldexp(out, e)


@_jit
def _hypot_normal(x, y):
    """:func:`_hypot` without a branch, and whether it holds: both finite and normal, within 2**60."""
    ax, ay = abs(x), abs(y)
    a, b = max(ax, ay), min(ax, ay)
    ba = _as_bits(a)
    e = ((ba >> 52) & 0x7FF) - 1022
    a, b = _from_bits(ba - (e << 52)), _from_bits(_as_bits(b) - (e << 52))  # ldexp by −e
    w = a - b
    t1 = _high_word(a)
    t2 = a - t1
    apart = math.sqrt(t1 * t1 - (b * (-b) - t2 * (a + t1)))
    a2 = a + a
    y1 = _high_word(b)
    y2 = b - y1
    t1 = _high_word(a2)
    t2 = a2 - t1
    close = math.sqrt(t1 * y1 - (w * (-w) - (t1 * y2 + t2 * b)))
    out = apart if w > b else close
    r = _from_bits(_as_bits(out) + (e << 52))  # ldexp by e: a normal result
    ok = (ax >= 2.0**-1022) & (ax < 2.0**1020) & (ay >= 2.0**-1022) & (ay < 2.0**1020) & (a <= b * 2.0**60)
    return r, ok


# --------------------------------------------------------------------------- array kernels

@_kernel
def sincos_array(x, out_sin, out_cos):
    """``sin``/``cos`` of each element of float64 ``x`` (|x| <= TRIG_MAX, checked by the caller)."""
    for i in range(x.size):
        s, c = _sincos(x[i])
        out_sin[i], out_cos[i] = _canonical(s), _canonical(c)


@_kernel
def tan_array(x, out):
    for i in range(x.size):
        out[i] = _canonical(_tan(x[i]))


@_kernel
def atan_array(x, out):
    for i in range(x.size):
        out[i] = _canonical(_atan(x[i]))


@_kernel
def atan2_array(y, x, out):
    """A vectorised loop where both are finite and normal (a sphere's uv), :func:`_atan2` for the rest."""
    n = x.size
    redo = np.empty(n, np.bool_)
    for i in range(n):
        out[i], ok = _atan2_normal(y[i], x[i])
        redo[i] = not ok
    for i in range(n):
        if redo[i]:
            out[i] = _canonical(_atan2(y[i], x[i]))


@_kernel
def asin_array(x, out):
    for i in range(x.size):
        out[i] = _canonical(_asin(x[i]))


@_kernel
def acos_array(x, out):
    for i in range(x.size):
        out[i] = _canonical(_acos(x[i]))


@_kernel
def exp_array(x, out):
    for i in range(x.size):
        out[i] = _canonical(_exp(x[i]))


@_kernel
def log_array(x, out):
    for i in range(x.size):
        out[i] = _canonical(_log(x[i]))


@_kernel
def pow_array(x, y, out):
    for i in range(x.size):
        out[i] = _canonical(_pow(x[i], y[i]))


@_kernel
def powf_array(x, y, out):
    """float32 ``x**y`` (``y`` one value or one per element): the float64 power rounded once.

    A specular lobe's cosines and exponents (:func:`_pow_lobe`'s domain) take a vectorised loop; any
    element outside it is done again by :func:`_pow`.
    """
    n = x.size
    redo = np.empty(n, np.bool_)
    if y.size == 1:
        yy = np.float64(y[0])
        for i in range(n):
            r, ok = _pow_lobe(np.float64(x[i]), yy)
            out[i] = np.float32(r)
            redo[i] = not ok
    else:
        for i in range(n):
            r, ok = _pow_lobe(np.float64(x[i]), np.float64(y[i]))
            out[i] = np.float32(r)
            redo[i] = not ok
    for i in range(n):
        if redo[i]:
            out[i] = np.float32(_canonical(_pow(np.float64(x[i]), np.float64(y[0] if y.size == 1 else y[i]))))


@_kernel
def hypot_array(x, y, out):
    """A vectorised loop where both are normal and within 2**60 of each other, :func:`_hypot` for the rest."""
    n = x.size
    redo = np.empty(n, np.bool_)
    for i in range(n):
        out[i], ok = _hypot_normal(x[i], y[i])
        redo[i] = not ok
    for i in range(n):
        if redo[i]:
            out[i] = _canonical(_hypot(x[i], y[i]))
