"""Whitted ray tracing (1980): the optics against closed forms, and native against Mitsuba."""

import dataclasses
import math
import warnings

import numpy as np
import pytest
import tomllib

from phongref import SceneError, models, parse_scene, setups
from phongref.compare import compare_samples
from phongref.errors import SceneWarning
from phongref.mitsuba.render import render_mitsuba_samples
from phongref.native import render, render_samples

WHITTED = [n for n in setups.names() if n.startswith("whitted_")]


def test_snell_and_the_critical_angle():
    eta = 1 / 1.5
    for deg in (0.0, 10.0, 30.0, 60.0, 89.0):
        th = math.radians(deg)
        d = np.array([math.sin(th), -math.cos(th), 0.0])
        T, tir = models.refract(d, [0.0, 1.0, 0.0], eta)
        assert not tir
        assert math.hypot(*T) == pytest.approx(1.0, abs=1e-12)
        assert T[0] == pytest.approx(eta * math.sin(th), abs=1e-12)  # sin θt = η sin θi
        assert T[1] < 0
    critical = math.asin(1 / 1.5)  # leaving the glass
    for deg, expected in ((math.degrees(critical) - 0.01, False), (math.degrees(critical) + 0.01, True)):
        th = math.radians(deg)
        _, tir = models.refract([math.sin(th), -math.cos(th), 0.0], [0.0, 1.0, 0.0], 1.5)
        assert bool(tir) is expected


def test_fresnel_closed_forms():
    for n in (1.33, 1.5, 2.42):
        assert models.fresnel_dielectric(1.0, 1 / n) == pytest.approx(((n - 1) / (n + 1)) ** 2, rel=1e-12)
        assert models.fresnel_dielectric(1.0, n) == pytest.approx(((n - 1) / (n + 1)) ** 2, rel=1e-12)
    past = math.cos(math.asin(1 / 1.5) + 0.01)
    assert models.fresnel_dielectric(past, 1.5) == 1.0
    # 45° into glass, by Fresnel's equations written out with the angles themselves.
    ti = math.radians(45)
    tt = math.asin(math.sin(ti) / 1.5)
    rs = math.sin(ti - tt) / math.sin(ti + tt)
    rp = math.tan(ti - tt) / math.tan(ti + tt)
    assert models.fresnel_dielectric(math.cos(ti), 1 / 1.5) == pytest.approx((rs * rs + rp * rp) / 2, rel=1e-12)


def test_reflection_is_the_mirror_direction():
    R = models.reflect([0.6, -0.8, 0.0], [0.0, 1.0, 0.0])
    np.testing.assert_allclose(R, [0.6, 0.8, 0.0], atol=1e-15)


def base(objects, materials, **render_):
    return parse_scene({
        "render": {"width": 48, "height": 36, "spp": 1, "integrator": "whitted", **render_},
        "ambient": [0.1, 0.1, 0.1],
        "camera": {"origin": [0.013, 0.41, 4.0], "target": [0.0, 0.0, 0.0], "up": [0.0, 1.0, 0.0]},
        "lights": [{"type": "point", "position": [-2.0, 3.0, 4.0], "intensity": [1.0, 1.0, 1.0]}],
        "materials": materials, "objects": objects}, "<whitted test>")


BALLS = [{"type": "sphere", "center": [-0.6, 0.0, 0.0], "radius": 0.6, "material": "a"},
         {"type": "sphere", "center": [0.7, 0.1, -0.5], "radius": 0.5, "material": "b"},
         {"type": "rectangle", "material": "a",
          "transform": [{"scale": 3.0}, {"rotate": [1.0, 0.0, 0.0], "angle": -90.0}, {"translate": [0, -0.6, 0]}]}]


def test_without_kr_and_kt_whitted_is_the_local_model_exactly():
    mats = {"a": {"ka": 0.2, "kd": 0.6, "ks": 0.3, "n": 20.0, "Od": [0.9, 0.5, 0.2]}, "b": {"kd": 0.8}}
    w = base(BALLS, mats)
    local = dataclasses.replace(w, render=dataclasses.replace(w.render, integrator="local"))
    assert w.render.shadows and local.render.shadows  # Whitted's S_j: shadow rays by default
    np.testing.assert_array_equal(render(w), render(local))


