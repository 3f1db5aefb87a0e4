"""Every kind of malformed scene gives one SceneError naming file, key and problem."""

import copy
import subprocess
import sys

import pytest
import tomli_w

from phongref import SceneError, load_scene
from phongref.cli import main

BASE = {
    "description": "validation base",
    "render": {"width": 16, "height": 12, "spp": 4},
    "camera": {"origin": [0.0, 0.0, 5.0], "target": [0.0, 0.0, 0.0], "up": [0.0, 1.0, 0.0], "fov": 40.0},
    "ambient": [0.1, 0.1, 0.1],
    "lights": [{"type": "point", "position": [1.0, 1.0, 5.0], "intensity": [1.0, 1.0, 1.0]}],
    "materials": {"m": {"kd": 0.5, "ka": 0.1}},
    "objects": [{"type": "sphere", "center": [0.0, 0.0, 0.0], "radius": 1.0, "material": "m"}],
}


def write(tmp_path, data, name="scene.toml"):
    path = tmp_path / name
    path.write_text(tomli_w.dumps(data))
    return path


def mutate(path_keys, value):
    data = copy.deepcopy(BASE)
    node = data
    for k in path_keys[:-1]:
        node = node[k]
    if value is DELETE:
        del node[path_keys[-1]]
    else:
        node[path_keys[-1]] = value
    return data


DELETE = object()

CASES = [
    # (id, key path to change, new value, key in message, words in message)
    ("unknown-top", ["colour_space"], "srgb", "colour_space", "unknown key"),
    ("unknown-material-key", ["materials", "m", "kdd"], 0.3, "materials.m.kdd", "unknown key"),
    ("unknown-light-key", ["lights", 0, "radius"], 1.0, "lights[0].radius", "unknown key"),
    ("wrong-type-width", ["render", "width"], "wide", "render.width", "must be an integer"),
    ("wrong-type-kd", ["materials", "m", "kd"], "half", "materials.m.kd", "must be a number"),
    ("wrong-type-bool", ["render", "shadows"], 1, "render.shadows", "true or false"),
    ("wrong-length", ["camera", "origin"], [0.0, 1.0], "camera.origin", "3 numbers"),
    ("missing-camera", ["camera"], DELETE, "camera", "missing required field"),
    ("missing-radius", ["objects", 0, "radius"], DELETE, "objects[0].radius", "missing required field"),
    ("missing-intensity", ["lights", 0, "intensity"], DELETE, "lights[0].intensity", "missing"),
    ("nan", ["materials", "m", "ks"], float("nan"), "materials.m.ks", "finite"),
    ("inf", ["camera", "origin"], [0.0, float("inf"), 5.0], "camera.origin[1]", "finite"),
    ("negative-kd", ["materials", "m", "kd"], -0.1, "materials.m.kd", ">= 0"),
    ("negative-ka", ["materials", "m", "ka"], -1.0, "materials.m.ka", ">= 0"),
    ("negative-colour", ["materials", "m", "Od"], [1.0, -0.5, 1.0], "materials.m.Od[1]", ">= 0"),
    ("negative-intensity", ["lights", 0, "intensity"], [-1.0, 1.0, 1.0], "lights[0].intensity[0]", ">= 0"),
    ("zero-n", ["materials", "m", "n"], 0.0, "materials.m.n", "> 0"),
    ("zero-radius", ["objects", 0, "radius"], 0.0, "objects[0].radius", "> 0"),
    ("zero-up", ["camera", "up"], [0.0, 0.0, 0.0], "camera.up", "zero-length"),
    ("zero-direction", ["lights", 0], {"type": "directional", "direction": [0.0, 0.0, 0.0],
                                       "intensity": [1.0, 1.0, 1.0]}, "lights[0].direction", "zero-length"),
    ("up-parallel", ["camera", "up"], [0.0, 0.0, -2.0], "camera.up", "parallel"),
    ("target-is-origin", ["camera", "target"], [0.0, 0.0, 5.0], "camera.target", "zero-length"),
    ("spp-not-square", ["render", "spp"], 8, "render.spp", "perfect square"),
    ("spp-zero", ["render", "spp"], 0, "render.spp", ">= 1"),
    ("spp-too-many", ["render", "spp"], 257 * 257, "render.spp", "<= 65536"),
    ("no-such-material", ["objects", 0, "material"], "gold", "objects[0].material", "no material named 'gold'"),
    ("bad-lobe", ["materials", "m", "lobe"], "cook", "materials.m.lobe", "phong, blinn"),
    ("bad-light-type", ["lights", 0, "type"], "spot", "lights[0].type", "point, directional"),
    ("bad-attenuation", ["lights", 0, "attenuation"], "linear", "lights[0].attenuation", "inverse_square"),
    ("zero-attenuation", ["lights", 0, "attenuation"], [0.0, 0.0, 0.0], "lights[0].attenuation", "not all be 0"),
    ("mesh-without-geometry", ["objects", 0], {"type": "mesh", "material": "m"}, "objects[0]", "exactly one of file"),
    ("bad-object-type", ["objects", 0, "type"], "torus", "objects[0].type", "sphere, rectangle"),
    ("singular-transform", ["objects", 0], {"type": "rectangle", "material": "m",
                                            "transform": [{"scale": [1.0, 0.0, 1.0]}]},
     "objects[0].transform[0].scale", "singular"),
    ("two-ops-in-one", ["objects", 0], {"type": "rectangle", "material": "m",
                                        "transform": [{"scale": 2.0, "translate": [0.0, 0.0, 1.0]}]},
     "objects[0].transform[0]", "exactly one"),
    ("depth-cue-order", ["depth_cue"], {"colour": [0.0, 0.0, 0.0], "near": 5.0, "far": 1.0},
     "depth_cue.far", "greater than near"),
    ("depth-cue-s-range", ["depth_cue"], {"colour": [0.0, 0.0, 0.0], "near": 1.0, "far": 5.0, "s_far": 1.5},
     "depth_cue.s_far", "<= 1"),
    ("no-objects", ["objects"], [], "objects", "at least one object"),
    ("fov-too-wide", ["camera", "fov"], 180.0, "camera.fov", "<= 179"),
]


