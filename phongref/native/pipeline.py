"""The native renderer: camera samples → hits → shading → film → image.

Each stage is a plain function of arrays. Images are rendered in bands of
``BAND_SAMPLES`` samples (memory stays bounded whatever the image size), and
bands are spread over a thread pool: numpy and the numba kernels
(:mod:`phongref.native.kernels`, in renders large enough for them) release the
GIL inside their loops. On the 2-vCPU development VM that gains little: the
passes over a band stream memory, and its two vCPUs share one core's caches
and bandwidth (a compute-bound numba loop runs 2× faster on two threads there,
a streaming one 0.95×). Smaller bands fit the cache better but cost more
Python per sample: 64k was the fastest of 8k–128k.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from typing import TYPE_CHECKING

import numpy as np

from phongref import memory
from phongref.native.camera import primary_rays
from phongref.native.film import LABEL_LIGHTS, NO_OBJECT, SampleImage
from phongref.native.heap import keep_freed_memory
from phongref.native.hits import Hits
from phongref.native.margins import camera_spread, sample_margins
from phongref.native.materials import ShadingTables
from phongref.native.shading import bake_meshes, shade_hits
from phongref.native.shapes import Geometry, kernels_pay
from phongref.scene import Scene
from phongref.scene.textures import label_cells

if TYPE_CHECKING:  # the rasterizer's numba kernels load only when a render asks for it
    from phongref.native.raster import Rasterizer

__all__ = ["render", "render_samples", "BAND_SAMPLES"]

#: Samples per tile: small enough for the working set to stay in cache.
BAND_SAMPLES = 65536

f32 = np.float32


#: Perturbed renders a Whitted sample image takes to measure each sample's sensitivity.
SENSITIVITY_SEEDS = 2


def _prepare_heap(samples: int) -> None:
    """Keep freed band memory in the heap for a large render (:mod:`phongref.native.heap`: numpy's
    temporaries otherwise page-fault, and the faults serialise the tile threads)."""
    if kernels_pay(samples):
        keep_freed_memory()


def _trace_tile(scene: Scene, geometry: Geometry, tables: ShadingTables, baked: dict[int, np.ndarray],
                rows: slice, cols: slice, labels: bool = False, raster: Rasterizer | None = None,
                perturb: np.random.Generator | None = None
                ) -> tuple[np.ndarray, np.ndarray | None, np.ndarray | None, np.ndarray | None]:
    """Radiance of every sample of a tile, ``(3, N)`` memory in camera order, their labels and margins.

    Labels (``(N, 2 + L)`` int32), their margins (``(N, 2 + L)`` float32,
    :mod:`phongref.native.margins`) and, for Whitted, the smallest margin of
    each sample's ray tree ``(N,)`` (see :class:`~phongref.native.film.SampleImage`)
    are only gathered when asked for; ``perturb`` goes to the Whitted tracer.
    """
    r = scene.render
    origin, d = primary_rays(scene.camera, r.width, r.height, r.strata, rows, cols)
    if r.integrator == "whitted":
        from phongref.native.whitted import trace_whitted

        radiance, tree = trace_whitted(scene, geometry, tables, origin, d, labels=labels, perturb=perturb)
        radiance = np.ascontiguousarray(radiance.T)
        if not labels:
            return radiance, None, None, None
        lab = np.zeros((d.shape[0], LABEL_LIGHTS + len(scene.lights)), dtype=np.int32)
        lab[:, 0] = np.where(tree[1] >= 0, tree[1], NO_OBJECT)
        lab[:, 1] = tree[0]  # the ray-tree path (see phongref.native.whitted)
        lab[:, LABEL_LIGHTS:] = tree[2]
        return radiance, lab, tree[3], tree[4]  # the camera node's margins, the tree's smallest
    count = d.shape[0]
    idx, hits, shaded, seen = _shade_rays(scene, geometry, tables, baked, origin, d, rows, cols, raster,
                                          labels)
    if idx.size == count:  # every sample hit something
        # (3, N) memory
        radiance = np.ascontiguousarray(shaded.T)
    else:
        radiance = np.empty((3, count), dtype=f32)
        radiance[:] = tables.background[:, None]
        if idx.size:
            radiance[:, idx] = shaded.T
    if not labels:
        return radiance, None, None, None
    lab = np.zeros((count, LABEL_LIGHTS + len(scene.lights)), dtype=np.int32)
    lab[:, :LABEL_LIGHTS] = NO_OBJECT
    lab[idx, 0] = hits.obj
    lab[idx, 1] = prim_labels(scene, hits)
    lab[idx, LABEL_LIGHTS:] = seen
    so, sd = camera_spread(scene)
    margins, _, _ = sample_margins(scene, geometry, origin, d, idx, hits, so, sd, baked)
    return radiance, lab, margins, None


def _shade_rays(scene: Scene, geometry: Geometry, tables: ShadingTables, baked: dict[int, np.ndarray],
                origin: np.ndarray, d: np.ndarray, rows: slice, cols: slice, raster: Rasterizer | None,
                labels: bool) -> tuple[np.ndarray, Hits, np.ndarray, np.ndarray | None]:
    """The local model along a tile's camera rays: the rays that hit, their hits, their radiance
    ``(M, 3)`` and (with ``labels``) which lights each sees."""
    if raster is None:
        idx, hits = geometry.trace(origin, d, want_uv=tables.needs_uv)
    else:
        idx, hits = raster.trace(origin, d, rows, cols, want_uv=tables.needs_uv)
    seen = np.zeros((idx.size, len(scene.lights)), dtype=bool) if labels else None
    shaded = shade_hits(hits, scene, tables, geometry, baked, seen) if idx.size else np.zeros((0, 3), f32)
    return idx, hits, shaded, seen


def prim_labels(scene: Scene, hits) -> np.ndarray:
    """The labels' second column for each hit: the triangle (meshes, else -1), or the texel cell
    where the map of :func:`~phongref.scene.textures.label_cells` jumps (with the triangle, on a mesh)."""
    prim = np.array(hits.prim, dtype=np.int32)
    cells = label_cells(scene)
    if cells:
        from phongref.native.textures import texel_cell

        # A bump map's normal jumps between the bilinear cells of its height map, a nearest map's
        # between its texels, a checkerboard's colour between its cells: the cell is a label there
        # (in the triangle's column: like triangle edges, cell edges are everywhere).
        for i, (tex, mesh) in cells.items():
            rows = np.flatnonzero(hits.obj == i)
            prim[rows] = texel_cell(tex, hits.uv[rows], hits.prim[rows] if mesh else None)
    return prim


def _render_tile(scene: Scene, geometry: Geometry, tables: ShadingTables, baked: dict[int, np.ndarray],
                 rows: slice, cols: slice, out: np.ndarray, raster: Rasterizer | None = None) -> None:
    """Render a tile into ``out``, its ``(rows, cols)`` view of the image."""
    r = scene.render
    k = r.strata
    if r.integrator == "local" and geometry.kernels:
        # The hits' radiance goes straight into the pixels (background, box filter: one kernel pass).
        from phongref.native.kernels import film_tile

        origin, d = primary_rays(scene.camera, r.width, r.height, k, rows, cols)
        idx, _, shaded, _ = _shade_rays(scene, geometry, tables, baked, origin, d, rows, cols, raster, False)
        film_tile(np.require(shaded.T, f32, ["C", "W"]), idx, d.shape[0], tables.background, k,
                  f32(1 / (k * k)), out)
        return
    radiance, *_ = _trace_tile(scene, geometry, tables, baked, rows, cols, raster=raster)
    out[...] = filter_tile(radiance, k, rows.stop - rows.start, cols.stop - cols.start)


def filter_tile(radiance: np.ndarray, k: int, nr: int, nc: int) -> np.ndarray:
    """The box filter: the mean of each pixel's k² stratum samples, ``(3, k²·nr·nc)`` camera order →
    ``(nr, nc, 3)`` (:func:`~phongref.native.kernels.film_tile` in one pass)."""
    # The strata are contiguous slabs: summed slab by slab, in float32.
    band = radiance.reshape(3, k * k, -1).sum(axis=1) * f32(1 / (k * k))
    return band.reshape(3, nr, nc).transpose(1, 2, 0)


def _tiles(width: int, height: int, spp: int) -> list[tuple[slice, slice]]:
    """Tiles of at most BAND_SAMPLES samples: whole rows where they fit, else runs of columns,
    so memory stays bounded for any width and spp."""
    rows_per_tile = max(1, BAND_SAMPLES // (width * spp))
    cols_per_tile = min(width, max(1, BAND_SAMPLES // spp))
    return [(slice(i, min(i + rows_per_tile, height)), slice(j, min(j + cols_per_tile, width)))
            for i in range(0, height, rows_per_tile) for j in range(0, width, cols_per_tile)]


def _prepare(scene: Scene, raster: str | None
             ) -> tuple[Geometry, ShadingTables, dict[int, np.ndarray], Rasterizer | None]:
    """What every render of ``scene`` starts from: its geometry, shading tables, baked meshes
    (flat and Gouraud) and, with ``raster``, the scanline rasterizer."""
    geometry = Geometry(scene)
    tables = ShadingTables.from_scene(scene)
    return geometry, tables, bake_meshes(scene, tables, geometry), _rasterizer(scene, geometry, raster)


def _rasterizer(scene: Scene, geometry: Geometry, raster: str | None) -> Rasterizer | None:
    if raster is None:
        return None
    if scene.render.integrator == "whitted":
        from phongref.errors import PhongrefError

        raise PhongrefError(f"{scene.source}: render.integrator: the scanline rasterizer shades what the eye "
                            "sees and traces no reflected or refracted rays; render a whitted scene with the "
                            "ray caster (--renderer native)")
    from phongref.native.raster import Rasterizer

    return Rasterizer(scene, geometry, raster)


def render_samples(scene: Scene, raster: str | None = None) -> SampleImage:
    """Render ``scene`` natively, keeping every sample and its labels.

    ``raster`` (``"perspective"`` or ``"screen"``) scan-converts the meshes
    with :class:`~phongref.native.raster.Rasterizer` in that interpolation
    mode instead of ray casting them.

    The label-aware comparison needs each sample, not only the pixels:
    see :mod:`phongref.native.film` for the sample grid. Memory grows with
    ``width·height·spp`` (about 28 bytes per sample plus 8 per light).

    Returns
    -------
    SampleImage
        Samples ``(H·k, W·k, 3)`` float32, labels ``(H·k, W·k, 2 + L)`` and
        their margins (:mod:`phongref.native.margins`), same shape, float32.
    """
    r = scene.render
    memory.require_render_memory(memory.native_samples_bytes(r.width, r.height, r.spp, len(scene.lights)),
                                 f"a sample-by-sample native render of {r.width}×{r.height} at {r.spp} spp",
                                 scene, "native")
    _prepare_heap(r.width * r.height * r.spp)
    k = r.strata
    geometry, tables, baked, rasterizer = _prepare(scene, raster)
    n_labels = LABEL_LIGHTS + len(scene.lights)
    samples = np.empty((r.height * k, r.width * k, 3), dtype=f32)
    labels = np.empty((r.height * k, r.width * k, n_labels), dtype=np.int32)
    margins = np.empty((r.height * k, r.width * k, n_labels), dtype=f32)
    whitted = r.integrator == "whitted"
    sensitivity = np.zeros((r.height * k, r.width * k), dtype=f32) if whitted else None
    tree_margins = np.zeros((r.height * k, r.width * k), dtype=f32) if whitted else None

    def to_grid(x: np.ndarray, nr: int, nc: int) -> np.ndarray:
        # Camera order (b, a, row, col) → sample grid (row·k + b, col·k + a).
        c = x.shape[0]
        return x.reshape(c, k, k, nr, nc).transpose(3, 1, 4, 2, 0).reshape(nr * k, nc * k, c)

    for tile, (rows, cols) in enumerate(_tiles(r.width, r.height, r.spp)):
        radiance, lab, marg, tree = _trace_tile(scene, geometry, tables, baked, rows, cols, labels=True,
                                                raster=rasterizer)
        nr, nc = rows.stop - rows.start, cols.stop - cols.start
        grid = (slice(rows.start * k, rows.stop * k), slice(cols.start * k, cols.stop * k))
        samples[grid] = to_grid(radiance, nr, nc)
        labels[grid] = to_grid(np.ascontiguousarray(lab.T), nr, nc)
        margins[grid] = to_grid(np.ascontiguousarray(marg.T), nr, nc)
        if tree is not None:
            tree_margins[grid] = to_grid(tree[None], nr, nc)[..., 0]
        # How far the ray tree moves each sample when every bounce is perturbed by a few ulps
        # (the largest of SENSITIVITY_SEEDS tries; docs/design.md, "Ill-conditioned samples").
        for seed in range(SENSITIVITY_SEEDS) if whitted else ():
            moved, *_ = _trace_tile(scene, geometry, tables, baked, rows, cols,
                                    perturb=np.random.default_rng((seed, tile)))
            change = np.abs(to_grid(moved, nr, nc) - samples[grid]).max(axis=-1)
            sensitivity[grid] = np.maximum(sensitivity[grid], change)
    return SampleImage(samples, labels, k, sensitivity, margins, tree_margins)


def render_terms(scene: Scene, raster: str | None = None) -> dict[str, np.ndarray]:
    """Each term of the model as its own image (:mod:`phongref.native.terms`), box-filtered like a render.

    Returns ``{name: (H, W, 3) float32}`` in the order of
    :func:`~phongref.native.terms.term_names`; the images sum to
    :func:`render`'s up to float32 rounding. ``raster`` as in :func:`render`.
    """
    from phongref.native.terms import term_index, term_names

    r = scene.render
    names = term_names(scene)
    memory.require_render_memory(memory.native_terms_bytes(r.width, r.height, r.spp, len(names)),
                                 f"the {len(names)} term images of {r.width}×{r.height} at {r.spp} spp",
                                 scene, "native")
    _prepare_heap(r.width * r.height * r.spp)
    k = r.strata
    geometry, tables, baked, rasterizer = _prepare(scene, raster)
    baked_terms = bake_meshes(scene, tables, geometry, terms=True) if baked else {}
    images = np.zeros((len(names), r.height, r.width, 3), dtype=f32)
    background = term_index(scene)["background"]
    for rows, cols in _tiles(r.width, r.height, r.spp):
        origin, d = primary_rays(scene.camera, r.width, r.height, k, rows, cols)
        terms = np.zeros((len(names), d.shape[0], 3), dtype=f32)
        if r.integrator == "whitted":
            from phongref.native.whitted import trace_whitted

            trace_whitted(scene, geometry, tables, origin, d, terms=terms)
        else:
            if rasterizer is None:
                idx, hits = geometry.trace(origin, d, want_uv=tables.needs_uv)
            else:
                idx, hits = rasterizer.trace(origin, d, rows, cols, want_uv=tables.needs_uv)
            terms[background] = tables.background
            terms[background, idx] = 0
            if idx.size:
                parts = np.zeros((len(names), idx.size, 3), dtype=f32)
                shade_hits(hits, scene, tables, geometry, baked, terms=parts, baked_terms=baked_terms)
                terms[:, idx] = parts
        nr, nc = rows.stop - rows.start, cols.stop - cols.start
        # Camera order (b, a, row, col): the mean over the k² strata, in float64 rounded once.
        images[:, rows, cols] = terms.reshape(len(names), k * k, nr, nc, 3).mean(axis=1, dtype=np.float64)
    return dict(zip(names, images, strict=True))


def render(scene: Scene, *, threads: int | None = None,
           progress: Callable[[int, int], None] | None = None, raster: str | None = None) -> np.ndarray:
    """Render ``scene`` natively.

    Parameters
    ----------
    scene
        A validated scene.
    raster
        ``None`` (ray cast everything) or an interpolation mode of the
        scanline rasterizer, ``"perspective"`` or ``"screen"``, which then
        scan-converts the meshes (:mod:`phongref.native.raster`).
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
    memory.require_render_memory(memory.native_render_bytes(r.width, r.height, r.spp, BAND_SAMPLES, threads),
                                 f"a native render of {r.width}×{r.height} at {r.spp} spp", scene, "native")
    _prepare_heap(r.width * r.height * r.spp)
    geometry, tables, baked, rasterizer = _prepare(scene, raster)
    tiles = _tiles(r.width, r.height, r.spp)
    image = np.empty((r.height, r.width, 3), dtype=f32)
    threads = threads or min(os.cpu_count() or 1, 8)
    rows_done = 0

    def work(tile: tuple[slice, slice]) -> tuple[slice, slice]:
        rows, cols = tile
        _render_tile(scene, geometry, tables, baked, rows, cols, image[rows, cols], rasterizer)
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
