"""Native renders against Mitsuba: one comparison per setup, with its verdict.

Against a fresh Mitsuba render the comparison is *label-aware*: both
renderers keep every sample with the discrete facts that decide it (the
object hit, the lights seen; :mod:`phongref.native.film`), and a sample whose facts
differ — an *edge flip* — is judged apart from the samples that agree: it is
a *tie* when the native sample lies within float32 rounding of the boundary
that decides its differing label (its margin, :mod:`phongref.native.margins`),
and fails the comparison otherwise (docs/design.md, "Label-aware comparison").
"""

from __future__ import annotations

import dataclasses
import math
import time
from dataclasses import dataclass, field

import numpy as np

from phongref import setups
from phongref.compare.metrics import Maps, Metrics, compute_metrics
from phongref.compare.thresholds import (
    DEFAULTS,
    IDIFF_FAIL,
    TIE_BOUND,
    WHITTED_CHECKS,
    Check,
    Judged,
    evaluate,
    thresholds_for,
)
from phongref.errors import PhongrefError
from phongref.native.film import LABEL_LIGHTS, SampleImage, box_filter, label_boundary
from phongref.scene import Scene

#: The label column of the triangle hit (phongref.native.film).
PRIM_LABEL = 1

__all__ = ["AGAINST", "Comparison", "EdgeFlips", "compare_images", "compare_samples", "compare_setup",
           "edge_flips", "flip_margins"]

#: What a native render can be compared with: the stored Mitsuba reference
#: image (reference/images), a fresh Mitsuba render, or a POV-Ray render of the
#: exported scene (phongref.compare.povray).
AGAINST = ("reference", "mitsuba", "povray")


@dataclass(frozen=True)
class EdgeFlips:
    """Samples whose labels differ between the two renderers (label-aware comparison).

    Attributes
    ----------
    samples
        How many samples were compared.
    count
        Samples whose labels (object hit, triangle or cell, lights seen)
        differ, and whose values differ by more than :data:`FLIP_TOLERANCE`:
        edge flips, ``ties + unexplained``.
    ties
        Flips whose differing label's native margin is within
        :data:`~phongref.compare.thresholds.TIE_BOUND`: the sample lies
        within float32 rounding of the boundary that decides that label.
    unexplained
        The other flips: a model error, however few.
    tree_ties
        Whitted: the ties explained only by a node below the camera hit
        (:attr:`~phongref.native.film.SampleImage.tree_margins`), which are
        also counted against a share of the samples (the margins a reflected
        or refracted ray inherits grow with every curved bounce, so deep in
        glass nearly every node is within the bound: on their own they would
        excuse a wrong refraction).
    edge_samples
        Samples whose labels agree but lie on a label boundary (a silhouette
        or a shadow edge), where the value is ill-conditioned.
    edge_max_rel
        Largest difference of those edge samples, over the reference's
        largest sample value.
    where
        ``(row, col)`` of the pixels that hold a flip, at most
        :data:`MAX_LISTED` of them.
    mask
        ``(H, W)`` bool: pixels that hold at least one flip.
    tie_mask, unexplained_mask
        ``(H, W)`` bool: pixels that hold a tie, an unexplained flip.
    tie_where, unexplained_where
        ``(row, col)`` of those pixels, at most :data:`MAX_LISTED` each.
    largest_tie_margin
        The largest margin of any tie (0 without ties), in rounding bounds;
        the bound is :data:`~phongref.compare.thresholds.TIE_BOUND`.
    raw_max_rel
        max |native - reference| of the pixels as rendered (flips and edge
        samples included), over the reference maximum: what the metrics
        would say without labels.
    ill_conditioned
        Samples (labels agree, not on a label boundary) whose native
        sensitivity (:attr:`~phongref.native.film.SampleImage.sensitivity`)
        exceeds :data:`ILL_CONDITIONED` of the maximum: judged by
        ``ill_max_ratio`` instead of the pixel thresholds. 0 without
        sensitivities (every render but Whitted's).
    ill_max_ratio
        The largest ``|native - reference| / sensitivity`` of those samples:
        how many times the difference exceeds what a few ulps of
        perturbation moved the sample.
    unsure
        ``(H, W)`` bool: pixels holding a flip, an edge sample or an
        ill-conditioned sample, where the pixel thresholds do not apply.
    """

    samples: int
    count: int
    ties: int
    unexplained: int
    edge_samples: int
    edge_max_rel: float
    where: tuple[tuple[int, int], ...]
    mask: np.ndarray
    tie_mask: np.ndarray
    unexplained_mask: np.ndarray
    tie_where: tuple[tuple[int, int], ...] = ()
    unexplained_where: tuple[tuple[int, int], ...] = ()
    largest_tie_margin: float = 0.0
    tree_ties: int = 0
    raw_max_rel: float = math.nan
    ill_conditioned: int = 0
    ill_max_ratio: float = 0.0
    unsure: np.ndarray | None = None

    def values(self) -> dict[str, float]:
        """The measured values the label checks read."""
        return {"unexplained_flips": self.unexplained, "tree_ties": self.tree_ties,
                "edge_max_rel": self.edge_max_rel,
                "ill_max_ratio": self.ill_max_ratio,
                "ill_percent": 100.0 * self.ill_conditioned / max(self.samples, 1)}

    def as_dict(self) -> dict:
        return {"samples": self.samples, "count": self.count, "ties": self.ties,
                "unexplained": self.unexplained, "tree_ties": self.tree_ties, "tie_bound": TIE_BOUND,
                "largest_tie_margin": self.largest_tie_margin,
                "edge_samples": self.edge_samples, "edge_max_rel": self.edge_max_rel,
                "ill_conditioned": self.ill_conditioned, "ill_max_ratio": self.ill_max_ratio,
                "pixels": int(self.mask.sum()), "raw_max_rel": self.raw_max_rel,
                "where": [list(p) for p in self.where],
                "tie_pixels": [list(p) for p in self.tie_where],
                "unexplained_pixels": [list(p) for p in self.unexplained_where]}


