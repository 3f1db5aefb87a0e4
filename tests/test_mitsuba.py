"""Mitsuba against native: every setup, every available variant, to float32 precision."""

import os
import subprocess
import sys
import textwrap
import warnings

import numpy as np
import pytest
from oracle import pixel_ray, shade_ray, tilted_light_centre, tilted_light_scene

from phongref import parse_scene, setups
from phongref.mitsuba import variant as mv
from phongref.native import render

VARIANTS = [mv.FAST_VARIANT, mv.FALLBACK_VARIANT]


def available(variant):
    if variant == mv.FAST_VARIANT and mv.probe_variant(variant) is not None:
        pytest.skip(f"{variant} cannot render here: {mv.probe_variant(variant)}")
    return variant


def max_rel_error(a, b):
    return float(np.abs(a - b).max() / max(float(a.max()), 1e-12))


@pytest.mark.parametrize("spp", [1, 4])
@pytest.mark.parametrize("variant", VARIANTS)
@pytest.mark.parametrize("name", setups.names())
def test_native_equals_mitsuba(name, variant, spp):
    from phongref.mitsuba import render_mitsuba


    scene = setups.load(name).with_render(spp=spp)  # the setups' own 128×96 or 128×128
    native = render(scene)
    mitsuba = render_mitsuba(scene, variant=available(variant))
    assert mitsuba.shape == native.shape == (scene.render.height, scene.render.width, 3)
    # Two black images would agree too: every setup lights a good share of its pixels.
    assert native.max() > 0.3 and (native.max(axis=-1) > 0).mean() > 0.25
    err = max_rel_error(native, mitsuba)
    if err <= 1e-5:
        return
    # At 1 spp a pixel is one sample: one on a silhouette, a shadow edge or a mesh's edge
    # is ill-conditioned (docs/design.md, "Label-aware comparison"). Then the label-aware
    # comparison must pass, and the plain images must still agree to its edge tolerance.
    from phongref.compare import compare_samples
    from phongref.mitsuba.render import render_mitsuba_samples
    from phongref.native import render_samples

    c = compare_samples(name, render_samples(scene), render_mitsuba_samples(scene, variant=variant),
                        scene=scene)
    assert c.passed, f"{name} {variant} spp={spp}: " + "; ".join(x.describe() for x in c.failures)
    if c.flips.count:  # a sample whose labels differ (a Whitted path through glass) may differ a lot
        return
    assert err <= 1e-3, f"{name} {variant} spp={spp}: max |native - mitsuba| = {err:.3e} of the maximum"


def test_xml_export_renders_like_the_dict(tmp_path):
    import mitsuba as mi

    from phongref.mitsuba import render_mitsuba, set_variant
    from phongref.mitsuba.translate import translate
    from phongref.mitsuba.xml import write_xml

    for name in ("multiple_lights", "depth_cue", "shadows", "blinn"):
        scene = setups.load(name).with_render(width=40, height=30, spp=4)
        path = tmp_path / f"{name}.xml"
        write_xml(path, translate(scene))
        variant = set_variant(None)
        loaded = np.array(mi.render(mi.load_file(str(path)), spp=4, seed=0))
        assert loaded.max() > 0.5, f"{name}: the scene loaded from XML renders black"
        if variant == mv.FAST_VARIANT:  # bit for bit
            np.testing.assert_array_equal(loaded, render_mitsuba(scene))
        else:  # scalar_rgb's XML loader rounds a rectangle's transform 1 ulp apart
            np.testing.assert_allclose(loaded, render_mitsuba(scene), rtol=1e-6, atol=1e-7)


def test_stored_references_are_up_to_date():
    from phongref import references

    stale = [s for s in references.check() if not s.ok]
    assert not stale, ("out of date (run 'phongref references --update'): "
                       + ", ".join(f"{s.name} (scene {s.scene}, image {s.image})" for s in stale))


def test_reference_check_notices_a_change(tmp_path):
    from phongref import references

    references.update(["phong"], root=tmp_path)
    assert all(s.ok for s in references.check(["phong"], root=tmp_path))
    xml = references.scene_path("phong", tmp_path)
    xml.write_text(xml.read_text().replace('name="ks" value="0.5"', 'name="ks" value="0.4"'))
    from phongref.image import read_exr, write_exr

    img = references.image_path("phong", tmp_path)
    write_exr(img, read_exr(img) * 1.001)
    (status,) = references.check(["phong"], root=tmp_path)
    assert status.scene == "differs" and status.image == "differs"
    (rewritten,) = references.update(["phong"], root=tmp_path)
    assert not rewritten.ok
    assert all(s.ok for s in references.check(["phong"], root=tmp_path))


