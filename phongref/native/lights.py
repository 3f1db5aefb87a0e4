"""Lights seen from a hit: attenuation, and shadow rays with Mitsuba's ray epsilons."""

from __future__ import annotations

import numpy as np

from phongref import models
from phongref.models import dot
from phongref.native.shapes import Geometry, vec_outer
from phongref.scene import DirectionalLight, PointLight

__all__ = ["fatt", "shadow_origins", "shadowed", "RAY_EPSILON", "SHADOW_EPSILON"]

f32 = np.float32
_INF = f32(np.inf)


def fatt(light: PointLight, d: np.ndarray) -> np.ndarray:
    att = light.attenuation
    if att.kind == "none":
        return models.fatt_none(d)
    if att.kind == "inverse_square":
        return models.fatt_inverse_square(d)
    return models.fatt_foley(d, *att.c)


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
        L = -np.asarray(light.direction, f32) / f32(np.linalg.norm(light.direction))
        return geometry.occluded(origin, vec_outer(np.ones(origin.shape[0], f32), L), _INF, start)
    to_light = np.asarray(light.position, f32) - origin
    dist = np.sqrt(dot(to_light, to_light))
    L = to_light / np.maximum(dist, f32(1e-12))[:, None]
    return geometry.occluded(origin, L, dist * (1 - SHADOW_EPSILON), start)


