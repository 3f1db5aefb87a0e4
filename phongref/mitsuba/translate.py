"""Translate a phongref scene into a Mitsuba scene description.

The translation produces a variant-independent tree: nested dicts in
Mitsuba's ``load_dict`` layout whose leaves are plain Python values or the
small tagged types below. :func:`to_mitsuba_dict` turns it into what
``mi.load_dict`` takes, and :mod:`phongref.mitsuba.xml` writes the same tree
as a Mitsuba XML file, so what is rendered and what is exported are one.
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from phongref.mitsuba.plugins import BSDF_NAME, HEIGHT_TEXTURE, INTEGRATOR_NAME
from phongref.scene import (
    Bitmap,
    Checkerboard,
    DirectionalLight,
    MeshObject,
    PointLight,
    Rectangle,
    Scene,
    Sphere,
)
from phongref.scene.textures import label_cells

__all__ = ["Rgb", "Point", "Vector", "LookAt", "Steps", "Ref", "UvScale", "translate", "to_mitsuba_dict",
           "material_id", "light_id"]


@dataclass(frozen=True)
class Rgb:
    """An RGB colour property (``<rgb>``)."""

    value: tuple[float, float, float]


@dataclass(frozen=True)
class Point:
    """A point property (``<point>``)."""

    value: tuple[float, float, float]


@dataclass(frozen=True)
class Vector:
    """A vector property (``<vector>``)."""

    value: tuple[float, float, float]


@dataclass(frozen=True)
class LookAt:
    """A camera ``to_world`` built by Mitsuba's own ``look_at`` (``<transform><lookat>``)."""

    origin: tuple[float, float, float]
    target: tuple[float, float, float]
    up: tuple[float, float, float]


@dataclass(frozen=True)
class Colour:
    """A plain colour property (``<rgb>`` in XML, a list for ``load_dict``), e.g. ``srgb``'s ``color``."""

    value: tuple[float, float, float]


@dataclass(frozen=True)
class UvScale:
    """A texture's ``to_uv``: uv scaled by (su, sv) (``<transform name="to_uv"><scale/>``)."""

    value: tuple[float, float]


@dataclass(frozen=True)
class Steps:
    """A ``to_world`` built by Mitsuba from scale / rotate / translate steps, in order
    (``<transform>`` with one child per step)."""

    steps: tuple[tuple[str, object], ...]


@dataclass(frozen=True, eq=False)
class MeshData:
    """A triangle mesh handed to Mitsuba as arrays (``mi.Mesh``), with its BSDF's properties.

    Mitsuba's own OBJ loader would re-index the vertices (one per distinct
    v/vt/vn), so the mesh goes in as the very arrays the native renderer uses.
    A flat or Gouraud mesh also carries its ``emitter``: an ``area`` emitter
    whose radiance is the mesh attribute the ``classic`` integrator fills
    before it renders (see :data:`BAKED_ATTRIBUTE`).
    """

    vertices: np.ndarray
    faces: np.ndarray
    normals: np.ndarray
    uvs: np.ndarray | None
    bsdf: dict
    emitter: dict | None = None
    #: The material's id: a perturbed material's BSDF is found by it (the classic integrator).
    bsdf_id: str = ""


#: The mesh attribute that holds a flat mesh's per-face radiance and a Gouraud mesh's per-vertex one.
BAKED_ATTRIBUTE = {"flat": "face_color", "gouraud": "vertex_color"}

@dataclass(frozen=True)
class Ref:
    """A reference to a named top-level object (``<ref id=…>``)."""

    id: str


_ID_SAFE = frozenset("ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789_")


#: Mitsuba's camera clip distances (see _sensor).
NEAR_CLIP = 1e-5
FAR_CLIP = 1e8


def material_id(name: str) -> str:
    """Mitsuba id of a phongref material: safe for Mitsuba's parser and unique.

    Mitsuba refuses ids holding ``.`` (and XML ids cannot hold every
    character), while a TOML material may be called anything. A name of
    letters, digits and ``_`` only keeps its id ``mat_NAME``; any other name
    becomes ``matx_`` followed by the name with ``_`` doubled and every other
    character outside ``[A-Za-z0-9_]`` written ``_<hex code>_``. The two
    prefixes differ at their fourth character and each encoding is
    reversible, so two names never share an id.

    Examples
    --------
    >>> material_id("glow_red"), material_id("a.b"), material_id("a_b c"), material_id("ü")
    ('mat_glow_red', 'matx_a_2e_b', 'matx_a__b_20_c', 'matx__fc_')
    """
    if name and set(name) <= _ID_SAFE:
        return f"mat_{name}"
    escaped = "".join(ch if ch in _ID_SAFE and ch != "_" else "__" if ch == "_" else f"_{ord(ch):x}_"
                      for ch in name)
    return f"matx_{escaped}"


