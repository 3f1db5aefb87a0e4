"""Write a translated scene tree as a Mitsuba 3 XML file.

Mitsuba 3.9.1 ships no dict-to-XML writer. This one writes exactly the tree
that :func:`phongref.mitsuba.translate.translate` produced, so ``mi.load_file``
on the result (with phongref's plugins registered) rebuilds the scene that
was rendered. Floats are written with ``repr`` (shortest round-trip form), so
no value changes on the way.
"""

from __future__ import annotations

import dataclasses
import xml.etree.ElementTree as ET
from pathlib import Path
from typing import Any

import numpy as np

from phongref.errors import PhongrefError
from phongref.image import atomic_path
from phongref.mitsuba.translate import Colour, LookAt, MeshData, Point, Ref, Rgb, Steps, UvScale, Vector

__all__ = ["to_xml", "write_xml", "export"]

# Only what :func:`~phongref.mitsuba.translate.translate` produces: an unknown
# plugin is an error (below), never a guessed tag.
#: Tag of a plugin by the key that holds it inside its parent.
_TAG_BY_KEY = {"integrator": "integrator", "sensor": "sensor", "film": "film",
               "sampler": "sampler", "rfilter": "rfilter", "emitter": "emitter"}
#: Tag of a top-level plugin by its type.
_TAG_BY_TYPE = {"point": "emitter", "directional": "emitter", "sphere": "shape", "rectangle": "shape",
                "ply": "shape", "classic_phong": "bsdf", "mesh_attribute": "texture",
                "checkerboard": "texture", "bitmap": "texture", "srgb": "texture", "bumpmap": "bsdf",
                "normalmap": "bsdf", "phongref_height": "texture"}


def _num(x: float) -> str:
    return repr(float(x))


def _csv(value: tuple[float, float, float]) -> str:
    return ", ".join(map(_num, value))


def _triple(el: ET.Element, value: tuple[float, float, float]) -> None:
    el.set("x", _num(value[0]))
    el.set("y", _num(value[1]))
    el.set("z", _num(value[2]))


def _property(parent: ET.Element, name: str, value: Any) -> None:
    if isinstance(value, dict):
        _plugin(parent, name, value)
    elif isinstance(value, Ref):
        ET.SubElement(parent, "ref", id=value.id, name=name)
    elif isinstance(value, Rgb | Colour):
        ET.SubElement(parent, "rgb", name=name, value=_csv(value.value))
    elif isinstance(value, Point):
        _triple(ET.SubElement(parent, "point", name=name), value.value)
    elif isinstance(value, Vector):
        _triple(ET.SubElement(parent, "vector", name=name), value.value)
    elif isinstance(value, UvScale):
        tr = ET.SubElement(parent, "transform", name=name)
        ET.SubElement(tr, "scale", x=_num(value.value[0]), y=_num(value.value[1]))
    elif isinstance(value, LookAt):
        tr = ET.SubElement(parent, "transform", name=name)
        ET.SubElement(tr, "lookat", origin=_csv(value.origin), target=_csv(value.target), up=_csv(value.up))
    elif isinstance(value, Steps):
        tr = ET.SubElement(parent, "transform", name=name)  # children apply in order
        for kind, v in value.steps:
            if kind == "rotate":
                axis, angle = v
                el = ET.SubElement(tr, "rotate")
                _triple(el, axis)
                el.set("angle", _num(angle))
            else:
                _triple(ET.SubElement(tr, kind), v)
    elif isinstance(value, bool):
        ET.SubElement(parent, "boolean", name=name, value="true" if value else "false")
    elif isinstance(value, int):
        ET.SubElement(parent, "integer", name=name, value=str(value))
    elif isinstance(value, float):
        ET.SubElement(parent, "float", name=name, value=_num(value))
    elif isinstance(value, str):
        ET.SubElement(parent, "string", name=name, value=value)
    else:
        raise TypeError(f"cannot write property {name!r} of type {type(value).__name__} to XML")


def _plugin(parent: ET.Element, key: str, plugin: dict[str, Any], top_level: bool = False) -> None:
    kind = plugin["type"]
    tag = _TAG_BY_KEY.get(key) or _TAG_BY_TYPE.get(kind)
    if tag is None:
        raise TypeError(f"do not know the XML tag of plugin {key!r} (type {kind!r})")
    el = ET.SubElement(parent, tag, type=kind)
    if top_level and key not in _TAG_BY_KEY:
        el.set("id", key)
    elif not top_level and key != tag:  # a plugin held by a named property (a texture's "radiance")
        el.set("name", key)
    for name, value in plugin.items():
        if name != "type":
            _property(el, name, value)


