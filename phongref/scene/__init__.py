"""The scene description shared by both renderers: dataclasses and the TOML parser.

:mod:`phongref.scene.model` holds the frozen dataclasses and the format's
limits, :mod:`phongref.scene.parse` reads and validates scene files.
"""

from phongref.scene.model import (
    LOBES,
    MAX_ATTENUATION,
    MAX_COORD,
    MAX_EXPONENT,
    MAX_RADIANCE,
    MAX_SIZE,
    MAX_SPP,
    MIN_LENGTH,
    OBJECT_TYPES,
    PROCEDURAL_HEIGHTS,
    RESERVED_OBJECT_TYPES,
    RGB,
    SHADING_MODES,
    Attenuation,
    Bitmap,
    Bump,
    Camera,
    Checkerboard,
    DepthCue,
    DirectionalLight,
    Light,
    Material,
    MeshObject,
    Object,
    PointLight,
    ProceduralHeight,
    Rectangle,
    RenderSettings,
    Scene,
    Sphere,
    Texture,
    Vec3,
    is_texture,
)
from phongref.scene.parse import MAX_FILE_BYTES, TOP_LEVEL_KEYS, load_scene, parse_scene, tomllib

__all__ = [
    "Attenuation", "Camera", "DepthCue", "DirectionalLight", "LOBES", "Light", "MAX_ATTENUATION",
    "MAX_COORD", "MAX_EXPONENT", "MAX_RADIANCE", "MAX_SIZE", "MAX_SPP", "MIN_LENGTH", "Material",
    "OBJECT_TYPES", "Object", "PointLight", "RESERVED_OBJECT_TYPES", "RGB", "Rectangle",
    "RenderSettings", "Scene", "Sphere", "Vec3", "MAX_FILE_BYTES", "TOP_LEVEL_KEYS", "load_scene",
    "parse_scene", "tomllib", "MeshObject", "SHADING_MODES", "Checkerboard", "Bitmap", "Texture",
    "is_texture", "Bump", "ProceduralHeight", "PROCEDURAL_HEIGHTS",
]
