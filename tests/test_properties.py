"""Property tests of the models and the native renderer (hypothesis)."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from oracle import nearest, pixel_ray

from phongref import models, parse_scene
from phongref.native import render

unit_float = st.floats(0.0, 1.0)
coef = st.floats(0.0, 2.0)
cosine = st.floats(-1.0, 1.0)
rgb = st.tuples(unit_float, unit_float, unit_float)


def sphere_scene(lights, mat, shadows=False, size=(20, 16), spp=1, ambient=(0.2, 0.2, 0.2)):
    return parse_scene({
        "render": {"width": size[0], "height": size[1], "spp": spp, "shadows": shadows},
        "camera": {"origin": [0.0, 1.0, 5.0], "target": [0.0, 0.0, 0.0], "up": [0.0, 1.0, 0.0], "fov": 45.0},
        "ambient": list(ambient),
        "lights": lights,
        "materials": {"m": mat, "floor": {"ka": 0.3, "kd": 0.7}},
        "objects": [
            {"type": "sphere", "center": [0.0, 0.0, 0.0], "radius": 1.0, "material": "m"},
            {"type": "rectangle", "material": "floor",
             "transform": [{"scale": 4.0}, {"rotate": [1.0, 0.0, 0.0], "angle": -90.0},
                           {"translate": [0.0, -1.0, 0.0]}]},
        ],
    }, "<property test>")


light_st = st.one_of(
    st.fixed_dictionaries({
        "type": st.just("point"),
        "position": st.tuples(st.floats(-5, 5), st.floats(0.5, 5), st.floats(-5, 5)).map(list),
        "intensity": rgb.map(list),
        "attenuation": st.one_of(st.just("none"), st.just("inverse_square"),
                                 st.tuples(st.floats(0.1, 2), coef, coef).map(list)),
    }),
    st.fixed_dictionaries({
        "type": st.just("directional"),
        "direction": st.tuples(st.floats(-1, 1), st.floats(-1, -0.1), st.floats(-1, 1)).map(list),
        "intensity": rgb.map(list),
    }),
)
material_st = st.fixed_dictionaries({
    "ka": coef, "kd": coef, "ks": coef, "n": st.floats(0.5, 300),
    "Od": rgb.map(list), "Os": rgb.map(list), "lobe": st.sampled_from(["phong", "blinn"]),
    "ki": rgb.map(list),
})


@settings(max_examples=40, deadline=None)
@given(st.lists(light_st, min_size=0, max_size=3), material_st, st.booleans())
def test_no_negative_output(lights, mat, shadows):
    image = render(sphere_scene(lights, mat, shadows))
    assert np.isfinite(image).all()
    assert (image >= 0).all()


@given(rgb.map(np.array), coef, rgb.map(np.array), st.floats(-1.0, 0.0), cosine, st.floats(0.5, 200))
def test_no_diffuse_or_specular_facing_away(Ip, k, colour, N_dot_L, R_dot_V, n):
    # Any lobe cosine: R·V (Phong) and N·H (Blinn) both go through phong_specular.
    assert (models.lambert_diffuse(Ip, k, colour, N_dot_L) == 0).all()
    assert (models.phong_specular(Ip, k, colour, R_dot_V, n, N_dot_L) == 0).all()


def test_unlit_hemisphere_is_ambient_only():
    """Light from straight behind the sphere: its visible side gets ambient only."""
    mat = {"ka": 0.5, "kd": 0.9, "ks": 0.9, "n": 5.0, "Od": [0.8, 0.4, 0.2]}
    scene = parse_scene({
        "render": {"width": 24, "height": 24},
        "camera": {"origin": [0.0, 0.0, 5.0], "target": [0.0, 0.0, 0.0], "up": [0.0, 1.0, 0.0], "fov": 30.0},
        "ambient": [1.0, 1.0, 1.0],
        "lights": [{"type": "directional", "direction": [0.0, 0.0, 1.0], "intensity": [5.0, 5.0, 5.0]}],
        "materials": {"m": mat},
        "objects": [{"type": "sphere", "center": [0.0, 0.0, 0.0], "radius": 1.0, "material": "m"}],
    })
    image = render(scene)
    # Which pixels see the sphere, from the oracle's own rays (not from the image,
    # which would hide a sphere pixel rendered black).
    hit = np.array([[nearest(scene, *pixel_ray(scene, i + 0.5, j + 0.5)) is not None for j in range(24)]
                    for i in range(24)])
    assert 200 < hit.sum() < 300  # a disc of radius ~9.1 pixels: ~262
    expected = np.where(hit[..., None], [0.4, 0.2, 0.1], 0.0)  # Ia·ka·Od, and the black background
    np.testing.assert_allclose(image, expected, rtol=1e-6, atol=0)


@given(st.floats(0.0, 1e4), st.floats(0.0, 10), st.floats(0.0, 10), st.floats(0.0, 10))
def test_foley_fatt_at_most_one(d, c1, c2, c3):
    """fatt = min(1/(c1 + c2·d + c3·d²), 1), in (0, 1]; a zero polynomial (1/0) clamps to 1."""
    f = float(models.fatt_foley(d, c1, c2, c3))
    poly = c1 + c2 * d + c3 * d * d
    expected = 1.0 if poly <= 1 else 1 / poly
    assert 0 < f <= 1
    assert f == pytest.approx(expected, rel=1e-12)


@settings(max_examples=25, deadline=None)
@given(st.lists(light_st, min_size=2, max_size=3), material_st, st.booleans())
def test_lights_add_linearly(lights, mat, shadows):
    """I(A ∪ B) = I(A) + I(B) − I(∅): emission and ambient are counted once."""
    whole = render(sphere_scene(lights, mat, shadows))
    none = render(sphere_scene([], mat, shadows))
    parts = sum(render(sphere_scene([lt], mat, shadows)) - none for lt in lights)
    np.testing.assert_allclose(whole, none + parts, rtol=1e-5, atol=1e-5 * max(1.0, whole.max()))


@settings(max_examples=10, deadline=None)
@given(st.sampled_from([2, 3, 4]), st.lists(light_st, min_size=1, max_size=2), material_st)
def test_k2_spp_is_mean_of_single_sample_images(k, lights, mat):
    """Stratum (a, b) of pixel (i, j) is pixel (k·i + b, k·j + a) of the k-times larger image."""
    scene = sphere_scene(lights, mat, spp=k * k)
    image = render(scene)
    big = render(scene.with_render(width=k * 20, height=k * 16, spp=1))
    singles = [big[b::k, a::k] for b in range(k) for a in range(k)]
    np.testing.assert_allclose(image, np.mean(singles, axis=0), rtol=1e-5, atol=1e-6)


def test_band_and_thread_split_do_not_change_the_image(monkeypatch):
    import phongref.native.pipeline as r

    scene = sphere_scene([{"type": "point", "position": [2.0, 3.0, 4.0], "intensity": [1.0, 1.0, 1.0]}],
                         {"ka": 0.1, "kd": 0.5, "ks": 0.5, "n": 20.0}, shadows=True, size=(40, 30), spp=4)
    whole = render(scene, threads=1)
    monkeypatch.setattr(r, "BAND_SAMPLES", 200)  # bands of whole rows
    np.testing.assert_array_equal(render(scene, threads=2), whole)
    monkeypatch.setattr(r, "BAND_SAMPLES", 50)  # tiles of 12 columns
    rows = []
    np.testing.assert_array_equal(render(scene, threads=2, progress=lambda d, t: rows.append(d)), whole)
    assert rows == sorted(rows) and rows[-1] == 30


def test_models_broadcast_over_any_shape():
    """A (4, 5) grid of cosines and kd against one Od: each element is Ip·kd·Od·max(N·L, 0)."""
    Ip = np.ones((4, 5, 3))
    kd = np.arange(20).reshape(4, 5) / 20
    cosines = np.linspace(-1, 1, 20).reshape(4, 5)
    Od = [1.0, 0.5, 0.25]
    out = models.lambert_diffuse(Ip, kd, Od, cosines)
    assert out.shape == (4, 5, 3)
    for i in range(4):
        for j in range(5):
            # Element by element in plain Python: no broadcasting to get wrong.
            c, k = float(cosines[i, j]), float(kd[i, j])
            expected = [k * od * max(c, 0.0) for od in Od]
            assert out[i, j].tolist() == pytest.approx(expected, rel=1e-12, abs=0), (i, j)
    assert out[3, 4].tolist() == pytest.approx([0.95, 0.475, 0.2375])  # cos = 1, kd = 19/20
    assert not out[:2].any()  # the first 10 cosines are negative: no light
