"""Native renders against Mitsuba: one comparison per setup, with its verdict."""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from phongref import setups
from phongref.metrics import Maps, Metrics, compute_metrics
from phongref.scene import Scene
from phongref.thresholds import IDIFF_FAIL, Check, evaluate, thresholds_for

__all__ = ["AGAINST", "Comparison", "compare_images", "compare_setup"]

#: What a native render can be compared with: the stored Mitsuba reference
#: image (reference/images) or a fresh Mitsuba render.
AGAINST = ("reference", "mitsuba")


@dataclass
class Comparison:
    """One native render next to its Mitsuba counterpart, measured and judged."""

    name: str
    against: str
    native: np.ndarray
    other: np.ndarray
    metrics: Metrics
    maps: Maps
    checks: list[Check]
    seconds: dict[str, float] = field(default_factory=dict)

    @property
    def passed(self) -> bool:
        return all(c.passed for c in self.checks)

    @property
    def failures(self) -> list[Check]:
        return [c for c in self.checks if not c.passed]

    def as_dict(self) -> dict:
        return {"name": self.name, "against": self.against, "passed": self.passed,
                "metrics": self.metrics.as_dict(), "checks": [c.as_dict() for c in self.checks],
                "seconds": self.seconds}


def compare_images(name: str, native: np.ndarray, other: np.ndarray, against: str,
                   seconds: dict[str, float] | None = None) -> Comparison:
    """Measure ``native`` against ``other`` (the reference) and judge it by the threshold table."""
    thresholds = thresholds_for(name)
    hardfail = next(t.value for t in thresholds if t.metric == "max_abs")
    metrics, maps = compute_metrics(other, native, fail=IDIFF_FAIL, hardfail=hardfail)
    return Comparison(name, against, native, other, metrics, maps, evaluate(metrics, thresholds),
                      seconds or {})


def compare_setup(name: str, against: str = "reference", scene: Scene | None = None,
                  variant: str | None = None) -> Comparison:
    """Render a setup natively and compare it with its Mitsuba counterpart.

    With ``against="reference"`` the setup is rendered at its own resolution
    and compared with ``reference/images/NAME.exr``; with ``"mitsuba"``
    Mitsuba renders the same scene now.
    """
    from phongref.native import render

    scene = scene or setups.load(name)
    t0 = time.perf_counter()
    native = render(scene)
    t1 = time.perf_counter()
    if against == "reference":
        from phongref.references import load_reference_image

        other = load_reference_image(name)
    else:
        from phongref.mitsuba.render import render_mitsuba

        other = render_mitsuba(scene, variant=variant)
    t2 = time.perf_counter()
    return compare_images(name, native, other, against, {"native": t1 - t0, against: t2 - t1})
