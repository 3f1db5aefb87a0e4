"""Every term of the model as its own image: the render split into the summands that make it.

``I = ki + ka·Ia·Od + Σ_j S_j·fatt·Ip·[kd·Od·(N·L) + ks·Os·(R·V)^n] (+ kr·I_r + kt·I_t)``
(Foley et al. eq. 16.15 with emission; Whitted 1980), then depth cueing.
The terms, in order (:func:`term_names`):

- ``emission`` (``ki``) and ``ambient`` (``ka·Ia·Od``) of the surface the
  camera ray hit;
- per light j, ``diffuse_j`` and ``specular_j``, each with the light's
  attenuation and its visibility ``S_j`` (0 in shadow);
- ``depth_cue`` with depth cueing: the fog's share ``(1 − so)·Idc``, the
  terms above being dimmed by ``so`` (Foley et al. eq. 16.11);
- with Whitted ray tracing, ``reflected`` and ``transmitted``: everything
  the camera hit's reflected and refracted rays bring back (``kr·I_r``,
  ``kt·I_t``, their whole subtrees);
- ``background``: camera rays that hit nothing.

Flat and Gouraud meshes split the model at their evaluation points and
interpolate each term as they interpolate the sum. The terms sum to the
render up to float32 rounding (the sum is formed in another order).
"""

from __future__ import annotations

import numpy as np

from phongref.scene import Scene

__all__ = ["term_names", "term_index", "LOCAL_TERMS"]

#: The terms every scene has, before the per-light ones.
LOCAL_TERMS = ("emission", "ambient")


def term_names(scene: Scene) -> list[str]:
    """The names of ``scene``'s terms, in the order the renderers return them (module doc)."""
    names = list(LOCAL_TERMS)
    for j in range(len(scene.lights)):
        names += [f"diffuse_{j}", f"specular_{j}"]
    if scene.depth_cue is not None:
        names.append("depth_cue")
    if scene.render.integrator == "whitted":
        names += ["reflected", "transmitted"]
    names.append("background")
    return names


def term_index(scene: Scene) -> dict[str, int]:
    """Each term's index in :func:`term_names`."""
    return {name: i for i, name in enumerate(term_names(scene))}


def term_label(name: str) -> str:
    """A term's caption: ``diffuse_0`` → ``diffuse, light 0``."""
    kind, _, light = name.partition("_")
    if light.isdigit():
        return f"{kind}, light {light}"
    return name.replace("_", " ")


def sum_terms(terms: dict[str, np.ndarray]) -> np.ndarray:
    """The terms' sum, in float64 rounded once."""
    return np.sum([t.astype(np.float64) for t in terms.values()], axis=0).astype(np.float32)
