"""The label-aware comparison: native and Mitsuba agree at any size, and real model errors still fail."""

import dataclasses

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from phongref import setups
from phongref.compare import compare_samples, compare_setup
from phongref.mitsuba import variant as mv
from phongref.native import render, render_samples
from phongref.native.film import NO_OBJECT, SampleImage, box_filter, label_boundary

FAST = mv.probe_variant(mv.FAST_VARIANT) is None


def mitsuba_samples(scene):
    from phongref.mitsuba.render import render_mitsuba_samples

    return render_mitsuba_samples(scene)


# --- the film: sample grid, box filter, boundaries --------------------------------------------


def test_box_filter_is_the_mean_of_each_pixels_samples():
    rng = np.random.default_rng(1)
    samples = rng.random((6, 9, 3)).astype(np.float32)  # 2x3 pixels of 3x3 samples
    pixels = box_filter(samples, 3)
    assert pixels.shape == (2, 3, 3)
    assert pixels[1, 2, 0] == pytest.approx(samples[3:6, 6:9, 0].mean(), rel=1e-6)


def test_label_boundary_marks_both_sides_of_an_edge_and_nothing_else():
    labels = np.zeros((5, 6, 1), dtype=np.int32)
    labels[:, 3:] = 1
    edge = label_boundary(labels)
    assert edge[:, 2:4].all()
    assert not edge[:, :2].any() and not edge[:, 4:].any()


def test_samples_sit_on_the_sample_grid():
    # A sphere seen head-on: the native sample (i·k + b, j·k + a) must be the ray through
    # the stratum centre, i.e. labelled "hit" exactly where that ray meets the sphere.
    scene = setups.load("diffuse").with_render(width=20, height=14, spp=9)
    s = render_samples(scene)
    assert s.samples.shape == (42, 60, 3) and s.labels.shape == (42, 60, 3)
    np.testing.assert_allclose(s.image, render(scene), atol=2e-7)
    cam = scene.camera
    eye = np.array(cam.origin)
    centre, radius = np.array(scene.objects[0].center), scene.objects[0].radius
    tan_half = np.tan(np.radians(cam.fov) / 2)
    fwd = (np.array(cam.target) - eye) / np.linalg.norm(np.array(cam.target) - eye)
    left = np.cross(np.array(cam.up), fwd)
    left /= np.linalg.norm(left)
    up = np.cross(fwd, left)
    hk, wk = s.labels.shape[:2]
    for r, c in [(21, 30), (0, 0), (10, 37), (30, 12), (41, 59)]:
        x = tan_half * (1 - 2 * (c + 0.5) / wk)
        y = tan_half * hk / wk * (1 - 2 * (r + 0.5) / hk)
        d = fwd + x * left + y * up
        d /= np.linalg.norm(d)
        f = eye - centre
        disc = np.dot(f, d) ** 2 - (np.dot(f, f) - radius**2)
        expected = 0 if disc > 1e-6 else NO_OBJECT
        if abs(disc) > 1e-6:
            assert s.labels[r, c, 0] == expected, (r, c)


# --- the reported cases: single flipped samples at other sizes ------------------------------


@pytest.mark.parametrize("name, w, h, spp", [
    ("emissive", 97, 61, 9), ("ambient", 97, 61, 9), ("shadows", 256, 192, 16)])
def test_reported_sizes_pass_with_their_edge_flips_counted(name, w, h, spp):
    scene = setups.load(name).with_render(width=w, height=h, spp=spp)
    native, other = render_samples(scene), mitsuba_samples(scene)
    # Pixel by pixel these renders differ by far more than the 1e-5 threshold...
    pixel_err = np.abs(native.image - other.image).max() / other.image.max()
    c = compare_samples(name, native, other)
    # ...and the label-aware comparison passes because every such pixel holds a tie of rounding.
    assert c.passed, [x.describe() for x in c.failures]
    assert c.flips.unexplained == 0 and c.flips.ties == c.flips.count
    if pixel_err > 1e-5:
        assert c.flips.count >= 1
        worst = np.unravel_index(np.abs(native.image - other.image).max(-1).argmax(), native.shape)
        assert c.flips.mask[worst]


