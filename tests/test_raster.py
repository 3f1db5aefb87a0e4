"""The scanline rasterizer: screen-space and perspective-correct interpolation against closed forms."""

import dataclasses

import numpy as np
import pytest

from phongref import load_scene, parse_scene, setups
from phongref.compare import compare_samples
from phongref.errors import PhongrefError
from phongref.mitsuba.render import render_mitsuba_samples
from phongref.native import render_samples
from phongref.native.camera import primary_rays
from phongref.native.materials import ShadingTables
from phongref.native.raster import Rasterizer, project
from phongref.native.shading import shade_hits
from phongref.native.shapes import Geometry

CAMERA = {"origin": [0.0, 0.0, 5.0], "target": [0.0, 0.0, 0.0], "up": [0.0, 1.0, 0.0], "fov": 40.0}


def scene_of(objects, size=(48, 36), spp=1, camera=CAMERA, source="<raster test>"):
    return parse_scene({
        "render": {"width": size[0], "height": size[1], "spp": spp},
        "camera": camera, "ambient": [1.0, 1.0, 1.0],
        "materials": {"m": {"ka": 1.0, "kd": 0.0}}, "objects": objects}, source)


def triangle_scene(tmp_path, corners, **kw):
    path = tmp_path / "tri.obj"
    path.write_text("".join(f"v {x} {y} {z}\n" for x, y, z in corners) + "f 1 2 3\n")
    toml = tmp_path / "s.toml"
    toml.write_text('[camera]\norigin = [0.3, 0.4, 5.0]\ntarget = [0.0, 0.0, 0.0]\nup = [0.0, 1.0, 0.0]\n'
                    '[render]\nwidth = 40\nheight = 30\nspp = 4\n'
                    '[materials.m]\nkd = 1.0\n[[objects]]\ntype = "mesh"\nmaterial = "m"\nshading = "gouraud"\n'
                    'file = "tri.obj"\n')
    return load_scene(toml)


def traced(s, raster, field):
    """Every covered sample: its value under a Gouraud vertex field, its ray, and its hits."""
    geometry = Geometry(s)
    r = Rasterizer(s, geometry, raster)
    w, h, k = s.render.width, s.render.height, s.render.strata
    o, d = primary_rays(s.camera, w, h, k)
    idx, hits = r.trace(o, d, slice(0, h), slice(0, w))
    values = shade_hits(hits, s, ShadingTables.from_scene(s), geometry, {0: field.astype(np.float32)})
    return idx, hits, values, d


# Receding strongly (z from 2 to -6): screen-space and 3-D interpolation part visibly.
RECEDING = [(-1.5, -1.0, 2.0), (1.5, -1.2, 1.5), (0.2, 1.4, -6.0)]
FIELD = np.array([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]])


def test_screen_space_interpolation_is_the_affine_function_through_the_projected_vertices(tmp_path):
    s = triangle_scene(tmp_path, RECEDING)
    idx, hits, values, _ = traced(s, "screen", FIELD)
    assert idx.size > 200
    X, Y, _ = project(s, s.objects[0].vertices)
    k, w, h = s.render.strata, s.render.width, s.render.height
    # Sample (b, a, row, col) of primary_rays sits at grid (row·k + b, col·k + a); its centre + ½.
    b, a, i, j = np.unravel_index(idx, (k, k, h, w))
    xc, yc = (j * k + a) + 0.5, (i * k + b) + 0.5
    area = (X[1] - X[0]) * (Y[2] - Y[0]) - (Y[1] - Y[0]) * (X[2] - X[0])
    w1 = ((X[2] - X[0]) * (yc - Y[0]) - (Y[2] - Y[0]) * (xc - X[0])) / -area
    w2 = ((X[1] - X[0]) * (yc - Y[0]) - (Y[1] - Y[0]) * (xc - X[0])) / area
    expected = np.stack([1 - w1 - w2, w1, w2], axis=1)
    assert np.abs(values - expected).max() < 1e-5


