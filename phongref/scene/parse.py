"""Parsing and validating scene files (TOML) into :mod:`phongref.scene.model`.

Every problem raises :class:`~phongref.errors.SceneError` naming the file,
the key path and the problem.
"""

from __future__ import annotations

import math
import os
import stat
import sys
import warnings
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

from phongref.errors import PhongrefError, SceneError, SceneWarning
from phongref.linalg import det3, inverse, norm, transform_points, transform_vectors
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
    Vec3,
)
from phongref.transforms import compose

# --------------------------------------------------------------------------
# Parsing with validation


_MISSING = object()


class _Table:
    """A TOML table being read: typed getters that know their key path.

    ``kind`` names its entry of :data:`TABLE_KEYS`: the keys it may hold (None: any, as
    the materials table, whose keys are names).
    """

    def __init__(self, data: Any, path: str, source: str, kind: str | None = None) -> None:
        self.path = path
        self.source = source
        self.kind = kind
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
        # The parser reads only what TABLE_KEYS lists, so that the lists in messages are complete.
        if self.kind is not None and key not in TABLE_KEYS[self.kind]:
            raise AssertionError(f"{self.kind} reads {key!r}, which TABLE_KEYS[{self.kind!r}] lacks")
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

    def integer(self, key: str, default: Any = _MISSING, *, minimum: int = 1,
                maximum: int | None = None) -> int:
        value = self.raw(key, default)
        if isinstance(value, bool) or not isinstance(value, int):
            raise self.error(key, f"must be an integer, got {_type_name(value)}")
        if value < minimum:
            raise self.error(key, f"must be >= {minimum}, got {_int_text(value)}")
        if maximum is not None and value > maximum:
            raise self.error(key, f"must be <= {maximum}, got {_int_text(value)}")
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
        """A point or direction, each component within ±MAX_COORD.

        ``nonzero``: a direction, whose norm must be at least MIN_LENGTH.
        """
        value = self.raw(key, default)
        vec = _check_triple(value, self, key, minimum=-MAX_COORD, maximum=MAX_COORD)
        if nonzero:
            norm = math.hypot(*vec)
            if norm == 0.0:
                raise self.error(key, "must not be a zero-length vector")
            if norm < MIN_LENGTH:
                raise self.error(key, f"must have a length of at least {MIN_LENGTH:g}, got {norm:g}")
        return vec

    def rgb(self, key: str, default: Any = _MISSING) -> RGB:
        """An RGB triple of numbers in [0, MAX_RADIANCE]; a single number means grey."""
        value = self.raw(key, default)
        if isinstance(value, int | float) and not isinstance(value, bool):
            value = [value] * 3
        return _check_triple(value, self, key, minimum=0.0, maximum=MAX_RADIANCE)

    def length(self, key: str, default: Any = _MISSING) -> float:
        """A positive length in [MIN_LENGTH, MAX_COORD]."""
        value = self.number(key, default, minimum=None, positive=True, maximum=MAX_COORD)
        if value < MIN_LENGTH:
            raise self.error(key, f"must be >= {MIN_LENGTH:g}, got {value:g}")
        return value

    def table(self, key: str, default: Any = _MISSING, kind: str | None = None) -> _Table:
        return _Table(self.raw(key, default), self.key(key), self.source, kind)

    def tables(self, key: str, kind: str | None = None) -> list[_Table]:
        value = self.raw(key, [])
        if not isinstance(value, list):
            raise self.error(key, f"must be an array of tables, got {_type_name(value)}")
        return [_Table(v, f"{self.key(key)}[{i}]", self.source, kind) for i, v in enumerate(value)]

    def finish(self) -> None:
        """Reject keys nobody asked for (usually a typo), listing every key this kind of table takes."""
        known_keys = TABLE_KEYS[self.kind] if self.kind is not None else self.used
        unknown = [k for k in self.data if k not in self.used and k not in known_keys]
        if not unknown:
            unknown = [k for k in self.data if k not in self.used]
        if unknown:
            known = ", ".join(sorted(known_keys)) or "none"
            raise self.error(unknown[0], f"unknown key (known here: {known})")


def _type_name(value: Any) -> str:
    return {bool: "a boolean", int: "an integer", float: "a number", str: "a string",
            list: "an array", dict: "a table"}.get(type(value), type(value).__name__)


def _int_text(value: int) -> str:
    """An integer for a message; a huge one by its size (str() refuses > 4300 digits)."""
    if value.bit_length() <= 128:
        return str(value)
    return f"an integer of about {int(value.bit_length() * math.log10(2))} digits"


def _check_number(value: Any, table: _Table, key: str, minimum: float | None,
                  positive: bool, maximum: float | None) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise table.error(key, f"must be a number, got {_type_name(value)}")
    try:
        value = float(value)
    except OverflowError:  # an integer beyond the float range
        raise table.error(key, f"must be finite, got {_int_text(value)}") from None
    if not math.isfinite(value):
        raise table.error(key, f"must be finite, got {value}")
    if positive and value <= 0.0:
        raise table.error(key, f"must be > 0, got {value:g}")
    if minimum is not None and value < minimum:
        raise table.error(key, f"must be >= {minimum:g}, got {value:g}")
    if maximum is not None and value > maximum:
        raise table.error(key, f"must be <= {maximum:g}, got {value:g}")
    return value