def test_emissive_97x61_flip_is_where_it_was_reported():
    scene = setups.load("emissive").with_render(width=97, height=61, spp=9)
    c = compare_setup("emissive", "mitsuba", scene)
    if c.flips.count:  # which sample flips is float32 rounding in both renderers
        assert (47, 71) in c.flips.where
    flips = c.as_dict()["edge_flips"]
    assert flips["count"] == c.flips.count == flips["ties"] + flips["unexplained"]
    assert [tuple(p) for p in flips["tie_pixels"]] == list(c.flips.tie_where)
    assert flips["unexplained_pixels"] == [] and flips["largest_tie_margin"] <= flips["tie_bound"]


# --- any size: the property, and the model errors it must still catch -------------------------

SIZE = st.integers(17, 300) if FAST else st.integers(17, 40)
STRATA = st.integers(1, 6) if FAST else st.integers(1, 2)


@settings(max_examples=60 if FAST else 6, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.too_slow])
@given(name=st.sampled_from(setups.names()), w=SIZE, h=SIZE, k=STRATA)
def test_every_setup_agrees_with_mitsuba_at_any_size(name, w, h, k):
    scene = setups.load(name).with_render(width=w, height=h, spp=k * k)
    c = compare_setup(name, "mitsuba", scene)
    assert c.passed, f"{name} {w}x{h}x{k * k}: " + "; ".join(x.describe() for x in c.failures)


def _with_material(scene, name, **changes):
    mats = dict(scene.materials)
    mats[name] = dataclasses.replace(mats[name], **changes)
    return dataclasses.replace(scene, materials=mats)


SIZES = [(97, 61, 9), (23, 17, 1), (128, 96, 4)]


@pytest.mark.parametrize("w, h, spp", SIZES)
def test_kd_off_by_1e_3_fails(w, h, spp):
    scene = setups.load("shadows").with_render(width=w, height=h, spp=spp)
    wrong = _with_material(scene, "ball", kd=scene.materials["ball"].kd + 1e-3)
    c = compare_samples("shadows", render_samples(wrong), mitsuba_samples(scene))
    assert not c.passed
    assert {f.threshold.metric for f in c.failures} >= {"max_rel"}


@pytest.mark.parametrize("w, h, spp", SIZES)
def test_a_light_one_percent_too_bright_fails(w, h, spp):
    scene = setups.load("multiple_lights").with_render(width=w, height=h, spp=spp)
    light = scene.lights[0]
    brighter = dataclasses.replace(light, intensity=tuple(1.01 * x for x in light.intensity))
    wrong = dataclasses.replace(scene, lights=(brighter, *scene.lights[1:]))
    c = compare_samples("multiple_lights", render_samples(wrong), mitsuba_samples(scene))
    assert not c.passed
    assert c.metrics.max_rel > 1e-3  # 1 % of a light that dominates part of the image


@pytest.mark.parametrize("w, h, spp", SIZES)
def test_a_shadow_ray_that_ignores_one_object_fails(w, h, spp, monkeypatch):
    from phongref.native import shapes

    scene = setups.load("shadows").with_render(width=w, height=h, spp=spp)
    other = mitsuba_samples(scene)
    real = shapes.Geometry._intersect

    def blind_to_the_ball(self, i, o, d):  # shadow rays (and camera rays) miss object 0 ...
        t, xy = real(self, i, o, d)
        return (np.full_like(t, np.inf), xy) if i == 0 and blind[0] else (t, xy)

    blind = [False]
    real_occluded = shapes.Geometry.occluded

    def occluded(self, *args, **kwargs):  # ... but only while tracing shadow rays
        blind[0] = True
        try:
            return real_occluded(self, *args, **kwargs)
        finally:
            blind[0] = False

    monkeypatch.setattr(shapes.Geometry, "_intersect", blind_to_the_ball)
    monkeypatch.setattr(shapes.Geometry, "occluded", occluded)
    c = compare_samples("shadows", render_samples(scene), other)
    assert not c.passed
    # The ball's shadow is a whole region of samples whose lights differ, far from every boundary.
    assert "unexplained_flips" in {f.threshold.metric for f in c.failures}
    assert c.flips.unexplained > 0.5 * c.flips.count


