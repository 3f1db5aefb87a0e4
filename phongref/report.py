"""``phongref report``: every setup by both renderers, measured, in one HTML page.

The page (``index.html``) and its images form a self-contained folder: no
network requests, images as files beside the page. It is built in a fresh
folder and put in place at the end (:func:`phongref.publish.publish`).
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from phongref import gallery, setups
from phongref.compare import Comparison, compare_setup
from phongref.progress import progress_bar
from phongref.publish import (
    colourbar_css,
    display_png,
    environment_info,
    heatmap_png,
    publish,
    render_template,
)
from phongref.thresholds import IDIFF_FAIL

__all__ = ["build_report", "write_gallery"]

DIFF_CMAP, SSIM_CMAP = "inferno", "viridis"


def _setup_files(run_dir: Path, c: Comparison) -> dict:
    name = c.name
    d = run_dir / "setups"
    d.mkdir(exist_ok=True)
    display_png(d / f"{name}-native.png", c.native)
    display_png(d / f"{name}-mitsuba.png", c.other)
    diff_max = float(c.maps.abs_diff.max())
    heatmap_png(d / f"{name}-diff.png", c.maps.abs_diff, 0.0, diff_max, DIFF_CMAP)
    ssim_min = float(min(c.maps.ssim.min(), 0.999))
    heatmap_png(d / f"{name}-ssim.png", c.maps.ssim, ssim_min, 1.0, SSIM_CMAP)
    display_png(d / f"{name}-flip.png", np.clip(c.maps.flip, 0, 1), "linear")
    rel = f"{run_dir.name}/setups/{name}"
    scene = setups.load(name)
    return {
        "name": name, "passed": c.passed, "description": scene.description,
        "metrics": c.metrics, "checks": c.checks, "seconds": c.seconds,
        "size": f"{scene.render.width}×{scene.render.height}, {scene.render.spp} spp",
        "toml": setups.path(name).read_text(encoding="utf-8"),
        "native": f"{rel}-native.png", "mitsuba": f"{rel}-mitsuba.png", "diff": f"{rel}-diff.png",
        "ssim": f"{rel}-ssim.png", "flip": f"{rel}-flip.png",
        "diff_max": diff_max, "ssim_min": ssim_min,
    }


def build_report(out_dir: str | Path = "reports", names: list[str] | None = None,
                 galleries: bool = True, variant: str | None = None) -> tuple[Path, bool]:
    """Render, compare and write the report; return (page path, all passed)."""
    from phongref.mitsuba.variant import choose_variant

    names = names or setups.names()
    variant = variant or choose_variant().name
    keys = list(gallery.FIGURES) if galleries else []
    total = len(names) + gallery.gallery_count(keys)
    t0 = time.perf_counter()
    with publish(out_dir) as (run_dir, write_page), progress_bar("report", total) as advance:
        rows = []
        for name in names:
            rows.append(_setup_files(run_dir, compare_setup(name, against="mitsuba", variant=variant)))
            advance(name)
        figures = gallery.build_gallery(run_dir / "gallery", keys, "linear", 128, 4, variant, advance)
        if figures:
            write_page_to(run_dir / "gallery" / "index.html",
                          _gallery_html(figures, "linear", variant, prefix="", back="../../index.html"))
        rows.sort(key=lambda r: r["passed"])  # failures first, stable otherwise
        n_fail = sum(not r["passed"] for r in rows) + sum(not f["passed"] for f in figures)
        html = render_template(
            "report.html.j2", rows=rows, env=environment_info(variant), n_fail=n_fail,
            figures=[{"key": f["key"], "title": f["title"], "passed": f["passed"],
                      "native": f"{run_dir.name}/gallery/{f['native']}"} for f in figures],
            gallery_page=f"{run_dir.name}/gallery/index.html" if figures else None,
            diff_bar=colourbar_css(DIFF_CMAP), ssim_bar=colourbar_css(SSIM_CMAP),
            idiff_fail=IDIFF_FAIL, elapsed=f"{time.perf_counter() - t0:.1f} s")
        write_page(html)
    return Path(out_dir) / "index.html", n_fail == 0


def write_page_to(path: Path, html: str) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(html, encoding="utf-8")


def _gallery_html(figures: list[dict], encoding: str, variant: str | None, prefix: str,
                  back: str | None) -> str:
    return render_template("gallery.html.j2", figures=figures, prefix=prefix, back=back,
                           note=gallery.SETUP_NOTE, encoding=encoding, env=environment_info(variant))


def write_gallery(which: str = "all", out_dir: str | Path = "reports/gallery", encoding: str = "linear",
                  size: int = 128, spp: int = 4, variant: str | None = None) -> tuple[Path, bool]:
    """``phongref gallery``: render the figures into ``out_dir/index.html``."""
    from phongref.mitsuba.variant import choose_variant

    keys = gallery.resolve_keys(which)
    variant = variant or choose_variant().name
    with publish(out_dir) as (run_dir, write_page), \
            progress_bar("gallery", gallery.gallery_count(keys)) as advance:
        figures = gallery.build_gallery(run_dir, keys, encoding, size, spp, variant, advance)
        write_page(_gallery_html(figures, encoding, variant, prefix=f"{run_dir.name}/", back=None))
    return Path(out_dir) / "index.html", all(f["passed"] for f in figures)
