"""phongref.native.bvh against independent truths: brute force over all triangles, geometry, invariants.

The brute force below is the watertight ray/triangle test (Woop, Benthin and Wald
2013) in float64 over every (ray, triangle) pair, written from the paper, not from
the BVH's code (which runs it in float32). Where a ray passes clear of every edge
(by more than float32 rounding) the BVH must find the same nearest hit (t to 1e-5
and to rounding, the face wherever no other face comes near) and the same
occlusion; within rounding of an edge it may decide either way, but its hit must
be a hit of that face at that t. Rays come in packets in the BVH (16 rays with the
same direction signs and dominant axis trace together, others one by one), so
every case is run with rays that share an origin and an octant as well as with
scattered ones. Rays exactly along shared edges and through shared vertices of
closed meshes must never slip through (the float32 Möller–Trumbore test, kept
here as a numpy helper, does on the same rays).
"""

from __future__ import annotations

import threading
from typing import NamedTuple

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from phongref.native.bvh import BVH, build_bvh

SETTINGS = settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
REL = 1e-5


# --------------------------------------------------------------------------------------------------
# Independent truths


F64 = np.float64
# float32 rounding, relative. A ray–triangle pair is "near an edge" for the float32 BVH
# when the exact test's barycentric margin is within _SLACK ulps of the sizes involved.
EPS32 = 2.0 ** -24
_SLACK = 64


class Truth(NamedTuple):
    """Per ray: the brute force's nearest clear hit and the bounds any float32 answer must keep."""

    t: np.ndarray        # nearest t over the faces clearly hit (inf if none)
    face: np.ndarray     # its face (-1)
    b1: np.ndarray       # its barycentrics (0)
    b2: np.ndarray
    t_lo: np.ndarray     # no hit, clear or within rounding of an edge, lies before t_lo (inf: none at all)
    t_hi: np.ndarray     # some face is clearly hit by t_hi (inf: none)
    alone: np.ndarray    # no other face comes within rounding of the nearest clear hit


def watertight64(p0, p1, p2, o, d):
    """The watertight test (Woop, Benthin, Wald 2013) in float64, broadcast over rays × triangles.

    Written from the paper, not from the BVH: the axis kz of the largest |d|, the shear
    that maps the ray onto +z, the 2-D edge functions U, V, W of the sheared vertices
    (in float64, from the float32 inputs: exact up to the rounding of the shear). Returns
    (t, b1, b2, margin, eps_b, tol_t): the hit distance, the barycentrics of p1 and p2,
    the smallest barycentric (>= 0 inside, NaN for det = 0), and how far margin and t may
    move under float32 rounding (eps_b, tol_t).
    """
    o, d = np.asarray(o, F64), np.asarray(d, F64)
    kz = np.argmax(np.abs(d), axis=-1)
    ex, ey, ez = (np.eye(3)[(kz + k) % 3] for k in (1, 2, 0))     # one-hot axis selectors
    dz = np.sum(d * ez, axis=-1)
    sx, sy = np.sum(d * ex, axis=-1) / dz, np.sum(d * ey, axis=-1) / dz
    sheared = []
    for p in (p0, p1, p2):
        a = np.asarray(p, F64) - o
        az = np.sum(a * ez, axis=-1)
        sheared.append((np.sum(a * ex, axis=-1) - sx * az, np.sum(a * ey, axis=-1) - sy * az, az / dz,
                        np.max(np.abs(a), axis=-1)))
    (ax, ay, za, ma), (bx, by, zb, mb), (cx, cy, zc, mc) = sheared
    u = cx * by - cy * bx
    v = ax * cy - ay * cx
    w = bx * ay - by * ax
    with np.errstate(all="ignore"):
        det = u + v + w
        t = (u * za + v * zb + w * zc) / det
        b0, b1, b2 = u / det, v / det, w / det
        margin = np.minimum(np.minimum(b0, b1), b2)
        size = np.max(np.abs([ax, ay, bx, by, cx, cy]), axis=0)
        eps_b = _SLACK * EPS32 * np.maximum(np.maximum(ma, mb), mc) * size / np.abs(det)
        zs = np.stack(np.broadcast_arrays(za, zb, zc))
        tol_t = _SLACK * EPS32 * np.max(np.abs(zs), axis=0) + eps_b * (zs.max(axis=0) - zs.min(axis=0))
    return t, b1, b2, margin, eps_b, tol_t


def brute_force(vertices, faces, o, d, t_max=np.inf) -> Truth:
    """Every (ray, triangle) pair through watertight64: clear hits, and hits within rounding of an edge."""
    v = np.asarray(vertices, np.float32)
    f = np.asarray(faces, np.int64).reshape(-1, 3)
    o, d = np.broadcast_arrays(np.asarray(o, np.float32).reshape(-1, 3), np.asarray(d, np.float32).reshape(-1, 3))
    t_max = np.broadcast_to(np.asarray(t_max, F64).reshape(-1), d.shape[:1])[:, None]
    n = d.shape[0]
    rows = np.arange(n)
    best = np.full(n, np.inf)
    face = np.full(n, -1, np.int64)
    b1 = np.zeros(n)
    b2 = np.zeros(n)
    t_lo = np.full(n, np.inf)
    t_hi = np.full(n, np.inf)
    near_lo = []
    for s in range(0, len(f), 512):
        p = [v[f[s:s + 512, k]][None] for k in range(3)]
        t, c1, c2, margin, eps_b, tol = watertight64(*p, o[:, None], d[:, None])
        with np.errstate(invalid="ignore"):
            clear = (margin >= eps_b) & (t - tol > 0) & (t + tol < t_max)
            maybe = (margin >= -eps_b) & (t + tol > 0) & (t - tol < t_max)
            lo = np.where(maybe, t - tol, np.inf)
            t_hi = np.minimum(t_hi, np.where(clear, t + tol, np.inf).min(axis=1))
        near_lo.append(lo)
        t_lo = np.minimum(t_lo, lo.min(axis=1))
        tc = np.where(clear, t, np.inf)
        k = np.argmin(tc, axis=1)
        better = tc[rows, k] < best
        best = np.where(better, tc[rows, k], best)
        face = np.where(better, s + k, face)
        b1 = np.where(better, c1[rows, k], b1)
        b2 = np.where(better, c2[rows, k], b2)
    # Alone: no other face may be hit (within rounding) up to the nearest clear hit's upper bound.
    lo = np.concatenate(near_lo, axis=1) if near_lo else np.full((n, 0), np.inf)
    lo[rows[face >= 0], face[face >= 0]] = np.inf
    alone = (face >= 0) & (lo.min(axis=1, initial=np.inf) > t_hi)
    return Truth(best, face, b1, b2, t_lo, t_hi, alone)


