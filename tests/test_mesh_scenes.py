"""Triangle meshes in the scene format and in both renderers (Phong shading)."""

import math
import shutil

import numpy as np
import pytest

from phongref import SceneError, load_scene, parse_scene
from phongref.compare import compare_samples
from phongref.mitsuba.render import render_mitsuba_samples
from phongref.native import render, render_samples
from phongref.scene.meshes import builtin_mesh_path


def scene(objects, shadows=False, size=(48, 36), spp=4, lights=None, extra_materials=None):
    materials = {"m": {"ka": 0.1, "kd": 0.6, "ks": 0.3, "n": 20.0, "Od": [0.8, 0.3, 0.2]}}
    materials.update(extra_materials or {})
    return parse_scene({
        "ambient": [0.5, 0.5, 0.5],
        "render": {"width": size[0], "height": size[1], "spp": spp, "shadows": shadows},
        "camera": {"origin": [0.0, 1.0, 5.0], "target": [0.0, 0.0, 0.0], "up": [0.0, 1.0, 0.0], "fov": 40.0},
        "lights": lights or [{"type": "point", "position": [-3.0, 4.0, 4.0], "intensity": [20.0, 20.0, 20.0],
                              "attenuation": "inverse_square"}],
        "materials": materials, "objects": objects}, "<mesh test>")


def mesh(generate=None, **extra):
    obj = {"type": "mesh", "material": "m", **extra}
    if generate is not None:
        obj["generate"] = generate
    return obj


UV_SPHERE = {"kind": "uv_sphere", "rings": 8, "segments": 16, "radius": 1.0}


# --- the scene format -------------------------------------------------------------------------


def test_a_generated_mesh_is_moved_by_its_transform_normals_by_the_inverse_transpose():
    s = scene([mesh(UV_SPHERE, transform=[{"scale": [2.0, 1.0, 1.0]}, {"translate": [0.0, 0.5, 0.0]}])])
    o = s.objects[0]
    assert o.shading == "phong" and o.faces.shape == (2 * 16 * 7, 3)
    # On the unit sphere p; moved to (2x, y + 0.5, z); the ellipsoid's normal is ∝ (x/2, y, z).
    p = (o.vertices - [0.0, 0.5, 0.0]) / [2.0, 1.0, 1.0]
    np.testing.assert_allclose(np.linalg.norm(p, axis=1), 1.0, atol=1e-6)
    expected = p / [2.0, 1.0, 1.0]
    expected /= np.linalg.norm(expected, axis=1, keepdims=True)
    np.testing.assert_allclose(o.normals, expected, atol=2e-6)


def test_a_mesh_file_is_found_relative_to_the_scene_file(tmp_path):
    (tmp_path / "meshes").mkdir()
    shutil.copy(builtin_mesh_path("cube"), tmp_path / "meshes" / "cube.obj")
    path = tmp_path / "s.toml"
    path.write_text('[camera]\norigin = [0.0, 0.0, 5.0]\ntarget = [0.0, 0.0, 0.0]\nup = [0.0, 1.0, 0.0]\n'
                    '[materials.m]\nkd = 1.0\n[[objects]]\ntype = "mesh"\nmaterial = "m"\nfile = "meshes/cube.obj"\n')
    o = load_scene(path).objects[0]
    assert o.faces.shape == (12, 3)
    corner = np.argmax(o.vertices.sum(axis=1))  # the (1, 1, 1) corner: angle-weighted normal
    np.testing.assert_allclose(o.normals[corner], np.full(3, 1 / math.sqrt(3)), atol=1e-6)


@pytest.mark.parametrize("obj, key, words", [
    (mesh(), "objects[0]", "exactly one of file"),
    (mesh(UV_SPHERE, file="x.obj"), "objects[0]", "exactly one of file"),
    (mesh({"kind": "cube"}), "objects[0].generate.kind", "must be one of"),
    (mesh({"kind": "uv_sphere", "rings": 1}), "objects[0].generate.rings", ""),
    (mesh({"kind": "uv_sphere", "spokes": 3}), "objects[0].generate", "spokes"),
    (mesh(UV_SPHERE, shading="smooth"), "objects[0].shading", "must be one of"),
    (mesh(UV_SPHERE, shading=3), "objects[0].shading", "string"),
    (mesh(file="/no/such/mesh.obj"), "objects[0].file", "/no/such/mesh.obj"),
    (mesh(UV_SPHERE, transform=[{"translate": [9e5, 0.0, 0.0]}, {"scale": 2.0}]), "objects[0]", "1e+06"),
])
def test_bad_meshes_are_one_error_naming_the_key(obj, key, words):
    with pytest.raises(SceneError) as info:
        scene([obj])
    message = str(info.value)
    assert info.value.key.startswith(key) and words in message and "\n" not in message, message


