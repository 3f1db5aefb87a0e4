"""Image comparison metrics between a reference and a test render.

Which image each metric sees (docs/design.md, "Comparison conventions"):

- absolute errors, PSNR and idiff's fail counts: the **linear** values;
- SSIM, ΔE2000 and LDR-FLIP: the **display** image (clamped to [0, 1], and
  for SSIM and FLIP sRGB-encoded; ΔE converts the clamped linear sRGB to
  CIE Lab itself).

Every function checks its inputs first (:func:`validate_pair`): same shape
``(H, W, 3)``, finite, non-negative. flip-evaluator calls ``sys.exit`` on bad
input, so it only ever receives validated arrays.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import colour
import numpy as np
from skimage.metrics import structural_similarity

from phongref.errors import PhongrefError
from phongref.image import to_display

__all__ = ["MetricInputError", "validate_pair", "abs_error", "psnr", "idiff_counts", "ssim",
           "delta_e_2000", "flip", "Metrics", "compute_metrics"]


class MetricInputError(PhongrefError, ValueError):
    """The two images cannot be compared (shape, NaN, negative values)."""


def validate_pair(reference: np.ndarray, test: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Check two linear RGB images and return them as float64 ``(H, W, 3)`` arrays."""
    out = []
    for label, img in (("reference", reference), ("test", test)):
        img = np.asarray(img)
        if img.ndim != 3 or img.shape[-1] != 3:
            raise MetricInputError(f"{label} image must have shape (H, W, 3), got {img.shape}")
        if not np.issubdtype(img.dtype, np.floating):
            raise MetricInputError(f"{label} image must hold floats, got {img.dtype}")
        if not np.isfinite(img).all():
            bad = np.argwhere(~np.isfinite(img))[0]
            raise MetricInputError(f"{label} image has a non-finite value at row {bad[0]}, col {bad[1]}")
        if (img < 0).any():
            bad = np.argwhere(img < 0)[0]
            raise MetricInputError(f"{label} image has a negative value at row {bad[0]}, col {bad[1]}")
        out.append(img.astype(np.float64))
    if out[0].shape != out[1].shape:
        raise MetricInputError(f"images differ in shape: reference {out[0].shape}, test {out[1].shape}")
    return out[0], out[1]


def abs_error(reference: np.ndarray, test: np.ndarray) -> tuple[float, float, tuple[int, int], np.ndarray]:
    """Mean and max absolute error on linear values, the worst pixel (row, col), and the per-pixel map.

    The per-pixel error is the largest over the three channels.
    """
    ref, tst = validate_pair(reference, test)
    diff = np.abs(ref - tst).max(axis=-1)
    worst = np.unravel_index(int(diff.argmax()), diff.shape)
    return float(np.abs(ref - tst).mean()), float(diff.max()), (int(worst[0]), int(worst[1])), diff


def psnr(reference: np.ndarray, test: np.ndarray, peak: float = 1.0) -> float:
    """Peak signal-to-noise ratio in dB on linear values, ``10·log10(peak²/MSE)``.

    ``peak`` is the display white, 1.0. Identical images give ``inf``.
    """
    ref, tst = validate_pair(reference, test)
    mse = float(np.mean((ref - tst) ** 2))
    return math.inf if mse == 0 else 10 * math.log10(peak * peak / mse)


def idiff_counts(reference: np.ndarray, test: np.ndarray, fail: float, hardfail: float
                 ) -> tuple[int, float, int]:
    """OpenImageIO idiff's counts: pixels over ``fail`` (number, percent) and over ``hardfail``.

    A pixel's error is its largest channel's absolute linear difference.
    """
    diff = abs_error(reference, test)[3]
    over = int((diff > fail).sum())
    return over, 100.0 * over / diff.size, int((diff > hardfail).sum())


