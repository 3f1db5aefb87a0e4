"""phongref.elementary against mpmath at 200 bits, its exact cases, and its numba twins bit for bit.

Every result must be within 1 ulp of the correctly rounded float64 value:
one of the three doubles around it (the correctly rounded one and its two
neighbours), and less than 1 ulp from the exact value. Largest errors
measured, in ulps of the exact value, over this file's arguments and over
larger random sets (2–5·10⁴ a function): sin 0.83, cos 0.81, tan 0.72,
atan 0.74, atan2 0.78, asin 0.76, acos 0.83, exp 0.80, log 0.86, pow 0.83,
hypot 0.87.
"""

from __future__ import annotations

import doctest
import math
from pathlib import Path

import mpmath
import numpy as np
import pytest

from phongref import elementary as el

RNG = np.random.default_rng(20240618)
PREC = 200

#: Arguments every one-argument function sees: signed zeros, subnormals, the extremes, NaN and the infinities.
SPECIAL = [0.0, -0.0, 5e-324, -5e-324, 2.2250738585072009e-308, 2.2250738585072014e-308, 1e-300, -1e-300,
           1e-20, 1.0, -1.0, 0.5, -0.5, 2.0, 1e300, -1e300, 1.7976931348623157e308, -1.7976931348623157e308]


def _exact(fn, *args):
    with mpmath.workprec(PREC):
        return fn(*(mpmath.mpf(float(a)) for a in args))


def _ulps(got: float, exact) -> float:
    """``|got − exact|`` in ulps of the exact value (the spacing of doubles in its binade)."""
    cr = float(exact)
    if math.isnan(cr) or math.isinf(cr):
        return 0.0 if got == cr or (math.isnan(got) and math.isnan(cr)) else math.inf
    unit = math.ulp(cr) if cr != 0 else 5e-324
    if cr != 0 and math.frexp(abs(cr))[0] == 0.5 and abs(mpmath.mpf(cr)) > abs(exact):
        unit = max(unit / 2, 5e-324)  # just below a power of two: the smaller spacing
    with mpmath.workprec(PREC):
        return float(abs(mpmath.mpf(got) - exact) / unit)


def _check(name: str, got: np.ndarray, exact: list) -> float:
    """Every result one of the doubles next to the correctly rounded one, and < 1 ulp from exact; the worst."""
    worst, bad = 0.0, []
    for g, e in zip(np.asarray(got, np.float64).reshape(-1).tolist(), exact, strict=True):
        if isinstance(e, mpmath.mpc):  # no real result: NaN
            ok, err = math.isnan(g), 0.0
        else:
            cr = float(e)
            ok = g in (cr, math.nextafter(cr, -math.inf), math.nextafter(cr, math.inf)) or (
                math.isnan(g) and math.isnan(cr))
            err = _ulps(g, e)
        worst = max(worst, err)
        if not ok or err >= 1.0:
            bad.append((g, e, err))
    assert not bad, f"{name}: {len(bad)} results beyond 1 ulp, e.g. {bad[:3]}"
    return worst


def _near_multiples_of_pio2(count: int) -> np.ndarray:
    """The doubles nearest k·π/2 (and their neighbours) for k up to 2**20·2/π: the reduction's hardest inputs."""
    k = np.unique(np.concatenate([np.arange(1, 40), RNG.integers(1, int(el.TRIG_MAX / (np.pi / 2)), count)]))
    with mpmath.workprec(PREC):
        near = np.array([float(mpmath.pi / 2 * int(i)) for i in k])
    return np.concatenate([near, np.nextafter(near, 0), np.nextafter(near, np.inf), -near])


def _trig_args() -> np.ndarray:
    return np.concatenate([SPECIAL[:14], RNG.uniform(-10, 10, 1500), RNG.uniform(-el.TRIG_MAX, el.TRIG_MAX, 500),
                           np.sign(RNG.uniform(-1, 1, 500)) * 10.0 ** RNG.uniform(-320, 0, 500),
                           _near_multiples_of_pio2(300), [el.TRIG_MAX, -el.TRIG_MAX, np.pi / 4, 0.6744, 0.3,
                                                          0.78125]])


@pytest.mark.parametrize("name, fn, exact", [
    ("sin", el.sin, mpmath.sin), ("cos", el.cos, mpmath.cos), ("tan", el.tan, mpmath.tan)])
