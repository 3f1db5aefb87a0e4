"""The problems of interpolated shading (Foley et al. §16.2.4–16.2.6), rendered and measured.

Seven demos, each built on a ``problem_*`` setup (or a small family made
from it): the images that show the problem, a plot, and the number that
states its size, next to a renderer or a mode in which it does not occur.
A demo is not a failure: the difference it shows is the artefact. What
must hold still holds and is checked on the page (the perspective-correct
rasterizer equals Mitsuba, label-aware; the fix of a problem removes it).

Renderers: ``ray`` is the native ray caster (its Gouraud interpolation is
perspective-correct, as Mitsuba's), ``screen`` and ``perspective`` the
scanline rasterizer's two modes (:mod:`phongref.native.raster`).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from phongref import setups
from phongref.elementary import asin, cos, hypot, log, tan
from phongref.image import pyplot, save_figure, write_png
from phongref.linalg import norm, transform_vectors
from phongref.scene import PointLight, Scene, Sphere
from phongref.transforms import rotate

__all__ = ["Demo", "DEMOS", "build_problems", "luminance"]


@dataclass
class Demo:
    """One demo as the page shows it."""

    key: str
    title: str
    text: str
    images: list[tuple[str, np.ndarray]] = field(default_factory=list)
    plot: Callable | None = None  # draws on a matplotlib Axes (or two)
    plot_axes: int = 1
    numbers: list[tuple[str, str]] = field(default_factory=list)
    checks: list[tuple[str, bool, str]] = field(default_factory=list)

    @property
    def passed(self) -> bool:
        return all(ok for _, ok, _ in self.checks)


def luminance(image: np.ndarray) -> np.ndarray:
    """Relative luminance Y of linear sRGB / Rec. 709 values (colour-science)."""
    import colour

    return colour.RGB_luminance(image, colour.models.RGB_COLOURSPACE_sRGB.primaries,
                                colour.models.RGB_COLOURSPACE_sRGB.whitepoint)


def _render(scene: Scene, renderer: str = "ray") -> np.ndarray:
    from phongref.native import render

    return render(scene, raster=None if renderer == "ray" else renderer)


def _samples(scene: Scene, renderer: str = "ray"):
    from phongref.native import render_samples

    return render_samples(scene, raster=None if renderer == "ray" else renderer)


def _mesh(scene: Scene, **changes) -> Scene:
    """``scene`` with its first object (a mesh) changed."""
    objects = list(scene.objects)
    objects[0] = dataclasses.replace(objects[0], **changes)
    return dataclasses.replace(scene, objects=tuple(objects))


def _agrees_with_mitsuba(name: str, scene: Scene) -> tuple[str, bool, str]:
    """The check every demo keeps: the perspective-correct rasterizer equals Mitsuba, label-aware."""
    from phongref.compare import compare_samples
    from phongref.mitsuba.render import render_mitsuba_samples

    c = compare_samples(name, _samples(scene, "perspective"), render_mitsuba_samples(scene), scene=scene)
    detail = f"max_rel {c.metrics.max_rel:.2e}" + ("" if c.passed else "; " + "; ".join(
        x.describe() for x in c.failures))
    return ("perspective-correct rasterizer equals Mitsuba (label-aware)", c.passed, detail)


def _mitsuba(scene: Scene) -> np.ndarray:
    from phongref.mitsuba.render import render_mitsuba

    return render_mitsuba(scene)


# --------------------------------------------------------------------------- 1. Mach bands


def mach_bands() -> Demo:
    """Gouraud's intensity is continuous across an edge, its slope is not: the eye sees bands."""
    base = setups.load("problem_mach_bands")
    phong = _mesh(base, shading="phong")
    gouraud_s, phong_s = _samples(base), _samples(phong)
    row = gouraud_s.samples.shape[0] // 2
    lum = {m: luminance(s.samples[row]) for m, s in (("Gouraud", gouraud_s), ("Phong", phong_s))}
    # The polygon (quad) each sample of the row hit: an edge lies between two columns that differ.
    poly = base.objects[0].polygons
    prim = gouraud_s.labels[row, :, 1]
    on = prim >= 0
    quad = np.where(on, poly[np.maximum(prim, 0)], -1)
    edges = [c for c in range(2, len(quad) - 3)
             if quad[c] >= 0 and quad[c + 1] >= 0 and quad[c] != quad[c + 1]
             and len({quad[c - 2], quad[c - 1], quad[c]}) == 1
             and len({quad[c + 1], quad[c + 2], quad[c + 3]}) == 1]
    jumps = {}
    for m, y in lum.items():
        d = np.diff(y)
        # The slope just left and just right of the edge (one-sided, away from the edge sample).
        jumps[m] = [abs(float(d[c + 1] - d[c - 1])) for c in edges]
    gj, pj = float(np.mean(jumps["Gouraud"])), float(np.mean(jumps["Phong"]))

    def plot(axes):
        x = np.arange(len(lum["Gouraud"]))
        for m, style in (("Gouraud", "-"), ("Phong", "--")):
            axes[0].plot(x, lum[m], style, label=m)
            axes[1].plot(x[1:], np.diff(lum[m]), style, label=m)
        for ax in axes:
            for c in edges:
                ax.axvline(c + 0.5, color="0.8", linewidth=0.6, zorder=0)
        lit = np.flatnonzero(lum["Gouraud"] > 0)
        lo, hi = lit[0] + 3, lit[-1] - 3  # inside the outline: its steps would dwarf the bands
        axes[0].set_xlim(lo, hi)
        slopes = np.concatenate([np.diff(lum[m])[lo:hi] for m in lum])
        axes[1].set_ylim(slopes.min() - 0.002, slopes.max() + 0.002)
        axes[0].set_ylabel("luminance")
        axes[1].set_ylabel("slope (per sample)")
        axes[1].set_xlabel(f"column of the middle row ({row}); grey: polygon edges")
        axes[0].legend(fontsize=8)

    return Demo(
        "mach_bands", "Mach bands",
        "Gouraud shading interpolates intensities linearly across each facet, so the intensity is "
        "continuous across an edge but its slope jumps there; the visual system exaggerates a change of "
        "slope into light and dark bands (Mach banding, Foley §16.2.4). Phong shading interpolates the "
        "normal, and its slope changes far less at the edges.",
        images=[("Gouraud", gouraud_s.image), ("Phong", phong_s.image), ("Mitsuba, Gouraud", _mitsuba(base))],
        plot=plot, plot_axes=2,
        numbers=[("mean jump of the luminance slope at an edge, Gouraud", f"{gj:.4f} per sample"),
                 ("the same, Phong", f"{pj:.4f} per sample"),
                 ("edges measured on the middle row", str(len(edges)))],
        checks=[("Gouraud's slope jumps more than Phong's at the edges", gj > 3 * pj,
                 f"{gj:.4f} against {pj:.4f}"), _agrees_with_mitsuba("problem_mach_bands", base)])


