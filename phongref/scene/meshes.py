"""Triangle meshes: loading OBJ and PLY files, and generating meshes.

A :class:`Mesh` is a frozen record of numpy arrays, ready to hand to either
renderer: positions, counter-clockwise triangles, unit vertex normals, optional
uvs, and where it came from (for messages). It is built by

- :func:`load_mesh` — a Wavefront OBJ or a PLY file, vertices kept in file
  order (vertex ``i`` of the file is vertex ``i`` of the mesh);
- :func:`load_builtin_mesh` — the small meshes shipped in ``phongref/data/meshes``
  (:func:`builtin_mesh_names` lists them);
- the generators :func:`uv_sphere`, :func:`icosphere`, :func:`cylinder`,
  :func:`torus`, :func:`grid` and :func:`teapot` (the Utah teapot tessellated
  from Newell's Bézier patches), also reachable by name through
  :func:`generate` (``generate("torus", rings=32)``), which is what a scene
  file's mesh object will call.

Conventions
-----------
- A triangle ``(i0, i1, i2)`` is front-facing where it winds counter-clockwise;
  its face normal is ``normalize(cross(p1 - p0, p2 - p0))``.
- Vertex normals are unit vectors. A file's normals are used when the file gives
  one for every face corner; otherwise they are the angle-weighted normals of
  Thürmer and Wüthrich, computed as Mitsuba 3 computes them
  (:func:`angle_weighted_normals`). Compute them once here and give the same
  normals to both renderers (docs/design.md, "Facts kept for planned work").
- Zero-area triangles are never kept: a file's are removed with one
  :class:`MeshWarning` that counts them; the generators leave out the ones
  their poles would make (the counts below are after that).
- A vertex that no triangle uses gets the normal (1, 0, 0) unless the file
  gives it one: the placeholder Mitsuba's scalar variants choose (it is never
  shaded).
- Every problem is one :class:`MeshError` line naming the file (or generator)
  and the problem, e.g. ``scenes/pot.obj: line 12: vertex index 9 is out of
  range (the file has 8 vertices)`` or ``torus: tube: must be less than radius
  (1), got 1.5``.

Why OBJ and PLY are not read with trimesh
-----------------------------------------
trimesh (checked: 5.2.5) cannot keep an OBJ file's order and its per-corner
data at once. ``trimesh.load(path, process=False, maintain_order=True)`` keeps
the vertex order, but where faces give normals or uvs it gives a position used
with several normals (a cube with one normal per face) just one of them and
drops the vertices after the last one a face uses; it silently ignores normals
that only some corners have; it splits the mesh at every ``usemtl`` (and
``force="mesh"`` then joins the parts in reverse order, each repeating all the
vertices); and ``force="mesh"`` discards the file's normals altogether. So OBJ
is read here, with the rules of :func:`load_mesh`. So is PLY: trimesh's
``load_ply`` drops unreferenced vertices, reorders or splits vertices by uv
(``fix_texture``), triangulates quads out of order and indexes uvs by faces
before checking the indices; and its decoder casts text values to the
header's types without a word (an index of 1.9 becomes 1, a ``uchar`` of 300
becomes 44), reads any format line as little-endian binary and cannot read
binary lists of several lengths. phongref's PLY reader is strict: the three
formats of PLY 1.0, every type known, counts whole and within the body, every
text value a number of its declared type and range, and every row, list and
byte accounted for.
"""

from __future__ import annotations

import functools
import inspect
import math
import os
import warnings
from collections.abc import Callable
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path

import numpy as np

from phongref.elementary import asin, sincos
from phongref.errors import PhongrefError

__all__ = [
    "GENERATORS",
    "displace",
    "self_intersection",
    "MAX_FILE_BYTES",
    "MAX_TRIANGLES",
    "Mesh",
    "MeshError",
    "MeshWarning",
    "angle_weighted_normals",
    "builtin_mesh_names",
    "builtin_mesh_path",
    "cylinder",
    "generate",
    "grid",
    "icosphere",
    "load_builtin_mesh",
    "load_mesh",
    "teapot",
    "torus",
    "uv_sphere",
]

#: The most triangles a mesh may have, loaded or generated, so that a typo
#: (``resolution = 8000``) is refused in a line instead of filling the memory.
MAX_TRIANGLES = 5_000_000

#: The largest mesh file phongref reads (256 MiB).
MAX_FILE_BYTES = 256 * 1024 * 1024

# Bounds on lengths given to the generators; the same as the scene format's
# MIN_LENGTH and MAX_COORD (docs/scene-format.md, "Limits").
MIN_LENGTH = 1e-6
MAX_LENGTH = 1e6

#: The normal given to a vertex that no triangle uses (Mitsuba's placeholder).
PLACEHOLDER_NORMAL = (1.0, 0.0, 0.0)

_FORMATS = (".obj", ".ply")


class MeshError(PhongrefError, ValueError):
    """A mesh file or generator parameter is unusable.

    ``str(error)`` is one line, ``"<source>: <problem>"`` or, for a parameter,
    ``"<source>: <key>: <problem>"`` (the scene parser can re-raise it with the
    scene's own file and key path from ``source``, ``key`` and ``problem``).
    """

    def __init__(self, source: str, problem: str, key: str | None = None) -> None:
        self.source = source
        self.key = key
        self.problem = problem
        super().__init__(f"{source}: {key}: {problem}" if key else f"{source}: {problem}")


class MeshWarning(UserWarning):
    """Something in a mesh file was repaired (degenerate triangles removed)."""


# --------------------------------------------------------------------------- Mesh


@dataclass(frozen=True, eq=False)
class Mesh:
    """A triangle mesh; its arrays are read-only copies.

    - ``vertices``: ``(V, 3)`` float32 positions.
    - ``faces``: ``(F, 3)`` int32 vertex indices, counter-clockwise = front,
      every triangle of non-zero area, ``F >= 1``.
    - ``normals``: ``(V, 3)`` float32 unit vertex normals.
    - ``uvs``: ``(V, 2)`` float32 texture coordinates, or ``None``.
    - ``source``: the file path or the generator call that made it, for messages.
    - ``normals_from``: ``"file"``, ``"angle-weighted"``, ``"analytic"`` or
      ``"given"`` (built directly from arrays).
    - ``polygons``: ``(F,)`` int32, the polygon each triangle belongs to, or
      ``None`` when every triangle is its own polygon. A polygon's triangles
      are consecutive and form a fan ``(c0, c1, c2), (c0, c2, c3), …`` of its
      corners ``c0 … ck`` (see :func:`polygon_loops`): the quads of a file or
      a generator stay quads for a scanline rasterizer, while both ray
      casters see the triangles.

    Constructing one checks all of this and raises :class:`MeshError`.
    """

    vertices: np.ndarray
    faces: np.ndarray
    normals: np.ndarray
    uvs: np.ndarray | None
    source: str
    normals_from: str = field(default="given")
    polygons: np.ndarray | None = None

    def __post_init__(self) -> None:
        src = str(self.source)
        v = _float_array(src, "vertices", self.vertices, 3)
        n_v = len(v)
        faces = np.asarray(self.faces)
        if faces.ndim != 2 or faces.shape[1] != 3 or not (
            np.issubdtype(faces.dtype, np.integer) or faces.size == 0
        ):
            raise MeshError(src, f"faces must be an (F, 3) integer array, got shape {faces.shape}")
        if len(faces) == 0:
            raise MeshError(src, "the mesh has no faces")
        if len(faces) > MAX_TRIANGLES:
            raise MeshError(src, f"{len(faces)} triangles, more than the {MAX_TRIANGLES} phongref accepts")
        if faces.min() < 0 or faces.max() >= n_v:
            bad = int(np.flatnonzero((faces < 0).any(1) | (faces >= n_v).any(1))[0])
            raise MeshError(src, f"face {bad} {faces[bad].tolist()}: index out of range ({n_v} vertices)")
        faces = faces.astype(np.int32)
        zero = _zero_area(v, faces)
        if zero.any():
            raise MeshError(src, f"face {int(np.flatnonzero(zero)[0])} has zero area")
        normals = _float_array(src, "normals", self.normals, 3, rows=n_v)
        length = np.linalg.norm(normals.astype(np.float64), axis=1)
        if np.any(np.abs(length - 1.0) > 1e-5):
            bad = int(np.flatnonzero(np.abs(length - 1.0) > 1e-5)[0])
            raise MeshError(src, f"normal {bad} is not a unit vector (length {length[bad]:.7g})")
        uvs = None if self.uvs is None else _float_array(src, "uvs", self.uvs, 2, rows=n_v)
        if self.normals_from not in ("file", "angle-weighted", "analytic", "given"):
            raise MeshError(src, f"normals_from must be file, angle-weighted, analytic or given, "
                                 f"got {self.normals_from!r}")
        polygons = None if self.polygons is None else _check_polygons(src, faces, self.polygons)
        for name, value in (("vertices", v), ("faces", faces), ("normals", normals), ("uvs", uvs),
                            ("polygons", polygons)):
            if value is not None:
                value.setflags(write=False)
            object.__setattr__(self, name, value)
        object.__setattr__(self, "source", src)

    @property
    def vertex_count(self) -> int:
        return len(self.vertices)

    @property
    def face_count(self) -> int:
        return len(self.faces)

    def face_normals(self) -> np.ndarray:
        """``(F, 3)`` float32 unit face normals, ``normalize(cross(p1 - p0, p2 - p0))``."""
        n = _face_cross(self.vertices, self.faces)
        return (n / np.linalg.norm(n, axis=1, keepdims=True)).astype(np.float32)

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """The lower and upper corners of the bounding box of the vertices faces use."""
        used = self.vertices[np.unique(self.faces)]
        return used.min(axis=0), used.max(axis=0)

    def boundary_edges(self, weld: bool = False) -> np.ndarray:
        """``(E, 2)`` vertex-index pairs of the edges that exactly one triangle has.

        With ``weld``, vertices at the same position count as one (the teapot's
        patches, a sphere's seam): the pairs then hold the first such vertex.
        A closed surface has none; an open one's boundary is listed.
        """
        ids = np.arange(self.vertex_count)
        if weld:
            _, first, inverse = np.unique(self.vertices, axis=0, return_index=True, return_inverse=True)
            ids = first[inverse.reshape(-1)]
        f = ids[self.faces]
        edges = np.sort(np.concatenate([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]]), axis=1)
        edges = edges[edges[:, 0] != edges[:, 1]]
        unique, counts = np.unique(edges, axis=0, return_counts=True)
        return unique[counts == 1]

    def __repr__(self) -> str:
        uv = "with uvs" if self.uvs is not None else "no uvs"
        return (f"Mesh({self.source!r}: {self.vertex_count} vertices, {self.face_count} triangles, "
                f"{self.normals_from} normals, {uv})")


