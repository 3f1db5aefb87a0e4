"""Whitted's recursive ray tracing (1980), as a wavefront: all rays of one depth traced together.

``I = ki + ka·Ia·Od + Σ_j S_j·fatt·Ip·[kd·Od·(N·L) + ks·Os·(R·V)^n] + kr·I_r + kt·I_t``:
the local model of :mod:`phongref.native.shading` at each hit (shadow rays
blocked by every object, transparent or not — Whitted's choice), plus the
intensities of the reflected and refracted rays, weighted by ``kr`` and
``kt`` (or, with ``fresnel``, by the exact unpolarised Fresnel ``F`` and
``1 − F``). Instead of recursing, each depth's live rays are traced as one
buffer, shaded, and their children (reflected, refracted) form the next
depth's buffer; contributions are summed into their camera sample.

- Snell's law with the side that was hit: a ray that hits the front of a
  surface (``d·ng ≤ 0``) enters it (``η = 1/ior``), one that hits its back
  leaves it (``η = ior``). Reflection and refraction use the shading normal
  turned to face the ray (:attr:`Hits.n`). Past the critical angle (total
  internal reflection) the transmitted share goes to the reflected ray.
- A new ray leaves from the hit point offset along ±ng by
  ``(1 + max|p|)·RayEpsilon`` to the side it travels (Mitsuba's
  ``spawn_ray``, :func:`~phongref.native.lights.shadow_origins`).
- Depth: camera rays have depth 0, a hit's children depth + 1. A ray of
  depth greater than ``max_depth`` is not traced: it returns the
  background, weighted as it would have been. A child carrying less than
  ``min_weight`` (its largest channel) is dropped (Hall and Greenberg's
  adaptive tree depth), which bounds the live rays per sample by
  ``1/min_weight`` for surfaces that conserve energy.
- Labels: the ray-tree path. Each traced node contributes a hash of its
  place in the tree (root 1, reflected child 2c, refracted 2c + 1), the
  object and triangle it hit and the lights it sees; a sample's label is
  their sum mod 2²⁴ (independent of the order nodes are met; exact in
  float32). The Mitsuba integrator forms the same sum. Which node differs
  is then unknown: each sample keeps the smallest label margin of all its
  nodes (:mod:`phongref.native.margins`).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from phongref import models
from phongref.memory import NATIVE_BYTES_PER_WHITTED_RAY
from phongref.native.hits import Hits
from phongref.native.lights import shadow_origins
from phongref.native.materials import ShadingTables
from phongref.native.shading import shade
from phongref.native.shapes import Geometry
from phongref.native.terms import term_index
from phongref.scene import Scene

__all__ = ["WhittedStats", "trace_whitted", "node_hash", "LABEL_MODULUS", "reflection_weights", "optics",
           "render_by_depth", "ray_budget", "check_ray_tree", "RAYS_PER_SAMPLE", "MIN_RAY_BUDGET"]

f32 = np.float32
#: Labels are sums mod 2²⁴: exact in float32 (Mitsuba's AOVs).
LABEL_MODULUS = 1 << 24
#: The relative perturbation of :func:`trace_whitted`'s ``perturb``: 4 float32 ulps, about what
#: the two renderers' roundings of one bounce differ by (normals, hit points, directions: 1e-7
#: to 5e-7 measured node by node through a glass teapot).
PERTURB = 2.0 ** -21
#: The most rays one depth of one tile may hold (about 1.5 GiB of ray state).
MAX_LIVE_RAYS = 16_000_000
#: The ray tree's budget: at most this many rays (its nodes: traced, or returning the background
#: beyond max_depth) per camera sample of a batch (a tile, Mitsuba's wavefront, one pixel's tree), on
#: average. The heaviest built-in setup needs 10.5 at max_depth 64, a glass teapot 8.6; a tree that
#: outgrows it (a glass ball in a mirror box with min_weight 0 splits at every glass hit) is refused
#: as soon as it does: a full native tile in about 10 s, not after minutes and gigabytes.
RAYS_PER_SAMPLE = 64
#: ...and at least this many per batch, whatever its size (a small image, one pixel's tree): about
#: 2 s of native tracing.
MIN_RAY_BUDGET = 1 << 20


@dataclass
class WhittedStats:
    """What one wavefront render did, per depth: live rays, and the time spent tracing them."""

    rays: list[int] = field(default_factory=list)
    hits: list[int] = field(default_factory=list)
    trace_seconds: list[float] = field(default_factory=list)
    tests: list[int] = field(default_factory=list)
    shadow_tests: list[int] = field(default_factory=list)
    #: With ``keep_rays``, every traced ray by kind: (kind, origins, directions), kind "camera",
    #: "reflected" or "refracted".
    keep_rays: bool = False
    ray_log: list = field(default_factory=list)
    #: Every ray of the samples' trees: traced, or returning the background beyond max_depth.
    tree_rays: int = 0


def ray_budget(samples: int) -> int:
    """The most rays the trees of ``samples`` camera samples may hold together (:data:`RAYS_PER_SAMPLE`)."""
    return max(MIN_RAY_BUDGET, RAYS_PER_SAMPLE * samples)


def _count(n: float) -> str:
    """``1234567`` as ``"1 234 567"``."""
    return f"{int(n):,}".replace(",", " ")


def check_ray_tree(source: str, max_depth: int, min_weight: float, samples: int, depth: int, rays: int,
                   live: int, previous: int, bytes_per_ray: int,
                   max_live: int | None = MAX_LIVE_RAYS) -> None:
    """Refuse a ray tree before its next depth is made, if it outgrows its budget or the memory.

    ``rays`` camera samples' trees hold ``rays`` rays so far (depths 0 to
    ``depth − 1``) and are about to make ``live`` more at ``depth``, from
    ``previous`` at ``depth − 1``; each live ray needs about ``bytes_per_ray``
    while its depth is traced; ``max_live`` caps one depth (None: only the
    memory does, Mitsuba's wavefront). Raises :class:`~phongref.errors.RenderError`
    naming ``render.max_depth`` and ``render.min_weight``, the numbers, and
    the tree's size at ``max_depth`` if it kept its growth per depth.
    """
    from phongref.errors import PhongrefError, RenderError
    from phongref.memory import require_memory

    keys = f"{source}: " if source else ""
    keys += f"render.max_depth = {max_depth}, render.min_weight = {min_weight:g}: "
    advice = "lower render.max_depth or raise render.min_weight"
    if not live:
        return
    total, budget = rays + live, ray_budget(samples)
    too_many = max_live is not None and live > max_live
    if total > budget or too_many:
        growth = live / max(previous, 1)
        fate = ""
        if growth > 1 and depth < max_depth:
            rest = growth * (growth ** (max_depth - depth) - 1) / (growth - 1)  # g + g² + … to max_depth
            fate = (f"; growing {growth:.3g}× per depth, it would reach about {total + live * rest:.2g} by "
                    f"depth {max_depth}")
        trees = ("the ray tree of 1 camera sample grows" if samples == 1 else
                 f"the ray trees of {_count(samples)} camera samples grow")
        what = (f"{_count(live)} rays at depth {depth}, more than the {_count(max_live)} traced at once"
                if too_many else
                f"{_count(total)} rays by depth {depth}"
                + (f" ({_count(total / samples)} each)" if samples > 1 else "")
                + f", more than the {_count(budget)} allowed ({RAYS_PER_SAMPLE} per sample, at least "
                f"{_count(MIN_RAY_BUDGET)})")
        raise RenderError(f"{keys}{trees} to {what}{fate}: {advice}")
    try:
        require_memory(live * bytes_per_ray, f"{keys}depth {depth} of the ray trees ({_count(live)} rays)")
    except PhongrefError as refused:
        raise RenderError(f"{refused}: {advice}") from None


def node_hash(path: np.ndarray, obj: np.ndarray, prim: np.ndarray, lights: np.ndarray) -> np.ndarray:
    """A ray-tree node's label term: mixes its place, object, triangle and lights seen (uint32 arithmetic).

    ``path`` (root 1, reflected child 2c, refracted 2c + 1), ``obj`` (-1 for a
    miss), ``prim`` (the hit's label column: a mesh's triangle, a texture's
    cell, else -1), ``lights`` (bit j set where light j is
    seen); all ``(N,)``. The Mitsuba integrator computes the same function in
    drjit's UInt32.
    """
    u = np.uint32
    with np.errstate(over="ignore"):
        h = path.astype(u) * u(0x9E3779B1)
        h ^= (obj.astype(np.int64) + 1).astype(u) * u(0x85EBCA77)
        h ^= (prim.astype(np.int64) + 1).astype(u) * u(0xC2B2AE3D)
        h ^= lights.astype(u) * u(0x27D4EB2F)
        h ^= h >> u(15)
    return h % u(LABEL_MODULUS)


def optics(scene: Scene) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Per material: ``ior``, ``kr``, ``kt`` (float64, the last two ``(M, 3)``) and ``fresnel`` (bool)."""
    mats = list(scene.materials.values())
    return (np.array([m.ior for m in mats], np.float64), np.array([m.kr for m in mats], np.float64),
            np.array([m.kt for m in mats], np.float64), np.array([m.fresnel for m in mats], bool))


def reflection_weights(hits: Hits, d: np.ndarray, ior: np.ndarray, kr: np.ndarray, kt: np.ndarray,
                       fresnel: np.ndarray):
    """The children of each hit: reflected and refracted directions and their weights.

    Returns ``R, wr, T, wt`` (``wr``, ``wt`` ``(N, 3)`` float32: the
    coefficient each child carries; ``wt`` is 0 where ``T`` does not exist,
    its share moved to ``wr`` at total internal reflection).
    """
    m = hits.material
    N = hits.n.astype(np.float64)
    d64 = d.astype(np.float64)
    entering = hits.front
    eta = np.where(entering, 1.0 / ior[m], ior[m])
    R = models.reflect(d64, N)
    T, tir = models.refract(d64, N, eta)
    cos_i = np.clip(-np.sum(d64 * N, axis=1), 0.0, 1.0)
    F = models.fresnel_dielectric(cos_i, eta)[:, None]
    use_f = fresnel[m][:, None]
    wr = np.where(use_f, F, kr[m])
    wt = np.where(use_f, 1.0 - F, kt[m])
    wr = np.where(tir[:, None], wr + wt, wr)
    wt = np.where(tir[:, None], 0.0, wt)
    unit = np.linalg.norm
    R = R / unit(R, axis=1, keepdims=True)
    T = np.where(tir[:, None], 0.0, T / np.maximum(unit(T, axis=1, keepdims=True), 1e-300))
    return R.astype(f32), wr.astype(f32), T.astype(f32), wt.astype(f32)


def _add_by_branch(terms: np.ndarray, index: dict[str, int], branch: np.ndarray, sample: np.ndarray,
                   value: np.ndarray) -> None:
    """Add each ray's ``value`` to its camera sample's reflected (branch 0) or transmitted term."""
    for b, name in ((0, "reflected"), (1, "transmitted")):
        rows = branch == b
        if rows.any():
            np.add.at(terms[index[name]], sample[rows], value[rows])


def _perturbed(d: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """``d`` with every component multiplied by ``1 ± PERTURB`` (random signs)."""
    return d * (1 + f32(PERTURB) * rng.choice(np.array([-1, 1], f32), d.shape))


def trace_whitted(scene: Scene, geometry: Geometry, tables: ShadingTables, origin: np.ndarray,
                  d: np.ndarray, labels: bool = False, stats: WhittedStats | None = None,
                  by_depth: np.ndarray | None = None, perturb: np.random.Generator | None = None,
                  terms: np.ndarray | None = None):
    """Whitted radiance of the camera rays ``origin + t·d``, ``(N, 3)`` float32, and their labels.

    ``origin`` ``(3,)`` or ``(N, 3)``, ``d`` unit ``(N, 3)``. With ``labels``,
    also ``(tree, first_obj, first_seen, first_margins, tree_margin)``: the
    ray-tree sum ``(N,)`` int32 (module doc), the object the camera ray hit
    (-1: none), the lights its hit sees ``(N, L)`` bool, the camera node's
    label margins ``(N, 2 + L)`` float32 and the smallest margin of any node
    of the sample's tree ``(N,)`` (:mod:`phongref.native.margins`; each
    spawned ray inherits its parent hit's uncertainty); else None.

    ``stats`` collects the live rays, hits, ray–object tests and tracing time
    per depth; ``by_depth``, a zeroed ``(max_depth + 2, N, 3)`` float64 array,
    receives each depth's contribution separately (the last slot: the
    background returned by rays beyond ``max_depth``); they sum to the result.

    ``perturb``, a random generator, multiplies every component of every
    ray's direction (camera, reflected, refracted) by ``1 ± PERTURB``
    (random signs): how
    much the result moves then measures how strongly the sample's ray tree
    amplifies float32 rounding (:func:`phongref.native.pipeline.render_samples`).

    ``terms``, a zeroed ``(T, N, 3)`` float32 array in the order of
    :func:`phongref.native.terms.term_names`, receives the camera hit's local
    terms, the background of camera rays that missed, and everything the
    reflected and the refracted subtrees bring back.
    """
    import time

    count = d.shape[0]
    ior, kr, kt, fresnel = optics(scene)
    background = np.asarray(scene.render.background, f32)
    from phongref.native.pipeline import prim_labels

    L = np.zeros((count, 3), np.float64)
    tree = np.zeros(count, np.uint32) if labels else None
    o = np.broadcast_to(np.asarray(origin, f32), d.shape).copy() if np.ndim(origin) == 1 else origin
    sample = np.arange(count)
    w = np.ones((count, 3), f32)
    path = np.ones(count, np.uint32)
    lights = len(scene.lights)
    first_obj = np.full(count, -1, np.int32)
    first_seen = np.zeros((count, lights), bool)
    if labels:  # label margins (phongref.native.margins): the camera node's, the tree's smallest, the spreads
        from phongref.native.margins import camera_spread, child_spread, sample_margins

        first_margins = np.full((count, 2 + lights), np.inf, f32)
        tree_margin = np.full(count, np.inf, f32)
        spread_o, spread_d = (np.full(count, x) for x in camera_spread(scene))
        spread_keys, spread_next = np.zeros(0, np.uint64), np.zeros((0, 2, 2))
    index = term_index(scene) if terms is not None else {}
    rays = count  # the trees' rays so far, for check_ray_tree
    if perturb is not None:
        d = _perturbed(d, perturb)
    for depth in range(scene.render.max_depth + 1):
        if not sample.size:
            break
        t0 = time.perf_counter()
        idx, hits = geometry.trace(o, d, want_uv=tables.needs_uv)
        if stats is not None and stats.keep_rays:
            oo = np.broadcast_to(o, d.shape)
            if depth == 0:
                stats.ray_log.append(("camera", np.array(oo), np.array(d)))
            else:
                refracted = (path & np.uint32(1)).astype(bool)
                for kind, rows in (("reflected", ~refracted), ("refracted", refracted)):
                    stats.ray_log.append((kind, np.array(oo[rows]), np.array(d[rows])))
        if stats is not None:
            stats.rays.append(int(sample.size))
            stats.hits.append(int(idx.size))
            stats.trace_seconds.append(time.perf_counter() - t0)
            # Ray–object tests, brute force over the objects (a mesh is one object here): the
            # nearest-hit rays, and the shadow rays of the hits (one per light, every object).
            stats.tests.append(int(sample.size) * len(scene.objects))
            stats.shadow_tests.append(int(idx.size) * lights * len(scene.objects) if scene.render.shadows
                                      else 0)
        missed = np.ones(sample.size, bool)
        missed[idx] = False
        np.add.at(L, sample[missed], w[missed] * background)
        if by_depth is not None:
            np.add.at(by_depth[depth], sample[missed], w[missed] * background)
        seen = np.zeros((idx.size, lights), bool) if labels else None
        parts = None
        if terms is not None and depth == 0:
            parts = np.zeros((terms.shape[0], idx.size, 3), f32)
            terms[index["background"], missed] = background
        if idx.size:
            local = shade(hits, scene, tables, geometry, seen, parts)
            np.add.at(L, sample[idx], w[idx] * local)
            if by_depth is not None:
                np.add.at(by_depth[depth], sample[idx], w[idx] * local)
        if terms is not None:
            if depth == 0:
                terms[:, idx] = parts
            else:  # the subtree of the camera hit's reflected (branch 0) or refracted (1) ray
                branch = (path >> np.uint32(depth - 1)) & np.uint32(1)
                gained = w * background
                if idx.size:
                    gained[idx] = w[idx] * local
                _add_by_branch(terms, index, branch, sample, gained)
        if labels:
            obj = np.full(sample.size, -1, np.int32)
            prim = np.full(sample.size, -1, np.int32)
            bits = np.zeros(sample.size, np.uint32)
            obj[idx] = hits.obj
            prim[idx] = prim_labels(scene, hits)
            if lights:
                bits[idx] = (seen.astype(np.uint32) << np.arange(lights, dtype=np.uint32)).sum(axis=1)
            np.add.at(tree, sample, node_hash(path, obj, prim, bits))
            if depth:  # each ray's spread, its parent's for its branch (keyed by sample and tree path)
                at = np.searchsorted(spread_keys, (sample.astype(np.uint64) << np.uint64(32)) | (path >> 1))
                spread_o, spread_d = spread_next[at, path & 1, 0], spread_next[at, path & 1, 1]
            node, ds, dn = sample_margins(scene, geometry, o, d, idx, hits, spread_o, spread_d)
            np.minimum.at(tree_margin, sample, node.min(axis=1))
            if idx.size:  # the spreads of the children this depth's hits may spawn (reflected, refracted)
                cos_i = np.abs(np.sum(hits.n * d[idx], axis=1, dtype=np.float64))
                eta = np.where(hits.front, 1.0 / ior[hits.material], ior[hits.material])
                cos_t = np.sqrt(np.maximum(1 - eta * eta * (1 - cos_i * cos_i), 0.0))
                keys = (sample[idx].astype(np.uint64) << np.uint64(32)) | path[idx]
                order = np.argsort(keys)
                spread_keys = keys[order]
                reflected = np.stack(child_spread(ds, dn, spread_d[idx]), axis=1)
                refracted = np.stack(child_spread(ds, dn, spread_d[idx], True, eta, cos_t), axis=1)
                spread_next = np.stack([reflected, refracted], axis=1)[order]
            if depth == 0:
                first_obj[:] = obj
                first_seen[idx] = seen
                first_margins[:] = node
        if not idx.size:
            break
        # The children of the hits that reflect or transmit.
        R, wr, T, wt = reflection_weights(hits, d[idx], ior, kr, kt, fresnel)
        w_hit = w[idx]
        wr, wt = w_hit * wr, w_hit * wt
        # Adaptive tree depth (Hall and Greenberg 1983): a ray carrying less than min_weight is dropped.
        live_r = (wr.max(axis=1) > 0) & (wr.max(axis=1) >= f32(scene.render.min_weight))
        live_t = (wt.max(axis=1) > 0) & (wt.max(axis=1) >= f32(scene.render.min_weight))
        # Refused before the next depth is allocated if the tree outgrows its budget or the memory.
        made = int(np.count_nonzero(live_r)) + int(np.count_nonzero(live_t))
        check_ray_tree(scene.source, scene.render.max_depth, scene.render.min_weight, count, depth + 1, rays,
                       made, int(sample.size), NATIVE_BYTES_PER_WHITTED_RAY)
        rays += made
        children_o, children_d, children_w, children_s, children_p = [], [], [], [], []
        for live, direction, weight, branch in ((live_r, R, wr, 0), (live_t, T, wt, 1)):
            rows = np.flatnonzero(live)
            if not rows.size:
                continue
            children_o.append(shadow_origins(hits.p[rows], hits.ng[rows], direction[rows]))
            children_d.append(direction[rows])
            children_w.append(weight[rows])
            children_s.append(sample[idx[rows]])
            children_p.append(path[idx[rows]] * np.uint32(2) + np.uint32(branch))
        if not children_d:
            break
        o, d = np.concatenate(children_o), np.concatenate(children_d)
        if perturb is not None:
            d = _perturbed(d, perturb)
        w, sample, path = np.concatenate(children_w), np.concatenate(children_s), np.concatenate(children_p)
        if depth + 1 > scene.render.max_depth:  # too deep: they return the background
            np.add.at(L, sample, w * background)
            if by_depth is not None:
                np.add.at(by_depth[-1], sample, w * background)
            if terms is not None:
                branch = (path >> np.uint32(depth)) & np.uint32(1)
                _add_by_branch(terms, index, branch, sample, w * background)
            break
    if stats is not None:
        stats.tree_rays = rays
    out = L.astype(f32)
    if not labels:
        return out, None
    return out, ((tree % np.uint32(LABEL_MODULUS)).astype(np.int32), first_obj, first_seen, first_margins,
                 tree_margin)


def render_by_depth(scene: Scene) -> tuple[np.ndarray, WhittedStats]:
    """Each depth's contribution as an image, ``(max_depth + 2, H, W, 3)`` float32, and the statistics.

    Slot k holds what the rays of depth k gave (their local model, or the
    background where they missed); the last slot the background returned by
    rays beyond ``max_depth``. Box-filtered like a render: the slots sum to
    :func:`phongref.native.render` (up to float32 rounding).
    """
    from phongref.native.camera import primary_rays

    r = scene.render
    geometry, tables = Geometry(scene), ShadingTables.from_scene(scene)
    origin, d = primary_rays(scene.camera, r.width, r.height, r.strata)
    slots = np.zeros((r.max_depth + 2, d.shape[0], 3))
    stats = WhittedStats()
    trace_whitted(scene, geometry, tables, origin, d, stats=stats, by_depth=slots)
    k = r.strata
    # primary_rays orders the samples (stratum row, stratum column, pixel row, pixel column).
    images = slots.reshape(len(slots), k * k, r.height, r.width, 3).mean(axis=1)
    return images.astype(np.float32), stats