def test_flips_off_every_boundary_fail_even_when_few():
    # One sample whose label differs in the middle of a uniform region is not rounding.
    scene = setups.load("diffuse").with_render(width=32, height=32, spp=1)
    native = render_samples(scene)
    other = SampleImage(native.samples.copy(), native.labels.copy(), native.k)
    other.labels[16, 16, 2] ^= 1  # the light "unseen" at the sphere's centre ...
    other.samples[16, 16] *= 0.5  # ... and its value changed by it
    c = compare_samples("diffuse", native, other)
    assert c.flips.count == 1 and c.flips.unexplained == 1 and c.flips.unexplained_where == ((16, 16),)
    assert [f.threshold.metric for f in c.failures] == ["unexplained_flips"]


COPLANAR = """
[render]
width = 64
height = 48
spp = 4
[camera]
origin = [0.0, 1.0, 5.0]
target = [0.0, 0.0, 0.0]
up = [0.0, 1.0, 0.0]
[[lights]]
type = "point"
position = [2.0, -1.0, 1.0]
intensity = [1.0, 1.0, 1.0]
[[lights]]
type = "point"
position = [-3.0, 3.0, 5.0]
intensity = [1.0, 1.0, 1.0]
[materials.m]
kd = 0.7
ks = 0.3
n = 20.0
[[objects]]
type = "rectangle"
material = "m"
transform = [ { scale = 3.0 }, { rotate = [1.0, 0.0, 0.0], angle = -90.0 }, { translate = [0.0, -1.0, 0.0] } ]
"""


def test_a_label_that_changes_no_value_is_not_a_flip():
    # Labels that differ where the values agree decided nothing: not flips.
    scene = setups.load("multiple_lights").with_render(width=40, height=30, spp=4)
    native = render_samples(scene)
    other = SampleImage(native.samples.copy(), native.labels.copy(), native.k)
    other.labels[::3, ::3, 2] ^= 1  # every ninth sample's first light, values untouched
    c = compare_samples("multiple_lights", native, other)
    assert c.passed and c.flips.count == 0


def test_a_light_in_the_plane_of_a_floor_passes():
    # N·L ≈ 0 all over the floor: whether that light "sees" a sample falls either way by
    # rounding, everywhere, but it adds ≈ 0 either way (found by a hostile-user pass).
    import tomllib

    from phongref import parse_scene

    scene = parse_scene(tomllib.loads(COPLANAR), "<coplanar>")
    c = compare_samples("coplanar", render_samples(scene), mitsuba_samples(scene))
    assert c.passed, [x.describe() for x in c.failures]


@pytest.mark.parametrize("objects", [
    # Beyond Mitsuba's default far clip (1e4) and within its default near clip (0.01).
    '[[objects]]\ntype = "sphere"\ncenter = [0.0, 0.0, -20000.0]\nradius = 5000.0\nmaterial = "m"',
    '[[objects]]\ntype = "rectangle"\nmaterial = "m"\ntransform = [ { translate = [0.0, 0.0, 4.995] } ]',
])
def test_mitsuba_sees_what_the_native_camera_sees_near_and_far(objects):
    import tomllib

    from phongref import parse_scene

    text = ('ambient = 1.0\n[render]\nwidth = 24\nheight = 24\n[camera]\norigin = [0.0, 0.0, 5.0]\n'
            'target = [0.0, 0.0, 0.0]\nup = [0.0, 1.0, 0.0]\n[materials.m]\nka = 0.5\n' + objects)
    scene = parse_scene(tomllib.loads(text), "<clip>")
    other = mitsuba_samples(scene)
    assert (other.labels[..., 0] == 0).mean() > 0.3  # Mitsuba hit the object (not clipped away)
    c = compare_samples("clip", render_samples(scene), other)
    assert c.passed, [x.describe() for x in c.failures]


# --- margins: a flip is excused by proof (its margin), not by count -----------------------------

POLE_ON = """
ambient = [0.5, 0.5, 0.5]
[render]
width = {w}
height = {h}
spp = {spp}
[camera]
origin = [0.0, 0.0, 5.0]
target = [0.0, 0.0, 0.0]
up = [0.0, 1.0, 0.0]
fov = 40.0
[[lights]]
type = "point"
position = [-3.0, 4.0, 4.0]
intensity = [20.0, 20.0, 20.0]
attenuation = "inverse_square"
[materials.m]
ka = 0.1
kd = 0.6
ks = 0.3
n = 20.0
Od = [0.8, 0.3, 0.2]
[[objects]]
type = "mesh"
material = "m"
shading = "flat"
generate = {{ kind = "uv_sphere", rings = 8, segments = 16, radius = 1.0 }}
"""


