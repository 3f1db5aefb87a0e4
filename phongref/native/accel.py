"""Counting intersection tests: brute force, bounding-volume culling of objects, and the BVH.

The lecture's point about acceleration: intersection tests dominate a ray
tracer's time, and acceleration means fewer of them (or faster ones). These
functions find the same nearest hits three ways and count the tests each
needs, for one set of rays over a scene of triangle objects:

- **brute force**: every ray against every triangle;
- **object culling**: every ray against every object's bounding box, then
  against the triangles of the objects whose box it enters, nearest box
  first, stopping once a box lies beyond the nearest hit (Whitted 1980's
  bounding volumes);
- **BVH**: a traversal of phongref's BVH (:mod:`phongref.native.bvh`; its
  nodes, leaves and boxes as built), nearer child first, counting the
  box tests and the triangle tests it makes.

The triangle test is Möller–Trumbore in float64 (a counting aid: the
renderer's own kernels are the watertight float32 ones); all three find the
same nearest ``t`` (tested).
"""

from __future__ import annotations

from dataclasses import dataclass

import numba
import numpy as np

__all__ = ["TestCounts", "brute_force", "object_culling", "bvh_traversal"]


@dataclass(frozen=True)
class TestCounts:
    """Per-ray means of the tests one method made, and the nearest hit it found per ray."""

    method: str
    box_tests: float
    triangle_tests: float
    t: np.ndarray  # (N,) nearest hit, inf on a miss

    @property
    def tests(self) -> float:
        """All tests per ray (box and triangle alike: each is one intersection test)."""
        return self.box_tests + self.triangle_tests


@numba.njit(cache=True, nogil=True)
def _triangle(tri, k, ox, oy, oz, dx, dy, dz):  # pragma: no cover - compiled
    ax, ay, az = tri[k, 0], tri[k, 1], tri[k, 2]
    e1x, e1y, e1z = tri[k, 3] - ax, tri[k, 4] - ay, tri[k, 5] - az
    e2x, e2y, e2z = tri[k, 6] - ax, tri[k, 7] - ay, tri[k, 8] - az
    px, py, pz = dy * e2z - dz * e2y, dz * e2x - dx * e2z, dx * e2y - dy * e2x
    det = e1x * px + e1y * py + e1z * pz
    if det == 0.0:
        return np.inf
    inv = 1.0 / det
    sx, sy, sz = ox - ax, oy - ay, oz - az
    u = (sx * px + sy * py + sz * pz) * inv
    if u < 0.0 or u > 1.0:
        return np.inf
    qx, qy, qz = sy * e1z - sz * e1y, sz * e1x - sx * e1z, sx * e1y - sy * e1x
    v = (dx * qx + dy * qy + dz * qz) * inv
    if v < 0.0 or u + v > 1.0:
        return np.inf
    t = (e2x * qx + e2y * qy + e2z * qz) * inv
    return t if t > 0.0 else np.inf


@numba.njit(cache=True, nogil=True)
def _box(lo, hi, ox, oy, oz, ix, iy, iz):  # pragma: no cover - compiled
    """Entry t of the slab test (inf: missed)."""
    t0, t1 = 0.0, np.inf
    for o, i, a, b in ((ox, ix, lo[0], hi[0]), (oy, iy, lo[1], hi[1]), (oz, iz, lo[2], hi[2])):
        ta, tb = (a - o) * i, (b - o) * i
        if ta > tb:
            ta, tb = tb, ta
        t0, t1 = max(t0, ta), min(t1, tb)
    return t0 if t0 <= t1 else np.inf


@numba.njit(cache=True, parallel=True)
def _brute(tri, o, d, t_out):  # pragma: no cover - compiled
    for r in numba.prange(d.shape[0]):
        best = np.inf
        for k in range(tri.shape[0]):
            t = _triangle(tri, k, o[r, 0], o[r, 1], o[r, 2], d[r, 0], d[r, 1], d[r, 2])
            best = min(best, t)
        t_out[r] = best


@numba.njit(cache=True, parallel=True)
def _culling(tri, first, count, lo, hi, o, d, t_out, tri_tests):  # pragma: no cover - compiled
    n_obj = first.shape[0]
    for r in numba.prange(d.shape[0]):
        ox, oy, oz, dx, dy, dz = o[r, 0], o[r, 1], o[r, 2], d[r, 0], d[r, 1], d[r, 2]
        ix, iy, iz = 1.0 / dx if dx != 0 else np.inf, 1.0 / dy if dy != 0 else np.inf, \
            1.0 / dz if dz != 0 else np.inf
        entry = np.empty(n_obj)
        for j in range(n_obj):
            entry[j] = _box(lo[j], hi[j], ox, oy, oz, ix, iy, iz)
        order = np.argsort(entry)
        best, tests = np.inf, 0
        for j in order:
            if entry[j] >= best:  # this box and all after it lie beyond the nearest hit
                break
            for k in range(first[j], first[j] + count[j]):
                tests += 1
                best = min(best, _triangle(tri, k, ox, oy, oz, dx, dy, dz))
        t_out[r] = best
        tri_tests[r] = tests


