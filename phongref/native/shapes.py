"""Ray casting against analytic shapes, filling the buffer of hits.

Every stage after this one (shading, film) reads only the :class:`Hits`
buffer, so a rasterizer for meshes or a ray tracer's bounce can fill the same
buffer and reuse the shading unchanged.

Layout: arrays of 3-vectors have shape ``(N, 3)`` but live in ``(3, N)``
memory (the transpose of a ``(3, N)`` array, see :func:`vec_outer`); numpy's
loops then run over contiguous components, several times faster than over
interleaved xyz.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np

from phongref import models
from phongref.elementary import asin, atan2, hypot, sincos
from phongref.linalg import inverse, norm, transform_vectors
from phongref.models import dot
from phongref.native.hits import Hits
from phongref.scene import MeshObject, Object, Rectangle, Scene, Sphere

__all__ = ["Hits", "Geometry", "intersect_sphere", "intersect_rectangle", "unit_angle_z", "vec_outer",
           "vec_take",
           "uv_tangents"]

_NO_HIT = np.float32(np.inf)
f32 = np.float32

#: Renders of at least this many samples (512² at 1 spp) run the numba kernels of
#: :mod:`phongref.native.kernels` (the same float32 operations as the numpy functions here):
#: loading them costs ~0.5 s once per process (numba's import and cache), more than they save
#: on a small image. Within such a render, batches of at least ``KERNEL_MIN_RAYS`` float32 rays
#: take the kernels; smaller batches, float64 rays and meshes' own hit records take numpy.
KERNEL_MIN_SAMPLES = 512 * 512
KERNEL_MIN_RAYS = 1024


def kernels_pay(samples: int) -> bool:
    """Whether a render of ``samples`` samples runs the numba kernels (see ``KERNEL_MIN_SAMPLES``)."""
    return samples >= KERNEL_MIN_SAMPLES


def soa(a: np.ndarray) -> np.ndarray:
    """An ``(N, 3)`` array (or a shared ``(3,)`` point) as the C-contiguous ``(3, N)`` (or ``(3, 1)``)
    float32 memory the kernels read: free for the ``(3, N)``-memory views the renderer passes around."""
    a = np.asarray(a, f32)
    # Writeable too: numba compiles a read-only array (a broadcast) as another type.
    return np.require(a.reshape(3, 1) if a.ndim == 1 else a.T, f32, ["C", "W"])


def vec_outer(s: np.ndarray, c: np.ndarray) -> np.ndarray:
    """``s[:, None] * c`` for a constant 3-vector ``c``, in ``(3, N)`` memory."""
    return np.multiply.outer(np.asarray(c, f32), s).T


def vec_take(a: np.ndarray, idx: np.ndarray) -> np.ndarray:
    """Rows ``idx`` of an ``(N, 3)`` array (or elements of an ``(N,)`` one), keeping the layout."""
    if a.ndim == 2:
        return np.take(a.T, idx, axis=1).T
    return np.take(a, idx)


def intersect_sphere(o: np.ndarray, d: np.ndarray, center: np.ndarray, radius: float) -> np.ndarray:
    """Nearest ``t > 0`` where ``o + t·d`` meets a sphere (``inf`` on a miss).

    ``d`` must be unit length. The discriminant is formed from the distance
    of the centre to the ray line (Haines et al., *Ray Tracing Gems* ch. 7),
    which keeps float32 accurate far from the sphere, and the two roots from
    ``q = b + sign(b)·√Δ`` to avoid cancellation.
    """
    f = o - center
    b = -dot(f, d)
    # |f + b·d|² is the squared distance of the centre to the ray line.
    l = f + d * b[..., None]
    disc = radius * radius - dot(l, l)
    q = b + np.copysign(np.sqrt(np.maximum(disc, 0)), b)
    c = dot(f, f) - radius * radius
    with np.errstate(divide="ignore", invalid="ignore"):
        t0 = c / q
    near, far = np.minimum(t0, q), np.maximum(t0, q)
    t = np.where(near > 0, near, far)
    return np.where((disc >= 0) & (t > 0), t, _NO_HIT).astype(f32, copy=False)


def unit_angle_z(q: np.ndarray) -> np.ndarray:
    """The angle θ between unit vectors ``q`` ``(N, 3)`` and +z, accurate near both poles.

    ``arccos(q_z)`` loses everything near q_z = ±1 (a float32 q_z rounds to 1
    within ~3e-4 rad of the pole); ``2·asin(|q − z|/2)`` does not. Mitsuba's
    ``unit_angle_z``, which its sphere's ``v = θ/π`` uses: found where a
    sample 6.4e-4 rad from a bumped sphere's pole got v = 0 natively and
    2.05e-4 in Mitsuba, and the bump's normal differed enough to flip the light.
    """
    q = np.asarray(q, np.float64)
    up = np.sqrt(q[:, 0] ** 2 + q[:, 1] ** 2 + (q[:, 2] - 1) ** 2)
    down = np.sqrt(q[:, 0] ** 2 + q[:, 1] ** 2 + (q[:, 2] + 1) ** 2)
    half = asin(np.minimum(np.where(q[:, 2] >= 0, up, down) / 2, 1))
    return np.where(q[:, 2] >= 0, 2 * half, np.pi - 2 * half)


def intersect_rectangle(o: np.ndarray, d: np.ndarray, to_local: np.ndarray
                        ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Nearest ``t > 0`` where ``o + t·d`` meets a rectangle, and the local (x, y) there.

    The rectangle is [-1, 1]² in the z = 0 plane of its local frame;
    ``to_local`` is the inverse of its 4×4 ``to_world``.
    """
    m = to_local.astype(f32)

    def local(row: int, v: np.ndarray, point: bool) -> np.ndarray:
        out = m[row, 0] * v[..., 0] + m[row, 1] * v[..., 1] + m[row, 2] * v[..., 2]
        return out + m[row, 3] if point else out

    # A ray parallel to the plane gives t = ±inf (or NaN from 0/0, and inf·0 below): a miss.
    with np.errstate(divide="ignore", invalid="ignore"):
        t = -local(2, o, True) / local(2, d, False)
        x = local(0, o, True) + t * local(0, d, False)
        y = local(1, o, True) + t * local(1, d, False)
    hit = (t > 0) & (np.abs(x) <= 1) & (np.abs(y) <= 1)
    return np.where(hit, t, _NO_HIT).astype(f32, copy=False), x, y


