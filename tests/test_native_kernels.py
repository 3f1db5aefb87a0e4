"""The numba kernels (phongref.native.kernels) give the bits of the numpy functions they accelerate.

Every test runs the numpy reference (a Geometry built with ``kernels=False``, a
small image, the numpy branch of a function) and the kernel on the same input
and asks for the same float32 numbers, sign of zero included.
"""

import numpy as np
import pytest

from phongref import models, parse_scene, setups
from phongref.native import camera, kernels, pipeline, render, shapes
from phongref.native.hits import Hits
from phongref.native.lights import light_blocked, light_vectors, shadow_origins, shadowed
from phongref.native.pipeline import filter_tile
from phongref.native.shapes import Geometry

f32 = np.float32
RNG = np.random.default_rng(20240612)

OBJECTS = [
    {"type": "sphere", "center": [0.0, 0.0, 0.0], "radius": 1.0, "material": "a"},
    {"type": "rectangle", "material": "b",
     "transform": [{"scale": 3.0}, {"rotate": [1.0, 0.0, 0.0], "angle": -90.0}, {"translate": [0.0, -1.0, 0.0]}]},
    {"type": "sphere", "center": [1.2, 0.3, -1.5], "radius": 0.7, "material": "b"},
    {"type": "rectangle", "material": "a", "transform": [{"scale": [1.5, 0.8, 1.0]}, {"translate": [0.0, 0.0, -3.0]}]},
    # The same sphere again: ties between objects go to the lower index.
    {"type": "sphere", "center": [1.2, 0.3, -1.5], "radius": 0.7, "material": "a"},
]


def scene_of(objects=OBJECTS, lights=None, shadows=False):
    return parse_scene({
        "render": {"width": 64, "height": 48, "shadows": shadows},
        "camera": {"origin": [0.0, 1.0, 5.0], "target": [0.0, 0.0, 0.0], "up": [0.0, 1.0, 0.0]},
        "lights": lights or [{"type": "point", "position": [-2.0, 3.0, 2.0], "intensity": [1.0, 1.0, 1.0]},
                             {"type": "directional", "direction": [0.5, -1.0, -0.3], "intensity": [0.5, 0.5, 0.5]}],
        "materials": {"a": {"kd": 0.7, "ks": 0.3, "n": 20.0}, "b": {"kd": 0.5}},
        "objects": objects,
    })


def soa_unit(n):
    """``n`` random unit directions, ``(n, 3)`` in ``(3, n)`` memory, a few on the axes (parallel to planes)."""
    d = RNG.normal(size=(3, n)).astype(f32)
    d[:, :6] = np.array([[1, 0, 0], [0, 1, 0], [0, 0, 1], [0, 0, -1], [0, -1, 0], [-1, 0, 0]], f32).T
    d /= np.sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2])
    return d.T


def origins(n):
    """Per-ray origins, ``(n, 3)`` in ``(3, n)`` memory: outside, inside and on the unit sphere."""
    o = RNG.uniform(-3, 3, size=(3, n)).astype(f32)
    o[:, :40] = RNG.normal(size=(3, 40)).astype(f32) * f32(0.3)  # inside the first sphere
    o[:, 40:44] = np.array([[1, 0, 0], [0, 1, 0], [0, 0, 1], [0, 0, -1]], f32).T  # on its surface
    return o.T


def camera_hits(scene, geometry) -> Hits:
    """The hits of 128×96 camera rays (thousands: enough for the kernels)."""
    o, d = camera.primary_rays(scene.camera, 128, 96, 1)
    hits = geometry.trace(o, d)[1]
    assert hits.t.size >= 2 * shapes.KERNEL_MIN_RAYS
    return hits


def assert_same(a, b):
    """The same numbers, shapes and dtypes, NaN where NaN, and the same sign of every zero."""
    a, b = np.asarray(a), np.asarray(b)
    assert a.dtype == b.dtype and a.shape == b.shape
    np.testing.assert_array_equal(a, b)
    if a.dtype.kind == "f":
        np.testing.assert_array_equal(np.signbit(a), np.signbit(b))


def assert_same_hits(got: tuple[np.ndarray, Hits], want: tuple[np.ndarray, Hits]):
    assert_same(got[0], want[0])
    g, w = got[1], want[1]
    for name in ("t", "p", "ng", "ns", "front", "v", "material", "obj", "prim", "n"):
        assert_same(getattr(g, name), getattr(w, name))
    for name in ("bary", "uv"):
        if getattr(w, name) is None:
            assert getattr(g, name) is None
        else:
            assert_same(getattr(g, name), getattr(w, name))