def test_trigonometric_functions_within_one_ulp(name, fn, exact):
    x = _trig_args()
    _check(name, fn(x), [_exact(exact, v) for v in x])
    s, c = el.sincos(x)
    assert np.array_equal(s, el.sin(x)) and np.array_equal(c, el.cos(x))


def test_inverse_trigonometric_functions_within_one_ulp():
    wide = np.concatenate([SPECIAL, RNG.uniform(-5, 5, 1500), np.sign(RNG.uniform(-1, 1, 1500))
                           * 10.0 ** RNG.uniform(-320, 308, 1500), [0.4375, 0.6875, 1.1875, 2.4375, 2.0**66]])
    _check("atan", el.atan(wide), [_exact(mpmath.atan, v) for v in wide])
    unit = np.concatenate([[0.0, -0.0, 1.0, -1.0, 0.5, -0.5, 0.975, -0.975, 5e-324, 1e-300],
                           RNG.uniform(-1, 1, 1500), 1 - 10.0 ** RNG.uniform(-16, 0, 600),
                           -1 + 10.0 ** RNG.uniform(-16, 0, 600)])
    _check("asin", el.asin(unit), [_exact(mpmath.asin, v) for v in unit])
    _check("acos", el.acos(unit), [_exact(mpmath.acos, v) for v in unit])
    outside = np.array([1.0000000000000002, -1.0000000000000002, 2.0, np.inf, -np.inf, np.nan])
    assert np.isnan(el.asin(outside)).all() and np.isnan(el.acos(outside)).all()


def test_atan2_within_one_ulp():
    y = np.concatenate([RNG.uniform(-3, 3, 1500), np.sign(RNG.uniform(-1, 1, 800)) * 10.0 ** RNG.uniform(-300, 300, 800)])
    x = np.concatenate([RNG.uniform(-3, 3, 1500), np.sign(RNG.uniform(-1, 1, 800)) * 10.0 ** RNG.uniform(-300, 300, 800)])
    # |y/x| near the 2**±60 switch, and exact quotients
    y = np.concatenate([y, [1.0, 1.0, 1.0, 3.0, -3.0, 1e-310], 2.0 ** RNG.uniform(55, 65, 100)])
    x = np.concatenate([x, [2.0**60, 2.0**61, -(2.0**62), 4.0, -4.0, 1e10], np.full(100, -1.0)])
    _check("atan2", el.atan2(y, x), [_exact(mpmath.atan2, a, b) for a, b in zip(y, x, strict=True)])


def test_exp_and_log_within_one_ulp():
    x = np.concatenate([SPECIAL[:12], RNG.uniform(-746, 710, 1500), RNG.uniform(-2, 2, 800),
                        [709.782712893384, 709.7827128933841, -745.1332191019411, -745.1332191019412,
                         -708.3964185322641, 0.34657359027997264, 1e-17]])
    _check("exp", el.exp(x), [_exact(mpmath.exp, v) for v in x])
    assert el.exp(np.inf) == np.inf and el.exp(-np.inf) == 0.0 and np.isnan(el.exp(np.nan))
    x = np.concatenate([[5e-324, 2.2250738585072009e-308, 1.0, 2.0, 0.5, 1e300, 1.7976931348623157e308,
                         1.0000000000000002, 0.9999999999999999], 10.0 ** RNG.uniform(-323, 308, 1500),
                        RNG.uniform(0.5, 2, 1000), 1 + RNG.uniform(-2e-6, 2e-6, 300)])
    _check("log", el.log(x), [_exact(mpmath.log, v) for v in x])
    assert el.log(0.0) == -np.inf and el.log(-0.0) == -np.inf and el.log(np.inf) == np.inf
    assert np.isnan(el.log(np.array([-1.0, -5e-324, -np.inf, np.nan]))).all()