def uv_tangents(vertices: np.ndarray, faces: np.ndarray, uvs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Each triangle's ``(dp_du, dp_dv)`` from its uvs, float64 ``(F, 3)``, as Mitsuba 3.9.1 forms them.

    With ``dp0 = p1 − p0``, ``dp1 = p2 − p0``, ``duv0 = uv1 − uv0``,
    ``duv1 = uv2 − uv0`` and ``det = duv0.x·duv1.y − duv0.y·duv1.x``:
    ``dp_du = (duv1.y·dp0 − duv0.y·dp1)/det``, ``dp_dv = (duv0.x·dp1 −
    duv1.x·dp0)/det``; a triangle whose uvs are degenerate (det = 0) takes
    :func:`~phongref.models.coordinate_system` of its face normal. Constant
    over each triangle (Mitsuba 3.9.1 has no per-vertex tangents).
    """
    v = np.asarray(vertices, np.float32).astype(np.float64)[faces]
    uv = np.asarray(uvs, np.float32).astype(np.float64)[faces]
    dp0, dp1 = v[:, 1] - v[:, 0], v[:, 2] - v[:, 0]
    duv0, duv1 = uv[:, 1] - uv[:, 0], uv[:, 2] - uv[:, 0]
    det = duv0[:, 0] * duv1[:, 1] - duv0[:, 1] * duv1[:, 0]
    ok = (det != 0)[:, None]
    inv = 1.0 / np.where(det != 0, det, 1.0)[:, None]
    cross = np.cross(dp0, dp1)
    length = np.linalg.norm(cross, axis=1, keepdims=True)
    ng = cross / np.where(length > 0, length, 1.0)
    fs, ft = models.coordinate_system(ng)
    dp_du = np.where(ok, (duv1[:, 1:2] * dp0 - duv0[:, 1:2] * dp1) * inv, fs)
    dp_dv = np.where(ok, (duv0[:, 0:1] * dp1 - duv1[:, 0:1] * dp0) * inv, ft)
    return dp_du, dp_dv


@dataclass(frozen=True)
class _MeshPrep:
    """A mesh ready for ray casting: its BVH, face normals and vertex normals."""

    bvh: object
    face_normals: np.ndarray  # (F, 3) unit, from the winding (the geometric normal)
    normals: np.ndarray  # (V, 3) unit vertex normals
    faces: np.ndarray
    vertices: np.ndarray  # (V, 3) float32
    shading: str  # "flat" | "gouraud" | "phong"
    uvs: np.ndarray | None = None  # (V, 2) float32

    @classmethod
    def of(cls, mesh: MeshObject) -> _MeshPrep:
        from phongref.native.bvh import build_bvh

        v = mesh.vertices.astype(np.float64)
        f = mesh.faces
        cross = np.cross(v[f[:, 1]] - v[f[:, 0]], v[f[:, 2]] - v[f[:, 0]])
        face_normals = (cross / np.linalg.norm(cross, axis=1, keepdims=True)).astype(f32)
        return cls(build_bvh(mesh.vertices, mesh.faces), face_normals, mesh.normals, f,
                   np.asarray(mesh.vertices, f32), mesh.shading, mesh.uvs)

    @functools.cached_property
    def face_tangents(self) -> tuple[np.ndarray, np.ndarray]:
        """Each triangle's ``(dp_du, dp_dv)`` from its uvs (:func:`uv_tangents`)."""
        return uv_tangents(self.vertices, self.faces, self.uvs)

    @functools.cached_property
    def normal_rate(self) -> np.ndarray:
        """Each triangle's bound on how fast its interpolated normal turns along it, float64 ``(F,)``:
        the largest difference of its vertex normals over its smallest altitude (label margins)."""
        v = self.vertices.astype(np.float64)[self.faces]
        n = self.normals.astype(np.float64)[self.faces]
        e = [v[:, 1] - v[:, 0], v[:, 2] - v[:, 1], v[:, 0] - v[:, 2]]
        area2 = np.sqrt((np.cross(e[0], -e[2]) ** 2).sum(axis=1))
        longest = np.sqrt(np.max([(x ** 2).sum(axis=1) for x in e], axis=0))
        spread = np.max([np.sqrt(((n[:, a] - n[:, b]) ** 2).sum(axis=1))
                         for a, b in ((0, 1), (1, 2), (2, 0))], axis=0)
        with np.errstate(divide="ignore", invalid="ignore"):
            return np.where(spread > 0, spread / (area2 / longest), 0.0)

    def shading_normals(self, prim: np.ndarray, bary: np.ndarray) -> np.ndarray:
        """Phong's interpolated normal ``normalize(Σ b_i·n_i)`` (as Mitsuba forms it), ``(n, 3)``."""
        return models.phong_normal(self.normals[self.faces[prim]], bary)


class Geometry:
    """The scene's shapes, prepared for ray casting (inverse matrices, normals).

    ``kernels`` says whether large batches of rays go through the numba
    kernels (:mod:`phongref.native.kernels`); by default, when the scene's
    render is large enough for them to pay (:func:`kernels_pay`).
    """

    def __init__(self, scene: Scene, kernels: bool | None = None) -> None:
        r = scene.render
        self.kernels = kernels_pay(r.width * r.height * r.spp) if kernels is None else kernels
        names = list(scene.materials)
        self.objects: list[Object] = list(scene.objects)
        self.material = np.array([names.index(o.material) for o in self.objects], dtype=np.int32)
        self._prep: list[tuple] = []
        for obj in self.objects:
            if isinstance(obj, Sphere):
                self._prep.append((np.asarray(obj.center, f32), f32(obj.radius)))
            elif isinstance(obj, Rectangle):
                to_local = inverse(obj.matrix())
                # Normals transform with the inverse transpose.
                n = to_local[2, :3].copy()
                self._prep.append((to_local, (n / norm(n)).astype(f32)))
            elif isinstance(obj, MeshObject):
                self._prep.append(_MeshPrep.of(obj))
            else:  # pragma: no cover - the parser rejects other types
                raise TypeError(f"unsupported object {obj!r}")
        self._meshes = [i for i, obj in enumerate(self.objects) if isinstance(obj, MeshObject)]
        self._any_sphere = any(isinstance(obj, Sphere) for obj in self.objects)
        # The objects as the kernels read them (phongref.native.kernels): a kind and 12 float32 each.
        self._kinds = np.full(len(self.objects), -1, np.int32)  # kernels.SKIP: a mesh (the BVH's)
        self._params = np.zeros((len(self.objects), 12), f32)
        self._normals = np.zeros((len(self.objects), 3), f32)
        for i, obj in enumerate(self.objects):
            if isinstance(obj, Sphere):
                self._kinds[i] = 0  # kernels.SPHERE
                self._params[i, :4] = [*self._prep[i][0], self._prep[i][1]]
            elif isinstance(obj, Rectangle):
                self._kinds[i] = 1  # kernels.RECTANGLE
                self._params[i] = self._prep[i][0].astype(f32)[:3].ravel()
                self._normals[i] = self._prep[i][1]

    def use_kernels(self, n: int, *arrays: np.ndarray) -> bool:
        """Whether a batch of ``n`` rays given by ``arrays`` goes through the kernels (float32, large)."""
        return self.kernels and n >= KERNEL_MIN_RAYS and all(np.asarray(a).dtype == f32 for a in arrays)

    def tangents(self, obj: np.ndarray, p: np.ndarray, prim: np.ndarray | None = None
                 ) -> tuple[np.ndarray, np.ndarray]:
        """``(∂P/∂u, ∂P/∂v)`` at points ``p`` on objects ``obj``, float64 ``(n, 3)``.

        Mitsuba's parameterisations: a sphere's ``u = φ/2π``, ``v = θ/π`` give
        ``2π·r·(−y, x, 0)`` and ``π·r·(z cos φ, z sin φ, −r_xy)`` (local unit
        coordinates); a rectangle's ``uv = ((x+1)/2, (y+1)/2)`` gives its
        transform's linear part applied to (2, 0, 0) and (0, 2, 0); a mesh's
        triangle ``prim`` its :attr:`_MeshPrep.face_tangents`.
        """
        Pu = np.zeros((len(obj), 3))
        Pv = np.zeros((len(obj), 3))
        for i in np.unique(obj):
            rows = np.flatnonzero(obj == i)
            o = self.objects[int(i)]
            if isinstance(o, Sphere):
                q = (p[rows] - np.asarray(o.center, np.float64)) / o.radius
                rxy = hypot(q[:, 0], q[:, 1])
                phi = atan2(q[:, 1], q[:, 0])
                sin_phi, cos_phi = sincos(phi)
                Pu[rows] = 2 * np.pi * o.radius * np.stack([-q[:, 1], q[:, 0], np.zeros(len(rows))], axis=1)
                Pv[rows] = np.pi * o.radius * np.stack([q[:, 2] * cos_phi, q[:, 2] * sin_phi, -rxy],
                                                       axis=1)
            elif isinstance(o, Rectangle):
                m = o.matrix()[:3, :3]
                Pu[rows] = transform_vectors(m, np.array([2.0, 0.0, 0.0]))
                Pv[rows] = transform_vectors(m, np.array([0.0, 2.0, 0.0]))
            else:
                du, dv = self._prep[int(i)].face_tangents
                Pu[rows], Pv[rows] = du[prim[rows]], dv[prim[rows]]
        return Pu, Pv

    def mesh(self, i: int) -> _MeshPrep:
        """Object ``i``, a mesh, as prepared for ray casting."""
        return self._prep[i]

    def _intersect(self, i: int, o: np.ndarray, d: np.ndarray, t_max: np.ndarray | float = np.inf,
                   any_hit: bool = False):
        """Hits of object i: ``t`` (inf on a miss) and what the hit record needs of it."""
        obj = self.objects[i]
        if isinstance(obj, Sphere):
            center, radius = self._prep[i]
            return intersect_sphere(o, d, center, radius), None
        if isinstance(obj, MeshObject):
            bvh = self._prep[i].bvh
            if any_hit:
                return np.where(bvh.occluded(o, d, t_max), f32(0), _NO_HIT), None
            t, prim, b1, b2 = bvh.intersect(o, d)
            return t, (prim, b1, b2)
        t, x, y = intersect_rectangle(o, d, self._prep[i][0])
        return t, (x, y)

    def nearest(self, o: np.ndarray, d: np.ndarray, want_xy: bool = True
                ) -> tuple[np.ndarray, np.ndarray, dict]:
        """Distance and object index of each ray's nearest hit (``inf``, -1 on a miss).

        Also returns each rectangle's local (x, y) arrays, for uv (valid at
        least where that rectangle is the nearest hit; ``want_xy=False`` lets
        the kernels leave them out), and each mesh's ``(prim, b1, b2)``.
        """
        count = d.shape[0]
        if self.use_kernels(count, o, d):
            return self._nearest_kernel(o, d, want_xy)
        t = np.full(count, _NO_HIT, dtype=f32)
        which = np.full(count, -1, dtype=np.int32)
        local = {}
        for i in range(len(self.objects)):
            ti, xy = self._intersect(i, o, d)
            np.putmask(which, ti < t, i)
            t = np.minimum(t, ti)
            if xy is not None:
                local[i] = xy
        return t, which, local

    def trace(self, o: np.ndarray, d: np.ndarray, want_uv: bool = False
              ) -> tuple[np.ndarray, Hits]:
        """Nearest hits of the rays ``o + t·d`` (``d`` unit ``(N, 3)``, ``o`` broadcastable).

        Returns
        -------
        idx
            Indices of the rays that hit something.
        hits
            The buffer of those hits (compact: one entry per index). Normals
            and the rest are only computed for rays that hit.
        """
        if not self._meshes and self.use_kernels(d.shape[0], o, d):
            return self._trace_kernel(o, d, want_uv)
        t, which, local = self.nearest(o, d)
        count = t.shape[0]
        idx = np.flatnonzero(which >= 0)
        if idx.size < count:  # compact: everything below runs on hits only
            t, which, d = vec_take(t, idx), vec_take(which, idx), vec_take(d, idx)
            if o.ndim == 2:
                o = vec_take(o, idx)
        p = o + d * t[:, None]
        n = np.zeros((3, idx.size), dtype=f32).T
        uv = np.zeros((idx.size, 2), dtype=f32) if want_uv else None
        prim = np.full(idx.size, -1, dtype=np.int32)
        meshes = [i for i, obj in enumerate(self.objects) if isinstance(obj, MeshObject)]
        bary = np.zeros((idx.size, 2), dtype=f32) if meshes else None
        for i, obj in enumerate(self.objects):
            sel = which == i
            if isinstance(obj, Sphere):
                center, radius = self._prep[i]
                n += (p - center) * sel[:, None]
            elif isinstance(obj, MeshObject):
                if sel.any():
                    rows = np.flatnonzero(sel)
                    tri = local[i][0][idx[rows]]
                    prim[rows] = tri
                    n[rows] = self._prep[i].face_normals[tri]
                    if obj.shading != "flat":
                        # Float64 barycentrics: interpolation needs them to the last float.
                        bary[rows] = self._prep[i].bvh.barycentrics(
                            vec_take(o, rows) if o.ndim == 2 else o, vec_take(d, rows), tri)
                    else:
                        bary[rows, 0], bary[rows, 1] = local[i][1][idx[rows]], local[i][2][idx[rows]]
            else:
                n += vec_outer(sel, self._prep[i][1])
            if uv is not None and sel.any():
                xy = local.get(i)
                uv[sel] = self._uv(i, p[sel], None if xy is None or isinstance(obj, MeshObject)
                                   else (xy[0][idx][sel], xy[1][idx][sel]), prim[sel],
                                   None if bary is None else bary[sel])
        if any(isinstance(obj, Sphere) for obj in self.objects):
            # Sphere normals are p - centre; the others are unit already (renormalising costs less
            # than selecting the sphere hits).
            n *= (1 / np.sqrt(dot(n, n)))[:, None]
        ns = n
        if meshes:
            ns = n.copy()
            for i in meshes:
                rows = np.flatnonzero(which == i)
                if rows.size:
                    ns[rows] = self._prep[i].shading_normals(prim[rows], bary[rows])
        # Surfaces are two-sided; the record keeps the normals as defined and says which side was hit.
        front = dot(n, d) <= 0
        return idx, Hits(t=t, p=p, ng=n, ns=ns, front=front, v=-d, material=self.material[which], obj=which,
                         prim=prim, bary=bary, uv=uv)

    def _nearest_kernel(self, o: np.ndarray, d: np.ndarray, want_xy: bool
                        ) -> tuple[np.ndarray, np.ndarray, dict]:
        """:meth:`nearest` through :func:`~phongref.native.kernels.nearest_analytic` (meshes through
        their BVH)."""
        from phongref.native import kernels

        count = d.shape[0]
        t = np.full(count, _NO_HIT, dtype=f32)
        which = np.full(count, -1, dtype=np.int32)
        xy = np.zeros((2, count if want_xy else 0), f32)
        kernels.nearest_analytic(soa(o), soa(d), self._kinds, self._params, t, which, xy)
        local = {i: (xy[0], xy[1]) for i, obj in enumerate(self.objects)
                 if want_xy and isinstance(obj, Rectangle)}
        for i in self._meshes:
            ti, local[i] = self._intersect(i, o, d)
            # Object order decides ties, as in the loop of the numpy version.
            take = (ti < t) | ((ti == t) & (i < which))
            np.putmask(which, take, i)
            np.putmask(t, take, ti)
        return t, which, local

    def _trace_kernel(self, o: np.ndarray, d: np.ndarray, want_uv: bool) -> tuple[np.ndarray, Hits]:
        """:meth:`trace` of a scene without meshes through :func:`~phongref.native.kernels.analytic_hits`."""
        from phongref.native import kernels

        t, which, local = self._nearest_kernel(o, d, want_uv)
        idx = np.flatnonzero(which >= 0)
        p, n, v, facing, front, t, which, material = kernels.analytic_hits(
            soa(o), soa(d), t, which, idx, self._kinds, self._params, self._normals, self._any_sphere,
            self.material)
        p, n = p.T, n.T
        uv = None
        if want_uv:
            uv = np.zeros((idx.size, 2), dtype=f32)
            for i in range(len(self.objects)):
                sel = which == i
                if sel.any():
                    xy = local.get(i)
                    uv[sel] = self._uv(i, p[sel], None if xy is None else (xy[0][idx][sel], xy[1][idx][sel]),
                                       None, None)
        hits = Hits(t=t, p=p, ng=n, ns=n, front=front, v=v.T, material=material, obj=which,
                    prim=np.full(idx.size, -1, dtype=np.int32), bary=None, uv=uv)
        return idx, hits.know_n(facing.T)

    def _uv(self, i: int, p: np.ndarray, xy, prim: np.ndarray, bary: np.ndarray | None) -> np.ndarray:
        obj = self.objects[i]
        if isinstance(obj, MeshObject):
            if obj.uvs is None:
                return np.zeros((p.shape[0], 2), dtype=f32)
            return models.barycentric_interpolation(obj.uvs[obj.faces[prim]], bary)
        if isinstance(obj, Sphere):
            center, radius = self._prep[i]
            q = (p - center) / radius
            # Mitsuba's sphere: u = φ/2π, v = θ/π with θ measured from +z.
            phi = atan2(q[:, 1], q[:, 0]).astype(q.dtype)  # (float64, rounded once)
            u = np.where(phi < 0, phi + 2 * np.pi, phi) / (2 * np.pi)
            v = unit_angle_z(q) / np.pi
        else:
            # Mitsuba's rectangle: uv = ((x + 1)/2, (y + 1)/2) in local coordinates.
            u, v = (xy[0] + 1) / 2, (xy[1] + 1) / 2
        return np.stack([u, v], axis=-1)

    def occluded(self, o: np.ndarray, d: np.ndarray, t_max: np.ndarray,
                 start: np.ndarray | None = None) -> np.ndarray:
        """Whether anything lies on ``o + t·d`` for ``0 < t < t_max`` (shadow rays).

        ``start`` is the object each ray leaves from, when known. Spheres and
        rectangles are convex or flat: a ray leaving a rectangle, or leaving a
        sphere outwards, cannot meet it again, so that object is skipped for
        those rays (compacting them out when they are many); a ray leaving a
        sphere inwards (a light below a bumped surface's own plane) is traced
        against it. A mesh is not convex:
        its shadow rays are traced against it too (any hit, through its BVH).
        """
        shape = np.broadcast_shapes(o.shape, d.shape)[:-1]
        kernel_t_max = _kernel_t_max(t_max, shape)
        if kernel_t_max is not None and len(shape) == 1 and self.use_kernels(shape[0], o, d):
            from phongref.native import kernels

            blocked = np.zeros(shape, dtype=bool)
            for i in self._meshes:
                blocked |= self._intersect(i, o, d, t_max, any_hit=True)[0] < _NO_HIT
            own = np.zeros(0, np.int32) if start is None else np.asarray(start, np.int32)
            # One ray per column: a shared origin or t_max is spread out (the kernel's loop then vectorises).
            o, d = (a if a.shape[:-1] == shape else np.broadcast_to(a, (*shape, 3)) for a in (o, d))
            t_full = np.broadcast_to(kernel_t_max, shape) if kernel_t_max.shape != shape else kernel_t_max
            kernels.occluded_analytic(soa(o), soa(d), np.require(t_full, f32, ["C", "W"]), own, self._kinds,
                                      self._params, blocked)
            return blocked
        blocked = np.zeros(shape, dtype=bool)
        for i, obj in enumerate(self.objects):
            if isinstance(obj, MeshObject):
                blocked |= self._intersect(i, o, d, t_max, any_hit=True)[0] < _NO_HIT
                continue
            if start is not None:
                own = start == i
                if isinstance(obj, Sphere):  # only a ray leaving it outwards cannot meet it again
                    own &= dot(o - self._prep[i][0], d) >= 0
                if own.mean() > 0.25:
                    rest = np.flatnonzero(~own)
                    ti = self._intersect(i, vec_take(o, rest), vec_take(d, rest))[0]
                    blocked[rest] |= ti < vec_take(t_max, rest) if np.ndim(t_max) else ti < t_max
                    continue
            blocked |= self._intersect(i, o, d)[0] < t_max
        return blocked


def _kernel_t_max(t_max, shape: tuple[int, ...]) -> np.ndarray | None:
    """``t_max`` as the kernels take it (float32 ``(N,)`` or ``(1,)``), or None where comparing in
    float32 would change the numpy version's comparison (a float64 array or numpy float64 scalar)."""
    # (np.float64 is a float subclass, but a strong scalar: hence type(), not isinstance.)
    if type(t_max) in (bool, int, float) or isinstance(t_max, np.float32) \
            or (isinstance(t_max, np.ndarray) and t_max.dtype == f32):
        # A Python number is a weak scalar: numpy compares float32 distances to it in float32.
        a = np.asarray(t_max, f32)
        if a.ndim == 0:
            return a.reshape(1)
        return a if a.shape == shape else None
    return None
