"""The Whitted figure: one scene's render split by depth, its ray counts per depth, and one pixel's ray tree.

:func:`whitted_study` renders the scene natively depth by depth
(:func:`phongref.native.whitted.render_by_depth`: the images sum to the
render), counts the live rays, hits and ray–object tests of each depth, and
prints the ray tree of one pixel (:mod:`phongref.native.raytree`) — the
tree of the lecture's slides for a pixel that sees glass over the
checkerboard.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from phongref.elementary import pow as epow
from phongref.image import pyplot, save_figure, to_display
from phongref.scene import Scene

__all__ = ["SETUP", "PIXEL", "WhittedStudy", "whitted_study", "depth_strip_png", "depth_plot_png",
           "OBJECT_COUNTS", "AccelerationRow", "icosahedra", "acceleration_study", "acceleration_plot_png",
           "KindRow", "tests_by_kind"]

#: The figure's scene, and the pixel (at 128 × 96) whose tree it prints: inside the hollow glass ball.
SETUP = "whitted_1980"
PIXEL = (88, 38)


@dataclass
class WhittedStudy:
    """The per-depth images and counts, and one pixel's tree as text."""

    images: np.ndarray  # (max_depth + 2, H, W, 3)
    rays: list[int]
    hits: list[int]
    tests: list[int]
    shadow_tests: list[int]
    pixel: tuple[int, int]
    tree: str
    sum_error: float  # max |Σ depth images − render| over the render's maximum
    acceleration: list | None = None  # AccelerationRow per object count
    by_kind: list | None = None  # KindRow per object count and kind of ray


