"""phongref: reference renders of the classic illumination and shading models.

Every model exists twice, as a compact native numpy renderer
(:func:`phongref.native.render`) and as the same setup rendered by Mitsuba 3
(:mod:`phongref.mitsuba`), from one scene description (:mod:`phongref.scene`).
"""

from phongref.errors import PhongrefError, RenderError, SceneError
from phongref.native import render
from phongref.scene import Scene, load_scene, parse_scene

__version__ = "0.1.0"

__all__ = ["PhongrefError", "RenderError", "SceneError", "Scene", "load_scene", "parse_scene",
           "render", "__version__"]
