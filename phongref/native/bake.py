"""Baking a tangent-space normal map from a high-poly mesh onto a low-poly one's uv layout.

For every texel centre ``((i + ½)/W, (j + ½)/H)`` of the low-poly mesh's uv
layout (row ``j`` at ``v = (j + ½)/H``: no flip, as the renderers read it):

1. find the low-poly triangle whose uv triangle covers it (:func:`uv_coverage`)
   and its barycentrics, hence the surface point ``P`` and the interpolated,
   normalised normal ``N``;
2. cast a ray from ``P + cage·N`` along ``−N`` against the high-poly mesh
   (its BVH), keep the front-facing hit (the high-poly face normal against
   the ray) nearest the low-poly surface (``|t − cage|`` least) within
   ``cage + max_distance``;
3. express the high-poly's interpolated normal there in the low-poly's
   tangent frame — ``s = normalize(dp_du − N(N·dp_du))`` of the triangle's
   uv derivatives, ``t = N × s`` (:func:`phongref.models.tangent_frame`), the
   frame both renderers decode a normal map in — and store ``(n + 1)/2``.

Texels no triangle covers are filled from the nearest covered texel
(dilation), so bilinear lookups along uv seams do not blend in background;
covered texels whose ray finds no high-poly surface get the flat normal
(0.5, 0.5, 1) and are counted.

This is what Blender's "selected to active" bake does with a cage, in the
frame Mitsuba 3.9.1 uses (per-face ``dp_du``): a map baked by a tool in the
MikkTSpace frame decodes slightly wrong here, and this one there.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Protocol

import numba
import numpy as np

from phongref import models
from phongref.errors import PhongrefError
from phongref.linalg import norm
from phongref.memory import bake_bytes, require_memory

__all__ = ["BakeError", "BakeWarning", "BakeResult", "bake_normal_map", "uv_coverage",
           "write_normal_map", "MAX_BAKE_SIZE"]

#: The largest map phongref bakes, per side.
MAX_BAKE_SIZE = 8192
#: How many surfaces one cage ray goes through, at most, looking for the one nearest the low-poly surface.
_MAX_CROSSINGS = 16
#: The largest cage or ray distance (phongref's coordinate bound).
MAX_BAKE_DISTANCE = 1e6


class BakeError(PhongrefError):
    """A bake that cannot be made: no uvs, no overlap, a bad size."""


class BakeWarning(UserWarning):
    """A bake that was made but may be wrong: overlapping uvs, texels that missed the high-poly mesh."""


class _MeshLike(Protocol):
    vertices: np.ndarray
    faces: np.ndarray
    normals: np.ndarray
    uvs: np.ndarray | None


@dataclass(frozen=True)
class BakeResult:
    """A baked normal map and how it went.

    ``rgb`` ``(H, W, 3)`` float64 in [0, 1], ``(n + 1)/2`` of the tangent-space
    normal, row 0 at v = 0. ``covered``: texels a low-poly triangle covers;
    ``hit``: covered texels whose ray found the high-poly mesh. ``overlap``:
    texels more than one triangle covers.
    """

    rgb: np.ndarray
    covered: np.ndarray
    hit: np.ndarray
    overlap: int
    cage: float
    max_distance: float

    @property
    def normals(self) -> np.ndarray:
        """The tangent-space normals ``2·rgb − 1``, ``(H, W, 3)``."""
        return 2.0 * self.rgb - 1.0

    def summary(self) -> str:
        """One line: the size, how much the uvs cover, how much found the high-poly mesh."""
        h, w = self.covered.shape
        covered = int(self.covered.sum())
        return (f"{w}x{h} texels, {covered / (w * h):.1%} covered by the low-poly uvs, "
                f"{int(self.hit.sum()) / max(covered, 1):.1%} of those found the high-poly surface "
                f"(cage {self.cage:g}, max distance {self.max_distance:g})")


@numba.njit(cache=True, nogil=True)
def _coverage_kernel(uvs, faces, width, height, owner, bary, count):  # pragma: no cover - compiled
    eps = 1e-12
    for f in range(faces.shape[0]):
        a, b, c = faces[f, 0], faces[f, 1], faces[f, 2]
        # Texel space: texel (i, j) has its centre at (i + ½, j + ½).
        ax, ay = uvs[a, 0] * width, uvs[a, 1] * height
        bx, by = uvs[b, 0] * width, uvs[b, 1] * height
        cx, cy = uvs[c, 0] * width, uvs[c, 1] * height
        area = (bx - ax) * (cy - ay) - (by - ay) * (cx - ax)
        if area == 0.0:
            continue
        inv = 1.0 / area
        i0 = max(0, int(math.floor(min(ax, bx, cx) - 0.5)))
        i1 = min(width - 1, int(math.ceil(max(ax, bx, cx) - 0.5)))
        j0 = max(0, int(math.floor(min(ay, by, cy) - 0.5)))
        j1 = min(height - 1, int(math.ceil(max(ay, by, cy) - 0.5)))
        for j in range(j0, j1 + 1):
            py = j + 0.5
            for i in range(i0, i1 + 1):
                px = i + 0.5
                w1 = ((px - ax) * (cy - ay) - (py - ay) * (cx - ax)) * inv
                w2 = ((bx - ax) * (py - ay) - (by - ay) * (px - ax)) * inv
                w0 = 1.0 - w1 - w2
                if w0 < -eps or w1 < -eps or w2 < -eps:
                    continue
                if owner[j, i] < 0:
                    owner[j, i] = f
                    bary[j, i, 0] = w1
                    bary[j, i, 1] = w2
                if w0 > 1e-6 and w1 > 1e-6 and w2 > 1e-6:  # strictly inside: shared edges do not count
                    count[j, i] += 1


def uv_coverage(uvs: np.ndarray, faces: np.ndarray, width: int, height: int
                ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Which triangle's uv triangle covers each texel centre, and where.

    Returns ``owner`` ``(H, W)`` int32 (the first covering triangle, -1 for
    none), ``bary`` ``(H, W, 2)`` float64 ``(b1, b2)`` of the centre in it, and
    ``count`` ``(H, W)`` int32: how many triangles hold the centre strictly
    inside (more than 1 where uvs overlap). Texel centres on a shared edge
    belong to the first triangle.
    """
    owner = np.full((height, width), -1, np.int32)
    bary = np.zeros((height, width, 2), np.float64)
    count = np.zeros((height, width), np.int32)
    _coverage_kernel(np.ascontiguousarray(uvs, np.float64), np.ascontiguousarray(faces, np.int64),
                     width, height, owner, bary, count)
    return owner, bary, count