def moller_trumbore32(vertices, faces, o, d):
    """Nearest t over all triangles by the float32 Möller–Trumbore formula the BVH used before.

    Kept to show, on the same rays, the cracks that the watertight test closes.
    """
    v = np.asarray(vertices, np.float32)
    f = np.asarray(faces, np.int64)
    o, d = np.broadcast_arrays(np.asarray(o, np.float32).reshape(-1, 3), np.asarray(d, np.float32).reshape(-1, 3))
    p0 = v[f[:, 0]][None]
    e1 = v[f[:, 1]][None] - p0
    e2 = v[f[:, 2]][None] - p0
    dd, oo = d[:, None], o[:, None]
    with np.errstate(all="ignore"):
        pvec = _cross(dd, e2)
        inv = np.float32(1) / _dot(e1, pvec)
        tvec = oo - p0
        u = _dot(tvec, pvec) * inv
        qvec = _cross(tvec, e1)
        vv = _dot(dd, qvec) * inv
        t = _dot(e2, qvec) * inv
        ok = (u >= 0) & (vv >= 0) & (u + vv <= 1) & (t > 0)
    return np.where(ok, t, np.float32(np.inf)).min(axis=1)


def _dot(a, b):
    # Left to right, in float32, as the algorithm is written (a.x·b.x + a.y·b.y) + a.z·b.z.
    return a[..., 0] * b[..., 0] + a[..., 1] * b[..., 1] + a[..., 2] * b[..., 2]


def _cross(a, b):
    return np.stack([a[..., 1] * b[..., 2] - a[..., 2] * b[..., 1],
                     a[..., 2] * b[..., 0] - a[..., 0] * b[..., 2],
                     a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]], axis=-1)


def icosphere(subdiv: int) -> tuple[np.ndarray, np.ndarray]:
    """Vertices and faces of phongref's unit icosphere (writable copies)."""
    from phongref.scene.meshes import icosphere as generate

    mesh = generate(subdiv, 1.0)
    return mesh.vertices.copy(), mesh.faces.copy()


def check_nearest(bvh: BVH, vertices, faces, o, d, t_max=np.inf) -> np.ndarray:
    """Assert the BVH's nearest hits agree with the exact brute force; returns the BVH's hit mask.

    Where a ray passes within float32 rounding of an edge the exact answer does not bind
    the BVH: it may hit either neighbour, or, at the mesh's boundary, hit or miss. Its
    hit must still be a hit of that face (to rounding) at the right t, and no clear hit
    may lie before it.
    """
    t, prim, b1, b2 = bvh.intersect(o, d, t_max)
    truth = brute_force(vertices, faces, o, d, t_max)
    assert t.dtype == np.float32 and prim.dtype == np.int32
    hit = prim >= 0
    assert np.all(np.isinf(t[~hit])) and np.all(np.isfinite(t[hit])) and np.all(b1[~hit] == 0)
    missed = np.flatnonzero(np.isfinite(truth.t_hi) & ~hit)
    assert missed.size == 0, f"clear hits missed: rays {missed[:10]}"
    spurious = np.flatnonzero(np.isinf(truth.t_lo) & hit)
    assert spurious.size == 0, f"hits where no face is near: rays {spurious[:10]}"
    assert np.all(t[hit] >= truth.t_lo[hit] * (1 - REL)) and np.all(t[hit] <= truth.t_hi[hit] * (1 + REL))
    # The BVH's own hit, checked against the exact test of that ray and face.
    v = np.asarray(vertices, np.float32)
    fi = np.asarray(faces, np.int64).reshape(-1, 3)[prim[hit]]
    o, d = np.broadcast_arrays(np.asarray(o, np.float32).reshape(-1, 3), np.asarray(d, np.float32).reshape(-1, 3))
    et, e1, e2, margin, eps_b, tol = watertight64(v[fi[:, 0]], v[fi[:, 1]], v[fi[:, 2]], o[hit], d[hit])
    assert np.all(margin >= -eps_b)
    assert np.all(np.abs(t[hit] - et) <= tol + REL * np.abs(et))
    assert np.all(np.abs(b1[hit] - e1) <= eps_b + 1e-6) and np.all(np.abs(b2[hit] - e2) <= eps_b + 1e-6)
    assert np.all((b1[hit] >= 0) & (b2[hit] >= 0) & (b1[hit] + b2[hit] <= 1))
    # Away from edges and ties the face is determined.
    alone = truth.alone & hit
    np.testing.assert_array_equal(prim[alone], truth.face[alone])
    return hit