# --- variant choice ----------------------------------------------------------

PROBE_CHILD = textwrap.dedent("""
    import warnings, numpy as np
    from phongref import setups
    from phongref.mitsuba.variant import choose_variant
    from phongref.mitsuba import render_mitsuba
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        choice = choose_variant()
    img = render_mitsuba(setups.load("diffuse").with_render(width=8, height=8, spp=1))
    print("CHOSEN", choice.name, len(caught), float(img.max()) > 0)
    for w in caught:
        print("WARNING", w.message)
""")


def run_child(tmp_path, **env):
    full = os.environ.copy()
    full.pop(mv.ENV_VARIANT, None)
    full.update(env, XDG_CACHE_HOME=str(tmp_path / "cache"))
    return subprocess.run([sys.executable, "-c", PROBE_CHILD], capture_output=True, text=True,
                          env=full, timeout=600)


def test_broken_llvm_falls_back_to_scalar(tmp_path):
    bogus = tmp_path / "libLLVM.so"
    bogus.write_text("this is not a shared library\n")
    proc = run_child(tmp_path, DRJIT_LIBLLVM_PATH=str(bogus))
    assert proc.returncode == 0, proc.stderr
    assert "CHOSEN scalar_rgb 1 True" in proc.stdout
    warning = [ln for ln in proc.stdout.splitlines() if ln.startswith("WARNING")]
    assert len(warning) == 1 and "libLLVM >= 19" in warning[0]
    assert "jit_find_library" not in proc.stderr  # drjit's own complaint is not repeated


def test_cli_fallback_says_it_once(tmp_path):
    bogus = tmp_path / "libLLVM.so"
    bogus.write_text("not a library\n")
    env = dict(os.environ, DRJIT_LIBLLVM_PATH=str(bogus), XDG_CACHE_HOME=str(tmp_path / "cache"))
    env.pop(mv.ENV_VARIANT, None)
    proc = subprocess.run([sys.executable, "-m", "phongref.cli", "render", "diffuse", "--renderer", "mitsuba",
                           "--width", "16", "--height", "16", "-o", str(tmp_path / "d.exr")],
                          capture_output=True, text=True, env=env, timeout=600)
    assert proc.returncode == 0, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("phongref: warning: Mitsuba: using scalar_rgb"), lines


LLVM15 = "/usr/lib/x86_64-linux-gnu/libLLVM-15.so.1"


@pytest.mark.skipif(not os.path.exists(LLVM15), reason="no libLLVM 15 on this machine")
def test_llvm15_abort_does_not_reach_the_caller(tmp_path):
    """With LLVM 15 drjit may abort the process on AVX-512; only the probe may die."""
    proc = run_child(tmp_path, DRJIT_LIBLLVM_PATH=LLVM15)
    assert proc.returncode == 0, proc.stderr
    assert "CHOSEN" in proc.stdout and " True" in proc.stdout


def test_in_process_fallback_survives(tmp_path, monkeypatch):
    monkeypatch.setenv("DRJIT_LIBLLVM_PATH", str(tmp_path / "missing.so"))
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    monkeypatch.delenv(mv.ENV_VARIANT, raising=False)
    mv.probe_variant.cache_clear()
    mv.choose_variant.cache_clear()
    try:
        with pytest.warns(mv.MitsubaFallbackWarning, match="scalar_rgb"):
            choice = mv.choose_variant()
        assert choice.name == "scalar_rgb" and choice.refused
    finally:
        mv.probe_variant.cache_clear()
        mv.choose_variant.cache_clear()


def test_forced_variant(monkeypatch):
    from phongref.errors import RenderError

    mv.choose_variant.cache_clear()
    try:
        monkeypatch.setenv(mv.ENV_VARIANT, "scalar_rgb")
        with warnings.catch_warnings():
            warnings.simplefilter("error")
            assert mv.choose_variant() == mv.VariantChoice("scalar_rgb", forced=True)
        mv.choose_variant.cache_clear()
        monkeypatch.setenv(mv.ENV_VARIANT, "cuda_ad_rgb")
        with pytest.raises(RenderError, match="must be one of"):
            mv.choose_variant()
    finally:
        mv.choose_variant.cache_clear()


