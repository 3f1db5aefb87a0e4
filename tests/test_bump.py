"""Blinn's bump mapping: the perturbed normal against Blinn's formula written out, both renderers, misuse."""

import math

import numpy as np
import png
import pytest

from phongref import SceneError, parse_scene, setups
from phongref.compare import compare_samples
from phongref.mitsuba.render import render_mitsuba_samples
from phongref.native import render_samples
from phongref.native.camera import primary_rays
from phongref.native.materials import ShadingTables
from phongref.native.shading import perturbed
from phongref.native.shapes import Geometry

# A ramp of 5 texels, codes 0, 50, …, 200 (raw): bilinear inside is h(u) = (50/255)·(5u − ½), slope 250/255.
RAMP_SLOPE = 250 / 255


@pytest.fixture
def ramp(tmp_path):
    path = tmp_path / "ramp.png"
    png.from_array(np.array([[0, 50, 100, 150, 200]] * 3, np.uint8), "L").save(str(path))
    return str(path)


def scene(objects, bump, size=(40, 30), spp=1, lights=None):
    return parse_scene({
        "render": {"width": size[0], "height": size[1], "spp": spp}, "ambient": [0.2, 0.2, 0.2],
        "camera": {"origin": [0.1, 0.4, 4.0], "target": [0.0, 0.0, 0.0], "up": [0.0, 1.0, 0.0]},
        "lights": lights or [{"type": "point", "position": [-2.0, 3.0, 4.0], "intensity": [1.0, 1.0, 1.0]}],
        "materials": {"m": {"ka": 0.2, "kd": 0.6, "ks": 0.4, "n": 20.0, **({"bump": bump} if bump else {})}},
        "objects": objects}, "<bump test>")


def hits_of(s):
    geometry, tables = Geometry(s), ShadingTables.from_scene(s)
    o, d = primary_rays(s.camera, s.render.width, s.render.height, 1)
    _, hits = geometry.trace(o, d, want_uv=True)
    return hits, perturbed(hits, tables, geometry)


def blinn(n, Pu, Pv, Fu, Fv):
    """Blinn 1978: N' = N + [Fu (N × Pv) − Fv (N × Pu)]/|N|, N = |Pu × Pv|·n."""
    N = np.linalg.norm(np.cross(Pu, Pv)) * n
    Np = N + (Fu * np.cross(N, Pv) - Fv * np.cross(N, Pu)) / np.linalg.norm(N)
    return Np / np.linalg.norm(Np)


def inside(uv):  # away from the ramp's ends, where clamping makes h constant
    return (uv[:, 0] > 0.12) & (uv[:, 0] < 0.88)


def test_the_bumped_normal_of_a_plane_is_blinns(ramp):
    scale = 0.3
    rect = {"type": "rectangle", "material": "m", "transform": [{"scale": [1.5, 1.2, 1.0]},
                                                                  {"rotate": [1.0, 0.0, 0.0], "angle": -40.0}]}
    s = scene([rect], {"bitmap": ramp, "scale": scale, "wrap": "clamp"})
    hits, out = hits_of(s)
    ok = inside(hits.uv)
    assert ok.sum() > 100
    c, sn = math.cos(math.radians(-40)), math.sin(math.radians(-40))
    R = np.array([[1, 0, 0], [0, c, -sn], [0, sn, c]])
    Pu, Pv = R @ np.array([3.0, 0, 0]), R @ np.array([0, 2.4, 0])  # uv = ((x+1)/2, (y+1)/2)
    n = R @ np.array([0.0, 0.0, 1.0])
    expected = blinn(n, Pu, Pv, scale * RAMP_SLOPE, 0.0)  # dF/du = scale · slope
    assert np.abs(out.ns[ok] - expected).max() < 2e-6


