"""Comparing renders: metrics, the threshold table, verdicts, and checks of outside images.

:mod:`~phongref.compare.metrics` (SSIM, PSNR, idiff counts, ΔE2000, FLIP),
:mod:`~phongref.compare.thresholds` (the one table of thresholds and their
reasons), :mod:`~phongref.compare.verdicts` (native against Mitsuba, pixel by
pixel or label-aware) and :mod:`~phongref.compare.check` (another renderer's
image against a setup).
"""

from phongref.compare.verdicts import (
    AGAINST,
    FLIP_TOLERANCE,
    MAX_LISTED,
    MIN_SIDE,
    Comparison,
    EdgeFlips,
    compare_images,
    compare_samples,
    compare_setup,
    edge_flips,
)

__all__ = ["AGAINST", "FLIP_TOLERANCE", "MAX_LISTED", "MIN_SIDE", "Comparison", "EdgeFlips", "compare_images",
           "compare_samples", "compare_setup", "edge_flips"]