def _check_triple(value: Any, table: _Table, key: str, minimum: float | None,
                  maximum: float | None = None) -> Vec3:
    if not isinstance(value, list) or len(value) != 3:
        raise table.error(key, f"must be an array of 3 numbers, got {_type_name(value)}"
                          + (f" of length {len(value)}" if isinstance(value, list) else ""))
    out = []
    for i, v in enumerate(value):
        out.append(_check_number(v, table, f"{key}[{i}]", minimum, False, maximum))
    return (out[0], out[1], out[2])


def _parse_render(t: _Table) -> RenderSettings:
    t.kind = "render"
    settings = RenderSettings(
        width=t.integer("width", RenderSettings.width, maximum=MAX_SIZE),
        height=t.integer("height", RenderSettings.height, maximum=MAX_SIZE),
        spp=t.integer("spp", RenderSettings.spp),
        background=t.rgb("background", list(RenderSettings.background)),
        # Whitted's model has shadow rays (S_j): on unless the file turns them off.
        shadows=t.boolean("shadows", t.data.get("integrator") == "whitted"),
        integrator=t.string("integrator", RenderSettings.integrator, choices=INTEGRATORS),  # type: ignore[arg-type]
        max_depth=t.integer("max_depth", RenderSettings.max_depth, minimum=0, maximum=MAX_DEPTH),
        min_weight=t.number("min_weight", RenderSettings.min_weight, maximum=1.0),
    )
    if t.has("min_weight") and settings.integrator != "whitted":
        raise t.error("min_weight", "only the whitted integrator traces secondary rays; set "
                      "integrator = \"whitted\" (or leave min_weight out)")
    if t.has("max_depth") and settings.integrator != "whitted":
        raise t.error("max_depth", "only the whitted integrator traces secondary rays; set "
                      "integrator = \"whitted\" (or leave max_depth out)")
    if math.isqrt(settings.spp) ** 2 != settings.spp:
        raise t.error("spp", f"must be a perfect square k² (1, 4, 9, 16, ...), got {settings.spp}")
    if settings.spp > MAX_SPP:
        raise t.error("spp", f"must be <= {MAX_SPP} (256²), got {settings.spp}")
    t.finish()
    return settings


def _parse_camera(t: _Table) -> Camera:
    t.kind = "camera"
    cam = Camera(
        origin=t.vector("origin"),
        target=t.vector("target"),
        up=t.vector("up", nonzero=True),
        fov=t.number("fov", Camera.fov, minimum=None, positive=True, maximum=179.0),
    )
    t.finish()
    view = np.subtract(cam.target, cam.origin)
    if norm(view) == 0.0:
        raise t.error("target", "must differ from camera.origin (zero-length view direction)")
    if norm(view) < MIN_LENGTH:
        raise t.error("target", f"must be at least {MIN_LENGTH:g} from camera.origin, "
                      f"got {norm(view):g}")
    cross = np.cross(view / norm(view), np.asarray(cam.up) / norm(np.asarray(cam.up)))
    if norm(cross) < 1e-6:
        raise t.error("up", "must not be parallel to the view direction (target - origin)")
    return cam


def _parse_attenuation(t: _Table) -> Attenuation:
    value = t.raw("attenuation", "none")
    if isinstance(value, str):
        if value not in ("none", "inverse_square"):
            raise t.error("attenuation",
                          f"must be 'none', 'inverse_square' or [c1, c2, c3]; got {value!r}")
        return Attenuation(value)  # type: ignore[arg-type]
    c = _check_triple(value, t, "attenuation", minimum=0.0, maximum=MAX_ATTENUATION)
    if c[0] == c[1] == c[2] == 0.0:
        raise t.error("attenuation", "c1, c2, c3 must not all be 0 (fatt would be infinite)")
    if max(c) < MIN_LENGTH:  # 1/(c1 + c2·d + c3·d²) would overflow float32
        raise t.error("attenuation", f"the largest of c1, c2, c3 must be >= {MIN_LENGTH:g}, "
                      f"got {max(c):g}")
    return Attenuation("foley", c)


def _parse_light(t: _Table) -> Light:
    kind = t.string("type", choices=("point", "directional"))
    t.kind = f"{kind} light"
    intensity = t.rgb("intensity")
    light: Light
    if kind == "point":
        light = PointLight(t.vector("position"), intensity, _parse_attenuation(t))
    else:
        light = DirectionalLight(t.vector("direction", nonzero=True), intensity)
    t.finish()
    return light


def _parse_depth_cue(t: _Table) -> DepthCue:
    t.kind = "depth_cue"
    cue = DepthCue(
        colour=t.rgb("colour"),
        near=t.number("near", maximum=MAX_COORD),
        far=t.number("far", maximum=MAX_COORD),
        s_near=t.number("s_near", 1.0, maximum=1.0),
        s_far=t.number("s_far", 0.0, maximum=1.0),
    )
    t.finish()
    if cue.far <= cue.near:
        raise t.error("far", f"must be greater than near ({cue.near:g}), got {cue.far:g}")
    if cue.far - cue.near < MIN_LENGTH:  # so would divide by almost 0
        raise t.error("far", f"must be greater than near ({cue.near:g}) by at least {MIN_LENGTH:g}, "
                      f"got {cue.far:g}")
    return cue


