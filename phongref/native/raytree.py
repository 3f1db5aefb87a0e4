"""The ray tree of one camera sample (Whitted 1980): every ray, what it hit, what it carried and gave.

:func:`ray_tree` traces one ray at a time, depth first, with the same
functions as the wavefront tracer (:mod:`phongref.native.whitted`), and
records each node: its kind (camera, reflected, refracted), depth, the
object it hit (or the background), the coefficient it carries (the product
of kr / kt / Fresnel weights from the camera), its shadow rays (one per
light: seen or blocked) and its contribution to the pixel. The
contributions sum to the sample's Whitted radiance.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from phongref.native.camera import primary_rays
from phongref.native.lights import shadow_origins
from phongref.native.materials import ShadingTables
from phongref.native.shading import shade
from phongref.native.shapes import Geometry
from phongref.native.whitted import optics, reflection_weights
from phongref.scene import Scene

__all__ = ["RayNode", "ray_tree", "format_tree", "draw_tree"]

f32 = np.float32


@dataclass
class RayNode:
    """One ray of the tree."""

    kind: str  # "camera", "reflected", "refracted"
    depth: int
    origin: tuple[float, float, float]
    direction: tuple[float, float, float]
    weight: tuple[float, float, float]  # the coefficient the ray carries to the pixel
    hit: str  # "object 2 (sphere, material glass)", "background", "not traced (max_depth)"
    t: float | None
    shadows: list[str] = field(default_factory=list)  # per light: "light 0: seen" / "blocked" / "faces away"
    contribution: tuple[float, float, float] = (0.0, 0.0, 0.0)
    children: list[RayNode] = field(default_factory=list)

    def total(self) -> np.ndarray:
        """The contribution of this ray and all below it."""
        return np.asarray(self.contribution) + sum((c.total() for c in self.children), np.zeros(3))


def _describe(scene: Scene, i: int) -> str:
    obj = scene.objects[i]
    return f"object {i} ({obj.type}, material {obj.material})"


def ray_tree(scene: Scene, x: int, y: int) -> RayNode:
    """The ray tree of pixel (x, y)'s centre sample (column x, row y from the top)."""
    from phongref.errors import PhongrefError

    r = scene.render
    if not (0 <= x < r.width and 0 <= y < r.height):
        raise PhongrefError(f"--pixel {x} {y}: outside the {r.width}x{r.height} image")
    from phongref.scene import MeshObject

    baked = [i for i, o in enumerate(scene.objects) if isinstance(o, MeshObject) and o.shading != "phong"]
    if baked:
        mode = scene.objects[baked[0]].shading
        raise PhongrefError(f"{scene.source}: objects[{baked[0]}].shading: a {mode} mesh takes values "
                            "evaluated at fixed points, not at the ray's hit; the ray tree follows the "
                            "Phong-shaded model only (use shading = \"phong\")")
    geometry, tables = Geometry(scene), ShadingTables.from_scene(scene)
    origin, d = primary_rays(scene.camera, r.width, r.height, 1, slice(y, y + 1), slice(x, x + 1))
    o = np.broadcast_to(np.asarray(origin, f32), d.shape).copy()
    ior, kr, kt, fresnel = optics(scene)
    whitted = r.integrator == "whitted"

    def trace(o, d, w, kind, depth) -> RayNode:
        node = RayNode(kind, depth, tuple(map(float, o[0])), tuple(map(float, d[0])), tuple(map(float, w)),
                       "", None)
        if whitted and depth > r.max_depth:
            node.hit = "not traced (beyond max_depth): the background"
            node.contribution = tuple(map(float, w * np.asarray(r.background)))
            return node
        idx, hits = geometry.trace(o, d, want_uv=tables.needs_uv)
        if not idx.size:
            node.hit = "background"
            node.contribution = tuple(map(float, w * np.asarray(r.background)))
            return node
        i = int(hits.obj[0])
        node.hit, node.t = _describe(scene, i), float(hits.t[0])
        seen = np.zeros((1, len(scene.lights)), bool)
        local = shade(hits, scene, tables, geometry, seen)[0]
        node.contribution = tuple(map(float, w * local))
        for j in range(len(scene.lights)):
            node.shadows.append(f"light {j}: {'seen' if seen[0, j] else 'blocked or behind'}")
        if not whitted:
            return node
        R, wr, T, wt = reflection_weights(hits, d, ior, kr, kt, fresnel)
        for direction, weight, child in ((R, wr, "reflected"), (T, wt, "refracted")):
            cw = w * weight[0]
            if cw.max() > 0 and cw.max() >= f32(r.min_weight):
                co = shadow_origins(hits.p, hits.ng, direction)
                node.children.append(trace(co, direction, cw, child, depth + 1))
        return node

    return trace(o, d, np.ones(3, f32), "camera", 0)