def test_max_depth_zero_returns_the_background_for_every_secondary_ray():
    mats = {"a": {"ka": 0.2, "kd": 0.6, "kr": 0.5}, "b": {"kd": 0.8, "kr": [0.2, 0.4, 0.6]}}
    bg = [0.3, 0.5, 0.7]
    w = base(BALLS, mats, max_depth=0, background=bg)
    local = dataclasses.replace(w, render=dataclasses.replace(w.render, integrator="local"))
    s_w, s_l = render_samples(w), render_samples(local)
    obj = s_l.labels[..., 0]
    kr = np.where((obj == 1)[..., None], [0.2, 0.4, 0.6], np.where((obj >= 0)[..., None], 0.5, 0.0))
    np.testing.assert_allclose(s_w.samples, s_l.samples + kr * np.asarray(bg), atol=2e-7)


def test_a_mirror_ball_reflects_a_point_where_the_law_of_reflection_says():
    # A perfect mirror (kr = 1, nothing else) and a small self-luminous ball: a camera sample is lit
    # exactly where its ray, reflected off the mirror ball by the law written out here, meets that ball.
    C, r = np.array([0.0, 0.0, 0.0]), 1.0
    Q, q = np.array([1.5, 1.2, 1.5]), 0.5
    s = parse_scene({
        "render": {"width": 64, "height": 48, "spp": 1, "integrator": "whitted", "max_depth": 1},
        "camera": {"origin": [0.013, 0.41, 4.0], "target": [0.0, 0.0, 0.0], "up": [0.0, 1.0, 0.0]},
        "materials": {"mirror": {"kr": 1.0}, "lamp": {"ki": [1.0, 1.0, 1.0]}},
        "objects": [{"type": "sphere", "center": C.tolist(), "radius": r, "material": "mirror"},
                    {"type": "sphere", "center": Q.tolist(), "radius": q, "material": "lamp"}]}, "<mirror>")
    from phongref.native.camera import primary_rays

    o, d = primary_rays(s.camera, 64, 48, 1)
    o = np.broadcast_to(np.asarray(o, float), d.shape)
    d = d.astype(float)
    image = render_samples(s).samples.reshape(-1, 3)[:, 0]

    def hit_sphere(o, d, c, rad):
        oc = o - c
        b = np.sum(oc * d, 1)
        disc = b * b - (np.sum(oc * oc, 1) - rad * rad)
        t = -b - np.sqrt(np.maximum(disc, 0))
        return np.where(disc > 0, t, np.inf), disc

    t, _ = hit_sphere(o, d, C, r)
    on = np.isfinite(t)
    P = o + np.where(on, t, 0.0)[:, None] * d
    n = (P - C) / r
    R = d - 2 * np.sum(d * n, 1, keepdims=True) * n
    t_refl, disc = hit_sphere(P, R, Q, q)
    disc = np.where(on & (t_refl > 0), disc, -1.0)  # the lamp ahead of the reflected ray, not behind it
    t_lamp, disc_direct = hit_sphere(o, d, Q, q)
    expected = on & (disc > 0) & ~(np.isfinite(t_lamp) & (t_lamp < t))
    expected |= np.isfinite(t_lamp) & ~(np.isfinite(t) & (t < t_lamp))
    margin = (np.abs(disc) > 2e-3) & (np.abs(disc_direct) > 2e-3)  # away from the lamp's outlines
    assert (expected & on & margin).sum() > 20  # the reflection is there, and not tiny
    np.testing.assert_array_equal(image[margin] > 0.5, expected[margin])


def test_fresnel_weights_sum_to_one():
    from phongref.native.whitted import reflection_weights

    s = base([BALLS[0]], {"a": {"kd": 0.0, "ior": 1.5, "fresnel": True}, "b": {"kd": 0.5}})
    from phongref.native.camera import primary_rays
    from phongref.native.shapes import Geometry

    g = Geometry(s)
    o, d = primary_rays(s.camera, 48, 36, 1)
    idx, hits = g.trace(o, d)
    mats = list(s.materials.values())
    _, wr, _, wt = reflection_weights(hits, d[idx], np.array([m.ior for m in mats]),
                                      np.zeros((2, 3)), np.zeros((2, 3)), np.array([m.fresnel for m in mats]))
    np.testing.assert_allclose(wr + wt, 1.0, atol=1e-6)
    assert wr.min() > 0.035 and wr.max() < 1.0  # F ≥ 0.04 at normal incidence, more at grazing