def check_occluded(bvh: BVH, vertices, faces, o, d, t_max) -> None:
    """Assert any-hit finds every clear hit within t_max, and nothing where no face is near."""
    occ = bvh.occluded(o, d, t_max)
    truth = brute_force(vertices, faces, o, d, t_max)
    assert occ.shape == truth.t.shape and occ.dtype == bool
    assert np.all(occ[np.isfinite(truth.t_hi)]) and not np.any(occ[np.isinf(truth.t_lo)])


# --------------------------------------------------------------------------------------------------
# Strategies

coord = st.floats(-10, 10, allow_nan=False, width=32)
unit = st.floats(-1, 1, allow_nan=False, width=32)


@st.composite
def soups(draw, min_tris=1, max_tris=40):
    """Random triangle soups, with shared vertices, duplicated faces and degenerate ones.

    Degenerate faces are kept where float32 makes them inert: p0 equal to p1 or p2 gives
    an edge of exactly zero, so det = 0 and no hit. Collinear faces with three distinct
    points are left out: rounding makes their det tiny instead of 0, and the "hits"
    that follow lie anywhere on the ray, in the brute force as in Mitsuba, so there is
    no truth to compare with (test_degenerate_triangles_do_not_crash covers them).
    """
    n_v = draw(st.integers(3, 3 * max_tris))
    v = np.array(draw(st.lists(st.tuples(coord, coord, coord), min_size=n_v, max_size=n_v)), np.float32)
    n_f = draw(st.integers(min_tris, max_tris))
    f = np.array(draw(st.lists(st.tuples(*[st.integers(0, n_v - 1)] * 3), min_size=n_f, max_size=n_f)))
    p = v[f].astype(np.float64)
    e1, e2 = p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]
    area = np.linalg.norm(np.cross(e1, e2), axis=1)
    proper = area > 1e-4 * np.linalg.norm(e1, axis=1) * np.linalg.norm(e2, axis=1)
    inert = np.all(e1 == 0, axis=1) | np.all(e2 == 0, axis=1)
    f = f[proper | inert]
    if not proper[proper | inert].any():
        v = np.concatenate([v, [[0, 0, 0], [1, 0, 0], [0, 1, 0]]]).astype(np.float32)
        f = np.concatenate([f.reshape(-1, 3), [[n_v, n_v + 1, n_v + 2]]])
    if draw(st.booleans()):
        f = np.concatenate([f, f[: draw(st.integers(1, len(f)))]])
    return v, f.astype(draw(st.sampled_from([np.int32, np.int64])))


@st.composite
def rays_at(draw, vertices, faces, n):
    """Rays from random origins, half of them aimed at points of the mesh's triangles.

    Aimed points include vertices and points on edges (barycentrics 0 or summing to 1):
    rays through them graze between neighbours or pass the mesh's boundary.
    """
    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
    scale = draw(st.sampled_from([0.5, 3.0, 30.0]))
    o = rng.uniform(-scale, scale, (n, 3)).astype(np.float32)
    d = rng.normal(size=(n, 3)).astype(np.float32)
    k = rng.integers(0, len(faces), n)
    w = rng.dirichlet([1, 1, 1], n)
    kind = rng.integers(0, 4, n)
    w[kind == 1, 0] = 0                       # on the edge p1–p2
    w[kind == 2] = np.eye(3)[rng.integers(0, 3, (kind == 2).sum())]   # a vertex
    w /= w.sum(axis=1, keepdims=True)
    target = np.einsum("nk,nkc->nc", w, vertices[faces[k]].astype(np.float64))
    aim = rng.random(n) < 0.5
    d[aim] = (target[aim] - o[aim]).astype(np.float32)
    d[np.all(d == 0, axis=1)] = 1
    return o, d


def camera_rays(origin, target, n_side, fov=0.6):
    """A pinhole camera's rays: one origin, directions in a small cone (coherent packets)."""
    fwd = np.asarray(target, float) - origin
    fwd /= np.linalg.norm(fwd)
    left = np.cross([0.0, 0.0, 1.0] if abs(fwd[2]) < 0.9 else [0.0, 1.0, 0.0], fwd)
    left /= np.linalg.norm(left)
    up = np.cross(fwd, left)
    s = np.tan(fov / 2) * (2 * (np.arange(n_side) + 0.5) / n_side - 1)
    x, y = np.meshgrid(s, s)
    d = fwd + x[..., None] * left + y[..., None] * up
    return np.asarray(origin, np.float32), (d / np.linalg.norm(d, axis=-1, keepdims=True)).reshape(-1, 3).astype(
        np.float32)


# --------------------------------------------------------------------------------------------------
# Nearest hit and any-hit against brute force


@SETTINGS
@given(st.data(), soups())
def test_random_soups_match_brute_force(data, mesh):
    v, f = mesh
    bvh = build_bvh(v, f)
    o, d = data.draw(rays_at(v, f, 67))
    check_nearest(bvh, v, f, o, d)
    t_max = np.float32(data.draw(st.floats(0.01, 50)))
    check_occluded(bvh, v, f, o, d, t_max)


@SETTINGS
@given(st.data(), soups(max_tris=12), st.integers(1, 8))
def test_leaf_size_and_bins_do_not_change_hits(data, mesh, max_leaf):
    v, f = mesh
    bvh = build_bvh(v, f, max_leaf=max_leaf, nbins=data.draw(st.sampled_from([2, 5, 16, 32])),
                    cost_traversal=data.draw(st.sampled_from([0.1, 1.0, 10.0])))
    o, d = data.draw(rays_at(v, f, 40))
    check_nearest(bvh, v, f, o, d)


