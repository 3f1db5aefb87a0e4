"""phongref.scene.meshes: loading OBJ/PLY, angle-weighted normals, generators, the Utah teapot.

Each property is checked against a truth found independently of the code under
test: symmetry, closed-form geometry, Mitsuba's own normal computation, ray
casting, published numbers.
"""

import doctest
import math
import struct
import subprocess
import sys
import textwrap
import warnings
from dataclasses import FrozenInstanceError

import numpy as np
import pytest

import phongref.scene.meshes as meshes
from phongref.errors import PhongrefError
from phongref.scene.meshes import Mesh, MeshError, MeshWarning

# ----------------------------------------------------------------------- helpers


def write(path, text):
    path.write_text(textwrap.dedent(text).lstrip("\n"))
    return path


def one_line_error(path_or_source, call):
    """call() raises MeshError, a PhongrefError, in one line naming the source; returns the message.

    Nothing else may be said on the way (a numpy warning would be a second line).
    """
    with pytest.raises(MeshError) as info, warnings.catch_warnings():
        warnings.simplefilter("error")
        call()
    message = str(info.value)
    assert isinstance(info.value, PhongrefError)
    assert "\n" not in message
    assert message.startswith(f"{path_or_source}: "), message
    return message


def load_quietly(path):
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no warning expected
        return meshes.load_mesh(path)


def reference_angle_weighted(vertices, faces):
    """The textbook rule, written independently: acc[v] += acos(e1·e2)·n_f, per corner, in a loop."""
    p = np.asarray(vertices, dtype=np.float64)
    acc = np.zeros_like(p)
    for f in faces:
        a, b, c = p[f[0]], p[f[1]], p[f[2]]
        n = np.cross(b - a, c - a)
        if np.linalg.norm(n) == 0:
            continue
        n /= np.linalg.norm(n)
        for k in range(3):
            o = p[f[k]]
            e1 = p[f[(k + 1) % 3]] - o
            e2 = p[f[(k + 2) % 3]] - o
            cos = np.dot(e1, e2) / (np.linalg.norm(e1) * np.linalg.norm(e2))
            acc[f[k]] += math.acos(min(1.0, max(-1.0, cos))) * n
    return acc / np.linalg.norm(acc, axis=1, keepdims=True)


def crossings(points, triangles, direction):
    """How many triangles the ray from each point along direction crosses (Möller–Trumbore)."""
    p0 = triangles[:, 0]
    e1, e2 = triangles[:, 1] - p0, triangles[:, 2] - p0
    h = np.cross(direction, e2)
    a = np.einsum("ij,ij->i", e1, h)
    f = 1.0 / a
    count = np.zeros(len(points), dtype=int)
    for s in range(0, len(points), 64):
        q = points[s:s + 64, None, :] - p0
        u = f * np.einsum("pij,ij->pi", q, h)
        qv = np.cross(q, e1)
        v = f * (qv @ direction)
        t = f * np.einsum("pij,ij->pi", qv, e2)
        count[s:s + 64] = ((u >= 0) & (v >= 0) & (u + v <= 1) & (t > 0)).sum(axis=1)
    return count


def write_ply_binary(path, vertices, faces, endian="<", normals=None, uvs=None):
    header = [f"ply\nformat binary_{'little' if endian == '<' else 'big'}_endian 1.0",
              f"element vertex {len(vertices)}", "property double x", "property double y", "property double z"]
    if normals is not None:
        header += ["property float nx", "property float ny", "property float nz"]
    if uvs is not None:
        header += ["property float s", "property float t"]
    header += [f"element face {len(faces)}", "property list uchar int vertex_indices", "end_header\n"]
    body = b""
    for i, v in enumerate(vertices):
        body += struct.pack(endian + "3d", *v)
        if normals is not None:
            body += struct.pack(endian + "3f", *normals[i])
        if uvs is not None:
            body += struct.pack(endian + "2f", *uvs[i])
    for f in faces:
        body += struct.pack(endian + "B", len(f)) + struct.pack(endian + f"{len(f)}i", *f)
    path.write_bytes("\n".join(header).encode() + body)
    return path


# ---------------------------------------------------------- angle-weighted normals


def test_cube_corner_normals_are_the_diagonals():
    # By symmetry each corner's normal is (±1, ±1, ±1)/√3, although the faces'
    # diagonals make a corner meet one or two triangles of each face.
    cube = load_quietly(meshes.builtin_mesh_path("cube"))
    assert cube.normals_from == "angle-weighted" and cube.vertex_count == 8 and cube.face_count == 12
    np.testing.assert_allclose(cube.normals, cube.vertices / np.sqrt(3.0), atol=1e-7)


def test_flat_grid_normals_are_plus_z():
    # A plane with irregular triangles (jittered in the plane): every normal is +z.
    g = meshes.grid(7, 5)
    rng = np.random.default_rng(3)
    v = g.vertices.copy()
    inner = (np.abs(v[:, 0]) < 1) & (np.abs(v[:, 1]) < 1)
    v[inner, :2] += rng.uniform(-0.05, 0.05, size=(inner.sum(), 2))
    n = meshes.angle_weighted_normals(v, g.faces)
    np.testing.assert_array_equal(n, np.tile(np.float32([0, 0, 1]), (len(v), 1)))


def test_octahedron_vertex_normals_are_the_axes():
    octa = load_quietly(meshes.builtin_mesh_path("octahedron"))
    np.testing.assert_allclose(octa.normals, octa.vertices, atol=1e-7)


def test_angle_weighted_matches_the_textbook_loop_on_an_irregular_mesh():
    rng = np.random.default_rng(7)
    s = meshes.icosphere(2)
    v = s.vertices * rng.uniform(0.7, 1.3, size=(s.vertex_count, 1)).astype(np.float32)
    ours = meshes.angle_weighted_normals(v, s.faces)
    np.testing.assert_allclose(ours, reference_angle_weighted(v, s.faces), atol=2e-7)


def test_degenerate_faces_and_unused_vertices():
    v = np.float32([[0, 0, 0], [1, 0, 0], [0, 1, 0], [2, 0, 0], [5, 5, 5]])
    faces = np.array([[0, 1, 2], [0, 1, 3]])  # the second has zero area (collinear)
    n = meshes.angle_weighted_normals(v, faces)
    np.testing.assert_array_equal(n[:3], [[0, 0, 1]] * 3)
    # vertex 3 is only in the degenerate face, vertex 4 in none: Mitsuba's placeholder
    np.testing.assert_array_equal(n[3:], [meshes.PLACEHOLDER_NORMAL] * 2)


MITSUBA_NORMALS = """
import sys, numpy as np, mitsuba as mi
mi.set_variant("scalar_rgb")
mi.set_log_level(mi.LogLevel.Error)
v = np.load(sys.argv[1]); f = np.load(sys.argv[2])
mesh = mi.Mesh("m", len(v), len(f), has_vertex_normals=True)
p = mi.traverse(mesh)
p["vertex_positions"] = type(p["vertex_positions"])(v.ravel())
p["faces"] = type(p["faces"])(f.astype(np.uint32).ravel())
p.update()
np.save(sys.argv[3], np.array(p["vertex_normals"]).reshape(-1, 3))
"""


