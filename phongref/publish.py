"""Writing HTML pages and their images so an interrupted run loses nothing.

A page's files go to a fresh ``run-<stamp>/`` folder beside it; only when
everything is written is the page itself replaced (atomically), and the
folders of earlier runs are removed. An interrupted run leaves the previous
page and its files whole.
"""

from __future__ import annotations

import os
import platform
import shutil
import tempfile
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from datetime import datetime, timezone
from importlib import metadata
from pathlib import Path

import jinja2
import matplotlib
import numpy as np

from phongref.image import atomic_path, write_png

__all__ = ["publish", "render_template", "heatmap_png", "colourbar_css", "environment_info", "display_png"]

RUN_PREFIX = "run-"


def _env() -> jinja2.Environment:
    from phongref.thresholds import format_number

    env = jinja2.Environment(loader=jinja2.PackageLoader("phongref", "templates"),
                             autoescape=jinja2.select_autoescape(["html", "j2"]),
                             undefined=jinja2.StrictUndefined, trim_blocks=True, lstrip_blocks=True)
    env.filters["num"] = format_number
    return env


def render_template(name: str, **context) -> str:
    """Render one of phongref's Jinja2 templates (autoescaped)."""
    return _env().get_template(name).render(**context)


@contextmanager
def publish(out_dir: str | Path, page: str = "index.html") -> Iterator[tuple[Path, Callable[[str], None]]]:
    """Yield ``(run_dir, write_page)``; files go to ``run_dir``, the page is written last.

    ``run_dir`` is ``out_dir/run-<stamp>``. ``write_page(html)`` stores the
    page; it replaces ``out_dir/page`` only when the block finishes without
    error, after which older run folders are deleted.
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    stamp = datetime.now(timezone.utc).strftime("%Y%m%dT%H%M%S")
    run_dir = Path(tempfile.mkdtemp(prefix=f"{RUN_PREFIX}{stamp}-", dir=out))
    run_dir.chmod(0o755)
    html: list[str] = []
    try:
        yield run_dir, html.append
        if not html:
            raise RuntimeError("publish: no page was written")
        with atomic_path(out / page) as tmp:
            tmp.write_text(html[-1], encoding="utf-8")
    except BaseException:
        shutil.rmtree(run_dir, ignore_errors=True)
        raise
    for old in out.glob(f"{RUN_PREFIX}*"):
        if old.is_dir() and old != run_dir:
            shutil.rmtree(old, ignore_errors=True)


def heatmap_png(path: Path, values: np.ndarray, vmin: float, vmax: float, cmap: str) -> None:
    """Write a scalar map as a colour-mapped PNG (matplotlib colormap)."""
    span = vmax - vmin if vmax > vmin else 1.0
    rgba = matplotlib.colormaps[cmap](np.clip((values - vmin) / span, 0, 1))
    write_png(path, rgba[..., :3], encoding="linear")


def colourbar_css(cmap: str, stops: int = 9) -> str:
    """A CSS ``linear-gradient`` of a matplotlib colormap, for a scale bar."""
    cm = matplotlib.colormaps[cmap]
    parts = []
    for i in range(stops):
        r, g, b, _ = cm(i / (stops - 1))
        parts.append(f"rgb({int(r * 255)},{int(g * 255)},{int(b * 255)}) {100 * i / (stops - 1):.0f}%")
    return "linear-gradient(to right, " + ", ".join(parts) + ")"


def display_png(path: Path, image: np.ndarray, encoding: str = "srgb") -> None:
    """Write a linear image as its display PNG."""
    write_png(path, image, encoding)


def environment_info(variant: str | None) -> dict[str, str]:
    """Who made a report: versions, Mitsuba variant, date and machine."""

    def version(pkg: str) -> str:
        try:
            return metadata.version(pkg)
        except metadata.PackageNotFoundError:
            return "-"

    return {
        "date": datetime.now(timezone.utc).strftime("%Y-%m-%d %H:%M UTC"),
        "machine": f"{platform.node()} ({platform.system()} {platform.machine()}, "
                   f"{os.cpu_count()} CPUs, {platform.processor() or 'unknown CPU'})",
        "python": platform.python_version(),
        "phongref": version("phongref"),
        "mitsuba": version("mitsuba"),
        "drjit": version("drjit"),
        "numpy": np.__version__,
        "variant": variant or "-",
    }
