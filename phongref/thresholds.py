"""The one table of pass/fail thresholds, each with its reason.

A comparison passes when every check holds. Defaults apply to every setup;
``OVERRIDES`` loosens (or tightens) single metrics for named comparisons and
says why.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from phongref.metrics import Metrics

__all__ = ["Threshold", "Check", "DEFAULTS", "OVERRIDES", "IDIFF_FAIL", "thresholds_for", "evaluate"]

#: idiff's per-pixel ``-fail`` level (linear, largest channel): a pixel over it
#: counts towards ``fail_percent``.
IDIFF_FAIL = 1e-5


@dataclass(frozen=True)
class Threshold:
    """``metric op value``, e.g. ``ssim >= 0.9999``, with the reason for the value."""

    metric: str
    op: str  # "<=" or ">="
    value: float
    reason: str

    def holds(self, measured: float) -> bool:
        if math.isnan(measured):
            return False
        return measured <= self.value if self.op == "<=" else measured >= self.value


@dataclass(frozen=True)
class Check:
    """One metric's measured value next to its threshold."""

    threshold: Threshold
    measured: float
    passed: bool

    @property
    def would_pass_at(self) -> float:
        """The threshold value at which this measurement would have passed."""
        return self.measured

    def describe(self) -> str:
        t = self.threshold
        status = "ok" if self.passed else "FAILS"
        text = f"{t.metric} {format_number(self.measured)} {status} {t.op} {format_number(t.value)}"
        if not self.passed:
            text += f" (would pass at {t.op} {format_number(self.would_pass_at)})"
        return text

    def as_dict(self) -> dict:
        return {"metric": self.threshold.metric, "op": self.threshold.op,
                "threshold": self.threshold.value, "measured": self.measured,
                "passed": self.passed, "would_pass_at": self.would_pass_at,
                "reason": self.threshold.reason}


def format_number(x: float) -> str:
    """A number as a report shows it: 6 significant digits, or scientific when tiny."""
    x = float(x)
    if math.isinf(x):
        return "inf" if x > 0 else "-inf"
    if x == 0 or 1e-3 <= abs(x) < 1e4:
        return f"{x:.6g}"
    return f"{x:.3e}"


_SAME_RAYS = ("both renderers trace the same rays in float32, so only rounding differs "
              "(measured: ~1e-6 of the maximum)")

DEFAULTS: dict[str, Threshold] = {t.metric: t for t in (
    Threshold("max_rel", "<=", 1e-5, f"max |native - reference| over the reference maximum: {_SAME_RAYS}"),
    Threshold("fail_percent", "<=", 0.1,
              f"share of pixels whose linear error exceeds idiff's fail level {IDIFF_FAIL:g} "
              "(~170 float32 ulps of 1); a few may, at float32 shadow or silhouette edges"),
    Threshold("max_abs", "<=", 1e-3,
              "idiff's hardfail: no pixel may be off by 1e-3 (a quarter of an 8-bit step); "
              "one such pixel is a modelling bug, not rounding"),
    Threshold("ssim", ">=", 0.9999, "display images identical to 8-bit precision give SSIM 1"),
    Threshold("psnr", ">=", 80.0, "float32 rounding alone gives PSNR > 100 dB on linear values"),
    Threshold("delta_e_mean", "<=", 0.01, "ΔE2000 of 1 is just noticeable; rounding is far below"),
    Threshold("delta_e_p99", "<=", 0.05, "no visible colour error even in the worst percent of pixels"),
    Threshold("flip_mean", "<=", 1e-3, "FLIP predicts no visible difference when flipping the two"),
)}

#: Per-comparison overrides: name → {metric: (value, reason)}.
_GRAZING = ("a shadow ray that grazes the sphere within float32 precision (seen: 4e-7 of its radius) "
            "falls either way in the two renderers and flips one stratum sample; fail_percent still "
            "bounds how many pixels may do so")
OVERRIDES: dict[str, dict[str, tuple[float, str]]] = {
    "shadows": {"max_rel": (0.5, _GRAZING), "max_abs": (0.5, _GRAZING)},
    # The highlight (R·V)^200 amplifies float32 rounding of R·V 200 times.
    **{f"specular_n{n:g}_ks{ks:g}": {"max_rel": (4e-5, "(R·V)^200 amplifies the float32 rounding "
                                                 "of R·V 200 times (measured 1.4e-5 at ks = 0.5)")}
       for n in (200,) for ks in (0.1, 0.25, 0.5)},
}


def thresholds_for(name: str) -> list[Threshold]:
    """The thresholds of a named comparison: defaults with its overrides."""
    out = []
    for metric, t in DEFAULTS.items():
        if metric in OVERRIDES.get(name, {}):
            value, reason = OVERRIDES[name][metric]
            t = Threshold(metric, t.op, value, f"{reason} (override; default {format_number(t.value)})")
        out.append(t)
    return out


def evaluate(metrics: Metrics, thresholds: list[Threshold]) -> list[Check]:
    """Each threshold checked against the measured metrics."""
    return [Check(t, float(getattr(metrics, t.metric)), t.holds(float(getattr(metrics, t.metric))))
            for t in thresholds]