@pytest.mark.parametrize("shared", [True, False])
@pytest.mark.parametrize("want_uv", [False, True])
def test_nearest_hits_and_hit_record_match_numpy(shared, want_uv):
    scene = scene_of()
    d = soa_unit(4096)
    o = np.asarray([0.0, 1.0, 5.0], f32) if shared else origins(4096)
    got = Geometry(scene, kernels=True).trace(o, d, want_uv=want_uv)
    want = Geometry(scene, kernels=False).trace(o, d, want_uv=want_uv)
    assert 0 < got[0].size < d.shape[0]  # hits and misses
    assert_same_hits(got, want)


def test_a_ray_tangent_at_the_surface_and_every_ray_a_hit():
    """Degenerate roots (0/0 on the sphere's surface) miss in both; a tile where everything hits."""
    scene = scene_of([OBJECTS[0]])
    o = np.zeros((3, 2048), f32).T.copy(order="F")
    o[:, 0] = 1  # on the unit sphere, rays along ±y and ±z graze it
    d = np.zeros((3, 2048), f32).T
    d[0::2, 1] = 1
    d[1::2, 2] = -1
    assert_same_hits(Geometry(scene, kernels=True).trace(o, d), Geometry(scene, kernels=False).trace(o, d))
    inside = np.zeros(3, f32)  # from the centre every ray hits: no compaction
    d = soa_unit(2048)
    got = Geometry(scene, kernels=True).trace(inside, d)
    assert got[0].size == 2048
    assert_same_hits(got, Geometry(scene, kernels=False).trace(inside, d))


def test_meshes_keep_object_order_with_the_analytic_kernel():
    """A mesh before and after the analytic objects: the nearest hit, ties to the lower index."""
    mesh = {"type": "mesh", "material": "a", "generate": {"kind": "uv_sphere", "rings": 8, "segments": 12},
            "transform": [{"scale": 0.7}, {"translate": [1.2, 0.3, -1.5]}]}
    for objects in ([mesh, *OBJECTS], [*OBJECTS, mesh]):
        scene = scene_of(objects)
        d = soa_unit(4096)
        o = np.asarray([0.0, 1.0, 5.0], f32)
        assert_same_hits(Geometry(scene, kernels=True).trace(o, d), Geometry(scene, kernels=False).trace(o, d))


@pytest.mark.parametrize("t_max", ["inf", "array", 2.5])
def test_occlusion_matches_numpy(t_max):
    scene = scene_of()
    n = 4096
    o, d = origins(n), soa_unit(n)
    tm = {"inf": f32(np.inf), "array": RNG.uniform(0.1, 6, n).astype(f32), 2.5: 2.5}[t_max]
    kern, ref = Geometry(scene, kernels=True), Geometry(scene, kernels=False)
    assert_same(kern.occluded(o, d, tm), ref.occluded(o, d, tm))
    # Rays leaving an object: skipped where they are more than a quarter of the batch, else traced.
    for share in (0.9, 0.1):
        start = np.where(RNG.random(n) < share, RNG.integers(0, len(OBJECTS), n), -1).astype(np.int32)
        assert_same(kern.occluded(o, d, tm, start), ref.occluded(o, d, tm, start))


def test_shadow_rays_match_shadow_origins_and_shadowed():
    scene = scene_of(shadows=True)
    kern, ref = Geometry(scene, kernels=True), Geometry(scene, kernels=False)
    hits = camera_hits(scene, ref)
    for light in scene.lights:
        L, _, _, _ = light_vectors(light, hits.p, hits.n, hits.v)
        want = shadowed(ref, shadow_origins(hits.p, hits.ng, L), light, hits.obj)
        assert_same(light_blocked(kern, hits.p, hits.ng, L, light, hits.obj), want)
        assert want.any() and not want.all()


def test_light_vectors_match_numpy():
    scene = scene_of()
    geometry = Geometry(scene, kernels=True)
    hits = camera_hits(scene, Geometry(scene, kernels=False))
    P = hits.p.copy(order="K")
    P[:3] = np.asarray(scene.lights[0].position, f32)  # a light on the surface: held distance, L = 0
    for light in scene.lights:
        L, dist, N_dot_L, L_dot_V = light_vectors(light, P, hits.n, hits.v, geometry)
        L0, dist0, N_dot_L0, none = light_vectors(light, P, hits.n, hits.v)
        assert none is None
        assert_same(L, L0)
        assert_same(N_dot_L, N_dot_L0)
        assert_same(L_dot_V, models.dot(L, hits.v))
        if dist0 is None:
            assert dist is None
        else:
            assert_same(dist, dist0)