def _parse(text, name):
    import tomllib

    from phongref import parse_scene

    return parse_scene(tomllib.loads(text), name)


def pole_on(w, h, spp):
    """A flat-shaded uv_sphere 8×16 in the generator's orientation (poles on ±z), seen pole-on from +z."""
    return _parse(POLE_ON.format(w=w, h=h, spp=spp), "<pole-on>")


@pytest.mark.parametrize("w, h, spp", [(64, 48, 4), pytest.param(97, 61, 9, marks=pytest.mark.slow),
                                       pytest.param(200, 150, 1, marks=pytest.mark.slow),
                                       pytest.param(33, 33, 16, marks=pytest.mark.slow)])
def test_a_pole_on_flat_uv_sphere_passes_with_every_flip_a_tie(w, h, spp):
    import math

    scene = pole_on(w, h, spp)
    native, other = render_samples(scene), mitsuba_samples(scene)
    c = compare_samples("pole_on", native, other, scene=scene)
    assert c.passed, [x.describe() for x in c.failures]
    # Far more flips than the old count rule allowed (⌈1e-4·N⌉)...
    assert c.flips.count > max(1, math.ceil(1e-4 * c.flips.samples))
    assert c.flips.ties == c.flips.count and c.flips.unexplained == 0
    # ...within first-order rounding of their boundary (the bound allows twice that)...
    assert c.flips.largest_tie_margin <= 1
    # ...and each is a sample whose ray runs exactly along a meridian edge at φ = k·45° (those at
    # 22.5° + k·45° meet no sample centre): its offset from the image centre, in samples, is
    # (±a, ±a), (0, a) or (a, 0).
    differ = native.labels != other.labels
    value = np.abs(native.samples - other.samples).max(axis=-1) > 1e-5 * other.samples.max()
    rows, cols = np.nonzero(differ.any(axis=-1) & value)
    hk, wk = native.labels.shape[:2]
    dx, dy = np.abs(cols + 0.5 - wk / 2), np.abs(rows + 0.5 - hk / 2)
    assert rows.size == c.flips.count
    assert ((dx == dy) | (dx == 0) | (dy == 0)).all()
    assert differ[rows, cols, 1].all()  # the triangle (or, on the outline, the mesh) differs


@pytest.mark.slow
def test_a_sweep_over_the_pole_on_sphere_passes_every_cell(tmp_path):
    import json

    from phongref.cli import main

    path = tmp_path / "pole.toml"
    path.write_text(POLE_ON.format(w=64, h=48, spp=4), encoding="utf-8")
    out = tmp_path / "sweep"
    code = main(["sweep", str(path), "--param", "materials.m.kd=0.2:0.9:3", "--param", "lights[0].intensity=10,40",
                 "--renderer", "both", "--workers", "0", "-o", str(out)])
    cells = json.loads((out / "sweep.json").read_text())["cells"]
    assert code == 0 and len(cells) == 6 and all(cell["passed"] for cell in cells)
    assert all(cell["metrics"]["edge_flips"] > 1 for cell in cells)


def _rays_towards(eye, targets):
    d = np.asarray(targets, np.float64) - eye
    return (d / np.linalg.norm(d, axis=1, keepdims=True)).astype(np.float32)


def _nearest(scene, eye, d):
    from phongref.native.margins import camera_spread, nearest_margins
    from phongref.native.shapes import Geometry

    geometry = Geometry(scene)
    idx, hits = geometry.trace(np.asarray(eye, np.float32), d)
    n = d.shape[0]
    which, prim, t, cos = np.full(n, -1), np.full(n, -1), np.full(n, np.inf), np.ones(n)
    which[idx], prim[idx], t[idx] = hits.obj, hits.prim, hits.t
    cos[idx] = np.abs((hits.ng * hits.v).sum(axis=1))
    return nearest_margins(geometry, np.asarray(eye, np.float32), d, which, prim, t, cos, *camera_spread(scene))


SPHERE_AND_CARD = """
[render]
width = 8
height = 8
[camera]
origin = [0.0, 0.0, 5.0]
target = [0.0, 0.0, 0.0]
up = [0.0, 1.0, 0.0]
[materials.m]
kd = 0.5
[[objects]]
type = "{kind}"
material = "m"
{body}
"""