def doctor_lines(capsys):
    from phongref.cli import main

    mv.probe_variant.cache_clear()  # probe again, under this environment
    try:
        assert main(["doctor"]) == 0
    finally:
        mv.probe_variant.cache_clear()
    return capsys.readouterr().out.splitlines()


def test_doctor_reports_a_refused_llvm(tmp_path, monkeypatch, capsys):
    bogus = tmp_path / "libLLVM.so"
    bogus.write_text("this is not a shared library\n")
    monkeypatch.setenv("DRJIT_LIBLLVM_PATH", str(bogus))
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "cache"))
    monkeypatch.delenv(mv.ENV_VARIANT, raising=False)
    lines = doctor_lines(capsys)
    assert f"libLLVM       {bogus}" in lines and f"DRJIT_LIBLLVM_PATH={bogus}" in lines
    (fast,) = [ln for ln in lines if ln.startswith(mv.FAST_VARIANT)]
    assert fast.split(None, 1)[1].startswith("refused: the llvm_ad_rgb probe"), fast
    assert "variant       scalar_rgb" in lines
    assert any(ln.startswith("hint") and "libllvm19" in ln for ln in lines)
    assert not any("(forced)" in ln for ln in lines)


def test_doctor_reports_a_forced_variant(monkeypatch, capsys):
    monkeypatch.setenv(mv.ENV_VARIANT, "scalar_rgb")
    lines = doctor_lines(capsys)
    assert f"{mv.ENV_VARIANT}=scalar_rgb (forced)" in lines
    assert "variant       scalar_rgb" in lines
    # Forced, not refused: no advice to install a libLLVM unless the probe failed.
    fast = next(ln for ln in lines if ln.startswith(mv.FAST_VARIANT))
    assert any(ln.startswith("hint") for ln in lines) == ("refused" in fast)


# --- cross-checks against Mitsuba's own plugins only -------------------------

def builtin_sensor(scene):
    import mitsuba as mi

    r, cam = scene.render, scene.camera
    return {
        "type": "perspective", "fov": cam.fov, "fov_axis": "x",
        "to_world": mi.ScalarTransform4f().look_at(origin=cam.origin, target=cam.target, up=cam.up),
        "film": {"type": "hdrfilm", "width": r.width, "height": r.height, "rfilter": {"type": "box"},
                 "component_format": "float32", "pixel_format": "rgb"},
        "sampler": {"type": "stratified", "sample_count": r.spp, "jitter": False},
    }


def render_builtin(scene, plugins_of, **extra):
    """Render a scene of spheres with Mitsuba's built-in `direct` integrator only.

    ``plugins_of(sphere)`` gives each sphere's bsdf / emitter; ``extra`` adds
    top-level objects (an emitter).
    """
    import mitsuba as mi

    shapes = {f"s{i}": {"type": "sphere", "center": list(o.center), "radius": o.radius, **plugins_of(o)}
              for i, o in enumerate(scene.objects)}
    ms = mi.load_dict({"type": "scene", "integrator": {"type": "direct"}, "sensor": builtin_sensor(scene),
                       **extra, **shapes})
    return np.array(mi.render(ms, spp=scene.render.spp, seed=0))


def single_light_scene(light):
    # Mitsuba's direct integrator always casts shadow rays: so does this scene.
    return parse_scene({
        "render": {"width": 64, "height": 48, "spp": 4, "shadows": True},
        "camera": {"origin": [0.5, 1.0, 5.0], "target": [0.0, 0.0, 0.0], "up": [0.0, 1.0, 0.0], "fov": 40.0},
        "lights": [light],
        "materials": {"m": {"kd": 0.7, "Od": [0.9, 0.6, 0.3]}},
        "objects": [{"type": "sphere", "center": [0.0, 0.0, 0.0], "radius": 1.0, "material": "m"},
                    {"type": "sphere", "center": [1.6, 0.3, -1.0], "radius": 0.6, "material": "m"}],
    }, "<cross-check>")