def test_pow_within_one_ulp():
    cases = [
        (RNG.uniform(0, 1, 1200), RNG.uniform(0, 1000, 1200)),  # the specular lobe's domain
        (10.0 ** RNG.uniform(-300, 300, 800), RNG.uniform(-3, 3, 800)),
        (10.0 ** RNG.uniform(-5, 5, 800), RNG.uniform(-60, 60, 800)),
        (1 + RNG.uniform(-1e-6, 1e-6, 300), 2.0 ** RNG.uniform(31, 45, 300)),  # |y| > 2**31, x within 2**-20 of 1
        (-np.round(RNG.uniform(1, 50, 300)), np.round(RNG.uniform(-30, 30, 300))),  # negative x, integer y
        (RNG.uniform(1.5, 2, 200), 1023.5 / np.log2(RNG.uniform(1.5, 2, 200))),  # near overflow
        (RNG.uniform(0.5, 0.7, 200), -1070 / np.log2(RNG.uniform(0.5, 0.7, 200))),  # subnormal results
        (np.array([2.0, 2.0, 10.0, 0.5, 3.0, 2.0, 2.0]), np.array([-1074.0, 1023.0, 22.0, 1075.0, 0.5, -1075.0,
                                                                  1024.0])),
    ]
    x = np.concatenate([c[0] for c in cases])
    y = np.concatenate([c[1] for c in cases])
    _check("pow", el.pow(x, y), [_exact(mpmath.power, a, b) for a, b in zip(x, y, strict=True)])


def test_hypot_within_one_ulp():
    x = np.sign(RNG.uniform(-1, 1, 1500)) * 10.0 ** RNG.uniform(-300, 287, 1500)
    y = x * 10.0 ** RNG.uniform(-20, 20, 1500)
    x = np.concatenate([x, [3.0, 0.0, 1e308, 5e-324, 1.0]])
    y = np.concatenate([y, [4.0, 0.0, 1e308, 5e-324, 2.0**-70]])
    _check("hypot", el.hypot(x, y), [_exact(lambda a, b: mpmath.sqrt(a * a + b * b), a, b)
                                     for a, b in zip(x, y, strict=True)])
    assert el.hypot(np.inf, np.nan) == np.inf and el.hypot(np.nan, -np.inf) == np.inf
    assert np.isnan(el.hypot(np.nan, 1.0))


def test_powf_is_the_float64_power_rounded_once_within_one_float32_ulp():
    c = np.concatenate([RNG.uniform(0, 1, 2000), [0.0, 1.0, 0.5, 1e-30]]).astype(np.float32)
    n = np.concatenate([10.0 ** RNG.uniform(-1, 6, 2000), [3.0, 7.0, 2.0, 1.5]]).astype(np.float32)
    got = el.powf(c, n)
    assert got.dtype == np.float32
    assert np.array_equal(got, el.pow(c.astype(np.float64), n.astype(np.float64)).astype(np.float32))
    for g, a, b in zip(got.tolist(), c.tolist(), n.tolist(), strict=True):
        e = _exact(mpmath.power, a, b)
        unit = max(float(np.spacing(np.float32(float(e)))), 2.0**-149)
        assert abs(float(g) - e) <= unit, (a, b, g, e)
    assert el.powf(np.float32(0.5), np.float32(2.0)) == np.float32(0.25)


def test_exact_cases_and_signs():
    tiny, big = 5e-324, 1e300
    for x in (0.0, -0.0):
        for fn in (el.sin, el.tan, el.atan, el.asin):
            r = fn(x)
            assert r == 0.0 and math.copysign(1, r) == math.copysign(1, x), fn.__name__
        assert el.cos(x) == 1.0
    assert el.sin(tiny) == tiny and el.tan(-tiny) == -tiny and el.atan(tiny) == tiny and el.asin(-tiny) == -tiny
    assert el.acos(1.0) == 0.0 and el.acos(-1.0) == math.pi and el.asin(1.0) == math.pi / 2
    assert el.atan(np.inf) == math.pi / 2 and el.atan(-np.inf) == -math.pi / 2
    assert el.exp(0.0) == 1.0 and el.exp(-0.0) == 1.0 and el.log(1.0) == 0.0
    assert math.copysign(1, el.log(1.0)) == 1.0
    x = np.concatenate([RNG.uniform(-10, 10, 500), 10.0 ** RNG.uniform(-300, 300, 500), SPECIAL[:14]])
    with np.errstate(all="ignore"):
        assert np.array_equal(el.pow(x, 1.0), x) and np.array_equal(el.pow(x, 2.0), x * x)
        assert np.array_equal(el.pow(x, -1.0), 1.0 / x)
        assert np.array_equal(el.pow(np.abs(x), 0.5), np.sqrt(np.abs(x)))
    y = np.concatenate([RNG.uniform(-1e3, 1e3, 500), [np.inf, -np.inf, np.nan, 0.0, -0.0, big, -big]])
    assert (el.pow(1.0, y) == 1.0).all() and (el.pow(RNG.uniform(-5, 5, 500), 0.0) == 1.0).all()
    assert el.pow(np.nan, 0.0) == 1.0 and np.isnan(el.pow(np.nan, 1.5)) and np.isnan(el.pow(2.0, np.nan))
    # C99 F.9.4.4 pow: zeros, infinities, negative bases.
    table = [((-0.0, 3.0), -0.0), ((-0.0, -3.0), -np.inf), ((0.0, -3.0), np.inf), ((-0.0, 4.0), 0.0),
             ((-0.0, -0.5), np.inf), ((0.0, 0.5), 0.0), ((-1.0, np.inf), 1.0), ((-1.0, -np.inf), 1.0),
             ((0.5, np.inf), 0.0), ((0.5, -np.inf), np.inf), ((2.0, np.inf), np.inf), ((2.0, -np.inf), 0.0),
             ((-np.inf, 3.0), -np.inf), ((-np.inf, 2.0), np.inf), ((-np.inf, -3.0), -0.0), ((np.inf, -1.5), 0.0),
             ((-8.0, 3.0), -512.0), ((-2.0, 2.0**60), np.inf), ((-2.0, 2.0**31 + 1), -np.inf),
             ((-0.5, 2.0**31 + 1), -0.0), ((2.0, -1074.0), 5e-324), ((10.0, 22.0), 1e22)]
    for (a, b), want in table:
        got = el.pow(a, b)
        assert got == want and math.copysign(1, got) == math.copysign(1, want), (a, b, got, want)
    assert np.isnan(el.pow(-8.0, 1 / 3)) and np.isnan(el.pow(-1.0, 0.5)) and el.pow(-np.inf, 0.5) == np.inf
    assert el.hypot(-3.0, 0.0) == 3.0 and el.hypot(0.0, 0.0) == 0.0 and el.hypot(3.0, 4.0) == 5.0