@pytest.mark.parametrize("case", CASES, ids=[c[0] for c in CASES])
def test_malformed_scene(tmp_path, case):
    _, keys, value, key, words = case
    path = write(tmp_path, mutate(keys, value))
    with pytest.raises(SceneError) as info:
        load_scene(path)
    err = info.value
    assert err.source == str(path)
    assert err.key == key
    assert words in err.problem
    assert str(err).startswith(f"{path}: {key}: ")


def test_base_scene_is_valid(tmp_path):
    scene = load_scene(write(tmp_path, BASE))
    assert scene.render.strata == 2 and scene.materials["m"].kd == 0.5


def test_not_toml(tmp_path):
    path = tmp_path / "broken.toml"
    path.write_text("[render\nwidth = 3\n")
    with pytest.raises(SceneError, match="is not valid TOML"):
        load_scene(path)


def test_missing_file(tmp_path):
    with pytest.raises(SceneError, match="cannot be read"):
        load_scene(tmp_path / "absent.toml")


def test_override_validated():
    from phongref import setups

    with pytest.raises(SceneError, match="render.spp: must be a perfect square"):
        setups.load("phong").with_render(spp=3)


def test_cli_bad_scene_one_line_exit_2(tmp_path):
    path = write(tmp_path, mutate(["materials", "m", "kd"], -0.1))
    out = tmp_path / "out.png"
    proc = subprocess.run([sys.executable, "-m", "phongref.cli", "render", str(path), "-o", str(out)],
                          capture_output=True, text=True)
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and "materials.m.kd" in lines[0] and str(path) in lines[0]
    assert "Traceback" not in proc.stderr
    assert not out.exists()


