"""What a sweep measures in each cell, and which of it the heat map can show (``--metric``)."""

from __future__ import annotations

import math
from typing import Any

from phongref.errors import PhongrefError

__all__ = ["METRICS", "DEFAULT_METRIC", "metric_names", "check_metric", "cell_value", "LOG_SCALE"]

#: Every metric, and what it is. The first three exist for every renderer choice, the others
#: for ``both`` (the comparison's, phongref.compare.metrics).
METRICS = {
    "mean_luminance": "mean Rec. 709 luminance Y of the linear image (native's with --renderer both)",
    "max_luminance": "largest Rec. 709 luminance Y of a pixel",
    "seconds": "render time of the cell, in its worker",
    "max_rel": "largest |native − Mitsuba| over Mitsuba's largest value (label-aware)",
    "ssim": "structural similarity of native and Mitsuba (1: identical)",
    "psnr": "peak signal-to-noise ratio, dB",
    "max_abs": "largest |native − Mitsuba|",
    "mean_abs": "mean |native − Mitsuba|",
    "fail_percent": "share of pixels beyond idiff's tolerance, %",
    "delta_e_mean": "mean CIEDE2000 colour difference",
    "delta_e_p99": "99th percentile of CIEDE2000",
    "flip_mean": "mean FLIP error",
    "edge_flips": "samples whose labels (object hit, lights seen) differ",
}
_SINGLE = ("mean_luminance", "max_luminance", "seconds")
#: The heat map's metric unless --metric says otherwise: how bright for one renderer, how far
#: apart the two renderers are for both.
DEFAULT_METRIC = {"native": "mean_luminance", "mitsuba": "mean_luminance", "both": "max_rel"}
#: Errors spread over decades: shown on a logarithmic scale where all are > 0.
LOG_SCALE = frozenset({"max_rel", "max_abs", "mean_abs", "delta_e_mean", "delta_e_p99", "flip_mean"})


def metric_names(renderer: str) -> tuple[str, ...]:
    """The metrics a sweep with ``renderer`` measures."""
    return tuple(METRICS) if renderer == "both" else _SINGLE


def check_metric(metric: str | None, renderer: str) -> str:
    """``--metric`` (default by renderer), refused where that renderer choice does not measure it."""
    if metric is None:
        return DEFAULT_METRIC[renderer]
    names = metric_names(renderer)
    if metric not in names:
        extra = " (a comparison's metrics need --renderer both)" if metric in METRICS else ""
        raise PhongrefError(f"--metric {metric}: not measured with --renderer {renderer}{extra}; "
                            f"choose from {', '.join(names)}")
    return metric


def cell_value(record: dict[str, Any] | None, metric: str) -> float:
    """A cell's value of ``metric``; NaN for a failed cell (JSON's "inf" read back as infinity)."""
    if not record or record.get("status") != "ok":
        return math.nan
    value = record.get("metrics", {}).get(metric)
    try:
        return float(value)
    except (TypeError, ValueError):
        return math.nan