@SETTINGS
@given(st.data(), soups())
def test_coherent_packets_match_brute_force(data, mesh):
    # One origin and directions in a narrow cone: these rays go through the tree 16 at a time.
    v, f = mesh
    bvh = build_bvh(v, f)
    rng = np.random.default_rng(data.draw(st.integers(0, 2**32 - 1)))
    target = v[f[rng.integers(len(f))]].mean(axis=0)
    origin = target + rng.normal(size=3) * data.draw(st.sampled_from([1.0, 5.0, 40.0]))
    o, d = camera_rays(origin, target, data.draw(st.integers(3, 13)), fov=data.draw(st.floats(0.01, 1.5)))
    assume(np.linalg.norm(origin - target) > 1e-3)
    check_nearest(bvh, v, f, o, d)
    # Shadow rays of a point light: per-ray t_max, the hit points' rays towards it.
    t_max = data.draw(st.sampled_from([0.5, 1.0, 20.0])) * rng.random(len(d)).astype(np.float32)
    check_occluded(bvh, v, f, o, d, t_max)


@pytest.mark.parametrize("n_faces", [1, 2])
def test_one_and_two_triangles(n_faces):
    v = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0]], np.float32)
    f = np.array([[0, 1, 2], [1, 3, 2]])[:n_faces]
    bvh = build_bvh(v, f)
    rng = np.random.default_rng(n_faces)
    o = np.concatenate([rng.uniform(-1, 2, (300, 2)), rng.uniform(-3, 3, (300, 1))], axis=1).astype(np.float32)
    d = rng.normal(size=(300, 3)).astype(np.float32)
    check_nearest(bvh, v, f, o, d)
    # Straight down through vertices, edge midpoints and the diagonal: exact barycentrics.
    pts = np.array([[0, 0], [1, 0], [0, 1], [0.5, 0], [0, 0.5], [0.5, 0.5], [0.25, 0.25], [1.5, 0.5]], np.float32)
    o = np.concatenate([pts, np.ones((len(pts), 1), np.float32)], axis=1)
    hit = check_nearest(bvh, v, f, o, [0, 0, -1])
    assert hit[:7].all() and not hit[7]
    check_occluded(bvh, v, f, o, [0, 0, -1], 0.999)


def test_a_few_thousand_triangles():
    rng = np.random.default_rng(7)
    centres = rng.uniform(-5, 5, (3000, 1, 3))
    v = (centres + rng.normal(scale=0.3, size=(3000, 3, 3))).reshape(-1, 3).astype(np.float32)
    f = np.arange(9000).reshape(-1, 3)
    bvh = build_bvh(v, f)
    o = rng.uniform(-8, 8, (400, 3)).astype(np.float32)
    d = rng.normal(size=(400, 3)).astype(np.float32)
    assert check_nearest(bvh, v, f, o, d).mean() > 0.1
    check_occluded(bvh, v, f, o, d, rng.uniform(0, 6, 400).astype(np.float32))
    o, d = camera_rays([0.5, -20, 3], [0, 0, 0], 24)
    check_nearest(bvh, v, f, o, d)


def test_parallel_build_matches_brute_force():
    # More than 4096 triangles: the subtrees below the top are built in parallel.
    v, f = icosphere(4)
    rng = np.random.default_rng(3)
    v = v * rng.uniform(0.8, 1.2, (len(v), 1)).astype(np.float32)   # bumpy, not convex
    bvh = build_bvh(v, f)
    assert bvh.n_triangles == 5120
    o = rng.uniform(-2, 2, (300, 3)).astype(np.float32)
    d = rng.normal(size=(300, 3)).astype(np.float32)
    check_nearest(bvh, v, f, o, d)
    o, d = camera_rays([3, 1, 0.5], [0, 0, 0], 20)
    check_nearest(bvh, v, f, o, d)
    check_occluded(bvh, v, f, o, d, 3.0)


@SETTINGS
@given(st.data(), st.integers(0, 3))
def test_rays_from_inside_a_closed_mesh_always_hit(data, subdiv):
    # Origins within 0.7 of the centre: inside even the icosahedron (inradius 0.79).
    v, f = icosphere(subdiv)
    bvh = build_bvh(v, f)
    rng = np.random.default_rng(data.draw(st.integers(0, 2**32 - 1)))
    o = rng.normal(size=(97, 3))
    o = (o / np.linalg.norm(o, axis=1, keepdims=True) * rng.uniform(0, 0.7, (97, 1))).astype(np.float32)
    d = rng.normal(size=(97, 3)).astype(np.float32)
    # Watertight: every ray from inside hits.
    assert check_nearest(bvh, v, f, o, d).all()
    o, d = camera_rays(o[0], rng.normal(size=3), 9, fov=2.0)
    assert check_nearest(bvh, v, f, o, d).all()
    check_occluded(bvh, v, f, o, d, 0.5)


@SETTINGS
@given(st.data(), st.sampled_from(["xy", "tilted"]), st.integers(1, 60))
def test_all_coplanar_triangles(data, plane, n):
    rng = np.random.default_rng(data.draw(st.integers(0, 2**32 - 1)))
    v = np.zeros((3 * n, 3), np.float32)
    v[:, :2] = rng.uniform(-4, 4, (3 * n, 2))
    v[:, 2] = data.draw(st.sampled_from([0.0, 1.5]))
    if plane == "tilted":
        a = rng.normal(size=(3, 3))
        q = np.linalg.qr(a)[0]
        v = (v @ q.T).astype(np.float32)
    f = np.arange(3 * n).reshape(-1, 3)
    bvh = build_bvh(v, f)
    o, d = data.draw(rays_at(v, f, 60))
    check_nearest(bvh, v, f, o, d)
    check_occluded(bvh, v, f, o, d, 10.0)
    # Rays in the plane z = const of an axis-aligned mesh: det = 0 exactly, so no hits, no NaN trouble.
    if plane == "xy":
        o = np.concatenate([rng.uniform(-5, 5, (40, 2)), np.full((40, 1), v[0, 2])], axis=1).astype(np.float32)
        d = np.concatenate([rng.normal(size=(40, 2)), np.zeros((40, 1))], axis=1).astype(np.float32)
        assert not check_nearest(bvh, v, f, o, d).any()


