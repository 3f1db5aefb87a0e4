"""Flat, Gouraud and Phong shading of meshes, held against closed forms and Mitsuba's built-ins.

The expected values are computed here in float64 from the scene's own
numbers (Foley's model written out again, rays and barycentrics found by a
plain Möller–Trumbore test), never from phongref's renderer.
"""

import math

import numpy as np
import pytest
from oracle import pixel_ray

from phongref import parse_scene
from phongref.mitsuba.render import render_mitsuba_samples
from phongref.native import render_samples
from phongref.native.camera import primary_rays
from phongref.native.materials import ShadingTables
from phongref.native.shading import shade_hits
from phongref.native.shapes import Geometry

MATERIAL = {"ka": 0.2, "kd": 0.6, "ks": 0.4, "n": 12.0, "Od": [0.8, 0.3, 0.2], "Os": [1.0, 0.9, 0.8]}
LIGHT = {"type": "point", "position": [-3.0, 4.0, 4.0], "intensity": [20.0, 20.0, 20.0],
         "attenuation": "inverse_square"}
SPHERE = {"kind": "uv_sphere", "rings": 6, "segments": 8, "radius": 1.0}


def scene(objects, *, shadows=False, size=(48, 36), spp=4, lights=(LIGHT,), materials=None, **top):
    return parse_scene({
        "ambient": [0.5, 0.5, 0.5],
        "render": {"width": size[0], "height": size[1], "spp": spp, "shadows": shadows},
        "camera": {"origin": [0.3, 1.0, 5.0], "target": [0.0, 0.0, 0.0], "up": [0.0, 1.0, 0.0], "fov": 40.0},
        "lights": list(lights), "materials": materials or {"m": MATERIAL}, "objects": objects, **top},
        "<shading test>")


def mesh(shading, generate=SPHERE, **extra):
    return {"type": "mesh", "material": "m", "shading": shading, "generate": generate, **extra}


def model(p, n, s, visible=(True,)):
    """Foley's eq. 16.15 at point p with normal n (turned to the eye), float64, inverse-square lights."""
    m, eye = s.materials["m"], np.asarray(s.camera.origin, float)
    Od, Os = np.asarray(m.Od, float), np.asarray(m.Os, float)
    v = eye - p
    v /= np.linalg.norm(v)
    n = n / np.linalg.norm(n)
    if n @ v < 0:
        n = -n
    out = np.asarray(s.ambient, float) * m.ka * Od
    for light, lit in zip(s.lights, visible, strict=True):
        to = np.asarray(light.position, float) - p
        d = np.linalg.norm(to)
        L = to / d
        NL = n @ L
        if NL <= 0 or not lit:
            continue
        R = 2 * NL * n - L
        Ip = np.asarray(light.intensity, float) / d**2
        out = out + Ip * (m.kd * Od * NL + m.ks * Os * max(R @ v, 0.0) ** m.n)
    return out


def barycentrics(o, d, a, b, c):
    """(t, b1, b2) of the ray o + t·d in triangle (a, b, c), float64 Möller–Trumbore."""
    e1, e2 = b - a, c - a
    pv = np.cross(d, e2)
    inv = 1.0 / (e1 @ pv)
    tv = o - a
    b1 = (tv @ pv) * inv
    qv = np.cross(tv, e1)
    return (e2 @ qv) * inv, b1, (d @ qv) * inv


def nearest_triangle(o, d, v, faces):
    """(index, b1, b2) of the nearest triangle the ray o + t·d hits, brute force in float64."""
    a, e1, e2 = v[faces[:, 0]], v[faces[:, 1]] - v[faces[:, 0]], v[faces[:, 2]] - v[faces[:, 0]]
    pv = np.cross(d, e2)
    with np.errstate(divide="ignore", invalid="ignore"):
        inv = 1.0 / np.einsum("ij,ij->i", e1, pv)
        tv = o - a
        b1 = np.einsum("ij,ij->i", tv, pv) * inv
        qv = np.cross(tv, e1)
        b2 = qv @ d * inv
        t = np.einsum("ij,ij->i", e2, qv) * inv
    t = np.where((b1 >= 0) & (b2 >= 0) & (b1 + b2 <= 1) & (t > 0), t, np.inf)
    k = int(np.argmin(t))
    assert np.isfinite(t[k])
    return k, b1[k], b2[k]


