"""A scanline rasterizer with a z-buffer: the classic way Gouraud and Phong shading were done.

Each polygon of a mesh (quads stay quads, see
:func:`phongref.scene.meshes.polygon_loops`) is scan-converted on the sample
grid: for every row of samples its two edge crossings are found, and the
interpolated quantities are carried linearly along the edges (in y) and
then along the span between them (in x), in **screen space** (Foley et al.
§16.2.4–16.2.5; Gouraud 1971). The depth tested is ``1/z`` (z along the view
axis), which is affine in screen space on a plane, so visibility is exact
for planar polygons.

Two interpolation modes fill the same hit record (:class:`~phongref.native.hits.Hits`)
that the ray caster fills, for the same shading and film:

- ``"perspective"``: every triangle is scanned on its own and each covered
  sample's hit is formed as the ray caster forms it (Möller–Trumbore in
  float64 on the sample's ray: the exact 3-D barycentrics, t, p). It equals
  the ray caster and Mitsuba, up to which triangle gets a sample exactly on
  a shared edge.
- ``"screen"``: polygons are scanned whole, and a sample's Gouraud
  intensities or Phong normals are the screen-space blend of its polygon's
  corners: ``w = (1−u)·[(1−s_l)·A + s_l·B] + u·[(1−s_r)·C + s_r·D]`` for left
  edge A→B at s_l, right edge C→D at s_r and span position u
  (:attr:`Hits.corners`, :attr:`Hits.weights`). That is the classic
  algorithm, with its perspective distortion and, for polygons of more than
  three corners, its dependence on the polygon's orientation on screen.

Fill rule: a sample centre belongs to a polygon when it lies in ``[y_min,
y_max)`` of an edge and in ``[x_left, x_right)`` of the span, so two polygons
sharing an edge never both take a sample on it. Spheres and rectangles are
not scan-converted: they are ray cast and merged with the rasterized meshes
by depth.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
from numba import njit

from phongref import models
from phongref.elementary import tan
from phongref.errors import PhongrefError
from phongref.linalg import matmul
from phongref.models import dot
from phongref.native.bvh import exact_hits
from phongref.native.hits import Hits
from phongref.native.shapes import Geometry, vec_take
from phongref.scene import MeshObject, Scene
from phongref.scene.meshes import polygon_loops

__all__ = ["INTERPOLATIONS", "Rasterizer", "project"]

#: The interpolation modes of the rasterizer.
INTERPOLATIONS = ("perspective", "screen")

f32 = np.float32


def project(scene: Scene, points: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Sample-grid coordinates of world points: ``(X, Y, 1/z)``, float64.

    The sample grid is ``(H·k) × (W·k)``; sample (row r, column c) has its
    centre at ``(X, Y) = (c + ½, r + ½)``, exactly where the camera's rays
    pass (:func:`~phongref.native.camera.primary_rays`). ``z`` is the
    distance along the view axis.
    """
    r, cam = scene.render, scene.camera
    k = r.strata
    to_world = cam.to_world()
    left, up, forward, eye = to_world[:3, 0], to_world[:3, 1], to_world[:3, 2], to_world[:3, 3]
    q = np.asarray(points, np.float64) - eye
    z = matmul(q, forward)
    tan_half = float(tan(math.radians(cam.fov) / 2))
    with np.errstate(divide="ignore", invalid="ignore"):
        X = (1 - matmul(q, left) / (z * tan_half)) / 2 * (r.width * k)
        Y = (1 - matmul(q, up) / (z * tan_half * r.height / r.width)) / 2 * (r.height * k)
        return X, Y, 1 / z