@pytest.mark.parametrize("name", WHITTED)
def test_whitted_setups_equal_mitsuba(name):
    from phongref.mitsuba import variant as mv

    if mv.probe_variant(mv.FAST_VARIANT) is not None:
        pytest.skip(f"{mv.FAST_VARIANT} cannot render here")
    s = setups.load(name).with_render(width=48, height=36, spp=4)
    # llvm by name: an earlier test may have made the default fall back to scalar.
    c = compare_samples(name, render_samples(s), render_mitsuba_samples(s, variant=mv.FAST_VARIANT), scene=s)
    assert c.passed, [x.describe() for x in c.failures]


def test_whitted_in_mitsubas_scalar_variant():
    s = setups.load("whitted_1980").with_render(width=16, height=12, spp=1)
    c = compare_samples("w", render_samples(s), render_mitsuba_samples(s, variant="scalar_rgb"), scene=s)
    assert c.passed, [x.describe() for x in c.failures]


GLASS_TEAPOT = """
[render]
width = 96
height = 72
spp = 1
integrator = "whitted"
max_depth = 8
[camera]
origin = [0.0, 2.2, 6.0]
target = [0.0, 0.4, 0.0]
up = [0.0, 1.0, 0.0]
fov = 40.0
[[lights]]
type = "point"
position = [-3.0, 5.0, 4.0]
intensity = [1.0, 1.0, 0.95]
[materials.glass]
ka = 0.3
kd = 0.6
ks = 0.5
n = 40.0
ior = 1.5
fresnel = true
[materials.floor]
kd = 0.7
Od = [0.5, 0.6, 0.8]
[[objects]]
type = "mesh"
material = "glass"
generate = { kind = "teapot", resolution = 8, scale = 0.6 }
transform = [ { rotate = [1.0, 0.0, 0.0], angle = -90.0 }, { rotate = [0.0, 1.0, 0.0], angle = 30.0 } ]
[[objects]]
type = "rectangle"
material = "floor"
transform = [ { scale = 4.0 }, { rotate = [1.0, 0.0, 0.0], angle = -90.0 } ]
"""


def test_a_glass_teapot_agrees_to_1e5_off_its_ill_conditioned_samples():
    # Rays bouncing inside a concave glass mesh amplify the renderers' different roundings
    # (1.7e-3 of the maximum at depth 8 before the sensitivity existed): the ill-conditioned
    # samples are found by perturbation and judged by their sensitivity, the rest at 1e-5.
    s = parse_scene(tomllib.loads(GLASS_TEAPOT))
    native = render_samples(s)
    c = compare_samples("teapot", native, render_mitsuba_samples(s), scene=s)
    assert c.passed, [x.describe() for x in c.failures]
    assert c.metrics.max_rel <= 1e-5
    assert 0 < c.flips.ill_conditioned < 0.25 * c.flips.samples
    assert c.flips.ill_max_ratio <= 20


def test_ill_conditioned_samples_still_catch_a_wrong_model():
    s = parse_scene(tomllib.loads(GLASS_TEAPOT))
    wrong = parse_scene(tomllib.loads(GLASS_TEAPOT.replace("ior = 1.5", "ior = 1.503")))
    c = compare_samples("teapot", render_samples(s), render_samples(wrong), scene=s)
    assert not c.passed
    assert c.flips.ill_conditioned > 0 and c.flips.ill_max_ratio > 20


def test_a_sample_nothing_amplifies_has_no_sensitivity():
    # A diffuse plane under a directional light: its value does not depend on where a ray lands.
    s = parse_scene(tomllib.loads("""
[render]
width = 16
height = 12
integrator = "whitted"
[camera]
origin = [0.0, 1.0, 3.0]
target = [0.0, 0.0, 0.0]
up = [0.0, 1.0, 0.0]
[[lights]]
type = "directional"
direction = [0.3, -1.0, -0.2]
intensity = [1.0, 1.0, 1.0]
[materials.m]
kd = 0.8
[[objects]]
type = "rectangle"
material = "m"
transform = [ { scale = 100.0 }, { rotate = [1.0, 0.0, 0.0], angle = -90.0 } ]
"""))
    sens = render_samples(s).sensitivity
    assert sens is not None and sens.shape == (12, 16)
    assert np.all(sens == 0)
    assert render_samples(setups.load("phong").with_render(width=8, height=6)).sensitivity is None