@pytest.mark.parametrize("argv", [
    ["render", "no_such_setup", "-o", "x.png"],
    ["render", "phong", "-o", "x.tiff"],
    ["render", "phong", "-o", "x.png", "--spp", "5"],
    ["render", "-o", "x.png"],
    ["render", "phong", "-o", "/proc/no/such/dir/x.png"],
    ["frobnicate"],
])
def test_cli_usage_errors_exit_2(argv, tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    try:
        rc = main(argv)
    except SystemExit as exc:  # argparse usage errors
        rc = exc.code
    assert rc == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "error" in err[0]
    assert not (tmp_path / "x.png").exists()


# --- issue 18: the lists of known keys are the parser's own table ------------------------------


def _png(path, rgb):
    import numpy as np
    import png

    png.from_array(np.array([list(rgb) * 2] * 2, np.uint8), "RGB").save(str(path))
    return str(path)


def _mesh_file(path):
    path.write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 0 1\nf 1/1 2/2 3/3\n")
    return str(path)


# Each kind of table of TABLE_KEYS: where it sits in a scene, a minimal valid table, and a valid
# value for every key the minimal table leaves out (a key paired with keys it excludes, "drop").
def _examples(tmp_path):
    grey, flat = _png(tmp_path / "grey.png", (100, 150, 200)), _png(tmp_path / "flat.png", (128, 128, 255))
    obj = _mesh_file(tmp_path / "tri.obj")
    rect = {"type": "rectangle", "material": "m"}
    return {
        "scene": ([], BASE, {"description": "d", "render": {}, "ambient": 0.1, "lights": [],
                             "depth_cue": {"colour": 0.5, "near": 1.0, "far": 9.0}}),
        "render": (["render"], {"integrator": "whitted"},
                   {"width": 16, "height": 12, "spp": 4, "background": 0.1, "shadows": False, "max_depth": 2,
                    "min_weight": 1e-3}),
        "camera": (["camera"], BASE["camera"], {}),
        "point light": (["lights", 0], BASE["lights"][0], {"attenuation": "inverse_square"}),
        "directional light": (["lights", 0], {"type": "directional", "intensity": 1.0, "direction": [0, 0, -1]}, {}),
        "depth_cue": (["depth_cue"], {"colour": 0.5, "near": 1.0, "far": 9.0}, {"s_near": 0.9, "s_far": 0.1}),
        "material": (["materials", "m"], {}, {
            "ki": 0.1, "ka": 0.1, "kd": 0.5, "ks": 0.2, "n": 9.0, "Od": [1.0, 0.5, 0.5], "Os": 1.0, "lobe": "blinn",
            "bump": {"procedural": "sine"}, "normal_map": flat, "kr": 0.1, "kt": 0.1, "ior": 1.5, "fresnel": True}),
        "checkerboard texture": (["materials", "m", "Od"], {"checkerboard": {}}, {}),
        "checkerboard": (["materials", "m", "Od", "checkerboard"], {},
                         {"colour0": 0.5, "colour1": [0.1, 0.2, 0.3], "scale": 4.0}),
        "bitmap texture": (["materials", "m", "Od"], {"bitmap": grey},
                           {"filter": "nearest", "wrap": "clamp", "scale": 2.0}),
        "bitmap bump": (["materials", "m", "bump"], {"bitmap": grey},
                        {"scale": 0.1, "filter": "bilinear", "wrap": "mirror", "tiling": 2.0}),
        "sine height": (["materials", "m", "bump"], {"procedural": "sine"}, {"frequency": 4.0, "amplitude": 0.01}),
        "noise height": (["materials", "m", "bump"], {"procedural": "noise"},
                         {"frequency": 4.0, "amplitude": 0.01, "seed": 3}),
        "normal map": (["materials", "m", "normal_map"], {"bitmap": flat},
                       {"filter": "nearest", "wrap": "clamp", "tiling": 2.0}),
        "sphere": (["objects", 0], BASE["objects"][0], {}),
        "rectangle": (["objects", 0], rect, {"transform": [{"translate": [0, 0, -1]}]}),
        "mesh": (["objects", 0], {"type": "mesh", "material": "m", "file": obj},
                 {"shading": "flat", "generate": ({"kind": "grid"}, "file"),
                  "displace": {"procedural": "sine", "amplitude": 0.01},
                  "transform": [{"scale": 2.0}]}),
        "scale step": (["objects", 0, "transform", 0], {"scale": 2.0}, {}),
        "rotate step": (["objects", 0, "transform", 0], {"rotate": [1, 0, 0], "angle": 10.0}, {}),
        "translate step": (["objects", 0, "transform", 0], {"translate": [0, 0, 1]}, {}),
    }, rect


def _place(where, table, rect):
    import copy

    data = copy.deepcopy(BASE)
    if not where:
        return copy.deepcopy(table)
    if where[:2] == ["objects", 0] and len(where) > 2:  # a transform step: on a rectangle
        data["objects"] = [dict(rect, transform=[table])]
        return data
    if where[-1] == "checkerboard":  # inside a checkerboard texture
        data["materials"]["m"]["Od"] = {"checkerboard": table}
        return data
    node = data
    for k in where[:-1]:
        node = node[k]
    node[where[-1]] = table
    return data


def test_every_key_a_table_lists_is_accepted_and_the_lists_cover_the_parser(tmp_path):
    import warnings

    from phongref import parse_scene
    from phongref.scene.parse import TABLE_KEYS

    examples, rect = _examples(tmp_path)
    assert set(examples) == set(TABLE_KEYS)
    for kind, (where, minimal, values) in examples.items():
        assert set(minimal) | set(values) == set(TABLE_KEYS[kind]), kind
        for key in TABLE_KEYS[kind]:
            table = dict(minimal)
            if key in values:
                value = values[key]
                if isinstance(value, tuple):  # it replaces a key it excludes
                    value, drop = value
                    table.pop(drop)
                table[key] = value
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")  # kr with the local integrator, fresnel with kr...
                parse_scene(_place(where, table, rect), "<keys>")  # every listed key is accepted


def test_an_unknown_key_names_every_key_its_table_accepts(tmp_path):
    import warnings

    from phongref import parse_scene
    from phongref.scene.parse import TABLE_KEYS

    examples, rect = _examples(tmp_path)
    for kind, (where, minimal, _) in examples.items():
        with pytest.raises(SceneError) as info, warnings.catch_warnings():
            warnings.simplefilter("ignore")
            parse_scene(_place(where, {**minimal, "zzz": 1}, rect), "<keys>")
        assert info.value.key.endswith("zzz"), (kind, str(info.value))
        assert info.value.problem == f"unknown key (known here: {', '.join(sorted(TABLE_KEYS[kind]))})", kind


def test_a_material_names_bump_and_normal_map_and_a_mesh_displace_among_its_keys():
    # The lists used to be the keys read so far: a misspelt key never listed bump, normal_map or displace.
    data = mutate(["materials", "m", "bumpp"], 0.1)
    with pytest.raises(SceneError) as info:
        from phongref import parse_scene

        parse_scene(data)
    assert "bump" in info.value.problem.split("(known here: ")[1].split(", ")
    assert "normal_map" in info.value.problem
    data = mutate(["objects", 0], {"type": "mesh", "material": "m", "generate": {"kind": "grid"}, "displac": {}})
    with pytest.raises(SceneError, match=r"objects\[0\]\.displac: unknown key \(known here: displace, file, "):
        parse_scene(data)


def _displaced(amplitude):
    return mutate(["objects", 0], {"type": "mesh", "material": "m",
                                   "generate": {"kind": "uv_sphere", "rings": 16, "segments": 32},
                                   "displace": {"procedural": "sine", "frequency": [4.0, 2.0], "amplitude": amplitude}})


def test_a_displacement_beyond_half_the_meshs_diagonal_is_refused():
    from phongref import parse_scene

    # amplitude 1e6 gave 547 edge flips against Mitsuba; the unit sphere's diagonal is 2·√3.
    with pytest.raises(SceneError) as info:
        parse_scene(_displaced(1e6))
    assert info.value.key == "objects[0].displace.amplitude"
    assert f"must be at most 0.5 of the mesh's bounding-box diagonal ({3 ** 0.5:.6g}), got 1e+06" in info.value.problem
    from phongref.errors import SceneWarning

    with pytest.warns(SceneWarning, match="passes through itself"):  # at the bound: accepted, and it crosses
        assert parse_scene(_displaced(-3 ** 0.5)).objects[0].triangle_count > 0


def test_a_displaced_surface_that_passes_through_itself_is_warned_about_by_key():
    import warnings

    from phongref import parse_scene
    from phongref.errors import SceneWarning

    with pytest.warns(SceneWarning, match=r"<scene>: objects\[0\]\.displace: the displaced surface passes through "
                                          r"itself \(faces \d+ and \d+ cross\)"):
        parse_scene(_displaced(-1.2))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        parse_scene(_displaced(0.05))
