"""``phongref report``: every setup by both renderers, measured, in one HTML page.

The page (``index.html``) and its images form a self-contained folder: no
network requests, images as files beside the page. It is built in a fresh
folder and put in place at the end (:func:`phongref.report.publish.publish`).
"""

from __future__ import annotations

import re
import time
from pathlib import Path

import matplotlib
import numpy as np

from phongref import setups
from phongref.compare import Comparison, compare_setup
from phongref.compare.thresholds import IDIFF_FAIL, TIE_BOUND
from phongref.image import write_png
from phongref.progress import progress_bar
from phongref.report import gallery, problems
from phongref.report.povray_column import povray_cell, povray_status
from phongref.report.publish import (
    colourbar_css,
    environment_info,
    heatmap_png,
    publish,
    render_template,
)
from phongref.report.terms import term_strip
from phongref.scene import Scene

__all__ = ["build_report", "write_gallery", "write_problems"]

DIFF_CMAP, SSIM_CMAP = "inferno", "viridis"


#: The colours of the rings around pixels that hold an edge flip, on the difference map: a tie of
#: rounding (excused) in cyan, an unexplained flip (a failure) in magenta; neither is in inferno.
TIE_MARK = (0.0, 1.0, 1.0)
UNEXPLAINED_MARK = (1.0, 0.0, 1.0)


def _slug(index: int, name: str) -> str:
    """A file and anchor name for a row: its position, then the name's safe characters."""
    return f"{index:02d}-" + (re.sub(r"[^A-Za-z0-9_.-]", "_", name)[:40] or "scene")


def _rings(mask: np.ndarray) -> np.ndarray:
    """The squares of radius 2 around each True pixel of ``mask``, ``(H, W)`` bool."""
    h, w = mask.shape
    ring = np.zeros_like(mask)
    for i, j in np.argwhere(mask):
        r0, r1, c0, c1 = max(i - 2, 0), min(i + 2, h - 1), max(j - 2, 0), min(j + 2, w - 1)
        ring[r0, c0:c1 + 1] = ring[r1, c0:c1 + 1] = True
        ring[r0:r1 + 1, c0] = ring[r0:r1 + 1, c1] = True
    return ring


def _diff_png(path: Path, c: Comparison, vmax: float) -> None:
    """The absolute-difference map, each pixel holding an edge flip ringed: ties in cyan, unexplained
    flips in magenta (drawn last: a pixel near both shows the failure).

    A flip is one pixel, too small to see at report size: a ring of radius
    2 around it stays visible and leaves the pixel itself readable.
    """
    rgba = matplotlib.colormaps[DIFF_CMAP](np.clip(c.maps.abs_diff / (vmax if vmax > 0 else 1.0), 0, 1))
    rgb = np.ascontiguousarray(rgba[..., :3])
    if c.flips is not None and c.flips.mask.any():
        for mask, colour in ((c.flips.tie_mask, TIE_MARK), (c.flips.unexplained_mask, UNEXPLAINED_MARK)):
            rgb[_rings(mask) & ~c.flips.mask] = colour
    write_png(path, rgb, encoding="linear")


def _scene_text(scene: Scene) -> str:
    try:
        return Path(scene.source).read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError):
        return "(no scene file)"


def _setup_files(run_dir: Path, c: Comparison, scene: Scene, index: int, variant: str | None = None) -> dict:
    slug = _slug(index, c.name)
    d = run_dir / "setups"
    d.mkdir(exist_ok=True)
    write_png(d / f"{slug}-native.png", c.native)
    write_png(d / f"{slug}-mitsuba.png", c.other)
    few_flips = c.flips is not None and all(
        x.passed for x in c.checks if x.threshold.metric == "unexplained_flips")
    flip_free = c.maps.abs_diff[~c.flips.mask] if few_flips else c.maps.abs_diff
    # Scaled to the largest difference away from the edge flips, which are ringed instead, when they
    # are all ties; when some are unexplained (a failure), to everything.
    diff_max = float(flip_free.max()) if flip_free.size else 0.0
    _diff_png(d / f"{slug}-diff.png", c, diff_max)
    ssim_min = float(min(c.maps.ssim.min(), 0.999))
    heatmap_png(d / f"{slug}-ssim.png", c.maps.ssim, ssim_min, 1.0, SSIM_CMAP)
    write_png(d / f"{slug}-flip.png", np.clip(c.maps.flip, 0, 1), "linear")
    rel = f"{run_dir.name}/setups/{slug}"
    r = scene.render
    return {
        "name": c.name, "anchor": slug, "passed": c.passed, "description": scene.description,
        "metrics": c.metrics, "checks": c.checks, "seconds": c.seconds, "flips": c.flips,
        "size": f"{r.width}×{r.height}, {r.spp} spp", "toml": _scene_text(scene),
        "native": f"{rel}-native.png", "mitsuba": f"{rel}-mitsuba.png", "diff": f"{rel}-diff.png",
        "ssim": f"{rel}-ssim.png", "flip": f"{rel}-flip.png",
        "diff_max": diff_max, "ssim_min": ssim_min,
        "strip": term_strip(d, slug, f"{run_dir.name}/setups/", scene, c.native, variant,
                            c.flips.unsure if c.flips is not None else None),
    }