def ssim(reference: np.ndarray, test: np.ndarray, encoding: str = "srgb") -> tuple[float, np.ndarray]:
    """Mean SSIM of the display images and its full-size map (mean over channels).

    skimage's ``structural_similarity`` with ``data_range=1`` on the clamped,
    encoded images; the window shrinks for images smaller than 7 pixels.
    """
    ref, tst = validate_pair(reference, test)
    a, b = to_display(ref, encoding), to_display(tst, encoding)
    side = min(a.shape[:2])
    win = min(7, side if side % 2 else side - 1)
    if win < 3:
        raise MetricInputError(f"images of {a.shape[1]}x{a.shape[0]} are too small for SSIM")
    mean, full = structural_similarity(a, b, data_range=1.0, channel_axis=-1, full=True, win_size=win)
    return float(mean), full.mean(axis=-1)


def delta_e_2000(reference: np.ndarray, test: np.ndarray) -> tuple[float, float, np.ndarray]:
    """CIEDE2000 of the display images: mean, 99th percentile, per-pixel map.

    The clamped linear sRGB values go to XYZ and CIE Lab (D65, L on 0–100)
    through colour-science.
    """
    ref, tst = validate_pair(reference, test)
    d65 = colour.CCS_ILLUMINANTS["CIE 1931 2 Degree Standard Observer"]["D65"]
    labs = []
    for img in (ref, tst):
        xyz = colour.RGB_to_XYZ(np.clip(img, 0, 1), "sRGB", apply_cctf_decoding=False)
        labs.append(colour.XYZ_to_Lab(xyz, d65))
    with colour.utilities.domain_range_scale("reference"):
        de = colour.delta_E(labs[0], labs[1], method="CIE 2000")
    return float(de.mean()), float(np.percentile(de, 99)), de


def flip(reference: np.ndarray, test: np.ndarray, encoding: str = "srgb") -> tuple[float, np.ndarray]:
    """Mean LDR-FLIP of the display images and its colour-mapped (magma) error map."""
    import flip_evaluator

    ref, tst = validate_pair(reference, test)
    a = np.ascontiguousarray(to_display(ref, encoding), dtype=np.float32)
    b = np.ascontiguousarray(to_display(tst, encoding), dtype=np.float32)
    if min(a.shape[:2]) < 2:
        raise MetricInputError("images must be at least 2x2 pixels for FLIP")
    error_map, mean, _ = flip_evaluator.evaluate(a, b, "LDR", inputsRGB=encoding == "srgb")
    return float(mean), np.asarray(error_map)


@dataclass(frozen=True)
class Metrics:
    """Every metric of one comparison."""

    ssim: float
    psnr: float
    mean_abs: float
    max_abs: float
    max_rel: float  # max_abs over the reference image's maximum
    worst_pixel: tuple[int, int]
    fail_pixels: int
    fail_percent: float
    hardfail_pixels: int
    delta_e_mean: float
    delta_e_p99: float
    flip_mean: float

    def as_dict(self) -> dict:
        d = asdict(self)
        d["worst_pixel"] = list(self.worst_pixel)
        return d


@dataclass
class Maps:
    """Per-pixel maps of a comparison, the ones the report shows."""

    abs_diff: np.ndarray
    ssim: np.ndarray
    flip: np.ndarray


def compute_metrics(reference: np.ndarray, test: np.ndarray, fail: float, hardfail: float
                    ) -> tuple[Metrics, Maps]:
    """All metrics and maps of ``test`` against ``reference`` (linear RGB images)."""
    ref, tst = validate_pair(reference, test)
    mean_abs, max_abs, worst, diff = abs_error(ref, tst)
    fail_pixels, fail_percent, hard = idiff_counts(ref, tst, fail, hardfail)
    s, s_map = ssim(ref, tst)
    de_mean, de_p99, _ = delta_e_2000(ref, tst)
    f_mean, f_map = flip(ref, tst)
    peak = float(ref.max())
    metrics = Metrics(
        ssim=s, psnr=psnr(ref, tst), mean_abs=mean_abs, max_abs=max_abs,
        max_rel=max_abs / peak if peak > 0 else (0.0 if max_abs == 0 else math.inf),
        worst_pixel=worst, fail_pixels=fail_pixels, fail_percent=fail_percent,
        hardfail_pixels=hard, delta_e_mean=de_mean, delta_e_p99=de_p99, flip_mean=f_mean)
    return metrics, Maps(abs_diff=diff, ssim=s_map, flip=f_map)