#: The smallest image side a comparison takes (SSIM's smallest window is 3×3).
MIN_SIDE = 3
#: How many flip locations a comparison lists (the mask holds them all).
MAX_LISTED = 100
#: A sample whose labels differ is an edge flip only if its value differs by more than
#: this share of the reference maximum (the pixel threshold ``max_rel``).
FLIP_TOLERANCE = DEFAULTS["max_rel"].value
#: A sample is ill-conditioned when a few ulps of perturbation of its rays move it by more than
#: this share of the reference maximum (a tenth of the pixel threshold ``max_rel``).
ILL_CONDITIONED = 0.1 * DEFAULTS["max_rel"].value


@dataclass
class Comparison(Judged):
    """One native render next to its Mitsuba counterpart, measured and judged.

    ``flips`` is None for a comparison of pixels only (the stored reference
    images keep no labels).
    """

    name: str
    against: str
    native: np.ndarray
    other: np.ndarray
    metrics: Metrics
    maps: Maps
    checks: list[Check]
    seconds: dict[str, float] = field(default_factory=dict)
    flips: EdgeFlips | None = None

    def as_dict(self) -> dict:
        return {"name": self.name, "against": self.against, "passed": self.passed,
                "metrics": self.metrics.as_dict(), "checks": [c.as_dict() for c in self.checks],
                "edge_flips": self.flips.as_dict() if self.flips is not None else None,
                "seconds": self.seconds}