@njit(cache=True, nogil=True, error_model="numpy")
def _scan(X, Y, iz, offsets, corners, tri_start, obj, zbuf, out_obj, out_prim, out_c, out_w):
    """Scan-convert polygons (corner loops) into the z-buffer and the per-sample buffers.

    A sample takes the polygon whose interpolated 1/z there is the largest
    (nearest). out_c / out_w get the four corners of its two edges and their
    screen-space weights; out_prim the fan triangle (tri_start[p] + i) that
    holds the sample centre.
    """
    rows, cols = zbuf.shape
    for p in range(offsets.shape[0] - 1):
        a = offsets[p]
        n = offsets[p + 1] - a
        ymin = np.inf
        ymax = -np.inf
        for e in range(n):
            y = Y[corners[a + e]]
            ymin = min(ymin, y)
            ymax = max(ymax, y)
        r0 = max(0, int(math.ceil(ymin - 0.5)))
        r1 = min(rows, int(math.ceil(ymax - 0.5)))
        for r in range(r0, r1):
            yc = r + 0.5
            xl = np.inf
            xr = -np.inf
            li = lj = ri = rj = 0
            ls = rs = lz = rz = 0.0
            for e in range(n):
                i = corners[a + e]
                j = corners[a + (e + 1) % n]
                # Each edge from its upper end (then its lower index): the polygons that share an
                # edge then find bit-identical crossings there, and no sample falls between them.
                if Y[i] > Y[j] or (Y[i] == Y[j] and i > j):
                    i, j = j, i
                yi = Y[i]
                yj = Y[j]
                if yi <= yc < yj:
                    s = (yc - yi) / (yj - yi)
                    x = X[i] + s * (X[j] - X[i])
                    z = iz[i] + s * (iz[j] - iz[i])
                    if x < xl:
                        xl, li, lj, ls, lz = x, i, j, s, z
                    if x > xr:
                        xr, ri, rj, rs, rz = x, i, j, s, z
            if not xr > xl:
                continue
            c0 = max(0, int(math.ceil(xl - 0.5)))
            c1 = min(cols, int(math.ceil(xr - 0.5)))
            for c in range(c0, c1):
                xc = c + 0.5
                u = (xc - xl) / (xr - xl)
                z = lz + u * (rz - lz)
                if z > zbuf[r, c]:
                    zbuf[r, c] = z
                    out_obj[r, c] = obj
                    out_c[r, c, 0] = li
                    out_c[r, c, 1] = lj
                    out_c[r, c, 2] = ri
                    out_c[r, c, 3] = rj
                    out_w[r, c, 0] = (1 - u) * (1 - ls)
                    out_w[r, c, 1] = (1 - u) * ls
                    out_w[r, c, 2] = u * (1 - rs)
                    out_w[r, c, 3] = u * rs
                    # The fan triangle (c0, c_t, c_t+1) holding the centre: the most inside one.
                    best = 0
                    most = -np.inf
                    p0 = corners[a]
                    for t in range(1, n - 1):
                        p1 = corners[a + t]
                        p2 = corners[a + t + 1]
                        area = (X[p1] - X[p0]) * (Y[p2] - Y[p0]) - (Y[p1] - Y[p0]) * (X[p2] - X[p0])
                        if area == 0.0:
                            continue
                        w0 = ((X[p1] - xc) * (Y[p2] - yc) - (Y[p1] - yc) * (X[p2] - xc)) / area
                        w1 = ((X[p2] - xc) * (Y[p0] - yc) - (Y[p2] - yc) * (X[p0] - xc)) / area
                        w2 = 1.0 - w0 - w1
                        inside = min(w0, min(w1, w2))
                        if inside > most:
                            most = inside
                            best = t - 1
                    out_prim[r, c] = tri_start[p] + best


@dataclasses.dataclass
class _Buffers:
    """The rasterized sample grid: per sample the object, triangle, corners and weights (-1: none)."""

    obj: np.ndarray  # (R, C) int32
    prim: np.ndarray  # (R, C) int32
    corners: np.ndarray  # (R, C, 4) int32
    weights: np.ndarray  # (R, C, 4) float64
    iz: np.ndarray  # (R, C) float64, 1/z of the nearest polygon (0: none)


