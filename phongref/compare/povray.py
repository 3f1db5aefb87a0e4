"""Native renders against POV-Ray's: sample by sample, within half-float rounding.

POV-Ray renders the exported scene (:mod:`phongref.povray`) on the native
sample grid and writes half floats, so a sample is *explained* when
``|native − pov| ≤ ½·ulp_half(pov) + 1e-5·max``: POV's half-float rounding
plus the float32 rounding that separates any two renderers here. POV-Ray
gives no labels (object hit, lights seen), so the samples it decides
differently near a silhouette or a shadow boundary cannot be told apart by
their labels: they must lie on a label boundary of the native render and be
few (:data:`~phongref.compare.thresholds.POVRAY_CHECKS`; docs/design.md,
"POV-Ray").
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np

from phongref.compare.metrics import compute_metrics
from phongref.compare.thresholds import IDIFF_FAIL, evaluate, povray_thresholds
from phongref.compare.verdicts import MIN_SIDE, PRIM_LABEL, Comparison
from phongref.errors import PhongrefError
from phongref.native.film import SampleImage, box_filter, label_boundary
from phongref.scene import Scene

__all__ = ["half_rounding", "sample_checks", "compare_povray", "PovrayComparison"]

#: A sample's float32 difference, over the image maximum, that half-float rounding does not
#: account for (the float32 threshold of the Mitsuba comparisons, thresholds.DEFAULTS["max_rel"]).
FLOAT_SLACK = 1e-5


@dataclass
class PovrayComparison(Comparison):
    """A native render next to POV-Ray's, with the samples half-float rounding does not explain.

    ``unexplained`` counts them, ``where`` names up to eight pixels that hold
    one, and ``raw_max_rel`` is the largest pixel difference as rendered (they
    included) over POV-Ray's maximum.
    """

    unexplained: int = 0
    where: list[tuple[int, int]] = field(default_factory=list)
    raw_max_rel: float = math.nan

    def as_dict(self) -> dict:
        return super().as_dict() | {"unexplained": self.unexplained, "where": [list(p) for p in self.where],
                                    "raw_max_rel": self.raw_max_rel}


def half_rounding(values: np.ndarray) -> np.ndarray:
    """Half the spacing of half floats at each value: the most that rounding to half moved it.

    The value read back is the rounded one; half its spacing bounds the
    rounding (at a power of two rounded up from below the bound is
    ¼ of the spacing there, so this is safe).
    """
    h = np.abs(np.asarray(values, dtype=np.float32)).astype(np.float16)
    return 0.5 * np.spacing(h).astype(np.float64)


def _edges(native: SampleImage, scene: Scene) -> np.ndarray:
    """Samples on a label boundary of the native render: the object hit, a light's visibility,
    and a checkerboard's cells (not a mesh's triangle edges, which are everywhere on it)."""
    from phongref.scene.textures import label_cells

    labels = native.labels
    no_prim = [c for c in range(labels.shape[-1]) if c != PRIM_LABEL]
    edge = label_boundary(labels[..., no_prim])
    cells = label_cells(scene)
    if cells:
        on_cells = np.isin(labels[..., 0], list(cells))
        edge |= label_boundary(labels[..., PRIM_LABEL:PRIM_LABEL + 1]) & on_cells
    return edge


def sample_checks(native: SampleImage, pov: np.ndarray, scene: Scene) -> tuple[dict[str, float], np.ndarray]:
    """Sort the samples: explained by half-float rounding, or not (on a native label boundary or off it).

    Returns the measured values the POV-Ray checks read and the ``(H·k, W·k)``
    mask of unexplained samples.
    """
    if native.samples.shape != pov.shape:
        raise PhongrefError(f"sample images differ in shape: native {native.samples.shape}, "
                            f"POV-Ray {pov.shape}")
    peak = float(pov.max())
    diff = np.abs(native.samples.astype(np.float64) - pov)
    excess = np.maximum(diff - half_rounding(pov), 0.0).max(axis=-1)
    unexplained = excess > FLOAT_SLACK * peak
    edge = _edges(native, scene)
    values = {"povray_edge_percent": 100.0 * float(unexplained.sum()) / unexplained.size,
              "povray_off_edge": float((unexplained & ~edge).sum())}
    return values, unexplained


def compare_povray(name: str, scene: Scene, native: SampleImage | None = None) -> PovrayComparison:
    """Render ``scene`` natively and with POV-Ray, and judge them sample by sample.

    The pixel metrics see the native image with every unexplained sample
    taken from POV-Ray's (those are judged by their own two checks) and are
    held to half-float thresholds (:func:`~phongref.compare.thresholds.povray_thresholds`).

    Raises
    ------
    SceneError
        Where POV-Ray cannot render the scene exactly.
    RenderError
        Where POV-Ray is missing or fails.
    """
    from phongref.native import render_samples
    from phongref.povray import check_exportable, render_povray_samples

    r = scene.render
    if min(r.width, r.height) < MIN_SIDE:
        raise PhongrefError(f"{scene.source}: render.width/height: a comparison needs at least "
                            f"{MIN_SIDE}x{MIN_SIDE} pixels (SSIM's smallest window), "
                            f"got {r.width}x{r.height}")
    check_exportable(scene)
    t0 = time.perf_counter()
    native = native if native is not None else render_samples(scene)
    t1 = time.perf_counter()
    pov = render_povray_samples(scene)
    t2 = time.perf_counter()
    values, unexplained = sample_checks(native, pov, scene)
    k = native.k
    pov_image = box_filter(pov, k)
    corrected = np.where(unexplained[..., None], pov, native.samples)
    thresholds = povray_thresholds(float(pov.max()), unexplained.size)
    hardfail = next(t.value for t in thresholds if t.metric == "max_abs")
    metrics, _ = compute_metrics(pov_image, box_filter(corrected, k), fail=IDIFF_FAIL, hardfail=hardfail)
    native_image = native.image
    _, maps = compute_metrics(pov_image, native_image, fail=IDIFF_FAIL, hardfail=hardfail)
    checks = evaluate(metrics, thresholds, values)
    peak = float(pov_image.max())
    raw = float(maps.abs_diff.max())
    where = sorted({(int(i) // k, int(j) // k) for i, j in np.argwhere(unexplained)})[:8]
    return PovrayComparison(name, "povray", native_image, pov_image, metrics, maps, checks,
                            {"native": t1 - t0, "povray": t2 - t1}, unexplained=int(unexplained.sum()),
                            where=where,
                            raw_max_rel=raw / peak if peak > 0 else (0.0 if raw == 0 else math.inf))