def test_duplicated_triangles_tie_but_hit():
    v, f = icosphere(1)
    f = np.concatenate([f, f, f[::-1]])
    bvh = build_bvh(v, f)
    o, d = camera_rays([0, 0, 4], [0, 0, 0], 16)
    hit = check_nearest(bvh, v, f, o, d)
    t, prim, _, _ = bvh.intersect(o, d)
    # Every hit face is one of the three copies of the brute force's face.
    original = np.concatenate([np.arange(80), np.arange(80), np.arange(80)[::-1]])
    truth = brute_force(v, f, o, d)
    clear = hit & (truth.face >= 0)
    assert clear.sum() > 0.9 * hit.sum()
    # Where only the copies of one face are near, the BVH hits one of them.
    single = truth.t_hi[clear] - truth.t_lo[clear] < 1e-4
    assert single.mean() > 0.9
    assert np.array_equal(original[prim[clear][single]], original[truth.face[clear][single]])


def test_axis_parallel_rays_and_zero_direction_components():
    # 1/0 = inf in the slab test: origins on the box planes give 0·inf unless handled.
    v = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1], [1, 1, 1]], np.float32)
    f = np.array([[0, 1, 2], [0, 1, 3], [0, 2, 3], [1, 2, 4]])
    bvh = build_bvh(v, f)
    g = np.array([-0.5, 0.0, 0.25, 0.5, 1.0, 1.5], np.float32)
    o = np.stack(np.meshgrid(g, g, g), -1).reshape(-1, 3)
    for axis in range(3):
        for sign in (1.0, -1.0, -0.0):
            d = np.zeros(3, np.float32)
            d[axis] = sign if sign else 1.0
            d[(axis + 1) % 3] = -0.0 if sign == -0.0 else 0.0
            check_nearest(bvh, v, f, o, d)
            check_occluded(bvh, v, f, o, d, 0.6)


# --------------------------------------------------------------------------------------------------
# Watertightness: rays exactly through shared edges and vertices

_Q = 2.0 ** 13     # coordinates on this grid: sums and differences below are exact in float32


def _on_grid(x):
    return np.round(np.asarray(x, F64) * _Q) / _Q


def cube_mesh(n: int) -> tuple[np.ndarray, np.ndarray]:
    """The cube [-1, 1]³, each face an n × n grid of squares split into two triangles, vertices shared."""
    g = np.linspace(-1, 1, n + 1)
    verts, faces = [], []
    for axis in range(3):
        for side in (-1.0, 1.0):
            a, b = np.meshgrid(g, g, indexing="ij")
            p = np.zeros((n + 1, n + 1, 3))
            p[..., axis], p[..., (axis + 1) % 3], p[..., (axis + 2) % 3] = side, a, b
            idx = sum(len(x) for x in verts) + np.arange((n + 1) ** 2).reshape(n + 1, n + 1)
            verts.append(p.reshape(-1, 3))
            q = np.stack([idx[:-1, :-1], idx[1:, :-1], idx[1:, 1:], idx[:-1, 1:]], -1).reshape(-1, 4)
            faces += [q[:, [0, 1, 2]], q[:, [0, 2, 3]]]
    v, inv = np.unique(np.concatenate(verts), axis=0, return_inverse=True)
    return v.astype(np.float32), inv.reshape(-1)[np.concatenate(faces)].astype(np.int32)


def grid_mesh(n: int) -> tuple[np.ndarray, np.ndarray]:
    """A height field z = h(x, y) over [-1, 1]², n × n squares split into two triangles (open)."""
    g = np.linspace(-1, 1, n + 1)
    x, y = np.meshgrid(g, g, indexing="ij")
    z = _on_grid(0.3 * np.sin(2 * x + 0.4) * np.cos(3 * y - 0.2))
    idx = np.arange((n + 1) ** 2).reshape(n + 1, n + 1)
    q = np.stack([idx[:-1, :-1], idx[1:, :-1], idx[1:, 1:], idx[:-1, 1:]], -1).reshape(-1, 4)
    return (np.stack([x, y, z], -1).reshape(-1, 3).astype(np.float32),
            np.concatenate([q[:, [0, 1, 2]], q[:, [0, 2, 3]]]).astype(np.int32))


def rays_through_edges(v, f, outward, seed, inside=None, n_along=3, n_dirs=2):
    """Rays from outside through points exactly on the mesh's edges and through its vertices.

    Vertices lie on a grid of 2⁻¹³, so the points a + (k/4)(b − a) on an edge are exact
    float32 numbers; each ray starts at o = p + w (w on the same grid, about 2 long,
    pointing away from the surface: `outward(p)` plus a random tilt) and has d = −w, so
    that o, d are exact and o + 1·d = p: the exact ray passes through the edge or vertex at
    t = 1, with a direction whose products round in float32. `inside(p)` (optional) keeps
    points away from an open mesh's border. Returns (o, d, p).
    """
    e = np.unique(np.sort(np.concatenate([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]]), axis=1), axis=0)
    s = np.arange(1, n_along + 1)[:, None] / (n_along + 1)
    p = (v[e[:, 0], None].astype(F64) * (1 - s) + v[e[:, 1], None] * s).reshape(-1, 3)
    p = np.concatenate([p, v.astype(F64)])
    if inside is not None:
        p = p[inside(p)]
    rng = np.random.default_rng(seed)
    w = np.concatenate([_on_grid(2 * outward(p) + rng.uniform(-0.4, 0.4, p.shape)) for _ in range(n_dirs)])
    p = np.tile(p, (n_dirs, 1))
    o = p + w
    assert np.all(p.astype(np.float32) == p) and np.all(o.astype(np.float32) == o)
    return o.astype(np.float32), (-w).astype(np.float32), p


