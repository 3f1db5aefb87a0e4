"""Reading plugin properties, shared by phongref's Mitsuba plugins."""

from __future__ import annotations

__all__ = ["colour"]


def colour(props, name: str, default: float):
    """An RGB property of a plugin as ``mi.Color3f`` (``default`` for a grey where it is missing)."""
    import mitsuba as mi

    return mi.Color3f(props.get(name, mi.ScalarColor3f(default)))