@pytest.mark.parametrize("change, key, words", [
    ({"materials": {"a": {"kr": 1.5}}}, "materials.a.kr", "must be <= 1"),
    ({"materials": {"a": {"kt": -0.1}}}, "materials.a.kt", ">= 0"),
    ({"materials": {"a": {"kt": [0.1, -0.1, 0.1]}}}, "materials.a.kt[1]", ">= 0"),
    ({"materials": {"a": {"kr": "high"}}}, "materials.a.kr", "a number or an array of 3 numbers"),
    ({"materials": {"a": {"kr": {"checkerboard": {}}}}}, "materials.a.kr", "textures are not supported"),
    ({"render": {"min_weight": 2.0}}, "render.min_weight", "<= 1"),
    ({"depth_cue": {"colour": [0.5, 0.5, 0.5], "near": 1.0, "far": 5.0}}, "depth_cue", "one or the other"),
    ({"materials": {"a": {"ior": 0.0}}}, "materials.a.ior", ""),
    ({"materials": {"a": {"ior": 20.0}}}, "materials.a.ior", "<= 10"),
    ({"render": {"integrator": "path"}}, "render.integrator", "must be one of local, whitted"),
    ({"render": {"integrator": "local", "max_depth": 3}}, "render.max_depth", "whitted"),
    ({"render": {"max_depth": 65}}, "render.max_depth", "<= 64"),
    ({"objects": [{"type": "mesh", "material": "a", "generate": {"kind": "grid"}, "shading": "flat"}]},
     "objects[0].shading", "phong"),
])
def test_bad_whitted_input_is_one_error_naming_the_key(change, key, words):
    data = {"render": {"integrator": "whitted"},
            "camera": {"origin": [0, 0, 4.0], "target": [0.0, 0.0, 0.0], "up": [0.0, 1.0, 0.0]},
            "materials": {"a": {"kd": 0.5}}, "objects": [BALLS[0]]}
    for k, v in change.items():
        data[k] = {**data.get(k, {}), **v} if isinstance(v, dict) and k != "materials" else v
        if k == "materials":
            data[k] = {"a": {"kd": 0.5, **v["a"]}}
    with pytest.raises(SceneError) as err:
        parse_scene(data, "<x>")
    assert err.value.key == key and words in str(err.value), str(err.value)


def test_kr_with_the_local_integrator_is_warned_about():
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        parse_scene({"camera": {"origin": [0, 0, 4.0], "target": [0.0, 0.0, 0.0], "up": [0.0, 1.0, 0.0]},
                     "materials": {"a": {"kd": 0.5, "kr": 0.5}}, "objects": [BALLS[0]]}, "<x>")
    assert [str(w.message) for w in caught if issubclass(w.category, SceneWarning)] == [
        "<x>: materials.a.kr: the local integrator traces no reflected or refracted rays; "
        "set render.integrator = \"whitted\" to see it"]


@pytest.mark.parametrize("name, pixel", [("whitted_refraction", (40, 50)), ("whitted_1980", (70, 40)),
                                         ("whitted_mirrors", (64, 40))])
def test_the_ray_tree_sums_to_the_pixel(name, pixel):
    from phongref.native.raytree import ray_tree

    s = setups.load(name).with_render(spp=1)
    tree = ray_tree(s, *pixel)
    assert tree.children  # a real tree: the pixel sees something that reflects or refracts
    np.testing.assert_allclose(tree.total(), render(s)[pixel[1], pixel[0]], rtol=2e-6, atol=1e-7)


def test_the_raytree_command(capsys):
    from phongref.cli import main

    assert main(["raytree", "whitted_refraction", "--pixel", "40", "50"]) == 0
    out = capsys.readouterr().out
    assert "camera ray (depth 0" in out and "refracted ray (depth 1" in out and "sum of the contributions" in out
    assert main(["raytree", "whitted_refraction", "--pixel", "400", "50"]) == 2
    assert "outside the 128x96 image" in capsys.readouterr().err


def test_the_depth_images_sum_to_the_render():
    from phongref.native.whitted import render_by_depth

    s = setups.load("whitted_1980").with_render(width=48, height=36, spp=4)
    images, stats = render_by_depth(s)
    assert images.shape == (s.render.max_depth + 2, 36, 48, 3)
    np.testing.assert_allclose(images.sum(axis=0), render(s), atol=2e-6)
    assert images[1].max() > 0.05 and images[3].max() > 0.01  # the deeper levels do give something
    assert stats.rays[0] == 48 * 36 * 4 and stats.tests[0] == stats.rays[0] * len(s.objects)
    assert all(h <= r for h, r in zip(stats.hits, stats.rays, strict=True))