def test_the_bumped_normal_of_a_sphere_is_that_of_the_displaced_sphere(ramp):
    # Independent of Blinn's algebra: the normal of P + F·n by finite differences of the displaced
    # surface itself, P(u, v) = r·(sin θ cos φ, sin θ sin φ, cos θ), φ = 2πu, θ = πv (Mitsuba's uv).
    # Blinn keeps the first order in F: with a small F the two agree closely, and the bump's tilt is
    # much larger than their difference (so a wrong sign or frame would show).
    scale, r = 0.002, 1.1
    s = scene([{"type": "sphere", "center": [0.0, 0.0, 0.0], "radius": r, "material": "m"}],
              {"bitmap": ramp, "scale": scale, "wrap": "clamp"})
    hits, out = hits_of(s)
    ok = np.flatnonzero(inside(hits.uv))
    assert ok.size > 100

    def displaced(u, v):
        n = np.array([math.sin(math.pi * v) * math.cos(2 * math.pi * u),
                      math.sin(math.pi * v) * math.sin(2 * math.pi * u), math.cos(math.pi * v)])
        height = (50 / 255) * (5 * u - 0.5)  # the ramp's bilinear interpolant, inside
        return r * n + scale * height * n

    worst_error, smallest_tilt = 0.0, math.inf
    for i in ok[::7]:
        u, v = (float(x) for x in hits.uv[i])
        e = 1e-5
        du = (displaced(u + e, v) - displaced(u - e, v)) / (2 * e)
        dv = (displaced(u, v + e) - displaced(u, v - e)) / (2 * e)
        truth = np.cross(du, dv)
        n0 = hits.ns[i].astype(float)
        truth *= np.sign(truth @ n0)
        truth /= np.linalg.norm(truth)
        tilt = np.linalg.norm(truth - n0)
        worst_error = max(worst_error, float(np.linalg.norm(out.ns[i] - truth)) / tilt)
        smallest_tilt = min(smallest_tilt, tilt)
    assert smallest_tilt > 1e-4 and worst_error < 0.02, (worst_error, smallest_tilt)


def test_a_constant_height_changes_nothing(tmp_path):
    path = tmp_path / "flat.png"
    png.from_array(np.full((4, 4), 77, np.uint8), "L").save(str(path))
    ball = [{"type": "sphere", "center": [0.0, 0.0, 0.0], "radius": 1.0, "material": "m"}]
    a = render_samples(scene(ball, {"bitmap": str(path), "scale": 0.5}))
    b = render_samples(scene(ball, None))
    assert np.abs(a.samples - b.samples).max() < 5e-6  # the normal rounded once more: (R·V)^20 amplifies it


@pytest.mark.parametrize("objects", [
    [{"type": "sphere", "center": [0.0, 0.0, 0.0], "radius": 1.0, "material": "m"}],
    [{"type": "rectangle", "material": "m", "transform": [{"scale": 2.0}, {"rotate": [1.0, 0.0, 0.0], "angle": -70.0}]}],
], ids=["sphere", "rectangle"])
def test_native_equals_mitsubas_bumpmap(tmp_path, objects):
    rng = np.random.default_rng(5)
    path = tmp_path / "h.png"
    png.from_array(rng.integers(0, 256, (12, 12)).astype(np.uint8), "L").save(str(path))
    s = scene(objects, {"bitmap": str(path), "scale": 0.02, "tiling": [2.0, 1.0]}, size=(48, 36), spp=4)
    c = compare_samples("bump", render_samples(s), render_mitsuba_samples(s), scene=s)
    assert c.passed, [x.describe() for x in c.failures]