def whitted_study(scene: Scene, pixel: tuple[int, int]) -> WhittedStudy:
    """Render ``scene`` by depth, count its rays, and trace the tree of ``pixel`` (scaled to the size)."""
    from phongref.native import render
    from phongref.native.raytree import format_tree, ray_tree
    from phongref.native.whitted import render_by_depth

    images, stats = render_by_depth(scene)
    full = render(scene)
    r = scene.render
    x = min(r.width - 1, pixel[0] * r.width // 128)
    y = min(r.height - 1, pixel[1] * r.height // 96)
    tree = format_tree(ray_tree(scene, x, y))
    err = float(np.abs(images.sum(axis=0) - full).max() / max(float(full.max()), 1e-30))
    return WhittedStudy(images, stats.rays, stats.hits, stats.tests, stats.shadow_tests, (x, y), tree, err,
                        acceleration_study(), tests_by_kind((25, 625)))


def depth_strip_png(path: Path, study: WhittedStudy, encoding: str = "srgb") -> None:
    """The depth images side by side, each scaled to the whole render's range (sRGB display)."""
    plt = pyplot()

    n = len(study.images)
    fig, axes = plt.subplots(1, n, figsize=(2.0 * n, 1.9), facecolor="black", squeeze=False)
    for k, ax in enumerate(axes[0]):
        ax.imshow(to_display(study.images[k], encoding), interpolation="nearest")
        ax.axis("off")
        label = f"depth {k}" if k < n - 1 else "beyond max_depth"
        ax.set_title(label, color="white", fontsize=8)
    fig.tight_layout()
    save_figure(fig, path, facecolor="black")


def depth_plot_png(path: Path, study: WhittedStudy) -> None:
    """Live rays, hits and ray–object tests per depth (log scale)."""
    plt = pyplot()

    depth = np.arange(len(study.rays))
    fig, ax = plt.subplots(figsize=(5.5, 3.2))
    ax.semilogy(depth, study.rays, "o-", label="live rays (nearest hit)")
    ax.semilogy(depth, np.maximum(study.hits, 1), "s-", label="hits")
    ax.semilogy(depth, study.tests, "^--", label="ray–object tests (nearest hit)")
    ax.semilogy(depth, np.maximum(study.shadow_tests, 1), "v--", label="ray–object tests (shadow rays)")
    ax.set_xlabel("depth")
    ax.set_ylabel("count")
    ax.set_xticks(depth)
    ax.legend(fontsize=7)
    ax.grid(True, which="both", alpha=0.3)
    fig.tight_layout()
    save_figure(fig, path)


#: Object counts of the acceleration study: icosahedra of 20 triangles, 20 to 100 000 triangles.
OBJECT_COUNTS = (1, 5, 25, 125, 625, 5000)


@dataclass(frozen=True)
class AccelerationRow:
    """Tests per ray of the three methods for one scene of ``objects`` icosahedra."""

    objects: int
    triangles: int
    brute_force: float
    culling: float
    bvh: float
    bvh_boxes: float
    bvh_triangles: float


def icosahedra(n: int, seed: int = 1) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``n`` small icosahedra at random in a 8 × 6 × 4 box (sized so the cloud stays about as dense):
    vertices, faces, and the object of each face."""
    from phongref.scene import meshes

    ico = meshes.icosphere(0)
    rng = np.random.default_rng(seed)
    centres = rng.uniform(-1, 1, (n, 3)) * [4.0, 3.0, 2.0]
    size = 0.35 / float(epow(max(1.0, n / 200), 1 / 3))
    v = (ico.vertices[None] * size + centres[:, None]).reshape(-1, 3)
    f = (ico.faces[None] + (np.arange(n) * len(ico.vertices))[:, None, None]).reshape(-1, 3)
    return v.astype(np.float32), f.astype(np.int32), np.repeat(np.arange(n), len(ico.faces))


def acceleration_study(counts=OBJECT_COUNTS, rays: tuple[int, int] = (32, 24)) -> list[AccelerationRow]:
    """Intersection tests per camera ray, brute force vs bounding-box culling vs the BVH
    (:mod:`phongref.native.accel`), over clouds of icosahedra; all three find the same hits."""
    from phongref.native.accel import brute_force, bvh_traversal, object_culling
    from phongref.native.camera import primary_rays
    from phongref.scene import Camera

    cam = Camera(origin=(0.0, 0.0, 10.0), target=(0.0, 0.0, 0.0), up=(0.0, 1.0, 0.0), fov=45.0)
    o, d = primary_rays(cam, rays[0], rays[1], 1)
    rows = []
    for n in counts:
        v, f, obj = icosahedra(n)
        b, c, h = brute_force(v, f, o, d), object_culling(v, f, obj, o, d), bvh_traversal(v, f, o, d)
        rows.append(AccelerationRow(n, len(f), b.tests, c.tests, h.tests, h.box_tests, h.triangle_tests))
    return rows


def acceleration_plot_png(path: Path, rows: list[AccelerationRow]) -> None:
    """Tests per ray against the triangle count, log-log: brute force and culling grow linearly,
    the BVH like log n."""
    plt = pyplot()

    n = [r.triangles for r in rows]
    fig, ax = plt.subplots(figsize=(5.5, 3.4))
    ax.loglog(n, [r.brute_force for r in rows], "o-", label="brute force (every triangle)")
    ax.loglog(n, [r.culling for r in rows], "s-", label="bounding boxes of objects, then their triangles")
    ax.loglog(n, [r.bvh for r in rows], "^-", label="BVH (box and triangle tests)")
    ax.set_xlabel("triangles in the scene")
    ax.set_ylabel("intersection tests per ray")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=7)
    fig.tight_layout()
    save_figure(fig, path)


@dataclass(frozen=True)
class KindRow:
    """Tests per ray of one kind of ray in a glass cloud, by method."""

    objects: int
    kind: str
    rays: int
    brute_force: float
    culling: float
    bvh: float


def tests_by_kind(counts=(25, 625, 5000), size: tuple[int, int] = (32, 24)) -> list[KindRow]:
    """Whitted-render a cloud of glass icosahedra (one mesh, Fresnel) and count, for its camera,
    reflected and refracted rays separately, the tests of each method (:mod:`phongref.native.accel`)."""
    from phongref import parse_scene
    from phongref.native.accel import brute_force, bvh_traversal, object_culling
    from phongref.native.camera import primary_rays
    from phongref.native.materials import ShadingTables
    from phongref.native.shapes import Geometry
    from phongref.native.whitted import WhittedStats, trace_whitted
    from phongref.scene import MeshObject

    rows = []
    for n in counts:
        v, f, obj = icosahedra(n)
        scene = parse_scene({
            "render": {"width": size[0], "height": size[1], "integrator": "whitted", "max_depth": 4,
                       "shadows": False},
            "camera": {"origin": [0.0, 0.0, 10.0], "target": [0.0, 0.0, 0.0], "up": [0.0, 1.0, 0.0],
                       "fov": 45.0},
            "materials": {"glass": {"ior": 1.5, "fresnel": True}},
            "objects": [{"type": "sphere", "center": [0.0, 0.0, -50.0], "radius": 1.0, "material": "glass"}],
        }, "<glass cloud>")
        normals = np.zeros_like(v)
        np.add.at(normals, f, np.cross(v[f[:, 1]] - v[f[:, 0]], v[f[:, 2]] - v[f[:, 0]])[:, None, :])
        normals /= np.linalg.norm(normals, axis=1, keepdims=True)
        mesh = MeshObject(vertices=v, faces=f, normals=normals.astype(np.float32), uvs=None, material="glass")
        scene = dataclasses.replace(scene, objects=(mesh,))
        stats = WhittedStats(keep_rays=True)
        o, d = primary_rays(scene.camera, size[0], size[1], 1)
        trace_whitted(scene, Geometry(scene), ShadingTables.from_scene(scene), o, d, stats=stats)
        for kind in ("camera", "reflected", "refracted"):
            parts = [(oo, dd) for k, oo, dd in stats.ray_log if k == kind and len(dd)]
            if not parts:
                continue
            oo = np.concatenate([p[0] for p in parts])
            dd = np.concatenate([p[1] for p in parts])
            b, c = brute_force(v, f, oo, dd), object_culling(v, f, obj, oo, dd)
            rows.append(KindRow(n, kind, len(dd), b.tests, c.tests, bvh_traversal(v, f, oo, dd).tests))
    return rows

