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