def _scene_relative(t: _Table, name: str) -> Path:
    """A file named in a scene: as given if absolute, else relative to the scene file (or the cwd)."""
    base = Path(t.source).parent if t.source and not t.source.startswith("<") else Path.cwd()
    return Path(name) if Path(name).is_absolute() else base / name


TEXTURE_KINDS = ("checkerboard", "bitmap")
TEXTURE_FILTERS = ("bilinear", "nearest")
TEXTURE_WRAPS = ("repeat", "clamp", "mirror")


def _parse_texture(t: _Table, key: str, scalar: bool):
    """A texture in place of a constant: ``{ checkerboard = {…} }`` or ``{ bitmap = "file", … }``."""
    tex = t.table(key)
    kinds = [k for k in TEXTURE_KINDS if tex.has(k)]
    if len(kinds) != 1:
        raise tex.error(None, f"a texture must hold exactly one of {', '.join(TEXTURE_KINDS)}"
                        + (f" (got {', '.join(map(repr, tex.data))})" if tex.data else ""))
    tex.kind = f"{kinds[0]} texture"

    def scale_of(table: _Table, maximum: float = MAX_COORD):
        value = table.raw("scale", [1.0, 1.0])
        if isinstance(value, int | float) and not isinstance(value, bool):
            value = [value, value]
        if not isinstance(value, list) or len(value) != 2:
            raise table.error("scale", f"must be an array of 2 numbers (u, v), got {_type_name(value)}"
                              + (f" of length {len(value)}" if isinstance(value, list) else ""))
        out = tuple(_check_number(v, table, f"scale[{i}]", None, True, maximum)
                    for i, v in enumerate(value))
        for i, v in enumerate(out):
            if v < MIN_LENGTH:
                raise table.error(f"scale[{i}]", f"must be >= {MIN_LENGTH:g}, got {v:g}")
        return out

    if kinds[0] == "checkerboard":
        sub = tex.table("checkerboard", kind="checkerboard")
        if scalar:
            c0 = sub.number("colour0", 0.4, maximum=MAX_RADIANCE)
            c1 = sub.number("colour1", 0.2, maximum=MAX_RADIANCE)
        else:
            c0, c1 = sub.rgb("colour0", [0.4, 0.4, 0.4]), sub.rgb("colour1", [0.2, 0.2, 0.2])
        out = Checkerboard(c0, c1, scale_of(sub, MAX_CHECKER_SCALE))
        sub.finish()
    else:
        from phongref.scene.textures import check_texels, load_texture

        name = tex.string("bitmap")
        if not name.strip():
            raise tex.error("bitmap", "an empty file name; give the texture image's path")
        # Absolute: Mitsuba reads the file again by its path, whatever the working directory is then.
        path = _scene_relative(t, name).resolve()
        filter_ = tex.string("filter", "bilinear", choices=TEXTURE_FILTERS)
        wrap = tex.string("wrap", "repeat", choices=TEXTURE_WRAPS)
        scale = scale_of(tex)
        try:
            data = load_texture(path)
            # Its texels stand for the constant the key would hold: the same limits.
            check_texels(path, data, 0.0, MAX_RADIANCE, f" (the limit of {key}, texture or constant)")
        except PhongrefError as exc:
            raise tex.error("bitmap", str(exc)) from None
        _check_texel_rate(tex, "scale", scale, data, path)
        out = Bitmap(str(path), data, filter_, wrap, scale)  # type: ignore[arg-type]
    tex.finish()
    return out


def _pair(table: _Table, key: str, default: list[float], minimum: float,
          maximum: float) -> tuple[float, float]:
    """A number or an array of two numbers ``(u, v)`` in [minimum, maximum]."""
    value = table.raw(key, default)
    if isinstance(value, int | float) and not isinstance(value, bool):
        value = [value, value]
    if not isinstance(value, list) or len(value) != 2:
        raise table.error(key, f"must be a number or an array of 2 numbers (u, v), got {_type_name(value)}"
                          + (f" of length {len(value)}" if isinstance(value, list) else ""))
    out = tuple(_check_number(v, table, f"{key}[{i}]", None, True, maximum) for i, v in enumerate(value))
    for i, v in enumerate(out):
        if v < minimum:
            raise table.error(f"{key}[{i}]", f"must be >= {minimum:g}, got {v:g}")
    return out  # type: ignore[return-value]