def test_perspective_mode_is_barycentric_interpolation_in_3d_and_screen_mode_is_not(tmp_path):
    s = triangle_scene(tmp_path, RECEDING)
    idx, hits, values, d = traced(s, "perspective", FIELD)
    v = s.objects[0].vertices.astype(float)
    o = np.asarray(s.camera.origin, float)
    e1, e2 = v[1] - v[0], v[2] - v[0]
    D = d[idx].astype(float)
    pv = np.cross(D, e2)
    inv = 1 / (pv @ e1)
    tv = o - v[0]
    b1 = (pv @ tv) * inv
    b2 = (D @ np.cross(tv, e1)) * inv
    expected = np.stack([1 - b1 - b2, b1, b2], axis=1)
    assert np.abs(values - expected).max() < 1e-6
    _, _, screen, _ = traced(s, "screen", FIELD)
    assert np.abs(screen - values).max() > 0.2  # Foley's perspective distortion, on this surface


def square(angle, polygons=True):
    s = scene_of([{"type": "mesh", "material": "m", "shading": "gouraud",
                   "generate": {"kind": "grid", "nx": 1, "ny": 1},
                   "transform": [{"rotate": [0.0, 0.0, 1.0], "angle": angle}]}], size=(33, 33))
    if not polygons:
        s = dataclasses.replace(s, objects=(dataclasses.replace(s.objects[0], polygons=None),))
    return s


def centre_value(s):
    field = np.array([[1.0] * 3, [0.0] * 3, [0.0] * 3, [0.0] * 3])  # one corner lit
    idx, _, values, _ = traced(s, "screen", field)
    centre = np.ravel_multi_index((0, 0, 16, 16), (1, 1, 33, 33))
    return float(values[np.flatnonzero(idx == centre)[0], 0])


def test_a_scanline_quad_changes_its_centre_value_with_its_orientation_on_screen_two_triangles_do_not():
    quad = [centre_value(square(a)) for a in (0.0, 30.0, 45.0)]
    tris = [centre_value(square(a, polygons=False)) for a in (0.0, 30.0, 45.0)]
    assert max(quad) - min(quad) > 0.05, quad
    assert max(tris) - min(tris) < 1e-6 and abs(tris[0] - 0.5) < 1e-6, tris  # the diagonal's mean
    assert abs(quad[0] - 0.25) < 1e-3  # axis-aligned: bilinear, the mean of the four corners


@pytest.mark.parametrize("name", ["mesh_sphere_8x6", "mesh_sphere_16x12_gouraud", "mesh_sphere_8x6_flat",
                                  "teapot_gouraud", "mesh_shadows"])
def test_perspective_raster_equals_mitsuba_and_the_ray_caster(name):
    s = setups.load(name)
    raster, ray = render_samples(s, raster="perspective"), render_samples(s)
    c = compare_samples(name, raster, render_mitsuba_samples(s), scene=s)
    assert c.passed, [x.describe() for x in c.failures]
    same = (raster.labels == ray.labels).all(axis=-1)
    assert same.mean() > 0.999
    assert np.abs(raster.samples - ray.samples)[same].max() <= 1e-5 * ray.samples.max()


def test_a_mesh_behind_the_eye_is_one_clear_error():
    s = scene_of([{"type": "mesh", "material": "m", "generate": {"kind": "grid", "nx": 1, "ny": 1},
                   "transform": [{"scale": 10.0}, {"rotate": [1.0, 0.0, 0.0], "angle": 90.0}]}])
    with pytest.raises(PhongrefError, match=r"objects\[0\].*reaches behind the camera"):
        render_samples(s, raster="screen")


def test_an_unknown_interpolation_is_refused():
    with pytest.raises(PhongrefError, match="interpolation"):
        render_samples(scene_of([{"type": "sphere", "center": [0.0, 0.0, 0.0], "radius": 1.0,
                                  "material": "m"}]), raster="bilinear")


def test_spheres_are_ray_cast_and_merged_with_rasterized_meshes_by_depth():
    ball = {"type": "sphere", "center": [0.0, 0.0, 1.0], "radius": 0.5, "material": "m"}
    wall = {"type": "mesh", "material": "m", "generate": {"kind": "grid", "nx": 2, "ny": 2}}
    s = scene_of([wall, ball])
    a, b = render_samples(s, raster="screen"), render_samples(s)
    assert (a.labels[..., 0] == b.labels[..., 0]).mean() > 0.995
    assert (a.labels[..., 0] == 1).sum() > 50 and (a.labels[..., 0] == 0).sum() > 50