def test_angle_weighted_normals_equal_mitsubas(tmp_path):
    # Mitsuba 3.9.1 computes the normals itself when given none (scalar variant,
    # in a subprocess so that this process's Mitsuba variant is left alone).
    rng = np.random.default_rng(11)
    t = meshes.teapot(4)
    v = (t.vertices + rng.normal(0, 0.02, t.vertices.shape)).astype(np.float32)
    f = t.faces
    np.save(tmp_path / "v.npy", v)
    np.save(tmp_path / "f.npy", f)
    subprocess.run([sys.executable, "-c", MITSUBA_NORMALS, str(tmp_path / "v.npy"), str(tmp_path / "f.npy"),
                    str(tmp_path / "n.npy")], check=True, timeout=300)
    theirs = np.load(tmp_path / "n.npy")
    ours = meshes.angle_weighted_normals(v, f)
    used = np.unique(f)
    assert np.abs(ours[used] - theirs[used]).max() < 2e-6


# ---------------------------------------------------------------------- loading


def test_obj_keeps_file_order(tmp_path):
    # Vertices deliberately out of spatial order, one never used, one used last.
    path = write(tmp_path / "order.obj", """
        # a comment
        v 3 0 0
        v 0 0 0
        v 9 9 9
        v 0 3 0
        o thing
        usemtl a
        f 2 1 4
        usemtl b
        v 3 3 0
        f 1 5 4
        """)
    m = load_quietly(path)
    np.testing.assert_array_equal(m.vertices, [[3, 0, 0], [0, 0, 0], [9, 9, 9], [0, 3, 0], [3, 3, 0]])
    np.testing.assert_array_equal(m.faces, [[1, 0, 3], [0, 4, 3]])
    np.testing.assert_array_equal(m.normals[2], meshes.PLACEHOLDER_NORMAL)  # unused
    np.testing.assert_array_equal(m.normals[[0, 1, 3, 4]], [[0, 0, 1]] * 4)
    assert m.uvs is None and m.source == str(path)


def test_obj_polygons_negative_indices_and_continuations(tmp_path):
    path = write(tmp_path / "poly.obj", """
        v 0 0 0
        v 2 0 0
        v 3 1 0
        v 1 2 0
        v -1 1 0
        f -5 -4 -3 \\
          -2 -1
        """)
    m = load_quietly(path)
    np.testing.assert_array_equal(m.faces, [[0, 1, 2], [0, 2, 3], [0, 3, 4]])


def test_obj_agrees_with_trimesh_on_a_plain_file():
    # For a file without per-corner data, trimesh (unprocessed, order kept) reads the same arrays.
    trimesh = pytest.importorskip("trimesh")
    path = meshes.builtin_mesh_path("cube")
    theirs = trimesh.load(path, process=False, maintain_order=True, force="mesh")
    ours = load_quietly(path)
    np.testing.assert_array_equal(ours.vertices, theirs.vertices)
    np.testing.assert_array_equal(ours.faces, theirs.faces)


def test_obj_per_corner_normals_and_uvs_split_vertices():
    path = meshes.builtin_mesh_path("cube_faceted")
    m = load_quietly(path)
    assert m.normals_from == "file" and m.vertex_count == 24 and m.face_count == 12
    cube = load_quietly(meshes.builtin_mesh_path("cube"))
    np.testing.assert_array_equal(m.vertices[:8], cube.vertices)  # the file's vertices first, in order
    # flat shading kept: each triangle's vertex normals are its face normal
    np.testing.assert_allclose(m.normals[m.faces], np.repeat(m.face_normals()[:, None], 3, axis=1), atol=1e-7)
    # the copies are at the file's positions; every corner of a face has a distinct uv of the square
    assert {tuple(p) for p in m.vertices.tolist()} == {tuple(p) for p in cube.vertices.tolist()}
    for quad in m.faces.reshape(6, 2, 3):
        assert {tuple(uv) for uv in m.uvs[np.unique(quad)].tolist()} == {(0, 0), (1, 0), (1, 1), (0, 1)}


def test_obj_equal_normal_values_do_not_split(tmp_path):
    # One vn line per corner with equal values (as some exporters write): no extra vertices.
    path = write(tmp_path / "dup.obj", """
        v 0 0 0
        v 1 0 0
        v 0 1 0
        v 1 1 0
        vn 0 0 2
        vn 0 0 1
        vn 0 0 1
        vn 0 0 1
        vn 0 0 1
        vn 0 0 1
        f 1//1 2//2 3//3
        f 2//4 4//5 3//6
        """)
    m = load_quietly(path)
    assert m.vertex_count == 4 and m.normals_from == "file"
    np.testing.assert_array_equal(m.normals, [[0, 0, 1]] * 4)


def test_ply_ascii_keeps_order_and_reads_normals_and_uvs(tmp_path):
    path = write(tmp_path / "a.ply", """
        ply
        format ascii 1.0
        element vertex 5
        property float x
        property float y
        property float z
        property float nx
        property float ny
        property float nz
        property float u
        property float v
        element face 2
        property list uchar int vertex_indices
        end_header
        1 1 0 0 0 2 1 1
        0 0 0 0 0 1 0 0
        7 7 7 1 0 0 0.5 0.5
        1 0 0 0 0 1 1 0
        0 1 0 0 0 1 0 1
        4 1 3 0 4
        3 1 0 4
        """)
    m = load_quietly(path)
    np.testing.assert_array_equal(m.vertices, [[1, 1, 0], [0, 0, 0], [7, 7, 7], [1, 0, 0], [0, 1, 0]])
    np.testing.assert_array_equal(m.faces, [[1, 3, 0], [1, 0, 4], [1, 0, 4]])
    assert m.normals_from == "file"
    np.testing.assert_array_equal(m.normals, [[0, 0, 1], [0, 0, 1], [1, 0, 0], [0, 0, 1], [0, 0, 1]])
    np.testing.assert_array_equal(m.uvs, [[1, 1], [0, 0], [0.5, 0.5], [1, 0], [0, 1]])


@pytest.mark.parametrize("endian", ["<", ">"])
def test_ply_binary_keeps_order(tmp_path, endian):
    t = meshes.torus(5, 4)
    rng = np.random.default_rng(5)
    order = rng.permutation(t.vertex_count)  # file vertex k is torus vertex order[k]
    inverse = np.argsort(order)
    faces = inverse[t.faces]
    path = write_ply_binary(tmp_path / "t.ply", t.vertices[order].astype(np.float64), faces, endian,
                            normals=t.normals[order], uvs=t.uvs[order])
    m = load_quietly(path)
    np.testing.assert_array_equal(m.vertices, t.vertices[order])
    np.testing.assert_array_equal(m.faces, faces)
    np.testing.assert_allclose(m.normals, t.normals[order], atol=1e-7)
    np.testing.assert_array_equal(m.uvs, t.uvs[order])


