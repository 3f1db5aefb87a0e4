"""Tangent-space normal maps (Mitsuba 3's ``normalmap`` frame), native and Mitsuba."""

import math

import numpy as np
import png
import pytest

from phongref import SceneError, models, parse_scene
from phongref.compare import compare_samples
from phongref.mitsuba.render import render_mitsuba_samples
from phongref.native import render_samples
from phongref.native.camera import primary_rays
from phongref.native.materials import ShadingTables
from phongref.native.shading import perturbed
from phongref.native.shapes import Geometry

BALL = [{"type": "sphere", "center": [0.0, 0.0, 0.0], "radius": 1.0, "material": "m"}]
TILTED = [{"type": "rectangle", "material": "m", "transform": [{"scale": [1.5, 1.2, 1.0]},
                                                                {"rotate": [1.0, 0.0, 0.0], "angle": -40.0}]}]
TORUS = [{"type": "mesh", "material": "m", "generate": {"kind": "torus"},
          "transform": [{"rotate": [1.0, 0.0, 0.0], "angle": 60.0}]}]


def write_map(path, rgb_codes):
    codes = np.asarray(rgb_codes, np.uint8)
    png.from_array(codes.reshape(codes.shape[0], -1), "RGB").save(str(path))
    return str(path)


def constant_map(tmp_path, code, name="n.png"):
    return write_map(tmp_path / name, np.broadcast_to(np.asarray(code, np.uint8), (4, 4, 3)))


def scene(objects, normal_map, size=(40, 30), spp=1):
    mat = {"ka": 0.2, "kd": 0.6, "ks": 0.4, "n": 20.0}
    if normal_map is not None:
        mat["normal_map"] = normal_map
    return parse_scene({
        "render": {"width": size[0], "height": size[1], "spp": spp}, "ambient": [0.2, 0.2, 0.2],
        "camera": {"origin": [0.1, 0.4, 4.0], "target": [0.0, 0.0, 0.0], "up": [0.0, 1.0, 0.0]},
        "lights": [{"type": "point", "position": [-2.0, 3.0, 4.0], "intensity": [1.0, 1.0, 1.0]}],
        "materials": {"m": mat}, "objects": objects}, "<normal map test>")


def hits_of(s):
    geometry, tables = Geometry(s), ShadingTables.from_scene(s)
    o, d = primary_rays(s.camera, s.render.width, s.render.height, 1)
    _, hits = geometry.trace(o, d, want_uv=True)
    return hits, perturbed(hits, tables, geometry)


@pytest.mark.parametrize("objects", [BALL, TILTED, TORUS], ids=["sphere", "rectangle", "mesh"])
def test_a_flat_normal_map_changes_nothing(tmp_path, objects):
    # (128, 128, 255) is n_l = (1/255, 1/255, 1): not exactly (0, 0, 1) in 8 bits. A 16-bit-free exact
    # "flat" texel needs 2·c/255 − 1 = 0: only an EXR holds 0.5. So: compare against n_l itself.
    path = tmp_path / "flat.exr"
    from phongref.image import write_exr

    write_exr(path, np.full((4, 4, 3), (0.5, 0.5, 1.0), np.float32))
    a = render_samples(scene(objects, str(path)))
    b = render_samples(scene(objects, None))
    assert np.abs(a.samples - b.samples).max() < 5e-6
    m = render_mitsuba_samples(scene(objects, str(path)))
    assert np.abs(m.samples - render_mitsuba_samples(scene(objects, None)).samples).max() < 5e-6


def test_a_constant_map_on_a_plane_tilts_by_the_texel(tmp_path):
    code = (200, 90, 230)
    hits, out = hits_of(scene(TILTED, constant_map(tmp_path, code)))
    c, s_ = math.cos(math.radians(-40)), math.sin(math.radians(-40))
    R = np.array([[1, 0, 0], [0, c, -s_], [0, s_, c]])
    s, t, n = R @ [1.0, 0, 0], R @ [0, 1.0, 0], R @ [0, 0, 1.0]  # dp_du ∥ x, t = n × s = y
    n_l = 2 * np.array(code) / 255 - 1
    expected = n_l[0] * s + n_l[1] * t + n_l[2] * n
    np.testing.assert_allclose(out.ns, np.broadcast_to(expected / np.linalg.norm(expected), out.ns.shape),
                               atol=2e-7)


def test_on_a_sphere_s_follows_phi_and_t_points_north(tmp_path):
    code = (230, 128, 200)  # tilted towards +s: the direction of increasing φ (east)
    hits, out = hits_of(scene(BALL, constant_map(tmp_path, code)))
    p = hits.p.astype(np.float64)
    n = p / np.linalg.norm(p, axis=1, keepdims=True)
    s = np.stack([-n[:, 1], n[:, 0], np.zeros(len(n))], axis=1)
    s /= np.linalg.norm(s, axis=1, keepdims=True)
    t = np.cross(n, s)
    assert (t[:, 2] > -1e-9).all()  # north: t = n × s has z ≥ 0 everywhere on the sphere
    n_l = 2 * np.array(code) / 255 - 1
    expected = n_l[0] * s + n_l[1] * t + n_l[2] * n
    expected /= np.linalg.norm(expected, axis=1, keepdims=True)
    assert np.abs(out.ns - expected).max() < 2e-6


