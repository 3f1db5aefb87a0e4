"""Built-in setups: one scene per model of the lecture, shipped as TOML files."""

from __future__ import annotations

from importlib import resources
from pathlib import Path

from phongref.errors import SceneError
from phongref.scene import Scene, load_scene

__all__ = ["names", "path", "load", "resolve", "resolve_all", "is_setup"]

_ORDER = (
    "emissive", "ambient", "diffuse", "diffuse_ambient",
    "attenuation_none", "attenuation_inverse_square", "attenuation_foley", "attenuation_foley_near",
    "depth_cue", "depth_cue_meshes", "phong", "phong_coloured", "blinn", "phong_backlight", "multiple_lights",
    "shadows",
    "mesh_sphere_8x6_flat", "mesh_sphere_8x6_gouraud", "mesh_sphere_8x6",
    "mesh_sphere_16x12_flat", "mesh_sphere_16x12_gouraud", "mesh_sphere_16x12",
    "mesh_sphere_64x48_flat", "mesh_sphere_64x48_gouraud", "mesh_sphere_64x48",
    "teapot_flat", "teapot_gouraud", "teapot", "mesh_shadows",
    "problem_mach_bands", "problem_highlights", "problem_silhouette", "problem_perspective",
    "problem_orientation", "problem_t_junction", "problem_vertex_normals",
    "texture_checkerboard", "texture_teapot", "texture_wrap", "bump_plane_sphere", "bump_sine", "bump_noise",
    "normal_map_plane_sphere", "bake_high", "bake_low_mapped", "bake_low",
    "whitted_1980", "whitted_scratchapixel", "whitted_tinyraytracer", "whitted_refraction", "whitted_tir",
    "whitted_mirrors", "whitted_min_weight",
)


def names() -> list[str]:
    """Names of the built-in setups, in the lecture's order."""
    return list(_ORDER)


def path(name: str) -> Path:
    """The TOML file of a built-in setup."""
    if name not in _ORDER:
        raise SceneError(name, "<setup>", "no built-in setup of that name (see 'phongref list')")
    return Path(str(resources.files(__package__) / f"{name}.toml"))


def load(name: str) -> Scene:
    """Load a built-in setup by name."""
    return load_scene(path(name))


def resolve(name_or_file: str) -> tuple[str, Scene]:
    """A setup name or a TOML file path → (name, scene)."""
    if not name_or_file.strip():
        raise SceneError(repr(name_or_file), "<setup>", "an empty name; give a setup (see 'phongref list') "
                         "or a scene file")
    if name_or_file in _ORDER:
        return name_or_file, load(name_or_file)
    p = Path(name_or_file)
    if p.suffix == ".toml" or p.exists():
        return p.stem, load_scene(p)
    raise SceneError(name_or_file, "<setup>",
                     "neither a built-in setup nor a scene file (see 'phongref list')")


def is_setup(name_or_file: str) -> bool:
    """Whether ``name_or_file`` names a built-in setup (not a scene file)."""
    return name_or_file in _ORDER


def resolve_all(items: list[str]) -> list[tuple[str, Scene]]:
    """Setup names and scene files, mixed → ``(name, scene)`` pairs with unique names.

    No items means every built-in setup. A setup is named by its name, a file
    by its file name (``my.toml``, so it never reads as a setup); a name
    already taken gets ``-2``, ``-3``, … so that a report row or an output
    file never stands for two scenes.
    """
    out: list[tuple[str, Scene]] = []
    taken: set[str] = set()
    for item in items or names():
        name, scene = resolve(item)
        if not is_setup(item):
            name = Path(item).name
        unique, n = name, 1
        while unique in taken:
            n += 1
            unique = f"{name}-{n}"
        taken.add(unique)
        out.append((unique, scene))
    return out
