"""The normal-map baking demo: a high-poly mesh, its low-poly version with the baked map, and alone.

The three ``bake_*`` setups show one displaced sphere three ways. A normal
map changes the shading normal, never the surface: away from the outline,
"low-poly + map" should shade like the high-poly mesh; along the outline
the low-poly polygon stays, and the bumps of the high-poly silhouette are
missing. :func:`baking_study` measures both regions separately, next to the
low-poly alone (what the map buys), and :func:`error_map_png` shows where
the difference lies.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from phongref.image import pyplot, save_figure, to_display
from phongref.scene import Scene

__all__ = ["SETUPS", "LABELS", "OUTLINE_PIXELS", "RegionError", "BakingStudy", "baking_scenes",
           "baking_study", "error_map_png"]

#: The three setups of the demo, in the figure's order.
SETUPS = ("bake_high", "bake_low_mapped", "bake_low")
LABELS = {"bake_high": "high-poly (65 024 triangles)", "bake_low_mapped": "low-poly + baked map",
          "bake_low": "low-poly alone (960 triangles)"}
#: How far from an outline (either mesh's) a pixel counts as "on the outline".
OUTLINE_PIXELS = 2


@dataclass(frozen=True)
class RegionError:
    """|high − other| over one region: mean, 95th percentile and max of the per-pixel channel maximum."""

    pixels: int
    mean: float
    p95: float
    max: float


@dataclass(frozen=True)
class BakingStudy:
    """Where "low-poly + map" differs from the high-poly mesh, against the low-poly alone."""

    interior_mapped: RegionError
    interior_low: RegionError
    outline_mapped: RegionError
    outline_low: RegionError
    outline_share: float  # of the total |high − mapped|, the part on the outline

    @property
    def improvement(self) -> float:
        """How many times smaller the interior's mean error is with the map than without."""
        return self.interior_low.mean / max(self.interior_mapped.mean, 1e-30)


def baking_scenes(size: tuple[int, int], spp: int) -> dict[str, Scene]:
    """The three setups at ``size`` (width, height) and ``spp``."""
    from phongref import setups

    return {name: setups.load(name).with_render(width=size[0], height=size[1], spp=spp) for name in SETUPS}


def _outline_band(high: np.ndarray, other: np.ndarray) -> np.ndarray:
    """Pixels within OUTLINE_PIXELS of either image's outline (or where their coverage differs)."""
    from scipy import ndimage

    covered = [img.max(axis=-1) > 0 for img in (high, other)]  # the background is black, the sphere lit
    edge = np.zeros(covered[0].shape, bool)
    for c in covered:
        edge |= c ^ ndimage.binary_erosion(c)
    edge |= covered[0] ^ covered[1]
    return ndimage.binary_dilation(edge, iterations=OUTLINE_PIXELS)


def _region(diff: np.ndarray, mask: np.ndarray) -> RegionError:
    values = diff[mask]
    if not values.size:
        return RegionError(0, 0.0, 0.0, 0.0)
    return RegionError(int(values.size), float(values.mean()), float(np.quantile(values, 0.95)),
                       float(values.max()))


def baking_study(high: np.ndarray, mapped: np.ndarray, low: np.ndarray) -> BakingStudy:
    """Measure ``|high − mapped|`` and ``|high − low|`` inside the outline and along it (linear RGB)."""
    band = _outline_band(high, mapped) | _outline_band(high, low)
    inside = (high.max(axis=-1) > 0) & ~band
    d_map = np.abs(high - mapped).max(axis=-1)
    d_low = np.abs(high - low).max(axis=-1)
    return BakingStudy(_region(d_map, inside), _region(d_low, inside), _region(d_map, band),
                       _region(d_low, band), float(d_map[band].sum() / max(d_map.sum(), 1e-30)))


def error_map_png(path: Path, high: np.ndarray, mapped: np.ndarray, low: np.ndarray) -> None:
    """``|high − mapped|`` and ``|high − low|`` side by side (one colour scale), the outline band drawn."""
    plt = pyplot()

    band = _outline_band(high, mapped) | _outline_band(high, low)
    d_map = np.abs(high - mapped).max(axis=-1)
    d_low = np.abs(high - low).max(axis=-1)
    top = max(float(np.quantile(d_low, 0.99)), 1e-6)
    fig, axes = plt.subplots(1, 3, figsize=(11, 3.6), facecolor="white", constrained_layout=True)
    axes[0].imshow(to_display(high, "srgb"), interpolation="nearest")
    axes[0].set_title("high-poly", fontsize=9)
    for ax, d, title in ((axes[1], d_map, "|high − (low + map)|"), (axes[2], d_low, "|high − low|")):
        im = ax.imshow(d, cmap="inferno", vmin=0, vmax=top, interpolation="nearest")
        ax.contour(band, levels=[0.5], colors="cyan", linewidths=0.6)
        ax.set_title(title, fontsize=9)
    for ax in axes:
        ax.axis("off")
    fig.colorbar(im, ax=axes[1:], shrink=0.8, label="max over RGB (linear)")
    fig.suptitle(f"Where the baked map differs from the high-poly mesh (cyan: within {OUTLINE_PIXELS} px of "
                 "an outline)", fontsize=9)
    save_figure(fig, path)
