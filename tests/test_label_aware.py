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
    # ...and the label-aware comparison passes because every such pixel holds a flip on an edge.
    assert c.passed, [x.describe() for x in c.failures]
    assert c.flips.off_edge == 0
    if pixel_err > 1e-5:
        assert c.flips.count >= 1
        worst = np.unravel_index(np.abs(native.image - other.image).max(-1).argmax(), native.shape)
        assert c.flips.mask[worst]


def test_emissive_97x61_flip_is_where_it_was_reported():
    scene = setups.load("emissive").with_render(width=97, height=61, spp=9)
    c = compare_setup("emissive", "mitsuba", scene)
    if c.flips.count:  # which sample flips is float32 rounding in both renderers
        assert (47, 71) in c.flips.where
    assert c.as_dict()["edge_flips"]["count"] == c.flips.count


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
    # The ball's shadow is a whole region of samples whose lights differ, not a few on its edge.
    assert c.flips.off_edge > 0 and c.flips.count > 1e-4 * c.flips.samples


def test_flips_off_every_boundary_fail_even_when_few():
    # One sample whose label differs in the middle of a uniform region is not rounding.
    scene = setups.load("diffuse").with_render(width=32, height=32, spp=1)
    native = render_samples(scene)
    other = SampleImage(native.samples.copy(), native.labels.copy(), native.k)
    other.labels[16, 16, 2] ^= 1  # the light "unseen" at the sphere's centre ...
    other.samples[16, 16] *= 0.5  # ... and its value changed by it
    c = compare_samples("diffuse", native, other)
    assert c.flips.count == 1 and c.flips.off_edge == 1
    assert [f.threshold.metric for f in c.failures] == ["flips_off_edge"]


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