def light_id(index: int) -> str:
    """Mitsuba id of the scene's ``index``-th light."""
    return f"light_{index}"


def _t(v) -> tuple[float, float, float]:
    return (float(v[0]), float(v[1]), float(v[2]))


def _integrator(scene: Scene) -> dict[str, Any]:
    integ: dict[str, Any] = {
        "type": INTEGRATOR_NAME,
        "Ia": Rgb(_t(scene.ambient)),
        "background": Rgb(_t(scene.render.background)),
        "shadows": scene.render.shadows,
        "eye": Point(_t(scene.camera.origin)),
    }
    if scene.render.integrator == "whitted":
        integ.update({"whitted": True, "max_depth": scene.render.max_depth,
                      "min_weight": scene.render.min_weight})
    for i, light in enumerate(scene.lights):
        if isinstance(light, PointLight):
            c1, c2, c3, clamp = light.attenuation.polynomial()
            integ[f"fatt_{light_id(i)}"] = Vector((c1, c2, c3))
            integ[f"fatt_clamp_{light_id(i)}"] = clamp
    for mode in BAKED_ATTRIBUTE:
        ids = [f"object_{i}" for i, o in enumerate(scene.objects)
               if isinstance(o, MeshObject) and o.shading == mode]
        if ids:
            integ[f"{mode}_meshes"] = ",".join(ids)
    cue = scene.depth_cue
    if cue is not None:
        integ.update({"depth_cue": True, "dc_colour": Rgb(_t(cue.colour)), "dc_near": cue.near,
                      "dc_far": cue.far, "dc_s_near": cue.s_near, "dc_s_far": cue.s_far})
    return integ


def _sensor(scene: Scene) -> dict[str, Any]:
    r, cam = scene.render, scene.camera
    return {
        "type": "perspective",
        "fov": float(scene.camera.fov),
        "fov_axis": "x",
        # Mitsuba clips camera rays to [near_clip, far_clip] (defaults 0.01 and 1e4); the
        # native camera sees every hit with t > 0. The scene's bounds (lengths within ±1e6,
        # scene.MAX_COORD) keep every surface below FAR_CLIP; NEAR_CLIP is far below any
        # distance float32 resolves at those scales.
        "near_clip": NEAR_CLIP,
        "far_clip": FAR_CLIP,
        "to_world": LookAt(_t(cam.origin), _t(cam.target), _t(cam.up)),
        "film": {
            "type": "hdrfilm",
            "width": r.width,
            "height": r.height,
            "pixel_format": "rgb",
            "component_format": "float32",
            "rfilter": {"type": "box"},
        },
        # Stratum centres, exactly the native renderer's sample positions.
        "sampler": {"type": "stratified", "sample_count": r.spp, "jitter": False},
    }


def _texture(tex) -> dict[str, Any]:
    """A phongref texture as the Mitsuba texture plugin with the same lookup."""
    if isinstance(tex, Checkerboard):
        def value(c):
            # An RGB colour as an unbounded srgb texture: Mitsuba refuses reflectances above 1
            # otherwise, and phongref's colours (ki, and Od times kd) may exceed it.
            if isinstance(c, int | float):
                return float(c)
            return {"type": "srgb", "color": Colour(_t(c)), "unbounded": True}

        return {"type": "checkerboard", "color0": value(tex.colour0), "color1": value(tex.colour1),
                "to_uv": UvScale(tex.scale)}
    assert isinstance(tex, Bitmap)
    # Mitsuba reads the file itself (sRGB-decoding an 8-bit PNG per texel, as phongref does).
    return {"type": "bitmap", "filename": tex.path, "filter_type": tex.filter, "wrap_mode": tex.wrap,
            "to_uv": UvScale(tex.scale)}


def _cell_grid(tex) -> str:
    """``W:H`` of a labelled map's cells per unit of (scaled) uv."""
    if isinstance(tex, Checkerboard):
        return "2:2"
    return f"{tex.data.shape[1]}:{tex.data.shape[0]}"


def _height(height) -> dict[str, Any]:
    """A bump's height: a raw bitmap, or phongref's procedural height texture (its analytic gradient)."""
    if isinstance(height, Bitmap):
        return {**_texture(height), "raw": True}
    return {"type": HEIGHT_TEXTURE, "kind": height.kind, "fu": float(height.frequency[0]),
            "fv": float(height.frequency[1]), "seed": int(height.seed)}


