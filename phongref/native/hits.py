"""The hit record: what every stage after intersection reads.

Ray casting of analytic shapes fills it (:mod:`phongref.native.shapes`); later
a mesh BVH, a scanline rasterizer or a Whitted bounce fill the same record, so
the shading and the film stay unchanged.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass, fields

import numpy as np

__all__ = ["Hits"]


@dataclass
class Hits:
    """The hits of a batch of rays, one entry per ray that hit something.

    :meth:`Geometry.trace` fills it compactly (misses are left out and
    reported by index), so every entry is a real hit.

    Attributes
    ----------
    t
        Distance along the (unit) ray, ``(N,)``.
    p
        Hit position, ``(N, 3)``.
    ng
        Unit geometric normal as the surface defines it (a sphere's outward
        normal, a rectangle's transformed +z, later a triangle's winding
        normal), never flipped, ``(N, 3)``. Rays leave a surface along it.
    ns
        Unit shading normal, never flipped, ``(N, 3)``: the normal the models
        use (the same array as ``ng`` for analytic shapes; interpolated for
        smooth meshes).
    front
        ``(N,)`` bool: the ray arrived on the side ``ng`` faces (refraction
        needs to know; nothing is lost by flipping).
    v
        Unit direction V from the hit towards the viewer, ``(N, 3)``.
    material
        Index into the scene's material table, ``(N,)``.
    obj
        Index of the object hit, ``(N,)``.
    prim
        Primitive (triangle) index within the object, ``(N,)``; -1 for
        analytic shapes.
    bary
        Barycentrics ``(b1, b2)`` of the hit in its triangle, ``(N, 2)``, or
        None where no mesh was hit.
    uv
        Surface parameterisation (Mitsuba's for each shape), ``(N, 2)``,
        when it was asked for (texture lookups), else None.
    corners, weights
        Where the scanline rasterizer interpolated in screen space: the four
        mesh vertices ``(N, 4)`` int32 (-1 for hits it did not make) and
        their weights ``(N, 4)`` float32 (summing to 1), by which the
        vertices' intensities (Gouraud) or normals (Phong) are blended
        instead of by ``bary``; else None.
    """

    t: np.ndarray
    p: np.ndarray
    ng: np.ndarray
    ns: np.ndarray
    front: np.ndarray
    v: np.ndarray
    material: np.ndarray
    obj: np.ndarray
    prim: np.ndarray | None = None
    bary: np.ndarray | None = None
    uv: np.ndarray | None = None
    corners: np.ndarray | None = None
    weights: np.ndarray | None = None

    @functools.cached_property
    def n(self) -> np.ndarray:
        """The shading normal N turned to face the viewer, ``(N, 3)``.

        Surfaces are two-sided: where ``ns·V < 0`` N is ``-ns`` (Mitsuba's
        ``classic_phong`` mirrors its shading frame the same way). On a
        smooth mesh ns and ng can disagree about the viewer's side near a
        silhouette; the shading normal decides.

        Computed once per record (a new record, from :meth:`take` or
        ``dataclasses.replace``, computes its own); a ray caster that has it
        already may hand it over with :meth:`know_n`.
        """
        ns, v = self.ns, self.v
        facing = ns[:, 0] * v[:, 0] + ns[:, 1] * v[:, 1] + ns[:, 2] * v[:, 2]
        return ns * np.where(facing < 0, np.float32(-1), np.float32(1))[:, None]

    def know_n(self, n: np.ndarray) -> Hits:
        """Take ``n`` as :attr:`n`: the caller computed it with the same float32 operations
        (:func:`~phongref.native.kernels.analytic_hits` does); returns the record."""
        self.__dict__["n"] = n
        return self

    def take(self, rows: np.ndarray) -> Hits:
        """The entries ``rows`` of the record, as a record (the layout of each array kept)."""
        def pick(a):
            if a is None:
                return None
            return np.take(a.T, rows, axis=1).T if a.ndim == 2 else np.take(a, rows)

        return Hits(**{f.name: pick(getattr(self, f.name)) for f in fields(self)})

    @property
    def side(self) -> np.ndarray:
        """+1 where the ray hit the front (the side ``ng`` faces), -1 at the back, ``(N,)`` float32."""
        return np.where(self.front, np.float32(1), np.float32(-1))