def test_ply_without_normals_gets_angle_weighted(tmp_path):
    c = load_quietly(meshes.builtin_mesh_path("cube"))
    m = load_quietly(write_ply_binary(tmp_path / "c.ply", c.vertices.astype(np.float64), c.faces))
    assert m.normals_from == "angle-weighted"
    np.testing.assert_array_equal(m.normals, c.normals)


def test_degenerate_triangles_removed_with_one_warning(tmp_path):
    path = write(tmp_path / "degenerate.obj", """
        v 0 0 0
        v 1 0 0
        v 0 1 0
        v 2 0 0
        f 1 2 3
        f 1 2 4
        f 3 3 1
        f 2 3 4
        """)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        m = meshes.load_mesh(path)
    assert len(caught) == 1 and caught[0].category is MeshWarning
    message = str(caught[0].message)
    assert str(path) in message and "removed 2 degenerate" in message and "of 4" in message
    np.testing.assert_array_equal(m.faces, [[0, 1, 2], [1, 2, 3]])


def test_obj_normals_no_face_uses_give_a_warning(tmp_path):
    path = write(tmp_path / "unused_vn.obj", """
        v 0 0 0
        v 1 0 0
        v 0 1 0
        vn 1 0 0
        vn 1 0 0
        vn 1 0 0
        f 1 2 3
        """)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        m = meshes.load_mesh(path)
    assert len(caught) == 1 and caught[0].category is MeshWarning
    assert str(caught[0].message).startswith(f"{path}: the file has 3 vertex normals (vn) but no face")
    assert m.normals_from == "angle-weighted"
    np.testing.assert_array_equal(m.normals, [[0, 0, 1]] * 3)


def test_only_degenerate_triangles_is_an_error(tmp_path):
    path = write(tmp_path / "flat.obj", "v 0 0 0\nv 1 0 0\nv 2 0 0\nf 1 2 3\n")
    assert "no faces" in one_line_error(path, lambda: meshes.load_mesh(path))


BAD_OBJ = {
    "partial_normals": ("v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\nvn 0 0 1\nf 1//1 2//1 3//1\nf 2 4 3\n",
                        "normals for only some face corners"),
    "partial_corner_normals": ("v 0 0 0\nv 1 0 0\nv 0 1 0\nvn 0 0 1\nf 1//1 2 3//1\n",
                               "normals for only some face corners: 2 of 3"),
    "partial_uvs": ("v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nf 1/1 2 3\n", "uvs for only some face corners"),
    "index_out_of_range": ("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 7\n",
                           "line 4: vertex index 7 is out of range (the file has 3 vertices)"),
    "negative_out_of_range": ("v 0 0 0\nv 1 0 0\nf -1 -2 -3\nv 0 1 0\n", "line 3: vertex index -3 is out of range"),
    "normal_out_of_range": ("v 0 0 0\nv 1 0 0\nv 0 1 0\nvn 0 0 1\nf 1//1 2//1 3//2\n", "normal index 2 is out"),
    "index_zero": ("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 0 1 2\n", "index 0"),
    "nan_vertex": ("v 0 0 nan\nv 1 0 0\nv 0 1 0\nf 1 2 3\n", "line 1: the vertex (0, 0, nan) is not finite"),
    "inf_vertex": ("v 0 0 0\nv 1 0 inf\nv 0 1 0\nf 1 2 3\n", "line 2: the vertex (1, 0, inf) is not finite"),
    "huge_vertex": ("v 0 0 0\nv 1e39 0 0\nv 0 1 0\nf 1 2 3\n", "too large for float32"),
    "zero_normal": ("v 0 0 0\nv 1 0 0\nv 0 1 0\nvn 0 0 0\nf 1//1 2//1 3//1\n", "line 4: the vertex normal (0, 0, 0) is zero"),
    # A hostile pass (issue 18): an index beyond int64 was an OverflowError traceback; a normal too short
    # for float32 was said to be of zero length.
    "huge_index": ("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 99999999999999999999\n",
                   "line 4: vertex index '99999999999999999999' is out of range (a mesh file of at most 256 MiB "
                   "holds fewer vertices)"),
    "huge_negative_uv_index": ("v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nf 1/1 2/-99999999999999999999 3/1\n",
                               "line 5: texture coordinate index '-99999999999999999999' is out of range"),
    "index_of_5000_digits": ("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 " + "9" * 5000 + "\n",
                             "line 4: vertex index '9999999999999999999999999999999999999...' is out of range"),
    "tiny_normal": ("v 0 0 0\nv 1 0 0\nv 0 1 0\nvn 1e-300 0 1e-300\nf 1//1 2//1 3//1\n",
                    "line 4: the vertex normal (1e-300, 0, 1e-300) is too short for float32 (its largest component "
                    "is 1e-300; float32's smallest normal number is 1.18e-38)"),
    "normal_beyond_float32": ("v 0 0 0\nv 1 0 0\nv 0 1 0\nvn 0 0 1e39\nf 1//1 2//1 3//1\n",
                              "line 4: the vertex normal (0, 0, 1e+39) is too large for float32"),
    "fractional_index": ("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2.5 3\n", "line 4: '2.5' is not a vertex index"),
    "nul_bytes": ("\0" * 100, "not a text OBJ file (byte 0 is NUL)"),
    "vertex_with_a_word": ("v 0 0 0 1 extra\nv 1 0 0\nv 0 1 0\nf 1 2 3\n", "line 1: 'extra' is not a number"),
    "normal_of_4": ("v 0 0 0\nv 1 0 0\nv 0 1 0\nvn 0 0 1 0\nf 1//1 2//1 3//1\n",
                    "line 4: a vertex normal needs 3 components, got 4"),
    "uv_of_4": ("v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0 0 0\nf 1/1 2/1 3/1\n",
                "line 4: a texture coordinate has at most 3 components (u v w), got 4"),
    "only_other_statements": ("o thing\ng group\nusemtl red\n", "the mesh has no faces (the file has no v or f lines)"),
    "nan_normal": ("v 0 0 0\nv 1 0 0\nv 0 1 0\nvn 0 nan 1\nf 1//1 2//1 3//1\n", "normal (0, nan, 1) is not finite"),
    "empty": ("", "the mesh has no faces (the file is empty)"),
    "no_faces": ("v 0 0 0\nv 1 0 0\n", "no faces (the file has 2 vertices but no faces)"),
    "bad_number": ("v 0 0 zero\n", "line 1: 'zero' is not a number"),
    "short_vertex": ("v 0 0\n", "line 1: a vertex needs 3 coordinates"),
    "short_face": ("v 0 0 0\nv 1 0 0\nf 1 2\n", "line 3: a face needs at least 3 vertices"),
    "bad_corner": ("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3/4/5/6\n", "is not a face corner"),
}