def _sphere_out(p):
    return p / np.linalg.norm(p, axis=1, keepdims=True)


def _watertight_cases():
    v, f = icosphere(2)
    g, gf = grid_mesh(8)
    return {
        "icosphere": (_on_grid(v).astype(np.float32), f, _sphere_out, None),
        "cube": (*cube_mesh(4), _sphere_out, None),
        # The grid is open: points on its border are left out.
        "grid": (g, gf, lambda p: np.tile([0.0, 0.0, 1.0], (len(p), 1)),
                 lambda p: (np.abs(p[:, 0]) < 1) & (np.abs(p[:, 1]) < 1)),
    }


@pytest.mark.parametrize("name", ["icosphere", "cube", "grid"])
def test_rays_through_shared_edges_and_vertices_never_miss(name):
    v, f, outward, inside = _watertight_cases()[name]
    bvh = build_bvh(v, f)
    o, d, p = rays_through_edges(v, f, outward, seed=len(f), inside=inside)
    # One by one (rays in no order) and in packets (each ray 16 times: a coherent packet).
    t, prim, b1, b2 = bvh.intersect(o, d)
    tp, primp, b1p, b2p = (x[::16] for x in bvh.intersect(np.repeat(o, 16, 0), np.repeat(d, 16, 0)))
    for x, y in ((t, tp), (prim, primp), (b1, b1p), (b2, b2p)):
        np.testing.assert_array_equal(x, y)
    # Every ray hits once, where it meets the surface (t = 1), never a face behind it.
    assert np.all(prim >= 0), f"{np.sum(prim < 0)} of {len(prim)} rays through edges slipped through"
    np.testing.assert_allclose(t, 1.0, atol=1e-5)
    tri = v[f[prim]].astype(F64)
    at = (1 - b1 - b2)[:, None].astype(F64) * tri[:, 0] + b1[:, None] * tri[:, 1] + b2[:, None] * tri[:, 2]
    np.testing.assert_allclose(at, p, atol=1e-5)
    assert np.all(bvh.occluded(o, d, 1.5)) and not np.any(bvh.occluded(o, d, 0.999))
    # The float32 Möller–Trumbore test, on the same rays, does let some through (or hits
    # the far side): each triangle rounds its barycentrics on its own.
    t_mt = moller_trumbore32(v, f, o, d)
    cracked = ~(np.abs(t_mt - 1) <= 1e-5)
    assert cracked.sum() > 0.01 * len(o), cracked.sum()


# --------------------------------------------------------------------------------------------------
# Geometry


@pytest.mark.parametrize("subdiv", [2, 4])
def test_icosphere_distance_to_the_unit_sphere(subdiv):
    # From outside towards the centre, the hit lies between the sphere and the plane of the
    # flattest face: t ∈ [|o| − 1, |o| − r_in], r_in the smallest distance of a face plane.
    v, f = icosphere(subdiv)
    p0, p1, p2 = (v[f[:, k]].astype(np.float64) for k in range(3))
    n = np.cross(p1 - p0, p2 - p0)
    r_in = np.min(np.abs(np.sum(n * p0, axis=1)) / np.linalg.norm(n, axis=1))
    assert 0.9 < r_in < 1
    bvh = build_bvh(v, f)
    rng = np.random.default_rng(subdiv)
    u = rng.normal(size=(2000, 3))
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    dist = rng.uniform(1.5, 10, (2000, 1))
    o = (u * dist).astype(np.float32)
    d = (-u).astype(np.float32)
    t, prim, b1, b2 = bvh.intersect(o, d)
    dist = np.linalg.norm(o.astype(np.float64), axis=1)
    assert np.all(prim >= 0)
    assert np.all(t >= dist - 1 - 1e-5) and np.all(t <= dist - r_in + 1e-5)
    assert np.max(t - (dist - 1)) <= 1 - r_in + 1e-5


@SETTINGS
@given(st.data(), soups())
def test_barycentrics_reproduce_the_hit_point(data, mesh):
    v, f = mesh
    bvh = build_bvh(v, f)
    o, d = data.draw(rays_at(v, f, 50))
    t, prim, b1, b2 = bvh.intersect(o, d)
    hit = prim >= 0
    assert np.all((b1[hit] >= 0) & (b2[hit] >= 0) & (b1[hit] + b2[hit] <= 1))
    # A degenerate triangle whose determinant rounds to a tiny non-zero value gets
    # meaningless hits (in Mitsuba's test too); only proper triangles have a point to reproduce.
    p = v[f].astype(np.float64)
    e1, e2 = p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]
    proper = np.linalg.norm(np.cross(e1, e2), axis=1) > 1e-3 * np.linalg.norm(e1, axis=1) * np.linalg.norm(e2, axis=1)
    hit &= proper[np.maximum(prim, 0)]
    tri = v[f[prim[hit]]].astype(np.float64)
    w1, w2 = b1[hit, None].astype(np.float64), b2[hit, None].astype(np.float64)
    p_bary = (1 - w1 - w2) * tri[:, 0] + w1 * tri[:, 1] + w2 * tri[:, 2]
    p_ray = o[hit].astype(np.float64) + t[hit, None] * d[hit].astype(np.float64)
    # float32 rounding of t, u, v, relative to the sizes involved.
    scale = (np.abs(o[hit]).max(axis=1) + np.abs(tri).max(axis=(1, 2)) + np.abs(t[hit, None] * d[hit]).max(axis=1))
    grazing = 1 / np.maximum(np.abs(_cos(tri, d[hit])), 1e-3)
    assert np.all(np.linalg.norm(p_bary - p_ray, axis=1) <= 1e-4 * scale * grazing)


