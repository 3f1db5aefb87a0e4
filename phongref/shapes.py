"""Ray casting against analytic shapes, filling the buffer of hits.

Every stage after this one (shading, film) reads only the :class:`Hits`
buffer, so a rasterizer for meshes or a ray tracer's bounce can fill the same
buffer and reuse the shading unchanged.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from phongref.models import dot
from phongref.scene import Object, Rectangle, Scene, Sphere

__all__ = ["Hits", "Geometry", "intersect_sphere", "intersect_rectangle"]

_NO_HIT = np.float32(np.inf)


@dataclass
class Hits:
    """Nearest hits of a batch of rays (all arrays share the leading shape).

    Attributes
    ----------
    t
        Distance along the (unit) ray, ``inf`` where the ray hit nothing.
    p
        Hit position, ``(..., 3)``.
    n
        Unit normal N, turned to face the viewer, ``(..., 3)``.
    v
        Unit direction V from the hit towards the viewer, ``(..., 3)``.
    uv
        Surface parameterisation (Mitsuba's for each shape), ``(..., 2)``.
    material
        Index into the scene's material table, -1 where nothing was hit.
    """

    t: np.ndarray
    p: np.ndarray
    n: np.ndarray
    v: np.ndarray
    uv: np.ndarray
    material: np.ndarray

    @property
    def valid(self) -> np.ndarray:
        """Where a ray hit something."""
        return self.material >= 0


def intersect_sphere(o: np.ndarray, d: np.ndarray, center: np.ndarray, radius: float,
                     t_min: float = 0.0) -> np.ndarray:
    """Nearest ``t > t_min`` where ``o + t·d`` meets a sphere (``inf`` on a miss).

    ``d`` must be unit length. The discriminant is formed from the distance
    of the centre to the ray line (Haines et al., *Ray Tracing Gems* ch. 7),
    which keeps float32 accurate far from the sphere, and the two roots from
    ``q = b + sign(b)·√Δ`` to avoid cancellation.
    """
    f = o - center
    b = -dot(f, d)
    # |f + b·d|² is the squared distance of the centre to the ray line.
    l = f + b[..., None] * d
    disc = radius * radius - dot(l, l)
    hit = disc >= 0
    sq = np.sqrt(np.where(hit, disc, 0))
    q = b + np.copysign(sq, b)
    c = dot(f, f) - radius * radius
    with np.errstate(divide="ignore", invalid="ignore"):
        t0 = c / q
    t1 = q
    near, far = np.minimum(t0, t1), np.maximum(t0, t1)
    t = np.where(near > t_min, near, far)
    return np.where(hit & (t > t_min), t, _NO_HIT).astype(np.float32, copy=False)


def intersect_rectangle(o: np.ndarray, d: np.ndarray, to_local: np.ndarray,
                        t_min: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """Nearest ``t > t_min`` where ``o + t·d`` meets a rectangle, and its uv.

    The rectangle is [-1, 1]² in the z = 0 plane of its local frame;
    ``to_local`` is the inverse of its 4×4 ``to_world``. As in Mitsuba,
    ``uv = ((x + 1)/2, (y + 1)/2)`` in local coordinates.
    """
    m = to_local[:3, :3].astype(np.float32)
    o_l = o @ m.T + to_local[:3, 3].astype(np.float32)
    d_l = d @ m.T
    with np.errstate(divide="ignore", invalid="ignore"):
        t = -o_l[..., 2] / d_l[..., 2]
    x = o_l[..., 0] + t * d_l[..., 0]
    y = o_l[..., 1] + t * d_l[..., 1]
    hit = (t > t_min) & (np.abs(x) <= 1) & (np.abs(y) <= 1)
    uv = np.stack([(x + 1) / 2, (y + 1) / 2], axis=-1)
    return np.where(hit, t, _NO_HIT).astype(np.float32, copy=False), uv


class Geometry:
    """The scene's shapes, prepared for ray casting (inverse matrices, normals)."""

    def __init__(self, scene: Scene) -> None:
        names = list(scene.materials)
        self.objects: list[Object] = list(scene.objects)
        self.material = np.array([names.index(o.material) for o in self.objects], dtype=np.int32)
        self._prep: list[tuple] = []
        for obj in self.objects:
            if isinstance(obj, Sphere):
                self._prep.append((np.asarray(obj.center, np.float32), np.float32(obj.radius)))
            elif isinstance(obj, Rectangle):
                m = obj.matrix()
                to_local = np.linalg.inv(m)
                # Normals transform with the inverse transpose.
                n = to_local[:3, :3].T @ np.array([0.0, 0.0, 1.0])
                self._prep.append((to_local, (n / np.linalg.norm(n)).astype(np.float32)))
            else:  # pragma: no cover - the parser rejects other types
                raise TypeError(f"unsupported object {obj!r}")

    def _intersect(self, i: int, o: np.ndarray, d: np.ndarray, t_min: float
                   ) -> tuple[np.ndarray, np.ndarray | None]:
        obj = self.objects[i]
        if isinstance(obj, Sphere):
            center, radius = self._prep[i]
            return intersect_sphere(o, d, center, radius, t_min), None
        to_local, _ = self._prep[i]
        return intersect_rectangle(o, d, to_local, t_min)

    def trace(self, o: np.ndarray, d: np.ndarray) -> Hits:
        """Nearest hit of each ray ``o + t·d`` (``d`` unit, ``o`` broadcastable)."""
        shape = d.shape[:-1]
        t = np.full(shape, _NO_HIT, dtype=np.float32)
        which = np.full(shape, -1, dtype=np.int32)
        uv = np.zeros((*shape, 2), dtype=np.float32)
        for i in range(len(self.objects)):
            ti, uvi = self._intersect(i, o, d, 0.0)
            closer = ti < t
            t = np.where(closer, ti, t)
            which[closer] = i
            if uvi is not None:
                uv[closer] = uvi[closer]
        valid = which >= 0
        p = o + np.where(valid, t, 0)[..., None] * d
        n = np.zeros_like(d)
        for i, obj in enumerate(self.objects):
            sel = which == i
            if not sel.any():
                continue
            if isinstance(obj, Sphere):
                center, radius = self._prep[i]
                local = (p[sel] - center) / radius
                n[sel] = local / np.sqrt(dot(local, local))[..., None]
                # Mitsuba's sphere uv: u = φ/2π, v = θ/π with θ from +z.
                phi = np.arctan2(local[..., 1], local[..., 0])
                uv[sel, 0] = np.where(phi < 0, phi + 2 * np.pi, phi) / (2 * np.pi)
                uv[sel, 1] = np.arccos(np.clip(local[..., 2], -1, 1)) / np.pi
            else:
                n[sel] = self._prep[i][1]
        # Surfaces are two-sided: N faces the viewer (V = -d).
        flip = dot(n, d) > 0
        n[flip] = -n[flip]
        material = np.where(valid, self.material[np.maximum(which, 0)], -1)
        return Hits(t=t, p=p, n=n, v=-d, uv=uv, material=material)

    def occluded(self, o: np.ndarray, d: np.ndarray, t_max: np.ndarray) -> np.ndarray:
        """Whether anything lies on ``o + t·d`` for ``0 < t < t_max`` (shadow rays)."""
        blocked = np.zeros(d.shape[:-1], dtype=bool)
        for i in range(len(self.objects)):
            ti, _ = self._intersect(i, o, d, 0.0)
            blocked |= ti < t_max
        return blocked