def gouraud_worst_error(s, out, at_vertex, every):
    """Largest |sample − Σ b_i·I_i| over the mesh's samples, the triangle and b_i found here."""
    o = s.objects[0]
    v = o.vertices.astype(float)
    rows = mesh_samples(out)
    assert len(rows) > 500
    worst = 0.0
    for r, c in rows[::every]:
        f_index, b1, b2 = nearest_triangle(*sample_ray(s, out.k, r, c), v, o.faces)
        f = o.faces[f_index]
        expected = (1 - b1 - b2) * at_vertex[f[0]] + b1 * at_vertex[f[1]] + b2 * at_vertex[f[2]]
        worst = max(worst, float(np.abs(out.samples[r, c] - expected).max()))
    return worst


def mesh_samples(samples, obj=0):
    """(row, col) of every sample whose camera ray hit object ``obj``."""
    return np.argwhere(samples.labels[..., 0] == obj)


def sample_ray(s, k, r, c):
    o, d = pixel_ray(s, (r + 0.5) / k, (c + 0.5) / k)
    return np.asarray(o, float), np.asarray(d, float)


# --- flat ---------------------------------------------------------------------------------------


def test_flat_shading_is_constant_per_triangle_and_is_the_model_at_its_centroid():
    s = scene([mesh("flat")])
    out = render_samples(s)
    o = s.objects[0]
    v = o.vertices.astype(float)
    peak = out.samples.max()
    prims = out.labels[..., 1]
    seen = np.unique(prims[out.labels[..., 0] == 0])
    assert seen.size > 20  # many triangles in view
    for p in seen:
        values = out.samples[(prims == p) & (out.labels[..., 0] == 0)]
        assert (values == values[0]).all(), p  # exactly one colour per triangle
        a, b, c = v[o.faces[p]]
        centroid, normal = (a + b + c) / 3, np.cross(b - a, c - a)
        np.testing.assert_allclose(values[0], model(centroid, normal, s), atol=2e-6 * peak, rtol=0)


def test_flat_shading_keeps_depth_cueing_at_the_centroid():
    s = scene([mesh("flat")], depth_cue={"near": 3.0, "far": 7.0, "s_near": 1.0, "s_far": 0.2,
                                         "colour": [0.1, 0.1, 0.4]})
    out = render_samples(s)
    prims, eye = out.labels[..., 1], np.asarray(s.camera.origin, float)
    o = s.objects[0]
    for p in np.unique(prims[out.labels[..., 0] == 0])[:12]:
        values = out.samples[(prims == p) & (out.labels[..., 0] == 0)]
        assert (values == values[0]).all()
        a, b, c = o.vertices[o.faces[p]].astype(float)
        centroid = (a + b + c) / 3
        so = 1.0 + np.clip((np.linalg.norm(centroid - eye) - 3.0) / 4.0, 0, 1) * (0.2 - 1.0)
        expected = so * model(centroid, np.cross(b - a, c - a), s) + (1 - so) * np.array([0.1, 0.1, 0.4])
        np.testing.assert_allclose(values[0], expected, atol=2e-6, rtol=0)


# --- Gouraud ------------------------------------------------------------------------------------


def test_gouraud_shading_interpolates_the_model_at_the_vertices_with_3d_barycentrics():
    s = scene([mesh("gouraud")])
    out = render_samples(s)
    o = s.objects[0]
    v, nv = o.vertices.astype(float), o.normals.astype(float)
    at_vertex = np.array([model(v[i], nv[i], s) for i in range(len(v))])
    worst = gouraud_worst_error(s, out, at_vertex, every=7)
    assert worst < 5e-6 * out.samples.max(), worst


