"""The scene description shared by the native renderer and the Mitsuba side.

A scene is a TOML file (documented in ``docs/scene-format.md``) parsed into
frozen dataclasses. Parsing validates everything once, so both renderers can
trust what they receive: every problem raises :class:`SceneError` naming the
file, the key path and the problem.
"""

from __future__ import annotations

import dataclasses
import math
import sys
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

import numpy as np

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

from phongref.errors import SceneError
from phongref.transforms import compose, look_at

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
    "Sphere",
    "Rectangle",
    "Object",
    "Scene",
    "load_scene",
    "parse_scene",
]

RGB = tuple[float, float, float]
Vec3 = tuple[float, float, float]

LOBES = ("phong", "blinn")
#: Largest samples per pixel (256²): one pixel's samples must fit a render tile.
MAX_SPP = 65536
OBJECT_TYPES = ("sphere", "rectangle")
#: Object types the format reserves for later issues.
RESERVED_OBJECT_TYPES = {"mesh": "triangle meshes"}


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
    """Image size, samples per pixel (a perfect square), background, shadows."""

    width: int = 128
    height: int = 128
    spp: int = 1
    background: RGB = (0.0, 0.0, 0.0)
    shadows: bool = False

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
class Material:
    """Coefficients of the local model (Foley et al. eq. 16.15 plus emission)."""

    name: str
    ki: RGB = (0.0, 0.0, 0.0)
    ka: float = 0.0
    kd: float = 0.0
    ks: float = 0.0
    n: float = 1.0
    Od: RGB = (1.0, 1.0, 1.0)
    Os: RGB = (1.0, 1.0, 1.0)
    lobe: Literal["phong", "blinn"] = "phong"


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


Object = Sphere | Rectangle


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

    def with_render(self, **changes: Any) -> Scene:
        """A copy with render settings changed, validated like a file would be."""
        changes = {k: v for k, v in changes.items() if v is not None}
        if not changes:
            return self
        current = {k: list(v) if isinstance(v, tuple) else v
                   for k, v in dataclasses.asdict(self.render).items()}
        merged = current | changes
        render = _parse_render(_Table(merged, "render", self.source))
        return dataclasses.replace(self, render=render)


# --------------------------------------------------------------------------
# Parsing with validation


_MISSING = object()


class _Table:
    """A TOML table being read: typed getters that know their key path."""

    def __init__(self, data: Any, path: str, source: str) -> None:
        self.path = path
        self.source = source
        if not isinstance(data, Mapping):
            raise self.error(None, f"must be a table, got {_type_name(data)}")
        self.data = data
        self.used: set[str] = set()

    def key(self, key: str | None) -> str:
        if key is None:
            return self.path or "<top level>"
        return f"{self.path}.{key}" if self.path else key

    def error(self, key: str | None, problem: str) -> SceneError:
        return SceneError(self.source, self.key(key), problem)

    def has(self, key: str) -> bool:
        return key in self.data

    def raw(self, key: str, default: Any = _MISSING) -> Any:
        self.used.add(key)
        if key not in self.data:
            if default is _MISSING:
                raise self.error(key, "missing required field")
            return default
        return self.data[key]

    def number(
        self,
        key: str,
        default: Any = _MISSING,
        *,
        minimum: float | None = 0.0,
        positive: bool = False,
        maximum: float | None = None,
    ) -> float:
        value = self.raw(key, default)
        return _check_number(value, self, key, minimum, positive, maximum)

    def integer(self, key: str, default: Any = _MISSING, *, minimum: int = 1) -> int:
        value = self.raw(key, default)
        if isinstance(value, bool) or not isinstance(value, int):
            raise self.error(key, f"must be an integer, got {_type_name(value)}")
        if value < minimum:
            raise self.error(key, f"must be >= {minimum}, got {value}")
        return value

    def boolean(self, key: str, default: Any = _MISSING) -> bool:
        value = self.raw(key, default)
        if not isinstance(value, bool):
            raise self.error(key, f"must be true or false, got {_type_name(value)}")
        return value

    def string(self, key: str, default: Any = _MISSING, choices: tuple[str, ...] = ()) -> str:
        value = self.raw(key, default)
        if not isinstance(value, str):
            raise self.error(key, f"must be a string, got {_type_name(value)}")
        if choices and value not in choices:
            raise self.error(key, f"must be one of {', '.join(choices)}; got {value!r}")
        return value

    def vector(self, key: str, default: Any = _MISSING, *, nonzero: bool = False) -> Vec3:
        value = self.raw(key, default)
        vec = _check_triple(value, self, key, minimum=None)
        if nonzero and math.hypot(*vec) == 0.0:
            raise self.error(key, "must not be a zero-length vector")
        return vec

    def rgb(self, key: str, default: Any = _MISSING) -> RGB:
        """An RGB triple of non-negative numbers; a single number means grey."""
        value = self.raw(key, default)
        if isinstance(value, int | float) and not isinstance(value, bool):
            value = [value] * 3
        return _check_triple(value, self, key, minimum=0.0)

    def table(self, key: str, default: Any = _MISSING) -> _Table:
        return _Table(self.raw(key, default), self.key(key), self.source)

    def tables(self, key: str) -> list[_Table]:
        value = self.raw(key, [])
        if not isinstance(value, list):
            raise self.error(key, f"must be an array of tables, got {_type_name(value)}")
        return [_Table(v, f"{self.key(key)}[{i}]", self.source) for i, v in enumerate(value)]

    def finish(self) -> None:
        """Reject keys nobody asked for (usually a typo)."""
        unknown = [k for k in self.data if k not in self.used]
        if unknown:
            known = ", ".join(sorted(self.used)) or "none"
            raise self.error(unknown[0], f"unknown key (known here: {known})")