# --- both renderers ----------------------------------------------------------------------------


FLOOR = {"type": "rectangle", "material": "floor",
         "transform": [{"scale": 3.0}, {"rotate": [1.0, 0.0, 0.0], "angle": -90.0}, {"translate": [0.0, -1.0, 0.0]}]}


@pytest.mark.parametrize("generate, transform", [
    (UV_SPHERE, []),
    ({"kind": "uv_sphere", "rings": 24, "segments": 48, "radius": 1.0}, [{"rotate": [0.0, 1.0, 0.0], "angle": 30.0}]),
    ({"kind": "icosphere", "subdivisions": 2, "radius": 1.0}, []),
    ({"kind": "torus", "rings": 24, "segments": 12, "radius": 0.8, "tube": 0.3},
     [{"rotate": [1.0, 0.0, 0.0], "angle": 60.0}]),
    pytest.param({"kind": "teapot", "resolution": 4, "scale": 0.4},
                 [{"rotate": [1.0, 0.0, 0.0], "angle": -90.0}, {"translate": [0.0, -0.6, 0.0]}],
                 id="teapot"),
])
@pytest.mark.parametrize("size, shadows", [((128, 96, 4), True), ((97, 73, 9), False)])
def test_native_equals_mitsuba_for_phong_shaded_meshes(generate, transform, size, shadows):
    # Shadow rays that graze a coarse mesh near its terminator flip in runs along it, and at 97x73x9
    # the centre column of samples runs exactly along the teapot's patch seams (x = 0), where Mitsuba
    # (Embree's triangle test is not watertight) slips through to the far side: 23 and 30 flips, all
    # ties of rounding by their margins (docs/design.md, "Label-aware comparison").
    s = scene([mesh(generate, transform=transform), FLOOR], shadows=shadows, size=size[:2], spp=size[2],
              extra_materials={"floor": {"ka": 0.2, "kd": 0.8}})
    native, other = render_samples(s), render_mitsuba_samples(s)
    assert (native.labels[..., 0] == 0).mean() > 0.05  # the mesh is in view
    c = compare_samples("mesh", native, other)
    assert c.passed, [x.describe() for x in c.failures]


def test_phong_shaded_uv_spheres_approach_the_analytic_sphere():
    analytic = {"type": "sphere", "center": [0.0, 0.0, 0.0], "radius": 1.0, "material": "m"}
    truth = render(scene([analytic], size=(96, 72)))
    inside = truth.max(axis=-1) > 0.06  # pixels well inside both silhouettes
    errors = []
    for rings, segments in ((6, 8), (12, 16), (48, 64)):
        img = render(scene([mesh({"kind": "uv_sphere", "rings": rings, "segments": segments, "radius": 1.0})],
                           size=(96, 72)))
        hit = img.max(axis=-1) > 0.06
        both = inside & hit
        errors.append(float(np.abs(img - truth)[both].mean()))
    assert errors[0] > errors[1] > errors[2], errors
    assert errors[2] < 2e-3, errors


def test_mesh_scene_exports_to_xml_with_a_ply_that_renders_the_same(tmp_path):
    import mitsuba as mi

    from phongref.mitsuba import render_mitsuba, set_variant
    from phongref.mitsuba.translate import translate
    from phongref.mitsuba.xml import write_xml

    s = scene([mesh(UV_SPHERE, transform=[{"rotate": [0.0, 1.0, 0.0], "angle": 30.0}])], size=(32, 24))
    path = tmp_path / "m.xml"
    write_xml(path, translate(s))
    assert (tmp_path / "m.object_0.ply").is_file()
    set_variant(None)
    loaded = np.array(mi.render(mi.load_file(str(path)), spp=4, seed=0))
    direct = render_mitsuba(s)
    assert direct.max() > 0.1
    np.testing.assert_allclose(loaded, direct, atol=1e-6)
