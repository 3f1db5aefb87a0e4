"""Baking normal maps (phongref bake) and displaced meshes."""

import math
import subprocess
import sys

import numpy as np
import png
import pytest

from phongref import SceneError, parse_scene, setups
from phongref.native.bake import BakeError, BakeWarning, bake_normal_map, uv_coverage, write_normal_map
from phongref.scene import ProceduralHeight, meshes
from phongref.scene.textures import load_texture

LOW = meshes.uv_sphere(8, 16)


def frames(low, covered_rows, covered_cols, shape):
    """Independently of the baker: each covered texel's point, normal and (s, t) on the low mesh, by hand."""
    h, w = shape
    owner, bary, _ = uv_coverage(low.uvs, low.faces, w, h)
    f = owner[covered_rows, covered_cols]
    b = bary[covered_rows, covered_cols]
    wts = np.stack([1 - b[:, 0] - b[:, 1], b[:, 0], b[:, 1]], 1)
    v = low.vertices.astype(float)[low.faces[f]]
    P = np.einsum("nk,nkc->nc", wts, v)
    N = np.einsum("nk,nkc->nc", wts, low.normals.astype(float)[low.faces[f]])
    N /= np.linalg.norm(N, axis=1, keepdims=True)
    uv = low.uvs.astype(float)[low.faces[f]]
    # dp/du from the triangle's uvs: solve [dp0 dp1] = [dPdu dPdv]·[duv0 duv1].
    dp = np.stack([v[:, 1] - v[:, 0], v[:, 2] - v[:, 0]], 1)  # (n, 2, 3)
    duv = np.stack([uv[:, 1] - uv[:, 0], uv[:, 2] - uv[:, 0]], 1)  # (n, 2, 2)
    dPduv = np.linalg.solve(duv, dp)  # rows: dP/du, dP/dv
    s = dPduv[:, 0] - N * np.sum(N * dPduv[:, 0], 1, keepdims=True)
    s /= np.linalg.norm(s, axis=1, keepdims=True)
    return P, N, s, np.cross(N, s)


def test_a_mesh_baked_onto_itself_is_flat_everywhere_it_covers(tmp_path):
    for mesh in (LOW, meshes.torus(12, 8)):
        r = bake_normal_map(mesh, mesh, 64)
        assert r.covered.mean() > 0.5 and r.hit[r.covered].all()
        assert np.abs(r.normals[r.covered] - [0, 0, 1]).max() < 1e-6
        write_normal_map(tmp_path / "self.png", r)
        codes = np.vstack([np.asarray(row) for row in png.Reader(str(tmp_path / "self.png")).read()[2]])
        assert (codes.reshape(64, 64, 3)[r.covered] == (128, 128, 255)).all()


def test_a_crinkled_mesh_baked_onto_itself_is_flat_too():
    # Near a displaced sphere's poles the bumps are steep: a cage ray's first hit can be a neighbouring
    # bump. The hit nearest the low-poly surface is the surface itself.
    mesh = meshes.displace(meshes.uv_sphere(48, 96), ProceduralHeight("noise", (24.0, 12.0), 7), 0.03)
    r = bake_normal_map(mesh, mesh, (128, 64))
    assert r.hit[r.covered].all()
    assert np.abs(r.normals[r.covered] - [0, 0, 1]).max() < 1e-5


def test_a_sphere_baked_onto_its_low_poly_gives_the_analytic_normals_within_a_degree(tmp_path):
    high = meshes.uv_sphere(96, 192)
    # Vertex normals tilted towards +z by up to ~17°: the map must turn them back to the sphere's.
    tilted = LOW.normals + np.float32([0.0, 0.0, 0.3])
    low = meshes.Mesh(LOW.vertices, LOW.faces, tilted / np.linalg.norm(tilted, axis=1, keepdims=True), LOW.uvs,
                      "tilted")
    r = bake_normal_map(high, low, 128)
    path = tmp_path / "sphere.png"
    write_normal_map(path, r)
    decoded = 2 * load_texture(path, raw=True).astype(float) - 1  # through the 8-bit file, as a renderer reads it
    rows, cols = np.nonzero(r.covered)
    P, N, s, t = frames(low, rows, cols, r.covered.shape)
    n_l = decoded[rows, cols]
    world = n_l[:, :1] * s + n_l[:, 1:2] * t + n_l[:, 2:3] * N
    world /= np.linalg.norm(world, axis=1, keepdims=True)
    # Where the ray P + cage·N − τ·N meets the unit sphere: its normal is the point itself.
    o = P + r.cage * N
    b, c = -2 * np.sum(o * N, 1), np.sum(o * o, 1) - 1
    tau = (-b - np.sqrt(b * b - 4 * c)) / 2
    truth = o - tau[:, None] * N
    truth /= np.linalg.norm(truth, axis=1, keepdims=True)
    angle = np.degrees(np.arccos(np.clip(np.sum(world * truth, 1), -1, 1)))
    assert angle.max() < 1.0, angle.max()
    # ... and the map is not flat: it turns the tilted normals back.
    tilt = np.degrees(np.arccos(np.clip(n_l[:, 2] / np.linalg.norm(n_l, axis=1), -1, 1)))
    assert tilt.max() > 5


