"""The native renderer: camera samples → hits → shading → film → image.

Each stage is a plain function of arrays. Images are rendered in bands of
rows small enough to stay in cache (memory stays bounded whatever the image
size), and bands are spread over a thread pool: numpy releases the GIL inside
its array loops, so two cores render nearly twice as fast.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass

import numpy as np

from phongref import models
from phongref.camera import primary_rays
from phongref.models import dot
from phongref.scene import DirectionalLight, PointLight, Scene
from phongref.shapes import Geometry, Hits

__all__ = ["render", "shade", "ShadingTables"]

#: Samples per band: small enough for the working set to stay in cache.
BAND_SAMPLES = 32768

f32 = np.float32


@dataclass
class ShadingTables:
    """The scene's materials and lights as arrays, indexed by material id."""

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

        def col(attr: str, dtype=f32) -> np.ndarray:
            return np.array([getattr(m, attr) for m in mats], dtype=dtype)

        return cls(ki=col("ki"), ka=col("ka"), kd=col("kd"), ks=col("ks"), n=col("n"),
                   Od=col("Od"), Os=col("Os"),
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


def shade(hits: Hits, scene: Scene, tables: ShadingTables, geometry: Geometry | None = None
          ) -> np.ndarray:
    """Radiance of each hit under the local model (Foley et al. eq. 16.15 plus emission).

    ``hits`` must be flat (one leading axis) and all valid. With
    ``scene.render.shadows`` a shadow ray against ``geometry`` decides each
    light's visibility. Depth cueing, when the scene asks for it, is applied
    last, by the distance from the eye.
    """
    m = hits.material
    N, V, P = hits.n, hits.v, hits.p
    Od, Os = tables.Od[m], tables.Os[m]
    kd, ks, n = tables.kd[m], tables.ks[m], tables.n[m]
    I = models.emission(tables.ki[m]) + models.ambient(tables.Ia, tables.ka[m], Od)
    blinn = tables.blinn[m]
    any_blinn, any_phong = bool(blinn.any()), not bool(blinn.all())
    for light in scene.lights:
        Ip = np.asarray(light.intensity, f32)
        if isinstance(light, DirectionalLight):
            L = np.broadcast_to(-np.asarray(light.direction, f32)
                                / f32(np.linalg.norm(light.direction)), P.shape)
            dist = np.full(P.shape[:-1], np.inf, f32)
            fatt_Ip = Ip
        else:
            to_light = np.asarray(light.position, f32) - P
            dist = np.sqrt(dot(to_light, to_light))
            L = to_light / dist[..., None]
            fatt_Ip = _fatt(light, dist)[..., None] * Ip
        N_dot_L = dot(N, L)
        if scene.render.shadows and geometry is not None:
            N_dot_L = np.where(_shadowed(geometry, P, N, L, dist, N_dot_L), f32(0), N_dot_L)
        lobe = np.zeros_like(N_dot_L)
        if any_phong:
            lobe = dot(models.reflect(L, N), V)
        if any_blinn:
            lobe = np.where(blinn, dot(N, models.halfway(L, V)), lobe)
        I += models.lambert_diffuse(fatt_Ip, kd, Od, N_dot_L)
        I += models.phong_specular(fatt_Ip, ks, Os, lobe, n, N_dot_L)
    cue = scene.depth_cue
    if cue is not None:
        so = models.depth_cue_factor(hits.t, cue.near, cue.far, cue.s_near, cue.s_far)
        I = models.depth_cue(I, np.asarray(cue.colour, f32), so)
    return I.astype(f32, copy=False)


def _shadowed(geometry: Geometry, P: np.ndarray, N: np.ndarray, L: np.ndarray,
              dist: np.ndarray, N_dot_L: np.ndarray) -> np.ndarray:
    """Shadow rays towards the light for the points that face it."""
    lit = N_dot_L > 0
    out = np.zeros(lit.shape, dtype=bool)
    if not lit.any():
        return out
    p, n = P[lit], N[lit]
    # Leave the surface along N (the light's side) by a scale-aware epsilon.
    eps = f32(1e-4) * (1 + np.abs(p).max(axis=-1))
    origin = p + eps[..., None] * n
    out[lit] = geometry.occluded(origin, L[lit], dist[lit] * f32(1 - 1e-4) - eps)
    return out


def _render_band(scene: Scene, geometry: Geometry, tables: ShadingTables, rows: slice
                 ) -> np.ndarray:
    r = scene.render
    k = r.strata
    origin, d = primary_rays(scene.camera, r.width, r.height, k, rows)
    band_shape = d.shape[:2]
    d = d.reshape(-1, 3)
    hits = geometry.trace(origin, d)
    valid = hits.valid
    radiance = np.empty(d.shape, dtype=f32)
    radiance[:] = tables.background
    if valid.any():
        sel = Hits(t=hits.t[valid], p=hits.p[valid], n=hits.n[valid], v=hits.v[valid],
                   uv=hits.uv[valid], material=hits.material[valid])
        radiance[valid] = shade(sel, scene, tables, geometry)
    # Box filter: the mean of each pixel's k² stratum samples.
    return radiance.reshape(*band_shape, k * k, 3).mean(axis=2, dtype=f32)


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
    geometry = Geometry(scene)
    tables = ShadingTables.from_scene(scene)
    rows_per_band = max(1, BAND_SAMPLES // (r.width * r.spp))
    bands = [slice(i, min(i + rows_per_band, r.height)) for i in range(0, r.height, rows_per_band)]
    image = np.empty((r.height, r.width, 3), dtype=f32)
    threads = threads or min(os.cpu_count() or 1, 8)
    done = 0

    def work(rows: slice) -> slice:
        image[rows] = _render_band(scene, geometry, tables, rows)
        return rows

    if threads == 1 or len(bands) == 1:
        results = map(work, bands)
    else:
        pool = ThreadPoolExecutor(threads)
        results = pool.map(work, bands)
    try:
        for rows in results:
            done += rows.stop - rows.start
            if progress is not None:
                progress(done, r.height)
    finally:
        if threads != 1 and len(bands) != 1:
            pool.shutdown(wait=True, cancel_futures=True)
    return image
