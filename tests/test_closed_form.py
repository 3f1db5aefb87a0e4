"""Every built-in setup, native image against an independent per-pixel oracle."""

import numpy as np
import pytest
from oracle import pixel_ray, robust_pixel, shade_ray

from phongref import setups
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


@pytest.mark.parametrize("name", setups.names())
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