def format_tree(node: RayNode, indent: str = "") -> str:
    """The tree as indented text, one ray per line, with what each gave."""
    c = node.contribution
    w = node.weight
    line = (f"{indent}{node.kind} ray (depth {node.depth}, carries {w[0]:.4g} {w[1]:.4g} {w[2]:.4g}): "
            f"{node.hit}" + (f" at t = {node.t:.5g}" if node.t is not None else "")
            + f" → gives {c[0]:.5g} {c[1]:.5g} {c[2]:.5g}")
    lines = [line] + [f"{indent}    shadow ray to {s}" for s in node.shadows]
    lines += [format_tree(ch, indent + "    ") for ch in node.children]
    return "\n".join(lines)


#: Edge colours by ray kind.
_COLOURS = {"camera": "#444444", "reflected": "#1f77b4", "refracted": "#2ca02c"}


def draw_tree(node: RayNode, path, title: str = "") -> None:
    """Draw the tree (``.svg`` or ``.png`` by the suffix): one box per ray, depth downwards.

    Each box names what the ray hit and what it gave (the channels' mean);
    edges are coloured by kind (reflected blue, refracted green), dashed
    where a ray was not traced (beyond max_depth); each hit's shadow rays
    are listed in its box (✓ seen, ✗ blocked or behind).
    """
    from pathlib import Path

    import matplotlib

    from phongref.errors import PhongrefError
    from phongref.image import pyplot, save_figure

    plt = pyplot()
    matplotlib.rcParams["svg.fonttype"] = "none"  # text stays text in an SVG (searchable, selectable)

    path = Path(path)
    fmt = path.suffix.lower().lstrip(".")
    if fmt not in ("svg", "png"):
        raise PhongrefError(f"{path}: the tree is drawn as .svg or .png")
    # Leaves left to right, parents centred over their children.
    positions: dict[int, tuple[float, int]] = {}
    order: list[RayNode] = []
    leaf = [0]

    def place(n: RayNode) -> float:
        order.append(n)
        if not n.children:
            x = float(leaf[0])
            leaf[0] += 1
        else:
            xs = [place(c) for c in n.children]
            x = sum(xs) / len(xs)
        positions[id(n)] = (x, n.depth)
        return x

    place(node)
    width = max(leaf[0], 1)
    depth = max(n.depth for n in order) + 1
    fig, ax = plt.subplots(figsize=(min(1.5 * width + 1, 32), 1.3 * depth + 1))
    for n in order:
        x, y = positions[id(n)]
        for c in n.children:
            cx, cy = positions[id(c)]
            ax.plot([x, cx], [-y, -cy], color=_COLOURS.get(c.kind, "k"),
                    linestyle="--" if c.hit.startswith("not traced") else "-", linewidth=1.2, zorder=1)
        hit = n.hit.split(" (")[0] if n.hit.startswith("object") else n.hit.split(":")[0]
        gave = sum(n.contribution) / 3
        shadows = " ".join(("✓" if s.endswith("seen") else "✗") for s in n.shadows)
        text = f"{n.kind}\n{hit}\ncarries {sum(n.weight) / 3:.3g}\ngives {gave:.3g}" + (f"\nlights {shadows}"
                                                                                         if shadows else "")
        ax.text(x, -y, text, ha="center", va="center", fontsize=6, zorder=2,
                bbox={"boxstyle": "round", "facecolor": "white", "edgecolor": _COLOURS.get(n.kind, "k")})
    ax.set_xlim(-0.7, width - 0.3)
    ax.set_ylim(-depth + 0.4, 0.6)
    ax.axis("off")
    if title:
        ax.set_title(title, fontsize=8)
    fig.tight_layout()
    save_figure(fig, path, fmt=fmt, dpi=110)
