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
from phongref.native.whitted import WhittedStats, optics, reflection_weights, trace_whitted
from phongref.scene import Scene

__all__ = ["RayNode", "ray_tree", "format_tree", "draw_tree", "MAX_SHOWN_RAYS", "MAX_DRAWN_RAYS"]

f32 = np.float32
#: The most rays :func:`ray_tree` builds (and so prints): about a second of tracing, one ray at a time.
MAX_SHOWN_RAYS = 1000
#: The most rays :func:`draw_tree` draws: more boxes than this overlap on the widest page.
MAX_DRAWN_RAYS = 127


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
    #: On the root of a tree cut at ``max_rays``: how many rays below are not shown, and what they give.
    omitted: int = 0
    omitted_contribution: tuple[float, float, float] = (0.0, 0.0, 0.0)

    def total(self) -> np.ndarray:
        """The contribution of this ray and all below it (the rays not shown included)."""
        return (np.asarray(self.contribution) + np.asarray(self.omitted_contribution)
                + sum((c.total() for c in self.children), np.zeros(3)))

    def size(self) -> int:
        """How many rays the tree holds, the ones not shown included."""
        return 1 + self.omitted + sum(c.size() for c in self.children)


def _describe(scene: Scene, i: int) -> str:
    obj = scene.objects[i]
    return f"object {i} ({obj.type}, material {obj.material})"


def ray_tree(scene: Scene, x: int, y: int, max_rays: int = MAX_SHOWN_RAYS) -> RayNode:
    """The ray tree of pixel (x, y)'s centre sample (column x, row y from the top).

    The tree is built breadth first, at most ``max_rays`` rays: the root of a
    larger one says how many rays are not shown (:attr:`RayNode.omitted`) and
    what they give. The whole tree is first counted by the wavefront tracer,
    which refuses one past its budget
    (:func:`~phongref.native.whitted.check_ray_tree`, naming
    ``render.max_depth`` and ``render.min_weight``).
    """
    from collections import deque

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

    if whitted:  # count the whole tree first, fast: refused past the budget, before anything is printed
        stats = WhittedStats()
        radiance, _ = trace_whitted(scene, geometry, tables, o, d, stats=stats)

    def trace(o, d, w, kind, depth) -> tuple[RayNode, list]:
        """The node of one ray, and its children still to trace: ``(o, d, w, kind, depth)`` each."""
        node = RayNode(kind, depth, tuple(map(float, o[0])), tuple(map(float, d[0])), tuple(map(float, w)),
                       "", None)
        if whitted and depth > r.max_depth:
            node.hit = "not traced (beyond max_depth): the background"
            node.contribution = tuple(map(float, w * np.asarray(r.background)))
            return node, []
        idx, hits = geometry.trace(o, d, want_uv=tables.needs_uv)
        if not idx.size:
            node.hit = "background"
            node.contribution = tuple(map(float, w * np.asarray(r.background)))
            return node, []
        i = int(hits.obj[0])
        node.hit, node.t = _describe(scene, i), float(hits.t[0])
        seen = np.zeros((1, len(scene.lights)), bool)
        local = shade(hits, scene, tables, geometry, seen)[0]
        node.contribution = tuple(map(float, w * local))
        for j in range(len(scene.lights)):
            node.shadows.append(f"light {j}: {'seen' if seen[0, j] else 'blocked or behind'}")
        if not whitted:
            return node, []
        R, wr, T, wt = reflection_weights(hits, d, ior, kr, kt, fresnel)
        children = []
        for direction, weight, child in ((R, wr, "reflected"), (T, wt, "refracted")):
            cw = w * weight[0]
            if cw.max() > 0 and cw.max() >= f32(r.min_weight):
                co = shadow_origins(hits.p, hits.ng, direction)
                children.append((co, direction, cw, child, depth + 1))
        return node, children

    # Breadth first, so that a tree cut at max_rays shows its first depths whole; each parent's
    # children are met in order (reflected, refracted), as depth first.
    root, pending = trace(o, d, np.ones(3, f32), "camera", 0)
    built = 1
    queue = deque((root, child) for child in pending)
    while queue and built < max_rays:
        parent, child = queue.popleft()
        node, pending = trace(*child)
        parent.children.append(node)
        built += 1
        queue.extend((node, grandchild) for grandchild in pending)
    if queue:
        root.omitted = max(stats.tree_rays - built, len(queue))
        root.omitted_contribution = tuple(map(float, radiance[0].astype(np.float64) - root.total()))
    return root


def format_tree(node: RayNode, indent: str = "") -> str:
    """The tree as indented text, one ray per line, with what each gave."""
    c = node.contribution
    w = node.weight
    line = (f"{indent}{node.kind} ray (depth {node.depth}, carries {w[0]:.4g} {w[1]:.4g} {w[2]:.4g}): "
            f"{node.hit}" + (f" at t = {node.t:.5g}" if node.t is not None else "")
            + f" → gives {c[0]:.5g} {c[1]:.5g} {c[2]:.5g}")
    lines = [line] + [f"{indent}    shadow ray to {s}" for s in node.shadows]
    lines += [format_tree(ch, indent + "    ") for ch in node.children]
    if node.omitted:
        lines.append(f"{indent}{_omitted(node)}")
    return "\n".join(lines)


def _pruned(root: RayNode, max_rays: int) -> RayNode:
    """A copy of the tree cut to its first ``max_rays`` rays breadth first; the root counts the rest."""
    from collections import deque
    from dataclasses import replace

    if root.size() <= max_rays:
        return root
    top = replace(root, children=[])
    queue = deque((top, child) for child in root.children)
    kept = 1
    while queue and kept < max_rays:
        parent, child = queue.popleft()
        copy = replace(child, children=[], omitted=0, omitted_contribution=(0.0, 0.0, 0.0))
        parent.children.append(copy)
        kept += 1
        queue.extend((copy, grandchild) for grandchild in child.children)
    top.omitted = root.size() - kept
    top.omitted_contribution = tuple(map(float, root.total() - replace(top, omitted_contribution=(0.0,) * 3)
                                         .total()))
    return top


def _omitted(node: RayNode) -> str:
    """``"… 1 234 567 more rays not shown (they give …)"``."""
    c = node.omitted_contribution
    return (f"… {node.omitted:,} more rays not shown".replace(",", " ")
            + f" (they give {c[0]:.5g} {c[1]:.5g} {c[2]:.5g})")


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
    node = _pruned(node, MAX_DRAWN_RAYS)
    if node.omitted:
        title = f"{title}\n{_omitted(node)}" if title else _omitted(node)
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