@numba.njit(cache=True, parallel=True)
def _traverse(nodes, refs, root_box, root_ref, tri, o, d, t_out, box_tests, tri_tests):  # pragma: no cover
    for r in numba.prange(d.shape[0]):
        ox, oy, oz, dx, dy, dz = o[r, 0], o[r, 1], o[r, 2], d[r, 0], d[r, 1], d[r, 2]
        ix, iy, iz = 1.0 / dx if dx != 0 else np.inf, 1.0 / dy if dy != 0 else np.inf, \
            1.0 / dz if dz != 0 else np.inf
        best, boxes, tests = np.inf, 1, 0
        stack = np.empty(256, np.int64)
        top = 0
        if _box(root_box[0:3], root_box[3:6], ox, oy, oz, ix, iy, iz) < np.inf:
            stack[0] = root_ref
            top = 1
        while top > 0:
            top -= 1
            ref = stack[top]
            if ref < 0:  # a leaf: ~ref = first << 3 | (count − 1)
                code = ~ref
                start, n = code >> 3, (code & 7) + 1
                for k in range(start, start + n):
                    tests += 1
                    best = min(best, _triangle(tri, k, ox, oy, oz, dx, dy, dz))
                continue
            boxes += 2
            ta = _box(nodes[ref, 0:3], nodes[ref, 3:6], ox, oy, oz, ix, iy, iz)
            tb = _box(nodes[ref, 6:9], nodes[ref, 9:12], ox, oy, oz, ix, iy, iz)
            a, b = refs[ref, 12], refs[ref, 13]
            if tb < ta:  # visit the nearer first: push it last
                ta, tb, a, b = tb, ta, b, a
            if tb < best:
                stack[top] = b
                top += 1
            if ta < best:
                stack[top] = a
                top += 1
        t_out[r] = best
        box_tests[r] = boxes
        tri_tests[r] = tests


def _rays(o, d):
    d = np.ascontiguousarray(d, np.float64)
    o = np.ascontiguousarray(np.broadcast_to(np.asarray(o, np.float64), d.shape))
    return o, d


def brute_force(vertices: np.ndarray, faces: np.ndarray, o: np.ndarray, d: np.ndarray) -> TestCounts:
    """Every ray against every triangle: ``F`` triangle tests per ray."""
    o, d = _rays(o, d)
    tri = np.ascontiguousarray(vertices.astype(np.float64)[faces].reshape(-1, 9))
    t = np.empty(d.shape[0])
    _brute(tri, o, d, t)
    return TestCounts("brute force", 0.0, float(len(faces)), t)


def object_culling(vertices: np.ndarray, faces: np.ndarray, objects: np.ndarray, o: np.ndarray,
                   d: np.ndarray) -> TestCounts:
    """Bounding boxes of objects first (``objects``: the object of each face, faces grouped by object)."""
    o, d = _rays(o, d)
    order = np.argsort(objects, kind="stable")
    faces, objects = faces[order], objects[order]
    ids, first, count = np.unique(objects, return_index=True, return_counts=True)
    v = vertices.astype(np.float64)
    tri = np.ascontiguousarray(v[faces].reshape(-1, 9))
    corners = v[faces].reshape(-1, 3, 3)
    lo = np.stack([corners[first[j]:first[j] + count[j]].reshape(-1, 3).min(axis=0) for j in range(len(ids))])
    hi = np.stack([corners[first[j]:first[j] + count[j]].reshape(-1, 3).max(axis=0) for j in range(len(ids))])
    t = np.empty(d.shape[0])
    tests = np.zeros(d.shape[0], np.int64)
    _culling(tri, first.astype(np.int64), count.astype(np.int64), lo, hi, o, d, t, tests)
    return TestCounts("object culling", float(len(ids)), float(tests.mean()), t)


def bvh_traversal(vertices: np.ndarray, faces: np.ndarray, o: np.ndarray, d: np.ndarray) -> TestCounts:
    """phongref's BVH over all the triangles, traversed nearer child first."""
    from phongref.native.bvh import build_bvh

    o, d = _rays(o, d)
    bvh = build_bvh(np.asarray(vertices, np.float32), np.asarray(faces, np.int32))
    nodes = bvh.nodes.astype(np.float64)
    root = bvh.root_box.astype(np.float64)
    tri = np.ascontiguousarray(bvh.tri.astype(np.float64))
    t = np.empty(d.shape[0])
    boxes = np.zeros(d.shape[0], np.int64)
    tests = np.zeros(d.shape[0], np.int64)
    _traverse(nodes, bvh.refs.astype(np.int64), root, int(bvh.root_ref), tri, o, d, t, boxes, tests)
    return TestCounts("BVH", float(boxes.mean()), float(tests.mean()), t)