def _extent(vertices: np.ndarray) -> float:
    return float(norm(vertices.max(axis=0).astype(np.float64) - vertices.min(axis=0)))


def bake_normal_map(high: _MeshLike, low: _MeshLike, size: int | tuple[int, int] = 1024,
                    cage: float | None = None, max_distance: float | None = None,
                    names: tuple[str, str] = ("HIGH", "LOW")) -> BakeResult:
    """Bake ``high``'s normals into ``low``'s uv layout as a tangent-space normal map (module doc).

    Parameters
    ----------
    high, low
        Meshes in the same space (vertices, faces, unit vertex normals; ``low``
        needs uvs): a :class:`~phongref.scene.meshes.Mesh` or a scene's
        :class:`~phongref.scene.MeshObject`.
    size
        The map's width and height in texels (one number: square).
    cage
        How far out along the low-poly normal each ray starts. Default: 2 % of
        the low-poly mesh's bounding-box diagonal.
    max_distance
        How far below the cage surface a hit may lie (the ray's length is
        ``cage + max_distance``). Default: twice the cage.
    names
        What to call the two meshes in messages (their files).

    Raises
    ------
    BakeError
        No uvs on ``low``, a size out of range, uvs covering no texel, or
        meshes that do not overlap (fewer than half the covered texels find
        the high-poly surface).
    """
    from phongref.native.bvh import build_bvh

    hi_name, lo_name = names
    width, height = (size, size) if isinstance(size, int) else size
    for what, n in (("width", width), ("height", height)):
        if isinstance(n, bool) or not isinstance(n, int | np.integer) or not 1 <= n <= MAX_BAKE_SIZE:
            raise BakeError(f"size: the map's {what} must be a whole number in 1..{MAX_BAKE_SIZE}, got {n!r}")
    if low.uvs is None:
        raise BakeError(f"{lo_name}: the low-poly mesh has no uvs: a normal map is laid out in them")
    lo_v = np.asarray(low.vertices, np.float32).astype(np.float64)
    extent = _extent(lo_v)
    if cage is None:
        cage = 0.02 * extent
    if max_distance is None:
        max_distance = 2.0 * cage
    for what, value in (("cage", cage), ("max-distance", max_distance)):
        if not math.isfinite(value) or value < 0:
            raise BakeError(f"--{what}: must be a finite distance >= 0, got {value!r}")
        if value > MAX_BAKE_DISTANCE:
            raise BakeError(f"--{what}: {value:g} is beyond ±{MAX_BAKE_DISTANCE:g} (float32 rays would lose "
                            "the surface)")
    if cage <= 0:
        raise BakeError("--cage: must be > 0: each ray starts on the low-poly surface moved out by the cage, "
                        "and a ray that starts on a surface cannot see it")
    try:  # refused before the first full-map array is allocated
        n_texels, n_faces = (f"{n:,}".replace(",", " ") for n in (width * height, len(high.faces)))
        require_memory(bake_bytes(width, height, len(high.faces), len(high.vertices)),
                       f"--size {width}x{height}: baking a normal map of {n_texels} texels from {n_faces} "
                       "triangles")
    except PhongrefError as refused:
        raise BakeError(str(refused)) from None
    owner, bary, count = uv_coverage(low.uvs, low.faces, width, height)
    covered = owner >= 0
    if not covered.any():
        raise BakeError(f"{lo_name}: its uvs cover no texel of the {width}x{height} map "
                        "(all outside [0, 1]² or degenerate)")
    overlap = int((count > 1).sum())
    if overlap:
        warnings.warn(f"{lo_name}: {overlap} texels lie in more than one triangle's uvs (overlapping "
                      "uvs): each takes the first triangle's normal", BakeWarning, stacklevel=2)

    del count  # the full-map arrays are most of a large bake's memory: only owner and bary go on
    from phongref.native.shapes import uv_tangents

    dp_du, _ = uv_tangents(low.vertices, low.faces, low.uvs)
    lo_n = np.asarray(low.normals, np.float32).astype(np.float64)
    hi_v = np.asarray(high.vertices, np.float32)
    hi_f = np.asarray(high.faces, np.int32)
    bvh = build_bvh(hi_v, hi_f)
    e = hi_v.astype(np.float64)[hi_f]
    hi_ng = np.cross(e[:, 1] - e[:, 0], e[:, 2] - e[:, 0])
    del e
    hi_n = np.asarray(high.normals, np.float32).astype(np.float64)
    low_mesh = (lo_v, lo_n, np.asarray(low.faces), dp_du, extent)
    high_mesh = (hi_v, hi_f, hi_n, hi_ng, bvh)
    texels = np.flatnonzero(covered)  # row-major, as np.nonzero(covered)
    rgb = np.empty((height, width, 3))
    hit_map = np.zeros((height, width), bool)
    # Texel by texel the bake is independent of its neighbours: in chunks its working set (~500 B per
    # texel) stays bounded whatever the size. Chunks start at whole packets of the BVH's rays, whose
    # ties between two triangles at one t go by packet (identical to one pass at 1024² to 2048²).
    for start in range(0, texels.size, _BAKE_CHUNK):
        rows, cols = np.divmod(texels[start:start + _BAKE_CHUNK], width)
        n_l, hit = _bake_texels(owner[rows, cols], bary[rows, cols], low_mesh, high_mesh, cage, max_distance)
        rgb[rows, cols] = 0.5 * n_l + 0.5
        hit_map[rows, cols] = hit
    hits, n_covered = int(hit_map.sum()), int(texels.size)
    del owner, bary, texels, bvh
    if hits < 0.5 * n_covered:
        raise BakeError(f"{hi_name} and {lo_name} do not overlap: only {hits} of {n_covered} covered "
                        f"texels ({hits / n_covered:.1%}) found the high-poly surface within the cage "
                        f"{cage:g} and max distance {max_distance:g} (they must be in the same place and "
                        f"scale; or raise --cage / --max-distance)")
    if hits < n_covered:
        warnings.warn(f"{hi_name}: {n_covered - hits} of {n_covered} covered texels found no high-poly "
                      f"surface within the cage {cage:g} and max distance {max_distance:g}; they are flat "
                      "(0.5, 0.5, 1)", BakeWarning, stacklevel=2)
    _dilate(rgb, covered)
    return BakeResult(rgb, covered, hit_map, overlap, float(cage), float(max_distance))


