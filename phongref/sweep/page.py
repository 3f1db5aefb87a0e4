"""A sweep's page: ``DIR/index.html`` (the grids of cells with their metrics), the heat map of one
metric over the grid (``DIR/heatmap.png``) and ``DIR/sweep.json`` (the same, for scripts).

Every file is written atomically; the page only points into ``DIR/cells/``,
whose folders are whole or absent (:mod:`phongref.sweep.cell`).
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from phongref.compare.thresholds import format_number
from phongref.image import atomic_path, pyplot, save_figure
from phongref.sweep.metrics import LOG_SCALE, METRICS, cell_value, metric_names
from phongref.sweep.params import format_value

if TYPE_CHECKING:
    from phongref.sweep.run import SweepResult

__all__ = ["write_page", "heatmap_figure", "panel_grids", "HEATMAP"]

HEATMAP = "heatmap.png"
#: Above this many cells a heat map shows colours only, no numbers in its cells.
ANNOTATE_MAX = 300
#: The metrics a cell's caption shows, by renderer choice (the table below the grids has them all).
CAPTION = {"native": ("mean_luminance",), "mitsuba": ("mean_luminance",),
           "both": ("max_rel", "ssim", "edge_flips")}


def panel_grids(result: SweepResult) -> list[dict[str, Any]]:
    """The cells as grids: one per combination of the values of the third and later parameters.

    Each grid is ``{"title", "index", "rows": [[(cell, record), …], …]}``, rows
    along the second parameter, columns along the first.
    """
    params = result.plan.params
    ncols = len(params[0].values)
    nrows = len(params[1].values) if len(params) > 1 else 1
    panels: dict[tuple[int, ...], dict[str, Any]] = {}
    for cell, record in zip(result.plan.cells, result.records, strict=True):
        panel = panels.get(cell.panel)
        if panel is None:
            title = ", ".join(p.label(p.values[i]) for p, i in zip(params[2:], cell.panel, strict=True))
            panel = panels[cell.panel] = {"title": title, "index": cell.panel,
                                          "rows": [[None] * ncols for _ in range(nrows)]}
        panel["rows"][cell.row][cell.col] = (cell, record)
    return list(panels.values())


def _norm(values: np.ndarray, metric: str):
    from matplotlib.colors import LogNorm, Normalize

    finite = values[np.isfinite(values)]
    if finite.size == 0:
        return Normalize(0.0, 1.0)
    lo, hi = float(finite.min()), float(finite.max())
    if metric in LOG_SCALE and lo > 0 and hi / lo > 10:
        return LogNorm(lo, hi)
    if lo == hi:  # one value everywhere: centre it on the scale
        pad = abs(lo) * 0.05 or 1.0
        return Normalize(lo - pad, hi + pad)
    return Normalize(lo, hi)


def heatmap_figure(result: SweepResult, path: Path) -> None:
    """The metric over each grid, one panel per grid, on one colour scale; failed cells hatched."""
    plan = result.plan
    params, metric = plan.params, plan.metric
    panels = panel_grids(result)
    grids = [np.array([[cell_value(e[1] if e else None, metric) for e in row] for row in p["rows"]])
             for p in panels]
    norm = _norm(np.concatenate([g.ravel() for g in grids]), metric)
    nrows, ncols = grids[0].shape
    plt = pyplot()
    per_w, per_h = min(0.9 * ncols + 2.2, 14.0), min(0.55 * nrows + 1.3, 9.0)
    fig, axes = plt.subplots(len(panels), 1, figsize=(per_w + 1.2, per_h * len(panels)), squeeze=False,
                             layout="constrained")
    cmap = plt.get_cmap("viridis").with_extremes(bad="#555555")
    annotate = ncols * nrows * len(panels) <= ANNOTATE_MAX
    image = None
    for ax, panel, grid in zip(axes[:, 0], panels, grids, strict=True):
        image = ax.imshow(np.ma.masked_invalid(grid), cmap=cmap, norm=norm, aspect="auto",
                          interpolation="nearest")
        step = max(1, ncols // 20)  # at most ~20 tick labels along an axis
        ax.set_xticks(range(0, ncols, step), [format_value(v, 6) for v in params[0].values[::step]],
                      rotation=45 if ncols > 8 else 0, ha="right" if ncols > 8 else "center")
        ax.set_xlabel(params[0].key)
        if len(params) > 1:
            rstep = max(1, nrows // 20)
            ax.set_yticks(range(0, nrows, rstep), [format_value(v, 6) for v in params[1].values[::rstep]])
            ax.set_ylabel(params[1].key)
        else:
            ax.set_yticks([])
        if panel["title"]:
            ax.set_title(panel["title"], fontsize=10)
        for (i, j), value in np.ndenumerate(grid) if annotate else ():
            if math.isnan(value):  # a failed cell: grey, named
                ax.text(j, i, "failed", ha="center", va="center", fontsize=7, color="white")
                continue
            rgba = cmap(norm(value)) if math.isfinite(value) else (0.0, 0.0, 0.0, 1.0)
            dark = 0.2126 * rgba[0] + 0.7152 * rgba[1] + 0.0722 * rgba[2] < 0.45
            ax.text(j, i, format_number(value), ha="center", va="center", fontsize=7,
                    color="white" if dark else "black")
    fig.colorbar(image, ax=axes[:, 0].tolist(), label=metric, shrink=0.9)
    fig.suptitle(f"{plan.name}: {metric} ({plan.renderer})", fontsize=11)
    save_figure(fig, path)


def _cell_entry(cell, record: dict[str, Any], result: SweepResult) -> dict[str, Any]:
    plan = result.plan
    ok = record.get("status") == "ok"
    images = {role: f"cells/{record['key']}/{name}" for role, name in record.get("images", {}).items()
              } if ok else {}
    caption = [(m, format_number(cell_value(record, m))) for m in CAPTION[plan.renderer]]
    return {"label": cell.label(plan.params), "ok": ok, "error": record.get("error"), "images": images,
            "caption": caption, "passed": record.get("passed"), "failures": record.get("failures", []),
            "value": format_number(cell_value(record, plan.metric)) if ok else "-"}


def write_page(result: SweepResult, command: str | None = None) -> Path:
    """Write the heat map, ``sweep.json`` and ``index.html`` into the sweep's folder; the page's path."""
    from phongref.report.publish import environment_info, render_template

    plan = result.plan
    out = plan.out
    names = metric_names(plan.renderer)
    panels = []
    for p in panel_grids(result):
        panels.append({"title": p["title"],
                       "rows": [[_cell_entry(*e, result) for e in row] for row in p["rows"]]})
    table = [{"label": c.label(plan.params), "ok": r.get("status") == "ok", "error": r.get("error"),
              "passed": r.get("passed"), "numbers": [format_number(cell_value(r, m)) for m in names],
              "key": r.get("key")}
             for c, r in zip(plan.cells, result.records, strict=True)]
    env = environment_info(", ".join(result.variants) or None)
    html = render_template(
        "sweep.html.j2", plan=plan, params=plan.params, panels=panels, table=table, metric_names=names,
        metric=plan.metric, metric_help=METRICS[plan.metric], heatmap=HEATMAP, env=env, command=command,
        result=result, failed=[r for r in result.records if r.get("status") != "ok"],
        col_values=[format_value(v, 6) for v in plan.params[0].values],
        row_values=[format_value(v, 6) for v in plan.params[1].values] if len(plan.params) > 1 else [""],
        metrics_help=METRICS)
    summary = {"phongref": "sweep", "scene": plan.name, "source": plan.source, "renderer": plan.renderer,
               "metric": plan.metric, "encoding": plan.encoding,
               "params": [{"key": p.key, "values": list(p.values)} for p in plan.params],
               "cells": [{k: r.get(k) for k in ("key", "label", "params", "index", "status", "error",
                                                "metrics", "passed", "failures", "variant")}
                         for r in result.records]}
    # The summary first: it marks the folder as a sweep's, so a run stopped before the page is written
    # leaves a heat map the next run knows as its own.
    with atomic_path(out / "sweep.json") as tmp:
        tmp.write_text(json.dumps(summary, indent=1) + "\n", encoding="utf-8")
    heatmap_figure(result, out / HEATMAP)
    with atomic_path(out / "index.html") as tmp:
        tmp.write_text(html, encoding="utf-8")
    return out / "index.html"