@pytest.mark.parametrize("kind, body, edge_point, outward", [
    # A sphere's silhouette seen from the eye: the tangent point of the ray at angle asin(1/5).
    ("sphere", "center = [0.0, 0.0, 0.0]\nradius = 1.0", None, None),
    # A rectangle's right border x = 1 (local = world here) at y = 0.3.
    ("rectangle", "transform = [ { translate = [0.0, 0.0, 0.0] } ]", (1.0, 0.3, 0.0), (1.0, 0.0, 0.0)),
    # A mesh's triangle edge: the grid's diagonal from (-1, -1) to (1, 1), at its midpoint's neighbour.
    ("mesh", 'generate = { kind = "grid", nx = 1, ny = 1 }', (0.2, 0.2, 0.0), (0.7071067811865476, -0.7071067811865476, 0.0)),
])
def test_a_margin_is_the_clearance_from_the_boundary_over_a_fixed_rounding_bound(kind, body, edge_point, outward):
    # Rays passing a boundary at lateral offsets δ, 2δ, 4δ (closed forms here): the margins are in
    # proportion 1 : 2 : 4, the ray through the boundary itself has margin ~0, and one far from it inf.
    scene = _parse(SPHERE_AND_CARD.format(kind=kind, body=body), f"<{kind}>")
    eye = np.array([0.0, 0.0, 5.0])
    if kind == "sphere":  # the tangent point seen from the eye: |p| = 1, p ⟂ p − eye
        edge = np.array([np.sqrt(1 - 1 / 25), 0.0, 1 / 5])
        ray = (edge - eye) / np.linalg.norm(edge - eye)
        out = edge - (edge @ ray) * ray  # the radius, less its part along the ray: outwards, ⟂ the ray
        out /= np.linalg.norm(out)
    else:
        edge, out = np.asarray(edge_point), np.asarray(outward)
    delta = 2e-6
    targets = [edge + f * delta * out for f in (0.0, 1.0, 2.0, 4.0, -2.0)] + [edge + 0.05 * out]
    m = _nearest(scene, eye, _rays_towards(eye, targets))
    assert m[0] < 0.05 * m[1], m
    np.testing.assert_allclose(m[2] / m[1], 2.0, rtol=0.1)
    np.testing.assert_allclose(m[3] / m[1], 4.0, rtol=0.1)
    np.testing.assert_allclose(m[4] / m[1], 2.0, rtol=0.1)  # the other side: inside by 2δ
    assert np.isinf(m[5])  # 5e-2 away: far beyond rounding
    # The bound is a rounding bound: δ = 2e-6 at distance ~5 is ~7 float32 ulps of 5, a few bounds.
    assert 0.1 < m[1] < 8, m


def test_kd_times_1_001_fails():
    scene = setups.load("shadows").with_render(width=64, height=48, spp=4)
    kd = np.asarray(scene.materials["ball"].kd, float)
    wrong = _with_material(scene, "ball", kd=tuple(kd * 1.001) if kd.ndim else float(kd) * 1.001)
    c = compare_samples("shadows", render_samples(wrong), mitsuba_samples(scene))
    assert not c.passed and "max_rel" in {f.threshold.metric for f in c.failures}


SKEW_GRID = """
ambient = [0.2, 0.2, 0.2]
[render]
width = 128
height = 96
spp = 16
[camera]
origin = [0.0, 0.0, 5.0]
target = [0.0, 0.0, 0.0]
up = [0.0, 1.0, 0.0]
fov = 40.0
[[lights]]
type = "directional"
direction = [0.3, -0.4, -1.0]
intensity = [1.0, 1.0, 1.0]
[materials.m]
kd = 0.7
[[objects]]
type = "mesh"
material = "m"
shading = "flat"
generate = { kind = "grid", nx = 1, ny = 1 }
transform = [ { scale = 1.5 }, { rotate = [0.0, 0.0, 1.0], angle = 7.0 } ]
"""


