"""The lecture's sphere figures (Foley et al. Figs. 16.5, 16.10): Kd, Ka and specular sweeps,
and the shading modes of a tessellated sphere (flat, Gouraud, Phong; :mod:`.shading_modes`).

Each sphere is one scene rendered by both renderers and compared. The
lecture gives the coefficients but not the light, the viewer or the display
encoding; phongref's choices are in :data:`SETUP_NOTE` and on the page.
"""

from __future__ import annotations

import textwrap
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # files only, never a window
import matplotlib.pyplot as plt  # noqa: E402

from phongref.compare import Comparison, compare_setup  # noqa: E402
from phongref.errors import PhongrefError  # noqa: E402
from phongref.image import save_figure, to_display, write_png  # noqa: E402
from phongref.scene import Scene, parse_scene  # noqa: E402

__all__ = ["FIGURES", "SETUP_NOTE", "Sphere", "Figure", "figure_spheres", "render_figure",
           "composite_png", "write_figure_files", "gallery_count", "resolve_keys", "build_gallery"]

FIGURES = ("kd", "ka", "specular", "shading", "baking", "whitted")

LIGHT_DIRECTION = [1.0, -1.0, -1.0]
CAMERA = {"origin": [0.0, 0.0, 4.0], "target": [0.0, 0.0, 0.0], "up": [0.0, 1.0, 0.0], "fov": 32.0}
SETUP_NOTE = ("Each sphere: radius 1 at the origin, seen from (0, 0, 4) with a 32° horizontal field "
              "of view; one white directional light travelling along (1, -1, -1), i.e. from the "
              "upper left, in front (fatt = 1, as for a light at infinity); white Od and Os. "
              "Display: values clamped to [0, 1] and shown linear (no gamma), as Foley's figures "
              "show them, unless another encoding is named.")

TITLES = {
    "kd": "Diffuse reflection: Ip = 1, kd = 0.4, 0.55, 0.7, 0.85, 1.0 (no ambient)",
    "ka": "Ambient and diffuse: Ia = Ip = 1, kd = 0.4, ka = 0.0, 0.15, 0.30, 0.45, 0.60",
    "specular": ("Phong specular: Ia = Ip = 1, ka = 0.1, kd = 0.45; columns n = 3, 5, 10, 27, 200, "
                 "rows ks = 0.1, 0.25, 0.5 (ka + kd + ks may exceed 1: highlights saturate)"),
    "shading": ("Shading modes of a uv sphere: rows 8×6, 16×12, 64×48 quads; columns flat, Gouraud, "
                "Phong (Foley §16.2.3–16.2.5)"),
    "baking": ("Normal-map baking: a displaced sphere of 65 024 triangles, the 960-triangle sphere with the "
               "normal map baked from it, and that sphere alone"),
    "whitted": ("Whitted ray tracing (1980): a hollow glass ball and a mirror ball over a checkerboard, "
                "by depth"),
}

#: Figures whose setup differs from SETUP_NOTE's.
NOTES = {
    "shading": ("Each cell: the mesh_sphere setups' scene (a uv sphere of radius 1.2 at the origin, its "
                "poles turned away from the viewer, seen from (0, 0.5, 5) with a 40° field of view, above "
                "the equator, whose edges would otherwise lie in the plane of the middle row of samples; "
                "one white point light at (-3, 3, 5), fatt = 1; ka = 0.2, kd = 0.6, ks = 0.4, n = 20, "
                "Od = (0.8, 0.2, 0.1), Ia = 0.3) at the figure's size, in each shading mode."),
    "whitted": ("The setup whitted_1980 at the figure's size (3:4), max_depth 5. The depth images are "
                "native; each shows what the rays of that depth gave, and together they sum to the render."),
    "baking": ("Each cell: one of the setups bake_high, bake_low_mapped, bake_low at the figure's size "
               "(3:4). The map (512 × 256 texels, 8-bit) was baked by 'phongref bake bake_high#0 "
               "bake_low#0 --size 512x256' in Mitsuba 3.9.1's tangent frame."),
}


@dataclass(frozen=True)
class Sphere:
    """One sphere of a figure: its name, its label and its scene."""

    name: str
    label: str
    row: int
    col: int
    scene: Scene


@dataclass
class Figure:
    """A rendered figure: its spheres' comparisons, laid out in rows."""

    key: str
    title: str
    spheres: list[Sphere]
    comparisons: list[Comparison]
    study: list | None = None  # the shading figure's error study (shading_modes.StudyPoint)
    baking: object | None = None  # the baking figure's study (baking.BakingStudy)
    whitted: object | None = None  # the Whitted figure's study (whitted.WhittedStudy)

    @property
    def shape(self) -> tuple[int, int]:
        return (max(s.row for s in self.spheres) + 1, max(s.col for s in self.spheres) + 1)

    @property
    def passed(self) -> bool:
        return all(c.passed for c in self.comparisons)


