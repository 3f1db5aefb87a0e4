"""Lights seen from a hit: attenuation, and shadow rays with Mitsuba's ray epsilons."""

from __future__ import annotations

import numpy as np

from phongref import models
from phongref.linalg import norm
from phongref.models import dot
from phongref.native.shapes import Geometry, soa, vec_outer
from phongref.scene import DirectionalLight, PointLight

__all__ = ["fatt", "light_vectors", "shadow_origins", "shadowed", "light_blocked", "RAY_EPSILON",
           "SHADOW_EPSILON"]

f32 = np.float32
_INF = f32(np.inf)


def fatt(light: PointLight, d: np.ndarray) -> np.ndarray:
    att = light.attenuation
    if att.kind == "none":
        return models.fatt_none(d)
    if att.kind == "inverse_square":
        return models.fatt_inverse_square(d)
    return models.fatt_foley(d, *att.c)


def light_vectors(light: DirectionalLight | PointLight, P: np.ndarray, N: np.ndarray, V: np.ndarray,
                  geometry: Geometry | None = None
                  ) -> tuple[np.ndarray, np.ndarray | None, np.ndarray, np.ndarray | None]:
    """The unit direction L from hits ``P`` to the light, the distance, ``N·L`` and ``L·V``.

    A directional light's L is one ``(3,)`` vector and its distance None; a
    point light's L is ``(N, 3)`` (``to_light / d``, where ``d`` is held at
    1e-12 or more: a light exactly on the surface has no direction, L = 0,
    no light). ``L·V`` is None unless a large float32 batch of a
    ``geometry`` that runs the kernels computed it with the rest
    (:func:`~phongref.native.kernels.light_vectors`, the same float32
    operations in one pass).
    """
    directional = isinstance(light, DirectionalLight)
    if directional:
        L = -np.asarray(light.direction, f32) / f32(norm(np.asarray(light.direction, float)))
    if geometry is not None and geometry.use_kernels(P.shape[0], P, N, V):
        from phongref.native import kernels

        where = L if directional else np.asarray(light.position, f32)
        L3, dist, N_dot_L, L_dot_V = kernels.light_vectors(soa(P), soa(N), soa(V), where, not directional)
        return (L, None, N_dot_L, L_dot_V) if directional else (L3.T, dist, N_dot_L, L_dot_V)
    dist = None
    if not directional:
        to_light = np.asarray(light.position, f32) - P
        dist = np.maximum(np.sqrt(dot(to_light, to_light)), f32(1e-12))
        L = to_light / dist[:, None]
    return L, dist, dot(N, L), None


#: Mitsuba's float32 ray epsilons (``math::RayEpsilon``, ``ShadowEpsilon``):
#: 1500 and 15000 float32 ulps of 1.
RAY_EPSILON = f32(2.0**-24 * 1500)
SHADOW_EPSILON = f32(2.0**-24 * 15000)


def shadow_origins(P: np.ndarray, ng: np.ndarray, towards: np.ndarray) -> np.ndarray:
    """Shadow-ray origins: off the surface along ±ng by ``(1 + max|p|)·RayEpsilon``.

    This is Mitsuba's ``spawn_ray_to`` offset (``offset_p``): along the
    geometric normal, to the side the new ray ``towards`` leaves to, so
    grazing shadow edges fall the same way in both renderers. Leaving along
    the geometric normal, not the shading one, is what makes a coarse smooth
    mesh shadow itself near its terminator, in Mitsuba as in Foley.
    """
    largest = np.maximum(np.maximum(np.abs(P[:, 0]), np.abs(P[:, 1])), np.abs(P[:, 2]))
    side = np.where(dot(ng, towards) < 0, f32(-1), f32(1))
    return P + ng * ((1 + largest) * RAY_EPSILON * side)[:, None]


def shadowed(geometry: Geometry, origin: np.ndarray, light: DirectionalLight | PointLight,
              start: np.ndarray) -> np.ndarray:
    """Whether each shadow ray towards the light is blocked before it.

    As Mitsuba's ``spawn_ray_to``: the ray runs from the offset origin to
    the light (its direction taken from the offset origin, which decides
    grazing edges) and stops ``ShadowEpsilon`` short of it.
    """
    if isinstance(light, DirectionalLight):
        L = -np.asarray(light.direction, f32) / f32(norm(np.asarray(light.direction, float)))
        return geometry.occluded(origin, vec_outer(np.ones(origin.shape[0], f32), L), _INF, start)
    to_light = np.asarray(light.position, f32) - origin
    dist = np.sqrt(dot(to_light, to_light))
    L = to_light / np.maximum(dist, f32(1e-12))[:, None]
    return geometry.occluded(origin, L, dist * (1 - SHADOW_EPSILON), start)


def light_blocked(geometry: Geometry, P: np.ndarray, ng: np.ndarray, L: np.ndarray,
                  light: DirectionalLight | PointLight, start: np.ndarray) -> np.ndarray:
    """Whether the shadow ray from each hit ``P`` (normal ``ng``, direction ``L`` to the light) is blocked.

    :func:`shadowed` from :func:`shadow_origins`; large float32 batches build
    the rays with :func:`~phongref.native.kernels.shadow_rays` instead (the
    same operations, one pass, no temporaries).
    """
    if not geometry.use_kernels(P.shape[0], P, ng, L):
        return shadowed(geometry, shadow_origins(P, ng, L), light, start)
    from phongref.native.kernels import shadow_rays

    if isinstance(light, DirectionalLight):
        towards = -np.asarray(light.direction, f32) / f32(norm(np.asarray(light.direction, float)))
        point = False
    else:
        towards = np.asarray(light.position, f32)
        point = True
    origin, d, t_max = shadow_rays(soa(P), soa(ng), soa(L), towards, point, f32(1 - SHADOW_EPSILON))
    return geometry.occluded(origin.T, d.T, t_max if point else _INF, start)
