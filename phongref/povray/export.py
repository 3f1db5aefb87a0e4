"""A scene as a POV-Ray 3.7 scene file (SDL), exactly or not at all.

:func:`scene_to_pov` writes every scene that POV-Ray 3.7 can render to the
same values as phongref's models (up to floating-point rounding); for
anything else :func:`refusals` names the key and says why, and
:func:`check_exportable` raises one :class:`~phongref.errors.SceneError`.
What maps, what does not and the measurements behind each decision:
docs/design.md, "POV-Ray".

Conventions of the written file:

- POV-Ray is left-handed (x right, y up, z into the screen): every position
  and direction has its z negated, which shows the same image, not a mirror.
- Linear output: ``assumed_gamma 1.0``; the renderer (:mod:`phongref.povray.render`)
  asks for OpenEXR with ``File_Gamma=1.0``.
- Every finish keyword whose default would change the model is written out
  (``brilliance 1``, ``metallic 0``, ``crand 0``, ...), so the file does not
  depend on POV-Ray's defaults.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from phongref.elementary import pow as epow
from phongref.errors import SceneError
from phongref.linalg import norm, solve2, transform_points
from phongref.scene import (
    Bitmap,
    Checkerboard,
    DirectionalLight,
    Material,
    MeshObject,
    PointLight,
    Rectangle,
    Scene,
    Sphere,
    is_texture,
)
from phongref.text import printable

__all__ = ["Refusal", "refusals", "check_exportable", "scene_to_pov", "write_pov", "POV_VERSION"]

#: The POV-Ray language version the files are written for (and checked against).
POV_VERSION = "3.7"

#: POV-Ray's fade ``2/(1 + (d/fd)^p)`` equals ``2·fd^p/d^p`` to a relative ``(fd/d)^p``: with
#: ``fd = d_min·2^(-FADE_BITS/p)`` (d_min the light's nearest surface) that is below 2^-26 of
#: the value everywhere, far under float32's 2^-24. (POV ignores a fade distance <= 1e-10.)
FADE_BITS = 26
#: The smallest fade distance POV-Ray takes (its EPSILON is 1e-10; a margin above it).
MIN_FADE_DISTANCE = 1e-9
#: A directional light is a POV ``parallel`` light whose shadow rays end at the plane through its
#: location: the location goes this many scene extents upstream, so that no blocker lies beyond it.
PARALLEL_DISTANCE = 1e3

_FIELD_WHY = {
    "bitmap": "POV-Ray's image_map looks texels up its own way (interpolation, texel centres, sRGB "
              "handling), not as Mitsuba's bitmap does",
}


@dataclass(frozen=True)
class Refusal:
    """One thing POV-Ray cannot render exactly: the scene key and why."""

    key: str
    reason: str


# --------------------------------------------------------------------------- numbers


def _num(x: float) -> str:
    """A float in shortest round-trip form (POV's parser reads it in double precision)."""
    x = float(x)
    if x == 0:
        return "0"
    return repr(x)


def _comment(text: object) -> str:
    """User text for a one-line SDL comment: printable and ASCII (POV reads bytes)."""
    return printable(text).encode("ascii", "backslashreplace").decode("ascii")


def _vec(v: Sequence[float]) -> str:
    return "<" + ", ".join(_num(c) for c in v) + ">"


def _pov(v: Sequence[float]) -> tuple[float, float, float]:
    """A phongref (right-handed) position or direction in POV-Ray's left-handed frame."""
    return (float(v[0]), float(v[1]), -float(v[2]))


def _grey(c: Sequence[float]) -> float | None:
    """The grey level of an RGB triple whose channels are equal, else None."""
    return float(c[0]) if c[0] == c[1] == c[2] else None


# --------------------------------------------------------------------------- distances


def _dot(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.sum(a * b))


def _point_parallelogram_distance(p: np.ndarray, origin: np.ndarray, e1: np.ndarray, e2: np.ndarray) -> float:
    """Distance from ``p`` to the parallelogram ``origin + s·e1 + t·e2``, s, t in [0, 1]."""
    n = np.cross(e1, e2)
    n = n / norm(n)
    # The foot of p on the plane, in (s, t) coordinates.
    gram = np.array([[_dot(e1, e1), _dot(e1, e2)], [_dot(e1, e2), _dot(e2, e2)]])
    s, t = solve2(gram, [_dot(e1, p - origin), _dot(e2, p - origin)])
    if 0 <= s <= 1 and 0 <= t <= 1:
        return abs(_dot(n, p - origin))
    corners = [origin, origin + e1, origin + e1 + e2, origin + e2]
    best = math.inf
    for a, b in zip(corners, corners[1:] + corners[:1], strict=True):
        ab = b - a
        u = float(np.clip(_dot(p - a, ab) / _dot(ab, ab), 0, 1))
        best = min(best, float(norm(p - (a + u * ab))))
    return best


def nearest_surface(scene: Scene, position: Sequence[float]) -> float:
    """A lower bound on the distance from ``position`` to every object of the scene.

    Exact for spheres and rectangles; a mesh counts by its bounding box.
    """
    p = np.asarray(position, dtype=np.float64)
    best = math.inf
    for obj in scene.objects:
        if isinstance(obj, Sphere):
            d = float(norm(p - np.asarray(obj.center))) - obj.radius
        elif isinstance(obj, Rectangle):
            m = obj.matrix()
            origin = transform_points(m, np.array([-1.0, -1.0, 0.0]))
            d = _point_parallelogram_distance(p, origin, m[:3, 0] * 2, m[:3, 1] * 2)
        else:
            v = obj.vertices.astype(np.float64)
            lo, hi = v.min(axis=0), v.max(axis=0)
            d = float(norm(np.maximum(np.maximum(lo - p, 0), p - hi)))
        best = min(best, max(d, 0.0))
    return best


# --------------------------------------------------------------------------- attenuation


@dataclass(frozen=True)
class _Fade:
    """A point light's POV form: colour scale, and ``fade_distance``/``fade_power`` (None: no fade)."""

    scale: float = 1.0
    distance: float | None = None
    power: float | None = None


def _fade(scene: Scene, index: int, light: PointLight) -> _Fade | Refusal:
    """POV's ``scale·2/(1 + (d/fd)^p)`` equal to phongref's fatt, or why there is none.

    ``1/(c1 + c·d^p)`` with one power of d is ``(1/2c1)·2/(1 + (d/fd)^p)`` with
    ``fd = (c1/c)^(1/p)``; Foley's clamp ``min(…, 1)`` is kept only where no
    surface is near enough for it to bite; ``1/(c·d^p)`` (no constant term, as
    ``inverse_square``) takes a tiny fade distance (:data:`FADE_BITS`).
    """
    key = f"lights[{index}].attenuation"
    att = light.attenuation
    if att.kind == "none":
        return _Fade()
    c1, c2, c3 = att.c if att.kind == "foley" else (0.0, 0.0, 1.0)
    clamp = att.kind == "foley"
    if c2 > 0 and c3 > 0:
        return Refusal(key, f"Foley's min(1/(c1 + c2·d + c3·d²), 1) with c2 = {c2:g} and c3 = {c3:g} both "
                            "non-zero: POV-Ray's only distance fall-off, fade_distance fd and fade_power p, "
                            "gives 2/(1 + (d/fd)^p), one power of d")
    power, c = (1.0, c2) if c2 > 0 else (2.0, c3)
    if c == 0:  # fatt = min(1/c1, 1), a constant
        return _Fade(scale=min(1.0 / c1, 1.0) if clamp else 1.0 / c1)
    d_min = nearest_surface(scene, light.position)
    # (phongref.elementary's pow: the C library's differs by an ulp between CPUs, and fd reaches the file)
    if clamp and c1 + c * float(epow(d_min, power)) < 1:
        reach = float(epow((1 - c1) / c, 1 / power))
        return Refusal(key, f"Foley's clamp min(…, 1) bites within {reach:.4g} of the light (the nearest "
                            f"surface may be {d_min:.4g} away), and POV-Ray's fade has no clamp")
    fd = float(epow(c1 / c, 1 / power)) if c1 > 0 else d_min * float(epow(2.0, -FADE_BITS / power))
    if not fd > MIN_FADE_DISTANCE:
        if c1 > 0:
            return Refusal(key, f"the fade distance (c1/c)^(1/p) = {fd:.3g} is below POV-Ray's smallest, "
                                "1e-10")
        return Refusal(key, f"1/(c·d^{power:g}) needs a fade distance far below the nearest surface "
                            f"({d_min:.3g} away): below POV-Ray's smallest, 1e-10")
    if c1 > 0:
        return _Fade(scale=1.0 / (2 * c1), distance=fd, power=power)
    return _Fade(scale=1.0 / (2 * c * float(epow(fd, power))), distance=fd, power=power)


# --------------------------------------------------------------------------- refusals


def _checker_of(mat: Material) -> tuple[Checkerboard | None, Refusal | None]:
    """The one checkerboard a material's textured fields share, or why POV cannot take them."""
    checker = None
    for field_name, tex in mat.textures.items():
        key = f"materials.{mat.name}.{field_name}"
        if isinstance(tex, Bitmap):
            return None, Refusal(key, _FIELD_WHY["bitmap"])
        if checker is not None and tex.scale != checker.scale:
            return None, Refusal(key, "checkerboards of different scales in one material: POV-Ray switches "
                                      "whole textures by one pattern")
        checker = tex
    return checker, None


def _material_refusals(scene: Scene, mat: Material) -> list[Refusal]:
    out = []
    pre = f"materials.{mat.name}"
    whitted = scene.render.integrator == "whitted"
    _, why = _checker_of(mat)
    if why:
        out.append(why)
    if mat.bump is not None:
        out.append(Refusal(f"{pre}.bump", "POV-Ray's normal perturbation (normal { bump_map }) is its own "
                                          "model, not Blinn's formula on Mitsuba's tangents"))
    if mat.normal_map is not None:
        out.append(Refusal(f"{pre}.normal_map", "POV-Ray 3.7 has no tangent-space normal maps"))
    cells = [] if why else _cells(mat)  # a bitmap has no cells to look into
    for cell in cells:
        if cell["ks"] > 0:
            if _grey(cell["Os"]) is None:
                out.append(Refusal(f"{pre}.Os", "a coloured highlight: POV-Ray's phong and specular take "
                                                "the light's colour, and its metallic blends it towards the "
                                                "pigment by an angle-dependent Fresnel term, not by a "
                                                "constant Os"))
                break
    for cell in cells:
        od, ki = cell["Od"], cell["ki"]
        if any(k > 0 and o == 0 for k, o in zip(ki, od, strict=True)):
            out.append(Refusal(f"{pre}.ki", "POV-Ray's emission is multiplied by the pigment (Od), which "
                                            "is 0 in a channel where ki is not"))
            break
    if whitted:
        # Measured: whitted_mirrors on a black background, exported with reflection { kr }, differs
        # beyond half-float rounding in 1.6 % of its samples at 64x48, 4 spp (docs/design.md, "POV-Ray").
        if max(mat.kr) > 0:
            out.append(Refusal(f"{pre}.kr", "reflected rays: phongref's leave the surface offset along "
                                            "the normal by (1 + max|p|)·1500·2^-24 (Mitsuba's spawn_ray), "
                                            "POV-Ray's from the hit point itself, which moves what a mirror "
                                            "shows by ~2e-4; and past max_trace_level POV-Ray returns "
                                            "black, phongref the background"))
        if max(mat.kt) > 0:
            out.append(Refusal(f"{pre}.kt", "POV-Ray's shadow rays pass through a transparent object (its "
                                            "transmit), Whitted's are blocked by every object"))
        if mat.fresnel:
            out.append(Refusal(f"{pre}.fresnel", "the Fresnel split F, 1 − F reflects and transmits: "
                                                 "POV-Ray's shadow rays pass through transparent objects, "
                                                 "and its reflected rays leave from the hit point itself"))
    return out


def _flat_is_exact(scene: Scene, mesh: MeshObject) -> bool:
    """Whether POV's per-hit face-normal shading equals phongref's one evaluation at the centroid.

    It does when nothing in the model varies over a triangle but the normal: no specular term
    (V varies), directional lights only (L varies), no shadows (they vary), no texture.
    """
    mat = scene.materials[mesh.material]
    return (not mat.textures and not is_texture(mat.ks) and mat.ks == 0
            and all(isinstance(light, DirectionalLight) for light in scene.lights)
            and not _shadows(scene))


def refusals(scene: Scene) -> list[Refusal]:
    """Everything in ``scene`` that POV-Ray 3.7 cannot render exactly, each with its key and why."""
    out: list[Refusal] = []
    if scene.depth_cue is not None:
        out.append(Refusal("depth_cue", "POV-Ray's fog is exponential, I·e^(−d/D) + C·(1 − e^(−d/D)), and "
                                        "fogs the background too; Foley's depth cue is linear between near "
                                        "and far and leaves the background alone"))
    for i, light in enumerate(scene.lights):
        if isinstance(light, PointLight):
            fade = _fade(scene, i, light)
            if isinstance(fade, Refusal):
                out.append(fade)
    used = {obj.material for obj in scene.objects}
    for name in sorted(used):
        out.extend(_material_refusals(scene, scene.materials[name]))
    for i, obj in enumerate(scene.objects):
        if isinstance(obj, MeshObject):
            if obj.shading == "gouraud":
                out.append(Refusal(f"objects[{i}].shading",
                                   "Gouraud shading interpolates intensities from the vertices; POV-Ray "
                                   "evaluates its model at every hit"))
            elif obj.shading == "flat" and not _flat_is_exact(scene, obj):
                out.append(Refusal(f"objects[{i}].shading",
                                   "flat shading evaluates the model once, at each triangle's centroid; "
                                   "POV-Ray evaluates it at every hit with the face normal, so V, L and "
                                   "shadows vary over a triangle (exact only with ks = 0, directional "
                                   "lights, no shadows and no texture)"))
    return out


def check_exportable(scene: Scene) -> None:
    """Raise a :class:`~phongref.errors.SceneError` naming the first key POV-Ray cannot render exactly."""
    found = refusals(scene)
    if found:
        others = ", ".join(f.key for f in found[1:])
        more = f" (and {len(found) - 1} more: {others})" if len(found) > 1 else ""
        raise SceneError(scene.source, found[0].key,
                         f"POV-Ray {POV_VERSION} cannot render this exactly: {found[0].reason}{more}")


# --------------------------------------------------------------------------- writing


def _shadows(scene: Scene) -> bool:
    return scene.render.shadows or scene.render.integrator == "whitted"


def _cells(mat: Material) -> list[dict]:
    """The material's constant values, once per checkerboard cell (one entry if untextured)."""
    fields = Material.TEXTURABLE_COLOURS + Material.TEXTURABLE_SCALARS
    base = {f: getattr(mat, f) for f in fields}
    checker, _ = _checker_of(mat)
    if checker is None:
        return [base]
    out = []
    for which in ("colour0", "colour1"):
        cell = {}
        for f, v in base.items():
            if isinstance(v, Checkerboard):
                v = getattr(v, which)
            if f in Material.TEXTURABLE_COLOURS and isinstance(v, int | float):
                v = (float(v),) * 3
            cell[f] = v
        out.append(cell)
    return out


def _texture(scene: Scene, mat: Material, cell: dict) -> str:
    """One POV texture for a material's constant values: pigment Od and every finish term."""
    od, ki = cell["Od"], cell["ki"]
    # POV multiplies emission by the pigment: ki/Od gives back ki (refused where Od is 0 and ki is not).
    emission = [k / o if o > 0 else 0.0 for k, o in zip(ki, od, strict=True)]
    ks = float(cell["ks"])
    os_grey = _grey(cell["Os"]) if ks > 0 else 1.0
    highlight = ks * (os_grey if os_grey is not None else 1.0)
    if mat.lobe == "blinn":
        # Blinn's (N·H)^n: POV's specular, whose roughness r gives the exponent 1/r.
        lobe = f"phong 0 phong_size 1 specular {_num(highlight)} roughness 1/{_num(mat.n)}"
    else:
        # Phong's (R·V)^n: POV's phong, (R_eye·L)^phong_size, the same cosine.
        lobe = f"phong {_num(highlight)} phong_size {_num(mat.n)} specular 0 roughness 1"
    finish = (f"ambient {_num(cell['ka'])} emission rgb {_vec(emission)} diffuse {_num(cell['kd'])} "
              f"brilliance 1 {lobe} metallic 0 crand 0")
    return f"texture {{ pigment {{ rgb {_vec(od)} }} finish {{ {finish} }} }}"


def _object_texture(scene: Scene, obj, mapping: str) -> str:
    """The texture of an object: a plain texture, or a checker of two (``mapping``: uv or solid)."""
    mat = scene.materials[obj.material]
    cells = _cells(mat)
    if len(cells) == 1:
        return _texture(scene, mat, cells[0])
    checker, _ = _checker_of(mat)
    su, sv = checker.scale
    # Mitsuba's cell: colour0 where frac(u')>½ equals frac(v')>½ with u' = u·su. POV's checker: the
    # first texture where floor(X) + floor(Y) + floor(Z) is even, so X = 2·u', Y = 2·v', Z = 0.
    if mapping == "uv":
        place = f"uv_mapping checker {_texture(scene, mat, cells[0])} {_texture(scene, mat, cells[1])} " \
                f"scale <1/{_num(2 * su)}, 1/{_num(2 * sv)}, 1>"
    else:  # a rectangle's local frame: u = (x + 1)/2, so X = su·(x + 1)
        place = f"checker {_texture(scene, mat, cells[0])} {_texture(scene, mat, cells[1])} " \
                f"scale <1/{_num(su)}, 1/{_num(sv)}, 1> translate <-1, -1, 0>"
    return f"texture {{ {place} }}"


def _matrix(a: np.ndarray, t: np.ndarray) -> str:
    """POV's ``matrix`` (row vectors: p' = p·A^T + t) of the column-vector map p ↦ A·p + t."""
    values = [a[j, i] for i in range(3) for j in range(3)] + list(t)
    return "matrix <" + ", ".join(_num(v) for v in values) + ">"


#: POV-Ray is left-handed: z negated (the factors of a vector's components).
_FLIP_AXES = np.array([1.0, 1.0, -1.0])


def _sphere(scene: Scene, obj: Sphere) -> str:
    mat = scene.materials[obj.material]
    if not mat.textures:
        return f"sphere {{ {_vec(_pov(obj.center))}, {_num(obj.radius)} {_object_texture(scene, obj, 'uv')}"
    # POV's sphere uv: u = atan2(Z, X)/2π, v = ½ + asin(Y)/π in its own frame; Mitsuba's: u = atan2(y, x)/2π,
    # v = acos(z)/π. So the POV frame is (X, Y, Z) = (x, −z, y), which in POV's world (x, y, −z) is
    # the map (X, Y, Z) ↦ (X, Z, Y).
    a = _FLIP_AXES[:, None] * np.array([[1.0, 0, 0], [0, 0, 1], [0, -1, 0]])
    return (f"sphere {{ <0, 0, 0>, {_num(obj.radius)} {_object_texture(scene, obj, 'uv')} "
            f"{_matrix(a, np.array(_pov(obj.center)))}")


def _rectangle(scene: Scene, obj: Rectangle) -> str:
    # The square in its local frame, moved by the rectangle's transform then into POV's frame; a
    # checker in the local frame moves with it.
    m = obj.matrix()
    corners = "<-1, -1, 0>, <1, -1, 0>, <1, 1, 0>, <-1, 1, 0>, <-1, -1, 0>"
    return (f"polygon {{ 5, {corners} {_object_texture(scene, obj, 'solid')} "
            f"{_matrix(_FLIP_AXES[:, None] * m[:3, :3], _FLIP_AXES * m[:3, 3])}")


def _rows(values: np.ndarray, fmt) -> str:
    return ",\n    ".join(fmt(row) for row in values)


def _mesh(scene: Scene, obj: MeshObject) -> str:
    v = obj.vertices.astype(np.float64) * _FLIP_AXES
    parts = [f"mesh2 {{\n  vertex_vectors {{ {len(v)},\n    {_rows(v, _vec)} }}"]
    if obj.shading == "phong":
        # Smooth triangles: POV interpolates the vertex normals barycentrically and normalises.
        n = obj.normals.astype(np.float64) * _FLIP_AXES
        parts.append(f"  normal_vectors {{ {len(n)},\n    {_rows(n, _vec)} }}")
    textured = bool(scene.materials[obj.material].textures)
    if textured:
        parts.append(f"  uv_vectors {{ {len(obj.uvs)},\n    "
                     f"{_rows(obj.uvs.astype(np.float64), lambda r: f'<{_num(r[0])}, {_num(r[1])}>')} }}")
    f = obj.faces
    parts.append(f"  face_indices {{ {len(f)},\n    {_rows(f, lambda r: f'<{r[0]}, {r[1]}, {r[2]}>')} }}")
    parts.append(f"  {_object_texture(scene, obj, 'uv')}")
    return "\n".join(parts) + "\n"


def _object(scene: Scene, obj) -> str:
    if isinstance(obj, Sphere):
        text = _sphere(scene, obj)
    elif isinstance(obj, Rectangle):
        text = _rectangle(scene, obj)
    else:
        text = _mesh(scene, obj)
    # Without shadows no object may block a light. (POV's shadowless lights would do it too, but
    # they also drop their highlights: a shadowless light is a "fill light" to POV.)
    return text + (" no_shadow" if not _shadows(scene) else "") + " }"


def _extent(scene: Scene) -> float:
    """A length larger than the whole scene: the camera, every light and object from the origin."""
    points = [scene.camera.origin, scene.camera.target]
    points += [light.position for light in scene.lights if isinstance(light, PointLight)]
    size = 1.0
    for obj in scene.objects:
        if isinstance(obj, Sphere):
            size = max(size, float(norm(np.asarray(obj.center, float))) + obj.radius)
        elif isinstance(obj, Rectangle):
            m = obj.matrix()
            corners = [transform_points(m, np.array([x, y, 0.0])) for x in (-1, 1) for y in (-1, 1)]
            size = max(size, *(float(norm(c)) for c in corners))
        else:
            size = max(size, float(np.abs(obj.vertices).max()) * math.sqrt(3))
    return max([size] + [float(norm(np.asarray(p, float))) for p in points])


def _light(scene: Scene, index: int, light) -> str:
    if isinstance(light, DirectionalLight):
        d = np.asarray(_pov(light.direction))
        d = d / norm(d)
        # A parallel light's shadow rays end at the plane through its location: put it far upstream.
        where = -d * PARALLEL_DISTANCE * _extent(scene)
        return (f"light_source {{ {_vec(where)} color rgb {_vec(light.intensity)} parallel "
                f"point_at <0, 0, 0> }}  // lights[{index}], directional")
    fade = _fade(scene, index, light)
    colour = [c * fade.scale for c in light.intensity]
    text = f"light_source {{ {_vec(_pov(light.position))} color rgb {_vec(colour)}"
    if fade.distance is not None:
        text += f" fade_distance {_num(fade.distance)} fade_power {_num(fade.power)}"
    return text + f" }}  // lights[{index}], point, attenuation {light.attenuation.kind}"


def scene_to_pov(scene: Scene) -> str:
    """The POV-Ray 3.7 SDL text of ``scene``.

    Raises
    ------
    SceneError
        Where POV-Ray cannot render the scene exactly (:func:`check_exportable`).
    """
    check_exportable(scene)
    r, cam = scene.render, scene.camera
    lines = [
        f"// {_comment(scene.source)}: written by phongref for POV-Ray {POV_VERSION}.",
        "// Render linear and unantialiased, one ray through each pixel centre:",
        f"//   povray +I<this file> +O<out>.exr +FE File_Gamma=1.0 -A +W{r.width} +H{r.height}",
        "// (k*k strata per pixel: k times the size, then the mean of each k*k block).",
        f"#version {POV_VERSION};",
        "global_settings {",
        "  assumed_gamma 1.0",
        f"  ambient_light rgb {_vec(scene.ambient)}",
    ]
    # No reflected or refracted rays (refused): the camera ray is the only one traced past a hit.
    lines += ["  max_trace_level 1", "  adc_bailout 0", "}", f"background {{ rgb {_vec(r.background)} }}"]
    # POV's angle is the horizontal field of view, as phongref's fov; right/up set the aspect ratio.
    lines.append(f"camera {{ perspective location {_vec(_pov(cam.origin))} sky {_vec(_pov(cam.up))} "
                 f"up <0, 1, 0> right <{r.width}/{r.height}, 0, 0> angle {_num(cam.fov)} "
                 f"look_at {_vec(_pov(cam.target))} }}")
    lines += [_light(scene, i, light) for i, light in enumerate(scene.lights)]
    for i, obj in enumerate(scene.objects):
        lines.append(f"// objects[{i}]: {obj.type}, material {_comment(obj.material)}")
        lines.append(_object(scene, obj))
    return "\n".join(lines) + "\n"


def write_pov(scene: Scene, path: str | Path) -> Path:
    """Write ``scene`` as a POV-Ray file at ``path`` (atomically); return the path."""
    from phongref.image import atomic_path

    text = scene_to_pov(scene)
    path = Path(path)
    with atomic_path(path) as tmp:
        tmp.write_text(text, encoding="utf-8")
    return path
