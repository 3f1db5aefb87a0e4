"""Render a phongref scene with Mitsuba 3."""

from __future__ import annotations

import os
import sys

import numpy as np

from phongref.errors import RenderError
from phongref.mitsuba.variant import FAST_VARIANT, choose_variant, in_probe, probe_variant
from phongref.scene import Scene

__all__ = ["set_variant", "render_mitsuba", "load_mitsuba_scene"]


def _import_mitsuba():
    """Import Mitsuba; where the LLVM probe failed, without drjit's own complaints.

    drjit tries to load libLLVM when it is imported and prints why it could
    not straight to the process's stderr. phongref has already said so in one
    warning, so those lines are silenced for that one import.
    """
    if "drjit" in sys.modules or in_probe() or probe_variant(FAST_VARIANT) is None:
        import mitsuba

        return mitsuba
    sys.stderr.flush()
    saved, devnull = os.dup(2), os.open(os.devnull, os.O_WRONLY)
    try:
        os.dup2(devnull, 2)
        import mitsuba
    finally:
        os.dup2(saved, 2)
        os.close(saved)
        os.close(devnull)
    return mitsuba


def set_variant(variant: str | None = None) -> str:
    """Activate ``variant`` (default: :func:`choose_variant`) with phongref's plugins."""
    from phongref.mitsuba.plugins import register

    name = variant or choose_variant().name
    mi = _import_mitsuba()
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
    from phongref.mitsuba.translate import to_mitsuba_dict, translate

    set_variant(variant)
    return _import_mitsuba().load_dict(to_mitsuba_dict(translate(scene)))


def render_mitsuba(scene: Scene, variant: str | None = None, seed: int = 0) -> np.ndarray:
    """Render ``scene`` with Mitsuba; linear RGB float32 ``(height, width, 3)``.

    The variant defaults to the one :func:`~phongref.mitsuba.variant.choose_variant`
    picks (llvm_ad_rgb where it works, else scalar_rgb).
    """
    ms = load_mitsuba_scene(scene, variant)
    image = _import_mitsuba().render(ms, seed=seed, spp=scene.render.spp)
    return np.array(image, dtype=np.float32)