# --------------------------------------------------------------------------- 2. highlights

HIGHLIGHT_ANGLES = np.linspace(-90.0, 90.0, 181)
HIGHLIGHT_FRAMES = (0.0, 8.0, 16.0, 24.0, 32.0, 40.0, 48.0)


def _light_at(scene: Scene, angle: float) -> Scene:
    """``scene`` with its point light turned by ``angle`` degrees about the y axis."""
    light = scene.lights[0]
    turned = transform_vectors(rotate((0.0, 1.0, 0.0), angle), np.asarray(light.position, float))
    moved = dataclasses.replace(light, position=tuple(map(float, turned)))
    return dataclasses.replace(scene, lights=(moved,))


def highlights() -> Demo:
    """The highlight inside a face: Gouraud misses it, and it pops as the light moves past vertices."""
    base = setups.load("problem_highlights").with_render(width=64, height=64, spp=4)
    phong = _mesh(base, shading="phong")
    analytic = Sphere(center=(0.0, 0.0, 0.0), radius=1.0, material="plastic")
    sphere = dataclasses.replace(base, objects=(analytic,))
    peaks = {"Gouraud": [], "Phong": [], "analytic sphere": []}
    frames = []
    for a in HIGHLIGHT_ANGLES:
        for label, s in (("Gouraud", base), ("Phong", phong), ("analytic sphere", sphere)):
            image = _render(_light_at(s, float(a)))
            peaks[label].append(float(luminance(image).max()))
            if label == "Gouraud" and float(a) in HIGHLIGHT_FRAMES:
                frames.append((f"Gouraud, light at {a:+.0f}°", image))
    g, p, t = (np.array(peaks[k]) for k in ("Gouraud", "Phong", "analytic sphere"))
    full = setups.load("problem_highlights")
    still_g, still_p = _render(full), _render(_mesh(full, shading="phong"))
    worst = float(np.max(t - g))

    def plot(axes):
        ax = axes[0]
        for k, style in (("analytic sphere", "k-"), ("Phong", "--"), ("Gouraud", "-")):
            ax.plot(HIGHLIGHT_ANGLES, peaks[k], style, label=k)
        ax.set_xlabel("light angle about the vertical axis (degrees)")
        ax.set_ylabel("peak luminance in the image")
        ax.legend(fontsize=8)

    return Demo(
        "highlights", "Lost and smeared highlights",
        "A highlight smaller than a facet and centred inside it is missed by Gouraud shading: the model is "
        "evaluated only at the vertices, none of which sees the highlight's peak, and what reaches them is "
        "smeared over their facets. As the light moves, the highlight vanishes between vertices and comes "
        "back only as it nears the next one (Foley §16.2.4): the Gouraud peak swings over a wide range "
        "while the analytic sphere's barely changes. Phong shading evaluates the model at every sample and "
        "follows the analytic sphere.",
        images=[("Gouraud", still_g), ("Phong", still_p), ("Mitsuba, Gouraud", _mitsuba(full))] + frames,
        plot=plot,
        numbers=[("largest loss of the peak, Gouraud against the analytic sphere",
                  f"{worst:.3f} (of a peak of {t.max():.3f})"),
                 ("range of the Gouraud peak over the sweep", f"{g.min():.3f} – {g.max():.3f}"),
                 ("the same, analytic sphere", f"{t.min():.3f} – {t.max():.3f}"),
                 ("largest difference, Phong against the analytic sphere",
                  f"{float(np.max(np.abs(t - p))):.3f}")],
        checks=[("Gouraud loses the highlight", worst > 0.1, f"{worst:.3f}"),
                ("Phong keeps it within 0.1", float(np.max(np.abs(t - p))) < 0.1,
                 f"{float(np.max(np.abs(t - p))):.3f}"),
                _agrees_with_mitsuba("problem_highlights", full)])


