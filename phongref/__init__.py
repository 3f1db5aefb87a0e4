"""phongref: reference renders of the classic illumination and shading models.

Every model exists twice, as a compact native numpy renderer
(:func:`phongref.native.render`) and as the same setup rendered by Mitsuba 3
(:mod:`phongref.mitsuba`), from one scene description (:mod:`phongref.scene`).
"""

from __future__ import annotations

from typing import Any

from phongref.errors import PhongrefError, RenderError, SceneError

__version__ = "0.1.0"

__all__ = ["PhongrefError", "RenderError", "SceneError", "Scene", "load_scene", "parse_scene",
           "render", "__version__"]

#: Imported on first use (PEP 562): ``import phongref`` (and so the console
#: script, before it can catch a Ctrl-C) must not import numpy.
_LAZY = {"render": "phongref.native", "Scene": "phongref.scene", "load_scene": "phongref.scene",
         "parse_scene": "phongref.scene"}


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        import importlib

        value = getattr(importlib.import_module(_LAZY[name]), name)
        globals()[name] = value  # once is enough
        return value
    raise AttributeError(f"module 'phongref' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_LAZY))