@pytest.mark.parametrize("case", sorted(BAD_OBJ))
def test_bad_obj_files_raise_one_line_naming_the_file(tmp_path, case):
    text, expected = BAD_OBJ[case]
    path = tmp_path / f"{case}.obj"
    path.write_text(text)
    message = one_line_error(path, lambda: meshes.load_mesh(path))
    assert expected in message, message


PLY_HEAD = "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\n"
FACE_HEAD = "element face 1\nproperty list uchar int vertex_indices\nend_header\n"
BAD_PLY = {
    "index_out_of_range": (PLY_HEAD + FACE_HEAD + "0 0 0\n1 0 0\n0 1 0\n3 0 1 5\n",
                           "line 13 (face 0): vertex index 5 is out of range (the file has 3 vertices)"),
    "negative_index": (PLY_HEAD + FACE_HEAD + "0 0 0\n1 0 0\n0 1 0\n3 0 -1 2\n", "vertex index -1 is out of range"),
    "nan_vertex": (PLY_HEAD + FACE_HEAD + "0 0 0\nnan 0 0\n0 1 0\n3 0 1 2\n", "vertex 1 (nan, 0, 0) is not finite"),
    "empty": ("", "cannot read as PLY"),
    "not_ply": ("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n", "cannot read as PLY"),
    "no_faces": (PLY_HEAD + "end_header\n0 0 0\n1 0 0\n0 1 0\n", "no faces"),
    "truncated": (PLY_HEAD + FACE_HEAD + "0 0 0\n1 0 0\n", "truncated"),
    "two_corner_face": (PLY_HEAD + FACE_HEAD + "0 0 0\n1 0 0\n0 1 0\n2 0 1\n", "line 13 (face 0) has 2 vertices"),
    "zero_normal": (PLY_HEAD.replace("float z\n", "float z\nproperty float nx\nproperty float ny\nproperty float nz\n")
                    + FACE_HEAD + "0 0 0 0 0 1\n1 0 0 0 0 0\n0 1 0 0 0 1\n3 0 1 2\n",
                    "vertex 1: the normal (0, 0, 0) is zero"),
    # A hostile pass (issue 18): each was accepted and read wrong, or answered with the wrong words.
    "fractional_index": (PLY_HEAD + FACE_HEAD + "0 0 0\n1 0 0\n0 1 0\n3 0 1.9 2\n",
                         "line 13 (face 0): vertex_indices: '1.9' is not a whole number (declared int in the header)"),
    "uchar_beyond_255": (PLY_HEAD.replace("float x", "uchar x") + FACE_HEAD + "300 0 0\n1 0 0\n0 1 0\n3 0 1 2\n",
                         "line 10 (vertex 0): x: 300 does not fit the header's uchar (0..255)"),
    "normal_without_nz": (PLY_HEAD.replace("float z\n", "float z\nproperty float nx\nproperty float ny\n") + FACE_HEAD
                          + "0 0 0 0 0\n1 0 0 0 0\n0 1 0 0 0\n3 0 1 2\n",
                          "the PLY vertex element has nx, ny but not nz: a normal needs all three"),
    "u_without_v": (PLY_HEAD.replace("float z\n", "float z\nproperty float u\n") + FACE_HEAD
                    + "0 0 0 0\n1 0 0 0\n0 1 0 0\n3 0 1 2\n", "has u but not v: a uv needs both"),
    "count_below_the_body": (PLY_HEAD.replace("vertex 3", "vertex 2") + FACE_HEAD + "0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n",
                             "line 12 (face 0): 3 values where the header's properties take 1: the header's counts "
                             "(2 vertex, 1 face) may not match the body"),
    "faces_beyond_the_count": (PLY_HEAD + FACE_HEAD + "0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n3 2 1 0\n",
                               "line 14: more rows than the header declares (3 vertex, 1 face): a count is too small"),
    "negative_count": (PLY_HEAD.replace("vertex 3", "vertex -3") + FACE_HEAD + "0 0 0\n",
                       "line 3: element vertex: the count '-3' is negative"),
    "fractional_count": (PLY_HEAD.replace("vertex 3", "vertex 2.5") + FACE_HEAD, "the count '2.5' is not a whole number"),
    "element_without_count": (PLY_HEAD.replace("vertex 3", "vertex") + FACE_HEAD,
                              "line 3: expected 'element NAME COUNT', got 'element vertex'"),
    "property_without_name": (PLY_HEAD.replace("float z", "float") + FACE_HEAD,
                              "line 6: expected 'property TYPE NAME' or 'property list COUNT_TYPE TYPE NAME'"),
    "middle_endian": (PLY_HEAD.replace("ascii", "binary_middle_endian") + FACE_HEAD,
                      "line 2: unknown PLY format 'binary_middle_endian' (PLY has ascii, binary_little_endian, "
                      "binary_big_endian)"),
    "version_2": (PLY_HEAD.replace("1.0", "2.0") + FACE_HEAD, "line 2: PLY version '2.0'; phongref reads PLY 1.0"),
    "unknown_type": (PLY_HEAD.replace("float y", "quad y") + FACE_HEAD, "line 5: property y: unknown type 'quad'"),
    "float_list_length": (PLY_HEAD + FACE_HEAD.replace("uchar int", "float int"),
                          "a list's length type must be an integer type, got float"),
    "float_indices": (PLY_HEAD + FACE_HEAD.replace("uchar int", "uchar float") + "0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n",
                      "the PLY face property vertex_indices is a list of float; it must be a list of integers"),
    "list_coordinate": (PLY_HEAD.replace("property float x", "property list uchar float x") + FACE_HEAD
                        + "1 0 0 0\n1 1 0 0\n1 0 1 0\n3 0 1 2\n", "the PLY vertex property x is a list"),
    "huge_index": (PLY_HEAD + FACE_HEAD + "0 0 0\n1 0 0\n0 1 0\n3 0 1 99999999999999999999\n",
                   "line 13 (face 0): vertex_indices: '99999999999999999999' is out of range (declared int in the header)"),
    "index_beyond_int": (PLY_HEAD + FACE_HEAD + "0 0 0\n1 0 0\n0 1 0\n3 0 1 3000000000\n",
                         "vertex_indices: 3000000000 does not fit the header's int (-2147483648..2147483647)"),
    "list_shorter_than_its_length": (PLY_HEAD + FACE_HEAD + "0 0 0\n1 0 0\n0 1 0\n4 0 1 2\n",
                                     "line 13 (face 0): vertex_indices says 4 values, the row has 3 after it"),
    "huge_count": (PLY_HEAD.replace("vertex 3", "vertex 99999999999999999999") + FACE_HEAD + "0 0 0\n",
                   "line 3: element vertex 99999999999999999999: the file is truncated or the count is wrong"),
    "not_a_number": (PLY_HEAD + FACE_HEAD + "0 0 0\n1 zero 0\n0 1 0\n3 0 1 2\n",
                     "line 11 (vertex 1): y: 'zero' is not a number"),
    "float32_overflow": (PLY_HEAD + FACE_HEAD + "0 0 0\n1e39 0 0\n0 1 0\n3 0 1 2\n",
                         "vertex 1 (1e+39, 0, 0) is too large for float32"),
    "normal_too_short": (PLY_HEAD.replace("float z\n", "float z\nproperty double nx\nproperty double ny\nproperty double nz\n")
                         + FACE_HEAD + "0 0 0 1e-300 0 1e-300\n1 0 0 0 0 1\n0 1 0 0 0 1\n3 0 1 2\n",
                         "vertex 0: the normal (1e-300, 0, 1e-300) is too short for float32 (its largest component is "
                         "1e-300; float32's smallest normal number is 1.18e-38)"),
    "unknown_header_line": (PLY_HEAD.replace("element vertex", "elements vertex") + FACE_HEAD,
                            "line 3: 'elements vertex 3' is not a PLY header line"),
    "property_before_element": ("ply\nformat ascii 1.0\nproperty float x\nend_header\n",
                                "line 3: a property before any element"),
    "no_end_header": (PLY_HEAD, "cannot read as PLY: the file has no end_header line"),
    "blank_row": (PLY_HEAD + FACE_HEAD + "0 0 0\n\n1 0 0\n0 1 0\n3 0 1 2\n",
                  "line 11 (vertex 1): 0 values where the header's properties take 3"),
}


