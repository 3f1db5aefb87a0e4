"""Metrics on pairs of images whose answer is known in closed form."""

import math
import re

import numpy as np
import pytest

from phongref.compare.metrics import (
    MetricInputError,
    abs_error,
    compute_metrics,
    delta_e_2000,
    flip,
    idiff_counts,
    psnr,
    ssim,
)
from phongref.compare.thresholds import DEFAULTS, OVERRIDES, Check, Threshold, evaluate, thresholds_for


@pytest.fixture
def image():
    rng = np.random.default_rng(7)
    return rng.uniform(0.1, 0.8, size=(40, 48, 3))


def test_identical_images(image):
    m, maps = compute_metrics(image, image.copy(), fail=1e-5, hardfail=1e-3)
    assert m.ssim == pytest.approx(1.0, abs=1e-12)
    assert m.delta_e_mean == 0 and m.delta_e_p99 == 0
    assert m.flip_mean == 0
    assert m.psnr == math.inf
    assert m.max_abs == 0 and m.fail_pixels == 0
    assert maps.ssim.shape == image.shape[:2] and maps.flip.shape[:2] == image.shape[:2]


@pytest.mark.parametrize("offset", [1e-3, 0.01, 0.05])
def test_constant_offset(image, offset):
    shifted = image + offset
    assert psnr(image, shifted) == pytest.approx(-20 * math.log10(offset), rel=1e-9)
    mean, worst, _, diff = abs_error(image, shifted)
    assert mean == pytest.approx(offset, rel=1e-9) and worst == pytest.approx(offset, rel=1e-9)
    over, percent, hard = idiff_counts(image, shifted, fail=offset / 2, hardfail=offset * 2)
    assert (over, percent, hard) == (image.shape[0] * image.shape[1], 100.0, 0)
    assert ssim(image, shifted)[0] < 1
    assert flip(image, shifted)[0] > 0


def test_one_changed_pixel_is_found(image):
    other = image.copy()
    other[17, 29, 1] += 0.25
    mean, worst, where, _ = abs_error(image, other)
    assert where == (17, 29) and worst == pytest.approx(0.25)
    m, _ = compute_metrics(image, other, fail=1e-5, hardfail=0.1)
    assert m.worst_pixel == (17, 29)
    assert m.fail_pixels == 1 and m.hardfail_pixels == 1
    assert m.fail_percent == pytest.approx(100 / (40 * 48))
    assert m.max_rel == pytest.approx(0.25 / image.max())


def _lab_L(Y):
    """CIE L* of a luminance Y in [0, 1] (closed form)."""
    f = Y ** (1 / 3) if Y > (6 / 29) ** 3 else Y / (3 * (6 / 29) ** 2) + 4 / 29
    return 116 * f - 16


@pytest.mark.parametrize("g1, g2", [(0.2, 0.25), (0.5, 0.45), (0.05, 0.9)])
def test_delta_e_of_greys(g1, g2):
    """Neutral greys differ only in L*: ΔE00 = |ΔL*| / S_L (Sharma et al. 2005)."""
    a = np.full((8, 8, 3), g1)
    b = np.full((8, 8, 3), g2)
    L1, L2 = _lab_L(g1), _lab_L(g2)  # linear sRGB grey g has Y = g
    Lm = (L1 + L2) / 2
    S_L = 1 + 0.015 * (Lm - 50) ** 2 / math.sqrt(20 + (Lm - 50) ** 2)
    mean, p99, de = delta_e_2000(a, b)
    assert mean == pytest.approx(abs(L2 - L1) / S_L, rel=1e-4)
    assert p99 == pytest.approx(mean)


@pytest.mark.parametrize("bad, words", [
    (lambda a: a[:-1], "differ in shape"),
    (lambda a: a[..., :2], "(H, W, 3)"),
    (lambda a: np.where(np.arange(a.size).reshape(a.shape) == 5, np.nan, a), "non-finite"),
    (lambda a: a - 1.0, "negative"),
    (lambda a: (a * 255).astype(np.uint8), "floats"),
])
def test_bad_input_is_a_clear_error(image, bad, words):
    for fn in (flip, ssim, psnr, delta_e_2000):
        with pytest.raises(MetricInputError, match=words.replace("(", r"\(").replace(")", r"\)")):
            fn(image, bad(image))