class Rasterizer:
    """The meshes of a scene scan-converted once on its sample grid; per tile, the hit record.

    Parameters
    ----------
    scene
        The scene; its meshes are rasterized, its spheres and rectangles ray cast.
    geometry
        The scene's :class:`~phongref.native.shapes.Geometry` (mesh normals;
        shadow rays use it too).
    interpolation
        ``"perspective"`` or ``"screen"`` (see the module doc).
    """

    def __init__(self, scene: Scene, geometry: Geometry, interpolation: str = "perspective") -> None:
        if interpolation not in INTERPOLATIONS:
            raise PhongrefError(f"interpolation must be one of {', '.join(INTERPOLATIONS)}, "
                                f"got {interpolation!r}")
        self.scene, self.geometry, self.interpolation = scene, geometry, interpolation
        r = scene.render
        k = r.strata
        shape = (r.height * k, r.width * k)
        self.to_world = scene.camera.to_world()
        self.forward = self.to_world[:3, 2].astype(np.float64)
        buf = _Buffers(np.full(shape, -1, np.int32), np.full(shape, -1, np.int32),
                       np.zeros(shape + (4,), np.int32), np.zeros(shape + (4,), np.float64),
                       np.zeros(shape, np.float64))
        self.meshes = [i for i, o in enumerate(scene.objects) if isinstance(o, MeshObject)]
        for i in self.meshes:
            obj = scene.objects[i]
            X, Y, iz = project(scene, obj.vertices)
            # Screen mode scans whole polygons, one span per row: a non-convex one is scanned as
            # its triangles instead (its notch would be filled).
            polygons = _convex_polygons(obj) if interpolation == "screen" else None
            offsets, corners = polygon_loops(obj.faces, polygons)
            first = np.ones(len(obj.faces), bool) if polygons is None else np.concatenate(
                [[True], polygons[1:] != polygons[:-1]])
            tri_start = np.flatnonzero(first).astype(np.int32)
            keep = _in_front(scene, i, obj, iz, offsets, corners)
            if not keep.all():  # polygons wholly behind the eye are not seen: leave them out
                offsets, corners, tri_start = _subset(offsets, corners, tri_start, keep)
            _scan(X, Y, iz, offsets, corners, tri_start, np.int32(i), buf.iz, buf.obj, buf.prim,
                  buf.corners, buf.weights)
        self.buffers = buf
        others = tuple(o for o in scene.objects if not isinstance(o, MeshObject))
        self._analytic_index = np.array(
            [i for i, o in enumerate(scene.objects) if not isinstance(o, MeshObject)], dtype=np.int32)
        self._analytic = Geometry(dataclasses.replace(scene, objects=others)) if others else None

    def trace(self, origin: np.ndarray, d: np.ndarray, rows: slice, cols: slice, want_uv: bool = False
              ) -> tuple[np.ndarray, Hits]:
        """The hits of a tile's camera rays (``primary_rays`` order), as :meth:`Geometry.trace` gives them."""
        k = self.scene.render.strata
        nr, nc = rows.stop - rows.start, cols.stop - cols.start
        b, a, i, j = np.meshgrid(np.arange(k), np.arange(k), np.arange(rows.start, rows.stop),
                                 np.arange(cols.start, cols.stop), indexing="ij")
        gr, gc = (i * k + b).reshape(-1), (j * k + a).reshape(-1)
        count = k * k * nr * nc
        buf = self.buffers
        obj = buf.obj[gr, gc]
        ridx = np.flatnonzero(obj >= 0)
        t_r = np.full(count, np.inf)
        raster = self._mesh_hits(origin, d, ridx, obj[ridx], buf.prim[gr[ridx], gc[ridx]],
                                 buf.corners[gr[ridx], gc[ridx]], buf.weights[gr[ridx], gc[ridx]],
                                 buf.iz[gr[ridx], gc[ridx]], want_uv)
        if raster is not None:
            t_r[ridx] = raster.t
        if self._analytic is None:
            return ridx, raster if raster is not None else _empty_hits()
        aidx, ahits = self._analytic.trace(origin, d, want_uv=want_uv)
        ahits.obj = self._analytic_index[ahits.obj]
        keep_a = ahits.t < t_r[aidx]
        aidx, ahits = aidx[keep_a], ahits.take(np.flatnonzero(keep_a))
        if raster is None:
            return aidx, ahits
        won = np.ones(count, bool)
        won[aidx] = False
        keep_r = np.flatnonzero(won[ridx])
        raster = raster.take(keep_r)
        ridx = ridx[keep_r]
        return _merge(count, aidx, ahits, ridx, raster)

    def _mesh_hits(self, origin, d, idx, obj, prim, corners, weights, iz, want_uv=False) -> Hits | None:
        if idx.size == 0:
            return None
        d = vec_take(d, idx)
        ng = np.empty((3, idx.size), f32).T
        ns = np.empty((3, idx.size), f32).T
        t = np.empty(idx.size, f32)
        material = self.geometry.material[obj]
        bary = np.zeros((idx.size, 2), f32)
        uv = np.zeros((idx.size, 2), f32) if want_uv else None
        screen = self.interpolation == "screen"
        for i in np.unique(obj):
            rows = np.flatnonzero(obj == i)
            mesh = self.geometry.mesh(int(i))
            tri = prim[rows]
            ng[rows] = mesh.face_normals[tri]
            if screen:
                # The depth interpolated in screen space; the point on the sample's ray at that depth.
                t[rows] = (1.0 / iz[rows]) / matmul(d[rows].astype(np.float64), self.forward)
                w = weights[rows].astype(f32)
                n = (mesh.normals[corners[rows]] * w[..., None]).sum(axis=1)
                ns[rows] = n / np.sqrt(dot(n, n))[:, None]
            else:
                # The hit as the ray caster forms it: exact 3-D barycentrics on the sample's ray.
                exact = exact_hits(mesh.vertices, mesh.faces, tri, origin, d[rows])
                bary[rows] = exact[:, :2]
                t[rows] = exact[:, 2]
                ns[rows] = models.phong_normal(mesh.normals[mesh.faces[tri]], bary[rows])
            if uv is not None and mesh.uvs is not None:
                if screen:  # uvs interpolated in screen space, as the classic algorithm would
                    uv[rows] = (mesh.uvs[corners[rows]] * weights[rows].astype(f32)[..., None]).sum(axis=1)
                else:
                    uv[rows] = models.barycentric_interpolation(mesh.uvs[mesh.faces[tri]], bary[rows])
        p = origin + d * t[:, None]
        hits = Hits(t=t, p=p, ng=ng, ns=ns, front=dot(ng, d) <= 0, v=-d, material=material, obj=obj,
                    prim=prim, bary=bary, uv=uv)
        if screen:
            hits.corners, hits.weights = corners, weights.astype(f32)
        return hits


