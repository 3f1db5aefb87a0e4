"""The scene description shared by the native renderer and the Mitsuba side: its dataclasses.

A scene is a TOML file (documented in ``docs/scene-format.md``) parsed by
:mod:`phongref.scene.parse` into these frozen dataclasses. Parsing validates
everything once, so both renderers can trust what they receive. The limits
of the format (what float32 can carry through the models) live here too.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np

from phongref.transforms import look_at

__all__ = [
    "RGB",
    "Vec3",
    "Attenuation",
    "RenderSettings",
    "Camera",
    "PointLight",
    "DirectionalLight",
    "Light",
    "DepthCue",
    "Material",
    "Checkerboard",
    "Bitmap",
    "Texture",
    "Bump",
    "ProceduralHeight",
    "PROCEDURAL_HEIGHTS",
    "is_texture",
    "Sphere",
    "Rectangle",
    "MeshObject",
    "Object",
    "Scene",
]

RGB = tuple[float, float, float]
Vec3 = tuple[float, float, float]

LOBES = ("phong", "blinn")
#: Largest samples per pixel (256²): one pixel's samples must fit a render tile.
MAX_SPP = 65536
OBJECT_TYPES = ("sphere", "rectangle", "mesh")
#: Largest image width and height: 16384² float32 RGB is already 3 GiB; more
#: is a typo, not a reference render (and memory is checked before rendering).
MAX_SIZE = 16384

# Bounds on values, so that everything the file says survives float32 (largest
# 3.4e38, about 7 digits, smallest normal 1.2e-38) through both renderers:
# squared distances (attenuation, ray-sphere discriminants) of positions up to
# 1e6 stay below 1e13, sums of products of three radiometric values up to 1e6
# (fatt·Ip·kd·Od, ks·Os·Ip, Ia·ka·Od) stay below 1e19, and a length, scale
# factor or direction of at least 1e-6 squares to at least 1e-12, far from
# float32's underflow. Larger scenes can be rescaled to fit: the models do not
# depend on units. Documented in docs/scene-format.md ("Limits").
#: Largest |coordinate| of a position or translation, and largest length
#: (radius, scale factor, depth-cue distance).
MAX_COORD = 1e6
#: Smallest non-zero length, scale factor, largest attenuation coefficient
#: and direction norm; the smallest exponent n.
MIN_LENGTH = 1e-6
#: Largest radiometric value: intensities, colours, ka, kd, ks, ki.
MAX_RADIANCE = 1e6
#: Largest specular exponent n and attenuation coefficient.
MAX_EXPONENT = 1e6
MAX_ATTENUATION = 1e6
#: Object types the format reserves for later issues.
RESERVED_OBJECT_TYPES: dict[str, str] = {}


@dataclass(frozen=True)
class Attenuation:
    """Light-source attenuation ``fatt`` (Foley et al. §16.1.5).

    ``kind`` is ``"none"`` (fatt = 1), ``"inverse_square"`` (1/d²) or
    ``"foley"`` (``min(1/(c1 + c2·d + c3·d²), 1)`` with ``c = (c1, c2, c3)``).
    """

    kind: Literal["none", "inverse_square", "foley"] = "none"
    c: Vec3 = (1.0, 0.0, 0.0)

    def polynomial(self) -> tuple[float, float, float, bool]:
        """``(c1, c2, c3, clamp)`` such that fatt = [min](1/(c1 + c2·d + c3·d²), 1)."""
        if self.kind == "none":
            return (1.0, 0.0, 0.0, False)
        if self.kind == "inverse_square":
            return (0.0, 0.0, 1.0, False)
        return (*self.c, True)


@dataclass(frozen=True)
class RenderSettings:
    """Image size, samples per pixel (a perfect square), background, shadows, integrator.

    ``integrator`` is ``"local"`` (the local model at the first hit) or
    ``"whitted"`` (Whitted 1980: the local model plus reflected and refracted
    rays, to ``max_depth`` of them along any path; shadow rays always).
    """

    width: int = 128
    height: int = 128
    spp: int = 1
    background: RGB = (0.0, 0.0, 0.0)
    shadows: bool = False
    integrator: Literal["local", "whitted"] = "local"
    max_depth: int = 5
    #: Whitted: a ray carrying less than this (its largest channel) is not traced (Hall and
    #: Greenberg's adaptive tree depth, 1983): it bounds the live rays per sample by 1/min_weight.
    #: Off by default, so that a reference is the exact sum to max_depth: a dropped child of weight w
    #: loses w·L, and what its subtree brings back (L) is bounded by the scene's radiance, not by the
    #: image's maximum (a dim room in whose glass a lamp of ki = 100 shows), so no w > 0 keeps every
    #: loss within the comparison's 1e-5 of the maximum (1e-4 moved Fresnel glass by 6.8e-5 of it).
    min_weight: float = 0.0

    @property
    def strata(self) -> int:
        """k, the side of the k×k grid of pixel strata (spp = k²)."""
        return math.isqrt(self.spp)


@dataclass(frozen=True)
class Camera:
    """Pinhole camera; ``fov`` is the horizontal field of view in degrees."""

    origin: Vec3 = (0.0, 0.0, 5.0)
    target: Vec3 = (0.0, 0.0, 0.0)
    up: Vec3 = (0.0, 1.0, 0.0)
    fov: float = 40.0

    def to_world(self) -> np.ndarray:
        """4×4 camera-to-world matrix (Mitsuba's ``look_at``)."""
        return look_at(self.origin, self.target, self.up)


@dataclass(frozen=True)
class PointLight:
    """A point light of intensity ``Ip`` (RGB) at ``position``."""

    position: Vec3
    intensity: RGB
    attenuation: Attenuation = field(default_factory=Attenuation)
    type: Literal["point"] = "point"


@dataclass(frozen=True)
class DirectionalLight:
    """A light at infinity; ``direction`` is the direction the light travels."""

    direction: Vec3
    intensity: RGB
    type: Literal["directional"] = "directional"

    @property
    def attenuation(self) -> Attenuation:
        """A directional light is never attenuated (fatt = 1)."""
        return Attenuation("none")


Light = PointLight | DirectionalLight


@dataclass(frozen=True)
class DepthCue:
    """Foley's depth cueing: blend towards ``colour`` (Idc) with distance."""

    colour: RGB
    near: float
    far: float
    s_near: float = 1.0
    s_far: float = 0.0


@dataclass(frozen=True)
class Checkerboard:
    """Mitsuba's ``checkerboard`` texture over an object's uv.

    With ``(u', v') = (u·scale[0], v·scale[1])``: ``colour0`` where
    ``frac(u') > ½`` equals ``frac(v') > ½``, else ``colour1``. Colours are RGB
    triples, or numbers for a scalar coefficient (ka, kd, ks).
    """

    colour0: RGB | float
    colour1: RGB | float
    scale: tuple[float, float] = (1.0, 1.0)
    type: Literal["checkerboard"] = "checkerboard"


@dataclass(frozen=True, eq=False)
class Bitmap:
    """Mitsuba's ``bitmap`` texture: an image over an object's uv, with Mitsuba's lookup.

    ``data`` is ``(H, W, 3)`` float32 linear RGB, row 0 at v = 0 (no flip):
    an 8-bit PNG decoded from sRGB per texel, an EXR as stored. At
    ``(u', v') = (u·scale[0], v·scale[1])``: ``bilinear`` interpolates at
    ``(u'·W − ½, v'·H − ½)``, ``nearest`` takes texel ``floor(u'·W), floor(v'·H)``;
    ``wrap`` is ``repeat``, ``clamp`` or ``mirror``. A scalar coefficient
    reads the texel's luminance (0.212671, 0.715160, 0.072169).
    """

    path: str
    data: np.ndarray
    filter: Literal["bilinear", "nearest"] = "bilinear"
    wrap: Literal["repeat", "clamp", "mirror"] = "repeat"
    scale: tuple[float, float] = (1.0, 1.0)
    type: Literal["bitmap"] = "bitmap"

    def __eq__(self, other: object) -> bool:
        """The same lookup of the same texels (the path may be spelled differently)."""
        if not isinstance(other, Bitmap):
            return NotImplemented
        return ((self.filter, self.wrap, self.scale) == (other.filter, other.wrap, other.scale)
                and self.data.shape == other.data.shape and bool(np.array_equal(self.data, other.data)))

    __hash__ = None  # type: ignore[assignment]  # holds an array


Texture = Checkerboard | Bitmap


#: The procedural height fields (:mod:`phongref.heights`).
PROCEDURAL_HEIGHTS = ("sine", "noise")


@dataclass(frozen=True)
class ProceduralHeight:
    """A procedural height ``h(u, v)`` of about ±1 (:mod:`phongref.heights`).

    ``sine``: ``sin(2π·fu·u)·sin(2π·fv·v)``; ``noise``: seeded gradient noise
    (Perlin 2002) on the lattice ``(u·fu, v·fv)``, whole-number frequencies.
    """

    kind: Literal["sine", "noise"]
    frequency: tuple[float, float]
    seed: int = 0
    type: Literal["procedural"] = "procedural"


@dataclass(frozen=True)
class Bump:
    """Blinn's bump mapping (1978): a height field ``F = scale·h(u, v)`` displacing the surface along
    its normal.

    ``height`` is a bitmap read raw (no sRGB decode; a scalar height is the
    luminance of its texels) or a :class:`ProceduralHeight` (``scale`` is then
    its amplitude). Only the normal is perturbed
    (:func:`phongref.models.blinn_bump_normal`), from F's derivatives.
    """

    height: Bitmap | ProceduralHeight
    scale: float
    type: Literal["bump"] = "bump"


def is_texture(value: object) -> bool:
    """Whether a material field holds a texture rather than a constant."""
    return isinstance(value, Checkerboard | Bitmap)


@dataclass(frozen=True)
class Material:
    """Coefficients of the local model (Foley et al. eq. 16.15 plus emission)."""

    name: str
    ki: RGB | Texture = (0.0, 0.0, 0.0)
    ka: float | Texture = 0.0
    kd: float | Texture = 0.0
    ks: float | Texture = 0.0
    n: float = 1.0
    Od: RGB | Texture = (1.0, 1.0, 1.0)
    Os: RGB | Texture = (1.0, 1.0, 1.0)
    lobe: Literal["phong", "blinn"] = "phong"
    bump: Bump | None = None
    #: Whitted's reflected- and transmitted-ray coefficients, the inside's index of refraction,
    #: and whether kr, kt are replaced by the exact Fresnel F and 1 − F.
    kr: RGB = (0.0, 0.0, 0.0)
    kt: RGB = (0.0, 0.0, 0.0)
    ior: float = 1.0
    fresnel: bool = False
    #: A tangent-space normal map, read raw: ``n_l = 2·rgb − 1`` in the frame (s, t, n).
    normal_map: Bitmap | None = None

    @property
    def perturbed(self) -> bool:
        """Whether the material perturbs the shading normal (a bump or a normal map)."""
        return self.bump is not None or self.normal_map is not None

    #: The fields that may hold a texture: colours, then scalars.
    TEXTURABLE_COLOURS = ("ki", "Od", "Os")
    TEXTURABLE_SCALARS = ("ka", "kd", "ks")

    @property
    def textures(self) -> dict[str, Texture]:
        """The fields of this material that hold a texture."""
        return {f: getattr(self, f) for f in self.TEXTURABLE_COLOURS + self.TEXTURABLE_SCALARS
                if is_texture(getattr(self, f))}


@dataclass(frozen=True)
class Sphere:
    """A sphere of ``radius`` around ``center``."""

    center: Vec3
    radius: float
    material: str
    type: Literal["sphere"] = "sphere"


@dataclass(frozen=True)
class Rectangle:
    """The square [-1, 1]² of the z = 0 plane (normal +z) moved by ``to_world``.

    ``steps`` are the file's transform steps, ``("scale", (sx, sy, sz))``,
    ``("rotate", (axis, angle))`` or ``("translate", (tx, ty, tz))``, applied
    in order; ``to_world`` is their row-major 4×4 matrix (a tuple of rows).
    """

    to_world: tuple[tuple[float, ...], ...]
    material: str
    steps: tuple[tuple[str, Any], ...] = ()
    type: Literal["rectangle"] = "rectangle"

    def matrix(self) -> np.ndarray:
        """``to_world`` as a float64 array of shape (4, 4)."""
        return np.array(self.to_world, dtype=np.float64)


#: How a mesh is shaded (Foley et al. §16.2.3–16.2.5): one intensity per
#: triangle, intensities interpolated from the vertices, or normals
#: interpolated and the model evaluated at every point.
SHADING_MODES = ("flat", "gouraud", "phong")


@dataclass(frozen=True, eq=False)
class MeshObject:
    """A triangle mesh in world space: the file's or generator's mesh moved by its transform.

    ``vertices`` ``(V, 3)`` and unit ``normals`` ``(V, 3)`` are float32 world
    coordinates (normals moved by the inverse transpose), ``faces`` ``(F, 3)``
    int32 (counter-clockwise = front), ``uvs`` ``(V, 2)`` or None. Both
    renderers receive these same arrays. ``source`` names the file or the
    generator; ``steps`` are the transform steps as for a rectangle.
    """

    vertices: np.ndarray
    faces: np.ndarray
    normals: np.ndarray
    uvs: np.ndarray | None
    material: str
    shading: Literal["flat", "gouraud", "phong"] = "phong"
    source: str = ""
    steps: tuple[tuple[str, Any], ...] = ()
    type: Literal["mesh"] = "mesh"
    #: ``(F,)`` int32 polygon of each triangle (consecutive fans), or None: every
    #: triangle its own polygon. Only the scanline rasterizer sees polygons.
    polygons: np.ndarray | None = None
    #: The OBJ/PLY file the mesh was read from (None for a generator's mesh).
    file: str | None = None

    @property
    def triangle_count(self) -> int:
        """The number of triangles."""
        return int(self.faces.shape[0])


Object = Sphere | Rectangle | MeshObject


@dataclass(frozen=True)
class Scene:
    """A validated scene: what both renderers render."""

    render: RenderSettings = field(default_factory=RenderSettings)
    camera: Camera = field(default_factory=Camera)
    ambient: RGB = (0.0, 0.0, 0.0)
    lights: tuple[Light, ...] = ()
    depth_cue: DepthCue | None = None
    materials: Mapping[str, Material] = field(default_factory=dict)
    objects: tuple[Object, ...] = ()
    description: str = ""
    source: str = "<scene>"

    def input_files(self) -> dict[str, str]:
        """Every file this scene was read from: its path → what it is to the scene.

        The scene file itself, each mesh file, and each bitmap (textures, bump
        height maps, normal maps); a command must not write over any of them.
        """
        files: dict[str, str] = {}
        if self.source and not self.source.startswith("<"):
            files[self.source] = "the scene file"
        for name, m in self.materials.items():
            maps = {f"materials.{name}.{f}": tex for f, tex in m.textures.items()}
            if m.bump is not None:
                maps[f"materials.{name}.bump"] = m.bump.height
            if m.normal_map is not None:
                maps[f"materials.{name}.normal_map"] = m.normal_map
            for key, tex in maps.items():
                if isinstance(tex, Bitmap):
                    files.setdefault(tex.path, f"the bitmap of {key}")
        for i, obj in enumerate(self.objects):
            if isinstance(obj, MeshObject) and obj.file:
                files.setdefault(obj.file, f"the mesh file of objects[{i}]")
        return files

    def with_render(self, **changes: Any) -> Scene:
        """A copy with render settings changed, validated like a file would be."""
        changes = {k: v for k, v in changes.items() if v is not None}
        if not changes:
            return self
        current = {k: list(v) if isinstance(v, tuple) else v
                   for k, v in dataclasses.asdict(self.render).items()}
        if current.get("integrator") != "whitted" and "integrator" not in changes:
            current.pop("max_depth", None)  # only a whitted scene may name them
            current.pop("min_weight", None)
        merged = current | changes
        from phongref.scene.parse import _parse_render, _Table  # parse builds on this module

        render = _parse_render(_Table(merged, "render", self.source))
        return dataclasses.replace(self, render=render)