# --------------------------------------------------------------------------- 3. silhouette

SILHOUETTE_TESSELLATIONS = ((6, 8), (12, 16), (24, 32), (48, 64), (96, 128))


def silhouette() -> Demo:
    """The outline of a tessellated sphere against the analytic one, in pixels, against the triangle count."""
    base = setups.load("problem_silhouette")
    r = base.render
    k = r.strata
    radius = 1.2
    dist = float(norm(np.asarray(base.camera.origin, float)))
    # The analytic outline: a circle on the film, of angular radius asin(radius/dist) about the axis.
    half = float(tan(math.radians(base.camera.fov) / 2))
    outline = float(tan(asin(radius / dist))) / half * (r.width * k) / 2  # in samples
    rows, cols = np.mgrid[0:r.height * k, 0:r.width * k]
    rho = hypot(cols + 0.5 - r.width * k / 2, rows + 0.5 - r.height * k / 2)
    inside = rho <= outline
    points, images = [], []
    for rings, segments in SILHOUETTE_TESSELLATIONS:
        s = _tessellated(base, rings, segments)
        out = _samples(s)
        hit = out.labels[..., 0] == 0
        wrong = hit ^ inside
        worst = float(np.abs(rho[wrong] - outline).max() / k) if wrong.any() else 0.0
        points.append((int(s.objects[0].faces.shape[0]), worst, segments))
        if segments <= 32:
            images.append((f"{segments}×{rings} ({s.objects[0].faces.shape[0]} triangles)", out.image))
    n = np.array([p[0] for p in points], float)
    err = np.array([p[1] for p in points])
    slope = float(np.polyfit(log(n[1:]), log(err[1:]), 1)[0])
    # A polygon of `segments` sides inscribed in the outline circle misses it by R(1 - cos(π/segments)).
    sagitta = [outline / k * (1 - float(cos(math.pi / p[2]))) for p in points]

    def plot(axes):
        ax = axes[0]
        ax.loglog(n, err, "o-", label=f"measured (slope {slope:.2f})")
        ax.loglog(n, sagitta, "k:", label="R·(1 − cos π/segments)")
        ax.set_xlabel("triangles N")
        ax.set_ylabel("largest outline error (pixels)")
        ax.legend(fontsize=8)

    return Demo(
        "silhouette", "Polygonal silhouette",
        "Interpolated shading makes the inside of a mesh look curved, but nothing changes its outline: "
        "a tessellated sphere keeps the silhouette of a polygon (Foley §16.2.6). The largest distance "
        "between the mesh's outline and the analytic sphere's, found on the sample grid, falls like the "
        "sagitta of the polygon's edges, R(1 − cos π/segments) ∝ 1/N.",
        images=images, plot=plot,
        numbers=[(f"{p[2]}×{p[2] * 3 // 4} quads, {p[0]} triangles", f"{p[1]:.2f} px") for p in points]
        + [("slope of log error against log N", f"{slope:.2f}")],
        checks=[("the outline error falls as the mesh is refined", bool(np.all(np.diff(err) <= 0)),
                 ", ".join(f"{e:.2f}" for e in err)), _agrees_with_mitsuba("problem_silhouette", base)])