def build_report(out_dir: str | Path = "reports", names: list[str] | None = None,
                 galleries: bool = True, variant: str | None = None,
                 problems_page: bool = True) -> tuple[Path, bool]:
    """Render, compare and write the report; return (page path, all passed).

    ``names`` are built-in setups and scene files, mixed (default: every
    setup). Each is rendered by both renderers and compared label-aware.
    """
    from phongref.mitsuba.variant import choose_variant

    entries = setups.resolve_all(names or [])
    variant = variant or choose_variant().name
    keys = list(gallery.FIGURES) if galleries else []
    demo_keys = list(problems.DEMOS) if problems_page else []
    total = len(entries) + gallery.gallery_count(keys) + len(demo_keys)
    t0 = time.perf_counter()
    pov = povray_status()
    with publish(out_dir) as (run_dir, write_page), progress_bar("report", total) as advance:
        rows = []
        for i, (name, scene) in enumerate(entries):
            c = compare_setup(name, against="mitsuba", scene=scene, variant=variant)
            rows.append(_setup_files(run_dir, c, scene, i, variant))
            slug = rows[-1]["anchor"]  # the POV-Ray column: its render and verdict, or why not
            rows[-1]["povray"] = povray_cell(run_dir / "setups", f"{run_dir.name}/setups/{slug}", slug, name,
                                             scene, pov["available"])
            advance(name)
        figures = gallery.build_gallery(run_dir / "gallery", keys, "linear", 128, 4, variant, advance)
        if figures:
            write_page_to(run_dir / "gallery" / "index.html",
                          _gallery_html(figures, "linear", variant, prefix="", back="../../index.html"))
        demos = problems.build_problems(run_dir / "problems", demo_keys, advance) if demo_keys else []
        if demos:
            write_page_to(run_dir / "problems" / "index.html",
                          _problems_html(demos, variant, prefix="", back="../../index.html"))
        rows.sort(key=lambda r: r["passed"] and (r["povray"] or {}).get("passed", True))  # failures first
        n_fail = (sum(not r["passed"] for r in rows) + sum(not f["passed"] for f in figures)
                  + sum(not d["passed"] for d in demos)
                  + sum(not (r["povray"] or {}).get("passed", True) for r in rows))
        html = render_template(
            "report.html.j2", rows=rows, env=environment_info(variant), n_fail=n_fail,
            figures=[{"key": f["key"], "passed": f["passed"]} for f in figures],
            gallery_page=f"{run_dir.name}/gallery/index.html" if figures else None,
            problems_page=f"{run_dir.name}/problems/index.html" if demos else None,
            demos=[{"key": d["key"], "title": d["title"], "passed": d["passed"]} for d in demos],
            diff_bar=colourbar_css(DIFF_CMAP), ssim_bar=colourbar_css(SSIM_CMAP),
            idiff_fail=IDIFF_FAIL, tie_bound=TIE_BOUND, elapsed=f"{time.perf_counter() - t0:.1f} s",
            povray=pov)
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
    with publish(out_dir, kind="gallery") as (run_dir, write_page), \
            progress_bar("gallery", gallery.gallery_count(keys)) as advance:
        figures = gallery.build_gallery(run_dir, keys, encoding, size, spp, variant, advance)
        write_page(_gallery_html(figures, encoding, variant, prefix=f"{run_dir.name}/", back=None))
    return Path(out_dir) / "index.html", all(f["passed"] for f in figures)


def _problems_html(demos: list[dict], variant: str | None, prefix: str, back: str | None) -> str:
    return render_template("problems.html.j2", demos=demos, prefix=prefix, back=back,
                           env=environment_info(variant))


def write_problems(out_dir: str | Path = "reports/problems", keys: list[str] | None = None,
                   variant: str | None = None) -> tuple[Path, bool]:
    """``phongref problems``: the demos of interpolated shading's problems into ``out_dir/index.html``."""
    from phongref.mitsuba.variant import choose_variant

    keys = keys or list(problems.DEMOS)
    variant = variant or choose_variant().name
    with publish(out_dir, kind="problems") as (run_dir, write_page), \
            progress_bar("problems", len(keys)) as advance:
        demos = problems.build_problems(run_dir, keys, advance)
        write_page(_problems_html(demos, variant, prefix=f"{run_dir.name}/", back=None))
    return Path(out_dir) / "index.html", all(d["passed"] for d in demos)