def test_gouraud_interpolation_reproduces_an_affine_vertex_field_exactly():
    # Perspective-correct (3-D) barycentrics reproduce any field affine in position: the blend
    # of f(vertices) at a hit is f(hit point). Screen-space interpolation would not.
    s = scene([mesh("gouraud", {"kind": "icosphere", "subdivisions": 2, "radius": 1.3})])
    geometry, tables = Geometry(s), ShadingTables.from_scene(s)
    A = np.array([[0.3, -0.2, 0.5], [0.1, 0.4, -0.3], [-0.25, 0.15, 0.2]])
    c0 = np.array([0.5, 0.6, 0.7])
    field = (s.objects[0].vertices.astype(float) @ A.T + c0).astype(np.float32)
    o, d = primary_rays(s.camera, 64, 48, 2, slice(0, 48), slice(0, 64))
    idx, hits = geometry.trace(o, d)
    assert idx.size > 1000
    got = shade_hits(hits, s, tables, geometry, {0: field})
    expected = hits.p.astype(float) @ A.T + c0
    assert np.abs(got - expected).max() < 2e-6


def test_gouraud_decides_each_lights_visibility_at_the_vertices():
    # A quad floor, a small ball over one corner right under the light: that vertex is in
    # shadow (ambient only), the three others are lit, and the floor's samples blend them.
    corner = np.array([-2.0, 0.0, 2.0])
    light = {"type": "point", "position": [-2.0, 5.0, 2.0], "intensity": [30.0, 30.0, 30.0],
             "attenuation": "inverse_square"}
    floor = mesh("gouraud", {"kind": "grid", "nx": 1, "ny": 1},
                 transform=[{"scale": 2.0}, {"rotate": [1.0, 0.0, 0.0], "angle": -90.0}])
    ball = {"type": "sphere", "center": [-2.0, 1.0, 2.0], "radius": 0.2, "material": "m"}
    s = scene([floor, ball], shadows=True, lights=[light])
    o = s.objects[0]
    v = o.vertices.astype(float)
    normal = np.array([0.0, 1.0, 0.0])
    shadowed = np.linalg.norm(v - corner, axis=1) < 1e-9
    assert shadowed.sum() == 1
    at_vertex = np.array([model(v[i], normal, s, visible=(not shadowed[i],)) for i in range(len(v))])
    out = render_samples(s)
    rows = mesh_samples(out)
    assert not out.labels[rows[:, 0], rows[:, 1], 2].any()  # no per-sample visibility on a baked mesh
    worst = gouraud_worst_error(s, out, at_vertex, every=5)
    assert worst < 5e-6 * out.samples.max(), worst


# --- both renderers -----------------------------------------------------------------------------

FLOOR = {"type": "rectangle", "material": "floor",
         "transform": [{"scale": 3.0}, {"rotate": [1.0, 0.0, 0.0], "angle": -90.0}, {"translate": [0.0, -1.0, 0.0]}]}


@pytest.mark.parametrize("shading", ["flat", "gouraud"])
@pytest.mark.parametrize("generate, size", [
    (SPHERE, (97, 73, 9)),
    ({"kind": "torus", "rings": 10, "segments": 16, "radius": 0.8, "tube": 0.35}, (64, 48, 4)),
    ({"kind": "teapot", "resolution": 4, "scale": 0.4}, (64, 48, 4)),
], ids=["uv_sphere", "torus", "teapot"])
def test_native_equals_mitsuba_for_flat_and_gouraud_meshes_with_shadows(shading, generate, size):
    s = scene([mesh(shading, generate, transform=[{"rotate": [1.0, 0.0, 0.0], "angle": -70.0}]), FLOOR],
              shadows=True, size=size[:2], spp=size[2],
              materials={"m": MATERIAL, "floor": {"ka": 0.2, "kd": 0.8, "Od": [0.6, 0.7, 0.8]}})
    from phongref.compare import compare_samples

    native, other = render_samples(s), render_mitsuba_samples(s)
    assert (native.labels[..., 0] == 0).mean() > 0.05
    c = compare_samples("mesh", native, other, scene=s)
    assert c.passed, [x.describe() for x in c.failures]


