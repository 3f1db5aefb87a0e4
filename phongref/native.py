"""The native renderer: camera samples → hits → shading → film → image.

Each stage is a plain function of arrays. Images are rendered in bands of
rows small enough to stay in cache (memory stays bounded whatever the image
size), and bands are spread over a thread pool: numpy releases the GIL inside
its array loops (on the 2-core development VM that gains only ~1.2×: the
loops are short and memory-bound).
"""

from __future__ import annotations

import os
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass

import numpy as np

from phongref import memory, models
from phongref.camera import primary_rays
from phongref.film import NO_OBJECT, SampleImage
from phongref.models import dot
from phongref.scene import DirectionalLight, PointLight, Scene
from phongref.shapes import Geometry, Hits, vec_outer

__all__ = ["render", "render_samples", "shade", "ShadingTables"]

#: Samples per tile: small enough for the working set to stay in cache.
BAND_SAMPLES = 65536

f32 = np.float32


@dataclass
class ShadingTables:
    """The scene's materials and lights as arrays, indexed by material id.

    Colours are stored ``(3, M)`` so that gathering them per sample gives the
    ``(3, N)`` memory layout the renderer works in.
    """

    ki: np.ndarray
    ka: np.ndarray
    kd: np.ndarray
    ks: np.ndarray
    n: np.ndarray
    Od: np.ndarray
    Os: np.ndarray
    blinn: np.ndarray
    Ia: np.ndarray
    background: np.ndarray

    @classmethod
    def from_scene(cls, scene: Scene) -> ShadingTables:
        mats = list(scene.materials.values())

        def col(attr: str) -> np.ndarray:
            return np.array([getattr(m, attr) for m in mats], dtype=f32)

        return cls(ki=col("ki").T.copy(), ka=col("ka"), kd=col("kd"), ks=col("ks"), n=col("n"),
                   Od=col("Od").T.copy(), Os=col("Os").T.copy(),
                   blinn=np.array([m.lobe == "blinn" for m in mats], dtype=bool),
                   Ia=np.asarray(scene.ambient, f32),
                   background=np.asarray(scene.render.background, f32))


def _fatt(light: PointLight, d: np.ndarray) -> np.ndarray:
    att = light.attenuation
    if att.kind == "none":
        return models.fatt_none(d)
    if att.kind == "inverse_square":
        return models.fatt_inverse_square(d)
    return models.fatt_foley(d, *att.c)


def _gather(table: np.ndarray, m: np.ndarray) -> np.ndarray | np.float32:
    """Per-sample values of a material table, indexed by material ids ``m``.

    Colour tables are ``(3, M)`` and give ``(N, 3)`` in ``(3, N)`` memory;
    scalar tables ``(M,)`` give ``(N,)``, or a plain scalar when every
    material has the same value (the common case, and much cheaper).
    """
    first = table[..., :1]
    uniform = bool((table == first).all())
    if table.ndim == 2:
        if uniform:
            return np.multiply.outer(first[:, 0], np.ones(m.shape[0], f32)).T
        return np.take(table, m, axis=-1).T
    return first[0] if uniform else np.take(table, m)


def shade(hits: Hits, scene: Scene, tables: ShadingTables, geometry: Geometry | None = None,
          seen: np.ndarray | None = None) -> np.ndarray:
    """Radiance of each hit under the local model (Foley et al. eq. 16.15 plus emission).

    ``I = ki + Ia·ka·Od + Σ_lights fatt·Ip·[kd·Od·(N·L) + ks·Os·(R·V)^n]``,
    then depth cueing by the distance from the eye when the scene asks for
    it. ``hits`` must all be valid. With ``scene.render.shadows`` a shadow ray
    against ``geometry`` decides each light's visibility. R·V and N·H are
    formed from dot products (:func:`~phongref.models.reflect_dot_view`), not
    from R and H vectors.

    ``seen``, when given, is an ``(N, L)`` bool array that receives, for each
    hit and light, whether the light reaches it (N·L > 0 and not shadowed):
    the labels of the label-aware comparison (:mod:`phongref.film`).
    """
    m = hits.material
    N, V, P = hits.n, hits.v, hits.p
    Od, Os = _gather(tables.Od, m), _gather(tables.Os, m)
    kd, ks, n = _gather(tables.kd, m), _gather(tables.ks, m), _gather(tables.n, m)
    I = models.ambient(tables.Ia, _gather(tables.ka, m), Od)
    if tables.ki.any():
        I += models.emission(_gather(tables.ki, m))
    blinn = _gather(tables.blinn, m)
    any_blinn, all_blinn = bool(blinn.any()), bool(blinn.all())
    specular = bool(tables.ks.any())
    N_dot_V = dot(N, V).astype(np.float64) if specular else None
    shadows = scene.render.shadows and geometry is not None
    if shadows:
        origin = _shadow_origins(P, N)
    for j, light in enumerate(scene.lights):
        Ip = np.asarray(light.intensity, f32)
        if isinstance(light, DirectionalLight):
            L = -np.asarray(light.direction, f32) / f32(np.linalg.norm(light.direction))
            fatt = f32(1)
        else:
            to_light = np.asarray(light.position, f32) - P
            # A light exactly on the surface has no direction: L = 0, no light.
            dist = np.maximum(np.sqrt(dot(to_light, to_light)), f32(1e-12))
            L = to_light / dist[:, None]
            fatt = _fatt(light, dist)
        N_dot_L = dot(N, L)
        if shadows:
            N_dot_L = N_dot_L * ~_shadowed(geometry, origin, light, hits.obj)
        if seen is not None:
            seen[:, j] = N_dot_L > 0
        I += models.lambert_diffuse(Ip, kd, Od, N_dot_L, fatt)
        if specular:
            lobe = _lobe_cosine(N_dot_L, N_dot_V, dot(L, V), blinn, any_blinn, all_blinn)
            I += models.phong_specular(Ip, ks, Os, lobe, n, N_dot_L, fatt)
    cue = scene.depth_cue
    if cue is not None:
        so = models.depth_cue_factor(hits.t, cue.near, cue.far, cue.s_near, cue.s_far)
        I = models.depth_cue(I, np.asarray(cue.colour, f32), so)
    return I