#: The largest frequency of a procedural height (cycles per unit of uv), the noise lattice's bound:
#: at 1000 the renderers part even for a gentle bump (amplitude 0.001: max_rel 0.15, bump_sine at
#: 96x72x4), at 100 they agree for one of 0.01; bump_noise passes at 256. (A steep bump parts them
#: at lower frequencies too: docs/scene-format.md, "Where two float32 renderers part".)
MAX_FREQUENCY = 256.0
#: The largest |amplitude| of a bump (its F = amplitude·h, or scale·h for a bitmap): bump_sine parts
#: (max_rel 0.23) from 1500, bump_noise and a bitmap bump from 1e3–1e4; 100 keeps a margin of 10.
MAX_BUMP = 100.0
#: The largest checkerboard scale (cells per unit of uv): the renderers' float32 u·scale differ by
#: ~1e-7·scale of a cell, so samples near cell edges fall on different sides (texture_checkerboard
#: at 96x72x4: 0 flips at 200, 2 of the 3 allowed at 1000, 23 at 1e4); 100 keeps a margin of 10.
MAX_CHECKER_SCALE = 100.0
#: The largest |amplitude| of a displacement, over the mesh's bounding-box diagonal: a uv sphere
#: (32 x 64, sine 4 x 2) displaced by 2.9 diagonals still compares (0 flips at 96x72x4), by 29 gives
#: 91 flips; 0.5 keeps a margin of 6 (a surface that passes through itself is warned about).
MAX_DISPLACEMENT = 0.5
#: The most texels per unit of uv of a bitmap (``scale·W``, ``tiling·W``): the renderers' uvs differ
#: by ~1e-7, so ~1e-7·rate of a texel; samples on label edges then part (edge_max_rel > 1e-3) from
#: about 1e4 (a 64-texel map at scale 150–300); 4096 keeps a margin of 2.4 and reads every texture
#: up to 4096 texels across at scale 1.
MAX_TEXEL_RATE = 4096.0


def _check_texel_rate(t: _Table, key: str, scale: tuple[float, float], data: np.ndarray, path: Path) -> None:
    """``scale`` (or ``tiling``) times the image's size must stay within :data:`MAX_TEXEL_RATE`."""
    height, width = data.shape[:2]
    rate = max(scale[0] * width, scale[1] * height)
    if rate > MAX_TEXEL_RATE:
        raise t.error(key, f"{path} ({width}x{height}) at {key} [{scale[0]:g}, {scale[1]:g}] puts {rate:g} "
                      f"texels in a unit of uv, more than the {MAX_TEXEL_RATE:g} that float32 uvs resolve "
                      "alike in both renderers")
#: Gradient noise wraps its lattice through a 256-entry permutation.
MAX_NOISE_FREQUENCY = 256


#: Why a height or normal map's texels must lie in [0, 1].
_RAW_RANGE = {"height image": " (a height map holds h in [0, 1], as an 8-bit PNG does; scale sets the "
                              "amplitude)",
              "normal map": " (a normal map holds (n + 1)/2 of unit normals, in [0, 1])"}


def _height_bitmap(t: _Table, b: _Table, what: str, allow_nearest: bool) -> Bitmap:
    """``bitmap = "file.png"`` with ``filter``, ``wrap``, ``tiling``, read raw (no sRGB decode)."""
    from phongref.scene.textures import check_texels, load_texture

    name = b.string("bitmap")
    if not name.strip():
        raise b.error("bitmap", f"an empty file name; give the {what}'s path")
    path = _scene_relative(t, name).resolve()
    filter_ = b.string("filter", "bilinear", choices=TEXTURE_FILTERS)
    if filter_ == "nearest" and not allow_nearest:
        raise b.error("filter", "a nearest-filtered height map is flat inside every texel (its slope is 0 "
                      "everywhere), so the bump map would change nothing; use \"bilinear\"")
    wrap = b.string("wrap", "repeat", choices=TEXTURE_WRAPS)
    tiling = _pair(b, "tiling", [1.0, 1.0], MIN_LENGTH, MAX_COORD)
    try:
        data = load_texture(path, raw=True)
        check_texels(path, data, 0.0, 1.0, _RAW_RANGE[what])
    except PhongrefError as exc:
        raise b.error("bitmap", str(exc)) from None
    _check_texel_rate(b, "tiling", tiling, data, path)
    return Bitmap(str(path), data, filter_, wrap, tiling)  # type: ignore[arg-type]


def _parse_bump(t: _Table) -> Bump:
    """``bump = { bitmap = "heights.png", scale, filter, wrap, tiling }`` or a procedural height.

    ``{ procedural = "sine", frequency = [fu, fv], amplitude }`` or
    ``{ procedural = "noise", seed, frequency, amplitude }`` (:mod:`phongref.heights`).
    """
    b = t.table("bump")
    kinds = [k for k in ("bitmap", "procedural") if b.has(k)]
    if len(kinds) != 1:
        raise b.error(None, "a bump map needs exactly one of bitmap (a height image, bitmap = \"file.png\") "
                      f"or procedural ({' or '.join(map(repr, PROCEDURAL_HEIGHTS))})"
                      + (f"; got {' and '.join(kinds)}" if kinds else ""))
    if kinds[0] == "bitmap":
        b.kind = "bitmap bump"
        scale = _check_number(b.raw("scale", 1.0), b, "scale", -MAX_BUMP, False, MAX_BUMP)
        height: Bitmap | ProceduralHeight = _height_bitmap(t, b, "height image", allow_nearest=False)
    else:
        height, scale = _procedural(b)
    b.finish()
    return Bump(height, float(scale))


