"""Elementary functions that give the same bits on every machine.

numpy hands ``np.sin``, ``np.cos``, ``np.exp``, ``np.power``, ``np.arctan2``,
``np.arcsin``… to loops it picks by the CPU (AVX-512 SVML and Highway code on
one machine, the C library on another), and glibc's libm itself picks FMA
variants of sin, cos, atan, exp, log and pow at run time: the last bits of
a sphere's uv, a rotation matrix or a highlight then depend on the CPU that
computed them. Everything here is written with IEEE 754 basic operations
only — ``+ − × ÷``, ``sqrt``, ``floor``/``trunc``/``rint``,
``frexp``/``ldexp``, comparisons and integer bit operations, numpy
elementwise, each rounded once and never fused — in a fixed order, so no CPU
feature, library or compiler changes a result. Large arrays go to numba
twins of the same operations (:data:`TWIN_MIN`,
:mod:`phongref.native.elementary_kernels`), which give the same bits.

The methods are those of Sun's fdlibm 5.3 (K. C. Ng et al., Sun Microsystems,
1993; ``e_pow.c`` 2004), vectorised, with their published coefficients:
Cody–Waite reduction by π/2 (``e_rem_pio2.c``), minimax polynomials for sin,
cos and tan on [−π/4, π/4] (``k_sin.c``, ``k_cos.c``, ``k_tan.c``), atan's
reduction to four intervals (``s_atan.c``), the rational approximations of
asin and acos (``e_asin.c``, ``e_acos.c``), exp's reduction by ln 2 and
Remez rational form (``e_exp.c``), log's ``2·atanh(s)`` series
(``e_log.c``), pow's extra-precise log2 and exp2 (``e_pow.c``) and hypot's
split squares (``e_hypot.c``); see also J.-M. Muller, *Elementary Functions:
Algorithms and Implementation*, 2nd ed., Birkhäuser 2006, ch. 11 (Cody–Waite)
and ch. 6 (polynomial approximation). fdlibm's "zero the low word" steps are
:func:`_high_word`, an integer AND on the representation. Departures, none of
which loses accuracy: the reduction by π/2 always takes all three of fdlibm's
steps, with exact TwoSums; sin's and tan's kernels always take the tail and
skip fdlibm's tiny-argument shortcuts (the polynomials give the same there);
exp and log have one reduction each (``frexp`` takes subnormals); pow rounds
its exponent with ``rint`` and keeps the sign of an overflow or underflow
to an odd power (fdlibm 5.3 lost it); hypot always scales by a power of
two; and atan2 forms ``y/x`` in double-double and ``π − atan`` from atan's
unevaluated parts, so that neither rounding adds to atan's.

**Accuracy.** Every result is within 1 ulp of the correctly rounded float64
value (``tests/test_elementary.py`` checks this against mpmath at 200 bits
over random and edge arguments; the largest errors measured are listed
there, all below 0.9 ulp), and special values follow C99 Annex F (NaN in,
NaN out, always the canonical quiet NaN; signed zeros; ``pow``'s table of
exact cases).

**Domains.** Every function takes the whole float64 range, except the
argument reduction of sin, cos and tan, which is exact for ``|x| <= 2**20``
(1 048 576 rad, 6·10⁷ degrees; a scene's rotation angles are at most 10⁶
degrees and a sine height's phase at most 2π·4096): a finite ``|x|`` beyond
raises ``ValueError``. Inputs are converted to float64 (float32 exactly);
a scalar in gives a ``numpy.float64`` out, an array an array of its shape.
"""

from __future__ import annotations

import struct
import sys

import numpy as np
from numpy.typing import ArrayLike

__all__ = ["TRIG_MAX", "TWIN_MIN", "sin", "cos", "sincos", "tan", "atan", "atan2", "asin", "acos", "exp",
           "log", "pow", "powf", "hypot"]

#: The largest ``|x|`` (radians) that sin, cos and tan reduce exactly.
TRIG_MAX = 2.0**20


def _w(words: str) -> float:
    """The float64 with the bit pattern ``words`` (two hex words, as fdlibm lists its constants)."""
    return struct.unpack(">d", bytes.fromhex(words.replace(" ", "")))[0]


# --------------------------------------------------------------------------- exact building blocks

_LOW_WORD_CLEAR = np.int64(-(2**32))


def _high_word(x: np.ndarray) -> np.ndarray:
    """``x`` with its low 32 bits cleared, fdlibm's ``SET_LOW_WORD(x, 0)``: a normal ``x`` cut to 21 bits.

    An integer AND on the representation: exact, and the same on every machine.
    """
    return np.bitwise_and(np.asarray(x, np.float64).view(np.int64), _LOW_WORD_CLEAR).view(np.float64)


