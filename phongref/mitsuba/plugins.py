"""Registering phongref's Mitsuba plugins: the ``classic_phong`` BSDF and ``classic`` integrator.

Everything here is computed by Mitsuba and drjit from Mitsuba's own
intersections and emitter queries; nothing calls the native renderer. The
models are written out again, in drjit, from the same equations (Foley et al.
§16.1–16.2), so a slip in either implementation shows as a difference.

The plugins live one per file (:mod:`phongref.mitsuba.bsdfs.classic_phong`,
:mod:`phongref.mitsuba.integrators.classic`). Mitsuba is imported only when
:func:`register` is called, after a variant is set (see
:func:`phongref.mitsuba.render.set_variant`).
"""

from __future__ import annotations

from phongref.mitsuba.bsdfs import classic_phong
from phongref.mitsuba.integrators import classic
from phongref.mitsuba.textures import procedural_height

__all__ = ["register", "BSDF_NAME", "INTEGRATOR_NAME", "HEIGHT_TEXTURE"]

BSDF_NAME = classic_phong.NAME
INTEGRATOR_NAME = classic.NAME
HEIGHT_TEXTURE = procedural_height.NAME


_registered: set[str] = set()


def register() -> None:
    """Register the plugins for the current variant (idempotent)."""
    import mitsuba as mi

    variant = mi.variant()
    if variant in _registered:
        return
    bsdf_cls, integrator_cls = classic_phong.define(), classic.define()
    mi.register_bsdf(BSDF_NAME, lambda props: bsdf_cls(props))
    mi.register_integrator(INTEGRATOR_NAME, lambda props: integrator_cls(props))
    height_cls = procedural_height.define()
    mi.register_texture(procedural_height.NAME, lambda props: height_cls(props))
    _registered.add(variant)