def test_the_three_ways_find_the_same_hits_with_fewer_tests():
    from phongref.native.accel import brute_force, bvh_traversal, object_culling
    from phongref.native.camera import primary_rays
    from phongref.report.whitted import icosahedra
    from phongref.scene import Camera

    cam = Camera(origin=(0.0, 0.0, 10.0), target=(0.0, 0.0, 0.0), up=(0.0, 1.0, 0.0), fov=45.0)
    o, d = primary_rays(cam, 24, 18, 1)
    v, f, obj = icosahedra(200)
    b, c, h = brute_force(v, f, o, d), object_culling(v, f, obj, o, d), bvh_traversal(v, f, o, d)
    hit = np.isfinite(b.t)
    assert 0.1 < hit.mean() < 0.95
    np.testing.assert_array_equal(np.isfinite(c.t), hit)
    np.testing.assert_array_equal(np.isfinite(h.t), hit)
    np.testing.assert_allclose(c.t[hit], b.t[hit], rtol=1e-12)
    np.testing.assert_allclose(h.t[hit], b.t[hit], rtol=1e-6)  # the BVH holds float32 triangles
    assert b.tests == len(f) and c.box_tests == 200
    assert h.tests < c.tests < b.tests / 5


def test_the_raytree_command_draws_the_tree(tmp_path, capsys):
    from phongref.cli import main

    out = tmp_path / "tree.svg"
    assert main(["raytree", "whitted_refraction", "--pixel", "40", "50", "-o", str(out)]) == 0
    svg = out.read_text()
    assert svg.startswith("<?xml") and "refracted" in svg and "camera" in svg and "background" in svg
    assert main(["raytree", "whitted_refraction", "--pixel", "40", "50", "-o", str(tmp_path / "t.jpg")]) == 2
    assert ".svg or .png" in capsys.readouterr().err


def test_energy_warnings():
    def warned(mat):
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            base([BALLS[0]], {"a": mat})
        return [str(w.message) for w in caught if issubclass(w.category, SceneWarning)]

    assert any("kr + kt = 1.5 > 1" in m for m in warned({"kr": 0.7, "kt": 0.8}))
    assert any("fresnel = true replaces kr and kt" in m for m in warned({"kr": 0.3, "fresnel": True}))
    assert warned({"kr": 0.3, "kt": 0.7}) == []


def test_min_weight_bounds_an_exploding_tree():
    # Two glass balls inside a mirror ball: every glass hit splits. With min_weight the live rays
    # per camera sample stay below 1/min_weight at any depth.
    from phongref.native.camera import primary_rays
    from phongref.native.materials import ShadingTables
    from phongref.native.shapes import Geometry
    from phongref.native.whitted import WhittedStats, trace_whitted

    s = parse_scene({
        "render": {"width": 8, "height": 6, "spp": 1, "integrator": "whitted", "max_depth": 40,
                   "min_weight": 1e-3},
        "camera": {"origin": [0.013, 0.11, 1.5], "target": [0.0, 0.0, 0.0], "up": [0.0, 1.0, 0.0]},
        "materials": {"mirror": {"kr": 1.0}, "glass": {"ior": 1.5, "fresnel": True}},
        "objects": [{"type": "sphere", "center": [0.0, 0.0, 0.0], "radius": 3.0, "material": "mirror"},
                    {"type": "sphere", "center": [-0.5, 0.0, 0.0], "radius": 0.4, "material": "glass"},
                    {"type": "sphere", "center": [0.5, 0.0, 0.0], "radius": 0.4, "material": "glass"}],
    }, "<explode>")
    stats = WhittedStats()
    o, d = primary_rays(s.camera, 8, 6, 1)
    trace_whitted(s, Geometry(s), ShadingTables.from_scene(s), o, d, stats=stats)
    assert max(stats.rays) <= 48 * 1000 and len(stats.rays) == 41


def test_whitted_refuses_the_rasterizer_and_raytree_refuses_baked_meshes(capsys):
    from phongref.cli import main

    assert main(["render", "whitted_1980", "--renderer", "raster", "-o", "/tmp/never.png"]) == 2
    assert "ray caster" in capsys.readouterr().err
    assert main(["raytree", "teapot_flat", "--pixel", "56", "58"]) == 2
    assert "flat mesh" in capsys.readouterr().err


def test_tests_by_kind_count_every_traced_ray():
    from phongref.report.whitted import tests_by_kind

    rows = tests_by_kind((25,), (16, 12))
    kinds = {r.kind: r for r in rows}
    assert set(kinds) == {"camera", "reflected", "refracted"} and kinds["camera"].rays == 16 * 12
    for r in rows:
        assert r.brute_force == 25 * 20 and r.bvh < r.brute_force and r.culling < r.brute_force
