"""Metrics on pairs of images whose answer is known in closed form."""

import math

import numpy as np
import pytest

from phongref.metrics import (
    MetricInputError,
    abs_error,
    compute_metrics,
    delta_e_2000,
    flip,
    idiff_counts,
    psnr,
    ssim,
)
from phongref.thresholds import DEFAULTS, OVERRIDES, Threshold, evaluate, thresholds_for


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
    for name, over in OVERRIDES.items():
        for metric, (value, reason) in over.items():
            t = next(t for t in thresholds_for(name) if t.metric == metric)
            assert t.value == value and reason in t.reason and "override" in t.reason


def test_failure_names_the_threshold_that_would_pass(image):
    m, _ = compute_metrics(image, image + 0.01, fail=1e-5, hardfail=1e-3)
    checks = evaluate(m, [Threshold("psnr", ">=", 80.0, "r"), Threshold("max_abs", "<=", 1e-3, "r")])
    assert [c.passed for c in checks] == [False, False]
    assert checks[0].would_pass_at == pytest.approx(40.0)
    assert "would pass at >= 40" in checks[0].describe()
    assert "would pass at <= 0.01" in checks[1].describe()