def _fan_continues(faces: np.ndarray) -> np.ndarray:
    """``(F,)`` bool: triangle i continues the fan of triangle i − 1 (same c0, shared edge c0–c_prev)."""
    out = np.zeros(len(faces), dtype=bool)
    out[1:] = (faces[1:, 0] == faces[:-1, 0]) & (faces[1:, 1] == faces[:-1, 2])
    return out


def polygon_ids(faces: np.ndarray, hint: np.ndarray) -> np.ndarray | None:
    """Polygon ids of consecutive fan triangles: ``hint`` (the source polygon of each triangle)
    split wherever the fan breaks (a degenerate triangle removed from its middle).

    Returns None when every triangle is its own polygon.
    """
    hint = np.asarray(hint)
    start = np.ones(len(faces), dtype=bool)
    start[1:] = (hint[1:] != hint[:-1]) | ~_fan_continues(faces)[1:]
    if start.all():
        return None
    return (np.cumsum(start) - 1).astype(np.int32)


def _check_polygons(src: str, faces: np.ndarray, polygons) -> np.ndarray:
    ids = np.asarray(polygons)
    if ids.shape != (len(faces),) or not np.issubdtype(ids.dtype, np.integer):
        raise MeshError(src, f"polygons must be an ({len(faces)},) integer array, got shape {ids.shape}")
    step = np.diff(ids)
    if ids[0] != 0 or ((step != 0) & (step != 1)).any():
        raise MeshError(src, "polygons must number the triangles' polygons 0, 1, 2, … in order")
    broken = (step == 0) & ~_fan_continues(faces)[1:]
    if broken.any():
        k = int(np.flatnonzero(broken)[0]) + 1
        raise MeshError(src, f"face {k} does not continue the fan of polygon {int(ids[k])}")
    return ids.astype(np.int32)


def polygon_loops(faces: np.ndarray, polygons: np.ndarray | None) -> tuple[np.ndarray, np.ndarray]:
    """Every polygon's corners in order, from its fan: ``(offsets (P + 1,), corners (Σ sizes,))``."""
    faces = np.asarray(faces)
    if polygons is None:
        return np.arange(0, 3 * len(faces) + 1, 3, dtype=np.int64), faces.reshape(-1).astype(np.int32)
    start = np.ones(len(faces), dtype=bool)
    start[1:] = polygons[1:] != polygons[:-1]
    # A polygon's first triangle gives c0 c1 c2; each further one its last corner.
    take = np.where(start[:, None], np.ones((1, 3), bool), np.array([[False, False, True]]))
    corners = faces[take]
    sizes = np.bincount(polygons) + 2
    return np.concatenate([[0], np.cumsum(sizes)]).astype(np.int64), corners.astype(np.int32)


def _float_array(src: str, name: str, value, width: int, rows: int | None = None) -> np.ndarray:
    a = np.array(value, dtype=np.float32)
    if a.ndim != 2 or a.shape[1] != width or (rows is not None and len(a) != rows):
        want = f"({'V' if rows is None else rows}, {width})"
        raise MeshError(src, f"{name} must be a {want} array, got shape {a.shape}")
    finite = np.isfinite(a).all(axis=1)
    if not finite.all():
        bad = int(np.flatnonzero(~finite)[0])
        raise MeshError(src, f"{name}[{bad}] is not finite: {a[bad].tolist()}")
    return a


