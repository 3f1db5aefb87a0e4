"""POV-Ray 3.7 as a third renderer: the export is exact or refused, and the renders agree.

The truths here are closed forms computed in the test (a plane under a point
light, pixel by pixel), the native renderer (an independent implementation)
and the refusal rules of docs/design.md, "POV-Ray". Tests that run POV-Ray
skip where it is not installed.
"""

from __future__ import annotations

import math
import os
import re
import tempfile
from pathlib import Path

import numpy as np
import pytest

from phongref import cli, parse_scene, setups
from phongref.errors import RenderError, SceneError
from phongref.povray import check_exportable, find_povray, refusals, render_povray, scene_to_pov

needs_povray = pytest.mark.skipif(find_povray() is None,
                                  reason="POV-Ray is not installed (Debian: apt-get install povray)")

#: Every built-in setup POV-Ray can render exactly.
EXPORTABLE = [n for n in setups.names() if not refusals(setups.load(n))]


def half_rounding(v: np.ndarray) -> np.ndarray:
    """Half a half-float step at each value, written here from the format (10 stored mantissa bits)."""
    v = np.abs(np.asarray(v, dtype=np.float64))
    exponent = np.floor(np.log2(np.maximum(v, 2.0 ** -14)))  # subnormals step like the smallest normal
    return 0.5 * 2.0 ** (exponent - 10)


# ------------------------------------------------------------------ what is refused, naming the key


@pytest.mark.parametrize("name, key", [
    ("depth_cue", "depth_cue"),
    ("attenuation_foley", "lights[0].attenuation"),
    ("phong_coloured", "materials.gold.Os"),
    ("mesh_sphere_8x6_gouraud", "objects[0].shading"),
    ("mesh_sphere_8x6_flat", "objects[0].shading"),
    ("texture_teapot", "materials.wood.Od"),
    ("bump_sine", "materials.rough_ball.bump"),
    ("normal_map_plane_sphere", "materials.rough_ball.normal_map"),
    ("whitted_tinyraytracer", "materials.glass.kt"),
    ("whitted_mirrors", "materials.mirror.kr"),
])
def test_refusal_names_the_file_and_the_key(name, key):
    scene = setups.load(name)
    keys = [f.key for f in refusals(scene)]
    assert key in keys
    with pytest.raises(SceneError) as info:
        scene_to_pov(scene)
    assert info.value.key == keys[0]  # the first of them; the message lists the others
    assert info.value.source == scene.source
    assert "POV-Ray 3.7 cannot render this exactly" in str(info.value)


def test_the_exportable_setups_are_the_documented_ones():
    doc = (Path(__file__).resolve().parents[1] / "docs" / "design.md").read_text(encoding="utf-8")
    section = doc[doc.index("## POV-Ray"):]
    listed = set(re.findall(r"`([a-z0-9_]+)`", section[:section.index("Refused")]))
    assert set(EXPORTABLE) <= listed, set(EXPORTABLE) - listed
    assert len(EXPORTABLE) == 20


def _plane_scene(attenuation, lobe="phong", ks=0.0, n=10.0, shadows=False, light=(1.0, 0.6, 1.5)) -> dict:
    return {
        "ambient": [0.3, 0.2, 0.1],
        "render": {"width": 48, "height": 36, "spp": 1, "shadows": shadows},
        "camera": {"origin": [0.0, 0.0, 4.0], "target": [0.0, 0.0, 0.0], "up": [0.0, 1.0, 0.0], "fov": 50.0},
        "lights": [{"type": "point", "position": list(light), "intensity": [1.5, 1.2, 0.9],
                    "attenuation": attenuation}],
        "materials": {"paper": {"ka": 0.2, "kd": 0.7, "ks": ks, "n": n, "lobe": lobe, "Od": [0.9, 0.6, 0.3]}},
        "objects": [{"type": "rectangle", "material": "paper", "transform": [{"scale": 3.0}]}],
    }


@pytest.mark.parametrize("attenuation, why", [
    ([1.0, 0.05, 0.02], "both a linear and a quadratic term"),
    ([0.0, 0.0, 0.2], "the clamp bites within 2.24 of the light, and the plane is 1.5 away"),
    ([0.2, 0.0, 0.1], "the clamp bites within 2.83 of the light"),
])
def test_attenuation_without_a_pov_form_is_refused(attenuation, why):
    scene = parse_scene(_plane_scene(attenuation), "plane.toml")
    found = refusals(scene)
    assert [f.key for f in found] == ["lights[0].attenuation"], why