def test_uncovered_texels_take_their_nearest_covered_neighbour():
    r = bake_normal_map(meshes.uv_sphere(96, 192), LOW, 64)
    assert not r.covered.all()
    rows, cols = np.nonzero(~r.covered)
    covered = np.argwhere(r.covered)
    for i in range(0, len(rows), 37):
        d = np.hypot(*(covered - (rows[i], cols[i])).T)
        nearest = covered[d == d.min()]
        assert any(np.array_equal(r.rgb[rows[i], cols[i]], r.rgb[y, x]) for y, x in nearest)


def test_bake_errors_and_warnings():
    no_uv = meshes.Mesh(LOW.vertices, LOW.faces, LOW.normals, None, "no-uvs.ply")
    with pytest.raises(BakeError, match="no uvs"):
        bake_normal_map(LOW, no_uv, 16, names=("high.ply", "no-uvs.ply"))
    far = meshes.Mesh(LOW.vertices + np.float32(10), LOW.faces, LOW.normals, LOW.uvs, "far.ply")
    with pytest.raises(BakeError, match="do not overlap"):
        bake_normal_map(far, LOW, 16, names=("far.ply", "low.ply"))
    with pytest.raises(BakeError, match="size"):
        bake_normal_map(LOW, LOW, 0)
    with pytest.raises(BakeError, match="--cage: must be > 0"):
        bake_normal_map(LOW, LOW, 16, cage=0.0)
    with pytest.raises(BakeError, match="--max-distance"):
        bake_normal_map(LOW, LOW, 16, max_distance=1e300)
    outside = meshes.Mesh(LOW.vertices, LOW.faces, LOW.normals, LOW.uvs + np.float32(5), "out.ply")
    with pytest.raises(BakeError, match="cover no texel"):
        bake_normal_map(LOW, outside, 16, names=("a", "out.ply"))
    grid = meshes.grid(2, 2)
    # Every triangle twice: every texel in two triangles' uvs.
    folded = meshes.Mesh(grid.vertices, np.concatenate([grid.faces, grid.faces]), grid.normals, grid.uvs, "twice")
    with pytest.warns(BakeWarning, match="overlapping uvs"):
        bake_normal_map(grid, folded, 32)


def test_the_shipped_maps_are_fresh_bakes():
    from phongref.native.bake import bake_normal_map as bake

    data = setups.path("bake_low").parent.parent / "data" / "textures"
    from phongref import load_scene

    grid = load_scene(data / "sources" / "noise_grid.toml")
    for high, low, name, size in (
        (setups.load("bake_high").objects[0], setups.load("bake_low").objects[0], "bake_demo_normal.png",
         (512, 256)),
        (grid.objects[0], grid.objects[1], "noise_normal.png", 256),
    ):
        fresh = np.round(np.clip(bake(high, low, size).rgb, 0, 1) * 255)
        shipped = np.round(load_texture(data / name, raw=True).astype(float) * 255)
        assert np.abs(fresh - shipped).max() <= 1, name


def run_cli(*args, cwd=None):
    return subprocess.run([sys.executable, "-m", "phongref.cli", *args], capture_output=True, text=True,
                          timeout=300, cwd=cwd)