@pytest.mark.parametrize("case", sorted(BAD_PLY))
def test_bad_ply_files_raise_one_line_naming_the_file(tmp_path, case):
    text, expected = BAD_PLY[case]
    path = tmp_path / f"{case}.ply"
    path.write_text(text)
    message = one_line_error(path, lambda: meshes.load_mesh(path))
    assert expected in message, message


@pytest.mark.parametrize("tail, words", [
    (b"\n", "the PLY body has 1 bytes after its last element: the header's counts (3 vertex, 1 face) do not cover"),
    (-1, "the PLY file is truncated: it ends in face 0 of 1 (the header declares 3 vertex, 1 face)"),
    (-40, "line 3: element vertex 3: the file is truncated or the count is wrong"),
])
def test_binary_ply_whose_body_does_not_match_its_header(tmp_path, tail, words):
    path = write_ply_binary(tmp_path / "t.ply", [(0, 0, 0), (1, 0, 0), (0, 1, 0)], [[0, 1, 2]])
    data = path.read_bytes()
    path.write_bytes(data + tail if isinstance(tail, bytes) else data[:tail])
    assert words in one_line_error(path, lambda: meshes.load_mesh(path))


def test_binary_ply_list_longer_than_the_file(tmp_path):
    path = write_ply_binary(tmp_path / "t.ply", [(0, 0, 0), (1, 0, 0), (0, 1, 0)], [[0, 1, 2]])
    data = bytearray(path.read_bytes())
    data[-13] = 200  # the face's length byte: 200 indices, 12 bytes of them left
    path.write_bytes(bytes(data))
    assert "truncated: it ends in face 0 of 1" in one_line_error(path, lambda: meshes.load_mesh(path))


@pytest.mark.parametrize("endian", ["<", ">"])
def test_binary_ply_with_triangles_and_quads_reads_every_face(tmp_path, endian):
    # Lists of several lengths are read row by row: the quad becomes the fan (0 2 3), (0 3 4).
    square = [(0, 0, 0), (1, 0, 0), (1, 1, 0), (0, 1, 0), (2, 0, 0)]
    path = write_ply_binary(tmp_path / "mixed.ply", square, [[0, 1, 2], [1, 4, 2, 3], [3, 0, 2]], endian)
    m = load_quietly(path)
    np.testing.assert_array_equal(m.faces, [[0, 1, 2], [1, 4, 2], [1, 2, 3], [3, 0, 2]])
    np.testing.assert_array_equal(m.polygons, [0, 1, 1, 2])


def test_file_problems_raise_one_line_naming_the_file(tmp_path, monkeypatch):
    missing = tmp_path / "missing.obj"
    assert "no such file" in one_line_error(missing, lambda: meshes.load_mesh(missing))
    stl = tmp_path / "mesh.stl"
    stl.write_text("solid x\n")
    assert "unknown mesh format (extension '.stl'" in one_line_error(stl, lambda: meshes.load_mesh(stl))
    bare = tmp_path / "mesh"
    assert "unknown mesh format (no extension" in one_line_error(bare, lambda: meshes.load_mesh(bare))
    folder = tmp_path / "folder.obj"
    folder.mkdir()
    assert "a directory, not a mesh file" in one_line_error(folder, lambda: meshes.load_mesh(folder))
    bare_folder = tmp_path / "folder"
    bare_folder.mkdir()
    assert "a directory, not a mesh file" in one_line_error(bare_folder, lambda: meshes.load_mesh(bare_folder))
    binary = tmp_path / "binary.obj"
    binary.write_bytes(b"v 0 0 0\n\xff\xfe\n")
    assert "not a text OBJ file" in one_line_error(binary, lambda: meshes.load_mesh(binary))
    big = meshes.builtin_mesh_path("cube")
    monkeypatch.setattr(meshes, "MAX_FILE_BYTES", 100)
    assert "more than the 100" in one_line_error(big, lambda: meshes.load_mesh(big))
    monkeypatch.setattr(meshes, "MAX_FILE_BYTES", 2**28)
    monkeypatch.setattr(meshes, "MAX_TRIANGLES", 10)
    assert "12 triangles, more than the 10" in one_line_error(big, lambda: meshes.load_mesh(big))


def test_builtin_meshes():
    assert meshes.builtin_mesh_names() == ("corrugated", "corrugated_split", "cube", "cube_faceted", "octahedron",
                                           "prism", "t_junction", "t_junction_fixed")
    prism = load_quietly(meshes.builtin_mesh_path("prism"))  # closed, its flat faces outward of its centroid
    assert len(prism.boundary_edges(weld=True)) == 0
    centre = prism.vertices.mean(axis=0)
    assert (prism.face_normals() * (prism.vertices[prism.faces].mean(axis=1) - centre)).sum(axis=1).min() > 0
    for name in ("cube", "cube_faceted", "octahedron"):  # the solids (the rest are open demo sheets)
        m = load_quietly(meshes.builtin_mesh_path(name))
        assert (m.face_normals() * m.vertices[m.faces].mean(axis=1)).sum(axis=1).min() > 0  # outward
        assert len(m.boundary_edges(weld=True)) == 0  # closed
        assert meshes.load_builtin_mesh(name).face_count == m.face_count
    assert "known: corrugated, corrugated_split, cube, cube_faceted, octahedron, prism, t_junction" in one_line_error(
        "built-in meshes", lambda: meshes.builtin_mesh_path("teapot"))


# ------------------------------------------------------------------------- Mesh


def test_mesh_is_frozen_and_read_only():
    m = meshes.grid()
    with pytest.raises(FrozenInstanceError):
        m.source = "x"
    with pytest.raises(ValueError):
        m.vertices[0, 0] = 5.0
    assert m.vertices.dtype == np.float32 and m.faces.dtype == np.int32 and m.normals.dtype == np.float32
    assert m.uvs.dtype == np.float32 and "grid(nx=1, ny=1)" in repr(m)


