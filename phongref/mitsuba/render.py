"""Render a phongref scene with Mitsuba 3."""

from __future__ import annotations

import numpy as np

from phongref.errors import RenderError
from phongref.scene import Scene

__all__ = ["set_variant", "render_mitsuba", "load_mitsuba_scene"]


def set_variant(variant: str | None = None) -> str:
    """Activate ``variant`` (default: :func:`choose_variant`) with phongref's plugins."""
    import mitsuba as mi

    from phongref.mitsuba.plugins import register
    from phongref.mitsuba.variant import choose_variant

    name = variant or choose_variant().name
    if name not in mi.variants():
        raise RenderError(f"Mitsuba variant {name!r} is not available "
                          f"(available: {', '.join(mi.variants())})")
    if mi.variant() != name:
        mi.set_variant(name)
    # Python plugins are slow in scalar mode and Mitsuba says so on every
    # load; phongref warns once itself (variant.choose_variant).
    mi.set_log_level(mi.LogLevel.Error)
    register()
    return name


def load_mitsuba_scene(scene: Scene, variant: str | None = None):
    """The ``mi.Scene`` of ``scene`` in ``variant``."""
    import mitsuba as mi

    from phongref.mitsuba.translate import to_mitsuba_dict, translate

    set_variant(variant)
    return mi.load_dict(to_mitsuba_dict(translate(scene)))


def render_mitsuba(scene: Scene, variant: str | None = None, seed: int = 0) -> np.ndarray:
    """Render ``scene`` with Mitsuba; linear RGB float32 ``(height, width, 3)``.

    The variant defaults to the one :func:`~phongref.mitsuba.variant.choose_variant`
    picks (llvm_ad_rgb where it works, else scalar_rgb).
    """
    import mitsuba as mi

    ms = load_mitsuba_scene(scene, variant)
    image = mi.render(ms, seed=seed, spp=scene.render.spp)
    return np.array(image, dtype=np.float32)