def test_a_triangle_whose_barycentrics_are_skewed_by_1e_4_fails():
    # The native mesh's shared diagonal moved in its plane by 1e-4 of the triangles' altitude: each
    # triangle's barycentric of that edge is off by 1e-4. With a directional light the flat shade is
    # the same everywhere, so only the samples the moved outline gives to the other side differ.
    scene = _parse(SKEW_GRID, "<grid>")
    mesh = scene.objects[0]
    v = mesh.vertices.astype(np.float64)
    a, b = sorted(set(mesh.faces[0]) & set(mesh.faces[1]))
    perp = np.cross([0.0, 0.0, 1.0], v[b] - v[a])
    perp /= np.linalg.norm(perp)
    skewed = v.copy()
    skewed[[a, b]] += 1e-4 * (np.linalg.norm(v[b] - v[a]) / 2) * perp
    wrong = dataclasses.replace(scene, objects=(dataclasses.replace(mesh, vertices=skewed.astype(np.float32)),))
    other = mitsuba_samples(scene)
    right = compare_samples("grid", render_samples(scene), other, scene=scene)
    assert right.passed and right.flips.count == 0
    c = compare_samples("grid", render_samples(wrong), other, scene=scene)
    assert [f.threshold.metric for f in c.failures] == ["unexplained_flips"]
    assert c.flips.unexplained >= 1


def test_a_whitted_trees_margin_is_its_smallest_nodes():
    scene = setups.load("whitted_refraction").with_render(width=24, height=18, spp=1)
    s = render_samples(scene)
    assert s.tree_margins is not None and s.tree_margins.shape == s.labels.shape[:2]
    assert (s.tree_margins <= s.margins.min(axis=-1)).all()
    assert render_samples(setups.load("diffuse").with_render(width=8, height=8)).tree_margins is None


@pytest.mark.slow
def test_a_whitted_shadow_ray_that_ignores_an_object_fails(monkeypatch):
    from phongref.native import shapes

    scene = setups.load("whitted_1980").with_render(width=48, height=36, spp=1)
    other = mitsuba_samples(scene)
    real, real_occluded = shapes.Geometry._intersect, shapes.Geometry.occluded
    blind = [False]

    def blind_to_object_1(self, i, o, d, *args, **kwargs):  # the first sphere (0 is the floor)
        t, xy = real(self, i, o, d, *args, **kwargs)
        return (np.full_like(t, np.inf), xy) if i == 1 and blind[0] else (t, xy)

    def occluded(self, *args, **kwargs):
        blind[0] = True
        try:
            return real_occluded(self, *args, **kwargs)
        finally:
            blind[0] = False

    monkeypatch.setattr(shapes.Geometry, "_intersect", blind_to_object_1)
    monkeypatch.setattr(shapes.Geometry, "occluded", occluded)
    c = compare_samples("whitted_1980", render_samples(scene), other, scene=scene)
    assert not c.passed and c.flips.unexplained > 0


def test_ties_and_unexplained_flips_are_reported_apart(tmp_path):
    from PIL import Image

    from phongref.cli import _fmt_row
    from phongref.report.report import TIE_MARK, UNEXPLAINED_MARK, _diff_png

    scene = pole_on(64, 48, 4)
    native, other = render_samples(scene), mitsuba_samples(scene)
    other.labels[4, 4, 0] = 0  # Mitsuba "hit" the sphere in a corner far from it ...
    other.samples[4, 4] += 0.5  # ... with another value: unexplained
    c = compare_samples("pole_on", native, other, scene=scene)
    assert c.flips.unexplained == 1 and c.flips.ties > 1 and not c.passed
    assert c.flips.unexplained_where == ((2, 2),) and (2, 2) not in c.flips.tie_where
    d = c.as_dict()["edge_flips"]
    assert d["unexplained_pixels"] == [[2, 2]] and len(d["tie_pixels"]) == len(c.flips.tie_where)
    row = _fmt_row(c)
    assert f"{c.flips.count}  FAIL  ({c.flips.ties} ties, 1 unexplained)" in row
    _diff_png(tmp_path / "d.png", c, 1.0)
    rgb = np.asarray(Image.open(tmp_path / "d.png").convert("RGB"))
    # Pixel (2, 2)'s ring of radius 2 runs along rows 0 and 4 and columns 0 and 4.
    assert tuple(rgb[4, 2]) == tuple(rgb[1, 0]) == tuple(int(255 * x) for x in UNEXPLAINED_MARK)
    i, j = c.flips.tie_where[0]
    ring = [(i + di, j + dj) for di in (-2, 2) for dj in range(-2, 3)] + \
        [(i + di, j + dj) for di in range(-1, 2) for dj in (-2, 2)]
    colours = {tuple(rgb[p]) for p in ring if 0 <= p[0] < 48 and 0 <= p[1] < 64 and not c.flips.mask[p]}
    assert tuple(int(255 * x) for x in TIE_MARK) in colours
