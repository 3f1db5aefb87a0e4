"""What phongref writes to disk, hashed: run as ``python tests/fingerprint.py [--renders]``.

Prints one JSON object, ``{item: sha256}``: every generated and built-in
mesh, every setup's exported Mitsuba scene and the files it refers to
(PLY meshes, textures), and with ``--renders`` the native render of every
setup at 32×24 and a baked normal map. ``tests/test_determinism.py`` runs it
under several BLAS kernels and CPU feature sets and requires the same bytes.
"""

from __future__ import annotations

import hashlib
import json
import sys
import tempfile
import warnings
from pathlib import Path


def _h(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


def fingerprint(renders: bool) -> dict[str, str]:
    from phongref import setups
    from phongref.mitsuba.translate import translate
    from phongref.mitsuba.xml import export
    from phongref.scene import meshes

    out: dict[str, str] = {}
    for kind, fn in meshes.GENERATORS.items():
        m = fn()
        uvs = m.uvs.tobytes() if m.uvs is not None else b""
        out[f"generated mesh {kind}"] = _h(m.vertices.tobytes() + m.faces.tobytes() + m.normals.tobytes() + uvs)
    for name in meshes.builtin_mesh_names():
        m = meshes.load_builtin_mesh(name)
        out[f"mesh file {name}"] = _h(m.vertices.tobytes() + m.faces.tobytes() + m.normals.tobytes())
    for name in setups.names():
        xml, files = export(name, translate(setups.load(name)))
        out[f"scene {name}.xml"] = _h(xml.encode())
        for file, data in sorted(files.items()):
            out[f"scene file {file}"] = _h(data)
    if renders:
        from phongref.image import write_exr
        from phongref.native import render
        from phongref.native.bake import bake_normal_map, write_normal_map

        with tempfile.TemporaryDirectory() as tmp:
            for name in setups.names():
                image = render(setups.load(name).with_render(width=32, height=24, spp=1), threads=1)
                write_exr(Path(tmp) / f"{name}.exr", image)
                out[f"native render {name}"] = _h((Path(tmp) / f"{name}.exr").read_bytes())
            high, low = setups.load("bake_high").objects[0], setups.load("bake_low").objects[0]
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                result = bake_normal_map(high, low, 64)
            write_normal_map(Path(tmp) / "baked.png", result)
            out["baked normal map"] = _h((Path(tmp) / "baked.png").read_bytes())
    return out


if __name__ == "__main__":
    json.dump(fingerprint("--renders" in sys.argv[1:]), sys.stdout, indent=1, sort_keys=True)