_INF = f32(np.inf)


def _lobe_cosine(N_dot_L: np.ndarray, N_dot_V: np.ndarray, L_dot_V: np.ndarray, blinn,
                 any_blinn: bool, all_blinn: bool) -> np.ndarray:
    """R·V (Phong) or N·H (Blinn) per sample, from the three dot products.

    The cosine is raised to n, which multiplies its relative rounding error by
    n (hundreds): it is formed in float64 from the float32 dot products and
    rounded once, which takes the native error at n = 108 from 8e-6 to 5e-6
    of the image maximum (against a float64 evaluation).
    """
    N_dot_L = N_dot_L.astype(np.float64)
    L_dot_V = L_dot_V.astype(np.float64)
    if all_blinn:
        lobe = models.halfway_dot_normal(N_dot_L, N_dot_V, L_dot_V)
    else:
        lobe = models.reflect_dot_view(N_dot_L, N_dot_V, L_dot_V)
        if any_blinn:
            lobe = np.where(blinn, models.halfway_dot_normal(N_dot_L, N_dot_V, L_dot_V), lobe)
    return lobe.astype(f32)


#: Mitsuba's float32 ray epsilons (``math::RayEpsilon``, ``ShadowEpsilon``):
#: 1500 and 15000 float32 ulps of 1.
RAY_EPSILON = f32(2.0**-24 * 1500)
SHADOW_EPSILON = f32(2.0**-24 * 15000)


def _shadow_origins(P: np.ndarray, N: np.ndarray) -> np.ndarray:
    """Shadow-ray origins: off the surface along N by ``(1 + max|p|)·RayEpsilon``.

    This is Mitsuba's ``spawn_ray_to`` offset, so grazing shadow edges fall
    the same way in both renderers. (Where N·L <= 0, the side N does not face
    the light, the light adds nothing anyway.)
    """
    largest = np.maximum(np.maximum(np.abs(P[:, 0]), np.abs(P[:, 1])), np.abs(P[:, 2]))
    return P + N * ((1 + largest) * RAY_EPSILON)[:, None]


def _shadowed(geometry: Geometry, origin: np.ndarray, light: DirectionalLight | PointLight,
              start: np.ndarray) -> np.ndarray:
    """Whether each shadow ray towards the light is blocked before it.

    As Mitsuba's ``spawn_ray_to``: the ray runs from the offset origin to
    the light (its direction taken from the offset origin, which decides
    grazing edges) and stops ``ShadowEpsilon`` short of it.
    """
    if isinstance(light, DirectionalLight):
        L = -np.asarray(light.direction, f32) / f32(np.linalg.norm(light.direction))
        return geometry.occluded(origin, vec_outer(np.ones(origin.shape[0], f32), L), _INF, start)
    to_light = np.asarray(light.position, f32) - origin
    dist = np.sqrt(dot(to_light, to_light))
    L = to_light / np.maximum(dist, f32(1e-12))[:, None]
    return geometry.occluded(origin, L, dist * (1 - SHADOW_EPSILON), start)


def _trace_tile(scene: Scene, geometry: Geometry, tables: ShadingTables, rows: slice, cols: slice,
                labels: bool = False) -> tuple[np.ndarray, np.ndarray | None]:
    """Radiance of every sample of a tile, ``(3, N)`` memory in camera order, and their labels.

    Labels (``(N, 1 + L)`` int32, see :class:`~phongref.film.SampleImage`)
    are only gathered when asked for.
    """
    r = scene.render
    origin, d = primary_rays(scene.camera, r.width, r.height, r.strata, rows, cols)
    idx, hits = geometry.trace(origin, d)
    count = d.shape[0]
    seen = np.zeros((idx.size, len(scene.lights)), dtype=bool) if labels else None
    if idx.size == count:  # every sample hit something
        radiance = np.ascontiguousarray(shade(hits, scene, tables, geometry, seen).T)  # (3, N) memory
    else:
        radiance = np.empty((3, count), dtype=f32)
        radiance[:] = tables.background[:, None]
        if idx.size:
            radiance[:, idx] = shade(hits, scene, tables, geometry, seen).T
    if not labels:
        return radiance, None
    lab = np.zeros((count, 1 + len(scene.lights)), dtype=np.int32)
    lab[:, 0] = NO_OBJECT
    lab[idx, 0] = hits.obj
    lab[idx, 1:] = seen
    return radiance, lab


