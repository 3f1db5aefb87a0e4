"""The film: per-sample renders, their labels, and the box filter that makes pixels.

A render kept sample by sample lays its samples out on the *sample grid*:
with k×k strata per pixel, sample ``(i·k + b, j·k + a)`` is stratum
``(b, a)`` of pixel ``(i, j)``. Its position on the film is then the centre
of that grid cell, ``((j·k + a + ½)/(k·W), (i·k + b + ½)/(k·H))`` — the same
point as the stratum centre ``(j + (a + ½)/k)/W`` — so a renderer that
traces one ray through each pixel centre of a k-times larger image traces
exactly these samples (that is how the Mitsuba side produces them).

Next to each sample's radiance the film keeps its *labels*: the discrete
facts that decide the sample's value (which object the camera ray hit, and
which lights reach it), and each label's *margin*: how far, in float32
rounding bounds, the sample lies from the boundary that decides it
(:mod:`phongref.native.margins`). Two correct renderers can disagree on such
a fact only for a sample within rounding of a silhouette, an edge or a
shadow boundary; the label-aware comparison (:mod:`phongref.compare`) tells
those samples apart from real differences by their margins.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["SampleImage", "box_filter", "label_boundary", "NO_OBJECT", "LABEL_LIGHTS"]

#: The object (and primitive) label of a sample whose camera ray hit nothing.
NO_OBJECT = -1
#: Label columns: 0 the object, 1 the primitive (triangle) within it, from
#: LABEL_LIGHTS on one per light.
LABEL_LIGHTS = 2


def box_filter(samples: np.ndarray, k: int) -> np.ndarray:
    """Pixels as the mean of their k×k samples, ``(H·k, W·k, C)`` → ``(H, W, C)``."""
    hk, wk, c = samples.shape
    blocks = samples.reshape(hk // k, k, wk // k, k, c)
    # Sum in float64 and round once: the mean does not depend on summation order.
    return (blocks.sum(axis=(1, 3), dtype=np.float64) / (k * k)).astype(samples.dtype)


def label_boundary(labels: np.ndarray) -> np.ndarray:
    """Samples with a neighbour (of 8) whose labels differ, ``(H, W, L)`` → ``(H, W)`` bool.

    Pass a subset of the label columns to find the boundaries of those facts
    only (e.g. everything but the triangle, whose edges are everywhere on a
    mesh).
    """
    h, w = labels.shape[:2]
    padded = np.pad(labels, ((1, 1), (1, 1), (0, 0)), mode="edge")
    edge = np.zeros((h, w), dtype=bool)
    for di in (-1, 0, 1):
        for dj in (-1, 0, 1):
            if di or dj:
                other = padded[1 + di:1 + di + h, 1 + dj:1 + dj + w]
                edge |= (other != labels).any(axis=-1)
    return edge


@dataclass
class SampleImage:
    """A render kept sample by sample, with the labels that decide each sample.

    Attributes
    ----------
    samples
        Linear RGB radiance of every sample on the sample grid,
        ``(H·k, W·k, 3)`` float32.
    labels
        ``(H·k, W·k, 2 + L)`` int32: the index of the object the camera ray
        hit (:data:`NO_OBJECT` for none), the triangle of a mesh it hit (-1
        for analytic shapes and misses), then for each of the scene's L
        lights 1 where it lights the sample (N·L > 0 and, with shadows, the
        shadow ray reaches it), else 0.
    k
        Strata per pixel side (spp = k²).
    sensitivity
        ``(H·k, W·k)`` float32 or None: for a native Whitted render, how far
        each sample moves (largest channel) when every reflected and
        refracted direction is perturbed by a few float32 ulps; large where
        the ray tree amplifies rounding (near-critical refraction, chains of
        curved mirrors), so that two correct renderers differ there by more
        than rounding.
    margins
        ``(H·k, W·k, 2 + L)`` float32 or None: next to each label, how far
        the sample lies from the boundary that decides it, in units of the
        two renderers' float32 rounding of the quantity that decides it
        (:mod:`phongref.native.margins`; inf where nothing is near). Column
        0 the nearest hit's (silhouette, edge, depth order), 1 the smaller
        of that and the texel cell's, then each light's (N·L, the shadow
        ray's clearance); a Whitted render's are its camera node's. A label
        that differs from another renderer's where its margin is small is a
        tie of rounding; None (a render from elsewhere) explains nothing.
    tree_margins
        ``(H·k, W·k)`` float32 or None: for a native Whitted render, the
        smallest margin of any label of any node of the sample's ray tree
        (its second label hashes them all, so which node differs is unknown).
    """

    samples: np.ndarray
    labels: np.ndarray
    k: int
    sensitivity: np.ndarray | None = None
    margins: np.ndarray | None = None
    tree_margins: np.ndarray | None = None

    @property
    def image(self) -> np.ndarray:
        """The pixels: box filter of the samples, ``(H, W, 3)``."""
        return box_filter(self.samples, self.k)

    @property
    def shape(self) -> tuple[int, int]:
        """The image's (height, width) in pixels."""
        return self.samples.shape[0] // self.k, self.samples.shape[1] // self.k