def _cos(tri, d):
    n = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    return np.sum(n * d, axis=1) / (np.linalg.norm(n, axis=1) * np.linalg.norm(d, axis=1) + 1e-300)


# --------------------------------------------------------------------------------------------------
# The structure itself


@SETTINGS
@given(soups(max_tris=60))
def test_structure_invariants(mesh):
    v, f = mesh
    bvh = build_bvh(v, f, max_leaf=4)
    leaves = bvh.leaves()
    # Leaves tile the triangles in leaf order; prim is a permutation of the faces.
    assert leaves[0, 0] == 0 and np.all(leaves[1:, 0] == leaves[:-1].sum(axis=1))
    assert leaves[-1].sum() == len(f) and np.all((1 <= leaves[:, 1]) & (leaves[:, 1] <= 4))
    assert np.array_equal(np.sort(bvh.prim), np.arange(len(f)))
    # Each child's box holds the triangles below it.
    refs = bvh.refs
    tri_lo = np.min(v[f[bvh.prim]], axis=1)
    tri_hi = np.max(v[f[bvh.prim]], axis=1)

    def span(ref):
        if ref < 0:
            first, cnt = (~ref) >> 3, ((~ref) & 7) + 1
            return tri_lo[first:first + cnt].min(axis=0), tri_hi[first:first + cnt].max(axis=0)
        (l0, h0), (l1, h1) = span(int(refs[ref, 12])), span(int(refs[ref, 13]))
        for side, (lo, hi) in enumerate([(l0, h0), (l1, h1)]):
            box = bvh.nodes[ref, 6 * side:6 * side + 6]
            assert np.all(box[:3] <= lo) and np.all(box[3:] >= hi)
        return np.minimum(l0, l1), np.maximum(h0, h1)

    lo, hi = span(bvh.root_ref)
    assert np.all(bvh.root_box[:3] <= lo) and np.all(bvh.root_box[3:] >= hi)
    assert bvh.depth() <= 64 + 32


def test_depth_stays_bounded_on_pathological_meshes():
    # Exponentially spaced triangles make the SAH peel off one triangle per level;
    # below the depth limit the build halves the counts instead.
    x = (2.0 ** np.arange(-60, 60, 0.5)).astype(np.float32)
    v = np.stack([x, np.zeros_like(x), np.zeros_like(x)], 1)
    v = np.concatenate([v, v + [0, 1, 0], v + [0, 0, 1]]).astype(np.float32)
    m = len(x)
    f = np.stack([np.arange(m), np.arange(m) + m, np.arange(m) + 2 * m], 1)
    bvh = build_bvh(v, f, max_leaf=1)
    assert bvh.depth() <= 64 + 32
    o = np.stack([x * 1.01, np.full(m, 0.3), np.full(m, 0.3)], 1).astype(np.float32)
    check_nearest(bvh, v, f, o, [-1, 0, 0])


def test_memory_per_triangle():
    v, f = icosphere(5)
    bvh = build_bvh(v, f)
    arrays = [bvh.vertices, bvh.faces, bvh.nodes, bvh.root_box, bvh.tri, bvh.prim]
    assert bvh.nbytes == sum(a.nbytes for a in arrays)
    assert bvh.nbytes / len(f) < 200
    assert bvh.nodes.ctypes.data % 64 == 0


# --------------------------------------------------------------------------------------------------
# API edges


def test_empty_mesh():
    empty = build_bvh(np.zeros((0, 3), np.float32), np.zeros((0, 3), np.int64))
    t, prim, b1, b2 = empty.intersect([0, 0, 0], [[1, 0, 0], [0, 1, 0]])
    assert np.all(np.isinf(t)) and np.all(prim == -1) and not empty.occluded([0, 0, 0], [1, 0, 0]).any()
    assert empty.nbytes >= 0 and empty.depth() == 1


def test_degenerate_triangles_do_not_crash():
    # Repeated indices, collinear and coincident vertices, alone and among proper triangles.
    rng = np.random.default_rng(5)
    v = rng.uniform(-1, 1, (30, 3)).astype(np.float32)
    v[10:20] = v[0] + np.linspace(0, 1, 10)[:, None] * (v[1] - v[0])     # collinear points
    f = np.concatenate([np.repeat(np.arange(30)[:, None], 3, axis=1),        # points
                        np.stack([np.arange(10, 18), np.arange(11, 19), np.arange(12, 20)], 1),   # collinear
                        rng.integers(0, 30, (40, 3))])
    for faces in (f[:30], f[:38], f, np.tile(f[:1], (5000, 1))):
        bvh = build_bvh(v, faces)
        o = rng.uniform(-2, 2, (100, 3)).astype(np.float32)
        d = rng.normal(size=(100, 3)).astype(np.float32)
        t, prim, b1, b2 = bvh.intersect(o, d)
        assert np.all((prim >= -1) & (prim < len(faces))) and np.all(np.isinf(t[prim < 0]))
        bvh.occluded(o, d, 1.0)
    # Single points and zero-length edges (p0 = p1 or p0 = p2) are never hit.
    bvh = build_bvh(v, f[:30])
    assert np.all(bvh.intersect(o, d)[1] == -1)
    o, d = camera_rays([0.2, 0.2, 3], [0.2, 0.2, 0], 8, fov=1.0)
    v2 = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0]], np.float32)
    f2 = np.array([[0, 0, 0], [0, 0, 1], [1, 0, 1], [0, 1, 2]] * 5)
    hit = check_nearest(build_bvh(v2, f2), v2, f2, o, d)
    assert hit.any() and np.all(build_bvh(v2, f2).intersect(o, d)[1][hit] % 4 == 3)