def test_atan2_signs_and_quadrants():
    pi, half, quarter = math.pi, math.pi / 2, math.pi / 4
    table = [((0.0, 0.0), 0.0), ((-0.0, 0.0), -0.0), ((0.0, -0.0), pi), ((-0.0, -0.0), -pi), ((0.0, -1.0), pi),
             ((-0.0, -1.0), -pi), ((0.0, 1.0), 0.0), ((-0.0, 1.0), -0.0), ((1.0, 0.0), half), ((1.0, -0.0), half),
             ((-1.0, 0.0), -half), ((2.0, np.inf), 0.0), ((-2.0, np.inf), -0.0), ((2.0, -np.inf), pi),
             ((-2.0, -np.inf), -pi), ((np.inf, 5.0), half), ((-np.inf, -5.0), -half), ((np.inf, np.inf), quarter),
             ((-np.inf, np.inf), -quarter), ((np.inf, -np.inf), 3 * quarter), ((-np.inf, -np.inf), -3 * quarter),
             ((1.0, 1.0), quarter), ((-1.0, -1.0), -3 * quarter), ((1e300, 1e-300), half), ((1e-300, -1e300), pi)]
    for (y, x), want in table:
        got = el.atan2(y, x)
        assert got == want and math.copysign(1, got) == math.copysign(1, want), (y, x, got, want)
    assert np.isnan(el.atan2(np.nan, 1.0)) and np.isnan(el.atan2(1.0, np.nan))
    y, x = RNG.uniform(-1, 1, 4000), RNG.uniform(-1, 1, 4000)
    a = el.atan2(y, x)
    assert (np.sign(a) == np.sign(y)).all() and ((np.abs(a) > half) == (x < 0)).all() and (np.abs(a) <= pi).all()
    assert np.array_equal(el.atan2(y, 1.0), el.atan(y))  # an exact quotient: atan itself


def test_trigonometric_domain_is_refused_beyond_it():
    assert np.isnan(el.sin(np.array([np.inf, -np.inf, np.nan]))).all() and np.isnan(el.tan(np.inf))
    for fn in (el.sin, el.cos, el.tan, el.sincos):
        with pytest.raises(ValueError, match=r"phongref\.elementary\.\w+: \|x\| = 2\.1e\+06 rad is beyond"):
            fn(np.array([1.0, -2.1e6]))
    assert np.isfinite(el.sin(el.TRIG_MAX))


def test_scalars_arrays_and_broadcasting():
    assert type(el.sin(1.0)) is np.float64 and type(el.pow(2.0, 3)) is np.float64
    assert el.sin(np.ones((2, 3))).shape == (2, 3) and el.atan2(np.ones((4, 1)), np.ones(5)).shape == (4, 5)
    assert el.sin(np.float32(1.0)) == el.sin(float(np.float32(1.0)))  # float32 in: converted exactly
    assert el.sin(np.zeros(0)).shape == (0,)
    assert [np.asarray(v).shape for v in el.sincos(np.ones(7))] == [(7,), (7,)]