def _in_front(scene: Scene, i: int, obj: MeshObject, iz: np.ndarray, offsets: np.ndarray,
              corners: np.ndarray) -> np.ndarray:
    """Which polygons lie wholly in front of the eye; one error if a polygon straddles the eye's plane."""
    ahead = (iz > 0) & np.isfinite(iz)
    counts = np.add.reduceat(ahead[corners].astype(np.int64), offsets[:-1])
    sizes = np.diff(offsets)
    straddles = (counts > 0) & (counts < sizes)
    if straddles.any():
        p = int(np.flatnonzero(straddles)[0])
        raise PhongrefError(f"{scene.source}: objects[{i}] ({obj.source}): polygon {p} reaches behind the "
                            f"camera; the raster renderer does not clip polygons at the eye's plane "
                            f"(use the ray caster, --renderer native)")
    return counts == sizes


def _subset(offsets, corners, tri_start, keep):
    sizes = np.diff(offsets)[keep]
    idx = np.concatenate([np.arange(offsets[p], offsets[p + 1]) for p in np.flatnonzero(keep)]) \
        if keep.any() else np.zeros(0, np.int64)
    return (np.concatenate([[0], np.cumsum(sizes)]).astype(np.int64), corners[idx].astype(np.int32),
            tri_start[keep])


def _convex_polygons(obj: MeshObject) -> np.ndarray | None:
    """The mesh's polygon ids with every non-convex (or non-planar-folded) polygon split into its triangles.

    A polygon is kept whole when all its fan triangles face the same way as
    the first (their normals' dot products positive) and each corner turns
    the same way about the polygon's normal.
    """
    if obj.polygons is None:
        return None
    v = obj.vertices.astype(np.float64)
    f = obj.faces
    cross = np.cross(v[f[:, 1]] - v[f[:, 0]], v[f[:, 2]] - v[f[:, 0]])
    ids = obj.polygons
    normal = np.zeros((ids[-1] + 1, 3))
    np.add.at(normal, ids, cross)  # Newell-like: the fan's summed area vectors
    offsets, corners = polygon_loops(f, ids)
    bad = np.zeros(len(normal), bool)
    for p in np.flatnonzero(np.diff(offsets) > 3):
        c = v[corners[offsets[p]:offsets[p + 1]]]
        e = np.roll(c, -1, axis=0) - c
        turn = matmul(np.cross(e, np.roll(e, -1, axis=0)), normal[p])
        bad[p] = (turn <= 0).any()
    if not bad.any():
        return ids
    split = bad[ids]
    start = np.ones(len(f), bool)
    start[1:] = (ids[1:] != ids[:-1]) | split[1:]
    return (np.cumsum(start) - 1).astype(np.int32)


def _empty_hits() -> Hits:
    z3 = np.zeros((0, 3), f32)
    zi = np.zeros(0, np.int32)
    return Hits(t=np.zeros(0, f32), p=z3, ng=z3, ns=z3, front=np.zeros(0, bool), v=z3, material=zi, obj=zi,
                prim=zi, bary=np.zeros((0, 2), f32))


def _merge(count: int, aidx: np.ndarray, a: Hits, ridx: np.ndarray, r: Hits) -> tuple[np.ndarray, Hits]:
    """Two hit records of disjoint rays (analytic shapes, rasterized meshes) as one, in ray order."""
    idx = np.concatenate([aidx, ridx])
    order = np.argsort(idx, kind="stable")

    def both(name: str):
        x, y = getattr(a, name), getattr(r, name)
        if x is None and y is None:
            return None
        if x is None:  # only the rasterized hits have it (screen-space corners and weights)
            x = np.full((aidx.size,) + y.shape[1:], -1 if name == "corners" else 0, y.dtype)
        if y is None:
            y = np.zeros((ridx.size,) + x.shape[1:], x.dtype)
        return np.concatenate([x, y])[order]

    return idx[order], Hits(**{f.name: both(f.name) for f in dataclasses.fields(Hits)})