def compare_images(name: str, native: np.ndarray, other: np.ndarray, against: str,
                   seconds: dict[str, float] | None = None, scene: Scene | None = None,
                   sensitivity: np.ndarray | None = None) -> Comparison:
    """Measure ``native`` against ``other`` (the reference) pixel by pixel and judge it.

    ``scene``, when given, brings the overrides of its traits
    (:data:`~phongref.compare.thresholds.SCENE_OVERRIDES`). ``sensitivity``
    ``(H, W)``, a Whitted render's per-pixel sensitivity (the box filter of
    its samples'), takes the ill-conditioned pixels out of the pixel
    thresholds and judges them by it, as :func:`edge_flips` does samples.
    """
    thresholds = thresholds_for(name, scene=scene)
    hardfail = next(t.value for t in thresholds if t.metric == "max_abs")
    extra = None
    if sensitivity is None:
        metrics, maps = compute_metrics(other, native, fail=IDIFF_FAIL, hardfail=hardfail)
    else:
        diff = np.abs(native.astype(np.float64) - other).max(axis=-1)
        ill, ratio = ill_conditioned(diff, sensitivity, float(other.max()))
        metrics, _ = compute_metrics(other, np.where(ill[..., None], other, native), fail=IDIFF_FAIL,
                                     hardfail=hardfail)
        _, maps = compute_metrics(other, native, fail=IDIFF_FAIL, hardfail=hardfail)
        thresholds = thresholds + list(WHITTED_CHECKS.values())
        extra = {"ill_max_ratio": ratio, "ill_percent": 100.0 * float(ill.mean())}
    return Comparison(name, against, native, other, metrics, maps, evaluate(metrics, thresholds, extra),
                      seconds or {})


def ill_conditioned(diff: np.ndarray, sensitivity: np.ndarray | None, peak: float,
                    exclude: np.ndarray | None = None) -> tuple[np.ndarray, float]:
    """The ill-conditioned samples (or pixels) and the largest ratio of their difference to their sensitivity.

    ``diff`` and ``sensitivity`` are ``(H, W)`` (largest channel); a sample
    is ill-conditioned where its sensitivity exceeds :data:`ILL_CONDITIONED`
    of ``peak`` and ``exclude`` (already judged otherwise) is False. Without
    sensitivities, none is.
    """
    ill = np.zeros(diff.shape, bool)
    if sensitivity is None or peak <= 0:
        return ill, 0.0
    ill = sensitivity > ILL_CONDITIONED * peak
    if exclude is not None:
        ill &= ~exclude
    return ill, float((diff[ill] / sensitivity[ill]).max()) if ill.any() else 0.0