@pytest.mark.parametrize("variant", VARIANTS)
@pytest.mark.parametrize("kind", ["point", "directional"])
def test_builtin_diffuse_and_direct(variant, kind):
    """Built-in diffuse (ρ/π·cos) under a light of π·Ip equals native Ip·kd·Od·(N·L)."""

    from phongref.mitsuba import set_variant

    set_variant(available(variant))
    if kind == "point":
        light = {"type": "point", "position": [-2.0, 3.0, 4.0], "intensity": [20.0, 30.0, 40.0],
                 "attenuation": "inverse_square"}
        emitter = {"type": "point", "position": light["position"],
                   "intensity": {"type": "rgb", "value": list(np.pi * np.array(light["intensity"]))}}
    else:
        light = {"type": "directional", "direction": [1.0, -1.0, -2.0], "intensity": [0.5, 0.8, 1.0]}
        emitter = {"type": "directional", "direction": light["direction"],
                   "irradiance": {"type": "rgb", "value": list(np.pi * np.array(light["intensity"]))}}
    scene = single_light_scene(light)
    mat = scene.materials["m"]
    reflectance = {"type": "rgb", "value": list(mat.kd * np.array(mat.Od))}
    mitsuba = render_builtin(scene, lambda o: {"bsdf": {"type": "diffuse", "reflectance": reflectance}},
                             light=emitter)
    native = render(scene)
    assert native.max() > 0.1
    assert max_rel_error(native, mitsuba) <= 1e-5


@pytest.mark.parametrize("variant", VARIANTS)
def test_builtin_area_emission(variant):
    """Emission ki through Mitsuba's own area emitters equals the native emissive setup."""

    from phongref.mitsuba import set_variant

    set_variant(available(variant))
    scene = setups.load("emissive").with_render(width=64, height=48, spp=4)
    black = {"type": "diffuse", "reflectance": {"type": "rgb", "value": [0.0, 0.0, 0.0]}}
    mitsuba = render_builtin(scene, lambda o: {
        "bsdf": black,
        "emitter": {"type": "area", "radiance": {"type": "rgb", "value": list(scene.materials[o.material].ki)}}})
    native = render(scene)
    assert native.max() > 0.5
    assert max_rel_error(native, mitsuba) <= 1e-5


@pytest.mark.parametrize("variant", VARIANTS)
def test_rectangles_are_two_sided_in_both(variant):
    """A rectangle whose normal faces away from the eye is lit like one facing it."""
    from phongref.mitsuba import render_mitsuba

    def scene(angle):
        return parse_scene({
            "render": {"width": 48, "height": 36, "spp": 4},
            "camera": {"origin": [0.0, 0.5, 4.0], "target": [0.0, 0.0, 0.0], "up": [0.0, 1.0, 0.0], "fov": 50.0},
            "ambient": [0.1, 0.1, 0.1],
            "lights": [{"type": "point", "position": [1.0, 1.0, 3.0], "intensity": [4.0, 4.0, 4.0],
                        "attenuation": "inverse_square"}],
            "materials": {"m": {"ka": 1.0, "kd": 0.6, "ks": 0.4, "n": 15.0}},
            "objects": [{"type": "rectangle", "material": "m",
                         "transform": [{"rotate": [0.0, 1.0, 0.0], "angle": angle}]}],
        })

    front, back = scene(0.0), scene(180.0)
    native_front = render(front)
    assert native_front.max() > 0.3
    np.testing.assert_allclose(render(back), native_front, rtol=1e-5, atol=1e-6)
    assert max_rel_error(native_front, render_mitsuba(back, variant=available(variant))) <= 1e-5


@pytest.mark.parametrize("variant", VARIANTS)
@pytest.mark.parametrize("lobe", ["blinn", "phong"])
def test_mitsuba_blinn_uses_the_halfway_vector(lobe, variant):
    """Mitsuba's classic_phong at a pixel where N·H = cos 30° but R·V = cos 60°."""
    from phongref.mitsuba import render_mitsuba

    scene = parse_scene(tilted_light_scene(lobe, 60.0), f"<tilted light, {lobe}>")
    got = render_mitsuba(scene, variant=available(variant))[4, 4].astype(np.float64)
    np.testing.assert_allclose(got, tilted_light_centre(lobe, 60.0), rtol=1e-5)