def _scene_data(Ia: float, mat: dict, size: int, spp: int) -> dict:
    """One sphere of the lecture's figures as scene data (the TOML's tables)."""
    return {
        "render": {"width": size, "height": size, "spp": spp},
        "camera": CAMERA,
        "ambient": [Ia] * 3,
        "lights": [{"type": "directional", "direction": LIGHT_DIRECTION, "intensity": [1.0, 1.0, 1.0]}],
        "materials": {"sphere": mat},
        "objects": [{"type": "sphere", "center": [0.0, 0.0, 0.0], "radius": 1.0, "material": "sphere"}],
    }


#: The lecture's three sphere figures as sweeps (phongref.sweep): Ia, the material the swept keys
#: start from, and the swept keys with their values (the first along the columns, the second the rows).
SWEEPS = {
    "kd": (0.0, {}, (("materials.sphere.kd", (0.4, 0.55, 0.7, 0.85, 1.0)),)),
    "ka": (1.0, {"kd": 0.4}, (("materials.sphere.ka", (0.0, 0.15, 0.30, 0.45, 0.60)),)),
    "specular": (1.0, {"ka": 0.1, "kd": 0.45}, (("materials.sphere.n", (3.0, 5.0, 10.0, 27.0, 200.0)),
                                                ("materials.sphere.ks", (0.1, 0.25, 0.5)))),
}


def _name_and_label(key: str, values: tuple[float, ...]) -> tuple[str, str]:
    """A sphere's name (its thresholds go by it) and its caption."""
    if key == "kd":
        return f"diffuse_kd{values[0]:g}", f"kd = {values[0]:g}"
    if key == "ka":
        return f"ambient_ka{values[0]:g}", f"ka = {values[0]:.2f}"
    n, ks = values
    return f"specular_n{n:g}_ks{ks:g}", f"n = {n:g}, ks = {ks:g}"


def _sweep_spheres(key: str, size: int, spp: int) -> list[Sphere]:
    """The spheres of a figure of :data:`SWEEPS`: the cells of its grid, row by row."""
    from phongref.sweep import Param, build_grid

    Ia, mat, swept = SWEEPS[key]
    _, cells = build_grid(_scene_data(Ia, mat, size, spp), [Param.of(k, v) for k, v in swept])
    spheres = []
    for cell in cells:
        name, label = _name_and_label(key, tuple(float(v) for v in cell.values))
        spheres.append(Sphere(name, label, cell.row, cell.col,
                              parse_scene({"description": name, **cell.data}, f"<gallery {name}>")))
    return spheres