def test_thresholds_table():
    for metric in ("max_rel", "fail_percent", "max_abs", "ssim", "psnr", "delta_e_mean",
                   "delta_e_p99", "flip_mean"):
        assert metric in DEFAULTS and DEFAULTS[metric].reason


def test_overrides_name_real_comparisons():
    """An override for a name no comparison uses (a typo, a renamed setup) would silently do nothing."""
    from phongref import setups
    from phongref.report.gallery import FIGURES, figure_spheres

    names = set(setups.names()) | {s.name for key in FIGURES for s in figure_spheres(key, 8, 1)}
    for name, over in OVERRIDES.items():
        assert name in names, f"override for {name!r}, which is no setup or gallery sphere"
        assert set(over) <= set(DEFAULTS), name


def test_an_override_replaces_only_its_metric():
    """The specular n = 200 spheres get max_rel 4e-5; every other metric keeps its default."""
    expected = {"max_rel": 1e-5, "fail_percent": 0.1, "max_abs": 1e-3, "ssim": 0.9999, "psnr": 80.0,
                "delta_e_mean": 0.01, "delta_e_p99": 0.05, "flip_mean": 1e-3}
    plain = {t.metric: t.value for t in thresholds_for("phong")}
    assert plain == expected
    special = {t.metric: t for t in thresholds_for("specular_n200_ks0.5")}
    assert {m: t.value for m, t in special.items()} == expected | {"max_rel": 4e-5}
    assert "(override; default 1.000e-05)" in special["max_rel"].reason
    assert "override" not in special["ssim"].reason


def printed_bound(check):
    """The number a failing check's message names as the threshold that would pass."""
    return float(re.search(r"would pass at [<>]= (\S+)\)", check.describe()).group(1))


def test_failure_names_the_threshold_that_would_pass(image):
    m, _ = compute_metrics(image, image + 0.01, fail=1e-5, hardfail=1e-3)
    # Closed forms: a constant offset of 0.01 gives PSNR 40 dB and max_abs 0.01,
    # up to float64 rounding on either side.
    assert m.psnr == pytest.approx(40.0, rel=1e-12) and m.max_abs == pytest.approx(0.01, rel=1e-12)
    checks = evaluate(m, [Threshold("psnr", ">=", 80.0, "r"), Threshold("max_abs", "<=", 1e-3, "r")])
    assert [c.passed for c in checks] == [False, False]
    for c, lo, hi in ((checks[0], 39.9999, 40.0), (checks[1], 0.01, 0.0100001)):
        # Within one printed digit of the closed form, and a threshold there really passes.
        assert lo <= c.would_pass_at <= hi, c.describe()
        assert printed_bound(c) == c.would_pass_at
        assert Threshold(c.threshold.metric, c.threshold.op, printed_bound(c), "").holds(c.measured)


@pytest.mark.parametrize("op, measured, printed", [
    ("<=", 0.0123456789, 0.0123457),
    (">=", 0.0123456789, 0.0123456),  # 6-digit rounding would give 0.0123457, which fails
    ("<=", 0.010000000000000009, 0.0100001),  # would give 0.01, which fails
    ("<=", 0.01, 0.01),
    (">=", 39.99999999999999, 39.9999),  # would give 40, which fails
    ("<=", 1.234561e-7, 1.235e-7),  # the scientific form keeps 4 digits
    (">=", 1.234561e-7, 1.234e-7),
])
def test_would_pass_at_is_rounded_outward(op, measured, printed):
    c = Check(Threshold("m", op, 1e9 if op == ">=" else -1e9, "r"), measured, False)
    assert c.would_pass_at == printed
    assert printed_bound(c) == printed