def test_mesh_checks_its_arrays():
    v = np.float32([[0, 0, 0], [1, 0, 0], [0, 1, 0]])
    n = np.float32([[0, 0, 1]] * 3)
    assert Mesh(v, [[0, 1, 2]], n, None, "ok").face_count == 1
    cases = [
        (dict(faces=[[0, 1, 3]]), "index out of range"),
        (dict(faces=np.zeros((0, 3), int)), "no faces"),
        (dict(faces=[[0.0, 1.0, 2.0]]), "integer array"),
        (dict(faces=[[0, 1, 1]]), "zero area"),
        (dict(vertices=v[:, :2]), "vertices must be a (V, 3) array"),
        (dict(vertices=np.float32([[0, 0, 0], [1, 0, 0], [0, np.nan, 0]])), "vertices[2] is not finite"),
        (dict(normals=n * 2), "not a unit vector"),
        (dict(normals=n[:2]), "normals must be a (3, 3) array"),
        (dict(uvs=np.zeros((3, 3))), "uvs must be a (3, 2) array"),
    ]
    for change, expected in cases:
        args = dict(vertices=v, faces=[[0, 1, 2]], normals=n, uvs=None, source="arrays") | change
        assert expected in one_line_error("arrays", lambda args=args: Mesh(**args))


# -------------------------------------------------------------------- generators


def test_uv_sphere():
    rings, segments, r = 6, 10, 2.5
    s = meshes.uv_sphere(rings, segments, r)
    assert s.vertex_count == (rings + 1) * (segments + 1) and s.face_count == 2 * segments * (rings - 1)
    p = s.vertices.astype(np.float64)
    np.testing.assert_allclose(np.linalg.norm(p, axis=1), r, rtol=2e-7)  # on the sphere
    np.testing.assert_allclose(s.normals, p / np.linalg.norm(p, axis=1, keepdims=True), atol=2e-7)  # exact
    # Mitsuba's sphere uv, from the positions: u = atan2(y, x)/2π in [0, 1), v = acos(z/r)/π
    u = np.mod(np.arctan2(p[:, 1], p[:, 0]) / (2 * np.pi), 1.0)
    v = np.arccos(np.clip(p[:, 2] / r, -1, 1)) / np.pi
    off_pole = (np.arange(s.vertex_count) >= segments + 1) & (np.arange(s.vertex_count) < rings * (segments + 1))
    seam = np.arange(s.vertex_count) % (segments + 1) == segments
    np.testing.assert_allclose(s.uvs[off_pole & ~seam, 0], u[off_pole & ~seam], atol=1e-6)
    np.testing.assert_allclose(s.uvs[off_pole & seam, 0], 1.0)
    np.testing.assert_allclose(s.uvs[:, 1], v, atol=1e-6)
    # seam duplicated: no triangle's u spans more than one segment
    assert np.ptp(s.uvs[s.faces, 0], axis=1).max() <= 1.0 / segments + 1e-6
    assert (s.face_normals() * s.vertices[s.faces].mean(axis=1)).sum(axis=1).min() > 0  # outward
    assert len(s.boundary_edges(weld=True)) == 0  # closed once the seam and poles are welded
    np.testing.assert_array_equal(s.vertices[[0, -1]], [[0, 0, r], [0, 0, -r]])


def test_icosphere_counts_and_geometry():
    for s in range(5):
        ico = meshes.icosphere(s, 2.0)
        assert ico.vertex_count == 10 * 4**s + 2 and ico.face_count == 20 * 4**s
        edges = len(np.unique(np.sort(np.concatenate([ico.faces[:, [0, 1]], ico.faces[:, [1, 2]],
                                                      ico.faces[:, [2, 0]]]), axis=1), axis=0))
        assert ico.vertex_count - edges + ico.face_count == 2  # Euler: a closed sphere
        assert len(ico.boundary_edges()) == 0
        p = ico.vertices.astype(np.float64)
        np.testing.assert_allclose(np.linalg.norm(p, axis=1), 2.0, rtol=2e-7)
        np.testing.assert_allclose(ico.normals, p / 2.0, atol=2e-7)
        assert (ico.face_normals() * ico.vertices[ico.faces].mean(axis=1)).sum(axis=1).min() > 0
        assert ico.uvs is None
    base = meshes.icosphere(0)
    np.testing.assert_array_equal(base.vertices, meshes.icosphere(2).vertices[:12])  # documented order
    lengths = np.linalg.norm(base.vertices[base.faces] - base.vertices[base.faces[:, [1, 2, 0]]], axis=2)
    np.testing.assert_allclose(lengths, lengths.mean(), rtol=1e-6)  # regular icosahedron


@pytest.mark.parametrize("caps", [False, True])
def test_cylinder(caps):
    segments, r, h = 12, 0.5, 3.0
    c = meshes.cylinder(segments, r, h, caps=caps)
    assert c.face_count == (4 if caps else 2) * segments
    side = np.arange(c.vertex_count) < 2 * (segments + 1)
    p = c.vertices.astype(np.float64)
    np.testing.assert_allclose(np.linalg.norm(p[side, :2], axis=1), r, rtol=2e-7)
    np.testing.assert_allclose(c.normals[side], p[side] * [1 / r, 1 / r, 0], atol=2e-7)  # radial
    assert set(p[:, 2].tolist()) == {0.0, h}
    u = np.mod(np.arctan2(p[side, 1], p[side, 0]) / (2 * np.pi), 1.0)
    seam = np.arange(2 * (segments + 1)) % (segments + 1) == segments
    np.testing.assert_allclose(c.uvs[side][~seam, 0], u[~seam], atol=1e-6)
    np.testing.assert_allclose(c.uvs[side, 1], p[side, 2] / h)
    np.testing.assert_allclose(np.sort(c.bounds()[0]), np.sort([-r, -r, 0]), atol=1e-6)
    centre = np.array([0, 0, h / 2])
    assert (c.face_normals() * (c.vertices[c.faces].mean(axis=1) - centre)).sum(axis=1).min() > 0
    if caps:
        np.testing.assert_array_equal(np.abs(c.normals[~side]), [[0, 0, 1]] * int((~side).sum()))
        assert len(c.boundary_edges(weld=True)) == 0
    else:
        assert len(c.boundary_edges(weld=True)) == 2 * segments  # the two open rims