def _tessellated(base: Scene, rings: int, segments: int) -> Scene:
    from phongref.scene import meshes

    mesh = meshes.uv_sphere(rings, segments, 1.2)
    rx = rotate((1.0, 0.0, 0.0), -90.0)[:3, :3]
    vertices = transform_vectors(rx, mesh.vertices.astype(float)).astype(np.float32)
    normals = transform_vectors(rx, mesh.normals.astype(float)).astype(np.float32)
    return _mesh(base, vertices=vertices, faces=mesh.faces, normals=normals, uvs=mesh.uvs,
                 polygons=mesh.polygons, source=mesh.source)


# --------------------------------------------------------------------------- 4. perspective


def perspective() -> Demo:
    """Screen-space against perspective-correct interpolation on a receding strip."""
    s = setups.load("problem_perspective")
    screen, correct, mitsuba = _render(s, "screen"), _render(s, "perspective"), _mitsuba(s)
    diff = np.abs(screen - correct).max(axis=-1)
    col = s.render.width // 2
    worst = float(diff.max())

    def plot(axes):
        ax = axes[0]
        rows = np.arange(s.render.height)
        for label, img, style in (("screen space", screen, "-"), ("perspective-correct", correct, "--"),
                                  ("Mitsuba", mitsuba, ":")):
            ax.plot(rows, luminance(img[:, col]), style, label=label)
        ax.set_xlabel(f"row (top: far end), column {col}")
        ax.set_ylabel("luminance")
        ax.legend(fontsize=8)

    return Demo(
        "perspective", "Perspective distortion",
        "Scanline Gouraud shading interpolates along edges and spans in screen space; on a surface that "
        "recedes, equal steps on the screen are not equal steps on the surface, so the intensities slide "
        "towards the near end (Foley §16.2.6). Interpolation with perspective-correct (3-D) barycentrics, "
        "as the ray caster and Mitsuba do, has no such error.",
        images=[("screen-space scanline", screen), ("perspective-correct", correct), ("Mitsuba", mitsuba),
                ("|screen − perspective|", np.repeat((diff / max(worst, 1e-12))[..., None], 3, axis=-1))],
        plot=plot,
        numbers=[("largest difference, screen space against perspective-correct", f"{worst:.3f}"),
                 ("largest difference, perspective-correct against Mitsuba",
                  f"{float(np.abs(correct - mitsuba).max()):.2e}")],
        checks=[("screen-space interpolation visibly distorts", worst > 0.05, f"{worst:.3f}"),
                _agrees_with_mitsuba("problem_perspective", s)])