def to_xml(tree: dict[str, Any], comment: str | None = None,
           mesh_files: dict[str, str] | None = None) -> str:
    """The Mitsuba XML text of a translated scene tree.

    A mesh is referenced as a PLY file: ``mesh_files`` maps its key to the
    file name (:func:`write_xml` writes them).
    """
    root = ET.Element("scene", version="3.0.0")
    if comment:
        root.append(ET.Comment(f" {comment} "))
    for key, value in tree.items():
        if key == "type":
            continue
        if isinstance(value, MeshData):
            if not mesh_files or key not in mesh_files:
                raise PhongrefError("exporting a scene with meshes needs write_xml, which writes each "
                                    "mesh as a PLY file beside the XML")
            # The material by reference: one BSDF, found by its id (a perturbed material's is).
            plugin = {"type": "ply", "filename": mesh_files[key], "face_normals": False,
                      "bsdf": Ref(value.bsdf_id) if value.bsdf_id in tree else value.bsdf}
            if value.emitter is not None:
                plugin["emitter"] = value.emitter
            _plugin(root, key, plugin, top_level=True)
            continue
        _plugin(root, key, value, top_level=True)
    ET.indent(root, space="    ")
    return '<?xml version="1.0" encoding="utf-8"?>\n' + ET.tostring(root, encoding="unicode") + "\n"


def export(stem: str, tree: dict[str, Any], comment: str | None = None) -> tuple[str, dict[str, bytes]]:
    """The XML text of a scene exported as ``STEM.xml`` and the files it refers to (name → bytes).

    Each mesh becomes ``STEM.KEY.ply``; each bitmap texture a copy of its
    file, ``STEM.textureN.EXT``, so the folder holds everything it needs.
    """
    mesh_files = mesh_file_names(stem, tree)
    files = {name: ply_bytes(tree[key]) for key, name in mesh_files.items()}
    copies: dict[str, str] = {}

    def relocate(value: Any) -> Any:
        if isinstance(value, MeshData):
            return dataclasses.replace(value, bsdf=relocate(value.bsdf))
        if not isinstance(value, dict):
            return value
        out = {k: relocate(v) for k, v in value.items()}
        if out.get("type") == "bitmap":
            source = str(out["filename"])
            if source not in copies:
                copies[source] = f"{stem}.texture{len(copies)}{Path(source).suffix.lower()}"
                files[copies[source]] = Path(source).read_bytes()
            out["filename"] = copies[source]
        return out

    tree = {k: relocate(v) for k, v in tree.items()}
    return to_xml(tree, comment, mesh_files), files


def write_xml(path: str | Path, tree: dict[str, Any], comment: str | None = None) -> None:
    """Write the scene to ``path`` atomically, its meshes and textures beside it (:func:`export`)."""
    path = Path(path)
    text, files = export(path.stem, tree, comment)
    for name, data in files.items():  # first: the XML refers to them
        with atomic_path(path.parent / name) as tmp:
            tmp.write_bytes(data)
    with atomic_path(path) as tmp:
        tmp.write_text(text, encoding="utf-8")


def mesh_file_names(stem: str, tree: dict[str, Any]) -> dict[str, str]:
    """The PLY file name of each mesh of a scene tree exported as ``STEM.xml``."""
    return {key: f"{stem}.{key}.ply" for key, value in tree.items() if isinstance(value, MeshData)}


def ply_bytes(mesh: MeshData) -> bytes:
    """A binary little-endian PLY of the mesh: float32 positions and normals (and uvs), uint32 faces."""
    names = ["x", "y", "z", "nx", "ny", "nz"] + (["u", "v"] if mesh.uvs is not None else [])
    columns = [mesh.vertices, mesh.normals] + ([mesh.uvs] if mesh.uvs is not None else [])
    vertex = np.ascontiguousarray(np.concatenate(columns, axis=1), dtype="<f4")
    faces = np.empty(len(mesh.faces), dtype=[("n", "u1"), ("f", "<u4", (3,))])
    faces["n"], faces["f"] = 3, mesh.faces
    header = ["ply", "format binary_little_endian 1.0", f"element vertex {len(vertex)}",
              *(f"property float {n}" for n in names), f"element face {len(faces)}",
              "property list uchar uint vertex_indices", "end_header", ""]
    return "\n".join(header).encode("ascii") + vertex.tobytes() + faces.tobytes()
