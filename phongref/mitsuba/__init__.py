"""The Mitsuba 3 side: the same scenes rendered by an independent renderer.

Mitsuba is imported lazily: nothing here loads it until a render is asked
for, and the variant is chosen by a crash-proof probe
(:mod:`phongref.mitsuba.variant`).
"""

from phongref.mitsuba.render import load_mitsuba_scene, render_mitsuba, set_variant

__all__ = ["render_mitsuba", "load_mitsuba_scene", "set_variant"]