def flip_margins(native: SampleImage, differ: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The margin each sample's flip is judged by, ``(H, W)`` float (inf without margins), and
    ``(H, W)`` bool: where that margin is a Whitted tree's below the camera hit.

    Labels are decided in a chain: the object hit first, then the triangle
    or texel cell, then each light on that surface. The first label of the
    chain that differs explains the rest (another surface sees other lights):
    its margin decides; where only lights differ, every differing light must
    be a tie (the largest of their margins decides). A Whitted sample's
    second label is its whole ray tree, which differs whenever anything
    does: its object and lights are the camera node's, judged so, and where
    only the tree differs the smallest margin of any node decides
    (:attr:`~phongref.native.film.SampleImage.tree_margins`).
    """
    none = np.zeros(differ.shape[:2], bool)
    if native.margins is None:
        return np.full(differ.shape[:2], np.inf), none
    m = native.margins.astype(np.float64)
    lights = np.where(differ[..., LABEL_LIGHTS:], m[..., LABEL_LIGHTS:], -np.inf)
    lights = lights.max(axis=-1, initial=-np.inf)
    light_differs = differ[..., LABEL_LIGHTS:].any(axis=-1)
    if native.tree_margins is not None:
        # The camera node's lights differ: its triangle or cell (in the tree) may explain them.
        rest = np.where(light_differs, np.minimum(lights, m[..., PRIM_LABEL]), native.tree_margins)
        return np.where(differ[..., 0], m[..., 0], rest), ~differ[..., 0] & ~light_differs
    prim_or_lights = np.where(differ[..., PRIM_LABEL], m[..., PRIM_LABEL], lights)
    return np.where(differ[..., 0], m[..., 0], prim_or_lights), none


def _pixels(flags: np.ndarray, k: int, h: int, w: int) -> tuple[np.ndarray, tuple[tuple[int, int], ...]]:
    """The pixels holding a flagged sample, and up to MAX_LISTED of them as (row, col)."""
    mask = flags.reshape(h, k, w, k).any(axis=(1, 3))
    return mask, tuple((int(i), int(j)) for i, j in np.argwhere(mask)[:MAX_LISTED])


def edge_flips(native: SampleImage, reference: SampleImage) -> tuple[EdgeFlips, np.ndarray]:
    """Sort the samples of ``native`` against ``reference`` by their labels.

    Three kinds of sample: *interior* ones (labels agree, no neighbour with
    other labels), *edge* ones (labels agree, on a label boundary of the
    native render: a silhouette or shadow edge, where the value changes
    arbitrarily fast with the hit point) and *edge flips* (labels differ).
    A flip is a *tie* when the native margin of its differing label
    (:func:`flip_margins`) is within :data:`~phongref.compare.thresholds.TIE_BOUND`
    rounding bounds, else *unexplained*. Where the native render carries
    sensitivities (Whitted), interior
    samples that a few ulps of perturbation move by more than
    :data:`ILL_CONDITIONED` are a fourth kind, *ill-conditioned*: their ray
    tree amplifies rounding (refraction near the critical angle, chains of
    bounces through curved glass), and they are judged by how their
    difference compares with their sensitivity.

    Returns the flips and the native samples with every edge sample, flip
    and ill-conditioned sample taken from the reference: the pixel metrics
    then judge the interior samples, at the float32-rounding thresholds,
    while the others have checks of their own.
    """
    if native.samples.shape != reference.samples.shape or native.labels.shape != reference.labels.shape:
        raise PhongrefError(f"sample images differ in shape: native {native.samples.shape}, "
                            f"reference {reference.samples.shape}")
    diff = np.abs(native.samples.astype(np.float64) - reference.samples).max(axis=-1)
    peak = float(reference.samples.max())
    differ = native.labels != reference.labels
    # A label that differs while the value agrees decided nothing (e.g. a light in the
    # plane of a surface, where N·L ≈ 0 flips either way but adds ≈ 0): not a flip.
    flipped = differ.any(axis=-1) & (diff > FLIP_TOLERANCE * peak)
    margin, deep = flip_margins(native, differ)
    tie = flipped & (margin <= TIE_BOUND)
    unexplained = flipped & ~tie
    # Edge samples: on a boundary of the object hit or of a light's visibility. A mesh's
    # triangle edges are everywhere on it: they do not make a sample an edge sample.
    no_prim = [c for c in range(native.labels.shape[-1]) if c != PRIM_LABEL]
    on_edge = label_boundary(native.labels[..., no_prim]) & ~flipped
    worst = float(diff[on_edge].max()) if on_edge.any() else 0.0
    edge_max_rel = worst / peak if peak > 0 else (0.0 if worst == 0 else math.inf)
    k = native.k
    h, w = native.shape
    mask, where = _pixels(flipped, k, h, w)
    tie_mask, tie_where = _pixels(tie, k, h, w)
    odd_mask, odd_where = _pixels(unexplained, k, h, w)
    ill, ratio = ill_conditioned(diff, native.sensitivity, peak, flipped | on_edge)
    corrected = np.where((flipped | on_edge | ill)[..., None], reference.samples, native.samples)
    flips = EdgeFlips(samples=int(flipped.size), count=int(flipped.sum()), ties=int(tie.sum()),
                      unexplained=int(unexplained.sum()), edge_samples=int(on_edge.sum()),
                      edge_max_rel=edge_max_rel, where=where, mask=mask, tie_mask=tie_mask,
                      unexplained_mask=odd_mask, tie_where=tie_where, unexplained_where=odd_where,
                      largest_tie_margin=float(margin[tie].max()) if tie.any() else 0.0,
                      tree_ties=int((tie & deep).sum()),
                      ill_conditioned=int(ill.sum()), ill_max_ratio=ratio,
                      unsure=(flipped | on_edge | ill).reshape(h, k, w, k).any(axis=(1, 3)))
    return flips, corrected


def compare_samples(name: str, native: SampleImage, other: SampleImage, against: str = "mitsuba",
                    seconds: dict[str, float] | None = None, scene: Scene | None = None) -> Comparison:
    """The label-aware comparison of two renders kept sample by sample.

    Interior samples are judged by the pixel thresholds (on the native
    image with every edge sample and flip replaced by the reference's),
    edge samples by ``edge_max_rel``; samples whose labels differ (edge
    flips) must all be ties of rounding (``unexplained_flips`` ≤ 0: each
    within :data:`~phongref.compare.thresholds.TIE_BOUND` rounding bounds of
    the boundary that decides it). See :func:`edge_flips`. ``scene``, when given, brings the overrides of its
    traits (:data:`~phongref.compare.thresholds.SCENE_OVERRIDES`).
    """
    flips, corrected = edge_flips(native, other)
    thresholds = thresholds_for(name, samples=flips.samples, scene=scene)
    hardfail = next(t.value for t in thresholds if t.metric == "max_abs")
    reference_image = other.image
    metrics, _ = compute_metrics(reference_image, box_filter(corrected, native.k), fail=IDIFF_FAIL,
                                 hardfail=hardfail)
    # The maps show the images as they are, flips included.
    native_image = native.image
    _, maps = compute_metrics(reference_image, native_image, fail=IDIFF_FAIL, hardfail=hardfail)
    peak = float(reference_image.max())
    raw = float(maps.abs_diff.max())
    raw_max_rel = raw / peak if peak > 0 else (0.0 if raw == 0 else math.inf)
    flips = dataclasses.replace(flips, raw_max_rel=raw_max_rel)
    checks = evaluate(metrics, thresholds, flips.values())
    return Comparison(name, against, native_image, reference_image, metrics, maps, checks, seconds or {},
                      flips)


def compare_setup(name: str, against: str = "reference", scene: Scene | None = None,
                  variant: str | None = None) -> Comparison:
    """Render a setup (or ``scene``) natively and compare it with its Mitsuba counterpart.

    With ``against="reference"`` the setup is rendered at its own resolution
    and compared pixel by pixel with ``reference/images/NAME.exr``; with
    ``"mitsuba"`` Mitsuba renders the same scene now, both renderers keep
    every sample with its labels, and the comparison is label-aware
    (:func:`compare_samples`); with ``"povray"`` POV-Ray renders the exported
    scene and the samples are compared within half-float rounding
    (:func:`phongref.compare.povray.compare_povray`).
    """
    scene = scene or setups.load(name)
    r = scene.render
    if min(r.width, r.height) < MIN_SIDE:
        raise PhongrefError(f"{scene.source}: render.width/height: a comparison needs at least "
                            f"{MIN_SIDE}x{MIN_SIDE} pixels (SSIM's smallest window), "
                            f"got {r.width}x{r.height}")
    if against == "reference":
        from phongref.native import render
        from phongref.references import image_path, load_reference_image

        t0 = time.perf_counter()
        sensitivity = None
        if r.integrator == "whitted":  # the samples' sensitivities find the ill-conditioned pixels
            from phongref.native import render_samples

            kept = render_samples(scene)
            native = kept.image
            sensitivity = box_filter(kept.sensitivity[..., None], kept.k)[..., 0]
        else:
            native = render(scene)
        t1 = time.perf_counter()
        other = load_reference_image(name)
        if other.shape != native.shape:
            raise PhongrefError(f"{image_path(name)}: the stored reference of {name!r} is "
                                f"{other.shape[1]}x{other.shape[0]}, the render {native.shape[1]}x"
                                f"{native.shape[0]}; compare other sizes with --against mitsuba")
        return compare_images(name, native, other, against,
                              {"native": t1 - t0, against: time.perf_counter() - t1}, scene, sensitivity)
    if against == "povray":  # sample by sample, within half-float rounding
        from phongref.compare.povray import compare_povray

        return compare_povray(name, scene)
    from phongref.mitsuba.render import render_mitsuba_samples
    from phongref.native import render_samples

    t0 = time.perf_counter()
    native_samples = render_samples(scene)
    t1 = time.perf_counter()
    other_samples = render_mitsuba_samples(scene, variant=variant)
    t2 = time.perf_counter()
    return compare_samples(name, native_samples, other_samples, against,
                           {"native": t1 - t0, against: t2 - t1}, scene)