def test_broadcasting_and_shapes():
    v, f = icosphere(1)
    bvh = build_bvh(v, f)
    d = np.array([[0, 0, -1], [0.1, 0, -1], [0, 0, 1]], np.float32)
    t1, p1, _, _ = bvh.intersect([0, 0, 3], d)
    t2, p2, _, _ = bvh.intersect(np.tile([0, 0, 3], (3, 1)), d, np.full(3, np.inf))
    assert np.array_equal(t1, t2) and np.array_equal(p1, p2) and np.all(p1[:2] >= 0) and p1[2] == -1
    t3, p3, _, _ = bvh.intersect(np.tile([0, 0, 3], (3, 1)).T.copy().T, np.asfortranarray(d))
    assert np.array_equal(t1, t3)
    t, p, b1, b2 = bvh.intersect([0, 0, 3], [0, 0, -1])
    assert t.shape == p.shape == b1.shape == b2.shape == (1,)
    assert bvh.intersect(np.zeros((0, 3)), np.zeros((0, 3)))[0].shape == (0,)
    assert bvh.occluded([0, 0, 3], d, [2.5, 2.5, 2.5]).tolist() == [True, True, False]
    assert bvh.occluded([0, 0, 3], d, 1.5).tolist() == [False, False, False]
    with pytest.raises(ValueError):
        bvh.intersect(np.zeros((2, 3)), np.ones((3, 3)))
    with pytest.raises(ValueError):
        bvh.intersect(np.zeros(3), np.ones((3, 2)))
    with pytest.raises(ValueError):
        bvh.occluded(np.zeros(3), np.ones((3, 3)), [1.0, 2.0])


@pytest.mark.parametrize("vertices, faces", [
    (np.zeros((3, 2)), [[0, 1, 2]]),
    (np.zeros((3, 3)), [[0, 1, 3]]),
    (np.zeros((3, 3)), [[0, 1, -1]]),
    (np.zeros((3, 3)), [[0, 1]]),
    (np.zeros((3, 3)), [[0.0, 1.0, 2.0]]),
    (np.array([[0, 0, 0], [1, 0, 0], [np.nan, 1, 0]]), [[0, 1, 2]]),
])
def test_bad_meshes_are_refused(vertices, faces):
    with pytest.raises(ValueError):
        build_bvh(vertices, np.asarray(faces))


def test_unused_non_finite_vertices_are_fine():
    v = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [np.inf, 0, 0]], np.float32)
    bvh = build_bvh(v, [[0, 1, 2]])
    assert bvh.intersect([0.2, 0.2, 1], [0, 0, -1])[1].tolist() == [0]


def test_concurrent_calls_from_threads_agree():
    v, f = icosphere(3)
    bvh = build_bvh(v, f)
    o, d = camera_rays([0, 0.5, 3], [0, 0, 0], 40)
    expected = bvh.intersect(o, d)[0]
    results = [None] * 4

    def work(i):
        results[i] = bvh.intersect(o, d)[0]

    threads = [threading.Thread(target=work, args=(i,)) for i in range(4)]
    for th in threads:
        th.start()
    for th in threads:
        th.join()
    assert all(np.array_equal(r, expected) for r in results)


def test_float64_barycentrics_are_exact_where_the_float32_ones_are_not():
    # Small triangles seen from afar: the float32 edge functions cancel; the float64 ones do not.
    rng = np.random.default_rng(3)
    centre = rng.uniform(-1, 1, (4000, 3))
    v = np.concatenate([centre, centre + rng.normal(0, 1e-2, (4000, 3)),
                        centre + rng.normal(0, 1e-2, (4000, 3))]).astype(np.float32)
    f = np.arange(12000, dtype=np.int32).reshape(3, 4000).T.copy()
    bvh = build_bvh(v, f)
    o = np.array([0.1, 0.2, 8.0], np.float32)
    target = v[f[:, 0]] * 0.3 + v[f[:, 1]] * 0.3 + v[f[:, 2]] * 0.4
    d = (target - o).astype(np.float32)
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    t, prim, b1, b2 = bvh.intersect(o, d)
    hit = prim >= 0
    assert hit.mean() > 0.5
    exact = np.empty((hit.sum(), 2))
    for row, (k, dd) in enumerate(zip(prim[hit], d[hit].astype(float), strict=True)):
        a, b, c = v[f[k]].astype(float)
        e1, e2, tv = b - a, c - a, o.astype(float) - a
        pv, qv = np.cross(dd, e2), np.cross(tv, e1)
        inv = 1 / (e1 @ pv)
        exact[row] = (tv @ pv) * inv, (dd @ qv) * inv
    refined = bvh.barycentrics(o, d[hit], prim[hit])
    assert np.abs(refined - exact).max() < 1e-7
    assert np.abs(np.stack([b1[hit], b2[hit]], 1) - exact).max() > 1e-6  # what the refinement is for