def _face_cross(vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """cross(p1 - p0, p2 - p0) per face, in float64 from the float32 positions."""
    p = vertices.astype(np.float64)
    p0 = p[faces[:, 0]]
    return np.cross(p[faces[:, 1]] - p0, p[faces[:, 2]] - p0)


def _zero_area(vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """The faces of zero area: float64 arithmetic on the float32 positions gives cross = 0."""
    return ~np.any(_face_cross(vertices, faces) != 0.0, axis=1)


# ----------------------------------------------------------------- vertex normals


def _unit_angle(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """The angle between unit vectors, acos(a·b) in drjit's cancellation-free form."""
    dot = np.einsum("ij,ij->i", a, b)
    half = asin(np.minimum(np.linalg.norm(np.where((dot >= 0.0)[:, None], a - b, a + b), axis=1) * 0.5, 1.0))
    return np.where(dot >= 0.0, 2.0 * half, np.pi - 2.0 * half)


def angle_weighted_normals(vertices, faces) -> np.ndarray:
    """Angle-weighted vertex normals (Thürmer and Wüthrich 1998), as Mitsuba 3 computes them.

    For each face of non-zero area, ``n_f = normalize(cross(p1 - p0, p2 - p0))``;
    at each of its corners, ``θ`` is the angle between the two edges leaving the
    corner, and the corner's vertex accumulates ``θ·n_f``; each vertex normal is
    the accumulated vector normalised. A vertex with nothing accumulated gets
    :data:`PLACEHOLDER_NORMAL`. Computed in float64 (Mitsuba: float32) and
    rounded once. Returns ``(V, 3)`` float32.

    >>> cube = load_builtin_mesh("cube")
    >>> cube.vertices[7], np.round(angle_weighted_normals(cube.vertices, cube.faces)[7] * 3 ** 0.5, 6)
    (array([1., 1., 1.], dtype=float32), array([1., 1., 1.], dtype=float32))
    """
    p = np.asarray(vertices, dtype=np.float32).astype(np.float64)
    f = np.asarray(faces, dtype=np.int64)
    acc = np.zeros((len(p), 3))
    if len(f):
        n = _face_cross(p, f)
        length = np.linalg.norm(n, axis=1)
        ok = length > 0.0
        f, n = f[ok], n[ok] / length[ok, None]
        for k in range(3):
            corner = p[f[:, k]]
            d0 = p[f[:, (k + 1) % 3]] - corner
            d1 = p[f[:, (k + 2) % 3]] - corner
            d0 /= np.linalg.norm(d0, axis=1, keepdims=True)
            d1 /= np.linalg.norm(d1, axis=1, keepdims=True)
            weighted = n * _unit_angle(d0, d1)[:, None]
            for c in range(3):
                acc[:, c] += np.bincount(f[:, k], weights=weighted[:, c], minlength=len(p))
    return _normalize_or_placeholder(acc)


def _normalize_or_placeholder(acc: np.ndarray) -> np.ndarray:
    length = np.linalg.norm(acc, axis=1)
    out = np.empty_like(acc)
    ok = length > 0.0
    out[ok] = acc[ok] / length[ok, None]
    out[~ok] = PLACEHOLDER_NORMAL
    return out.astype(np.float32)


# ----------------------------------------------------------------------- loading


def load_mesh(path: str | os.PathLike) -> Mesh:
    """Load a Wavefront OBJ (``.obj``) or PLY (``.ply``, ASCII or binary) file.

    - **Order**: the mesh's vertices ``0 .. V-1`` are the file's vertices in file
      order (unreferenced ones included), and triangles follow the file's faces
      in order. A polygon ``(c0, c1, ..., ck)`` becomes the fan
      ``(c0, c1, c2), (c0, c2, c3), ...``.
    - **Normals** come from the file when it gives one for every face corner
      (OBJ ``vn`` referenced by every ``f`` corner; PLY ``nx ny nz``), normalised;
      a file that gives them for only some corners is refused. Otherwise they are
      :func:`angle_weighted_normals`.
    - **uvs** come from the file when it gives them for every face corner (OBJ
      ``vt``; PLY ``u v``, ``s t``, ``texture_u texture_v`` or
      ``texture_s texture_t``), else ``None``; some corners only is refused too.
      (PLY per-face ``texcoord`` lists are ignored.)
    - **OBJ corners**: a position that faces use with different normals or uvs
      (a cube with one normal per face) becomes several mesh vertices: the
      file's vertex keeps its index with the values of its first use, and each
      further combination is a new vertex appended after the file's vertices,
      in order of first use. Equal values count as the same, whatever their
      ``vt``/``vn`` index. Negative (relative) indices are understood;
      ``o``, ``g``, ``s``, ``usemtl``, ``mtllib``, ``l``, ``p`` and other
      statements are ignored.
    - **Repairs**: zero-area triangles are removed with one :class:`MeshWarning`
      that counts them. Open and non-manifold meshes are fine. An OBJ file with
      ``vn`` lines that no face refers to gets a :class:`MeshWarning` too (its
      normals are then angle-weighted: OBJ ties normals to corners only).

    Raises :class:`MeshError` (one line naming the file) for a missing or
    unreadable file, one over :data:`MAX_FILE_BYTES`, an unknown extension,
    text that is not OBJ or PLY, an index out of range, a non-finite vertex,
    normal or uv, normals or uvs for only some corners, a zero-length normal,
    no faces, or more than :data:`MAX_TRIANGLES` triangles.
    """
    source = os.fspath(path)
    p = Path(source)
    suffix = p.suffix.lower()
    if p.is_dir():
        raise MeshError(source, "a directory, not a mesh file")
    if suffix not in _FORMATS:
        what = f"extension '{p.suffix}'" if p.suffix else "no extension"
        raise MeshError(source, f"unknown mesh format ({what}; phongref reads .obj and .ply)")
    try:
        st = p.stat()
    except FileNotFoundError:
        raise MeshError(source, "no such file") from None
    except OSError as exc:
        raise MeshError(source, f"cannot read: {exc.strerror or exc}") from None
    if not p.is_file():
        raise MeshError(source, "not a regular file")
    if st.st_size > MAX_FILE_BYTES:
        raise MeshError(source, f"the file has {st.st_size} bytes, more than the {MAX_FILE_BYTES} "
                                f"({MAX_FILE_BYTES // 2**20} MiB) phongref reads")
    try:
        data = p.read_bytes()
    except OSError as exc:
        raise MeshError(source, f"cannot read: {exc.strerror or exc}") from None
    raw = _read_obj(data, source) if suffix == ".obj" else _read_ply(data, source)
    mesh, removed = _assemble(raw, source)
    for note in raw.notes:
        warnings.warn(f"{source}: {note}", MeshWarning, stacklevel=2)
    if removed:
        warnings.warn(
            f"{source}: removed {removed} degenerate (zero-area) triangle{'s' if removed != 1 else ''} "
            f"of {removed + mesh.face_count}",
            MeshWarning,
            stacklevel=2,
        )
    return mesh


@dataclass
class _Raw:
    """A file's contents before assembly; corner arrays are per triangle corner, (T, 3)."""

    positions: np.ndarray  # (n, 3) float64
    corner_v: np.ndarray  # (T, 3) int64 vertex index per corner
    corner_uv: np.ndarray | None  # (T, 3, 2) float64, or None
    corner_n: np.ndarray | None  # (T, 3, 3) float64 unit normals, or None
    # PLY: attributes per vertex instead of per corner
    vertex_uv: np.ndarray | None = None
    vertex_n: np.ndarray | None = None
    notes: list[str] = field(default_factory=list)  # warnings to give, one each
    polygon: np.ndarray | None = None  # (T,) the file's polygon of each triangle


def _assemble(raw: _Raw, source: str) -> tuple[Mesh, int]:
    positions = raw.positions.astype(np.float32)
    n_file = len(positions)
    corner_v = raw.corner_v
    vertex_uv, vertex_n = raw.vertex_uv, raw.vertex_n
    if raw.corner_uv is not None or raw.corner_n is not None:
        # OBJ: one mesh vertex per distinct (position, uv, normal) combination.
        keys = [corner_v.reshape(-1)]
        tables = []
        for values in (raw.corner_uv, raw.corner_n):
            if values is not None:
                flat = values.astype(np.float32).reshape(-1, values.shape[-1])
                table, inverse = np.unique(flat, axis=0, return_inverse=True)
                keys.append(inverse.reshape(-1))
                tables.append(table)
            else:
                tables.append(None)
        key = np.stack(keys, axis=1)
        unique, first, inverse = np.unique(key, axis=0, return_index=True, return_inverse=True)
        order = np.argsort(first, kind="stable")
        rank = np.empty_like(order)
        rank[order] = np.arange(len(order))
        in_order = unique[order]
        _, first_of_vertex = np.unique(in_order[:, 0], return_index=True)
        primary = np.zeros(len(in_order), dtype=bool)
        primary[first_of_vertex] = True
        new_index = np.empty(len(in_order), dtype=np.int64)
        new_index[primary] = in_order[primary, 0]
        new_index[~primary] = n_file + np.arange(int((~primary).sum()))
        corner_v = new_index[rank[inverse.reshape(-1)]].reshape(-1, 3)
        positions = np.concatenate([positions, positions[in_order[~primary, 0]]])
        column = 1
        for which, table in enumerate(tables):
            if table is None:
                continue
            values = np.zeros((len(positions), table.shape[1]), dtype=np.float32)
            values[new_index] = table[in_order[:, column]]
            column += 1
            if which == 0:
                vertex_uv = values
            else:
                vertex_n = values
    faces = corner_v.astype(np.int32)
    zero = _zero_area(positions, faces)
    removed = int(zero.sum())
    if removed == len(faces):
        which = "its only triangle has" if removed == 1 else f"all {removed} triangles have"
        raise MeshError(source, f"the mesh has no faces: {which} zero area")
    faces = faces[~zero]
    polygons = None if raw.polygon is None else polygon_ids(faces, raw.polygon[~zero])
    if vertex_n is not None:
        # Referenced normals were checked; an unreferenced vertex may have none.
        normals = np.array(vertex_n, dtype=np.float64)
        length = np.linalg.norm(normals, axis=1)
        usable = np.isfinite(length) & (length > 0.0)
        normals[usable] /= length[usable, None]
        normals[~usable] = PLACEHOLDER_NORMAL
        normals = normals.astype(np.float32)
        normals_from = "file"
    else:
        normals = angle_weighted_normals(positions, faces)
        normals_from = "angle-weighted"
    if vertex_uv is not None:
        vertex_uv = np.array(vertex_uv, dtype=np.float32)
        vertex_uv[~np.isfinite(vertex_uv).all(axis=1)] = 0.0
    return Mesh(positions, faces, normals, vertex_uv, source, normals_from, polygons), removed


def _check_triangle_count(source: str, count: int) -> None:
    if count > MAX_TRIANGLES:
        raise MeshError(source, f"{count} triangles, more than the {MAX_TRIANGLES} phongref accepts")


def _fan(polygon_sizes: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """For polygons of the given sizes stored one after another, the fan triangles.

    Returns (corner positions into the flat corner list, (T, 3); polygon of each triangle).
    """
    sizes = polygon_sizes.astype(np.int64)
    starts = np.concatenate([[0], np.cumsum(sizes)[:-1]])
    tris_per = sizes - 2
    polygon = np.repeat(np.arange(len(sizes)), tris_per)
    k = np.arange(int(tris_per.sum())) - np.repeat(np.cumsum(tris_per) - tris_per, tris_per)
    base = starts[polygon]
    return np.stack([base, base + k + 1, base + k + 2], axis=1), polygon


# ------------------------------------------------------------------------- OBJ


_PLURAL = {"vertex": "vertices", "texture coordinate": "texture coordinates", "normal": "normals",
           "face": "faces", "triangle": "triangles"}


def _counted(n: int, what: str) -> str:
    """``"1 vertex"``, ``"3 vertices"``."""
    return f"{n} {what if n == 1 else _PLURAL.get(what, what + 's')}"


def _read_obj(data: bytes, source: str) -> _Raw:
    try:
        text = data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise MeshError(source, f"not a text OBJ file (byte {exc.start} is not UTF-8)") from None
    if "\0" in text:  # valid UTF-8, but no text file holds it
        raise MeshError(source, f"not a text OBJ file (byte {data.index(0)} is NUL)")
    positions: list[float] = []
    position_line: list[int] = []
    texcoords: list[float] = []
    texcoord_line: list[int] = []
    normals: list[float] = []
    normal_line: list[int] = []
    corners: list[int] = []  # (v, vt, vn) per corner, -1 = none; 0-based, not yet range-checked
    sizes: list[int] = []
    face_line: list[int] = []

    def number(token: str, lineno: int) -> float:
        try:
            return float(token)
        except ValueError:
            raise MeshError(source, f"line {lineno}: {_show(token)} is not a number") from None

    def index(token: str, count: int, what: str, lineno: int) -> int:
        try:
            i = int(token)
        except ValueError:  # also a number beyond int()'s 4300 digits
            if not token.lstrip("+-").isdecimal():
                raise MeshError(source, f"line {lineno}: {_show(token)} is not a {what} index") from None
            i = _MAX_OBJ_INDEX + 1
        if abs(i) > _MAX_OBJ_INDEX:  # no file phongref reads holds that many: say so before numpy overflows
            most = f"a mesh file of at most {MAX_FILE_BYTES // 2**20} MiB holds fewer {_PLURAL[what]}"
            raise MeshError(source, f"line {lineno}: {what} index {_show(token)} is out of range ({most})")
        if i > 0:
            return i - 1
        if i < 0 and count + i >= 0:
            return count + i
        if i == 0:
            raise MeshError(source, f"line {lineno}: {what} index 0 (OBJ indices start at 1)")
        raise MeshError(source, f"line {lineno}: {what} index {i} is out of range "
                                f"(only {count} {_PLURAL[what]} before this line)")

    pending = ""
    start = 0
    for lineno, line in enumerate(text.splitlines(), 1):
        if not pending:
            start = lineno
        if line.endswith("\\"):
            pending += line[:-1] + " "
            continue
        line, pending = pending + line, ""
        hash_at = line.find("#")
        if hash_at >= 0:
            line = line[:hash_at]
        parts = line.split()
        if not parts:
            continue
        keyword = parts[0]
        if keyword == "v":
            if len(parts) < 4:
                raise MeshError(source, f"line {start}: a vertex needs 3 coordinates")
            positions += (number(parts[1], start), number(parts[2], start), number(parts[3], start))
            for extra in parts[4:]:  # a w, or a colour: numbers that are not used
                number(extra, start)
            position_line.append(start)
        elif keyword == "vt":
            if len(parts) < 2:
                raise MeshError(source, f"line {start}: a texture coordinate needs at least u")
            if len(parts) > 4:
                raise MeshError(source, f"line {start}: a texture coordinate has at most 3 components "
                                        f"(u v w), got {len(parts) - 1}")
            texcoords += (number(parts[1], start), number(parts[2], start) if len(parts) > 2 else 0.0)
            if len(parts) > 3:
                number(parts[3], start)
            texcoord_line.append(start)
        elif keyword == "vn":
            if len(parts) != 4:
                raise MeshError(source, f"line {start}: a vertex normal needs 3 components, "
                                        f"got {len(parts) - 1}")
            normals += (number(parts[1], start), number(parts[2], start), number(parts[3], start))
            normal_line.append(start)
        elif keyword == "f":
            if len(parts) < 4:
                raise MeshError(source, f"line {start}: a face needs at least 3 vertices")
            n_v, n_t, n_n = len(position_line), len(texcoord_line), len(normal_line)
            for corner in parts[1:]:
                fields = corner.split("/")
                if len(fields) > 3 or not fields[0]:
                    raise MeshError(source, f"line {start}: {_show(corner)} is not a face corner")
                corners.append(index(fields[0], n_v, "vertex", start))
                corners.append(index(fields[1], n_t, "texture coordinate", start)
                               if len(fields) > 1 and fields[1] else -1)
                corners.append(index(fields[2], n_n, "normal", start)
                               if len(fields) > 2 and fields[2] else -1)
            sizes.append(len(parts) - 1)
            face_line.append(start)
    if not sizes:
        what = ("is empty" if not text.strip() else "has no v or f lines" if not position_line
                else f"has {_counted(len(position_line), 'vertex')} but no faces")
        raise MeshError(source, f"the mesh has no faces (the file {what})")
    sizes_a = np.array(sizes, dtype=np.int64)
    _check_triangle_count(source, int((sizes_a - 2).sum()))
    corner_table = np.array(corners, dtype=np.int64).reshape(-1, 3)
    tri, polygon = _fan(sizes_a)
    tri_line = np.array(face_line, dtype=np.int64)[polygon]
    counts = {"vertex": len(position_line), "texture coordinate": len(texcoord_line),
              "normal": len(normal_line)}
    for column, what in enumerate(counts):
        idx = corner_table[:, column]
        bad = idx >= counts[what]
        if bad.any():
            k = int(np.flatnonzero(bad)[0])
            line = face_line[int(np.searchsorted(np.cumsum(sizes_a), k, side="right"))]
            raise MeshError(source, f"line {line}: {what} index {idx[k] + 1} is out of range "
                                    f"(the file has {_counted(counts[what], what)})")
    pos = np.array(positions, dtype=np.float64).reshape(-1, 3)
    _check_finite(source, pos, position_line, "vertex")
    result_uv = result_n = None
    notes = []
    if normal_line and not (corner_table[:, 2] >= 0).any():
        notes.append(f"the file has {len(normal_line)} vertex normals (vn) but no face corner refers to one "
                     f"(f v//vn): the normals are angle-weighted instead")
    for column, what, table, lines in ((1, "uvs", texcoords, texcoord_line),
                                       (2, "normals", normals, normal_line)):
        idx = corner_table[tri, column]
        have = idx >= 0
        if not have.any():
            continue
        if not have.all():
            k = int(np.flatnonzero(~have.all(axis=1))[0])
            raise MeshError(source, f"{what} for only some face corners: {int(have.sum())} of {have.size} "
                                    f"corners have one (line {tri_line[k]} has a corner without)")
        values = np.array(table, dtype=np.float64).reshape(len(lines), -1)
        used = np.unique(idx)
        name = "texture coordinate" if column == 1 else "vertex normal"
        _check_finite(source, values[used], [lines[i] for i in used], name)
        if column == 2:
            unusable = used[~_usable_normals(values[used])]
            if len(unusable):
                k = unusable[0]
                raise MeshError(source, f"line {lines[k]}: the vertex normal {_fmt(values[k])} "
                                        f"{_normal_problem(values[k])}")
            length = np.linalg.norm(values, axis=1)
            values = values / np.where(length > 0.0, length, 1.0)[:, None]
            result_n = values[idx]
        else:
            result_uv = values[idx]
    return _Raw(pos, corner_table[tri, 0], result_uv, result_n, notes=notes, polygon=polygon)


_FLOAT32_MAX = float(np.finfo(np.float32).max)
#: Larger OBJ indices are out of range in any file phongref reads (and would overflow int64).
_MAX_OBJ_INDEX = MAX_FILE_BYTES


def _first_bad(values: np.ndarray) -> tuple[int, str] | None:
    """The first row with a non-finite value or one float32 cannot hold, and which it is."""
    finite = np.isfinite(values).all(axis=1)
    fits = finite & (np.abs(values) <= _FLOAT32_MAX).all(axis=1)
    if fits.all():
        return None
    k = int(np.flatnonzero(~fits)[0])
    return k, "is not finite" if not finite[k] else "is too large for float32"


def _check_finite(source: str, values: np.ndarray, lines: list[int], what: str) -> None:
    bad = _first_bad(values)
    if bad is not None:
        k, problem = bad
        raise MeshError(source, f"line {lines[k]}: the {what} {_fmt(values[k])} {problem}")


def _fmt(v: np.ndarray) -> str:
    return "(" + ", ".join(f"{x:g}" for x in v) + ")"


def _show(token: str) -> str:
    return repr(token if len(token) <= 40 else token[:37] + "...")


# ------------------------------------------------------------------------- PLY

_PLY_UV_NAMES = (("u", "v"), ("s", "t"), ("texture_u", "texture_v"), ("texture_s", "texture_t"))
_PLY_NORMAL_NAMES = ("nx", "ny", "nz")
#: PLY's property types (Turk's names and the sized ones) as numpy type codes.
_PLY_TYPES = {"char": "i1", "int8": "i1", "uchar": "u1", "uint8": "u1", "short": "i2", "int16": "i2",
              "ushort": "u2", "uint16": "u2", "int": "i4", "int32": "i4", "uint": "u4", "uint32": "u4",
              "float": "f4", "float32": "f4", "double": "f8", "float64": "f8"}
#: The three PLY formats and their byte orders ("" for text).
_PLY_FORMATS = {"ascii": "", "binary_little_endian": "<", "binary_big_endian": ">"}
_STRUCT_CODES = {"i1": "b", "u1": "B", "i2": "h", "u2": "H", "i4": "i", "u4": "I", "f4": "f", "f8": "d"}


@dataclass
class _PlyProperty:
    name: str
    type: str  # the file's type name, e.g. "uchar"
    count_type: str | None = None  # a list's length type; None for a single value


@dataclass
class _PlyElement:
    name: str
    count: int
    line: int  # its header line
    properties: list[_PlyProperty] = field(default_factory=list)
    #: Per property: a single value's ``(count,)`` array, or a list's ``(lengths (count,), values)``.
    values: dict = field(default_factory=dict)
    first_line: int | None = None  # the file line of its first row (text PLY), for messages

    def where(self, row: int) -> str:
        """``"line 12 (face 3)"`` (text) or ``"face 3"`` (binary)."""
        return (f"line {self.first_line + row} ({self.name} {row})" if self.first_line is not None
                else f"{self.name} {row}")


def _ply_header(data: bytes, source: str) -> tuple[list[_PlyElement], str, int, int]:
    """The elements a PLY header declares, the byte order ("" for text), the body's offset, its lines.

    Strict where trimesh's header reader is not: the format must be one of
    the three PLY has, counts whole and not negative, every type known.
    """
    elements: list[_PlyElement] = []
    order: str | None = None
    pos, lineno = 0, 0
    while True:
        end = data.find(b"\n", pos)
        if end < 0:
            what = "is empty" if not data.strip() else "has no end_header line"
            if lineno == 0 and not data.startswith(b"ply"):
                what = "does not start with 'ply'"
            raise MeshError(source, f"cannot read as PLY: the file {what}")
        lineno += 1
        raw, pos = data[pos:end].rstrip(b"\r"), end + 1
        try:
            line = raw.decode("ascii")
        except UnicodeDecodeError:
            raise MeshError(source, f"cannot read as PLY: header line {lineno} is not ASCII text") from None
        words = line.split()
        if lineno == 1:
            if line.strip() != "ply":
                raise MeshError(source, "cannot read as PLY: the file does not start with 'ply'")
            continue
        keyword = words[0] if words else ""

        def bad(problem: str, lineno: int = lineno) -> MeshError:
            return MeshError(source, f"line {lineno}: {problem}")

        if keyword in ("comment", "obj_info"):
            continue
        if keyword == "end_header":
            break
        if keyword == "format":
            if order is not None:
                raise bad("a second format line")
            if len(words) != 3 or words[1] not in _PLY_FORMATS:
                got = words[1] if len(words) > 1 else ""
                raise bad(f"unknown PLY format {_show(got)} (PLY has {', '.join(_PLY_FORMATS)})")
            if words[2] != "1.0":
                raise bad(f"PLY version {_show(words[2])}; phongref reads PLY 1.0")
            order = _PLY_FORMATS[words[1]]
        elif keyword == "element":
            if order is None:
                raise bad("an element before the format line")
            if len(words) != 3:
                raise bad(f"expected 'element NAME COUNT', got {_show(line.strip())}")
            name, count = words[1], words[2]
            if not count.isdecimal():
                negative = count[0] == "-" and count[1:].isdecimal()
                problem = "is negative" if negative else "is not a whole number"
                raise bad(f"element {name}: the count {_show(count)} {problem}")
            if any(e.name == name for e in elements):
                raise bad(f"a second element {name!r}")
            elements.append(_PlyElement(name, int(count), lineno))
        elif keyword == "property":
            if not elements:
                raise bad("a property before any element")
            e = elements[-1]
            if len(words) == 3:
                prop = _PlyProperty(words[2], words[1])
            elif len(words) == 5 and words[1] == "list":
                prop = _PlyProperty(words[4], words[3], words[2])
                if prop.count_type in _PLY_TYPES and _PLY_TYPES[prop.count_type][0] == "f":
                    raise bad(f"property {prop.name}: a list's length type must be an integer type, "
                              f"got {prop.count_type}")
            else:
                raise bad(f"expected 'property TYPE NAME' or 'property list COUNT_TYPE TYPE NAME', "
                          f"got {_show(line.strip())}")
            for t in (prop.type, prop.count_type):
                if t is not None and t not in _PLY_TYPES:
                    raise bad(f"property {prop.name}: unknown type {_show(t)} (PLY has "
                              f"{', '.join(_PLY_TYPES)})")
            if any(p.name == prop.name for p in e.properties):
                raise bad(f"element {e.name} has a second property {prop.name!r}")
            e.properties.append(prop)
        else:
            raise bad(f"{_show(line.strip())} is not a PLY header line (element, property, comment, "
                      "obj_info, format or end_header)")
    if order is None:
        raise MeshError(source, "cannot read as PLY: the header has no format line")
    for e in elements:
        if e.count and not e.properties:
            raise MeshError(source, f"line {e.line}: element {e.name} has {e.count} rows but no properties")
    # Before reading: counts the body cannot hold (a typo, a huge number) are refused in a line.
    left = len(data) - pos
    for e in elements:
        if order:
            least = sum(np.dtype(_PLY_TYPES[p.count_type or p.type]).itemsize for p in e.properties)
        else:
            least = 2 * len(e.properties)  # a value and a separator each
        if e.count * least > left + 1:
            raise MeshError(source, f"line {e.line}: element {e.name} {e.count}: the file is truncated or "
                                    f"the count is wrong ({e.count} {e.name} rows need at least "
                                    f"{e.count * least} bytes; the body has {left} left)")
        left -= e.count * least
    return elements, order, pos, lineno


def _ply_numbers(tokens: list[str], ply_type: str, element: _PlyElement, prop: str,
                 row_of: Callable[[int], int], source: str) -> np.ndarray:
    """Text values as the header's type declares them: whole numbers in the type's range, or float64."""
    code = _PLY_TYPES[ply_type]
    if code[0] == "f":
        try:
            return np.array(tokens, dtype=np.float64)
        except ValueError:
            k = next(i for i, s in enumerate(tokens) if not _parses(float, s))
            raise MeshError(source, f"{element.where(row_of(k))}: {prop}: {_show(tokens[k])} is not a "
                                    "number") from None
    try:
        values = np.array(tokens, dtype=np.int64)
    except (ValueError, OverflowError):
        k = next(i for i, s in enumerate(tokens) if not _parses(int, s) or abs(int(s)) >= 2**63)
        problem = "is not a whole number" if not _parses(int, tokens[k]) else "is out of range"
        raise MeshError(source, f"{element.where(row_of(k))}: {prop}: {_show(tokens[k])} {problem} "
                                f"(declared {ply_type} in the header)") from None
    info = np.iinfo(code)
    outside = (values < info.min) | (values > info.max)
    if outside.any():
        k = int(np.flatnonzero(outside)[0])
        raise MeshError(source, f"{element.where(row_of(k))}: {prop}: {values[k]} does not fit the header's "
                                f"{ply_type} ({info.min}..{info.max})")
    return values


def _ply_count(token: str, ply_type: str) -> int | None:
    """A list's length as its (integer) type holds it, or None."""
    try:
        n = int(token)
    except ValueError:
        return None
    info = np.iinfo(_PLY_TYPES[ply_type])
    return n if info.min <= n <= info.max else None


def _parses(kind: type, token: str) -> bool:
    try:
        kind(token)
    except ValueError:
        return False
    return True


def _ply_text_body(elements: list[_PlyElement], body: bytes, header_lines: int, source: str) -> None:
    """Fill each element's values from a text body: one row per line, every value as its type says."""
    try:
        lines = body.decode("ascii").splitlines()
    except UnicodeDecodeError as exc:
        raise MeshError(source, f"the PLY body is not ASCII text (byte {exc.start} of the body)") from None
    cursor = 0
    counts = ", ".join(f"{e.count} {e.name}" for e in elements)
    for e in elements:
        e.first_line = header_lines + 1 + cursor
        rows = lines[cursor:cursor + e.count]
        if len(rows) < e.count:
            raise MeshError(source, f"the PLY file is truncated: the body ends after {len(rows)} of "
                                    f"{e.count} {e.name} rows (the header declares {counts})")
        cursor += e.count
        tokens: dict[str, list[str]] = {p.name: [] for p in e.properties}
        lengths: dict[str, list[int]] = {p.name: [] for p in e.properties if p.count_type}
        want = len(e.properties)
        mismatch = ("values where the header's properties take {}: the header's counts ({}) may not "
                    "match the body")
        if not lengths:  # no lists: every row the same number of values
            flat = " ".join(rows).split()
            if len(flat) != e.count * want:
                k = next(i for i, r in enumerate(rows) if len(r.split()) != want)
                raise MeshError(source, f"{e.where(k)}: {len(rows[k].split())} "
                                        f"{mismatch.format(want, counts)}")
            for j, p in enumerate(e.properties):
                e.values[p.name] = _ply_numbers(flat[j::want], p.type, e, p.name, lambda k: k, source)
            continue
        for k, row in enumerate(rows):
            fields = row.split()
            i = 0
            for p in e.properties:
                if i >= len(fields):
                    raise MeshError(source, f"{e.where(k)}: the row ends before its {p.name} "
                                            f"({len(fields)} values; the header's counts ({counts}) may not "
                                            "match the body)")
                if p.count_type is None:
                    tokens[p.name].append(fields[i])
                    i += 1
                    continue
                n = _ply_count(fields[i], p.count_type)
                if n is None:  # not a whole number of the count's type: the typed parse says why
                    _ply_numbers([fields[i]], p.count_type, e, f"{p.name} (its length)",
                                 lambda _, k=k: k, source)
                items = fields[i + 1:i + 1 + int(n)]
                if len(items) < n:
                    raise MeshError(source, f"{e.where(k)}: {p.name} says {n} values, the row has "
                                            f"{len(items)} after it")
                tokens[p.name] += items
                lengths[p.name].append(int(n))
                i += 1 + int(n)
            if i != len(fields):
                raise MeshError(source, f"{e.where(k)}: {len(fields)} {mismatch.format(i, counts)}")
        for p in e.properties:
            if p.count_type is None:
                e.values[p.name] = _ply_numbers(tokens[p.name], p.type, e, p.name, lambda k: k, source)
            else:
                ends = np.cumsum(lengths[p.name])
                e.values[p.name] = (np.array(lengths[p.name], dtype=np.int64), _ply_numbers(
                    tokens[p.name], p.type, e, p.name,
                    lambda k, ends=ends: int(np.searchsorted(ends, k, side="right")), source))
    extra = next((i for i in range(cursor, len(lines)) if lines[i].strip()), None)
    if extra is not None:
        raise MeshError(source, f"line {header_lines + 1 + extra}: more rows than the header declares "
                                f"({counts}): a count is too small")


def _ply_binary_body(elements: list[_PlyElement], body: bytes, order: str, source: str) -> None:
    """Fill each element's values from a binary body (lists of one length read at once, others row by row)."""
    import struct

    offset = 0
    counts = ", ".join(f"{e.count} {e.name}" for e in elements)

    def truncated(e: _PlyElement, row: int) -> MeshError:
        return MeshError(source, f"the PLY file is truncated: it ends in {e.name} {row} of {e.count} "
                                 f"(the header declares {counts})")

    for e in elements:
        codes = [(_PLY_TYPES[p.count_type] if p.count_type else None, _PLY_TYPES[p.type])
                 for p in e.properties]
        # Row 0's list lengths give a fixed record; it holds if every row has them (all triangles).
        record, position = [], offset
        for j, (count_code, code) in enumerate(codes):
            if count_code is None:
                record.append((f"v{j}", order + code))
                position += np.dtype(code).itemsize
                continue
            if e.count == 0:
                n = 0
            elif position + np.dtype(count_code).itemsize > len(body):
                raise truncated(e, 0)
            else:
                n = int(np.frombuffer(body, order + count_code, 1, position)[0])
            record += [(f"n{j}", order + count_code), (f"v{j}", order + code, (n,))]
            position += np.dtype(count_code).itemsize + n * np.dtype(code).itemsize
        dtype = np.dtype(record)
        fixed = None
        if offset + e.count * dtype.itemsize <= len(body):
            fixed = np.frombuffer(body, dtype, e.count, offset)
            uniform = all((fixed[f"n{j}"] == dtype[f"v{j}"].shape[0]).all()
                          for j, (c, _) in enumerate(codes) if c is not None)
            if not uniform:
                fixed = None
        if fixed is not None:
            offset += e.count * dtype.itemsize
            for j, p in enumerate(e.properties):
                values = fixed[f"v{j}"]
                if p.count_type is None:
                    e.values[p.name] = values.astype(_PLY_TYPES[p.type])
                else:
                    e.values[p.name] = (np.full(e.count, values.shape[1], np.int64),
                                        values.reshape(-1).astype(_PLY_TYPES[p.type]))
            continue
        # Lists of several lengths (triangles and quads): row by row.
        formats = [(order + _STRUCT_CODES[c] if c else None, _STRUCT_CODES[v]) for c, v in codes]
        singles = {p.name: [] for p in e.properties}
        lengths = {p.name: [] for p in e.properties if p.count_type}
        for k in range(e.count):
            for p, (count_format, value_code) in zip(e.properties, formats, strict=True):
                try:
                    n = 1
                    if count_format is not None:
                        (n,) = struct.unpack_from(count_format, body, offset)
                        offset += struct.calcsize(count_format)
                        lengths[p.name].append(n)
                    fmt = f"{order}{n}{value_code}"
                    singles[p.name] += struct.unpack_from(fmt, body, offset)
                    offset += struct.calcsize(fmt)
                except struct.error:
                    raise truncated(e, k) from None
        for p in e.properties:
            values = np.array(singles[p.name], dtype=_PLY_TYPES[p.type])
            e.values[p.name] = (values if p.count_type is None
                                else (np.array(lengths[p.name], dtype=np.int64), values))
    if offset != len(body):
        raise MeshError(source, f"the PLY body has {len(body) - offset} bytes after its last element: the "
                                f"header's counts ({counts}) do not cover the file")


def _read_ply(data: bytes, source: str) -> _Raw:
    # Read here, strictly: trimesh's decoder casts text values to the header's types without a word
    # (1.9 → 1 as an index, a uchar 300 → 44), takes any format line for little-endian binary and
    # cannot read binary lists of several lengths.
    elements, order, offset, header_lines = _ply_header(data, source)
    if order:
        _ply_binary_body(elements, data[offset:], order, source)
    else:
        _ply_text_body(elements, data[offset:], header_lines, source)
    by_name = {e.name: e for e in elements}
    vertex = by_name.get("vertex")
    if vertex is None or not vertex.count:
        raise MeshError(source, "the PLY file has no vertex element (or no vertices)")
    n = vertex.count

    def column(name: str) -> np.ndarray | None:
        value = vertex.values.get(name)
        if isinstance(value, tuple):
            raise MeshError(source, f"the PLY vertex property {name} is a list; it must be a single value")
        return value

    missing = [c for c in "xyz" if column(c) is None]
    if missing:
        raise MeshError(source, f"the PLY vertex element lacks {', '.join(missing)}")
    positions = np.stack([column(c).astype(np.float64) for c in "xyz"], axis=1)
    bad = _first_bad(positions)
    if bad is not None:
        raise MeshError(source, f"vertex {bad[0]} {_fmt(positions[bad[0]])} {bad[1]}")
    face = by_name.get("face")
    if face is None or not face.count:
        raise MeshError(source, f"the mesh has no faces (the file has {_counted(n, 'vertex')} "
                                "but no face element)")
    name = next((k for k in ("vertex_indices", "vertex_index") if k in face.values), None)
    if name is None:
        raise MeshError(source, "the PLY face element has no vertex_indices list")
    prop = next(p for p in face.properties if p.name == name)
    if prop.count_type is None or _PLY_TYPES[prop.type][0] == "f":
        kind = "a single value" if prop.count_type is None else f"a list of {prop.type}"
        raise MeshError(source, f"the PLY face property {name} is {kind}; it must be a list of integers")
    sizes, flat = face.values[name]
    flat = flat.astype(np.int64)
    if (sizes < 3).any():
        k = int(np.flatnonzero(sizes < 3)[0])
        raise MeshError(source, f"{face.where(k)} has {sizes[k]} vertices; a face needs at least 3")
    _check_triangle_count(source, int((sizes - 2).sum()))
    bad = (flat < 0) | (flat >= n)
    if bad.any():
        k = int(np.flatnonzero(bad)[0])
        f = int(np.searchsorted(np.cumsum(sizes), k, side="right"))
        raise MeshError(source, f"{face.where(f)}: vertex index {flat[k]} is out of range "
                                f"(the file has {_counted(n, 'vertex')})")
    tri, polygon = _fan(sizes)
    corner_v = flat[tri]
    used = np.zeros(n, dtype=bool)
    used[corner_v] = True
    normals = None
    given = [c for c in _PLY_NORMAL_NAMES if column(c) is not None]
    if given and len(given) < 3:
        lacking = [c for c in _PLY_NORMAL_NAMES if c not in given]
        raise MeshError(source, f"the PLY vertex element has {', '.join(given)} but not "
                                f"{', '.join(lacking)}: a normal needs all three")
    if given:
        normals = np.stack([column(c).astype(np.float64) for c in _PLY_NORMAL_NAMES], axis=1)
        for k in np.flatnonzero(used & ~_usable_normals(normals)):
            raise MeshError(source, f"vertex {k}: the normal {_fmt(normals[k])} "
                                    f"{_normal_problem(normals[k])}")
    uvs = None
    for u_name, v_name in _PLY_UV_NAMES:
        u, v = column(u_name), column(v_name)
        if (u is None) != (v is None):
            has, lacks = (u_name, v_name) if v is None else (v_name, u_name)
            raise MeshError(source, f"the PLY vertex element has {has} but not {lacks}: a uv needs both")
        if u is not None and uvs is None:
            uvs = np.stack([u, v], axis=1).astype(np.float64)
            bad = _first_bad(uvs[used])
            if bad is not None:
                k = int(np.flatnonzero(used)[bad[0]])
                raise MeshError(source, f"vertex {k}: the uv {_fmt(uvs[k])} {bad[1]}")
    return _Raw(positions, corner_v, None, None, vertex_uv=uvs, vertex_n=normals, polygon=polygon)


_FLOAT32_TINY = float(np.finfo(np.float32).tiny)


def _usable_normals(normals: np.ndarray) -> np.ndarray:
    """Rows that are finite, within float32's range, and long enough to normalise.

    A normal must have a component of at least float32's smallest normal number: a shorter one
    would be 0 or subnormal in float32 (and its squares underflow even in float64).
    """
    largest = np.abs(normals).max(axis=1)
    return np.isfinite(normals).all(axis=1) & (largest >= _FLOAT32_TINY) & (largest <= _FLOAT32_MAX)


def _normal_problem(normal: np.ndarray) -> str:
    """Why a normal :func:`_usable_normals` refuses is unusable, in words."""
    if not np.isfinite(normal).all():
        return "is not finite"
    if not normal.any():
        return "is zero"
    if np.abs(normal).max() > _FLOAT32_MAX:
        return "is too large for float32"
    return (f"is too short for float32 (its largest component is {np.abs(normal).max():.3g}; float32's "
            f"smallest normal number is {_FLOAT32_TINY:.3g})")


# --------------------------------------------------------------- built-in meshes


def _data_dir() -> Path:
    return Path(str(resources.files("phongref") / "data" / "meshes"))


def builtin_mesh_names() -> tuple[str, ...]:
    """The names of the meshes shipped with phongref, sorted.

    - ``cube``: the cube [-1, 1]³ as 8 shared corners and 12 triangles, no
      normals (so angle-weighted: each corner's is (±1, ±1, ±1)/√3).
    - ``cube_faceted``: the same cube with one ``vn`` per face and a ``vt`` per
      face corner: 24 mesh vertices, the file's 8 first.
    - ``octahedron``: an ASCII PLY, vertices (±1, 0, 0), (0, ±1, 0), (0, 0, ±1).
    - ``t_junction``: a large quad beside two small ones whose shared vertex
      (1, 1, 0) lies on the large quad's edge without being its corner;
      ``t_junction_fixed``: the large polygon as a pentagon holding it.
    - ``corrugated``: a sheet of 8 teeth (height 0.25) over [-2, 2] × [-1, 1],
      no normals, so its inner angle-weighted normals are all +z;
      ``corrugated_split``: the same with each strip's own corners and face
      normal.
    """
    return tuple(sorted(p.stem for p in _data_dir().iterdir() if p.suffix in _FORMATS))


def builtin_mesh_path(name: str) -> Path:
    """The file of the built-in mesh ``name`` (see :func:`builtin_mesh_names`)."""
    for suffix in _FORMATS:
        path = _data_dir() / f"{name}{suffix}"
        if isinstance(name, str) and "/" not in name and path.is_file():
            return path
    raise MeshError("built-in meshes", f"no mesh named {name!r} (known: {', '.join(builtin_mesh_names())})")


def load_builtin_mesh(name: str) -> Mesh:
    """Load a built-in mesh by name (:func:`builtin_mesh_names`)."""
    return load_mesh(builtin_mesh_path(name))


# -------------------------------------------------------------------- generators


def _count(gen: str, name: str, value, minimum: int) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
        raise MeshError(gen, f"must be an integer >= {minimum}, got {value!r}", key=name)
    if value < minimum:
        raise MeshError(gen, f"must be an integer >= {minimum}, got {value}", key=name)
    return int(value)


def _length(gen: str, name: str, value) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise MeshError(gen, f"must be a number, got {value!r}", key=name)
    x = float(value)
    if not math.isfinite(x) or not MIN_LENGTH <= x <= MAX_LENGTH:
        raise MeshError(gen, f"must be within [{MIN_LENGTH:g}, {MAX_LENGTH:g}], got {value!r}", key=name)
    return x


def _limit(gen: str, names: str, triangles: int) -> None:
    if triangles > MAX_TRIANGLES:
        raise MeshError(gen, f"would make {triangles} triangles, more than the {MAX_TRIANGLES} "
                             f"phongref accepts", key=names)


def _spec(gen: str, **params) -> str:
    return f"{gen}(" + ", ".join(f"{k}={v!r}" for k, v in params.items()) + ")"


def _unit(v: np.ndarray) -> np.ndarray:
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def _grid_quads(rows: int, cols: int, offset: int = 0) -> np.ndarray:
    """Quads of a (rows+1) x (cols+1) vertex grid, index r*(cols+1) + c: corners a, b, c, d.

    a = (r, c), b = (r, c+1), c = (r+1, c+1), d = (r+1, c); shape (rows*cols, 4), row by row.
    """
    r, c = np.meshgrid(np.arange(rows), np.arange(cols), indexing="ij")
    a = (r * (cols + 1) + c).reshape(-1) + offset
    return np.stack([a, a + 1, a + cols + 2, a + cols + 1], axis=1)


def _split(quads: np.ndarray, flip: bool = False) -> np.ndarray:
    """Each quad (a, b, c, d) as the triangles (a, b, c), (a, c, d), quad by quad.

    With ``flip``, as (a, d, c), (a, c, b): the same diagonal, wound the other way.
    """
    first, second = ([0, 3, 2], [0, 2, 1]) if flip else ([0, 1, 2], [0, 2, 3])
    return np.stack([quads[:, first], quads[:, second]], axis=1).reshape(-1, 3)


def _hints(*parts: tuple[str, int]) -> np.ndarray:
    """Source-polygon hints for triangles made part by part: ("quads", n) pairs, ("tris", n) singles."""
    out, nxt = [], 0
    for kind, count in parts:
        if kind == "quads":
            out.append(nxt + np.repeat(np.arange(count), 2))
        else:
            out.append(nxt + np.arange(count))
        nxt += count
    return np.concatenate(out)


def _angles(count: int) -> tuple[np.ndarray, np.ndarray]:
    """cos and sin of 2πk/count for k = 0..count, the last equal to the first."""
    k = np.arange(count + 1) % count
    a = 2.0 * np.pi * k / count
    sin_a, cos_a = sincos(a)
    return cos_a, sin_a


def uv_sphere(rings: int = 16, segments: int = 32, radius: float = 1.0) -> Mesh:
    """A latitude-longitude sphere about the origin, poles on ±z.

    ``rings >= 2`` bands of latitude, ``segments >= 3`` of longitude, ``radius``
    in [1e-6, 1e6]. Vertex ``i*(segments+1) + j`` (i = 0..rings, j = 0..segments)
    is at θ = πi/rings from +z and φ = 2πj/segments from +x towards +y:
    ``radius·(sin θ cos φ, sin θ sin φ, cos θ)``. Its normal is the exact sphere
    normal and its uv is Mitsuba's sphere's, ``(φ/2π, θ/π)``; the seam column
    j = segments repeats j = 0 with u = 1, so uvs are continuous. The pole rows
    i = 0 and i = rings repeat the pole; pole vertex j serves the triangle of
    segment j and has u = (j + ½)/segments (the j = segments one is unused).
    Triangles: ``2·segments·(rings − 1)``, band by band from +z and segment by
    segment: the first band's (pole j, (1, j), (1, j+1)), then each quad
    (i, j) as (i, j), (i+1, j), (i+1, j+1) and (i, j), (i+1, j+1), (i, j+1),
    and the last band's (i, j), (pole j), (i, j+1).
    """
    gen = "uv_sphere"
    rings = _count(gen, "rings", rings, 2)
    segments = _count(gen, "segments", segments, 3)
    radius = _length(gen, "radius", radius)
    _limit(gen, "rings, segments", 2 * segments * (rings - 1))
    theta = np.pi * np.arange(rings + 1) / rings
    sin_t, cos_t = sincos(theta)
    sin_t[[0, -1]] = 0.0
    cos_t[[0, -1]] = (1.0, -1.0)
    cos_p, sin_p = _angles(segments)
    n = np.stack([np.outer(sin_t, cos_p), np.outer(sin_t, sin_p), np.outer(cos_t, np.ones(segments + 1))],
                 axis=-1).reshape(-1, 3)
    u = np.tile(np.arange(segments + 1) / segments, rings + 1).reshape(rings + 1, -1)
    u[[0, -1], :] = (np.arange(segments + 1) + 0.5) / segments
    v = np.repeat(np.arange(rings + 1) / rings, segments + 1).reshape(rings + 1, -1)
    row = segments + 1
    j = np.arange(segments)
    tris = [np.stack([j, row + j, row + j + 1], axis=1)]  # the north cap: pole j, (1, j), (1, j + 1)
    if rings > 2:
        tris.append(_split(_grid_quads(rings - 2, segments, row), flip=True))
    last = (rings - 1) * row + j
    tris.append(np.stack([last, last + row, last + 1], axis=1))  # the south cap: (i, j), pole j, (i, j + 1)
    faces = np.concatenate(tris).astype(np.int32)
    hint = _hints(("tris", segments), ("quads", (rings - 2) * segments), ("tris", segments))
    return Mesh((radius * n).astype(np.float32), faces, n.astype(np.float32),
                np.stack([u, v], axis=-1).reshape(-1, 2).astype(np.float32),
                _spec(gen, rings=rings, segments=segments, radius=radius), "analytic",
                polygon_ids(faces, hint))


def _icosahedron() -> tuple[np.ndarray, np.ndarray]:
    """The 12 unit vertices (±1, ±φ, 0), (0, ±1, ±φ), (±φ, 0, ±1) normalised, and 20 outward faces."""
    g = (1.0 + math.sqrt(5.0)) / 2.0
    base = []
    for a in (-1.0, 1.0):
        for b in (-g, g):
            base += [(a, b, 0.0), (0.0, a, b), (b, 0.0, a)]
    p = np.array(base)
    faces = []
    for i in range(12):  # the faces are the triples of mutually adjacent vertices (edge length 2)
        for j in range(i + 1, 12):
            for k in range(j + 1, 12):
                d = [math.dist(p[x], p[y]) for x, y in ((i, j), (j, k), (i, k))]
                if np.allclose(d, 2.0):
                    n = np.cross(p[j] - p[i], p[k] - p[i])
                    faces.append((i, j, k) if float(np.sum(n * (p[i] + p[j] + p[k]))) > 0 else (i, k, j))
    return _unit(p), np.array(faces, dtype=np.int64)


def icosphere(subdivisions: int = 3, radius: float = 1.0) -> Mesh:
    """A geodesic sphere: an icosahedron whose triangles are split in four ``subdivisions`` times.

    ``subdivisions`` in 0..8 (8 gives 1 310 720 triangles), ``radius`` in
    [1e-6, 1e6]. ``10·4^s + 2`` vertices and ``20·4^s`` triangles. Vertices
    0–11 are the icosahedron's; each subdivision appends the midpoints of that
    level's edges (pushed out onto the sphere) in order of first use, face by
    face, edges (a, b), (b, c), (c, a); a face (a, b, c) becomes
    (a, ab, ca), (ab, b, bc), (ca, bc, c), (ab, bc, ca). Normals are the
    normalised positions. No uvs (a seam would need split vertices).
    """
    gen = "icosphere"
    s = _count(gen, "subdivisions", subdivisions, 0)
    radius = _length(gen, "radius", radius)
    _limit(gen, "subdivisions", 20 * 4**s)
    p, f = _icosahedron()
    for _ in range(s):
        edges = np.stack([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]], axis=1).reshape(-1, 2)
        unique, first, inverse = np.unique(np.sort(edges, axis=1), axis=0, return_index=True,
                                           return_inverse=True)
        order = np.argsort(first, kind="stable")
        rank = np.empty_like(order)
        rank[order] = np.arange(len(order))
        mid = (len(p) + rank[inverse.reshape(-1)]).reshape(-1, 3)
        new = unique[order]
        p = np.concatenate([p, _unit(p[new[:, 0]] + p[new[:, 1]])])
        a, b, c = f[:, 0], f[:, 1], f[:, 2]
        ab, bc, ca = mid[:, 0], mid[:, 1], mid[:, 2]
        f = np.stack([np.stack([a, ab, ca], 1), np.stack([ab, b, bc], 1),
                      np.stack([ca, bc, c], 1), np.stack([ab, bc, ca], 1)], axis=1).reshape(-1, 3)
    return Mesh((radius * p).astype(np.float32), f.astype(np.int32), p.astype(np.float32), None,
                _spec(gen, subdivisions=s, radius=radius), "analytic")


def cylinder(segments: int = 32, radius: float = 1.0, height: float = 1.0, caps: bool = False) -> Mesh:
    """The side of a cylinder about the z axis from z = 0 to z = ``height`` (Mitsuba's ``cylinder``).

    ``segments >= 3``, ``radius`` and ``height`` in [1e-6, 1e6]. Vertices
    ``j`` (z = 0) and ``segments + 1 + j`` (z = height), j = 0..segments, at
    φ = 2πj/segments from +x towards +y, with the radial normal
    ``(cos φ, sin φ, 0)`` and Mitsuba's uv ``(φ/2π, z/height)``; j = segments
    repeats j = 0 with u = 1. ``2·segments`` side triangles, open at both ends
    like Mitsuba's. With ``caps``, two discs follow: the bottom (normal −z)
    then the top (+z), each as ``segments`` centre vertices (one per triangle,
    uv (0, (j + ½)/segments)) and then its own ring of ``segments + 1`` vertices
    (uv (1, j/segments): Mitsuba's disk's (r, φ/2π)), ``segments`` triangles
    each, so ``4·segments`` triangles in all.
    """
    gen = "cylinder"
    segments = _count(gen, "segments", segments, 3)
    radius = _length(gen, "radius", radius)
    height = _length(gen, "height", height)
    if not isinstance(caps, (bool, np.bool_)):
        raise MeshError(gen, f"must be true or false, got {caps!r}", key="caps")
    caps = bool(caps)
    _limit(gen, "segments", (4 if caps else 2) * segments)
    cos_p, sin_p = _angles(segments)
    ring = np.stack([cos_p, sin_p, np.zeros(segments + 1)], axis=1)
    u = np.arange(segments + 1) / segments
    pos = [radius * ring, radius * ring + (0.0, 0.0, height)]
    nrm = [ring, ring]
    uv = [np.stack([u, np.zeros_like(u)], 1), np.stack([u, np.ones_like(u)], 1)]
    tris = [_split(_grid_quads(1, segments))]
    if caps:
        j = np.arange(segments)
        for z, sign in ((0.0, -1.0), (height, 1.0)):
            start = sum(len(x) for x in pos)
            centre = np.zeros((segments, 3)) + (0.0, 0.0, z)
            pos += [centre, radius * ring + (0.0, 0.0, z)]
            nrm += [np.zeros((2 * segments + 1, 3)) + (0.0, 0.0, sign)]
            uv += [np.stack([np.zeros(segments), (j + 0.5) / segments], 1), np.stack([np.ones_like(u), u], 1)]
            rim = start + segments + j
            pair = (rim + 1, rim) if sign < 0 else (rim, rim + 1)
            tris.append(np.stack([start + j, *pair], axis=1))
    faces = np.concatenate(tris).astype(np.int32)
    hint = _hints(("quads", segments), ("tris", 2 * segments if caps else 0))
    return Mesh(np.concatenate(pos).astype(np.float32), faces,
                np.concatenate(nrm).astype(np.float32), np.concatenate(uv).astype(np.float32),
                _spec(gen, segments=segments, radius=radius, height=height, caps=caps), "analytic",
                polygon_ids(faces, hint))


def torus(rings: int = 48, segments: int = 24, radius: float = 1.0, tube: float = 0.25) -> Mesh:
    """A torus about the z axis: a tube of radius ``tube`` around the circle of radius ``radius`` at z = 0.

    ``rings >= 3`` cross-sections around the z axis, ``segments >= 3`` around
    the tube; ``radius`` and ``tube`` in [1e-6, 1e6], ``tube < radius``.
    Vertex ``i*(segments+1) + j`` (i = 0..rings, j = 0..segments) has
    φ = 2πi/rings around z (from +x towards +y) and ψ = 2πj/segments around
    the tube (from the outside, towards +z): its normal is
    ``(cos ψ cos φ, cos ψ sin φ, sin ψ)``, its position
    ``(radius, 0, 0) rotated by φ + tube·normal``, its uv
    ``(i/rings, j/segments)``; the last row and column repeat the first with
    u or v = 1. ``2·rings·segments`` triangles, quad (i, j) as
    (i, j), (i+1, j), (i+1, j+1) and (i, j), (i+1, j+1), (i, j+1).
    """
    gen = "torus"
    rings = _count(gen, "rings", rings, 3)
    segments = _count(gen, "segments", segments, 3)
    radius = _length(gen, "radius", radius)
    tube = _length(gen, "tube", tube)
    if tube >= radius:
        raise MeshError(gen, f"must be less than radius ({radius:g}), got {tube:g}", key="tube")
    _limit(gen, "rings, segments", 2 * rings * segments)
    cos_p, sin_p = _angles(rings)
    cos_s, sin_s = _angles(segments)
    n = np.stack([np.outer(cos_p, cos_s), np.outer(sin_p, cos_s), np.outer(np.ones(rings + 1), sin_s)],
                 axis=-1).reshape(-1, 3)
    centre = np.stack([np.repeat(cos_p, segments + 1), np.repeat(sin_p, segments + 1),
                       np.zeros(n.shape[0])], axis=1)
    uv = np.stack(np.meshgrid(np.arange(rings + 1) / rings, np.arange(segments + 1) / segments,
                              indexing="ij"), axis=-1).reshape(-1, 2)
    faces = _split(_grid_quads(rings, segments), flip=True).astype(np.int32)
    return Mesh((radius * centre + tube * n).astype(np.float32), faces, n.astype(np.float32),
                uv.astype(np.float32), _spec(gen, rings=rings, segments=segments, radius=radius, tube=tube),
                "analytic", polygon_ids(faces, _hints(("quads", rings * segments))))


def grid(nx: int = 1, ny: int = 1) -> Mesh:
    """The square [-1, 1]² of the z = 0 plane (Mitsuba's ``rectangle``) as ``nx`` × ``ny`` quads.

    ``nx, ny >= 1``. Vertex ``j*(nx+1) + i`` (i = 0..nx, j = 0..ny) is at
    ``(2i/nx − 1, 2j/ny − 1, 0)`` with normal +z and uv
    ``((x + 1)/2, (y + 1)/2) = (i/nx, j/ny)``. ``2·nx·ny`` triangles, quad
    (i, j) as (i, j), (i+1, j), (i+1, j+1) and (i, j), (i+1, j+1), (i, j+1):
    counter-clockwise seen from +z.
    """
    gen = "grid"
    nx = _count(gen, "nx", nx, 1)
    ny = _count(gen, "ny", ny, 1)
    _limit(gen, "nx, ny", 2 * nx * ny)
    i, j = np.meshgrid(np.arange(nx + 1), np.arange(ny + 1), indexing="xy")
    i, j = i.reshape(-1), j.reshape(-1)
    pos = np.stack([(2 * i - nx) / nx, (2 * j - ny) / ny, np.zeros(len(i))], axis=1)
    normals = np.zeros_like(pos) + (0.0, 0.0, 1.0)
    faces = _split(_grid_quads(ny, nx)).astype(np.int32)
    return Mesh(pos.astype(np.float32), faces,
                normals.astype(np.float32), np.stack([i / nx, j / ny], axis=1).astype(np.float32),
                _spec(gen, nx=nx, ny=ny), "analytic", polygon_ids(faces, _hints(("quads", nx * ny))))


# ------------------------------------------------------------------------ teapot


@functools.lru_cache(maxsize=1)
def _teapot_patches() -> np.ndarray:
    """Newell's control points as (32, 4, 4, 3) float64: patch, row, column, xyz."""
    path = _data_dir() / "teapot.txt"
    lines = [ln.strip() for ln in path.read_text(encoding="utf-8").splitlines()]
    lines = [ln for ln in lines if ln and not ln.startswith("#")]
    try:
        n_patches = int(lines[0])
        index = np.array([[int(x) for x in ln.split(",")] for ln in lines[1:1 + n_patches]]) - 1
        n_points = int(lines[1 + n_patches])
        points = np.array([[float(x) for x in ln.split(",")]
                           for ln in lines[2 + n_patches:2 + n_patches + n_points]])
        patches = points[index].reshape(n_patches, 4, 4, 3)
    except (ValueError, IndexError) as exc:
        raise MeshError(str(path), f"malformed teapot patch data ({exc})") from None
    patches.setflags(write=False)
    return patches


def _bernstein(n: int) -> tuple[np.ndarray, np.ndarray]:
    """Cubic Bernstein weights and their derivatives at t = k/n, k = 0..n: two (n+1, 4) arrays.

    B1(t) and B2(t) are written so that B_i(1 − t) is bit for bit B_{3−i}(t):
    a seam that two patches share is then evaluated to the same float64 values
    whichever way each patch runs along it (with the pairwise sums of _bezier).
    """
    k = np.arange(n + 1, dtype=np.float64)
    t, s = k / n, (n - k) / n
    weights = np.stack([(s * s) * s, (3.0 * (s * s)) * t, (3.0 * (t * t)) * s, (t * t) * t], axis=1)
    slopes = np.stack([-3.0 * (s * s), 3.0 * s * (s - 2.0 * t), 3.0 * t * (2.0 * s - t), 3.0 * (t * t)],
                      axis=1)
    return weights, slopes


def _bezier(control: np.ndarray, wv: np.ndarray, wu: np.ndarray) -> np.ndarray:
    """Σ_i wv_i Σ_j wu_j C_ij for (P, 4, 4, 3) control points: (P, len(wv), len(wu), 3).

    The sums are formed as (w0·C0 + w3·C3) + (w1·C1 + w2·C2), which is
    unchanged when a curve's points and weights are both reversed.
    """
    c = control[:, :, None, :, :]  # (P, 4 rows, 1, 4 cols, 3)
    w = wu[None, None, :, :, None]  # (1, 1, m, 4, 1)
    q = (w[..., 0, :] * c[..., 0, :] + w[..., 3, :] * c[..., 3, :]) + (
        w[..., 1, :] * c[..., 1, :] + w[..., 2, :] * c[..., 2, :])  # (P, 4 rows, m, 3)
    q = q[:, :, None, :, :]  # (P, 4, 1, m, 3)
    w = wv[None, :, :, None, None]  # (1, mv, 4, 1, 1)
    return (w[:, :, 0] * q[:, 0] + w[:, :, 3] * q[:, 3]) + (w[:, :, 1] * q[:, 1] + w[:, :, 2] * q[:, 2])


def _collapsed_edges(control: np.ndarray) -> np.ndarray:
    """Per patch, whether its edges v = 0, v = 1, u = 0, u = 1 are single points: (P, 4) bool."""
    edges = [control[:, 0], control[:, 3], control[:, :, 0], control[:, :, 3]]
    return np.stack([np.all(e == e[:, :1], axis=(1, 2)) for e in edges], axis=1)


def teapot(resolution: int = 8, scale: float = 1.0) -> Mesh:
    """The Utah teapot, tessellated from Newell's 32 bicubic Bézier patches.

    The data (``phongref/data/meshes/teapot.txt``, with its source) is the
    standard set of 32 patches over 306 control points, bottom included.
    Axes as in the data: **z up**, the bottom at z = 0 and the top of the lid's
    knob at z = 3.15, the spout towards +x and the handle towards −x; the
    bounding box is about [−3, 3.434] × [−2, 2] × [0, 3.15], times ``scale``.

    Each patch's control points C[r][c] (rows r as listed in the data) are
    evaluated at u = column parameter, v = row parameter, both k/``resolution``:
    vertex ``p·(n+1)² + iv·(n+1) + iu`` (n = resolution) of patch p is
    P(iu/n, iv/n), with uv = (iu/n, iv/n), the patch parameters. Patches do not
    share vertices (their uvs differ), but shared patch edges are evaluated to
    identical positions, so the surface has no cracks. Quad (iv, iu) is split as
    (iv, iu), (iv, iu+1), (iv+1, iu+1) and (iv, iu), (iv+1, iu+1), (iv+1, iu);
    ∂P/∂u × ∂P/∂v points out of the teapot for every patch of this data, so all
    faces wind counter-clockwise seen from outside.

    Normals are analytic: normalize(∂P/∂u × ∂P/∂v). Where a patch edge collapses
    to a point (the lid's knob and the bottom, 8 patches), one derivative
    vanishes along it; there the normal is the limit approached from inside
    the patch, which replaces the vanished derivative by the mixed one
    ∂²P/∂u∂v (signed by the side); the pole's vertices are placed exactly on
    the pole, and of each quad touching it the degenerate triangle is left out.
    (Where both derivatives vanish, which this data never has, a vertex takes
    the mean of its grid neighbours' normals.)
    So there are ``64·n² − 8·n`` triangles for n >= 2 (as in Eric Haines's
    tessellation for three.js) and ``32·(n+1)²`` vertices; at n = 1 the two
    patches of the spout's tip are flat lines as well, leaving 52 triangles.

    ``resolution`` >= 1 (at most 279, for :data:`MAX_TRIANGLES`), ``scale`` in
    [1e-6, 1e6]. The surface is not closed: there are gaps between the lid
    and the rim, the spout's tip is open, and the spout and the handle pass
    into the body without being joined to it.
    """
    gen = "teapot"
    n = _count(gen, "resolution", resolution, 1)
    scale = _length(gen, "scale", scale)
    control = _teapot_patches()
    collapsed = _collapsed_edges(control)
    _limit(gen, "resolution", len(control) * 2 * n * n - int(collapsed.sum()) * n)
    return _tessellate(control, n, scale, _spec(gen, resolution=n, scale=scale))


def _tessellate(control: np.ndarray, n: int, scale: float, source: str) -> Mesh:
    """Bicubic Bézier patches (P, 4, 4, 3) as a mesh of n×n quads each (see :func:`teapot`)."""
    collapsed = _collapsed_edges(control)
    w, d = _bernstein(n)
    pos = _bezier(control, w, w)  # (P, v, u, 3)
    du = _bezier(control, w, d)
    dv = _bezier(control, d, w)
    duv = _bezier(control, d, d)
    # The poles: place the collapsed edges exactly on their point.
    for p, (v0, v1, u0, u1) in enumerate(collapsed):
        for flag, where, point in ((v0, np.s_[0, :], control[p, 0, 0]), (v1, np.s_[-1, :], control[p, 3, 0]),
                                   (u0, np.s_[:, 0], control[p, 0, 0]), (u1, np.s_[:, -1], control[p, 0, 3])):
            if flag:
                pos[p][where] = point
    normal = np.cross(du, dv)
    size = np.ptp(control.reshape(len(control), -1, 3), axis=1).max(axis=1)[:, None, None]
    tiny = np.linalg.norm(normal, axis=-1) <= 1e-9 * size**2
    if tiny.any():
        # Along a collapsed edge v = v_e, ∂P/∂u ≈ (v − v_e)·∂²P/∂u∂v inside the patch
        # (likewise for u); use that limit, signed by the side the patch lies on.
        side_v = np.where(np.arange(n + 1) < n / 2, 1.0, -1.0)[None, :, None, None]
        side_u = np.where(np.arange(n + 1) < n / 2, 1.0, -1.0)[None, None, :, None]
        du_small = np.linalg.norm(du, axis=-1) <= 1e-6 * size
        limit = np.where(du_small[..., None], np.cross(side_v * duv, dv), np.cross(du, side_u * duv))
        normal = np.where(tiny[..., None], limit, normal)
        still = np.linalg.norm(normal, axis=-1) <= 1e-9 * size**2
        if still.any():  # both derivatives vanish (not met in the teapot): the grid neighbours' mean
            unit = np.where(still[..., None], 0.0, _unit(np.where(still[..., None], 1.0, normal)))
            padded = np.pad(unit, ((0, 0), (1, 1), (1, 1), (0, 0)))
            around = padded[:, :-2, 1:-1] + padded[:, 2:, 1:-1] + padded[:, 1:-1, :-2] + padded[:, 1:-1, 2:]
            normal = np.where(still[..., None], around, normal)
    normal = _unit(normal.reshape(-1, 3))
    m = (n + 1) ** 2
    quads = np.concatenate([_grid_quads(n, n, p * m) for p in range(len(control))])
    tris = _split(quads)
    positions = (scale * pos.reshape(-1, 3)).astype(np.float32)
    keep = ~_zero_area(positions, tris)
    k = np.arange(n + 1) / n
    uv = np.stack(np.meshgrid(k, k, indexing="xy"), axis=-1).reshape(1, m, 2)
    uv = np.broadcast_to(uv, (len(control), m, 2)).reshape(-1, 2)
    faces = tris[keep].astype(np.int32)
    hint = _hints(("quads", len(quads)))[keep]
    return Mesh(positions, faces, normal.astype(np.float32), uv.astype(np.float32),
                source, "analytic", polygon_ids(faces, hint))


def displace(mesh: Mesh, height, amplitude: float) -> Mesh:
    """The mesh moved along its vertex normals by ``amplitude·h(uv)``, with its normals formed again.

    ``height`` is a :class:`~phongref.scene.ProceduralHeight` (:mod:`phongref.heights`).
    Vertices that share a position (a uv sphere's seam and poles, a torus's
    seams) are moved as one, by the height at the first one's uv, so the
    surface stays closed; the new normals are angle-weighted over the
    vertices welded the same way, so seams do not show as creases. Displaced
    quads are no longer planar: the result's polygons are its triangles.
    This is the high-poly mesh that a normal map is baked from
    (:mod:`phongref.native.bake`).
    """
    from phongref.heights import procedural_height

    if mesh.uvs is None:
        raise MeshError(mesh.source, "has no uvs: a displacement is a function of them")
    unique, first, inverse = np.unique(mesh.vertices, axis=0, return_index=True, return_inverse=True)
    inverse = inverse.reshape(-1)
    F = amplitude * procedural_height(height, mesh.uvs[first].astype(np.float64))[0]
    moved = unique.astype(np.float64) + F[:, None] * mesh.normals[first].astype(np.float64)
    welded = inverse[mesh.faces]
    if _zero_area(moved.astype(np.float32), welded).any():
        raise MeshError(mesh.source, f"the displacement (amplitude {amplitude:g}) folds triangles flat")
    normals = angle_weighted_normals(moved.astype(np.float32), welded)
    seed = f", seed={height.seed}" if height.kind == "noise" else ""
    source = (f"{mesh.source} displaced by {height.kind}(frequency=({height.frequency[0]:g}, "
              f"{height.frequency[1]:g}), amplitude={amplitude:g}{seed})")
    return Mesh(moved[inverse].astype(np.float32), mesh.faces, normals[inverse].astype(np.float32),
                mesh.uvs, source, "angle-weighted")


def self_intersection(mesh: Mesh) -> tuple[int, int] | None:
    """Two faces of ``mesh`` that cross each other, ``(k, m)`` (an edge of face k passes through face m),
    or None.

    Vertices at the same position count as one (a sphere's seam and poles), and faces that share
    one are not tested against each other. Each edge, less 1e-4 of its length at either end, is cast
    against a BVH of the faces (float32, as both renderers intersect them); a hit on a face that
    shares one of the edge's vertices is stepped over. Two non-coplanar triangles that cross have an
    edge of one through the other, so every crossing of that kind is found.
    """
    from phongref.native.bvh import build_bvh

    unique, inverse = np.unique(mesh.vertices, axis=0, return_inverse=True)
    faces = inverse.reshape(-1)[mesh.faces].astype(np.int64)
    edges = np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]])
    owner = np.tile(np.arange(len(faces)), 3)
    ordered = np.sort(edges, axis=1)
    _, first = np.unique(ordered[:, 0] * len(unique) + ordered[:, 1], return_index=True)  # each edge once
    edges, owner = edges[first], owner[first]
    p = unique.astype(np.float64)
    a, d = p[edges[:, 0]], p[edges[:, 1]] - p[edges[:, 0]]
    bvh = build_bvh(unique, faces)
    margin = 1e-4
    start = np.full(len(edges), margin)
    todo = np.arange(len(edges))
    for _ in range(16):  # stepping over the faces around an edge's ends
        if not todo.size:
            break
        origin = (a[todo] + start[todo, None] * d[todo]).astype(np.float32)
        t, prim, _, _ = bvh.intersect(origin, d[todo].astype(np.float32), (1.0 - margin) - start[todo])
        hit = prim >= 0
        todo, t, prim = todo[hit], t[hit], prim[hit]
        shares = (faces[prim][:, :, None] == edges[todo][:, None, :]).any(axis=(1, 2))
        if not shares.all():
            k = int(np.flatnonzero(~shares)[0])
            return int(owner[todo[k]]), int(prim[k])
        start[todo] += t.astype(np.float64) + margin
        todo = todo[start[todo] < 1.0 - margin]
    return None


#: The generators by kind name, as a scene file will name them.
GENERATORS: dict[str, Callable[..., Mesh]] = {
    "uv_sphere": uv_sphere,
    "icosphere": icosphere,
    "cylinder": cylinder,
    "torus": torus,
    "grid": grid,
    "teapot": teapot,
}


def generate(kind: str, **params) -> Mesh:
    """Generate a mesh by kind name (a key of :data:`GENERATORS`) with keyword parameters.

    An unknown kind or parameter is a :class:`MeshError` naming it and the
    known ones; parameter values are checked by the generator itself.

    >>> generate("grid", nx=2, ny=1).face_count
    4
    """
    if not isinstance(kind, str) or kind not in GENERATORS:
        raise MeshError("mesh generator", f"unknown kind {kind!r} (known: {', '.join(GENERATORS)})",
                        key="kind")
    fn = GENERATORS[kind]
    known = list(inspect.signature(fn).parameters)
    for name in params:
        if name not in known:
            raise MeshError(kind, f"unknown parameter (known: {', '.join(known)})", key=name)
    return fn(**params)