def figure_spheres(key: str, size: int = 128, spp: int = 4) -> list[Sphere]:
    """The spheres of figure ``key`` ("kd", "ka", "specular", "shading", "baking" or "whitted")."""
    if key in SWEEPS:
        return _sweep_spheres(key, size, spp)
    if key == "shading":
        from phongref.report.shading_modes import GRID, MODES, sphere_scene

        # Named as the setups they resize (their thresholds apply).
        return [Sphere(f"mesh_sphere_{seg}x{rings}" + ("" if mode == "phong" else f"_{mode}"),
                       f"{seg}×{rings} {mode}", r, c,
                       sphere_scene(rings, seg, mode, (size, max(1, 3 * size // 4)), spp))
                for r, (rings, seg) in enumerate(GRID) for c, mode in enumerate(MODES)]
    if key == "baking":
        from phongref.report.baking import LABELS, baking_scenes

        return [Sphere(name, LABELS[name], 0, c, scene)
                for c, (name, scene) in enumerate(baking_scenes((size, max(1, 3 * size // 4)), spp).items())]
    if key == "whitted":
        from phongref import setups
        from phongref.report.whitted import SETUP

        scene = setups.load(SETUP).with_render(width=size, height=max(1, 3 * size // 4), spp=spp)
        return [Sphere(SETUP, "whitted_1980", 0, 0, scene)]
    raise PhongrefError(f"unknown gallery {key!r}; choose one of {', '.join(FIGURES)} or all")


def render_figure(key: str, size: int = 128, spp: int = 4, variant: str | None = None,
                  advance: Callable[[str], None] | None = None) -> Figure:
    """Render every sphere of a figure natively and with Mitsuba, and compare them (label-aware)."""
    spheres = figure_spheres(key, size, spp)
    comparisons = []
    for s in spheres:
        comparisons.append(compare_setup(s.name, "mitsuba", s.scene, variant))
        if advance:
            advance(s.name)
    study = None
    if key == "shading":
        from phongref.report.shading_modes import error_study

        study = error_study((size, max(1, 3 * size // 4)), spp)
    baking = None
    if key == "baking":
        from phongref.report.baking import baking_study

        baking = baking_study(*(c.native for c in comparisons))
    whitted = None
    if key == "whitted":
        from phongref.report.whitted import PIXEL, whitted_study

        whitted = whitted_study(spheres[0].scene, PIXEL)
    return Figure(key, TITLES[key], spheres, comparisons, study, baking, whitted)


def composite_png(path: Path, figure: Figure, which: str, encoding: str) -> None:
    """The figure as one PNG, each sphere's parameters written under it.

    ``which`` is ``"native"`` or ``"mitsuba"``.
    """
    rows, cols = figure.shape
    fig, axes = plt.subplots(rows, cols, figsize=(1.9 * cols, 2.15 * rows), squeeze=False,
                             facecolor="black")
    for ax in axes.ravel():
        ax.axis("off")
    for s, c in zip(figure.spheres, figure.comparisons, strict=True):
        ax = axes[s.row][s.col]
        image = c.native if which == "native" else c.other
        ax.imshow(to_display(image, encoding), interpolation="nearest")
        ax.set_title(s.label, y=-0.16, color="white", fontsize=9)
    title = textwrap.fill(figure.title, width=max(30, 16 * cols))  # the figure's width, in characters
    fig.suptitle(f"{title}\n({which})", color="white", fontsize=8)
    fig.tight_layout()
    save_figure(fig, path, facecolor="black")


def write_figure_files(out: Path, figure: Figure, encoding: str) -> dict:
    """Composites and per-sphere images of a figure under ``out``; template data."""
    out.mkdir(parents=True, exist_ok=True)
    composite_png(out / f"{figure.key}-native.png", figure, "native", encoding)
    composite_png(out / f"{figure.key}-mitsuba.png", figure, "mitsuba", encoding)
    cells = []
    for s, c in zip(figure.spheres, figure.comparisons, strict=True):
        write_png(out / f"{s.name}-native.png", c.native, encoding)
        write_png(out / f"{s.name}-mitsuba.png", c.other, encoding)
        cells.append({"name": s.name, "label": s.label, "row": s.row, "col": s.col,
                      "passed": c.passed, "metrics": c.metrics, "checks": c.checks,
                      "native": f"{s.name}-native.png", "mitsuba": f"{s.name}-mitsuba.png"})
    rows, cols = figure.shape
    grid = [[None] * cols for _ in range(rows)]
    for cell in cells:
        grid[cell["row"]][cell["col"]] = cell
    data = {"key": figure.key, "title": figure.title, "note": NOTES.get(figure.key), "study": None,
            "baking": None,
            "passed": figure.passed,
            "grid": grid,
            "cells": cells, "native": f"{figure.key}-native.png",
            "mitsuba": f"{figure.key}-mitsuba.png"}
    if figure.study is not None:
        from phongref.report.shading_modes import MODES, error_plot_png, fitted_slope

        error_plot_png(out / f"{figure.key}-error.png", figure.study)
        data["study"] = {"plot": f"{figure.key}-error.png", "modes": MODES, "points": figure.study,
                         "slopes": {m: fitted_slope(figure.study, m) for m in MODES}}
    if figure.baking is not None:
        from phongref.report.baking import OUTLINE_PIXELS, error_map_png

        error_map_png(out / f"{figure.key}-error.png", *(c.native for c in figure.comparisons))
        data["baking"] = {"plot": f"{figure.key}-error.png", "study": figure.baking, "band": OUTLINE_PIXELS}
    data["whitted"] = None
    if figure.whitted is not None:
        from phongref.report.whitted import acceleration_plot_png, depth_plot_png, depth_strip_png

        depth_strip_png(out / f"{figure.key}-depths.png", figure.whitted)
        depth_plot_png(out / f"{figure.key}-rays.png", figure.whitted)
        acceleration_plot_png(out / f"{figure.key}-acceleration.png", figure.whitted.acceleration)
        from phongref.native.raytree import draw_tree, ray_tree

        x, y = figure.whitted.pixel
        draw_tree(ray_tree(figure.spheres[0].scene, x, y), out / f"{figure.key}-tree.png",
                  f"whitted_1980: the ray tree of pixel ({x}, {y})")
        data["whitted"] = {"strip": f"{figure.key}-depths.png", "plot": f"{figure.key}-rays.png",
                           "acceleration": f"{figure.key}-acceleration.png", "tree": f"{figure.key}-tree.png",
                           "study": figure.whitted}
    return data


def gallery_count(keys: list[str]) -> int:
    """How many spheres the figures ``keys`` hold (for progress bars)."""
    return sum(len(figure_spheres(k, 8, 1)) for k in keys)


def resolve_keys(which: str) -> list[str]:
    """``"all"`` or one figure key → the list of keys."""
    if which == "all":
        return list(FIGURES)
    if which not in FIGURES:
        raise PhongrefError(f"unknown gallery {which!r}; choose one of {', '.join(FIGURES)} or all")
    return [which]


def build_gallery(out: Path, keys: list[str], encoding: str, size: int, spp: int,
                  variant: str | None, advance: Callable[[str], None] | None = None) -> list[dict]:
    """Render figures ``keys`` into ``out``; return their template data."""
    return [write_figure_files(out, render_figure(k, size, spp, variant, advance), encoding)
            for k in keys]