def test_torus_normals_are_perpendicular_to_the_tube_circle():
    R, r = 2.0, 0.5
    t = meshes.torus(9, 7, R, r)
    assert t.vertex_count == 10 * 8 and t.face_count == 2 * 9 * 7
    p = t.vertices.astype(np.float64)
    xy = p[:, :2] / np.linalg.norm(p[:, :2], axis=1, keepdims=True)
    centre = np.column_stack([R * xy, np.zeros(len(p))])  # nearest point of the tube's circle
    np.testing.assert_allclose(np.linalg.norm(p - centre, axis=1), r, rtol=1e-6)
    np.testing.assert_allclose(t.normals, (p - centre) / r, atol=1e-6)
    tangent = np.column_stack([-xy[:, 1], xy[:, 0], np.zeros(len(p))])  # of the tube's circle
    assert np.abs((t.normals * tangent).sum(axis=1)).max() < 1e-6
    assert ((t.face_normals() * (t.vertices[t.faces].mean(axis=1) - centre[t.faces].mean(axis=1))).sum(axis=1)
            > 0).all()
    assert len(t.boundary_edges(weld=True)) == 0
    assert len(t.boundary_edges()) == 2 * (9 + 7)  # the uv seams, split
    assert np.ptp(t.uvs[t.faces], axis=1).max() <= 1 / 7 + 1e-6


def test_grid():
    g = meshes.grid(4, 3)
    assert g.vertex_count == 5 * 4 and g.face_count == 2 * 4 * 3
    np.testing.assert_array_equal(g.normals, [[0, 0, 1]] * 20)
    np.testing.assert_array_equal(g.face_normals(), [[0, 0, 1]] * 24)  # counter-clockwise from +z
    np.testing.assert_allclose(g.uvs, (g.vertices[:, :2] + 1) / 2, atol=1e-7)  # Mitsuba's rectangle
    np.testing.assert_array_equal(g.bounds(), [[-1, -1, 0], [1, 1, 0]])
    np.testing.assert_array_equal(g.vertices[5], np.float32([-1, -1 + 2 / 3, 0]))  # vertex j*(nx+1) + i
    assert len(g.boundary_edges()) == 2 * (4 + 3)


GENERATOR_ERRORS = [
    ("uv_sphere", dict(rings=1), "rings: must be an integer >= 2, got 1"),
    ("uv_sphere", dict(segments=2), "segments: must be an integer >= 3, got 2"),
    ("uv_sphere", dict(rings=3.0), "rings: must be an integer >= 2, got 3.0"),
    ("uv_sphere", dict(rings=True), "rings: must be an integer >= 2, got True"),
    ("uv_sphere", dict(radius=0.0), "radius: must be within [1e-06, 1e+06], got 0.0"),
    ("uv_sphere", dict(radius=float("nan")), "radius: must be within"),
    ("uv_sphere", dict(radius="1"), "radius: must be a number, got '1'"),
    ("uv_sphere", dict(rings=10**6, segments=10**6), "rings, segments: would make 1999998000000 triangles"),
    ("icosphere", dict(subdivisions=9), "subdivisions: would make 5242880 triangles, more than the 5000000"),
    ("icosphere", dict(subdivisions=-1), "subdivisions: must be an integer >= 0"),
    ("cylinder", dict(height=-1), "height: must be within"),
    ("cylinder", dict(caps=1), "caps: must be true or false, got 1"),
    ("torus", dict(radius=1.0, tube=1.5), "tube: must be less than radius (1), got 1.5"),
    ("torus", dict(rings=2), "rings: must be an integer >= 3"),
    ("grid", dict(nx=0), "nx: must be an integer >= 1, got 0"),
    ("grid", dict(nx=10**7), "nx, ny: would make 20000000 triangles"),
    ("teapot", dict(resolution=0), "resolution: must be an integer >= 1, got 0"),
    ("teapot", dict(resolution=300), "resolution: would make 5757600 triangles"),
    ("teapot", dict(scale=1e7), "scale: must be within [1e-06, 1e+06], got 10000000.0"),
]


@pytest.mark.parametrize(("kind", "params", "expected"), GENERATOR_ERRORS)
def test_generator_parameters_are_checked(kind, params, expected):
    message = one_line_error(kind, lambda: meshes.generate(kind, **params))
    assert message == f"{kind}: {expected}" or message.startswith(f"{kind}: {expected}"), message


def test_generate_by_name():
    assert set(meshes.GENERATORS) == {"uv_sphere", "icosphere", "cylinder", "torus", "grid", "teapot"}
    a, b = meshes.generate("torus", rings=5, segments=4), meshes.torus(rings=5, segments=4)
    np.testing.assert_array_equal(a.vertices, b.vertices)
    assert a.source == b.source == "torus(rings=5, segments=4, radius=1.0, tube=0.25)"
    assert "kind: unknown kind 'cone' (known: uv_sphere, icosphere" in one_line_error(
        "mesh generator", lambda: meshes.generate("cone"))
    assert one_line_error("grid", lambda: meshes.generate("grid", nx=2, size=3)) == (
        "grid: size: unknown parameter (known: nx, ny)")
    err = pytest.raises(MeshError, meshes.generate, "torus", tube=2.0).value
    assert (err.source, err.key, err.problem) == ("torus", "tube", "must be less than radius (1), got 2")


# ------------------------------------------------------------------------ teapot


@pytest.mark.parametrize("n", [2, 3, 8])
def test_teapot_counts_and_boundary(n):
    t = meshes.teapot(n)
    # 32 patches of n×n quads, less one triangle per quad at the 8 patches' poles
    # (three.js's TeapotGeometry, Eric Haines: "Total triangles = 32*2*n*n - 8*n").
    assert t.face_count == 64 * n * n - 8 * n and t.vertex_count == 32 * (n + 1) ** 2
    # Patches meet without cracks: welded, only the real openings remain: the
    # rim's inner edge and the lid's edge (4 patches each, n edges per patch),
    # and both ends of the handle and of the spout (2 patches each).
    assert len(t.boundary_edges(weld=True)) == 4 * n + 4 * n + 4 * 2 * n == 16 * n
    assert (t.uvs >= 0).all() and (t.uvs <= 1).all()


def test_teapot_bounding_box_is_the_published_one():
    lo, hi = meshes.teapot(32).bounds()
    # The standard data's box: x from -3 (handle) to 3.434 (spout), y ±2, z from 0 to 3.15.
    np.testing.assert_allclose(lo, [-3.0, -2.0, 0.0], atol=1e-6)
    np.testing.assert_allclose(hi, [3.434, 2.0, 3.15], atol=1e-3)
    lo2, hi2 = meshes.teapot(32, scale=0.5).bounds()
    np.testing.assert_allclose(lo2, lo * 0.5, rtol=1e-6)
    np.testing.assert_allclose(hi2, hi * 0.5, rtol=1e-6)


def test_teapot_faces_point_outward_by_ray_casting():
    # Independent of the normals: a point just off each face on its front side
    # is outside the teapot (an even number of crossings along a ray), just
    # behind it is inside. Where the handle and spout pass into the body the
    # parity is ambiguous, so most, not all, faces must agree.
    t = meshes.teapot(5)
    tri = t.vertices[t.faces].astype(np.float64)
    centre = tri.mean(axis=1)
    n = t.face_normals().astype(np.float64)
    d = np.array([0.3, -0.5, 0.81])
    d /= np.linalg.norm(d)
    outside = crossings(centre + 1e-3 * n, tri, d) % 2 == 0
    inside = crossings(centre - 1e-3 * n, tri, d) % 2 == 1
    assert (outside & inside).mean() > 0.95
    # the body's faces all point away from the axis (a body of revolution, convex there)
    body = slice(4 * 2 * 25, 12 * 2 * 25)  # patches 4..11, 2·5² triangles each (no poles)
    radial = centre[body] * [1, 1, 0]
    assert ((n[body] * radial).sum(axis=1) > 0).mean() > 0.95


