"""What phongref writes to disk, hashed: run as ``python tests/fingerprint.py [--renders]``.

Prints one JSON object: ``files``, ``{item: sha256}`` of every generated and
built-in mesh, every setup's exported Mitsuba scene and the files it refers
to (PLY meshes, textures), every exportable setup's POV-Ray scene, and with
``--renders`` the native render of every setup at 32×24 (numpy's paths),
:data:`LARGE` renders of at least 512² samples (the numba kernels and
:mod:`phongref.native.elementary_kernels`) as EXR and PNG, and a baked
normal map; and ``probes``, hashes of what the variants are meant to change
(the C library's sin, numpy's own power). ``tests/test_determinism.py`` runs
it under several BLAS kernels, CPU feature sets and libm variants and
requires the same files, and different probes where the variant should
make them differ.
"""

from __future__ import annotations

import hashlib
import json
import math
import sys
import tempfile
import warnings
from pathlib import Path

#: Setups rendered at 256×256, 4 spp (512² samples: the kernels' path), and those of them also written as PNG.
LARGE = ("blinn", "bump_sine", "normal_map_plane_sphere", "texture_teapot")
LARGE_PNG = ("blinn", "bump_sine")


def _h(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


def probes() -> dict[str, str]:
    """Hashes of the C library's sin and numpy's float64 power on 10⁵ arguments.

    glibc's libm picks FMA variants by the CPU (``GLIBC_TUNABLES`` turns them
    off) and numpy its SIMD loops (``NPY_DISABLE_CPU_FEATURES``): about one
    argument in 10⁴ rounds differently, so these differ between variants
    where phongref's own files must not.
    """
    import numpy as np

    x = np.random.default_rng(1).uniform(-10.0, 10.0, 100_000)
    return {"libm sin": _h(np.array([math.sin(v) for v in x.tolist()]).tobytes()),
            "numpy power": _h(np.power(np.abs(x), 1.37).tobytes())}


def fingerprint(renders: bool) -> dict[str, str]:
    from phongref import setups
    from phongref.errors import SceneError
    from phongref.mitsuba.translate import translate
    from phongref.mitsuba.xml import export
    from phongref.povray.export import scene_to_pov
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
        try:
            out[f"povray scene {name}.pov"] = _h(scene_to_pov(setups.load(name)).encode())
        except SceneError:  # a setup POV-Ray cannot render
            pass
    if renders:
        from phongref.image import write_exr, write_png
        from phongref.native import render
        from phongref.native.bake import bake_normal_map, write_normal_map

        with tempfile.TemporaryDirectory() as tmp:
            for name in setups.names():
                image = render(setups.load(name).with_render(width=32, height=24, spp=1), threads=1)
                write_exr(Path(tmp) / f"{name}.exr", image)
                out[f"native render {name}"] = _h((Path(tmp) / f"{name}.exr").read_bytes())
            for name in LARGE:
                image = render(setups.load(name).with_render(width=256, height=256, spp=4), threads=1)
                write_exr(Path(tmp) / f"{name}.exr", image)
                out[f"native render {name} 256x256x4"] = _h((Path(tmp) / f"{name}.exr").read_bytes())
                if name in LARGE_PNG:
                    write_png(Path(tmp) / f"{name}.png", image)
                    out[f"native render {name} 256x256x4 png"] = _h((Path(tmp) / f"{name}.png").read_bytes())
            high, low = setups.load("bake_high").objects[0], setups.load("bake_low").objects[0]
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                result = bake_normal_map(high, low, 64)
            write_normal_map(Path(tmp) / "baked.png", result)
            out["baked normal map"] = _h((Path(tmp) / "baked.png").read_bytes())
    return out


if __name__ == "__main__":
    json.dump({"files": fingerprint("--renders" in sys.argv[1:]), "probes": probes()}, sys.stdout, indent=1,
              sort_keys=True)