def test_uv_matches_mitsuba():
    """The hit buffer's uv follows Mitsuba's parameterisation of spheres and rectangles."""
    import mitsuba as mi

    from phongref.mitsuba import load_mitsuba_scene
    from phongref.native.camera import primary_rays
    from phongref.native.shapes import Geometry

    scene = parse_scene({
        "render": {"width": 24, "height": 18},
        "camera": {"origin": [0.3, 2.0, 5.0], "target": [0.0, 0.0, 0.0], "up": [0.0, 1.0, 0.0], "fov": 60.0},
        "materials": {"m": {"kd": 1.0}},
        "objects": [{"type": "sphere", "center": [0.2, 0.1, -0.3], "radius": 0.9, "material": "m"},
                    {"type": "rectangle", "material": "m",
                     "transform": [{"scale": [3.0, 2.0, 1.0]}, {"rotate": [1.0, 0.0, 0.0], "angle": -80.0},
                                   {"translate": [0.0, -1.0, 0.0]}]}],
    })
    origin, d = primary_rays(scene.camera, 24, 18, 1)
    idx, hits = Geometry(scene).trace(origin, d, want_uv=True)
    assert idx.size > 100 and set(np.unique(hits.obj)) == {0, 1}
    ms = load_mitsuba_scene(scene, "scalar_rgb")
    for k in range(0, idx.size, 7):
        ray = mi.Ray3f(mi.Point3f(*map(float, origin)), mi.Vector3f(*map(float, d[idx[k]])))
        si = ms.ray_intersect(ray)
        assert si.is_valid()
        np.testing.assert_allclose([si.uv.x, si.uv.y], hits.uv[k], atol=2e-5, err_msg=f"ray {idx[k]}")
        np.testing.assert_allclose(si.t, hits.t[k], rtol=1e-5)


def test_random_scenes_agree():
    """Hypothesis draws materials and lights; both renderers must still agree."""
    from hypothesis import given, settings
    from hypothesis import strategies as st

    from phongref.mitsuba import render_mitsuba

    unit = st.floats(0.0, 1.0)
    rgb = st.tuples(unit, unit, unit).map(list)
    light = st.one_of(
        st.fixed_dictionaries({"type": st.just("point"), "intensity": rgb,
                               "position": st.tuples(st.floats(-4, 4), st.floats(0.5, 4), st.floats(1.5, 5)).map(list),
                               "attenuation": st.one_of(st.just("none"), st.just("inverse_square"),
                                                        st.tuples(st.floats(0.1, 2), unit, unit).map(list))}),
        st.fixed_dictionaries({"type": st.just("directional"), "intensity": rgb,
                               "direction": st.tuples(st.floats(-1, 1), st.floats(-1, -0.2), st.floats(-1, 1)).map(list)}))
    some = st.floats(0.1, 1.0)  # ambient light always reaches the eye
    material = st.fixed_dictionaries({"ki": rgb, "ka": some, "kd": unit, "ks": unit, "n": st.floats(1.0, 100.0),
                                      "Od": st.tuples(some, some, some).map(list), "Os": rgb,
                                      "lobe": st.sampled_from(["phong", "blinn"])})

    @settings(max_examples=30, deadline=None, derandomize=True, database=None)
    @given(st.lists(light, min_size=1, max_size=3), material, material)
    def check(lights, m1, m2):
        scene = parse_scene({
            "render": {"width": 40, "height": 30, "spp": 1},
            "camera": {"origin": [0.0, 1.0, 5.0], "target": [0.0, 0.0, 0.0], "up": [0.0, 1.0, 0.0], "fov": 45.0},
            "ambient": [0.3, 0.3, 0.3], "lights": lights, "materials": {"a": m1, "b": m2},
            "objects": [{"type": "sphere", "center": [0.0, 0.0, 0.0], "radius": 1.0, "material": "a"},
                        {"type": "rectangle", "material": "b",
                         "transform": [{"scale": 4.0}, {"rotate": [1.0, 0.0, 0.0], "angle": -90.0},
                                       {"translate": [0.0, -1.0, 0.0]}]}],
        })
        native, mitsuba = render(scene), render_mitsuba(scene)
        # ka, Od >= 0.1 under ambient 0.3: every pixel on the sphere is lit, so
        # neither image can be black; its centre pixel has the oracle's value.
        expected = np.array(shade_ray(scene, *pixel_ray(scene, 15.5, 20.5)))
        assert expected.min() >= 0.3 * 0.1 * 0.1 * (1 - 1e-9)
        atol = 1e-5 * max(float(native.max()), 1e-3)
        np.testing.assert_allclose(native[15, 20], expected, rtol=2e-5, atol=atol)
        np.testing.assert_allclose(mitsuba[15, 20], expected, rtol=2e-5, atol=atol)
        # At 1 spp a sample on a silhouette or shadow edge is a pixel: judge it label-aware.
        from phongref.compare import compare_samples
        from phongref.mitsuba.render import render_mitsuba_samples
        from phongref.native import render_samples

        c = compare_samples("random", render_samples(scene), render_mitsuba_samples(scene))
        assert c.passed, [x.describe() for x in c.failures]

    check()