def test_teapot_normals():
    n = 16
    t = meshes.teapot(n)
    np.testing.assert_allclose(np.linalg.norm(t.normals.astype(np.float64), axis=1), 1.0, atol=1e-6)
    # analytic normals agree with the fine tessellation's faces
    corner = t.normals[t.faces]
    assert (np.einsum("fkc,fc->fk", corner, t.face_normals()) > 0.6).all()
    # the degenerate patch corners: the lid's pole looks up, the bottom's down
    top = np.all(t.vertices == np.float32([0, 0, 3.15]), axis=1)
    bottom = np.all(t.vertices == [0, 0, 0], axis=1)
    assert top.sum() == 4 * (n + 1) and bottom.sum() == 4 * (n + 1)
    np.testing.assert_allclose(t.normals[top], [[0, 0, 1]] * top.sum(), atol=1e-6)
    np.testing.assert_allclose(t.normals[bottom], [[0, 0, -1]] * bottom.sum(), atol=1e-6)
    # the surface normal is continuous across the body's patch seams: welded copies agree
    body = np.arange(4 * (n + 1) ** 2, 12 * (n + 1) ** 2)
    _, inverse = np.unique(t.vertices[body], axis=0, return_inverse=True)
    for group in np.unique(inverse.reshape(-1)):
        copies = t.normals[body[inverse.reshape(-1) == group]]
        assert np.abs(copies - copies[0]).max() < 1e-5


def flat_patch(collapse_column):
    """A patch in the z = 0 plane whose row 0 (and, optionally, column 0 too) is one point.

    Row 0 only: a quarter disc, rows at radius i/3, columns at angle (π/2)·j/3;
    u runs along the angle and v outwards, so ∂P/∂u × ∂P/∂v = -z. Row and
    column: C_ij = (j/3, i/3, 0) for i, j >= 1, else 0, a regular map with
    ∂P/∂u × ∂P/∂v = +z inside.
    """
    c = np.zeros((1, 4, 4, 3))
    for i in range(4):
        for j in range(4):
            if collapse_column:
                c[0, i, j] = [j / 3, i / 3, 0.0] if i and j else 0.0
            else:
                angle = np.pi / 2 * j / 3
                c[0, i, j] = [i / 3 * np.cos(angle), i / 3 * np.sin(angle), 0.0]
    return c


@pytest.mark.parametrize("collapse_column", [False, True])
def test_patch_poles_get_the_limit_normal(collapse_column):
    # A flat patch's normal is its plane's everywhere, at the collapsed edge too.
    # With the column collapsed as well, the corner has no derivative at all
    # and takes its neighbours' mean.
    n = 6
    m = meshes._tessellate(flat_patch(collapse_column), n, 1.0, "patch")
    z = 1.0 if collapse_column else -1.0
    np.testing.assert_allclose(m.normals, [[0, 0, z]] * (n + 1) ** 2, atol=1e-12)
    np.testing.assert_array_equal(m.face_normals(), [[0, 0, z]] * m.face_count)
    assert m.face_count == 2 * n * n - (2 * n if collapse_column else n)


def test_teapot_patch_data_is_the_standard_set():
    control = meshes._teapot_patches()
    assert control.shape == (32, 4, 4, 3)
    lines = [ln for ln in (meshes._data_dir() / "teapot.txt").read_text().splitlines() if not ln.startswith("#")]
    assert lines[0] == "32" and lines[33] == "306" and len(lines) == 34 + 306
    # the first control point and the bottom's pole, as published
    np.testing.assert_array_equal(control[0, 0, 0], [1.4, 0.0, 2.4])
    np.testing.assert_array_equal(control[28, 0, 0], [0.0, 0.0, 0.0])


def test_doctests():
    # Other libraries in the same process may change numpy's print options.
    with np.printoptions(precision=8, suppress=False, floatmode="maxprec", legacy=False, linewidth=75):
        result = doctest.testmod(meshes, optionflags=doctest.NORMALIZE_WHITESPACE)
    assert result.attempted >= 2 and result.failed == 0


# ----------------------------------------------------------- self-intersection (issue 18)


def edge_crosses(p, q, tri) -> bool:
    """Whether the segment p–q passes through the triangle (Möller–Trumbore in float64, written out)."""
    a, b, c = (np.asarray(x, np.float64) for x in tri)
    d = np.asarray(q, np.float64) - p
    e1, e2 = b - a, c - a
    h = np.cross(d, e2)
    det = e1 @ h
    if abs(det) < 1e-300:
        return False
    s = p - a
    u = (s @ h) / det
    qv = np.cross(s, e1)
    v = (d @ qv) / det
    t = (e2 @ qv) / det
    return bool(u >= 0 and v >= 0 and u + v <= 1 and 0 < t < 1)


def faces_cross(mesh, k, m) -> bool:
    v = mesh.vertices.astype(np.float64)
    fk, fm = v[mesh.faces[k]], v[mesh.faces[m]]
    return any(edge_crosses(fk[i], fk[(i + 1) % 3], fm) for i in range(3)) or \
        any(edge_crosses(fm[i], fm[(i + 1) % 3], fk) for i in range(3))


@pytest.mark.parametrize("amplitude", [-1.2, 1.5])
def test_a_sphere_displaced_through_its_centre_is_found_to_cross_itself(amplitude):
    from phongref.scene import ProceduralHeight

    # sin·sin of amplitude > 1 pushes part of a unit sphere through its centre (the issue's −3: 6 flips).
    mesh = meshes.displace(meshes.uv_sphere(16, 32), ProceduralHeight("sine", (4.0, 2.0)), amplitude)
    found = meshes.self_intersection(mesh)
    assert found is not None and faces_cross(mesh, *found)
    vk, vm = mesh.vertices[mesh.faces[found[0]]], mesh.vertices[mesh.faces[found[1]]]
    assert not (vk[:, None, :] == vm[None, :, :]).all(axis=-1).any()  # not neighbours: no shared position


def gently_displaced_sphere():
    from phongref.scene import ProceduralHeight

    return meshes.displace(meshes.uv_sphere(32, 64), ProceduralHeight("noise", (8.0, 4.0), 7), 0.05)


@pytest.mark.parametrize("make", [
    lambda: meshes.uv_sphere(16, 32), meshes.torus, meshes.icosphere, lambda: meshes.cylinder(caps=True), meshes.grid,
    gently_displaced_sphere,
])
def test_surfaces_that_do_not_cross_themselves_are_not_reported(make):
    assert meshes.self_intersection(make()) is None


def test_the_utah_teapots_spout_and_handle_pass_into_its_body():
    t = meshes.teapot(6)
    found = meshes.self_intersection(t)
    assert found is not None and faces_cross(t, *found)
