"""Each term of the model as its own image: closed forms, sums, and the two renderers term by term."""

import json
import math

import numpy as np
import pytest
import tomllib

from phongref import parse_scene, setups
from phongref.cli import main
from phongref.mitsuba.render import render_mitsuba, render_mitsuba_terms
from phongref.native import render, render_terms
from phongref.native.terms import sum_terms, term_names

ALL = setups.names()


def _scene(text: str):
    return parse_scene(tomllib.loads(text), "<terms>")


# A plane facing the camera (z = 0), a directional light from the upper right and front.
PLANE = """
ambient = [0.2, 0.2, 0.2]
[render]
width = 33
height = 25
[camera]
origin = [0.0, 0.0, 4.0]
target = [0.0, 0.0, 0.0]
up = [0.0, 1.0, 0.0]
fov = 30.0
[[lights]]
type = "directional"
direction = [-0.3, -0.4, -1.0]
intensity = [1.0, 0.9, 0.8]
[materials.m]
ki = [0.05, 0.0, 0.0]
ka = 0.5
kd = 0.6
ks = 0.3
n = 10.0
Od = [0.9, 0.5, 0.2]
[[objects]]
type = "rectangle"
material = "m"
transform = [ { scale = 10.0 } ]
"""


@pytest.mark.parametrize("renderer", ["native", "mitsuba"])
def test_the_terms_of_a_plane_are_their_closed_forms(renderer):
    s = _scene(PLANE)
    terms = render_terms(s) if renderer == "native" else render_mitsuba_terms(s)[1]
    assert list(terms) == ["emission", "ambient", "diffuse_0", "specular_0", "background"]
    Od, Ip = np.array([0.9, 0.5, 0.2]), np.array([1.0, 0.9, 0.8])
    L = -np.array([-0.3, -0.4, -1.0]) / math.sqrt(0.09 + 0.16 + 1.0)
    centre = (12, 16)  # the pixel whose centre ray runs along the axis: V = (0, 0, 1)
    np.testing.assert_allclose(terms["emission"][centre], [0.05, 0.0, 0.0], atol=1e-7)
    np.testing.assert_allclose(terms["ambient"][centre], 0.2 * 0.5 * Od, rtol=1e-6)
    np.testing.assert_allclose(terms["diffuse_0"][centre], 0.6 * Od * Ip * L[2], rtol=1e-6)
    R = np.array([-L[0], -L[1], L[2]])  # L mirrored about N = +z
    V = np.array([0.0, 0.0, 1.0])
    np.testing.assert_allclose(terms["specular_0"][centre], 0.3 * Ip * np.dot(R, V) ** 10, rtol=2e-5)
    assert np.all(terms["background"] == 0)  # the plane fills the view


def test_a_shadowed_light_gives_no_diffuse_or_specular_term_there():
    s = setups.load("shadows").with_render(width=48, height=36)
    terms, image = render_terms(s), render(s)
    # Somewhere the first light is blocked but the surface faces it; there its terms are 0.
    assert (terms["diffuse_0"].max(axis=-1) == 0).any() and (terms["diffuse_0"].max() > 0)
    np.testing.assert_allclose(sum_terms(terms), image, atol=1e-6 * image.max())


MIRROR = """
[render]
width = 16
height = 12
integrator = "whitted"
background = [0.2, 0.4, 0.6]
[camera]
origin = [0.0, 0.0, 4.0]
target = [0.0, 0.0, 0.0]
up = [0.0, 1.0, 0.0]
fov = 20.0
[materials.m]
kd = 0.0
ka = 0.0
kr = 0.25
kt = 0.5
[[objects]]
type = "rectangle"
material = "m"
transform = [ { scale = 0.5 } ]
"""


@pytest.mark.parametrize("renderer", ["native", "mitsuba"])
def test_whitted_terms_are_the_weighted_background_through_a_thin_sheet(renderer):
    # A sheet that only reflects (0.25) and transmits (0.5) under no light: its reflected and
    # transmitted rays see the background, so the terms are 0.25·B and 0.5·B on it, B off it.
    s = _scene(MIRROR)
    terms = render_terms(s) if renderer == "native" else render_mitsuba_terms(s)[1]
    B = np.array([0.2, 0.4, 0.6])
    on = terms["background"].max(axis=-1) == 0
    assert 0 < on.sum() < on.size
    np.testing.assert_allclose(terms["reflected"][on], np.broadcast_to(0.25 * B, (on.sum(), 3)), rtol=1e-6)
    np.testing.assert_allclose(terms["transmitted"][on], np.broadcast_to(0.5 * B, (on.sum(), 3)), rtol=1e-6)
    np.testing.assert_allclose(terms["background"][~on], np.broadcast_to(B, ((~on).sum(), 3)), rtol=1e-6)


@pytest.mark.parametrize("name", ALL)
def test_the_native_terms_sum_to_the_render(name):
    s = setups.load(name).with_render(width=24, height=18)
    terms, image = render_terms(s), render(s)
    assert list(terms) == term_names(s)
    assert np.abs(sum_terms(terms) - image).max() <= 1e-6 * max(image.max(), 1e-12)


@pytest.mark.parametrize("name", ALL)
def test_the_mitsuba_terms_sum_to_its_render(name):
    s = setups.load(name).with_render(width=24, height=18)
    image, terms = render_mitsuba_terms(s)
    assert np.abs(sum_terms(terms) - image).max() <= 1e-6 * max(image.max(), 1e-12)
    # The AOVs change nothing of the render itself but the last bit (the film's accumulation
    # and the kernel's fused operations differ with more channels: up to 1.2e-7 measured).
    assert np.abs(image - render_mitsuba(s)).max() <= 1e-6 * max(image.max(), 1e-12)