def test_the_bake_command(tmp_path):
    low, high = tmp_path / "low.obj", tmp_path / "high.obj"
    for mesh, path in ((LOW, low), (meshes.uv_sphere(32, 64), high)):
        lines = [f"v {x} {y} {z}" for x, y, z in mesh.vertices] + [f"vt {u} {v}" for u, v in mesh.uvs]
        lines += [f"vn {x} {y} {z}" for x, y, z in mesh.normals]
        lines += ["f " + " ".join(f"{i + 1}/{i + 1}/{i + 1}" for i in f) for f in mesh.faces]
        path.write_text("\n".join(lines) + "\n")
    out = tmp_path / "n.png"
    proc = run_cli("bake", str(high), str(low), "-o", str(out), "--size", "64x32")
    assert proc.returncode == 0, proc.stderr
    assert "wrote" in proc.stdout and out.exists()
    assert load_texture(out, raw=True).shape == (32, 64, 3)
    proc = run_cli("bake", str(high), str(low), "-o", str(tmp_path / "n.jpg"))
    assert proc.returncode == 2 and ".png" in proc.stderr and proc.stderr.count("\n") == 1
    proc = run_cli("bake", "bake_low#7", str(low), "-o", str(out))
    assert proc.returncode == 2 and "objects 0..0" in proc.stderr
    proc = run_cli("bake", "bake_low#-1", str(low), "-o", str(out))
    assert proc.returncode == 2 and "objects 0..0" in proc.stderr
    proc = run_cli("bake", "bump_noise#0", str(low), "-o", str(out))
    assert proc.returncode == 2 and "not a mesh" in proc.stderr
    proc = run_cli("bake", str(high), str(low), "-o", str(out), "--cage", "-1")
    assert proc.returncode == 2 and "--cage" in proc.stderr


# ----------------------------------------------------------------------------- displaced meshes


def test_a_displaced_sphere_moves_each_vertex_by_the_height_at_its_uv():
    from phongref.heights import gradient_noise

    base = meshes.uv_sphere(24, 48)
    h = ProceduralHeight("noise", (8.0, 4.0), 5)
    m = meshes.displace(base, h, 0.05)
    r = np.linalg.norm(m.vertices.astype(float), axis=1)
    inner = (base.uvs[:, 1] > 0) & (base.uvs[:, 1] < 1)  # not the poles (their copies share the first uv)
    expected = 1 + 0.05 * gradient_noise(base.uvs[inner].astype(float), (8, 4), 1.0, 5)[0]
    np.testing.assert_allclose(r[inner], expected, atol=1e-6)
    # Closed: the seam's and the poles' copies moved together, and share their new normal.
    _, first, inverse = np.unique(base.vertices, axis=0, return_index=True, return_inverse=True)
    inverse = inverse.reshape(-1)
    np.testing.assert_array_equal(m.vertices, m.vertices[first][inverse])
    np.testing.assert_array_equal(m.normals, m.normals[first][inverse])


def test_a_displaced_grid_has_the_normals_of_its_height_field():
    # z = A·sin(2πu)·sin(2πv) over [-1, 1]² with u = (x+1)/2: n ∝ (−∂z/∂x, −∂z/∂y, 1).
    A = 0.05
    m = meshes.displace(meshes.grid(128, 128), ProceduralHeight("sine", (1.0, 1.0)), A)
    u, v = m.uvs[:, 0].astype(float), m.uvs[:, 1].astype(float)
    np.testing.assert_allclose(m.vertices[:, 2], A * np.sin(2 * np.pi * u) * np.sin(2 * np.pi * v), atol=1e-7)
    dzdx = A * math.pi * np.cos(2 * np.pi * u) * np.sin(2 * np.pi * v)  # ∂u/∂x = ½
    dzdy = A * math.pi * np.sin(2 * np.pi * u) * np.cos(2 * np.pi * v)
    n = np.stack([-dzdx, -dzdy, np.ones_like(u)], 1)
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    inner = (u > 0) & (u < 1) & (v > 0) & (v < 1)
    assert np.abs(m.normals[inner] - n[inner]).max() < 2e-3


@pytest.mark.parametrize("displace, key, words", [
    ({"procedural": "bumpy"}, "objects[0].displace.procedural", "must be one of"),
    ({"bitmap": "h.png"}, "objects[0].displace.procedural", "procedural height"),
    ({"procedural": "sine", "amplitude": 0.1, "size": 2}, "objects[0].displace.size", "unknown key"),
])
def test_bad_displacements_are_one_error_naming_the_key(displace, key, words):
    with pytest.raises(SceneError) as err:
        parse_scene({"camera": {"origin": [0, 0, 4.0], "target": [0.0, 0.0, 0.0], "up": [0.0, 1.0, 0.0]},
                     "materials": {"m": {"kd": 0.5}},
                     "objects": [{"type": "mesh", "material": "m", "generate": {"kind": "grid"},
                                  "displace": displace}]}, "<x>")
    assert err.value.key == key and words in str(err.value), str(err.value)