# --------------------------------------------------------------------------- 5. orientation

ORIENTATION_ANGLES = np.arange(0.0, 91.0, 5.0)


def _turned(scene: Scene, angle: float, quads: bool) -> Scene:
    """The square and its light turned together about the view axis (so its vertices keep their light)."""
    m = rotate((0.0, 0.0, 1.0), angle)[:3, :3]
    obj = scene.objects[0]
    light = scene.lights[0]
    turned = transform_vectors(m, obj.vertices.astype(float)).astype(np.float32)
    obj = dataclasses.replace(obj, vertices=turned,
                              normals=transform_vectors(m, obj.normals.astype(float)).astype(np.float32),
                              polygons=obj.polygons if quads else None)
    pos = tuple(map(float, transform_vectors(m, np.asarray(light.position, float))))
    assert isinstance(light, PointLight)
    return dataclasses.replace(scene, objects=(obj,), lights=(dataclasses.replace(light, position=pos),))


def orientation() -> Demo:
    """A quad scan-converted whole changes with its orientation on the screen; two triangles do not."""
    s = setups.load("problem_orientation")
    centre = (s.render.height // 2, s.render.width // 2)
    values = {"quad (scanline)": [], "two triangles": []}
    frames = []
    for a in ORIENTATION_ANGLES:
        for label, quads in (("quad (scanline)", True), ("two triangles", False)):
            image = _render(_turned(s, float(a), quads), "screen")
            values[label].append(float(luminance(image[centre])))
            if quads and a in (0.0, 30.0, 45.0, 60.0, 90.0):
                frames.append((f"quad at {a:.0f}°", image))
    q, t = np.array(values["quad (scanline)"]), np.array(values["two triangles"])

    def plot(axes):
        ax = axes[0]
        ax.plot(ORIENTATION_ANGLES, q, "o-", label="quad, scanline interpolation")
        ax.plot(ORIENTATION_ANGLES, t, "s--", label="two triangles")
        ax.set_xlabel("rotation in the image plane (degrees)")
        ax.set_ylabel("luminance at the centre")
        ax.legend(fontsize=8)

    return Demo(
        "orientation", "Orientation dependence",
        "Interpolating along scanlines makes the result depend on how a polygon lies on the screen: the "
        "same square, lit the same way, takes a different colour at its centre as it turns (Foley "
        "§16.2.6), because the pair of edges a scanline meets changes with the angle. Split into triangles, "
        "each interpolated linearly (barycentric), it does not: a linear function is the same whichever way "
        "it is scanned.",
        images=frames, plot=plot,
        numbers=[("range of the centre's luminance over 0–90°, quad", f"{q.max() - q.min():.3f}"),
                 ("the same, two triangles", f"{t.max() - t.min():.2e}")],
        checks=[("the quad's centre changes with the angle", q.max() - q.min() > 0.02,
                 f"{q.max() - q.min():.3f}"),
                ("the triangles' centre does not", t.max() - t.min() < 1e-5, f"{t.max() - t.min():.2e}")])


# --------------------------------------------------------------------------- 6. T-junction


def _edge_position(scene: Scene) -> float:
    """Where the T-junction's edge x = 1 crosses the image, in pixel columns."""
    from phongref.native.raster import project

    X, _, _ = project(scene, np.array([[1.0, 1.0, 0.0]]))
    return float(X[0] / scene.render.strata)


def _edge_jump(image: np.ndarray, scene: Scene) -> float:
    """The largest jump of luminance across the edge x = 1, each side extrapolated to it linearly.

    The pixel the edge crosses is left out; two whole pixels on each side give
    each side's value and slope at the edge.
    """
    x = _edge_position(scene)
    e = int(math.floor(x))
    y = luminance(image)
    left = y[:, e - 1] + (y[:, e - 1] - y[:, e - 2]) * (x - (e - 0.5))
    right = y[:, e + 1] - (y[:, e + 2] - y[:, e + 1]) * ((e + 1.5) - x)
    lit = y[:, e - 2] > 0
    return float(np.abs(left - right)[lit].max())


def t_junction() -> Demo:
    """The shading jumps along an edge that passes through a vertex it does not hold."""
    s = setups.load("problem_t_junction")
    path = Path(str(s.objects[0].source))
    fixed_path = path.with_name("t_junction_fixed.obj")
    from phongref.scene import meshes

    fixed_mesh = meshes.load_mesh(fixed_path)
    fixed = _mesh(s, vertices=fixed_mesh.vertices, faces=fixed_mesh.faces, normals=fixed_mesh.normals,
                  uvs=fixed_mesh.uvs, polygons=fixed_mesh.polygons, source=str(fixed_path))
    broken, mended = _render(s), _render(fixed)
    jb, jf = _edge_jump(broken, s), _edge_jump(mended, fixed)

    def plot(axes):
        ax = axes[0]
        col = int(math.floor(_edge_position(s)))
        rows = np.arange(broken.shape[0])
        ax.plot(rows, luminance(broken[:, col - 1]), "-", label="T-junction, left of the edge")
        ax.plot(rows, luminance(broken[:, col + 1]), "--", label="T-junction, right of the edge")
        ax.plot(rows, luminance(mended[:, col - 1]), ":", label="vertex shared, left")
        ax.set_xlabel("row")
        ax.set_ylabel("luminance")
        ax.legend(fontsize=8)

    return Demo(
        "t_junction", "Shared vertices: the T-junction",
        "Where a vertex of two small polygons lies on the edge of a large one without being its corner (a "
        "T-junction), the large polygon interpolates along that edge between its own two corners and never "
        "sees the middle vertex, while the small ones use it: the shading is discontinuous along the edge "
        "(Foley §16.2.6). Sharing the vertex, the large polygon made a pentagon, removes the jump. Here a "
        "light just above the middle vertex makes it much brighter than the edge's ends.",
        images=[("T-junction (Gouraud, ray caster)", broken), ("T-junction, scanline", _render(s, "screen")),
                ("vertex shared", mended), ("Mitsuba, T-junction", _mitsuba(s))],
        plot=plot,
        numbers=[("largest jump of luminance across the edge, T-junction", f"{jb:.3f}"),
                 ("the same, vertex shared", f"{jf:.3f}")],
        checks=[("the T-junction shows a jump", jb > 0.05, f"{jb:.3f}"),
                ("sharing the vertex removes it", jf < 0.2 * jb, f"{jf:.3f} against {jb:.3f}"),
                _agrees_with_mitsuba("problem_t_junction", s)])


# --------------------------------------------------------------------------- 7. vertex normals


def _contrast(image: np.ndarray) -> float:
    """Michelson contrast of the middle row's luminance over the sheet's inner half."""
    y = luminance(image[image.shape[0] // 2])
    lit = np.flatnonzero(y > 0)
    inner = y[lit[len(lit) // 4]:lit[3 * len(lit) // 4]]
    return float((inner.max() - inner.min()) / (inner.max() + inner.min()))


def vertex_normals() -> Demo:
    """A corrugated sheet whose averaged vertex normals are all parallel shades as a flat plane."""
    s = setups.load("problem_vertex_normals")
    split_path = Path(str(s.objects[0].source)).with_name("corrugated_split.obj")
    from phongref.scene import meshes

    m = meshes.load_mesh(split_path)
    split = _mesh(s, vertices=m.vertices, faces=m.faces, normals=m.normals, uvs=m.uvs, polygons=m.polygons,
                  source=str(split_path), shading="phong")
    cases = [("averaged normals, Gouraud", s), ("averaged normals, Phong", _mesh(s, shading="phong")),
             ("flat shading (face normals)", _mesh(s, shading="flat")), ("split normals, Phong", split)]
    images = [(label, _render(c)) for label, c in cases]
    contrast = {label: _contrast(img) for label, img in images}

    def plot(axes):
        ax = axes[0]
        for label, img in images:
            ax.plot(luminance(img[img.shape[0] // 2]), label=label)
        ax.set_xlabel("column of the middle row")
        ax.set_ylabel("luminance")
        ax.legend(fontsize=7)

    averaged = contrast["averaged normals, Gouraud"]
    restored = min(contrast["flat shading (face normals)"], contrast["split normals, Phong"])
    return Demo(
        "vertex_normals", "Unrepresentative vertex normals",
        "A vertex normal averaged from the faces around it can misrepresent the surface: on a corrugated "
        "sheet every inner vertex's normal points straight up, so Gouraud and Phong shading both light it "
        "as a flat plane (Foley §16.2.6, Fig. 16.21). Face normals (flat shading) or split vertices, each "
        "strip with its own normals, restore the corrugation.",
        images=images + [("Mitsuba, averaged normals", _mitsuba(s))], plot=plot,
        numbers=[(f"contrast of the corrugation, {label}", f"{v:.3f}") for label, v in contrast.items()],
        checks=[("averaged normals flatten the corrugation", averaged < 0.2 * restored,
                 f"{averaged:.3f} against {restored:.3f}"),
                _agrees_with_mitsuba("problem_vertex_normals", s)])


#: The demos in the order of the page.
DEMOS: dict[str, Callable[[], Demo]] = {
    "mach_bands": mach_bands, "highlights": highlights, "silhouette": silhouette, "perspective": perspective,
    "orientation": orientation, "t_junction": t_junction, "vertex_normals": vertex_normals,
}


def _plot_png(path: Path, demo: Demo) -> None:
    plt = pyplot()

    fig, axes = plt.subplots(demo.plot_axes, 1, figsize=(6.4, 2.6 * demo.plot_axes + 0.6), squeeze=False,
                             sharex=True)
    demo.plot([ax for ax in axes[:, 0]])
    for ax in axes[:, 0]:
        ax.grid(True, linewidth=0.3)
    fig.suptitle(demo.title, fontsize=10)
    fig.tight_layout()
    save_figure(fig, path)


def build_problems(out: Path, keys: list[str] | None = None,
                   advance: Callable[[str], None] | None = None) -> list[dict]:
    """Run the demos ``keys`` (default all), write their images and plots under ``out``; template data."""
    out.mkdir(parents=True, exist_ok=True)
    pages = []
    for key in keys or list(DEMOS):
        demo = DEMOS[key]()
        images = []
        for i, (label, image) in enumerate(demo.images):
            name = f"{key}-{i}.png"
            write_png(out / name, image)
            images.append({"label": label, "file": name})
        plot = None
        if demo.plot is not None:
            plot = f"{key}-plot.png"
            _plot_png(out / plot, demo)
        pages.append({"key": key, "title": demo.title, "text": demo.text, "images": images, "plot": plot,
                      "numbers": demo.numbers, "checks": demo.checks, "passed": demo.passed})
        if advance:
            advance(key)
    return pages