def _type_name(value: Any) -> str:
    return {bool: "a boolean", int: "an integer", float: "a number", str: "a string",
            list: "an array", dict: "a table"}.get(type(value), type(value).__name__)


def _check_number(value: Any, table: _Table, key: str, minimum: float | None,
                  positive: bool, maximum: float | None) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise table.error(key, f"must be a number, got {_type_name(value)}")
    value = float(value)
    if not math.isfinite(value):
        raise table.error(key, f"must be finite, got {value}")
    if positive and value <= 0.0:
        raise table.error(key, f"must be > 0, got {value:g}")
    if minimum is not None and value < minimum:
        raise table.error(key, f"must be >= {minimum:g}, got {value:g}")
    if maximum is not None and value > maximum:
        raise table.error(key, f"must be <= {maximum:g}, got {value:g}")
    return value


def _check_triple(value: Any, table: _Table, key: str, minimum: float | None) -> Vec3:
    if not isinstance(value, list) or len(value) != 3:
        raise table.error(key, f"must be an array of 3 numbers, got {_type_name(value)}"
                          + (f" of length {len(value)}" if isinstance(value, list) else ""))
    out = []
    for i, v in enumerate(value):
        out.append(_check_number(v, table, f"{key}[{i}]", minimum, False, None))
    return (out[0], out[1], out[2])


def _parse_render(t: _Table) -> RenderSettings:
    settings = RenderSettings(
        width=t.integer("width", RenderSettings.width),
        height=t.integer("height", RenderSettings.height),
        spp=t.integer("spp", RenderSettings.spp),
        background=t.rgb("background", list(RenderSettings.background)),
        shadows=t.boolean("shadows", RenderSettings.shadows),
    )
    if math.isqrt(settings.spp) ** 2 != settings.spp:
        raise t.error("spp", f"must be a perfect square k² (1, 4, 9, 16, ...), got {settings.spp}")
    if settings.spp > MAX_SPP:
        raise t.error("spp", f"must be <= {MAX_SPP} (256²), got {settings.spp}")
    t.finish()
    return settings


def _parse_camera(t: _Table) -> Camera:
    cam = Camera(
        origin=t.vector("origin"),
        target=t.vector("target"),
        up=t.vector("up", nonzero=True),
        fov=t.number("fov", Camera.fov, minimum=None, positive=True, maximum=179.0),
    )
    t.finish()
    view = np.subtract(cam.target, cam.origin)
    if np.linalg.norm(view) == 0.0:
        raise t.error("target", "must differ from camera.origin (zero-length view direction)")
    cross = np.cross(view / np.linalg.norm(view), np.asarray(cam.up) / np.linalg.norm(cam.up))
    if np.linalg.norm(cross) < 1e-6:
        raise t.error("up", "must not be parallel to the view direction (target - origin)")
    return cam


def _parse_attenuation(t: _Table) -> Attenuation:
    value = t.raw("attenuation", "none")
    if isinstance(value, str):
        if value not in ("none", "inverse_square"):
            raise t.error("attenuation",
                          f"must be 'none', 'inverse_square' or [c1, c2, c3]; got {value!r}")
        return Attenuation(value)  # type: ignore[arg-type]
    c = _check_triple(value, t, "attenuation", minimum=0.0)
    if c[0] == c[1] == c[2] == 0.0:
        raise t.error("attenuation", "c1, c2, c3 must not all be 0 (fatt would be infinite)")
    return Attenuation("foley", c)


def _parse_light(t: _Table) -> Light:
    kind = t.string("type", choices=("point", "directional"))
    intensity = t.rgb("intensity")
    light: Light
    if kind == "point":
        light = PointLight(t.vector("position"), intensity, _parse_attenuation(t))
    else:
        light = DirectionalLight(t.vector("direction", nonzero=True), intensity)
    t.finish()
    return light


def _parse_depth_cue(t: _Table) -> DepthCue:
    cue = DepthCue(
        colour=t.rgb("colour"),
        near=t.number("near"),
        far=t.number("far"),
        s_near=t.number("s_near", 1.0, maximum=1.0),
        s_far=t.number("s_far", 0.0, maximum=1.0),
    )
    t.finish()
    if cue.far <= cue.near:
        raise t.error("far", f"must be greater than near ({cue.near:g}), got {cue.far:g}")
    return cue


