"""The hit record: what every stage after intersection reads.

Ray casting of analytic shapes fills it (:mod:`phongref.native.shapes`); later
a mesh BVH, a scanline rasterizer or a Whitted bounce fill the same record, so
the shading and the film stay unchanged.
"""

from __future__ import annotations

from dataclasses import dataclass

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
    n
        Unit normal N, turned to face the viewer, ``(N, 3)``.
    v
        Unit direction V from the hit towards the viewer, ``(N, 3)``.
    material
        Index into the scene's material table, ``(N,)``.
    obj
        Index of the object hit, ``(N,)``.
    uv
        Surface parameterisation (Mitsuba's for each shape), ``(N, 2)``,
        when it was asked for (texture lookups), else None.
    """

    t: np.ndarray
    p: np.ndarray
    n: np.ndarray
    v: np.ndarray
    material: np.ndarray
    obj: np.ndarray
    uv: np.ndarray | None = None