def test_mesh_tangents_are_the_triangles_uv_derivatives():
    # A triangle with p = (0,0,0), (2,0,0), (0,3,0) and uv (0,0), (1,0), (0,1): dp_du = (2,0,0), dp_dv = (0,3,0);
    # with uvs swapped (0,0), (0,1), (1,0): dp_du = (0,3,0), dp_dv = (2,0,0); with collinear uvs: Duff's basis.
    from phongref.native.shapes import _MeshPrep
    from phongref.scene import MeshObject

    v = np.float32([[0, 0, 0], [2, 0, 0], [0, 3, 0]])
    for uvs, du, dv in (([[0, 0], [1, 0], [0, 1]], [2, 0, 0], [0, 3, 0]),
                        ([[0, 0], [0, 1], [1, 0]], [0, 3, 0], [2, 0, 0])):
        mesh = MeshObject(vertices=v, faces=np.array([[0, 1, 2]], np.int32), normals=np.float32([[0, 0, 1]] * 3),
                          uvs=np.float32(uvs), material="m")
        got_u, got_v = _MeshPrep.of(mesh).face_tangents
        np.testing.assert_allclose(got_u[0], du, atol=1e-12)
        np.testing.assert_allclose(got_v[0], dv, atol=1e-12)
    mesh = MeshObject(vertices=v, faces=np.array([[0, 1, 2]], np.int32), normals=np.float32([[0, 0, 1]] * 3),
                      uvs=np.float32([[0, 0], [1, 1], [2, 2]]), material="m")
    got_u, _ = _MeshPrep.of(mesh).face_tangents
    np.testing.assert_allclose(got_u[0], models.coordinate_system([0.0, 0.0, 1.0])[0])


@pytest.mark.parametrize("objects", [BALL, TILTED, TORUS], ids=["sphere", "rectangle", "mesh"])
@pytest.mark.parametrize("filter_", ["bilinear", "nearest"])
def test_normal_maps_equal_mitsubas(tmp_path, objects, filter_):
    rng = np.random.default_rng(3)
    tilt = rng.normal(size=(8, 8, 2)) * 0.35
    n = np.concatenate([tilt, np.ones((8, 8, 1))], -1)
    n /= np.linalg.norm(n, axis=-1, keepdims=True)
    path = write_map(tmp_path / "nm.png", np.round((n * 0.5 + 0.5) * 255))
    s = scene(objects, {"bitmap": path, "tiling": [3.0, 2.0], "filter": filter_}, size=(48, 36), spp=4)
    c = compare_samples("normal map", render_samples(s), render_mitsuba_samples(s), scene=s)
    assert c.passed, [x.describe() for x in c.failures]
    assert c.metrics.max_abs < 1e-5, c.metrics.max_abs  # label-aware: the target


@pytest.mark.parametrize("value, key, words", [
    ("/no/such.png", "materials.m.normal_map.bitmap", "no such texture file"),
    ({"bitmap": "FILE", "wrap": "tile"}, "materials.m.normal_map.wrap", "must be one of"),
    ({"bitmap": "FILE", "gamma": 2.2}, "materials.m.normal_map.gamma", "unknown key"),
    ("DOWN", "materials.m.normal_map", "not a tangent-space normal map"),
    ("GREY", "materials.m.normal_map.bitmap", "greyscale"),
    ("ZERO", "materials.m.normal_map.bitmap", "zero-length normal"),
    ("DIR", "materials.m.normal_map.bitmap", "a directory"),
    (17, "materials.m.normal_map", "must be a table"),
])
def test_bad_normal_maps_are_one_error_naming_the_key(tmp_path, value, key, words):
    good = constant_map(tmp_path, (128, 128, 255))
    down = constant_map(tmp_path, (128, 128, 60), "down.png")
    grey = tmp_path / "grey.png"
    png.from_array(np.full((4, 4), 200, np.uint8), "L").save(str(grey))
    from phongref.image import write_exr

    write_exr(tmp_path / "zero.exr", np.float32([[[0.5, 0.5, 1.0], [0.5, 0.5, 0.5]]]))
    names = {"FILE": good, "DOWN": down, "GREY": str(grey), "ZERO": str(tmp_path / "zero.exr"),
             "DIR": str(tmp_path)}
    value = names.get(value, value) if isinstance(value, str) else value
    if isinstance(value, dict):
        value = {k: good if v == "FILE" else v for k, v in value.items()}
    with pytest.raises(SceneError) as err:
        scene(BALL, value)
    assert err.value.key == key and words in str(err.value), str(err.value)


def test_a_material_takes_a_bump_or_a_normal_map_not_both(tmp_path):
    good = constant_map(tmp_path, (128, 128, 255))
    with pytest.raises(SceneError, match="not both") as err:
        parse_scene({"camera": {"origin": [0, 0, 4.0], "target": [0.0, 0.0, 0.0], "up": [0.0, 1.0, 0.0]},
                     "materials": {"m": {"kd": 0.5, "normal_map": good,
                                         "bump": {"procedural": "sine"}}},
                     "objects": BALL}, "<x>")
    assert err.value.key == "materials.m.normal_map"


def test_a_normal_mapped_mesh_needs_phong_shading_and_uvs(tmp_path):
    good = constant_map(tmp_path, (128, 128, 255))
    flat = [{**TORUS[0], "shading": "gouraud"}]
    with pytest.raises(SceneError, match="use shading") as err:
        scene(flat, good)
    assert err.value.key == "objects[0].shading"