def _render_tile(scene: Scene, geometry: Geometry, tables: ShadingTables, rows: slice, cols: slice
                 ) -> np.ndarray:
    k = scene.render.strata
    radiance, _ = _trace_tile(scene, geometry, tables, rows, cols)
    # Box filter: the mean of each pixel's k² stratum samples (contiguous slabs).
    band = radiance.reshape(3, k * k, -1).sum(axis=1) * f32(1 / (k * k))
    return band.reshape(3, rows.stop - rows.start, cols.stop - cols.start).transpose(1, 2, 0)


def _tiles(width: int, height: int, spp: int) -> list[tuple[slice, slice]]:
    """Tiles of at most BAND_SAMPLES samples: whole rows where they fit, else runs of columns,
    so memory stays bounded for any width and spp."""
    rows_per_tile = max(1, BAND_SAMPLES // (width * spp))
    cols_per_tile = min(width, max(1, BAND_SAMPLES // spp))
    return [(slice(i, min(i + rows_per_tile, height)), slice(j, min(j + cols_per_tile, width)))
            for i in range(0, height, rows_per_tile) for j in range(0, width, cols_per_tile)]


def render_samples(scene: Scene) -> SampleImage:
    """Render ``scene`` natively, keeping every sample and its labels.

    The label-aware comparison needs each sample, not only the pixels:
    see :mod:`phongref.film` for the sample grid. Memory grows with
    ``width·height·spp`` (about 20 bytes per sample plus 4 per light).

    Returns
    -------
    SampleImage
        Samples ``(H·k, W·k, 3)`` float32 and labels ``(H·k, W·k, 1 + L)``.
    """
    r = scene.render
    memory.require_memory(memory.native_samples_bytes(r.width, r.height, r.spp, len(scene.lights)),
                          f"a sample-by-sample native render of {r.width}×{r.height} at {r.spp} spp")
    k = r.strata
    geometry = Geometry(scene)
    tables = ShadingTables.from_scene(scene)
    n_labels = 1 + len(scene.lights)
    samples = np.empty((r.height * k, r.width * k, 3), dtype=f32)
    labels = np.empty((r.height * k, r.width * k, n_labels), dtype=np.int32)
    for rows, cols in _tiles(r.width, r.height, r.spp):
        radiance, lab = _trace_tile(scene, geometry, tables, rows, cols, labels=True)
        nr, nc = rows.stop - rows.start, cols.stop - cols.start
        # Camera order (b, a, row, col) → sample grid (row·k + b, col·k + a).
        grid = (slice(rows.start * k, rows.stop * k), slice(cols.start * k, cols.stop * k))
        samples[grid] = radiance.reshape(3, k, k, nr, nc).transpose(3, 1, 4, 2, 0).reshape(nr * k, nc * k, 3)
        labels[grid] = lab.reshape(k, k, nr, nc, n_labels).transpose(2, 0, 3, 1, 4).reshape(
            nr * k, nc * k, n_labels)
    return SampleImage(samples, labels, k)


def render(scene: Scene, *, threads: int | None = None,
           progress: Callable[[int, int], None] | None = None) -> np.ndarray:
    """Render ``scene`` natively.

    Parameters
    ----------
    scene
        A validated scene.
    threads
        Worker threads (default: the number of CPUs, at most 8).
    progress
        Called as ``progress(rows_done, rows_total)`` after each band.

    Returns
    -------
    numpy.ndarray
        Linear RGB, float32, shape ``(height, width, 3)``, row 0 at the top.
    """
    r = scene.render
    memory.require_memory(memory.native_render_bytes(r.width, r.height, r.spp, BAND_SAMPLES, threads),
                          f"a native render of {r.width}×{r.height} at {r.spp} spp")
    geometry = Geometry(scene)
    tables = ShadingTables.from_scene(scene)
    tiles = _tiles(r.width, r.height, r.spp)
    image = np.empty((r.height, r.width, 3), dtype=f32)
    threads = threads or min(os.cpu_count() or 1, 8)
    rows_done = 0

    def work(tile: tuple[slice, slice]) -> tuple[slice, slice]:
        rows, cols = tile
        image[rows, cols] = _render_tile(scene, geometry, tables, rows, cols)
        return tile

    def finished(tile: tuple[slice, slice]) -> None:
        nonlocal rows_done
        rows, cols = tile
        if cols.stop == r.width:  # a row band is complete with its last tile
            rows_done += rows.stop - rows.start
            if progress is not None:
                progress(rows_done, r.height)

    if threads == 1 or len(tiles) == 1:
        for tile in tiles:
            finished(work(tile))
        return image
    with ThreadPoolExecutor(threads) as pool:
        for tile in pool.map(work, tiles):
            finished(tile)
    return image
