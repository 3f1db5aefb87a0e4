"""Flat, Gouraud and Phong shading of a tessellated sphere, and how fast each approaches the sphere.

The gallery's "shading" figure shows the ``mesh_sphere_*`` setups (rows:
tessellation; columns: flat, Gouraud, Phong), each rendered by both
renderers. :func:`error_study` renders the same scene natively at finer and
finer tessellations next to the analytic sphere it approximates, and
:func:`error_plot_png` draws the error against the triangle count: Phong's
falls like 1/N (normals and positions are off by O(h²) on triangles of side
h ∝ N^-1/2), Gouraud's too but with a larger constant (the highlight is
interpolated, not evaluated), flat shading's only like N^-1/2 (one normal
per facet: O(h)).
"""

from __future__ import annotations

import copy
import sys
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

import numpy as np

from phongref import setups
from phongref.elementary import log
from phongref.elementary import pow as epow
from phongref.image import pyplot, save_figure
from phongref.scene import Scene, parse_scene

__all__ = ["MODES", "GRID", "STUDY", "StudyPoint", "sphere_scene", "error_study", "fitted_slope",
           "error_plot_png"]

MODES = ("flat", "gouraud", "phong")
#: The figure's rows: (rings, segments) of the ``mesh_sphere_<segments>x<rings>`` setups.
GRID = ((6, 8), (12, 16), (48, 64))
#: The error study's tessellations, coarse to fine.
STUDY = ((6, 8), (9, 12), (12, 16), (18, 24), (24, 32), (48, 64), (96, 128), (192, 256))
#: Pixels whose analytic value is below this fraction of the maximum are left out of the error
#: (the background and the silhouettes, where the polygonal outline dominates).
INSIDE = 0.1


def _base() -> dict:
    """The ``mesh_sphere_8x6`` setup as a TOML table: the scene every cell shares."""
    return tomllib.loads(setups.path("mesh_sphere_8x6").read_text(encoding="utf-8"))


def sphere_scene(rings: int | None, segments: int | None, shading: str = "phong",
                 size: tuple[int, int] | None = None, spp: int | None = None) -> Scene:
    """The setups' sphere scene at a tessellation and shading mode; ``rings=None``: the analytic sphere."""
    table = copy.deepcopy(_base())
    obj = table["objects"][0]
    radius = obj["generate"]["radius"]
    if rings is None:
        table["objects"] = [{"type": "sphere", "center": [0.0, 0.0, 0.0], "radius": radius,
                             "material": obj["material"]}]
    else:
        obj["generate"].update(rings=rings, segments=segments)
        obj["shading"] = shading
    if size is not None:
        table["render"]["width"], table["render"]["height"] = size
    if spp is not None:
        table["render"]["spp"] = spp
    label = "analytic sphere" if rings is None else f"{segments}×{rings} {shading}"
    table["description"] = label
    return parse_scene(table, f"<shading modes: {label}>")


@dataclass(frozen=True)
class StudyPoint:
    """One tessellation of the error study: its triangle count and each mode's error."""

    rings: int
    segments: int
    triangles: int
    errors: dict[str, float]  # mode → mean |mesh − analytic| / analytic maximum, inside the sphere


def error_study(size: tuple[int, int] = (128, 96), spp: int = 4,
                advance: Callable[[str], None] | None = None) -> list[StudyPoint]:
    """Native renders of every :data:`STUDY` tessellation in every mode against the analytic sphere.

    The error of a render is the mean absolute difference from the analytic
    sphere's render, over the pixels well inside both outlines (analytic
    value above :data:`INSIDE` of its maximum, mesh value non-zero), divided
    by the analytic maximum.
    """
    from phongref.native import render

    truth = render(sphere_scene(None, None, size=size, spp=spp))
    peak = float(truth.max())
    inside = truth.max(axis=-1) > INSIDE * peak
    points = []
    for rings, segments in STUDY:
        errors = {}
        for mode in MODES:
            s = sphere_scene(rings, segments, mode, size, spp)
            image = render(s)
            both = inside & (image.max(axis=-1) > 0)
            errors[mode] = float(np.abs(image - truth)[both].mean() / peak)
            if advance:
                advance(f"{segments}x{rings} {mode}")
        points.append(StudyPoint(rings, segments, int(s.objects[0].faces.shape[0]), errors))
    return points


def fitted_slope(points: list[StudyPoint], mode: str, finest: int = 4) -> float:
    """Least-squares slope of log(error) against log(triangles) over the ``finest`` tessellations."""
    pts = points[-finest:]
    x = log([p.triangles for p in pts])
    y = log([p.errors[mode] for p in pts])
    return float(np.polyfit(x, y, 1)[0])


def error_plot_png(path: Path, points: list[StudyPoint]) -> None:
    """Log-log plot of each mode's error against the triangle count, with 1/N and 1/√N guides."""
    plt = pyplot()

    n = np.array([p.triangles for p in points], dtype=float)
    fig, ax = plt.subplots(figsize=(6.4, 4.2))
    for mode, marker in zip(MODES, "os^", strict=True):
        err = [p.errors[mode] for p in points]
        ax.loglog(n, err, marker=marker, label=f"{mode} (slope {fitted_slope(points, mode):.2f})")
    for power, style, label in ((1.0, ":", "∝ 1/N"), (0.5, "--", "∝ 1/√N")):
        anchor = points[0].errors["phong" if power == 1.0 else "flat"]
        ax.loglog(n, anchor * epow(n / n[0], -power), "k" + style, linewidth=0.8, label=label)
    ax.set_xlabel("triangles N")
    ax.set_ylabel("mean |mesh − sphere| / max, inside the outline")
    ax.set_title("Tessellated sphere against the analytic sphere (native)")
    ax.grid(True, which="both", linewidth=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    save_figure(fig, path)