def _field(value, colour: bool):
    if isinstance(value, Checkerboard | Bitmap):
        return _texture(value)
    return Rgb(_t(value)) if colour else value


def _content_hash(value: Any) -> str:
    """A hash of a material's content that does not depend on where its files lie (images by their texels).

    Identical content gives an identical token, so a stored reference does not change with the checkout.
    """
    h = hashlib.sha1()

    def feed(v: Any) -> None:
        if isinstance(v, dict):
            for k in sorted(v):
                h.update(repr(k).encode())
                feed(v[k] if k != "filename" else Path(v[k]).read_bytes())
        elif isinstance(v, tuple | list):
            for x in v:
                feed(x)
        elif isinstance(v, bytes):
            h.update(v)
        elif isinstance(v, Bitmap):
            feed((v.filter, v.wrap, v.scale))
            h.update(np.ascontiguousarray(v.data).tobytes())
        elif hasattr(v, "__dataclass_fields__"):
            feed(tuple(getattr(v, f) for f in v.__dataclass_fields__))
        else:
            h.update(repr(v).encode())

    feed(value)
    return h.hexdigest()[:16]


def translate(scene: Scene) -> dict[str, Any]:
    """The Mitsuba scene tree of ``scene`` (variant-independent, see module doc)."""
    tree: dict[str, Any] = {"type": "scene", "integrator": _integrator(scene),
                            "sensor": _sensor(scene)}
    bumps: dict[str, str] = {}  # bumpmap BSDF id → the token of its nested classic_phong
    for name, mat in scene.materials.items():
        classic = {
            "type": BSDF_NAME,
            "ki": _field(mat.ki, True), "ka": _field(mat.ka, False), "kd": _field(mat.kd, False),
            "ks": _field(mat.ks, False), "n": mat.n,
            "Od": _field(mat.Od, True), "Os": _field(mat.Os, True), "lobe": mat.lobe,
        }
        if scene.render.integrator == "whitted":  # Whitted's coefficients, only where they are read
            classic.update({"kr": Rgb(_t(mat.kr)), "kt": Rgb(_t(mat.kt)), "ior": mat.ior,
                            "fresnel": mat.fresnel})
        if not mat.perturbed:
            tree[material_id(name)] = classic
            continue
        key = material_id(name)
        token = f"{key}@{_content_hash((classic, mat.bump, mat.normal_map))}"
        bumps[key] = token
        nested = {**classic, "phongref_token": token}
        # Mitsuba mirrors a perturbed normal that faces away from the viewer by default (both
        # plugins); phongref turns every normal to the viewer by one rule (the classic BSDF's).
        common = {"use_shadowing_function": False, "flip_invalid_normals": False}
        if mat.bump is not None:
            # Mitsuba's bumpmap around the classic BSDF (the same displacement along the surface's normal).
            tree[key] = {"type": "bumpmap", "nested": nested, "height": _height(mat.bump.height),
                         "scale": mat.bump.scale, **common}
        else:
            # Mitsuba's normalmap: n_l = 2·rgb − 1 of the raw texel in the shading frame (s, t, n).
            tree[key] = {"type": "normalmap", "nested": nested,
                         "normalmap": {**_texture(mat.normal_map), "raw": True}, **common}
    if bumps:
        tree["integrator"]["bump_bsdfs"] = ",".join(f"{k}={v}" for k, v in bumps.items())
    cells = label_cells(scene)
    if cells:
        # Per object whose normal jumps at texel-cell edges: the map's size, tiling, whether its
        # cells are nearest texels and whether the object is a mesh. The integrator labels the cell.
        # A checkerboard's cells are half periods: a 2×2 "bitmap", nearest.
        tree["integrator"]["bump_cells"] = ",".join(
            f"object_{i}={_cell_grid(tex)}:{tex.scale[0]!r}:{tex.scale[1]!r}:"
            f"{int(isinstance(tex, Checkerboard) or tex.filter == 'nearest')}:{int(mesh)}"
            for i, (tex, mesh) in cells.items())
    for i, light in enumerate(scene.lights):
        if isinstance(light, PointLight):
            tree[light_id(i)] = {"type": "point", "position": Point(_t(light.position)),
                                 "intensity": Rgb(_t(light.intensity))}
        elif isinstance(light, DirectionalLight):
            tree[light_id(i)] = {"type": "directional", "direction": Vector(_t(light.direction)),
                                 "irradiance": Rgb(_t(light.intensity))}
    for i, obj in enumerate(scene.objects):
        bsdf = Ref(material_id(obj.material))
        if isinstance(obj, Sphere):
            tree[f"object_{i}"] = {"type": "sphere", "center": Point(_t(obj.center)),
                                   "radius": float(obj.radius), "bsdf": bsdf}
        elif isinstance(obj, Rectangle):
            tree[f"object_{i}"] = {"type": "rectangle", "to_world": Steps(obj.steps),
                                   "bsdf": bsdf}
        elif isinstance(obj, MeshObject):
            attribute = BAKED_ATTRIBUTE.get(obj.shading)
            emitter = None if attribute is None else {
                "type": "area", "radiance": {"type": "mesh_attribute", "name": attribute}}
            tree[f"object_{i}"] = MeshData(obj.vertices, obj.faces, obj.normals, obj.uvs,
                                           dict(tree[material_id(obj.material)]), emitter,
                                           material_id(obj.material))
    return tree


