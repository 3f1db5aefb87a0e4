"""Every built-in setup, native image against an independent per-pixel oracle."""

import math

import numpy as np
import pytest
from oracle import pixel_ray, robust_pixel, shade_ray, tilted_light_centre, tilted_light_scene

from phongref import models, parse_scene, setups
from phongref.native import render

RTOL = 1e-5


def chosen_pixels(scene, count=40):
    """A deterministic spread of pixels whose value is not an edge case."""
    h, w = scene.render.height, scene.render.width
    rng = np.random.default_rng(1234)
    picks = []
    for _ in range(2000):
        i, j = int(rng.integers(h)), int(rng.integers(w))
        if robust_pixel(scene, i, j):
            picks.append((i, j))
        if len(picks) == count:
            break
    return picks


# The oracle has no texture lookups, bump or normal maps: those are held to hand-computed texels
# (test_textures.py), to Blinn's formula written out (test_bump.py) and to the frame by hand (test_normal_maps.py).
@pytest.mark.parametrize("name", [n for n in setups.names() if not any(
    m.textures or m.perturbed for m in setups.load(n).materials.values())])
def test_setup_matches_closed_form(name):
    scene = setups.load(name).with_render(width=96, height=72, spp=1)
    image = render(scene)
    pixels = chosen_pixels(scene)
    assert len(pixels) >= 30
    lit = 0
    for i, j in pixels:
        expected = np.array(shade_ray(scene, *pixel_ray(scene, i + 0.5, j + 0.5)))
        got = image[i, j].astype(np.float64)
        np.testing.assert_allclose(got, expected, rtol=RTOL, atol=RTOL * max(1e-3, expected.max()),
                                   err_msg=f"{name} pixel (row {i}, col {j})")
        lit += expected.max() > 0
    assert lit > 0, "the chosen pixels should see some light"


def test_oracle_reaches_highlights():
    """The phong check includes pixels inside the highlight, where (R·V)^n matters."""
    scene = setups.load("phong").with_render(width=96, height=96, spp=1)
    image = render(scene)
    i, j = np.unravel_index(image[..., 1].argmax(), image.shape[:2])
    expected = shade_ray(scene, *pixel_ray(scene, i + 0.5, j + 0.5))
    mat = scene.materials["plastic"]
    # The green channel of the red plastic is almost all highlight here.
    assert expected[1] > scene.ambient[1] * mat.ka * mat.Od[1] + 0.3
    np.testing.assert_allclose(image[i, j], expected, rtol=RTOL)


@pytest.mark.parametrize("theta", [30.0, 60.0, 80.0])
def test_lobe_cosines_closed_form(theta):
    """With V = N: R·V = cos θ, N·H = cos(θ/2) (H bisects the angle θ between L and V)."""
    c = math.cos(math.radians(theta))
    assert float(models.reflect_dot_view(c, 1.0, c)) == pytest.approx(c, rel=1e-12)
    assert float(models.halfway_dot_normal(c, 1.0, c)) == pytest.approx(math.cos(math.radians(theta / 2)),
                                                                          rel=1e-12)


@pytest.mark.parametrize("lobe", ["blinn", "phong"])
def test_blinn_uses_the_halfway_vector(lobe):
    """Light 60° off the normal, viewer on it: Blinn's highlight is ks·cos(30°)^n = 0.142,
    Phong's ks·cos(60°)^n = 0.00059; the renders must give each its own."""
    scene = parse_scene(tilted_light_scene(lobe, 60.0), f"<tilted light, {lobe}>")
    got = render(scene)[4, 4].astype(np.float64)
    expected = np.array(tilted_light_centre(lobe, 60.0))
    other = np.array(tilted_light_centre("phong" if lobe == "blinn" else "blinn", 60.0))
    assert np.abs(expected - other).min() > 0.1  # the two lobes really differ here
    np.testing.assert_allclose(got, expected, rtol=1e-6)