def _parse_material(name: str, t: _Table) -> Material:
    mat = Material(
        name=name,
        ki=t.rgb("ki", [0.0, 0.0, 0.0]),
        ka=t.number("ka", 0.0),
        kd=t.number("kd", 0.0),
        ks=t.number("ks", 0.0),
        n=t.number("n", 1.0, positive=True),
        Od=t.rgb("Od", [1.0, 1.0, 1.0]),
        Os=t.rgb("Os", [1.0, 1.0, 1.0]),
        lobe=t.string("lobe", "phong", choices=LOBES),  # type: ignore[arg-type]
    )
    t.finish()
    return mat


def _parse_transform(t: _Table) -> list[tuple[str, Any]]:
    ops = t.raw("transform", [])
    if not isinstance(ops, list):
        raise t.error("transform", f"must be an array of tables, got {_type_name(ops)}")
    steps: list[tuple[str, Any]] = []
    for i, op in enumerate(ops):
        step = _Table(op, f"{t.key('transform')}[{i}]", t.source)
        kinds = [k for k in ("scale", "rotate", "translate") if step.has(k)]
        if len(kinds) != 1:
            raise step.error(None, "must hold exactly one of scale, rotate, translate")
        kind = kinds[0]
        if kind == "scale":
            value = step.raw("scale")
            if isinstance(value, int | float) and not isinstance(value, bool):
                value = [value] * 3
            scale = _check_triple(value, step, "scale", minimum=None)
            if 0.0 in scale:
                raise step.error("scale", "must not contain 0 (the transform would be singular)")
            steps.append(("scale", scale))
        elif kind == "rotate":
            steps.append(("rotate", (step.vector("rotate", nonzero=True),
                                     step.number("angle", minimum=None))))
        else:
            steps.append(("translate", step.vector("translate")))
        step.finish()
    return steps


def _parse_object(t: _Table, materials: Mapping[str, Material]) -> Object:
    kind = t.raw("type")
    if isinstance(kind, str) and kind in RESERVED_OBJECT_TYPES:
        raise t.error("type", f"{kind!r} ({RESERVED_OBJECT_TYPES[kind]}) is not supported yet; "
                      f"supported: {', '.join(OBJECT_TYPES)}")
    kind = t.string("type", choices=OBJECT_TYPES)
    material = t.string("material")
    if material not in materials:
        known = ", ".join(sorted(materials)) or "none defined"
        raise t.error("material", f"no material named {material!r} (materials: {known})")
    obj: Object
    if kind == "sphere":
        obj = Sphere(t.vector("center"), t.number("radius", positive=True), material)
    else:
        steps = _parse_transform(t)
        obj = Rectangle(tuple(tuple(float(x) for x in row) for row in compose(steps)), material,
                        tuple(steps))
    t.finish()
    return obj


def parse_scene(data: Mapping[str, Any], source: str = "<scene>") -> Scene:
    """Validate a scene given as a mapping (the parsed TOML) and build it.

    Parameters
    ----------
    data
        The scene as nested dicts and lists, as :mod:`tomllib` returns it.
    source
        The name used in error messages (usually the file path).

    Raises
    ------
    SceneError
        On the first problem found, naming ``source``, the key path and the
        problem.
    """
    top = _Table(data, "", source)
    description = top.string("description", "")
    render = _parse_render(top.table("render", {}))
    camera = _parse_camera(top.table("camera"))
    ambient = top.rgb("ambient", [0.0, 0.0, 0.0])
    lights = tuple(_parse_light(t) for t in top.tables("lights"))
    depth_cue = _parse_depth_cue(top.table("depth_cue")) if top.has("depth_cue") else None
    mats_table = top.table("materials", {})
    materials = {name: _parse_material(name, mats_table.table(name)) for name in mats_table.data}
    mats_table.finish()
    objects = tuple(_parse_object(t, materials) for t in top.tables("objects"))
    if not objects:
        raise top.error("objects", "a scene needs at least one object")
    top.finish()
    return Scene(render=render, camera=camera, ambient=ambient, lights=lights,
                 depth_cue=depth_cue, materials=materials, objects=objects,
                 description=description, source=source)


def load_scene(path: str | Path) -> Scene:
    """Read and validate a TOML scene file.

    Raises
    ------
    SceneError
        When the file cannot be read, is not valid TOML, or fails validation.
    """
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise SceneError(str(path), "<file>", f"cannot be read: {exc.strerror or exc}") from None
    except UnicodeDecodeError as exc:
        raise SceneError(str(path), "<file>", f"is not UTF-8 text: {exc.reason}") from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise SceneError(str(path), "<toml>", f"is not valid TOML: {exc}") from None
    return parse_scene(data, str(path))