@pytest.mark.parametrize("angle", [0.0, 55.0, 90.0])
@pytest.mark.parametrize("interpolation", ["screen", "perspective"])
def test_triangles_that_share_edges_leave_no_sample_uncovered_and_none_twice(angle, interpolation):
    # A 7×7 grid turned in the image plane: its diagonals and edges cross sample centres exactly.
    s = scene_of([{"type": "mesh", "material": "m", "generate": {"kind": "grid", "nx": 7, "ny": 7},
                   "transform": [{"scale": 1.5}, {"rotate": [0.0, 0.0, 1.0], "angle": angle}]}],
                 size=(97, 97))
    s = dataclasses.replace(s, objects=(dataclasses.replace(s.objects[0], polygons=None),))
    r = Rasterizer(s, Geometry(s), interpolation)
    X, Y, _ = project(s, s.objects[0].vertices)
    # Inside the square (its outline from the projected corners), a sample away from the outline.
    c = np.array([[X[i], Y[i]] for i in (0, 7, 63, 56)])  # corners in order around the square
    rows, cols = np.mgrid[0:97, 0:97] + 0.5
    dists = []
    for p, q in zip(c, np.roll(c, -1, axis=0), strict=True):
        edge = q - p
        dists.append((edge[0] * (rows - p[1]) - edge[1] * (cols - p[0])) / np.hypot(*edge))
    dists = np.array(dists)
    inside = (dists > 1.0).all(axis=0) | (dists < -1.0).all(axis=0)  # either winding on screen
    assert inside.sum() > 1000
    assert (r.buffers.obj[inside] == 0).all()


def test_every_problem_demo_shows_its_artefact_and_keeps_its_checks(tmp_path):
    from phongref.report.problems import DEMOS, build_problems

    pages = build_problems(tmp_path)
    assert [p["key"] for p in pages] == list(DEMOS)
    for p in pages:
        assert p["passed"], (p["key"], [c for c in p["checks"] if not c[1]])
        assert p["numbers"] and p["images"] and (tmp_path / p["plot"]).stat().st_size > 1000
        for im in p["images"]:
            assert (tmp_path / im["file"]).stat().st_size > 100


def test_the_cli_names_every_demo():
    from phongref.cli import PROBLEM_DEMOS
    from phongref.report.problems import DEMOS

    assert PROBLEM_DEMOS == tuple(DEMOS)


def test_a_non_convex_polygon_is_not_filled_in_screen_mode(tmp_path):
    # An arrow-shaped hexagon: one span per scanline would fill its notch.
    path = tmp_path / "arrow.obj"
    path.write_text("v -1 -1 0\nv 0 -0.2 0\nv 1 -1 0\nv 1 1 0\nv 0 0.4 0\nv -1 1 0\nf 1 2 3 4 5 6\n")
    toml = tmp_path / "s.toml"
    toml.write_text('[camera]\norigin = [0.0, 0.0, 4.0]\ntarget = [0.0, 0.0, 0.0]\nup = [0.0, 1.0, 0.0]\n'
                    '[render]\nwidth = 48\nheight = 48\nspp = 1\n[materials.m]\nka = 1.0\n'
                    '[[objects]]\ntype = "mesh"\nmaterial = "m"\nfile = "arrow.obj"\n')
    s = load_scene(toml)
    assert s.objects[0].polygons is not None  # one hexagon
    screen, ray = render_samples(s, raster="screen"), render_samples(s)
    assert ((screen.labels[..., 0] >= 0) == (ray.labels[..., 0] >= 0)).all()


def test_a_mesh_wholly_behind_the_eye_is_left_out_not_refused():
    s = scene_of([{"type": "mesh", "material": "m", "generate": {"kind": "grid", "nx": 2, "ny": 2},
                   "transform": [{"translate": [0.0, 0.0, 9.0]}]},
                  {"type": "sphere", "center": [0.0, 0.0, 0.0], "radius": 1.0, "material": "m"}])
    a, b = render_samples(s, raster="screen"), render_samples(s)
    assert (a.labels[..., 0] == b.labels[..., 0]).all() and (a.labels[..., 0] == 1).any()