@pytest.mark.parametrize("bump, obj, key, words", [
    ({"bitmap": "/no/such.png"}, None, "materials.m.bump.bitmap", "no such texture file"),
    ({"procedural": "wobble"}, None, "materials.m.bump.procedural", "must be one of sine, noise"),
    ({"procedural": "noise", "frequency": 2.5}, None, "materials.m.bump.frequency[0]", "whole number"),
    ({"procedural": "sine", "frequency": [0.0, 1.0]}, None, "materials.m.bump.frequency[0]", ""),
    ({"procedural": "sine", "bitmap": "RAMP"}, None, "materials.m.bump", "exactly one"),
    ({"procedural": "sine", "scale": 0.1}, None, "materials.m.bump.scale", "unknown key"),
    ({"bitmap": "RAMP", "scale": "big"}, None, "materials.m.bump.scale", ""),
    ({"bitmap": "RAMP", "filter": "nearest"}, None, "materials.m.bump.filter", "would change nothing"),
    ({"bitmap": "RAMP"}, {"type": "mesh", "material": "m", "generate": {"kind": "grid"}, "shading": "flat"},
     "objects[0].shading", "use shading = \"phong\""),
    ({"bitmap": "RAMP"}, {"type": "rectangle", "material": "m", "transform": [{"scale": [-1.0, 1.0, 1.0]}]},
     "objects[0].transform", "mirror"),
    # Issue 18: beyond what float32 resolves alike in both renderers (max_rel 0.99 at 1e6).
    ({"procedural": "sine", "amplitude": 1e6}, None, "materials.m.bump.amplitude", "must be <= 100, got 1e+06"),
    ({"procedural": "noise", "amplitude": -101.0}, None, "materials.m.bump.amplitude", "must be >= -100, got -101"),
    ({"bitmap": "RAMP", "scale": 1e6}, None, "materials.m.bump.scale", "must be <= 100, got 1e+06"),
    ({"procedural": "sine", "frequency": 1000.0}, None, "materials.m.bump.frequency[0]", "must be <= 256, got 1000"),
    ({"procedural": "sine", "seed": 3}, None, "materials.m.bump.seed",
     "unknown key (known here: amplitude, frequency, procedural)"),
    ({"bitmap": "RAMP", "tiling": [1000.0, 1.0]}, None, "materials.m.bump.tiling",
     "(5x3) at tiling [1000, 1] puts 5000 texels in a unit of uv, more than the 4096"),
])
def test_bad_bump_maps_are_one_error_naming_the_key(ramp, bump, obj, key, words):
    bump = {k: (ramp if v == "RAMP" else v) for k, v in bump.items()}
    with pytest.raises(SceneError) as info:
        scene([obj or {"type": "sphere", "center": [0.0, 0.0, 0.0], "radius": 1.0, "material": "m"}], bump)
    assert info.value.key == key and words in str(info.value) and "\n" not in str(info.value), str(info.value)


def test_bumps_at_their_bounds_are_accepted(ramp):
    sphere = [{"type": "sphere", "center": [0.0, 0.0, 0.0], "radius": 1.0, "material": "m"}]
    assert scene(sphere, {"procedural": "sine", "amplitude": -100.0, "frequency": 256.0}).materials["m"].bump.scale == -100
    assert scene(sphere, {"bitmap": ramp, "scale": 100.0}).materials["m"].bump.scale == 100


# ----------------------------------------------------------------------------- procedural heights


def test_procedural_slopes_are_the_derivatives_of_the_heights():
    from phongref import heights
    from phongref.scene import ProceduralHeight

    uv = np.random.default_rng(2).random((500, 2)) * 3 - 1  # outside [0, 1] too: the fields tile
    e = 1e-6
    for h in (ProceduralHeight("sine", (3.0, 5.0)), ProceduralHeight("noise", (8.0, 4.0), seed=11)):
        F, Fu, Fv = heights.procedural_height(h, uv, 0.7)
        fu = (heights.procedural_height(h, uv + [e, 0], 0.7)[0] - heights.procedural_height(h, uv - [e, 0], 0.7)[0])
        fv = (heights.procedural_height(h, uv + [0, e], 0.7)[0] - heights.procedural_height(h, uv - [0, e], 0.7)[0])
        assert np.abs(fu / (2 * e) - Fu).max() < 1e-6 * np.abs(Fu).max() + 1e-6
        assert np.abs(fv / (2 * e) - Fv).max() < 1e-6 * np.abs(Fv).max() + 1e-6
        # Tiles the unit square: a sphere's seam and a repeated floor show nothing.
        np.testing.assert_allclose(heights.procedural_height(h, uv + [1.0, 0.0], 0.7)[0], F, atol=1e-9)
        np.testing.assert_allclose(heights.procedural_height(h, uv + [0.0, 1.0], 0.7)[0], F, atol=1e-9)