def _procedural(b: _Table, bound: float = MAX_BUMP) -> tuple[ProceduralHeight, float]:
    """``procedural = "sine" | "noise"``, ``frequency``, ``amplitude`` (and ``seed``) → height, amplitude.

    ``bound``: the largest |amplitude|.
    """
    kind = b.string("procedural", choices=PROCEDURAL_HEIGHTS)
    b.kind = f"{kind} height"
    amplitude = _check_number(b.raw("amplitude", 0.01), b, "amplitude", -bound, False, bound)
    if kind == "noise":
        frequency = _pair(b, "frequency", [8.0, 8.0], 1.0, MAX_NOISE_FREQUENCY)
        for i, f in enumerate(frequency):
            if f != round(f):
                raise b.error(f"frequency[{i}]", f"must be a whole number (the noise's lattice tiles the "
                              f"unit uv square; a fraction would show a seam), got {f:g}")
        seed = b.integer("seed", 0, minimum=0, maximum=2**32 - 1)
    else:
        frequency = _pair(b, "frequency", [8.0, 8.0], MIN_LENGTH, MAX_FREQUENCY)
        seed = 0
    return ProceduralHeight(kind, frequency, seed), float(amplitude)  # type: ignore[arg-type]


def _parse_normal_map(t: _Table) -> Bitmap:
    """``normal_map = "file.png"`` or ``{ bitmap = "file.png", filter, wrap, tiling }``, read raw."""
    if isinstance(t.data.get("normal_map"), str):
        b = _Table({"bitmap": t.raw("normal_map")}, t.key("normal_map"), t.source, "normal map")
    else:
        b = t.table("normal_map", kind="normal map")
    from phongref.scene.textures import colour_planes

    out = _height_bitmap(t, b, "normal map", allow_nearest=True)
    b.finish()
    if colour_planes(out.path) != 3:
        raise b.error("bitmap", f"{out.path}: a greyscale image; a normal map needs three channels "
                      "(RGB = (n + 1)/2)")
    band = max(1, (1 << 20) // out.data.shape[1])  # rows at a time: float64 copies of 8192² take 4 GiB
    short = np.concatenate([np.linalg.norm(2.0 * out.data[i:i + band].astype(np.float64) - 1.0, axis=-1)
                            < 1e-3 for i in range(0, out.data.shape[0], band)])
    if short.any():
        y, x = (int(i) for i in np.argwhere(short)[0])
        raise b.error("bitmap", f"{out.path}: texel (row {y}, column {x}) decodes to a zero-length normal "
                      f"({', '.join(f'{c:g}' for c in out.data[y, x])} → n = 2·rgb − 1 ≈ 0); "
                      "no direction to shade with")
    z = out.data[..., 2]
    if (z * 2 - 1 <= 0).all():
        raise SceneError(t.source, t.key("normal_map"),
                         f"{out.path}: no texel has a blue channel above 0.5 (n_z > 0): not a tangent-space "
                         "normal map (RGB = (n + 1)/2, flat is (0.5, 0.5, 1))")
    return out


#: Integrators: the local model at the first hit, or Whitted's recursive ray tracing.
INTEGRATORS = ("local", "whitted")
#: The longest path of reflected / refracted rays phongref traces.
MAX_DEPTH = 64
#: The largest index of refraction (diamond is 2.42).
MAX_IOR = 10.0


def _coefficient(t: _Table, key: str) -> RGB:
    """Whitted's kr or kt: a number or an RGB triple, each in [0, 1] (no textures)."""
    raw = t.raw(key, 0.0)
    if isinstance(raw, dict):
        raise t.error(key, "textures are not supported here: give a number or an RGB triple in [0, 1]")
    if isinstance(raw, int | float) and not isinstance(raw, bool):
        c = _check_number(raw, t, key, 0.0, False, 1.0)
        return (c, c, c)
    if not isinstance(raw, list):
        raise t.error(key, f"must be a number or an array of 3 numbers in [0, 1], got {_type_name(raw)}")
    return _check_triple(raw, t, key, minimum=0.0, maximum=1.0)


def _parse_material(name: str, t: _Table) -> Material:
    t.kind = "material"
    def colour(key: str, default):
        return _parse_texture(t, key, False) if isinstance(t.data.get(key), dict) else t.rgb(key, default)

    def scalar(key: str):
        if isinstance(t.data.get(key), dict):
            return _parse_texture(t, key, True)
        return t.number(key, 0.0, maximum=MAX_RADIANCE)

    mat = Material(
        name=name,
        ki=colour("ki", [0.0, 0.0, 0.0]),
        ka=scalar("ka"),
        kd=scalar("kd"),
        ks=scalar("ks"),
        n=t.number("n", 1.0, minimum=None, positive=True, maximum=MAX_EXPONENT),
        Od=colour("Od", [1.0, 1.0, 1.0]),
        Os=colour("Os", [1.0, 1.0, 1.0]),
        lobe=t.string("lobe", "phong", choices=LOBES),  # type: ignore[arg-type]
        bump=_parse_bump(t) if t.has("bump") else None,
        kr=_coefficient(t, "kr"),
        kt=_coefficient(t, "kt"),
        ior=t.number("ior", 1.0, minimum=None, positive=True, maximum=MAX_IOR),
        fresnel=t.boolean("fresnel", False),
        normal_map=_parse_normal_map(t) if t.has("normal_map") else None,
    )
    if mat.bump is not None and mat.normal_map is not None:
        raise t.error("normal_map", "a material takes a bump map or a normal map, not both")
    if mat.ior < 1e-3:
        raise t.error("ior", f"must be >= 0.001, got {mat.ior:g}")
    if mat.fresnel and (any(mat.kr) or any(mat.kt)):
        warnings.warn(f"{t.source}: {t.key('fresnel')}: fresnel = true replaces kr and kt by F and 1 − F; "
                      "the kr and kt given are not used", SceneWarning, stacklevel=4)
    elif max(a + b for a, b in zip(mat.kr, mat.kt, strict=True)) > 1.0:
        total = max(a + b for a, b in zip(mat.kr, mat.kt, strict=True))
        warnings.warn(f"{t.source}: {t.key('kt')}: kr + kt = {total:g} > 1: the surface sends on more "
                      "light than it receives (a mirror corridor of it grows without bound)", SceneWarning,
                      stacklevel=4)
    t.finish()
    if mat.n < MIN_LENGTH:  # float32 would round it to 0, and x^0 = 1 everywhere
        raise t.error("n", f"must be >= {MIN_LENGTH:g}, got {mat.n:g}")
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
        step.kind = f"{kind} step"
        if kind == "scale":
            value = step.raw("scale")
            if isinstance(value, int | float) and not isinstance(value, bool):
                value = [value] * 3
            scale = _check_triple(value, step, "scale", minimum=-MAX_COORD, maximum=MAX_COORD)
            if 0.0 in scale:
                raise step.error("scale", "must not contain 0 (the transform would be singular)")
            for j, sj in enumerate(scale):
                if abs(sj) < MIN_LENGTH:
                    raise step.error(f"scale[{j}]", f"must be at least {MIN_LENGTH:g} in magnitude, "
                                     f"got {sj:g}")
            steps.append(("scale", scale))
        elif kind == "rotate":
            axis = np.asarray(step.vector("rotate", nonzero=True), dtype=np.float64)
            # A unit axis: Mitsuba's rotate() does not normalise the one it is given.
            unit = tuple(float(a) for a in axis / norm(axis))
            steps.append(("rotate", (unit, step.number("angle", minimum=-MAX_COORD, maximum=MAX_COORD))))
        else:
            steps.append(("translate", step.vector("translate")))
        step.finish()
    _check_composed(t, steps)
    return steps


def _check_composed(t: _Table, steps: list[tuple[str, Any]]) -> None:
    """The steps together must stay within the bounds each step obeys alone."""
    if not steps:
        return
    m = compose(steps)
    stretch = np.linalg.svd(m[:3, :3], compute_uv=False)
    move = float(np.abs(m[:3, 3]).max())
    if stretch[0] > MAX_COORD or move > MAX_COORD:
        raise t.error("transform", f"the steps together scale by {stretch[0]:g} and move by {move:g}; "
                      f"both must be <= {MAX_COORD:g}")
    if stretch[-1] < MIN_LENGTH:
        raise t.error("transform", f"the steps together shrink an axis to {stretch[-1]:g}; "
                      f"it must stay >= {MIN_LENGTH:g}")


def _parse_object(t: _Table, materials: Mapping[str, Material]) -> Object:
    kind = t.raw("type")
    if isinstance(kind, str) and kind in RESERVED_OBJECT_TYPES:
        raise t.error("type", f"{kind!r} ({RESERVED_OBJECT_TYPES[kind]}) is not supported yet; "
                      f"supported: {', '.join(OBJECT_TYPES)}")
    kind = t.string("type", choices=OBJECT_TYPES)
    t.kind = kind
    material = t.string("material")
    if material not in materials:
        known = ", ".join(sorted(materials)) or "none defined"
        raise t.error("material", f"no material named {material!r} (materials: {known})")
    obj: Object
    if kind == "sphere":
        obj = Sphere(t.vector("center"), t.length("radius"), material)
    elif kind == "rectangle":
        steps = _parse_transform(t)
        obj = Rectangle(tuple(tuple(float(x) for x in row) for row in compose(steps)), material,
                        tuple(steps))
    else:
        obj = _parse_mesh(t, material)
    t.finish()
    return obj


def _parse_mesh(t: _Table, material: str) -> MeshObject:
    """A ``type = "mesh"`` object: ``file`` or ``generate``, ``shading``, ``transform``."""
    from phongref.scene import meshes

    shading = t.string("shading", "phong", choices=SHADING_MODES)
    has_file, has_gen = t.has("file"), t.has("generate")
    if has_file == has_gen:
        raise t.error(None, "a mesh needs exactly one of file (an OBJ or PLY file) or generate")
    try:
        if has_file:
            name = t.string("file")
            if not name.strip():
                raise t.error("file", "an empty file name; give the OBJ or PLY file's path")
            mesh = meshes.load_mesh(_scene_relative(t, name))
        else:
            gen = t.table("generate")
            params = {k: v for k, v in gen.data.items() if k != "kind"}
            kind = gen.string("kind", choices=tuple(meshes.GENERATORS))
            gen.used.update(params)
            mesh = meshes.generate(kind, **params)
    except meshes.MeshError as exc:
        if has_file:  # the mesh file's own problem, named by the file
            raise t.error("file", str(exc)) from None
        raise t.error(f"generate.{exc.key}" if exc.key else "generate", exc.problem) from None
    if t.has("displace"):
        d = t.table("displace")  # its kind ("sine height", "noise height") follows its procedural
        if not d.has("procedural"):
            raise d.error("procedural", "a displacement needs a procedural height (\"sine\" or \"noise\")")
        height, amplitude = _procedural(d, bound=MAX_COORD)
        d.finish()
        if mesh.uvs is None:
            raise t.error("displace", f"{mesh.source} has no uvs: the height is a function of them")
        lo, hi = mesh.bounds()
        reach = MAX_DISPLACEMENT * float(norm(hi.astype(np.float64) - lo))
        if abs(amplitude) > reach:
            raise d.error("amplitude", f"must be at most {MAX_DISPLACEMENT:g} of the mesh's bounding-box "
                          f"diagonal ({reach:.6g}), got {amplitude:g} (far larger ones part the two "
                          "renderers' float32 hits)")
        try:
            mesh = meshes.displace(mesh, height, amplitude)
        except meshes.MeshError as exc:
            raise t.error("displace", exc.problem) from None
        crossing = meshes.self_intersection(mesh)
        if crossing is not None:
            warnings.warn(f"{t.source}: {t.key('displace')}: the displaced surface passes through itself "
                          f"(faces {crossing[0]} and {crossing[1]} cross): near the crossing the nearest hit "
                          "is a tie that each renderer breaks its own way; lower the amplitude",
                          SceneWarning, stacklevel=4)
    steps = _parse_transform(t)
    matrix = np.asarray(compose(steps), dtype=np.float64)
    vertices = transform_points(matrix, mesh.vertices.astype(np.float64))
    # Normals move with the inverse transpose, then are made unit again.
    normals = transform_vectors(inverse(matrix[:3, :3]).T, mesh.normals.astype(np.float64))
    normals /= norm(normals)[:, None]
    if np.abs(vertices).max() > MAX_COORD:
        if np.abs(mesh.vertices).max() > MAX_COORD:  # the mesh itself, before any transform
            raise t.error("file" if has_file else "generate",
                          f"{mesh.source}: a vertex lies beyond ±{MAX_COORD:g} (float32 would lose it)")
        raise t.error("transform", f"moves the mesh beyond ±{MAX_COORD:g} (float32 would lose it)")
    return MeshObject(vertices=vertices.astype(np.float32), faces=mesh.faces.astype(np.int32),
                      normals=normals.astype(np.float32), uvs=mesh.uvs, material=material, shading=shading,
                      source=str(mesh.source), steps=tuple(steps), polygons=mesh.polygons,
                      file=str(_scene_relative(t, name)) if has_file else None)


#: The keys of a scene file's top level.
TOP_LEVEL_KEYS = ("description", "render", "camera", "ambient", "lights", "depth_cue", "materials", "objects")

#: Every key each kind of table accepts: the one list the parser reads from (reading a key its
#: table's list lacks is a programming error) and that an "unknown key" message prints. A table of
#: objects, lights, textures, heights or transform steps takes its kind from its type.
TABLE_KEYS: dict[str, tuple[str, ...]] = {
    "scene": TOP_LEVEL_KEYS,
    "render": ("width", "height", "spp", "background", "shadows", "integrator", "max_depth", "min_weight"),
    "camera": ("origin", "target", "up", "fov"),
    "point light": ("type", "intensity", "position", "attenuation"),
    "directional light": ("type", "intensity", "direction"),
    "depth_cue": ("colour", "near", "far", "s_near", "s_far"),
    "material": ("ki", "ka", "kd", "ks", "n", "Od", "Os", "lobe", "bump", "normal_map", "kr", "kt", "ior",
                 "fresnel"),
    "checkerboard texture": ("checkerboard",),
    "checkerboard": ("colour0", "colour1", "scale"),
    "bitmap texture": ("bitmap", "filter", "wrap", "scale"),
    "bitmap bump": ("bitmap", "scale", "filter", "wrap", "tiling"),
    "sine height": ("procedural", "frequency", "amplitude"),
    "noise height": ("procedural", "frequency", "amplitude", "seed"),
    "normal map": ("bitmap", "filter", "wrap", "tiling"),
    "sphere": ("type", "material", "center", "radius"),
    "rectangle": ("type", "material", "transform"),
    "mesh": ("type", "material", "shading", "file", "generate", "displace", "transform"),
    "scale step": ("scale",),
    "rotate step": ("rotate", "angle"),
    "translate step": ("translate",),
}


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
    top = _Table(data, "", source, "scene")
    # A misspelt table ("camra") is named as such, not as the missing one it hides.
    unknown = [k for k in top.data if k not in TOP_LEVEL_KEYS]
    if unknown:
        raise top.error(unknown[0], f"unknown key (known here: {', '.join(sorted(TOP_LEVEL_KEYS))})")
    top.used.add("depth_cue")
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
    for i, obj in enumerate(objects):
        mat = materials[obj.material]
        if render.integrator == "whitted" and isinstance(obj, MeshObject) and obj.shading != "phong":
            raise SceneError(source, f"objects[{i}].shading",
                             f"the whitted integrator evaluates the model at every hit of every ray; "
                             f"{obj.shading} shading evaluates it at fixed points of the mesh: use "
                             f"shading = \"phong\" (or integrator = \"local\")")
        what = "bump-mapped" if mat.bump is not None else "normal-mapped"
        if mat.perturbed and isinstance(obj, MeshObject):
            if obj.shading != "phong":
                raise SceneError(source, f"objects[{i}].shading",
                                 f"material {obj.material!r} is {what}, which perturbs the normal at every "
                                 f"sample; {obj.shading} shading evaluates the model at fixed points only: "
                                 f"use shading = \"phong\"")
            if obj.uvs is None:
                raise SceneError(source, f"objects[{i}].material",
                                 f"material {obj.material!r} is {what}, but the mesh {obj.source} has no uvs "
                                 f"(its tangent frame comes from them)")
        if (mat.perturbed and isinstance(obj, Rectangle)
                and det3(obj.matrix()[:3, :3]) < 0):
            raise SceneError(source, f"objects[{i}].transform",
                             f"mirrors the rectangle, and material {obj.material!r} is {what}: "
                             f"Mitsuba's perturbed frame on a mirrored rectangle faces away (it is left "
                             f"unlit); use a transform without a mirror (a 180° rotation turns it over)")
        textured = materials[obj.material].textures
        if textured and isinstance(obj, MeshObject) and obj.uvs is None:
            raise SceneError(source, f"objects[{i}].material",
                             f"material {obj.material!r} has textures ({', '.join(textured)}), but the mesh "
                             f"{obj.source} has no uvs to look them up with")
    if render.integrator == "whitted" and depth_cue is not None:
        raise SceneError(source, "depth_cue", "depth cueing blends each hit's local term towards the fog "
                         "colour; with the whitted integrator the reflected and refracted light would stay "
                         "unfogged (wrong): use one or the other")
    if render.integrator == "local":
        used = {o.material for o in objects}
        for name in sorted(used):
            m = materials[name]
            keys = [k for k in ("kr", "kt") if any(getattr(m, k))] + (["fresnel"] if m.fresnel else [])
            if keys:
                warnings.warn(f"{source}: materials.{name}.{keys[0]}: the local integrator traces no "
                              "reflected or refracted rays; set render.integrator = \"whitted\" to see "
                              f"{'them' if len(keys) > 1 else 'it'}", SceneWarning, stacklevel=3)
                break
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
        text = _read_scene_file(path).decode("utf-8")
    except OSError as exc:
        raise SceneError(str(path), "<file>", f"cannot be read: {exc.strerror or exc}") from None
    except UnicodeDecodeError as exc:
        raise SceneError(str(path), "<file>", f"is not UTF-8 text: {exc.reason}") from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise SceneError(str(path), "<toml>", f"is not valid TOML: {exc}") from None
    except RecursionError:
        raise SceneError(str(path), "<toml>", "is nested too deeply (arrays or tables inside "
                         "each other hundreds of levels deep)") from None
    except ValueError as exc:  # e.g. an integer of more than 4300 digits
        raise SceneError(str(path), "<toml>", f"cannot be parsed: {exc}") from None
    return parse_scene(data, str(path))


#: Largest scene file: real scenes are a few KiB; this keeps /dev/zero-like
#: mistakes from filling memory.
MAX_FILE_BYTES = 16 * 2**20


def _read_scene_file(path: Path) -> bytes:
    """The bytes of a regular file of at most MAX_FILE_BYTES.

    Checked before opening (a FIFO would block ``open`` until a writer comes,
    a device may never end), and again on the opened file, which is opened
    non-blocking so that a file swapped for a FIFO in between cannot block.
    """

    def refuse(st: os.stat_result) -> None:
        if not stat.S_ISREG(st.st_mode):
            kind = "a directory" if stat.S_ISDIR(st.st_mode) else "not a regular file"
            raise SceneError(str(path), "<file>", f"cannot be read: {kind}")
        if st.st_size > MAX_FILE_BYTES:
            raise SceneError(str(path), "<file>", f"is {st.st_size / 2**20:.0f} MiB; a scene file "
                             f"must be at most {MAX_FILE_BYTES // 2**20} MiB")

    refuse(os.stat(path))
    fd = os.open(path, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_CLOEXEC", 0))
    with os.fdopen(fd, "rb") as f:
        refuse(os.fstat(f.fileno()))
        data = f.read(MAX_FILE_BYTES + 1)
    if len(data) > MAX_FILE_BYTES:  # grew after the check
        raise SceneError(str(path), "<file>", f"is larger than {MAX_FILE_BYTES // 2**20} MiB; "
                         f"a scene file must be at most {MAX_FILE_BYTES // 2**20} MiB")
    return data