#: Covered texels baked at a time (:func:`bake_normal_map`): ~130 MiB of working set.
_BAKE_CHUNK = 1 << 18


def _bake_texels(face: np.ndarray, b: np.ndarray, low_mesh: tuple, high_mesh: tuple, cage: float,
                 max_distance: float) -> tuple[np.ndarray, np.ndarray]:
    """The tangent-space normal ``(n, 3)`` of texels lying in low-poly triangles ``face`` at barycentrics
    ``b`` ``(n, 2)``, and whether each found the high-poly surface (steps 1–3 of the module doc)."""
    lo_v, lo_n, lo_f, dp_du, extent = low_mesh
    hi_v, hi_f, hi_n, hi_ng, bvh = high_mesh
    corners = lo_f[face]
    w = np.stack([1.0 - b[:, 0] - b[:, 1], b[:, 0], b[:, 1]], axis=1)
    P = np.einsum("nk,nkc->nc", w, lo_v[corners])
    N = np.einsum("nk,nkc->nc", w, lo_n[corners])
    N /= np.maximum(np.linalg.norm(N, axis=1, keepdims=True), 1e-300)
    s, t = models.tangent_frame(N, dp_du[face])
    origin = P + cage * N
    direction = -N
    length = cage + max_distance
    found = np.full(len(P), -1, np.int32)
    hit_b = np.zeros((len(P), 2), np.float64)
    best = np.full(len(P), np.inf)  # |t − cage| of the best front face so far
    travelled = np.zeros(len(P))
    todo = np.arange(len(P))
    o = origin.copy()
    # Every surface crossed by the ray, in order, until the first front face beyond the low-poly
    # surface (t ≥ cage): of the front faces met, the one nearest the low-poly surface wins. The
    # first hit from the cage alone (Blender's rule) takes a neighbouring bump that rises above
    # the cage ray's start where a surface is crinkled (a mesh baked onto itself then is not flat).
    for _ in range(_MAX_CROSSINGS):
        if not todo.size:
            break
        t_hit, prim, _, _ = bvh.intersect(o[todo], direction[todo], length - travelled[todo])
        ok = prim >= 0
        todo, t_hit, prim = todo[ok], t_hit[ok].astype(np.float64), prim[ok]
        t_total = travelled[todo] + t_hit
        front = np.einsum("nc,nc->n", hi_ng[prim], direction[todo]) < 0
        closer = front & (np.abs(t_total - cage) < best[todo])
        better = todo[closer]
        best[better] = np.abs(t_total[closer] - cage)
        found[better] = prim[closer]
        hit_b[better] = _exact_barycentrics(hi_v, hi_f, prim[closer], o[better], direction[better])
        go_on = ~(front & (t_total >= cage))  # past the low-poly surface: later hits are farther
        todo, t_hit = todo[go_on], t_hit[go_on]
        step = t_hit * (1 + 1e-6) + 1e-7 * extent
        o[todo] += step[:, None] * direction[todo]
        travelled[todo] += step
        todo = todo[travelled[todo] < length]
    hit = found >= 0
    n_l = np.zeros((len(P), 3))
    n_l[:, 2] = 1.0
    if hit.any():
        hb = hit_b[hit]
        wh = np.stack([1.0 - hb[:, 0] - hb[:, 1], hb[:, 0], hb[:, 1]], axis=1)
        n_h = np.einsum("nk,nkc->nc", wh, hi_n[hi_f[found[hit]]])
        n_h /= np.maximum(np.linalg.norm(n_h, axis=1, keepdims=True), 1e-300)
        n_l[hit] = np.stack([np.einsum("nc,nc->n", n_h, s[hit]), np.einsum("nc,nc->n", n_h, t[hit]),
                             np.einsum("nc,nc->n", n_h, N[hit])], axis=1)
    return n_l, hit