def test_sine_height_is_the_closed_form():
    from phongref.heights import sine_height

    u, v = 0.1, 0.3
    F, Fu, Fv = sine_height(np.array([[u, v]]), (2.0, 3.0), 0.5)
    assert F[0] == pytest.approx(0.5 * math.sin(4 * math.pi * u) * math.sin(6 * math.pi * v), abs=1e-15)
    assert Fu[0] == pytest.approx(0.5 * 4 * math.pi * math.cos(4 * math.pi * u) * math.sin(6 * math.pi * v))
    assert Fv[0] == pytest.approx(0.5 * 6 * math.pi * math.sin(4 * math.pi * u) * math.cos(6 * math.pi * v))


def test_noise_is_zero_on_its_lattice_seeded_and_bounded():
    from phongref.heights import gradient_noise

    lattice = np.stack(np.meshgrid(np.arange(9) / 8, np.arange(5) / 4), -1).reshape(-1, 2)
    assert np.abs(gradient_noise(lattice, (8, 4), 1.0, 3)[0]).max() < 1e-12
    uv = np.random.default_rng(4).random((4000, 2))
    a, b = gradient_noise(uv, (8, 4), 1.0, 3)[0], gradient_noise(uv, (8, 4), 1.0, 4)[0]
    assert np.abs(a - b).max() > 0.1  # another seed, another field
    assert np.abs(a).max() <= 1.0 and a.std() > 0.1  # 2-D gradient noise with these gradients: |n| ≤ 1
    # One corner's contribution by hand: inside cell (0, 0) near its corner (0, 0), n ≈ g00·(fx, fy).
    from phongref.heights import GRADIENTS, noise_permutation

    perm = noise_permutation(3)
    g = GRADIENTS[perm[perm[0] % 256] % 8]
    x = np.array([[1e-4 / 8, 2e-4 / 4]])
    assert gradient_noise(x, (8, 4), 1.0, 3)[0][0] == pytest.approx(g @ [1e-4, 2e-4], rel=1e-3)


def test_the_sine_bumped_normal_of_a_plane_is_blinns():
    amplitude = 0.05
    rect = {"type": "rectangle", "material": "m", "transform": [{"scale": [1.5, 1.2, 1.0]},
                                                                  {"rotate": [1.0, 0.0, 0.0], "angle": -40.0}]}
    s = scene([rect], {"procedural": "sine", "frequency": [2.0, 1.0], "amplitude": amplitude})
    hits, out = hits_of(s)
    c, sn = math.cos(math.radians(-40)), math.sin(math.radians(-40))
    R = np.array([[1, 0, 0], [0, c, -sn], [0, sn, c]])
    Pu, Pv, n = R @ np.array([3.0, 0, 0]), R @ np.array([0, 2.4, 0]), R @ np.array([0.0, 0.0, 1.0])
    worst = 0.0
    for i in range(0, hits.t.size, 5):
        u, v = (float(x) for x in hits.uv[i])
        Fu = amplitude * 4 * math.pi * math.cos(4 * math.pi * u) * math.sin(2 * math.pi * v)
        Fv = amplitude * 2 * math.pi * math.sin(4 * math.pi * u) * math.cos(2 * math.pi * v)
        worst = max(worst, float(np.abs(out.ns[i] - blinn(n, Pu, Pv, Fu, Fv)).max()))
    assert worst < 2e-6


def test_the_noise_bumped_sphere_is_the_displaced_sphere():
    # The normal of P + F·n, F = A·noise, by finite differences of the displaced surface itself.
    from phongref.heights import gradient_noise

    A, r = 0.001, 1.1
    s = scene([{"type": "sphere", "center": [0.0, 0.0, 0.0], "radius": r, "material": "m"}],
              {"procedural": "noise", "frequency": [8.0, 4.0], "amplitude": A, "seed": 5})
    hits, out = hits_of(s)

    def displaced(u, v):
        n = np.array([math.sin(math.pi * v) * math.cos(2 * math.pi * u),
                      math.sin(math.pi * v) * math.sin(2 * math.pi * u), math.cos(math.pi * v)])
        return (r + A * gradient_noise(np.array([[u, v]]), (8, 4), 1.0, 5)[0][0]) * n

    worst, tilts = 0.0, []
    for i in range(0, hits.t.size, 7):
        u, v = (float(x) for x in hits.uv[i])
        if not 0.1 < v < 0.9:
            continue
        e = 1e-5
        truth = np.cross((displaced(u + e, v) - displaced(u - e, v)) / (2 * e),
                         (displaced(u, v + e) - displaced(u, v - e)) / (2 * e))
        n0 = hits.ns[i].astype(float)
        truth = truth * np.sign(truth @ n0) / np.linalg.norm(truth)
        tilt = np.linalg.norm(truth - n0)
        if tilt > 1e-3:
            tilts.append(tilt)
            worst = max(worst, float(np.linalg.norm(out.ns[i] - truth)) / tilt)
    assert len(tilts) > 50 and worst < 0.02, (worst, len(tilts))