def _two_sum(a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(s, e)`` with ``s = fl(a + b)`` and ``s + e = a + b`` exactly (Knuth's TwoSum)."""
    s = a + b
    bb = s - a
    return s, (a - (s - bb)) + (b - bb)


def _split(a: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Veltkamp's split ``a = hi + lo``, each of at most 26 bits (``|a| < 2**995``)."""
    c = 134217729.0 * a  # 2**27 + 1
    hi = c - (c - a)
    return hi, a - hi


def _two_prod(a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(p, e)`` with ``p = fl(a·b)`` and ``p + e = a·b`` exactly (Dekker 1971), without an FMA."""
    p = a * b
    ah, al = _split(a)
    bh, bl = _split(b)
    return p, ((ah * bh - p) + ah * bl + al * bh) + al * bl


#: Elements evaluated at a time: the ~50 temporaries of a block stay in cache (and out of the page
#: allocator), ~3× faster than whole arrays of a million.
_BLOCK = 4096

#: Arrays of at least this many elements go to the numba twins (:mod:`phongref.native.elementary_kernels`,
#: the same bits ~10× faster) once numba is loaded in the process; importing numba only for them
#: would cost a small render more than it saves.
TWIN_MIN = 2048


def _twin(name: str | None, size: int):
    """The numba twin ``name`` if it should take an array of ``size`` elements, else None."""
    if name is None or size < TWIN_MIN or "numba" not in sys.modules:
        return None
    from phongref.native import elementary_kernels

    return getattr(elementary_kernels, name)


def _elementwise(core, *args: ArrayLike, outputs: int = 1, twin: str | None = None):
    """``core`` (flat float64 arrays in, ``outputs`` flat arrays out) over ``args`` broadcast together.

    Evaluated block by block with floating-point warnings off (the special
    cases are selected with ``np.where`` after every branch is computed), or
    by the numba twin ``twin`` (:func:`_twin`); every NaN out is the
    canonical quiet NaN. A scalar in gives ``numpy.float64`` scalars out,
    arrays give arrays of the broadcast shape.
    """
    arrays = np.broadcast_arrays(*(np.asarray(a, dtype=np.float64) for a in args))
    shape = arrays[0].shape
    flat = [np.ascontiguousarray(a).reshape(-1) for a in arrays]
    size = flat[0].size
    outs = [np.empty(size) for _ in range(outputs)]
    kernel = _twin(twin, size)
    if kernel is not None:
        kernel(*flat, *outs)
    else:
        with np.errstate(all="ignore"):
            for start in range(0, size, _BLOCK):
                got = core(*(a[start:start + _BLOCK] for a in flat))
                for out, part in zip(outs, got if outputs > 1 else (got,), strict=True):
                    out[start:start + _BLOCK] = part
        for out in outs:
            np.copyto(out, np.nan, where=np.isnan(out))  # one NaN, whichever operand's it came from
    results = tuple(o.reshape(shape)[()] if not shape else o.reshape(shape) for o in outs)
    return results if outputs > 1 else results[0]


# --------------------------------------------------------------------------- sin, cos, tan

# fdlibm e_rem_pio2.c: 53 bits of 2/π, and π/2 as pio2_1 + pio2_2 + pio2_3 (at most 31 bits each, so
# n·pio2_k is exact for |n| < 2**22) + pio2_3t.
_INVPIO2 = _w("3FE45F30 6DC9C883")
_PIO2_1 = _w("3FF921FB 54400000")
_PIO2_2 = _w("3DD0B461 1A600000")
_PIO2_3 = _w("3BA3198A 2E000000")
_PIO2_3T = _w("397B839A 252049C1")

# k_sin.c, k_cos.c
_S1, _S2, _S3 = _w("BFC55555 55555549"), _w("3F811111 1110F8A6"), _w("BF2A01A0 19C161D5")
_S4, _S5, _S6 = _w("3EC71DE3 57B1FE7D"), _w("BE5AE5E6 8A2B9CEB"), _w("3DE5D93A 5ACFD57C")
_C1, _C2, _C3 = _w("3FA55555 5555554C"), _w("BF56C16C 16C15177"), _w("3EFA01A0 19CB1590")
_C4, _C5, _C6 = _w("BE927E4F 809C52AD"), _w("3E21EE9E BDB4B1C4"), _w("BDA8FAE9 BE8838D4")
_COS_SMALL = _w("3FD33333 00000000")  # |x| < 0.3: no split of 1 − x²/2
_COS_LARGE = _w("3FE90001 00000000")  # |x| > 0.78125: qx = 0.28125

# k_tan.c
_T = [_w(h) for h in ("3FD55555 55555563", "3FC11111 1110FE7A", "3FABA1BA 1BB341FE", "3F9664F4 8406D637",
                      "3F8226E3 E96E8493", "3F6D6D22 C9560328", "3F57DBC8 FEE08315", "3F4344D8 F2F26501",
                      "3F3026F7 1A8D1068", "3F147E88 A03792A6", "3F12B80F 32F0A7E9", "BEF375CB DB605373",
                      "3EFB2A70 74BF7AD4")]
_PIO4, _PIO4_LO = _w("3FE921FB 54442D18"), _w("3C81A626 33145C07")
_TAN_BIG = _w("3FE59428 00000000")  # |x| >= 0.6744: tan(π/4 − x)


def _check_trig(x: ArrayLike, name: str) -> None:
    """Refuse a finite ``|x|`` beyond :data:`TRIG_MAX`, which the reduction by π/2 would get wrong."""
    a = np.abs(np.asarray(x, dtype=np.float64))
    beyond = (a > TRIG_MAX) & np.isfinite(a)
    if beyond.any():
        raise ValueError(f"phongref.elementary.{name}: |x| = {float(np.max(a[beyond])):g} rad is beyond "
                         f"{TRIG_MAX:g}, the largest argument its reduction by π/2 takes exactly")


def _reduce(x: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``x = n·π/2 + (y0 + y1)`` with ``|y0 + y1| <= ~π/4``: Cody–Waite with π/2 in four parts.

    fdlibm's medium-size reduction (``e_rem_pio2.c``, its three iterations
    always taken): ``x − n·pio2_1`` is exact, and each further part is
    subtracted with an exact TwoSum, so ``y0 + y1`` carries ~150 bits of π/2
    (more than the worst cancellation below 2**20 needs), for
    ``|x| <= TRIG_MAX`` (:func:`_check_trig`). Returns ``(y0, y1, n mod 4)``;
    a non-finite ``x`` gives NaN.
    """
    finite = np.isfinite(x)
    x = np.where(finite, x, 0.0)
    fn = np.rint(x * _INVPIO2)
    a = x - fn * _PIO2_1  # exact: |fn| < 2**20 and both are multiples of x's or pio2_1's last bit
    r1, e1 = _two_sum(a, -(fn * _PIO2_2))
    r2, e2 = _two_sum(r1, -(fn * _PIO2_3))
    y0, y1 = _two_sum(r2, (e1 + e2) - fn * _PIO2_3T)
    y0 = np.where(finite, y0, np.nan)
    return y0, y1, fn - 4.0 * np.floor(0.25 * fn)  # n mod 4, exactly


def _kernel_sin(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """sin(x + y) for |x| <= ~π/4, y the tail of x (fdlibm ``__kernel_sin`` with ``iy = 1``)."""
    z = x * x
    v = z * x
    r = _S2 + z * (_S3 + z * (_S4 + z * (_S5 + z * _S6)))
    return x - ((z * (0.5 * y - v * r) - y) - v * _S1)


def _kernel_cos(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """cos(x + y) for |x| <= ~π/4 (fdlibm ``__kernel_cos``): 1 − x²/2 split where x² is not small."""
    z = x * x
    r = z * (_C1 + z * (_C2 + z * (_C3 + z * (_C4 + z * (_C5 + z * _C6)))))
    ax = np.abs(x)
    small = 1.0 - (0.5 * z - (z * r - x * y))
    qx = np.where(ax >= _COS_LARGE, 0.28125, 0.25 * _high_word(ax))  # x/4 to 21 bits: 1 − qx is exact
    return np.where(ax < _COS_SMALL, small, (1.0 - qx) - ((0.5 * z - qx) - (z * r - x * y)))


def _kernel_tan(x: np.ndarray, y: np.ndarray, odd: np.ndarray) -> np.ndarray:
    """tan(x + y) (``odd`` False) or −1/tan(x + y) (``odd`` True) for |x| <= ~π/4 (fdlibm ``__kernel_tan``).

    Near ±π/4 it works on π/4 − |x|; −1/tan is formed from a 21-bit
    quotient and its exact correction, as fdlibm does.
    """
    big = np.abs(x) >= _TAN_BIG
    sign = np.where(x < 0, -1.0, 1.0)
    x = np.where(big, (_PIO4 - sign * x) + (_PIO4_LO - sign * y), x)
    y = np.where(big, 0.0, y)
    z = x * x
    w = z * z
    T = _T
    r = T[1] + w * (T[3] + w * (T[5] + w * (T[7] + w * (T[9] + w * T[11]))))
    v = z * (T[2] + w * (T[4] + w * (T[6] + w * (T[8] + w * (T[10] + w * T[12])))))
    s = z * x
    r = y + z * (s * (r + v) + y)
    r = r + T[0] * s
    w = x + r
    iy = np.where(odd, -1.0, 1.0)
    near_pio4 = sign * (iy - 2.0 * (x - (w * w / (w + iy) - r)))
    # −1/(x + r) to full precision: a = −1/w, t its leading 21 bits, corrected by 1 + t·w exactly.
    zh = _high_word(w)
    v = r - (zh - x)  # zh + v = x + r
    a = -1.0 / w
    t = _high_word(a)
    s = 1.0 + t * zh
    cot = t + a * (s + t * v)
    return np.where(big, near_pio4, np.where(odd, cot, w))


def sincos(x: ArrayLike):
    """``(sin x, cos x)`` of float64 ``x`` in radians, ``|x| <= TRIG_MAX``, sharing one reduction.

    fdlibm's ``s_sin.c``/``s_cos.c``: reduce by π/2 (:func:`_reduce`), then
    the quadrant picks ±sin or ±cos of the remainder (minimax polynomials of
    degree 13 and 14, ``k_sin.c``, ``k_cos.c``). ``sin(±0) = ±0``,
    ``cos(0) = 1``; NaN and ±inf give NaN.

    Examples
    --------
    >>> [float(v) for v in sincos(0.5)]
    [0.479425538604203, 0.8775825618903728]
    """
    _check_trig(x, "sincos")

    def core(x):
        y0, y1, n = _reduce(x)
        s, c = _kernel_sin(y0, y1), _kernel_cos(y0, y1)
        odd = (n == 1) | (n == 3)  # quadrants 1, 3: sin and cos swap; the signs are exact products
        sin_x = np.where(odd, c, s) * np.where(n >= 2, -1.0, 1.0)
        cos_x = np.where(odd, s, c) * np.where((n == 1) | (n == 2), -1.0, 1.0)
        sin_x = np.where(x == 0, x, sin_x)  # sin(−0) = −0
        return sin_x, cos_x

    return _elementwise(core, x, outputs=2, twin="sincos_array")


def sin(x: ArrayLike):
    """sin of float64 ``x`` in radians, ``|x| <= TRIG_MAX`` (fdlibm ``s_sin.c``; see :func:`sincos`).

    >>> float(sin(1.0))
    0.8414709848078965
    """
    _check_trig(x, "sin")
    return sincos(x)[0]


def cos(x: ArrayLike):
    """cos of float64 ``x`` in radians, ``|x| <= TRIG_MAX`` (fdlibm ``s_cos.c``; see :func:`sincos`).

    >>> float(cos(1.0))
    0.5403023058681398
    """
    _check_trig(x, "cos")
    return sincos(x)[1]


def tan(x: ArrayLike):
    """tan of float64 ``x`` in radians, ``|x| <= TRIG_MAX`` (fdlibm ``s_tan.c``).

    Reduced by π/2; an even quadrant gives tan of the remainder, an odd one
    −1/tan (``k_tan.c``: a minimax polynomial of degree 27 on [0, 0.6744],
    ``tan(π/4 − x)`` beyond). ``tan(±0) = ±0``; NaN and ±inf give NaN.

    >>> float(tan(1.0))
    1.5574077246549023
    """
    _check_trig(x, "tan")

    def core(x):
        y0, y1, n = _reduce(x)
        out = _kernel_tan(y0, y1, (n == 1) | (n == 3))
        out = np.where(x == 0, x, out)
        return out

    return _elementwise(core, x, twin="tan_array")


# --------------------------------------------------------------------------- atan, atan2

# s_atan.c: atan(0.5), atan(1), atan(1.5), atan(∞) as hi + lo, and the odd polynomial's coefficients.
_ATAN_HI = np.array([0.0] + [_w(h) for h in ("3FDDAC67 0561BB4F", "3FE921FB 54442D18", "3FEF730B D281F69B",
                                             "3FF921FB 54442D18")])
_ATAN_LO = np.array([0.0] + [_w(h) for h in ("3C7A2B7F 222F65E2", "3C81A626 33145C07", "3C700788 7AF0CBBD",
                                             "3C91A626 33145C07")])
_AT = [_w(h) for h in ("3FD55555 5555550D", "BFC99999 9998EBC4", "3FC24924 920083FF", "BFBC71C6 FE231671",
                       "3FB745CD C54C206E", "BFB3B0F2 AF749A6D", "3FB10D66 A0D03D51", "BFADDE2D 52DEFD9A",
                       "3FA97B4B 24760DEB", "BFA2B444 2C6A6C2F", "3F90AD3A E322DA11")]
_PI, _PI_LO = _w("400921FB 54442D18"), _w("3CA1A626 33145C07")


def _atan_parts(ax: np.ndarray, delta: np.ndarray | float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """``(hi, u)`` with ``atan(ax + δ) ≈ hi − u`` for ``ax >= 0`` (fdlibm ``s_atan.c``, unevaluated).

    ``ax`` is reduced to ``t`` in [−7/16, 7/16] around 0, 0.5, 1, 1.5 or ∞
    (``hi`` = atan of that point, or 0), and
    ``u = ((t·(s1 + s2) − lo) − δ) − t`` holds the rest; ``δ`` is a first-order
    correction to the argument (atan2's quotient error over ``1 + q²``), added
    where fdlibm adds atan's low part. ``hi − u`` is fdlibm's ``atan(ax)``.
    """
    c0, c1, c2, c3 = ax < 0.4375, ax < 0.6875, ax < 1.1875, ax < 2.4375
    t = np.where(c0, ax, np.where(c1, (2.0 * ax - 1.0) / (2.0 + ax), np.where(
        c2, (ax - 1.0) / (ax + 1.0), np.where(c3, (ax - 1.5) / (1.0 + 1.5 * ax), -1.0 / ax))))
    hi = np.where(c0, 0.0, np.where(c1, _ATAN_HI[1], np.where(c2, _ATAN_HI[2], np.where(
        c3, _ATAN_HI[3], _ATAN_HI[4]))))
    lo = np.where(c0, 0.0, np.where(c1, _ATAN_LO[1], np.where(c2, _ATAN_LO[2], np.where(
        c3, _ATAN_LO[3], _ATAN_LO[4]))))
    z = t * t
    w = z * z
    A = _AT
    s1 = z * (A[0] + w * (A[2] + w * (A[4] + w * (A[6] + w * (A[8] + w * A[10])))))
    s2 = w * (A[1] + w * (A[3] + w * (A[5] + w * (A[7] + w * A[9]))))
    return hi, ((t * (s1 + s2) - lo) - delta) - t


def atan(x: ArrayLike):
    """The arctangent of float64 ``x``, in [−π/2, π/2] (fdlibm ``s_atan.c``).

    ``|x|`` is reduced to ``|t| <= 7/16`` by ``atan x = atan c + atan((x − c)/(1 + c·x))``
    with c = 0, 0.5, 1, 1.5 or ∞, and ``atan t = t − t·(s1 + s2)`` is a
    degree-22 odd minimax polynomial. ``atan(±0) = ±0``, ``atan(±inf) = ±π/2``.

    >>> float(atan(1.0))
    0.7853981633974483
    """
    def core(x):
        hi, u = _atan_parts(np.abs(x))
        out = np.copysign(np.where(np.abs(x) >= 2.0**66, _ATAN_HI[4] + _ATAN_LO[4], hi - u), x)
        return out

    return _elementwise(core, x, twin="atan_array")


def atan2(y: ArrayLike, x: ArrayLike):
    """The angle of the point (x, y) from the +x axis, in [−π, π] (fdlibm ``e_atan2.c``).

    ``atan(|y/x|)`` with the quotient in double-double (``q + q_lo``, the
    rounding of ``y/x`` recovered exactly with Dekker's product and passed to
    atan as ``δ = q_lo/(1 + q²)``), then ``π − atan`` for ``x < 0`` summed
    from atan's unevaluated parts, so neither rounding adds a half ulp.
    Special cases as C99 (``atan2(±0, +0) = ±0``, ``atan2(±0, −0) = ±π``,
    ``atan2(±y, ±inf)``, …).

    >>> float(atan2(1.0, -1.0))
    2.356194490192345
    """
    def core(y, x):
        ax, ay = np.abs(x), np.abs(y)
        q = ay / ax
        ex, ey = np.frexp(ax)[1], np.frexp(ay)[1]
        gap = ey - ex  # |y/x| within about 2**±60: correct the quotient's rounding
        mid = (np.abs(gap) <= 60) & (ax > 0) & (ay > 0) & np.isfinite(q) & np.isfinite(ax)
        e = np.where(mid, np.maximum(ex, ey), 0)
        xs, ys = np.ldexp(ax, -e), np.ldexp(ay, -e)  # the larger in [0.5, 1), the smaller normal
        qs = np.where(mid, q, 0.0)
        p, pe = _two_prod(qs, xs)
        q_lo = ((ys - p) - pe) / xs  # ys/xs = q + q_lo to ~2**-106
        delta = np.where(mid, q_lo / (1.0 + qs * qs), 0.0)
        hi, u = _atan_parts(np.where(np.isnan(q), 0.0, q), delta)
        right = hi - u  # atan(|y/x|)
        s, e_s = _two_sum(_PI, -hi)
        left = s + (u + (e_s + _PI_LO))  # π − atan(|y/x|)
        out = np.copysign(np.where(np.signbit(x), left, right), y)
        # C99's cases: ±0 and ±inf in either argument (where the quotient is 0/0, ∞/∞ or exact).
        zero_y = ay == 0
        out = np.where(zero_y, np.where(np.signbit(x), np.copysign(_PI, y), y), out)
        out = np.where(~zero_y & (ax == 0), np.copysign(_ATAN_HI[4], y), out)
        both_inf = np.isinf(ax) & np.isinf(ay)
        out = np.where(both_inf, np.copysign(np.where(np.signbit(x), 3.0 * _PIO4, _PIO4), y), out)
        out = np.where(np.isnan(x) | np.isnan(y), x + y, out)
        return out

    return _elementwise(core, y, x, twin="atan2_array")


# --------------------------------------------------------------------------- asin, acos

# e_asin.c, e_acos.c: R(x²) = p/q, a rational approximation of (asin(x) − x)/x³.
_PIO2_HI, _PIO2_LO = _w("3FF921FB 54442D18"), _w("3C91A626 33145C07")
_PS = [_w(h) for h in ("3FC55555 55555555", "BFD4D612 03EB6F7D", "3FC9C155 0E884455", "BFA48228 B5688F3B",
                       "3F49EFE0 7501B288", "3F023DE1 0DFDF709")]
_QS = [_w(h) for h in ("C0033A27 1C8A2D4B", "40002AE5 9C598AC8", "BFE6066C 1B8D0159", "3FB3B8C5 B12E9282")]
_ASIN_NEAR_ONE = _w("3FEF3333 00000000")  # |x| > 0.975


def _asin_pq(t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    P, Q = _PS, _QS
    p = t * (P[0] + t * (P[1] + t * (P[2] + t * (P[3] + t * (P[4] + t * P[5])))))
    q = 1.0 + t * (Q[0] + t * (Q[1] + t * (Q[2] + t * Q[3])))
    return p, q


def asin(x: ArrayLike):
    """The arcsine of float64 ``x`` in [−1, 1], in [−π/2, π/2] (fdlibm ``e_asin.c``).

    ``|x| < 0.5``: ``x + x·R(x²)``; beyond, ``asin x = π/2 − 2·asin(√((1 − x)/2))``
    with the square root split into a 21-bit head and its exact correction.
    ``asin(±0) = ±0``; ``|x| > 1`` and NaN give NaN.

    >>> float(asin(0.5))
    0.5235987755982989
    """
    def core(x):
        ax = np.abs(x)
        t = x * x
        p, q = _asin_pq(t)
        small = x + x * (p / q)
        w = 1.0 - ax
        t = w * 0.5
        p, q = _asin_pq(t)
        s = np.sqrt(t)
        w = p / q
        near_one = _PIO2_HI - (2.0 * (s + s * w) - _PIO2_LO)
        w = _high_word(s)
        c = (t - w * w) / (s + w)
        r = p / q
        p = 2.0 * s * r - (_PIO2_LO - 2.0 * c)
        q = _PIO4 - 2.0 * w
        middle = _PIO4 - (p - q)
        big = np.where(ax >= _ASIN_NEAR_ONE, near_one, middle)
        out = np.where(ax < 0.5, small, np.copysign(big, x))
        out = np.where(ax == 1.0, x * _PIO2_HI + x * _PIO2_LO, out)
        out = np.where((ax > 1.0) | np.isnan(x), np.nan, np.where(x == 0, x, out))
        return out

    return _elementwise(core, x, twin="asin_array")


def acos(x: ArrayLike):
    """The arccosine of float64 ``x`` in [−1, 1], in [0, π] (fdlibm ``e_acos.c``).

    ``|x| < 0.5``: ``π/2 − (x + x·R(x²))``; ``x <= −0.5``: ``π − 2·asin(√((1 + x)/2))``;
    ``x >= 0.5``: ``2·asin(√((1 − x)/2))`` with the square root split.
    ``acos(1) = 0``, ``acos(−1) = π`` (rounded); ``|x| > 1`` and NaN give NaN.

    >>> float(acos(0.5))
    1.0471975511965979
    """
    def core(x):
        z = x * x
        p, q = _asin_pq(z)
        middle = _PIO2_HI - (x - (_PIO2_LO - x * (p / q)))
        z = (1.0 + x) * 0.5
        p, q = _asin_pq(z)
        s = np.sqrt(z)
        negative = _PI - 2.0 * (s + ((p / q) * s - _PIO2_LO))
        z = (1.0 - x) * 0.5
        s = np.sqrt(z)
        df = _high_word(s)
        c = (z - df * df) / (s + df)
        p, q = _asin_pq(z)
        positive = 2.0 * (df + ((p / q) * s + c))
        out = np.where(np.abs(x) < 0.5, middle, np.where(x < 0, negative, positive))
        out = np.where(x == 1.0, 0.0, np.where(x == -1.0, _PI + 2.0 * _PIO2_LO, out))
        out = np.where((np.abs(x) > 1.0) | np.isnan(x), np.nan, out)
        return out

    return _elementwise(core, x, twin="acos_array")


# --------------------------------------------------------------------------- exp, log

# e_exp.c
_LN2_HI, _LN2_LO = _w("3FE62E42 FEE00000"), _w("3DEA39EF 35793C76")
_INVLN2 = _w("3FF71547 652B82FE")
_P1, _P2, _P3 = _w("3FC55555 5555553E"), _w("BF66C16C 16BEBD93"), _w("3F11566A AF25DE2C")
_P4, _P5 = _w("BEBBBD41 C5D26BF1"), _w("3E663769 72BEA4D0")
_EXP_OVER, _EXP_UNDER = _w("40862E42 FEFA39EF"), _w("C0874910 D52D3051")
_EXP_HALF_LN2 = _w("3FD62E43 00000000")  # |x| > 0.5·ln 2: reduce


def _exp_rational(r: np.ndarray) -> np.ndarray:
    """``c = r − r²·P(r²)``, Remez's rational form of exp on [−ln2/2, ln2/2]: ``exp(r) = 1 + 2r/(2 − c)``."""
    t = r * r
    return r - t * (_P1 + t * (_P2 + t * (_P3 + t * (_P4 + t * _P5))))


def exp(x: ArrayLike):
    """e to the float64 ``x`` (fdlibm ``e_exp.c``).

    ``x = k·ln2 + r`` (Cody–Waite, ln 2 as a 32-bit head and a tail, so ``k·ln2_hi`` is exact),
    ``exp(r) = 1 + r + r·c/(2 − c)`` with a degree-5 Remez polynomial in
    ``c``, then ``ldexp`` by k (one rounding where the result is
    subnormal). ``exp(0) = 1``, ``exp(−inf) = 0``; overflow gives inf.

    >>> float(exp(1.0))  # e correctly rounded is ...045: fdlibm's exp is within 1 ulp, not always rounded
    2.7182818284590455
    """
    def core(x):
        finite = np.isfinite(x)
        xf = np.where(finite, x, 0.0)
        k = np.where(np.abs(xf) >= _EXP_HALF_LN2, np.trunc(_INVLN2 * xf + np.copysign(0.5, xf)), 0.0)
        hi = xf - k * _LN2_HI  # exact
        lo = k * _LN2_LO
        r = hi - lo
        c = _exp_rational(r)
        y = 1.0 - ((lo - (r * c) / (2.0 - c)) - hi)
        out = np.ldexp(y, np.clip(k, -2000, 2000).astype(np.int32))
        out = np.where(x > _EXP_OVER, np.inf, np.where(x < _EXP_UNDER, 0.0, out))
        out = np.where(np.isnan(x), x, out)
        return out

    return _elementwise(core, x, twin="exp_array")


# e_log.c
_LG = [_w(h) for h in ("3FE55555 55555593", "3FD99999 9997FA04", "3FD24924 94229359", "3FCC71C5 1D8E78AF",
                       "3FC74664 96CB03DE", "3FC39A09 D078C69F", "3FC2F112 DF3E5244")]


def log(x: ArrayLike):
    """The natural logarithm of float64 ``x`` (fdlibm ``e_log.c``).

    ``x = 2**k·(1 + f)`` with ``√2/2 < 1 + f < √2`` (``frexp``, subnormals
    included), ``log(1 + f) = f − (f²/2 − s·(f²/2 + R(s²)))`` with
    ``s = f/(2 + f)`` and R a degree-14 Remez polynomial, plus ``k·ln 2`` in
    two parts. ``log(1) = +0``, ``log(±0) = −inf``, ``log(x < 0) = NaN``,
    ``log(inf) = inf``.

    >>> float(log(10.0))
    2.302585092994046
    """
    def core(x):
        ok = np.isfinite(x) & (x > 0)
        m, e = np.frexp(np.where(ok, x, 1.0))
        m = 2.0 * m  # [1, 2): fdlibm's mantissa, its 20 high bits hx
        hx = np.floor((m - 1.0) * 2.0**20)
        up = hx >= 0x6A09C  # 1 + f would be >= √2: halve it
        k = (e - 1) + up
        f = np.where(up, 0.5 * m, m) - 1.0
        dk = k.astype(np.float64)
        # |f| < 2**-20: log(1 + f) = f − f²·(1/2 − f/3).
        R = f * f * (0.5 - 0.33333333333333333 * f)
        tiny = dk * _LN2_HI - ((R - dk * _LN2_LO) - f)
        s = f / (2.0 + f)
        z = s * s
        w = z * z
        L = _LG
        t1 = w * (L[1] + w * (L[3] + w * L[5]))
        t2 = z * (L[0] + w * (L[2] + w * (L[4] + w * L[6])))
        R = t2 + t1
        hfsq = 0.5 * f * f
        split = dk * _LN2_HI - ((hfsq - (s * (hfsq + R) + dk * _LN2_LO)) - f)
        plain = dk * _LN2_HI - ((s * (f - R) - dk * _LN2_LO) - f)
        out = np.where((hx >= 0x6147A) & (hx <= 0x6B851), split, plain)
        out = np.where((hx == 0) | (hx >= 0xFFFFE), tiny, out)
        out = np.where(ok, out, np.where(x == 0, -np.inf, np.where(x == np.inf, np.inf, np.nan)))
        return out

    return _elementwise(core, x, twin="log_array")


# --------------------------------------------------------------------------- pow

# e_pow.c
_BP1 = 1.5
_DP_H1, _DP_L1 = _w("3FE2B803 40000000"), _w("3E4CFDEB 43CFD006")  # log2(1.5) as head + tail
_L = [_w(h) for h in ("3FE33333 33333303", "3FDB6DB6 DB6FABFF", "3FD55555 518F264D", "3FD17460 A91D4101",
                      "3FCD864A 93C9DB65", "3FCA7E28 4A454EEF")]
_LG2, _LG2_H, _LG2_L = _w("3FE62E42 FEFA39EF"), _w("3FE62E43 00000000"), _w("BE205C61 0CA86C39")
_OVT = 8.0085662595372944372e-17  # −(1024 − log2(max + ½ ulp))
_CP, _CP_H, _CP_L = _w("3FEEC709 DC3A03FD"), _w("3FEEC709 E0000000"), _w("BE3E2FE0 145B01F5")  # 2/(3 ln 2)
_IVLN2, _IVLN2_H, _IVLN2_L = _w("3FF71547 652B82FE"), _w("3FF71547 60000000"), _w("3E54AE0B F85DDF44")
_POW_BIG_Y = _w("41E00001 00000000")  # |y| > 2**31
_POW_HUGE_Y = _w("43F00001 00000000")  # |y| > 2**64
_POW_BELOW_ONE = _w("3FEFFFFF 00000000")
_POW_ABOVE_ONE = _w("3FF00001 00000000")


def _log2_parts(ax: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``log2(ax) = t1 + t2`` to ~2**-64, ``t1`` of 21 bits, for finite ``ax > 0`` (fdlibm ``e_pow.c``).

    ``ax = 2**n·m``, ``m`` around 1 or 1.5 (``bp``), ``s = (m − bp)/(m + bp)``
    in head and tail, and ``log(m/bp) = 2s + (2/3)s³ + s⁴·L(s²)`` carried in
    pieces whose products are exact.
    """
    m, e = np.frexp(ax)
    m = 2.0 * m  # [1, 2)
    j = np.floor((m - 1.0) * 2.0**20)  # fdlibm's 20 high mantissa bits
    k1 = (j > 0x3988E) & (j < 0xBB67A)  # m in [√1.5, √3): around 1.5
    up = j >= 0xBB67A  # m >= √3: m/2, around 1
    n = (e - 1 + up).astype(np.float64)
    mn = np.where(up, 0.5 * m, m)
    bp = np.where(k1, _BP1, 1.0)
    # fdlibm's t_h: bp + m with m cut to its 19 high mantissa bits (so t_h has ~21 bits), t_l the rest
    head = 1.0 + np.floor(0.5 * j) * 2.0**-19
    t_h = np.where(up, 0.5 * head, head) + bp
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
    z_h = _CP_H * p_h
    z_l = _CP_L * p_h + p_l * _CP + np.where(k1, _DP_L1, 0.0)
    dp_h = np.where(k1, _DP_H1, 0.0)
    t1 = _high_word(((z_h + z_l) + dp_h) + n)
    t2 = z_l - (((t1 - n) - dp_h) - z_h)
    return t1, t2


def _log2_near_one(ax: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``log2(ax) = t1 + t2`` for ``|ax − 1| <= 2**-20`` by the series to t⁴ (``e_pow.c``, huge ``|y|``)."""
    t = ax - 1.0
    w = (t * t) * (0.5 - t * (0.3333333333333333333333 - t * 0.25))
    u = _IVLN2_H * t
    v = t * _IVLN2_L - w * _IVLN2
    t1 = _high_word(u + v)
    return t1, v - (t1 - u)


def _exp2_scaled(t1: np.ndarray, t2: np.ndarray, y: np.ndarray, sign: np.ndarray | float) -> np.ndarray:
    """``sign·2**(y·(t1 + t2))``, overflowing to ±inf and underflowing to ±0 (fdlibm ``e_pow.c``).

    ``y·(t1 + t2) = p_h + p_l`` with ``p_h = y1·t1`` exact (y1: y's 21 high
    bits); ``n = rint(p_h + p_l)`` and ``2**r`` of the rest by exp's
    rational form on ``r·ln 2`` in head and tail.
    """
    y1 = _high_word(y)
    p_l = (y - y1) * t1 + y * t2
    p_h = y1 * t1
    z = p_l + p_h
    over = (z > 1024.0) | ((z == 1024.0) & (p_l + _OVT > z - p_h))
    under = (z < -1075.0) | ((z == -1075.0) & (p_l <= z - p_h))
    ok = ~(over | under | np.isnan(z))
    nn = np.where(ok, np.rint(z), 0.0)
    p_h = p_h - nn  # exact: p_h has at most 42 bits and |p_h − nn| <= ~1/2
    t = _high_word(p_l + p_h)
    u = t * _LG2_H
    v = (p_l - (t - p_h)) * _LG2 + t * _LG2_L
    z = u + v
    w = v - (z - u)
    t1 = _exp_rational(z)
    r = (z * t1) / (t1 - 2.0) - (w + z * w)
    out = np.ldexp(1.0 - (r - z), nn.astype(np.int32))
    out = np.where(over, np.inf, np.where(under, 0.0, out))
    return sign * out


def _is_integer(ay: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Whether ``|y|`` is an integer, and whether an odd one (exact for every float64)."""
    integer = np.floor(ay) == ay
    half = np.where(ay < 2.0**53, ay, 0.0) * 0.5
    return integer, integer & (np.floor(half) != half)


def pow(x: ArrayLike, y: ArrayLike):
    """``x`` raised to ``y``, float64 (fdlibm ``e_pow.c``).

    ``log2|x|`` is computed to ~64 bits in two pieces (:func:`_log2_parts`),
    multiplied by y exactly split, and 2 raised to the product by exp's
    rational form (:func:`_exp2_scaled`). Exact cases, as fdlibm and C99:
    ``pow(x, ±0) = 1``, ``pow(1, y) = 1`` (NaN too), ``pow(x, 1) = x``,
    ``pow(x, −1) = 1/x``, ``pow(x, 2) = x·x``, ``pow(x >= +0, 0.5) = √x``,
    ``pow(±0 | ±inf | ±1, y)``, ``pow(x, ±inf)``, a negative ``x`` only to
    an integer ``y`` (odd: negative result), else NaN.

    >>> float(pow(2.0, 0.5)), float(pow(-2.0, 3.0)), float(pow(10.0, -2.0))
    (1.4142135623730951, -8.0, 0.01)
    """
    def core(x, y):
        ax, ay = np.abs(x), np.abs(y)
        integer, odd = _is_integer(ay)
        negative = np.signbit(x)
        sign = np.where(negative & odd, -1.0, 1.0)
        # The general case on a finite ax > 0 (1 elsewhere, overwritten below).
        usable = np.isfinite(ax) & (ax > 0) & np.isfinite(y)
        axu = np.where(usable, ax, 1.0)
        yu = np.where(usable, y, 0.0)
        t1, t2 = _log2_parts(axu)
        big_y = ay >= _POW_BIG_Y
        near_one = big_y & (axu >= _POW_BELOW_ONE) & (axu < _POW_ABOVE_ONE)
        if near_one.any():
            n1, n2 = _log2_near_one(axu)
            t1, t2 = np.where(near_one, n1, t1), np.where(near_one, n2, t2)
        out = _exp2_scaled(t1, t2, yu, sign)
        # |y| > 2**31 and x not within 2**-20 of 1: certain overflow or underflow.
        huge_y = ay >= _POW_HUGE_Y
        below = np.where(huge_y, ax < 1.0, ax < _POW_BELOW_ONE)
        above = np.where(huge_y, ax > 1.0, ax >= _POW_ABOVE_ONE)
        flow = np.where(below, np.where(y < 0, np.inf, 0.0), np.where(y > 0, np.inf, 0.0))
        out = np.where(big_y & (below | above), sign * flow, out)
        # x < 0 to a non-integer: NaN.
        out = np.where(negative & ~integer, np.nan, out)
        # x = ±0, ±inf, ±1.
        z = np.where(y < 0, 1.0 / ax, ax)
        z = np.where(negative & (ax == 1.0) & ~integer, np.nan, np.where(negative & odd, -z, z))
        out = np.where((ax == 0) | np.isinf(ax) | (ax == 1.0), z, out)
        # y = ±1, 2, 0.5.
        out = np.where(y == 0.5, np.where(negative, out, np.sqrt(x)), out)
        out = np.where(y == 2.0, x * x, np.where(y == 1.0, x, np.where(y == -1.0, 1.0 / x, out)))
        # y = ±inf.
        inf_y = np.where(ax == 1.0, 1.0,
                         np.where(ax > 1.0, np.where(y > 0, np.inf, 0.0), np.where(y < 0, np.inf, 0.0)))
        out = np.where(np.isinf(y), inf_y, out)
        # NaN (but 1**NaN = 1), and x**0 = 1.
        out = np.where(np.isnan(x) | np.isnan(y), np.where(x == 1.0, 1.0, np.nan), out)
        out = np.where(y == 0, 1.0, out)
        return out

    return _elementwise(core, x, y, twin="pow_array")


def powf(x: ArrayLike, y: ArrayLike):
    """``x**y`` in float32: :func:`pow` of float32 ``x`` and ``y`` (others are rounded to float32 first),
    taken in float64 and rounded once.

    The float64 power is within 1 ulp (of float64) of the exact one, so the
    float32 result is the correctly rounded power except where that lies
    within 2**-29 of its ulp from a float32 rounding boundary (then it may
    be the neighbour). The specular lobe ``c**n`` of
    :func:`phongref.models.phong_specular`; a 1-D ``x`` with one ``y`` or
    one per element goes to the numba twin as :func:`pow` would.

    >>> powf(np.float32(0.5), np.float32(3.0))
    np.float32(0.125)
    """
    x, y = np.asarray(x, np.float32), np.asarray(y, np.float32)
    kernel = _twin("powf_array", x.size) if x.ndim == 1 and y.shape in ((), x.shape) else None
    if kernel is not None:
        out = np.empty(x.size, np.float32)
        kernel(np.ascontiguousarray(x), np.ascontiguousarray(y).reshape(-1), out)
        return out
    with np.errstate(over="ignore"):  # beyond float32's range: inf, as a float32 power overflows
        out = np.asarray(pow(x, y)).astype(np.float32)
    return out[()] if out.ndim == 0 else out


# --------------------------------------------------------------------------- hypot

def hypot(x: ArrayLike, y: ArrayLike):
    """``√(x² + y²)`` without overflow or underflow, float64 (fdlibm ``e_hypot.c``).

    Scaled by a power of two so that the larger is in [0.5, 1); the sum of
    squares is formed from 21-bit heads so that its error stays below
    √2/2 ulp (``x1·x1 + (y·y + x2·(x + x1))`` or, where x <= 2y,
    ``t1·y1 + ((x − y)² + (t1·y2 + t2·y))``). inf if either is ±inf
    (even with NaN), else NaN if either is NaN.

    >>> float(hypot(3.0, 4.0))
    5.0
    """
    def core(x, y):
        ax, ay = np.abs(x), np.abs(y)
        a, b = np.fmax(ax, ay), np.fmin(ax, ay)
        finite = np.isfinite(a) & np.isfinite(b) & (a > 0)
        e = np.where(finite, np.frexp(np.where(finite, a, 1.0))[1], 0)
        a, b = np.ldexp(np.where(finite, a, 1.0), -e), np.ldexp(np.where(finite, b, 0.0), -e)
        w = a - b
        t1 = _high_word(a)
        t2 = a - t1
        apart = np.sqrt(t1 * t1 - (b * (-b) - t2 * (a + t1)))
        a2 = a + a
        y1 = _high_word(b)
        y2 = b - y1
        t1 = _high_word(a2)
        t2 = a2 - t1
        close = np.sqrt(t1 * y1 - (w * (-w) - (t1 * y2 + t2 * b)))
        out = np.ldexp(np.where(w > b, apart, close), e)
        lone = np.fmax(ax, ay) > np.fmin(ax, ay) * 2.0**60  # (b·2**60 may overflow: then it is not lone)
        out = np.where(lone, ax + ay, np.where(np.fmax(ax, ay) == 0, 0.0, out))
        out = np.where(np.isnan(x) | np.isnan(y), np.nan, out)
        out = np.where(np.isinf(x) | np.isinf(y), np.inf, out)
        return out

    return _elementwise(core, x, y, twin="hypot_array")