def _exact_barycentrics(vertices, faces, prim, o, d) -> np.ndarray:
    from phongref.native.bvh import exact_hits

    if not len(prim):
        return np.zeros((0, 2))
    return exact_hits(vertices, faces, prim, o.astype(np.float32), d.astype(np.float32))[:, :2]


def _dilate(rgb: np.ndarray, covered: np.ndarray) -> None:
    """Fill every texel outside ``covered`` with its nearest covered texel's value (in place)."""
    if covered.all():
        return
    from scipy import ndimage

    iy, ix = ndimage.distance_transform_edt(~covered, return_distances=False, return_indices=True)
    rgb[~covered] = rgb[iy[~covered], ix[~covered]]


def write_normal_map(path: str | Path, result: BakeResult) -> None:
    """Write a baked map atomically: an 8-bit PNG of raw codes ``⌊255·rgb + ½⌋`` (no sRGB encoding),
    or a float32 OpenEXR (the same values unquantised; textures read an EXR as stored)."""
    import png

    from phongref.image import atomic_path, write_exr

    path = Path(path)
    suffix = path.suffix.lower()
    if suffix == ".exr":
        write_exr(path, result.rgb.astype(np.float32))
        return
    if suffix != ".png":
        raise BakeError(f"{path}: a normal map is written as .png (8-bit, raw) or .exr (float)")
    # Nearest code, halves (a flat component: 127.5) up, so a flat texel is the usual (128, 128, 255)
    # whatever the last bit of its float: no code decodes to exactly 0 (2·c/255 − 1).
    h, w = result.rgb.shape[:2]
    codes = np.empty((h, w, 3), np.uint8)
    rows = max(1, _BAKE_CHUNK // w)
    for i in range(0, h, rows):  # in bands of rows: float64 temporaries of the whole map would double it
        band = np.clip(result.rgb[i:i + rows], 0.0, 1.0)
        codes[i:i + rows] = np.floor(band * 255 + (0.5 + 1e-4)).clip(0, 255)
    with atomic_path(path) as tmp, open(tmp, "wb") as f:
        png.Writer(w, h, greyscale=False, bitdepth=8).write(f, codes.reshape(h, w * 3))