@pytest.mark.parametrize("name", ["multiple_lights", "shadows", "depth_cue", "emissive", "blinn",
                                  "mesh_sphere_8x6_flat", "mesh_sphere_8x6_gouraud", "whitted_1980"])
def test_native_and_mitsuba_agree_term_by_term(name):
    s = setups.load(name).with_render(width=40, height=30)
    native, (image, other) = render_terms(s), render_mitsuba_terms(s)
    for term in native:
        worst = float(np.abs(native[term] - other[term]).max())
        assert worst <= 1e-5 * image.max(), f"{name}: {term} differs by {worst:.2e}"


def test_a_wrong_term_is_caught():
    # The comparison term by term is not vacuous: a light 1 % too bright shows in its terms only.
    s = setups.load("multiple_lights").with_render(width=40, height=30)
    brighter = s.with_render()
    import dataclasses

    lights = list(brighter.lights)
    lights[1] = dataclasses.replace(lights[1], intensity=tuple(1.01 * c for c in lights[1].intensity))
    brighter = dataclasses.replace(brighter, lights=tuple(lights))
    a, b = render_terms(s), render_terms(brighter)
    moved = [t for t in a if np.abs(a[t] - b[t]).max() > 1e-4]
    assert moved == ["diffuse_1", "specular_1"]


def test_the_render_terms_command(tmp_path, capsys):
    out = tmp_path / "terms"
    assert main(["render", "shadows", "--terms", "-o", str(out), "--width", "32", "--height", "24"]) == 0
    summary = json.loads((out / "terms.json").read_text())
    names = [t["name"] for t in summary["terms"]]
    assert names == ["emission", "ambient", "diffuse_0", "specular_0", "diffuse_1", "specular_1", "background"]
    assert summary["sum_max_rel"] <= 1e-6
    for name in names + ["render"]:
        assert (out / f"{name}.exr").is_file() and (out / f"{name}.png").is_file()
    assert "sum to the render" in capsys.readouterr().out
    assert main(["render", "shadows", "--terms", "-o", str(tmp_path / "x.png")]) == 2
    assert "names a directory" in capsys.readouterr().err
    assert main(["render", "--all", "--terms", "-o", str(tmp_path / "all")]) == 2
    # A second scene into the same folder replaces it whole: no stale term of the first stays.
    assert main(["render", "phong", "--terms", "-o", str(out), "--width", "16", "--height", "12"]) == 0
    assert not (out / "diffuse_1.exr").exists()
    assert json.loads((out / "terms.json").read_text())["scene"] == "phong"
    assert [p.name for p in tmp_path.iterdir() if p.name.startswith(".")] == []  # no temporary left
    # A folder phongref did not write is refused before anything renders.
    foreign = tmp_path / "mine"
    foreign.mkdir()
    (foreign / "notes.txt").write_text("keep me")
    capsys.readouterr()
    assert main(["render", "phong", "--terms", "-o", str(foreign)]) == 2
    assert "did not write" in capsys.readouterr().err and (foreign / "notes.txt").read_text() == "keep me"


def test_an_interrupted_terms_write_keeps_the_previous_folder(tmp_path, monkeypatch):
    from phongref import terms_output

    out = tmp_path / "t"
    assert main(["render", "shadows", "--terms", "-o", str(out), "--width", "16", "--height", "12"]) == 0
    before = sorted(p.name for p in out.iterdir())
    calls = []

    def interrupted(path, image, encoding="srgb"):
        calls.append(path)
        if len(calls) == 3:
            raise KeyboardInterrupt

    monkeypatch.setattr(terms_output, "write_png", interrupted)
    assert main(["render", "phong", "--terms", "-o", str(out), "--width", "16", "--height", "12"]) == 130
    assert sorted(p.name for p in out.iterdir()) == before
    assert json.loads((out / "terms.json").read_text())["scene"] == "shadows"
    assert [p.name for p in tmp_path.iterdir()] == ["t"]


@pytest.mark.parametrize("name", ["whitted_1980", "mesh_sphere_8x6_gouraud", "depth_cue"])
def test_terms_in_mitsubas_scalar_variant(name):
    s = setups.load(name).with_render(width=12, height=9, spp=1)
    image, other = render_mitsuba_terms(s, variant="scalar_rgb")
    native = render_terms(s)
    assert np.abs(sum_terms(other) - image).max() <= 1e-6 * image.max()
    for term in native:
        assert np.abs(native[term] - other[term]).max() <= 1e-5 * image.max(), term


def test_each_report_row_has_its_strip_of_terms(tmp_path):
    from phongref.report.report import build_report

    page, passed = build_report(tmp_path / "rep", ["multiple_lights", "emissive"], galleries=False,
                                problems_page=False)
    html = page.read_text(encoding="utf-8")
    assert passed
    for label in ("ambient", "diffuse, light 0", "specular, light 2"):
        assert f"{label}<br>" in html
    assert "emission; background." in html  # zero in both: multiple_lights has no emitter, no sky
    assert 'class="term worst"' not in html  # every term within rounding: none outlined
    pngs = list((tmp_path / "rep").rglob("*-term-*-mitsuba.png"))
    assert len(pngs) == len(list((tmp_path / "rep").rglob("*-term-*-native.png"))) >= 8
