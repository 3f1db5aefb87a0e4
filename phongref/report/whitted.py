"""The Whitted figure: one scene's render split by depth, its ray counts per depth, and one pixel's ray tree.

:func:`whitted_study` renders the scene natively depth by depth
(:func:`phongref.native.whitted.render_by_depth`: the images sum to the
render), counts the live rays, hits and ray–object tests of each depth, and
prints the ray tree of one pixel (:mod:`phongref.native.raytree`) — the
tree of the lecture's slides for a pixel that sees glass over the
checkerboard.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from phongref.image import atomic_path, to_display
from phongref.scene import Scene

__all__ = ["SETUP", "PIXEL", "WhittedStudy", "whitted_study", "depth_strip_png", "depth_plot_png"]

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
    return WhittedStudy(images, stats.rays, stats.hits, stats.tests, stats.shadow_tests, (x, y), tree, err)


def depth_strip_png(path: Path, study: WhittedStudy, encoding: str = "srgb") -> None:
    """The depth images side by side, each scaled to the whole render's range (sRGB display)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    n = len(study.images)
    fig, axes = plt.subplots(1, n, figsize=(2.0 * n, 1.9), facecolor="black", squeeze=False)
    for k, ax in enumerate(axes[0]):
        ax.imshow(to_display(study.images[k], encoding), interpolation="nearest")
        ax.axis("off")
        label = f"depth {k}" if k < n - 1 else "beyond max_depth"
        ax.set_title(label, color="white", fontsize=8)
    fig.tight_layout()
    with atomic_path(path) as tmp:
        fig.savefig(tmp, format="png", dpi=100, facecolor="black")
    plt.close(fig)


def depth_plot_png(path: Path, study: WhittedStudy) -> None:
    """Live rays, hits and ray–object tests per depth (log scale)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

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
    with atomic_path(path) as tmp:
        fig.savefig(tmp, format="png", dpi=100)
    plt.close(fig)