# --------------------------------------------------------------------------- the numba twins

def _twin_arguments() -> tuple[np.ndarray, np.ndarray]:
    special = np.array(SPECIAL + [np.inf, -np.inf, np.nan, 0.4375, 0.6875, 1.1875, 2.4375, 0.975, 0.3, 0.78125,
                                  0.6744, 709.79, -745.2, 1024.0, -1075.0, 2.0**31 + 1, 2.0**53, 2.0**64, 2.0**66,
                                  1.0000001, 0.9999999, np.pi / 4, np.pi / 2])
    a, b = np.meshgrid(special, special)
    n = 60_000
    x = np.concatenate([a.ravel(), RNG.uniform(-10, 10, n), RNG.uniform(-1.1, 1.1, n),
                        np.sign(RNG.uniform(-1, 1, n)) * 10.0 ** RNG.uniform(-320, 308, n), RNG.uniform(0, 1, n)])
    y = np.concatenate([b.ravel(), RNG.uniform(-10, 10, n), RNG.uniform(-3, 3, n),
                        np.sign(RNG.uniform(-1, 1, n)) * 10.0 ** RNG.uniform(-320, 308, n), RNG.uniform(0, 1000, n)])
    return x, y


def _same_bits(a, b) -> bool:
    a, b = np.asarray(a), np.asarray(b)
    return a.dtype == b.dtype and np.array_equal(a.view(np.uint8), b.view(np.uint8))


def test_numba_twins_give_the_numpy_forms_bits(monkeypatch):
    """Each function on the numpy form and on its numba twin (phongref.native.elementary_kernels): the same
    bits, NaNs included, on ~300 000 random and edge arguments (negative bases with integer exponents too)."""
    import numba  # noqa: F401 - the twins run only where numba is loaded

    x, y = _twin_arguments()
    x32, y32 = (np.clip(v, -3e38, 3e38).astype(np.float32) for v in (x, y))
    trig = np.where(np.abs(x) <= el.TRIG_MAX, x, np.nan)
    xp = np.concatenate([x, -np.abs(x)])
    yp = np.concatenate([y, np.round(y)])
    cases = [(el.sincos, (trig,)), (el.tan, (trig,)), (el.atan, (x,)), (el.asin, (x,)), (el.acos, (x,)),
             (el.exp, (x,)), (el.log, (x,)), (el.atan2, (y, x)), (el.pow, (xp, yp)), (el.hypot, (x, y)),
             (el.powf, (np.abs(x32), y32)), (el.powf, (np.abs(x32), np.float32(37.5)))]
    # The specular lobe (the twin's vectorised loop): cosines in (0, 1), exponents up to MAX_EXPONENT.
    c = RNG.uniform(0, 1, 100_000).astype(np.float32)
    n = (10.0 ** RNG.uniform(-1, 6, 100_000)).astype(np.float32)
    cases += [(el.powf, (c, n))] + [(el.powf, (c, np.float32(v))) for v in (0.5, 1.0, 2.0, 3.0, 108.0, 1e6)]
    for fn, args in cases:
        monkeypatch.setattr(el, "TWIN_MIN", 2**62)
        numpy_form = fn(*args)
        monkeypatch.setattr(el, "TWIN_MIN", 1)
        twin = fn(*args)
        for a, b in zip(numpy_form if isinstance(numpy_form, tuple) else (numpy_form,),
                        twin if isinstance(twin, tuple) else (twin,), strict=True):
            assert _same_bits(a, b), f"{fn.__name__}: {np.count_nonzero(a.view(np.uint8) != b.view(np.uint8))} bytes differ"
    nan = el.log(np.array([-1.0] * 3000))  # the twin's NaN, as the numpy form's: the canonical quiet NaN
    assert _same_bits(nan, np.full(3000, np.nan))


def test_docstring_examples():
    with np.printoptions(precision=8, suppress=False, floatmode="maxprec", legacy=False, linewidth=75):
        result = doctest.testmod(el, optionflags=doctest.NORMALIZE_WHITESPACE)
    examples = Path(el.__file__).read_text(encoding="utf-8").count(">>> ")
    assert examples >= 10 and result.attempted == examples and result.failed == 0