def test_a_phong_shaded_mesh_matches_mitsubas_builtin_diffuse_bsdf_and_direct_integrator():
    """Built-ins only: Mitsuba's ``diffuse`` BSDF (f = R/π) and ``direct`` integrator, smooth normals.

    With R = kd·Od and a point light of intensity Ip, Mitsuba returns
    (R/π)·Ip·(N·L)/d²: the native Lambert term divided by π. Mitsuba's diffuse
    BSDF is one-sided (zero where the shading normal faces away from the
    viewer); phongref's surfaces are two-sided, so those few silhouette
    samples are left out, and counted.
    """
    import mitsuba as mi

    from phongref.mitsuba.render import set_variant
    from phongref.mitsuba.translate import MeshData, Rgb, to_mitsuba_dict, translate

    kd, Od = 0.9, (0.8, 0.5, 0.3)
    s = scene([mesh("phong", {"kind": "uv_sphere", "rings": 12, "segments": 16, "radius": 1.0})],
              shadows=True, size=(64, 48), spp=4, materials={"m": {"kd": kd, "Od": list(Od)}})
    native = render_samples(s)
    set_variant()
    k = native.k
    tree = translate(s)
    tree["integrator"] = {"type": "direct", "emitter_samples": 1, "bsdf_samples": 0}
    old = tree["object_0"]
    tree["object_0"] = MeshData(old.vertices, old.faces, old.normals, old.uvs,
                                {"type": "diffuse", "reflectance": Rgb(tuple(kd * c for c in Od))})
    tree["sensor"]["film"]["width"], tree["sensor"]["film"]["height"] = 64 * k, 48 * k
    tree["sensor"]["sampler"]["sample_count"] = 1
    builtin = np.array(mi.render(mi.load_dict(to_mitsuba_dict(tree)), spp=1), dtype=np.float32)[..., :3]
    on_mesh = native.labels[..., 0] == 0
    one_sided = on_mesh & (builtin.max(axis=-1) == 0) & (native.samples.max(axis=-1) > 0)
    assert one_sided.sum() < 0.02 * on_mesh.sum(), one_sided.sum()
    compared = on_mesh & ~one_sided
    diff = np.abs(native.samples[compared] / math.pi - builtin[compared])
    assert diff.max() < 1e-5 * builtin.max(), diff.max()


def test_only_a_scene_with_a_gouraud_mesh_loosens_max_rel_and_says_why():
    from phongref.compare.thresholds import DEFAULTS, thresholds_for

    def max_rel(s):
        return next(t for t in thresholds_for("any", scene=s) if t.metric == "max_rel")

    assert max_rel(scene([mesh("phong")])).value == DEFAULTS["max_rel"].value
    assert max_rel(scene([mesh("flat")])).value == DEFAULTS["max_rel"].value
    loose = max_rel(scene([mesh("gouraud")]))
    assert loose.value == 1.5e-4 and "Gouraud" in loose.reason and "barycentrics" in loose.reason


@pytest.mark.parametrize("shading, where", [("gouraud", [0.0, 0.0, 0.0]), ("flat", [1.0 / 3, -1.0 / 3, 0.0])])
def test_a_point_light_exactly_at_an_evaluation_point_adds_nothing_there_in_both_renderers(shading, where):
    # A grid vertex (Gouraud) or a triangle's centroid (flat): L is 0/0 there; both leave that light out.
    from phongref.compare import compare_samples

    at = {"type": "point", "position": where, "intensity": [1.0, 1.0, 1.0]}
    far = {"type": "point", "position": [0.0, 0.0, 3.0], "intensity": [0.5, 0.5, 0.5]}
    s = scene([mesh(shading, {"kind": "grid", "nx": 2, "ny": 2})], lights=[at, far], size=(32, 32), spp=1)
    native, other = render_samples(s), render_mitsuba_samples(s)
    assert np.isfinite(other.samples).all() and np.isfinite(native.samples).all()
    c = compare_samples("light on a vertex", native, other, scene=s)
    assert c.passed, [x.describe() for x in c.failures]