@pytest.mark.parametrize("k", [1, 2, 4])
def test_film_tile_is_the_numpy_box_filter(k):
    nr, nc = 7, 13
    count = k * k * nr * nc
    radiance = RNG.random((3, count)).astype(f32) * f32(3)
    radiance[:, :5] = -0.0  # the sum starts from +0, as numpy's
    background = np.asarray([0.25, 0.5, 0.75], f32)
    for hit_share in (0.0, 0.4, 1.0):
        idx = np.flatnonzero(RNG.random(count) < hit_share)
        full = np.empty_like(radiance)
        full[:] = background[:, None]
        full[:, idx] = radiance[:, idx]
        out = np.zeros((nr + 2, nc + 3, 3), f32)  # a strided view, as the image's tile
        kernels.film_tile(np.ascontiguousarray(radiance[:, idx]), idx, count, background, k, f32(1 / (k * k)),
                          out[1:-1, 2:-1])
        assert_same(out[1:-1, 2:-1], filter_tile(full, k, nr, nc))
        assert not out[0].any() and not out[:, :2].any()


def test_camera_rays_match_numpy(monkeypatch):
    cam = setups.load("phong").camera
    for rows, cols, k in ((slice(0, 48), slice(0, 64), 4), (slice(5, 9), slice(3, 60), 3)):
        monkeypatch.setattr(camera, "kernels_pay", lambda samples: True)
        o1, d1 = camera.primary_rays(cam, 64, 48, k, rows, cols)
        monkeypatch.setattr(camera, "kernels_pay", lambda samples: False)
        o0, d0 = camera.primary_rays(cam, 64, 48, k, rows, cols)
        assert_same(o1, o0)
        assert_same(d1, d0)
        assert d1.T.flags.c_contiguous  # (3, N) memory, as the numpy version gives


@pytest.mark.parametrize("name", ["emissive", "depth_cue", "attenuation_foley", "phong_coloured", "blinn",
                                  "multiple_lights", "shadows", "texture_checkerboard", "bump_sine",
                                  "mesh_shadows", "whitted_tir"])
def test_renders_with_kernels_are_the_numpy_renders(monkeypatch, name):
    """A whole render, its sample image and its term images, with and without the kernels."""
    scene = setups.load(name)
    scene = scene.with_render(width=48, height=36, spp=4 if scene.render.integrator == "local" else 1)
    out = {}
    calls = []
    for kernel in ("nearest_analytic", "film_tile"):
        real = getattr(kernels, kernel)
        monkeypatch.setattr(kernels, kernel, lambda *a, real=real, kernel=kernel: (calls.append(kernel), real(*a))[1])
    for on in (False, True):
        monkeypatch.setattr(shapes, "kernels_pay", lambda samples, on=on: on)
        monkeypatch.setattr(camera, "kernels_pay", lambda samples, on=on: on)
        out[on] = (render(scene), pipeline.render_samples(scene).samples, pipeline.render_terms(scene))
        assert bool(calls) == on  # the kernels ran, or did not
    assert ("film_tile" in calls) == (scene.render.integrator == "local")
    assert_same(out[True][0], out[False][0])
    assert_same(out[True][1], out[False][1])
    for term, image in out[False][2].items():
        assert_same(out[True][2][term], image)


@pytest.mark.parametrize("dtype", [np.float32, np.float64])
def test_lit_power_is_the_power_of_the_whole_array(dtype):
    """Raising only the lit cosines in (0, 1) above the underflow: the bits of ``c**n · lit`` with the
    whole array raised by the same power (phongref.elementary's)."""
    n_samples = 1 << 16
    c = RNG.uniform(-0.2, 1.2, n_samples).astype(dtype)
    c[::5] = RNG.uniform(0, 0.15, c[::5].size)  # results near and below the smallest subnormal
    c[::7], c[::11], c[::13] = 0, 1, np.nan
    c = np.fmin(np.fmax(c, 0), 1)
    lit = RNG.random(n_samples) < 0.8
    exponents = (np.float32(1), np.float32(2), np.float32(27), np.float32(40), np.float32(4000), np.float32(1e6),
                 RNG.uniform(0.5, 300, n_samples).astype(np.float32), np.asarray(2.0), np.asarray(3))
    for n in exponents:
        n = np.asarray(n)
        want = models._power(c, n) * lit
        assert_same(models._lit_power(c, n, lit), want)
    # Scalars and arrays that broadcast the other way take the plain power.
    assert_same(models._lit_power(np.asarray(0.5), np.asarray(2.0), np.asarray(True)), np.asarray(0.25))