@pytest.mark.parametrize("bump", [
    {"procedural": "sine", "frequency": [6.0, 3.0], "amplitude": 0.02},
    {"procedural": "noise", "frequency": [8.0, 4.0], "amplitude": 0.03, "seed": 7},
], ids=["sine", "noise"])
@pytest.mark.parametrize("objects", [
    [{"type": "sphere", "center": [0.0, 0.0, 0.0], "radius": 1.0, "material": "m"}],
    [{"type": "rectangle", "material": "m", "transform": [{"rotate": [1.0, 0.0, 0.0], "angle": -30.0}]}],
    [{"type": "mesh", "material": "m", "generate": {"kind": "torus"},
      "transform": [{"rotate": [1.0, 0.0, 0.0], "angle": 60.0}]}],
], ids=["sphere", "rectangle", "mesh"])
def test_procedural_bumps_equal_mitsubas(objects, bump):
    s = scene(objects, bump, size=(48, 36), spp=4)
    c = compare_samples("bump", render_samples(s), render_mitsuba_samples(s), scene=s)
    assert c.passed, [x.describe() for x in c.failures]


def test_a_bumped_mesh_uses_its_triangles_uv_tangents():
    # A grid's triangles have uv = ((x+1)/2, (y+1)/2): dp_du = (2, 0, 0), dp_dv = (0, 2, 0) on every face.
    s = scene([{"type": "mesh", "material": "m", "generate": {"kind": "grid", "nx": 3, "ny": 2},
                "transform": [{"scale": [1.5, 1.2, 1.0]}]}],
              {"procedural": "sine", "frequency": [2.0, 1.0], "amplitude": 0.05})
    hits, out = hits_of(s)
    Pu, Pv, n = np.array([3.0, 0, 0]), np.array([0, 2.4, 0]), np.array([0.0, 0.0, 1.0])
    worst = 0.0
    for i in range(0, hits.t.size, 5):
        u, v = (float(x) for x in hits.uv[i])
        Fu = 0.05 * 4 * math.pi * math.cos(4 * math.pi * u) * math.sin(2 * math.pi * v)
        Fv = 0.05 * 2 * math.pi * math.sin(4 * math.pi * u) * math.cos(2 * math.pi * v)
        worst = max(worst, float(np.abs(out.ns[i] - blinn(n, Pu, Pv, Fu, Fv)).max()))
    assert worst < 2e-6


def test_a_spheres_v_is_accurate_next_to_its_poles():
    # arccos(q_z) rounds to 0 within ~3e-4 rad of a pole in float32; v = θ/π must not.
    from phongref.native.shapes import unit_angle_z

    eps = np.array([1e-6, 6.4e-4, 1e-2, 0.5])
    q = np.stack([np.sin(eps), np.zeros_like(eps), np.cos(eps)], axis=1).astype(np.float32)
    np.testing.assert_allclose(unit_angle_z(q), eps, rtol=1e-6)
    south = q * np.array([1, 1, -1], np.float32)
    np.testing.assert_allclose(unit_angle_z(south), np.pi - eps, rtol=1e-6)


def test_a_bumped_sphere_agrees_at_a_sample_next_to_its_pole():
    # Found by a hostile pass: at 97x61x9 one sample 6.4e-4 rad from bump_sine's +z pole was lit
    # natively (v = 0 from arccos) and not in Mitsuba (v = 2.05e-4), 0.19 of the maximum apart.
    s = setups.load("bump_sine").with_render(width=97, height=61, spp=9)
    c = compare_samples("bump_sine", render_samples(s), render_mitsuba_samples(s), scene=s)
    assert c.passed, [x.describe() for x in c.failures]