def to_mitsuba_dict(tree: dict[str, Any]) -> dict[str, Any]:
    """Turn a translated tree into ``mi.load_dict`` input (current variant)."""
    import mitsuba as mi

    def _single(m):
        # In double precision, then rounded once, as Mitsuba's XML loader does:
        # a scene loaded from the exported XML then renders bit for bit the same.
        return mi.ScalarTransform4f(np.array(m.matrix, dtype=np.float64).reshape(4, 4))

    def convert(value: Any) -> Any:
        if isinstance(value, dict):
            return {k: convert(v) for k, v in value.items()}
        if isinstance(value, Rgb):
            return {"type": "rgb", "value": list(value.value)}
        if isinstance(value, Point):
            return mi.ScalarPoint3f(*value.value)
        if isinstance(value, Vector):
            return mi.ScalarVector3f(*value.value)
        if isinstance(value, LookAt):
            m = mi.ScalarTransform4d().look_at(origin=value.origin, target=value.target, up=value.up)
            return _single(m)
        if isinstance(value, Steps):
            # Mitsuba computes the matrix itself; each step left-multiplies.
            m = mi.ScalarTransform4d()
            for kind, v in value.steps:
                if kind == "scale":
                    step = mi.ScalarTransform4d().scale(list(v))
                elif kind == "rotate":
                    step = mi.ScalarTransform4d().rotate(axis=list(v[0]), angle=float(v[1]))
                else:
                    step = mi.ScalarTransform4d().translate(list(v))
                m = step @ m
            return _single(m)
        if isinstance(value, Ref):
            return {"type": "ref", "id": value.id}
        if isinstance(value, Colour):
            return list(value.value)
        if isinstance(value, UvScale):
            return mi.ScalarTransform3f().scale(list(value.value))
        return value

    out = {k: convert(v) for k, v in tree.items() if not isinstance(v, MeshData)}
    for key, value in tree.items():
        if isinstance(value, MeshData):
            emitter = None if value.emitter is None else mi.load_dict(convert(value.emitter))
            bsdf = {**convert(value.bsdf), **({"id": value.bsdf_id} if value.bsdf_id else {})}
            out[key] = _mesh(key, value, mi.load_dict(bsdf), emitter)
    return out


def _mesh(name: str, data: MeshData, bsdf, emitter=None):
    """``mi.Mesh`` from arrays (Mitsuba 3.9.1's API), its shape id ``name``."""
    import mitsuba as mi

    props = mi.Properties()
    props["bsdf"] = bsdf
    if emitter is not None:
        props["emitter"] = emitter
    mesh = mi.Mesh(name, data.vertices.shape[0], data.faces.shape[0], props=props,
                   has_vertex_normals=True, has_vertex_texcoords=data.uvs is not None)
    params = mi.traverse(mesh)

    def array(key: str, values: np.ndarray):
        # A copy: in the llvm variants mi.Float(ndarray) shares the numpy memory.
        params[key] = type(params[key])(np.ascontiguousarray(values).ravel().copy())

    array("vertex_positions", data.vertices.astype(np.float32))
    array("faces", data.faces.astype(np.uint32))
    array("vertex_normals", data.normals.astype(np.float32))
    if data.uvs is not None:
        array("vertex_texcoords", data.uvs.astype(np.float32))
    params.update()
    if data.emitter is not None:  # the classic integrator fills it before each render
        name = data.emitter["radiance"]["name"]
        count = data.faces.shape[0] if name.startswith("face_") else data.vertices.shape[0]
        zeros = np.zeros(3 * count, dtype=np.float32)
        mesh.add_attribute(name, 3, mi.Float(zeros) if hasattr(mi.Float, "__len__") else zeros.tolist())
    return mesh