def test_a_flat_mesh_is_exportable_only_where_nothing_varies_over_a_triangle():
    data = {"render": {"width": 48, "height": 36},
            "camera": {"origin": [0.0, 0.0, 5.0], "target": [0.0, 0.0, 0.0], "up": [0.0, 1.0, 0.0]},
            "lights": [{"type": "directional", "direction": [1.0, -1.0, -1.0], "intensity": [1.0, 1.0, 1.0]}],
            "materials": {"m": {"ka": 0.2, "kd": 0.7}},
            "objects": [{"type": "mesh", "material": "m", "shading": "flat",
                         "generate": {"kind": "icosphere", "subdivisions": 1}}]}
    assert refusals(parse_scene(data, "flat.toml")) == []
    data["materials"]["m"]["ks"] = 0.3  # V varies over a triangle
    assert [f.key for f in refusals(parse_scene(data, "flat.toml"))] == ["objects[0].shading"]


def test_cli_export_refusal_is_one_line_exit_2(tmp_path, capsys):
    out = tmp_path / "x.pov"
    assert cli.main(["export", "depth_cue", "--povray", "-o", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "depth_cue.toml: depth_cue: POV-Ray 3.7 cannot render this exactly" in err[0]
    assert not out.exists()


def test_cli_export_writes_the_scene(tmp_path, capsys):
    out = tmp_path / "phong.pov"
    assert cli.main(["export", "phong", "--povray", "-o", str(out)]) == 0
    assert out.read_text(encoding="ascii") == scene_to_pov(setups.load("phong"))
    assert "+W256 +H256" in capsys.readouterr().out  # 4 spp: twice the size, then 2x2 means
    assert [p.name for p in tmp_path.iterdir()] == ["phong.pov"]  # written atomically, nothing beside it


def test_exported_file_keeps_the_models_defaults_explicit():
    text = scene_to_pov(setups.load("blinn"))
    assert "assumed_gamma 1.0" in text
    # Blinn's (N·H)^80 is POV's specular with roughness 1/80; the phong term is off.
    assert re.search(r"phong 0 phong_size 1 specular 0\.5 roughness 1/80\.0", text)
    assert "brilliance 1" in text and "metallic 0" in text and "crand 0" in text
    assert "location <0, 0, -5.0>" in text  # z negated: POV-Ray is left-handed
    assert "no_shadow" in text  # no shadows: objects cast none (shadowless lights would lose highlights)


# ------------------------------------------------------------------ POV-Ray against closed forms


def _closed_form(data: dict) -> np.ndarray:
    """The plane scene's image from the equations, pixel centre by pixel centre, in float64."""
    r, cam, light = data["render"], data["camera"], data["lights"][0]
    mat = data["materials"]["paper"]
    w, h = r["width"], r["height"]
    t = math.tan(math.radians(cam["fov"]) / 2)
    x = t * (2 * (np.arange(w) + 0.5) / w - 1)  # +x to the right: the camera looks down −z
    y = t * h / w * (1 - 2 * (np.arange(h) + 0.5) / h)
    X, Y = np.meshgrid(x, y)
    eye = np.array(cam["origin"])
    d = np.stack([X, Y, -np.ones_like(X)], axis=-1)
    p = eye + d * (eye[2] / -d[..., 2:3])  # on the plane z = 0
    n = np.array([0.0, 0.0, 1.0])
    to_light = np.array(light["position"]) - p
    dist = np.linalg.norm(to_light, axis=-1, keepdims=True)
    L = to_light / dist
    V = (eye - p) / np.linalg.norm(eye - p, axis=-1, keepdims=True)
    ndl = np.clip(L @ n, 0, None)[..., None]
    att = light["attenuation"]
    if att == "inverse_square":
        fatt = 1 / dist ** 2
    else:
        c1, c2, c3 = att
        fatt = np.minimum(1 / (c1 + c2 * dist + c3 * dist ** 2), 1)
    if mat["lobe"] == "blinn":
        H = (L + V) / np.linalg.norm(L + V, axis=-1, keepdims=True)
        c = H @ n
    else:
        R = 2 * n * (L @ n)[..., None] - L
        c = np.sum(R * V, axis=-1)
    spec = mat["ks"] * np.clip(c, 0, 1)[..., None] ** mat["n"] * (ndl > 0)
    od = np.array(mat["Od"])
    return (np.array(data["ambient"]) * mat["ka"] * od
            + fatt * np.array(light["intensity"]) * (mat["kd"] * od * ndl + spec))


@needs_povray
@pytest.mark.parametrize("attenuation, lobe, ks", [
    ("inverse_square", "phong", 0.0),   # 1/d²: POV's fade with a tiny fade distance
    ([1.0, 0.0, 0.05], "phong", 0.4),   # 1/(c1 + c3·d²): fade_power 2, fade_distance √(c1/c3)
    ([1.5, 0.3, 0.0], "blinn", 0.4),    # 1/(c1 + c2·d): fade_power 1, fade_distance c1/c2
    ([2.0, 0.0, 0.0], "phong", 0.4),    # a constant: min(1/c1, 1) = 0.5
])
def test_pov_equals_the_closed_form_within_half_float_rounding(attenuation, lobe, ks):
    data = _plane_scene(attenuation, lobe=lobe, ks=ks)
    scene = parse_scene(data, "plane.toml")
    truth = _closed_form(data)
    pov = render_povray(scene)
    err = np.abs(pov - truth)
    # Half-float rounding and float32 slack; an off-by-one pixel centre or a mirror would be far out.
    assert (err <= half_rounding(truth) * 1.001 + 1e-6 * truth.max()).all(), err.max()
    assert truth[:, -1].mean() > 1.2 * truth[:, 0].mean()  # the light is to the right: not mirrored


@needs_povray
def test_diffuse_plane_under_a_directional_light_is_kd_od_ip_cos():
    data = _plane_scene("none")
    data["lights"] = [{"type": "directional", "direction": [1.0, -2.0, -3.0], "intensity": [0.8, 1.0, 1.2]}]
    scene = parse_scene(data, "plane.toml")
    cos = 3 / math.sqrt(14)  # N·L with N = +z and L = −direction/|direction|
    expected = (np.array(data["ambient"]) * 0.2 + 0.7 * np.array([0.8, 1.0, 1.2]) * cos) * [0.9, 0.6, 0.3]
    pov = render_povray(scene)
    assert np.abs(pov - expected).max() <= half_rounding(expected).max()


# ------------------------------------------------------------------ POV-Ray against the native renderer


@needs_povray
@pytest.mark.parametrize("name", EXPORTABLE)
def test_every_exportable_setup_agrees_with_native(name):
    from phongref.compare.povray import compare_povray

    scene = setups.load(name).with_render(width=48, height=36, spp=1)
    c = compare_povray(name, scene)
    assert c.passed, [x.describe() for x in c.failures]
    assert c.metrics.max_rel <= 2.0 ** -11 + 1e-5


@needs_povray
@pytest.mark.parametrize("name", ["shadows", "texture_checkerboard", "mesh_sphere_8x6"])
def test_agrees_at_4_spp(name):
    from phongref.compare.povray import compare_povray

    c = compare_povray(name, setups.load(name).with_render(width=64, height=48, spp=4))
    assert c.passed, [x.describe() for x in c.failures]


def _compare_with_edited_export(monkeypatch, name, edit, **render):
    """Compare a setup with POV-Ray rendering a deliberately wrong export of it."""
    import phongref.povray.render as pov_render
    from phongref.compare.povray import compare_povray

    real = pov_render.scene_to_pov
    monkeypatch.setattr(pov_render, "scene_to_pov", lambda scene: edit(real(scene)))
    return compare_povray(name, setups.load(name).with_render(**render))


@needs_povray
@pytest.mark.parametrize("name, edit, what", [
    ("phong", lambda t: t.replace("diffuse 0.45 ", "diffuse 0.4505 "), "kd 0.1 % too large"),
    ("multiple_lights", lambda t: t.replace("color rgb <1.0, 0.1, 0.1>", "color rgb <1.002, 0.1, 0.1>"),
     "a light 0.2 % too bright"),
    ("blinn", lambda t: t.replace("roughness 1/80.0", "roughness 1/81.0"), "n off by one"),
    ("shadows", lambda t: t.replace("} }\n// objects[1]", "} no_shadow }\n// objects[1]"),
     "the ball casts no shadow"),
    ("texture_checkerboard", lambda t: t.replace("scale <1/16.0, 1/8.0, 1>", "scale <1/16.0, 1/9.0, 1>"),
     "a checkerboard of the wrong scale"),
])
def test_a_wrong_mapping_fails(monkeypatch, name, edit, what):
    from phongref.povray import scene_to_pov as export

    assert edit(export(setups.load(name))) != export(setups.load(name)), "the edit must change the file"
    c = _compare_with_edited_export(monkeypatch, name, edit, width=48, height=36, spp=1)
    assert not c.passed, what


# ------------------------------------------------------------------ running POV-Ray


def _leftovers() -> set[str]:
    return {p.name for p in Path(tempfile.gettempdir()).glob("phongref-povray-*")}


@needs_povray
def test_render_leaves_no_files_behind():
    before = _leftovers()
    image = render_povray(setups.load("phong").with_render(width=48, height=36, spp=4))
    assert image.shape == (36, 48, 3) and image.dtype == np.float32
    assert _leftovers() == before


def test_missing_povray_is_one_clear_error(monkeypatch, tmp_path):
    monkeypatch.setenv("PHONGREF_POVRAY", str(tmp_path / "no-such-povray"))
    with pytest.raises(RenderError, match="no such program"):
        render_povray(setups.load("phong"))


def test_a_failing_povray_is_reported_with_its_messages(monkeypatch, tmp_path):
    fake = tmp_path / "povray"
    fake.write_text("#!/bin/sh\necho 'Parse Error: something broke' >&2\nexit 3\n")
    fake.chmod(0o755)
    monkeypatch.setenv("PHONGREF_POVRAY", str(fake))
    before = _leftovers()
    with pytest.raises(RenderError, match=r"POV-Ray failed \(exit 3\): Parse Error: something broke"):
        render_povray(setups.load("phong").with_render(width=48, height=36))
    assert _leftovers() == before


def test_compare_without_povray_is_skipped_with_exit_2(monkeypatch, tmp_path, capsys):
    monkeypatch.setenv("PHONGREF_POVRAY", str(tmp_path / "no-such-povray"))
    assert cli.main(["compare", "--against", "povray", "phong"]) == 2
    err = capsys.readouterr().err
    assert "cannot compare against POV-Ray here" in err and len(err.strip().splitlines()) == 1


def test_report_column_says_povray_is_missing(monkeypatch, tmp_path):
    from phongref.report.povray_column import povray_cell, povray_status

    monkeypatch.setenv("PHONGREF_POVRAY", str(tmp_path / "no-such-povray"))
    status = povray_status()
    assert not status["available"] and "POV-Ray column is left empty" in status["note"]
    assert povray_cell(tmp_path, "x", "00-phong", "phong", setups.load("phong"), False) is None


@needs_povray
def test_report_cell_shows_the_render_or_the_reason(tmp_path):
    from phongref.report.povray_column import povray_cell

    cell = povray_cell(tmp_path, "run/setups/00-phong", "00-phong", "phong",
                       setups.load("phong").with_render(width=48, height=36), True)
    assert cell["status"] == "compared" and cell["passed"] and (tmp_path / "00-phong-povray.png").is_file()
    cell = povray_cell(tmp_path, "run/setups/01-depth_cue", "01-depth_cue", "depth_cue",
                       setups.load("depth_cue"), True)
    assert cell["status"] == "refused" and cell["key"] == "depth_cue" and "exponential" in cell["reason"]


@needs_povray
def test_cli_compare_against_povray(capsys):
    assert cli.main(["compare", "--against", "povray", "phong", "shadows", "--width", "48",
                     "--height", "36"]) == 0
    out = capsys.readouterr().out
    assert "2 passed, 0 failed (against povray)" in out
    # A setup POV-Ray cannot render is an error where it is named (exit 2, one line naming the key)...
    assert cli.main(["compare", "--against", "povray", "depth_cue"]) == 2
    assert "depth_cue.toml: depth_cue: POV-Ray 3.7 cannot render" in capsys.readouterr().err


def test_refusals_do_not_need_povray(monkeypatch, tmp_path):
    monkeypatch.setenv("PHONGREF_POVRAY", str(tmp_path / "no-such-povray"))
    with pytest.raises(SceneError, match="depth_cue"):
        check_exportable(setups.load("depth_cue"))
    assert os.environ["PHONGREF_POVRAY"]


@needs_povray
@pytest.mark.parametrize("name, material, change", [
    ("phong", "plastic", {"Os": (0.5, 0.5, 0.5)}),        # a grey Os: POV's phong ks·0.5
    ("blinn", "plastic", {"Os": (0.25, 0.25, 0.25)}),     # and its specular
    ("emissive", "glow_red", {"Od": (0.5, 0.8, 1.0)}),    # emission rgb ki/Od: POV multiplies by Od
])
def test_grey_highlights_and_emission_under_a_pigment_map_exactly(name, material, change):
    import dataclasses

    from phongref.compare.povray import compare_povray

    scene = setups.load(name)
    mat = dataclasses.replace(scene.materials[material], **change)
    scene = dataclasses.replace(scene, materials={**scene.materials, material: mat})
    assert refusals(scene) == []
    c = compare_povray(name, scene.with_render(width=48, height=36, spp=1))
    assert c.passed and c.unexplained == 0, [x.describe() for x in c.failures]
