"""A bounding volume hierarchy over triangles, for nearest-hit and shadow rays.

Self-contained on purpose (numpy and numba only, nothing else from phongref), so
that the mesh renderer can call it without the BVH knowing about scenes::

    bvh = build_bvh(vertices, faces)              # (V, 3) float32, (F, 3) int
    t, prim, b1, b2 = bvh.intersect(o, d)         # nearest hits; p = (1 − b1 − b2)·p0 + b1·p1 + b2·p2
    blocked = bvh.occluded(p_off, to_light, 1 - shadow_eps)   # any hit with 0 < t < t_max

**Build.** Top-down binned SAH (Wald 2007): at every node the triangle centroids
are sorted into ``nbins`` equal bins along each axis; the split plane between two
bins that minimises the surface-area cost ``Ct·A + Ci·(A_L·N_L + A_R·N_R)`` wins,
unless making a leaf (``Ci·N·A``) is cheaper and the node holds at most
``max_leaf`` triangles. Nodes whose centroids all coincide (duplicated or
degenerate triangles) and nodes at depth ``_SAH_DEPTH_LIMIT`` and below are split
in the middle of their triangle list instead, which bounds the depth and with it
the traversal stack. The top of the tree is built serially; the subtrees below
nodes of ``F / _PAR_TASKS`` triangles are built on a thread pool (the builder
releases the GIL).

**Layout** (what the numba kernels read), all flat arrays in depth-first order:

- ``nodes`` (M, 16) float32, one 64-byte, cache-line-aligned row per *inner*
  node: the boxes ``[lo_x, lo_y, lo_z, hi_x, hi_y, hi_z]`` of its two children
  (columns 0–5 and 6–11, padded outwards by a few ulps, see ``_BOX_PAD``) and
  their references as int32 bits in columns 12 and 13 (``refs``: the same memory
  viewed as int32). One ray/box step thus reads one cache line and tests both
  children. A reference ``r >= 0`` is inner node r; ``r < 0`` is a leaf with
  ``~r = first << 3 | (count − 1)`` (so ``max_leaf <= 8``);
- ``tri`` (F, 9) float32: each triangle's vertices ``p0, p1, p2`` in leaf order,
  so a leaf's triangles are contiguous. The vertices themselves, not edges: the
  watertight test needs a vertex shared by two triangles to be the same numbers
  in both;
- ``prim`` (F,) int32: the original face index of each triangle in leaf order.

**Ray test.** The watertight test of Woop, Benthin and Wald ("Watertight
Ray/Triangle Intersection", JCGT 2(1), 2013), in float32. Once per ray: the axis
``kz`` of the direction's largest ``|d|`` (the first on ties), ``kx = kz + 1``,
``ky = kz + 2`` (mod 3), and the shear ``Sx = d[kx]/d[kz]``, ``Sy = d[ky]/d[kz]``,
``Sz = 1/d[kz]`` that maps the ray onto the +z axis. Per triangle: the vertices
relative to the origin, ``A = p0 − o`` (B, C likewise), sheared,
``Ax = A[kx] − Sx·A[kz]``, ``Ay = A[ky] − Sy·A[kz]``, and the 2-D edge functions
``U = Cx·By − Cy·Bx``, ``V = Ax·Cy − Ay·Cx``, ``W = Bx·Ay − By·Ax``; if any of them
is exactly 0 all three are recomputed in float64 (products of two float32 values
are exact there, so the sign is exact), as the paper does. The ray hits where U,
V, W do not have opposite signs (both sides of a triangle are hit), with
``det = U + V + W``, ``T = (U·A[kz] + V·B[kz] + W·C[kz])·Sz``, ``t = T / det``
and ``0 < t < t_max`` (Mitsuba accepts ``0 ≤ t ≤ maxt``; callers offset spawned
rays' origins, so t = 0 never matters); the barycentrics are ``b1 = V / det``,
``b2 = W / det`` (b2 lowered to ``1 − b1`` in the rare case that rounding puts
``b1 + b2`` above 1), so that ``p = (1 − b1 − b2)·p0 + b1·p1 + b2·p2``.

*Watertight*: two triangles sharing an edge compute its edge function from the
same sheared vertex numbers in opposite order, so their values are exact negatives
of each other (float32 subtraction is antisymmetric), and the sign, exact where
it is 0, is consistent: a ray through the edge, or through a vertex, hits at least
one of the triangles around it and never slips through a closed mesh (Möller–
Trumbore, which Mitsuba's own ``Mesh::moeller_trumbore`` uses, rounds each
triangle's barycentrics independently and can miss both). The paper swaps kx and
ky when ``d[kz] < 0`` to keep the winding for back-face culling; that flips the
signs of U, V, W and det together and changes neither t nor b1, b2, so it is left
out. The paper scales the depths by Sz before the sum; scaling the sum is one
multiplication instead of three. Mitsuba's CPU variants built with Embree (the pip
wheels are) trace meshes with Embree's own triangle test, in a scene built without
``RTC_SCENE_FLAG_ROBUST``, which is not watertight: hits agree with Mitsuba's except
within float32 rounding of an edge (where Mitsuba may slip through a closed mesh and
this test does not), and t to float32 rounding. A ray in the plane of a
triangle, and a triangle with two equal vertices, give ``U = V = W = 0`` or U, V
of opposite signs, and no hit. A *collinear* triangle of three distinct points can
leave ``det`` a rounding error away from 0 and then report meaningless hits, as
Möller–Trumbore does; the caller removes such triangles if that matters. The
products are not fused (numba does not contract them), so a test gives the same
bits as the same formula in numpy.

**Traversal.** Rays go in packets of ``_PACKET`` consecutive rays: a packet whose
directions have the same sign on every axis (a camera's neighbouring pixels,
shadow rays of neighbouring points towards one light) traverses the tree
together, each box and triangle test being a loop over the lanes that LLVM
vectorises; other packets trace ray by ray. Both use near-child-first order, a
stack of (node, entry distance) in local arrays that skips subtrees behind the
nearest hit so far, slab planes chosen by the direction's signs, and float32
throughout; both give the same answer for a ray. The box test is made
conservative (padded boxes, the slab interval widened by ``_T_FAR_SCALE``) so
that it never culls a triangle that the ray test would hit.

**Threads.** The kernels run over rays with numba's ``prange`` on all numba
threads and release the GIL; calls from several Python threads are serialised by
a lock (each call already uses every core, and numba's ``workqueue`` threading
layer may not be entered concurrently).
"""

from __future__ import annotations

import threading
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass

import numba
import numpy as np
from numba import njit, prange

__all__ = ["BVH", "build_bvh", "exact_hits"]

_F32 = np.float32
_ZERO = np.float32(0.0)
_ONE = np.float32(1.0)
_INF = np.float32(np.inf)
# Node boxes grow by this fraction of (box extent + largest coordinate) on every
# side: the float32 ray test accepts points a few ulps outside a triangle, and a box
# that is exactly tight could then cull a hit that the brute-force test finds.
_BOX_PAD = np.float32(2.0**-18)
# The ray/box test accepts a box whose slab interval [t_near, t_far] is empty by
# less than this fraction of t_far (Ize, "Robust BVH ray traversal", 2013, for
# the rounding of the slab test itself, with a wide margin for the triangle
# test's own rounding, which grows with the distance to the ray origin).
_T_FAR_SCALE = np.float32(1.0 + 2.0**-16)
# SAH splits below this depth only; deeper nodes split at the median, so the
# tree is at most _SAH_DEPTH_LIMIT + 32 levels deep and _STACK entries suffice.
_SAH_DEPTH_LIMIT = 64
_MAX_DEPTH = _SAH_DEPTH_LIMIT + 32
_STACK = 128
# Rays per packet: 16 float32 lanes are one AVX-512 register or two AVX2 ones.
_PACKET = 16
# Packets per parallel work item: small enough for load balance between threads,
# large enough that the per-item scratch allocation does not show.
_ITEM_PACKETS = 16
_BIG = np.float32(np.finfo(np.float32).max)
# The build makes the top of the tree serially, down to nodes of n / _PAR_TASKS
# triangles (but at least _PAR_MIN_TRIANGLES), and builds the subtrees below those
# in parallel.
_PAR_TASKS = 32
_PAR_MIN_TRIANGLES = 4096

_lock = threading.Lock()


@njit(cache=True, nogil=True, error_model="numpy")
def _mn(a, b):
    # Not the builtin min: that one keeps numba's loops from vectorising.
    return a if a < b else b


@njit(cache=True, nogil=True, error_model="numpy")
def _mx(a, b):
    return a if a > b else b


# --------------------------------------------------------------------------------------------------
# Build
#
# The build works on a reference array `rf` (n, 8) float32, one 32-byte row per
# triangle: its box lo(3), hi(3), and its face index as int32 bits in column 6
# (`ri` is the same memory viewed as int32). Partitioning moves whole rows, so every
# pass over a node reads its triangles sequentially, whatever the mesh's face order.
# Rows are moved through the int32 view only, which copies the bits of the index
# exactly. A centroid is represented by lo + hi (twice the box centre) throughout.


@njit(cache=True, nogil=True, error_model="numpy")
def _init_refs(vertices, faces, ri, rf):
    """Each triangle's box and face index into the reference array."""
    for f in range(faces.shape[0]):
        a, b, c = faces[f, 0], faces[f, 1], faces[f, 2]
        for k in range(3):
            x0, x1, x2 = vertices[a, k], vertices[b, k], vertices[c, k]
            rf[f, k] = _mn(x0, _mn(x1, x2))
            rf[f, 3 + k] = _mx(x0, _mx(x1, x2))
        ri[f, 6] = f
        ri[f, 7] = 0


@njit(cache=True, nogil=True, error_model="numpy")
def _half_area(lx, ly, lz, hx, hy, hz):
    """Half the surface area of a box (float64: it is only compared, never stored)."""
    ex = np.float64(hx) - np.float64(lx)
    ey = np.float64(hy) - np.float64(ly)
    ez = np.float64(hz) - np.float64(lz)
    return ex * ey + ey * ez + ez * ex


@njit(cache=True, nogil=True, error_model="numpy")
def _bin_of(c, cmin, scale, nb):
    """The bin of a centroid coordinate; rounding past either end is clamped."""
    f = (c - cmin) * scale
    if f >= nb - 1:
        return nb - 1
    if f > 0.0:
        return int(f)
    return 0


@njit(cache=True, nogil=True, error_model="numpy")
def _range_bounds(rf, start, end, box, cbox):
    """Box (box) and centroid box (cbox, of lo + hi) of the rows start:end."""
    for k in range(3):
        box[k] = _INF
        box[3 + k] = -_INF
        cbox[k] = _INF
        cbox[3 + k] = -_INF
    for i in range(start, end):
        for k in range(3):
            lo, hi = rf[i, k], rf[i, 3 + k]
            c = lo + hi
            box[k] = _mn(box[k], lo)
            box[3 + k] = _mx(box[3 + k], hi)
            cbox[k] = _mn(cbox[k], c)
            cbox[3 + k] = _mx(cbox[3 + k], c)


@njit(cache=True, nogil=True, error_model="numpy")
def _swap_rows(ri, i, j):
    for k in range(8):
        tmp = ri[i, k]
        ri[i, k] = ri[j, k]
        ri[j, k] = tmp


@njit(cache=True, nogil=True, error_model="numpy")
def _split(rf, ri, start, end, depth, box, cbox, nbins, max_leaf, cost_traversal, cost_intersect,
           bin_n, bin_box, right_area, right_n, lbox, lcbox, rbox, rcbox):
    """Choose and apply a split of the rows start:end (box, cbox: theirs); -1 means "make a leaf".

    Otherwise returns mid, with rows start:mid and mid:end the two children and their
    boxes and centroid boxes written to lbox, lcbox, rbox, rcbox.
    """
    n = end - start
    if n == 1:
        return -1
    # Small nodes get fewer bins: a sweep over more bins than triangles buys nothing.
    nb = min(nbins, n)
    ext0 = cbox[3] - cbox[0]
    ext1 = cbox[4] - cbox[1]
    ext2 = cbox[5] - cbox[2]
    area = _half_area(box[0], box[1], box[2], box[3], box[4], box[5])
    leaf_cost = cost_intersect * n * area
    best_axis = -1
    best_bin = -1
    best_cost = np.inf
    s0 = _F32(nb) / ext0 if ext0 > 0.0 else _ZERO
    s1 = _F32(nb) / ext1 if ext1 > 0.0 else _ZERO
    s2 = _F32(nb) / ext2 if ext2 > 0.0 else _ZERO
    if (ext0 > 0.0 or ext1 > 0.0 or ext2 > 0.0) and depth < _SAH_DEPTH_LIMIT:
        for a in range(3):
            for b in range(nb):
                bin_n[a, b] = 0
                for k in range(3):
                    bin_box[a, b, k] = _INF
                    bin_box[a, b, 3 + k] = -_INF
        for i in range(start, end):
            lx, ly, lz = rf[i, 0], rf[i, 1], rf[i, 2]
            hx, hy, hz = rf[i, 3], rf[i, 4], rf[i, 5]
            for a in range(3):
                if a == 0:
                    b = _bin_of(lx + hx, cbox[0], s0, nb)
                elif a == 1:
                    b = _bin_of(ly + hy, cbox[1], s1, nb)
                else:
                    b = _bin_of(lz + hz, cbox[2], s2, nb)
                bin_n[a, b] += 1
                bin_box[a, b, 0] = _mn(bin_box[a, b, 0], lx)
                bin_box[a, b, 1] = _mn(bin_box[a, b, 1], ly)
                bin_box[a, b, 2] = _mn(bin_box[a, b, 2], lz)
                bin_box[a, b, 3] = _mx(bin_box[a, b, 3], hx)
                bin_box[a, b, 4] = _mx(bin_box[a, b, 4], hy)
                bin_box[a, b, 5] = _mx(bin_box[a, b, 5], hz)
        # SAH sweep: right-to-left suffix areas and counts, then left to right over the planes.
        for a in range(3):
            ext = ext0 if a == 0 else (ext1 if a == 1 else ext2)
            if not ext > 0.0:
                continue
            bx0 = bx1 = bx2 = _INF
            bx3 = bx4 = bx5 = -_INF
            cnt = 0
            for b in range(nb - 1, 0, -1):
                bx0 = _mn(bx0, bin_box[a, b, 0])
                bx1 = _mn(bx1, bin_box[a, b, 1])
                bx2 = _mn(bx2, bin_box[a, b, 2])
                bx3 = _mx(bx3, bin_box[a, b, 3])
                bx4 = _mx(bx4, bin_box[a, b, 4])
                bx5 = _mx(bx5, bin_box[a, b, 5])
                cnt += bin_n[a, b]
                right_n[b] = cnt
                right_area[b] = _half_area(bx0, bx1, bx2, bx3, bx4, bx5) if cnt > 0 else 0.0
            bx0 = bx1 = bx2 = _INF
            bx3 = bx4 = bx5 = -_INF
            cnt = 0
            for b in range(nb - 1):
                bx0 = _mn(bx0, bin_box[a, b, 0])
                bx1 = _mn(bx1, bin_box[a, b, 1])
                bx2 = _mn(bx2, bin_box[a, b, 2])
                bx3 = _mx(bx3, bin_box[a, b, 3])
                bx4 = _mx(bx4, bin_box[a, b, 4])
                bx5 = _mx(bx5, bin_box[a, b, 5])
                cnt += bin_n[a, b]
                if cnt == 0 or right_n[b + 1] == 0:
                    continue
                c = cost_traversal * area + cost_intersect * (
                    _half_area(bx0, bx1, bx2, bx3, bx4, bx5) * cnt + right_area[b + 1] * right_n[b + 1])
                if c < best_cost:
                    best_cost, best_axis, best_bin = c, a, b

    if n <= max_leaf and not best_cost < leaf_cost:
        return -1

    mid = -1
    if best_axis >= 0:
        # Partition the rows by the chosen plane (Hoare-style, in place), with the same
        # float32 operations as the binning so that both sides get the counted rows.
        cmin = cbox[best_axis]
        s = s0 if best_axis == 0 else (s1 if best_axis == 1 else s2)
        i, j = start, end - 1
        while i <= j:
            if _bin_of(rf[i, best_axis] + rf[i, 3 + best_axis], cmin, s, nb) <= best_bin:
                i += 1
            else:
                _swap_rows(ri, i, j)
                j -= 1
        mid = i
        if mid == start or mid == end:
            mid = -1
    if mid < 0:
        # Coincident centroids (duplicated or degenerate triangles) or the depth
        # limit: split the rows in the middle. Halving the count bounds the depth.
        mid = start + n // 2
    _range_bounds(rf, start, mid, lbox, lcbox)
    _range_bounds(rf, mid, end, rbox, rcbox)
    return mid


@njit(cache=True, nogil=True, error_model="numpy")
def _build_subtree(rf, ri, node, start, end, depth, cbox, bounds, offset, count, next_node, nbins, max_leaf,
                   cost_traversal, cost_intersect, defer_min, d_node, d_start, d_end, d_depth, d_cbox):
    """Build the subtree of `node` (its box already in `bounds`) over rows start:end.

    New nodes are numbered from next_node on, children in pairs. Nodes of at most
    defer_min triangles (if defer_min > 0) are not built but listed in the d_* arrays,
    for _build_deferred. Returns (next free number, number deferred).
    """
    bin_n = np.zeros((3, nbins), np.int64)
    bin_box = np.empty((3, nbins, 6), np.float32)
    right_area = np.empty(nbins, np.float64)
    right_n = np.empty(nbins, np.int64)
    # Depth is bounded (see _SAH_DEPTH_LIMIT) and each level leaves one task behind.
    cap = 2 * (_SAH_DEPTH_LIMIT + 64)
    t_node = np.empty(cap, np.int64)
    t_start = np.empty(cap, np.int64)
    t_end = np.empty(cap, np.int64)
    t_depth = np.empty(cap, np.int64)
    t_cbox = np.empty((cap, 6), np.float32)
    lbox = np.empty(6, np.float32)
    lcbox = np.empty(6, np.float32)
    rbox = np.empty(6, np.float32)
    rcbox = np.empty(6, np.float32)
    t_node[0], t_start[0], t_end[0], t_depth[0] = node, start, end, depth
    t_cbox[0, :] = cbox
    sp = 1
    n_deferred = 0
    while sp > 0:
        sp -= 1
        node, start, end, depth = t_node[sp], t_start[sp], t_end[sp], t_depth[sp]
        if end - start <= defer_min:
            d_node[n_deferred], d_start[n_deferred], d_end[n_deferred], d_depth[n_deferred] = (
                node, start, end, depth)
            d_cbox[n_deferred, :] = t_cbox[sp]
            n_deferred += 1
            continue
        mid = _split(rf, ri, start, end, depth, bounds[node], t_cbox[sp], nbins, max_leaf, cost_traversal,
                     cost_intersect, bin_n, bin_box, right_area, right_n, lbox, lcbox, rbox, rcbox)
        if mid < 0:
            offset[node] = start
            count[node] = end - start
            continue
        child = next_node
        next_node += 2
        offset[node] = child
        count[node] = 0
        bounds[child, :] = lbox
        bounds[child + 1, :] = rbox
        # Push the right child first so that the left one is built next: its
        # subtree then follows its parent in memory.
        t_node[sp], t_start[sp], t_end[sp], t_depth[sp] = child + 1, mid, end, depth + 1
        t_cbox[sp, :] = rcbox
        sp += 1
        t_node[sp], t_start[sp], t_end[sp], t_depth[sp] = child, start, mid, depth + 1
        t_cbox[sp, :] = lcbox
        sp += 1
    return next_node, n_deferred


@njit(cache=True, nogil=True, error_model="numpy")
def _gather_triangles(vertices, faces, ri, tri, prim):
    """p0, p1, p2 of every triangle, and its face index, in leaf order."""
    for i in range(ri.shape[0]):
        f = ri[i, 6]
        prim[i] = f
        a, b, c = faces[f, 0], faces[f, 1], faces[f, 2]
        for k in range(3):
            tri[i, k] = vertices[a, k]
            tri[i, 3 + k] = vertices[b, k]
            tri[i, 6 + k] = vertices[c, k]


@njit(cache=True, nogil=True, error_model="numpy")
def _pack(bounds, offset, count, n_nodes, nodes, refs, root_box):
    """Turn the build's node list into inner nodes that hold their children's boxes.

    Returns the root's reference. A reference ``r >= 0`` names inner node ``r``; ``r < 0``
    is a leaf, ``~r = first << 3 | (count − 1)``. Boxes are padded here (see _BOX_PAD).
    """
    # Inner nodes keep the build's (depth-first) order.
    rank = np.full(n_nodes, -1, np.int64)
    n_inner = 0
    for m in range(n_nodes):
        if count[m] == 0 and offset[m] > 0:
            rank[m] = n_inner
            n_inner += 1
    # Unused slots (count −1, between the subtrees built in parallel) are skipped.
    for m in range(n_nodes):
        for k in range(3):
            lo, hi = bounds[m, k], bounds[m, 3 + k]
            if count[m] >= 0 and lo <= hi:
                pad = _BOX_PAD * ((hi - lo) + max(abs(lo), abs(hi)))
                bounds[m, k] = lo - pad
                bounds[m, 3 + k] = hi + pad
    for k in range(6):
        root_box[k] = bounds[0, k]
    for m in range(n_nodes):
        r = rank[m]
        if r < 0:
            continue
        for side in range(2):
            c = offset[m] + side
            for k in range(6):
                nodes[r, 6 * side + k] = bounds[c, k]
            if rank[c] >= 0:
                refs[r, 12 + side] = rank[c]
            else:
                refs[r, 12 + side] = ~((offset[c] << 3) | (count[c] - 1))
    if rank[0] >= 0:
        return 0
    return ~((offset[0] << 3) | (max(count[0], 1) - 1))


# --------------------------------------------------------------------------------------------------
# Traversal
#
# Two traversals share the node layout. Packets of _PACKET consecutive rays whose
# directions have the same signs on all three axes and the same dominant axis kz
# (so the same permutation in the watertight test) go through the tree together:
# every box and triangle test is a loop over the packet's lanes that LLVM turns
# into SIMD instructions (which is why these loops hold no branches, no builtin
# min/max and update only two arrays). Other packets trace ray by ray. Both run
# the same float32 operations, so a ray gets the same answer either way.


@njit(cache=True, nogil=True, error_model="numpy")
def _inv(x):
    """1/x, with ±inf replaced by ±FLT_MAX so that (plane − o)·(1/x) is never 0·inf = NaN."""
    r = _ONE / x
    if r > _BIG:
        return _BIG
    if r < -_BIG:
        return -_BIG
    return r


@njit(cache=True, nogil=True, error_model="numpy")
def _ray_frame(ox, oy, oz, dx, dy, dz):
    """The per-ray set-up of the watertight test: (kz, qx, qy, qz, sx, sy, sz).

    kz is the axis of the largest |d| (the first on ties), kx = kz + 1 and ky = kz + 2
    (mod 3); q = (o[kx], o[ky], o[kz]) is the origin with its axes permuted so, and
    (sx, sy, sz) = (d[kx]/d[kz], d[ky]/d[kz], 1/d[kz]) the shear.
    """
    ax, ay, az = abs(dx), abs(dy), abs(dz)
    if ax >= ay and ax >= az:
        return 0, oy, oz, ox, dy / dx, dz / dx, _ONE / dx
    if ay >= az:
        return 1, oz, ox, oy, dz / dy, dx / dy, _ONE / dy
    return 2, ox, oy, oz, dx / dz, dy / dz, _ONE / dz


@njit(cache=True, nogil=True, error_model="numpy")
def _edges64(tri, k, i, j, l, qx, qy, qz, sx, sy):
    """U, V, W of triangle k recomputed from the float32 sheared vertices in float64.

    The products of two float32 numbers are exact in float64, so the signs are exact;
    the sheared vertices are the same float32 operations as in the float32 test.
    """
    az = tri[k, l] - qz
    bz = tri[k, 3 + l] - qz
    cz = tri[k, 6 + l] - qz
    ax = np.float64((tri[k, i] - qx) - sx * az)
    ay = np.float64((tri[k, j] - qy) - sy * az)
    bx = np.float64((tri[k, 3 + i] - qx) - sx * bz)
    by = np.float64((tri[k, 3 + j] - qy) - sy * bz)
    cx = np.float64((tri[k, 6 + i] - qx) - sx * cz)
    cy = np.float64((tri[k, 6 + j] - qy) - sy * cz)
    return (np.float32(cx * by - cy * bx), np.float32(ax * cy - ay * cx), np.float32(bx * ay - by * ax))


@njit(cache=True, nogil=True, error_model="numpy")
def _has_zero_edge(tri, k, i, j, l, qx, qy, qz, sx, sy):
    """Whether one of triangle k's float32 edge functions is exactly 0 (as in _watertight)."""
    az = tri[k, l] - qz
    bz = tri[k, 3 + l] - qz
    cz = tri[k, 6 + l] - qz
    ax = (tri[k, i] - qx) - sx * az
    ay = (tri[k, j] - qy) - sy * az
    bx = (tri[k, 3 + i] - qx) - sx * bz
    by = (tri[k, 3 + j] - qy) - sy * bz
    cx = (tri[k, 6 + i] - qx) - sx * cz
    cy = (tri[k, 6 + j] - qy) - sy * cz
    return cx * by - cy * bx == _ZERO or ax * cy - ay * cx == _ZERO or bx * ay - by * ax == _ZERO


@njit(cache=True, nogil=True, error_model="numpy")
def _watertight(tri, k, i, j, l, qx, qy, qz, sx, sy, sz):
    """(u, v, w, det, tt) of the ray and triangle k; a hit where u, v, w share a sign and 0 < tt/det.

    i, j, l are the ray's kx, ky, kz; q and s come from _ray_frame. The same float32
    operations, in the same order, as the lanes of _trace_packet.
    """
    az = tri[k, l] - qz
    bz = tri[k, 3 + l] - qz
    cz = tri[k, 6 + l] - qz
    ax = (tri[k, i] - qx) - sx * az
    ay = (tri[k, j] - qy) - sy * az
    bx = (tri[k, 3 + i] - qx) - sx * bz
    by = (tri[k, 3 + j] - qy) - sy * bz
    cx = (tri[k, 6 + i] - qx) - sx * cz
    cy = (tri[k, 6 + j] - qy) - sy * cz
    u = cx * by - cy * bx
    v = ax * cy - ay * cx
    w = bx * ay - by * ax
    if u == _ZERO or v == _ZERO or w == _ZERO:
        u, v, w = _edges64(tri, k, i, j, l, qx, qy, qz, sx, sy)
    det = u + v + w
    tt = (u * az + v * bz + w * cz) * sz
    return u, v, w, det, tt


@njit(cache=True, nogil=True, error_model="numpy")
def _accept(u, v, w, t, best):
    """Whether u, v, w do not have opposite signs and 0 < t < best."""
    return (((u >= _ZERO) & (v >= _ZERO) & (w >= _ZERO)) | ((u <= _ZERO) & (v <= _ZERO) & (w <= _ZERO))) \
        & (t > _ZERO) & (t < best)


@njit(cache=True, nogil=True, error_model="numpy")
def _box_entry(root_box, ox, oy, oz, ix, iy, iz, best):
    """Entry distance of a ray into the root box, or inf if it misses it within (0, best)."""
    t0 = (root_box[0] - ox) * ix
    t1 = (root_box[3] - ox) * ix
    tn = _mn(t0, t1)
    tf = _mx(t0, t1)
    t0 = (root_box[1] - oy) * iy
    t1 = (root_box[4] - oy) * iy
    tn = _mx(tn, _mn(t0, t1))
    tf = _mn(tf, _mx(t0, t1))
    t0 = (root_box[2] - oz) * iz
    t1 = (root_box[5] - oz) * iz
    tn = _mx(_mx(tn, _mn(t0, t1)), _ZERO)
    tf = _mn(_mn(tf, _mx(t0, t1)), best)
    return tn if tn <= tf * _T_FAR_SCALE else _INF


@njit(cache=True, nogil=True, error_model="numpy")
def _trace_one(nodes, refs, tri, ref, ox, oy, oz, ix, iy, iz, kz, qx, qy, qz, sx, sy, sz, best, any_hit,
               stack_ref, stack_t):
    """One ray through the subtree ``ref`` (whose box the ray is known to enter).

    (kz, q, s) is the ray's frame from _ray_frame. Returns (t, k): the nearest hit
    before ``best`` and its triangle in leaf order, or (best, -1). With any_hit it
    returns at the first hit found.
    """
    # The slab planes a ray meets first: lo where the direction is positive. With
    # them fixed per ray the box test needs no min/max per axis.
    nx = 0 if ix >= 0 else 3
    ny = 1 if iy >= 0 else 4
    nz = 2 if iz >= 0 else 5
    fx, fy, fz = 3 - nx, 5 - ny, 7 - nz
    ti = (kz + 1) % 3
    tj = (kz + 2) % 3
    hit = -1
    sp = 0
    while True:
        go = False
        if ref >= 0:
            tn0 = _mx(_mx(_mx((nodes[ref, nx] - ox) * ix, (nodes[ref, ny] - oy) * iy),
                          (nodes[ref, nz] - oz) * iz), _ZERO)
            tf0 = _mn(_mn(_mn((nodes[ref, fx] - ox) * ix, (nodes[ref, fy] - oy) * iy),
                          (nodes[ref, fz] - oz) * iz), best)
            tn1 = _mx(_mx(_mx((nodes[ref, 6 + nx] - ox) * ix, (nodes[ref, 6 + ny] - oy) * iy),
                          (nodes[ref, 6 + nz] - oz) * iz), _ZERO)
            tf1 = _mn(_mn(_mn((nodes[ref, 6 + fx] - ox) * ix, (nodes[ref, 6 + fy] - oy) * iy),
                          (nodes[ref, 6 + fz] - oz) * iz), best)
            h0 = tn0 <= tf0 * _T_FAR_SCALE
            h1 = tn1 <= tf1 * _T_FAR_SCALE
            c0 = refs[ref, 12]
            c1 = refs[ref, 13]
            if h0 and h1:
                # Nearer child first: its hits shrink `best`, which may then cull
                # the farther one when it comes off the stack.
                if tn1 < tn0:
                    stack_ref[sp] = c0
                    stack_t[sp] = tn0
                    ref = c1
                else:
                    stack_ref[sp] = c1
                    stack_t[sp] = tn1
                    ref = c0
                sp += 1
                go = True
            elif h0:
                ref = c0
                go = True
            elif h1:
                ref = c1
                go = True
        else:
            code = ~ref
            first = code >> 3
            for k in range(first, first + (code & 7) + 1):
                u, v, w, det, tt = _watertight(tri, k, ti, tj, kz, qx, qy, qz, sx, sy, sz)
                t = tt / det
                if _accept(u, v, w, t, best):
                    best = t
                    hit = k
            if any_hit and hit >= 0:
                return best, hit
        if not go:
            # Pop the next subtree that can still hold a nearer hit.
            while sp > 0:
                sp -= 1
                if stack_t[sp] <= best * _T_FAR_SCALE:
                    ref = stack_ref[sp]
                    go = True
                    break
            if not go:
                return best, hit


@njit(cache=True, nogil=True, error_model="numpy")
def _trace_packet(nodes, refs, tri, ref, ox, oy, oz, ix, iy, iz, kz, qx, qy, qz, sx, sy, sz, best, hit,
                  any_hit, stack_ref, stack_t, e0, e1, zf):
    """A packet of rays with common direction signs and a common kz through the subtree ``ref``.

    Updates best (nearest t so far) and hit (leaf-order triangle) per lane; a lane
    with best < 0 takes no part. With any_hit a lane stops at its first hit. zf is
    scratch (one int32 per lane).
    """
    nx = 0 if ix[0] >= 0 else 3
    ny = 1 if iy[0] >= 0 else 4
    nz = 2 if iz[0] >= 0 else 5
    fx, fy, fz = 3 - nx, 5 - ny, 7 - nz
    ti = (kz + 1) % 3
    tj = (kz + 2) % 3
    sp = 0
    top = -_ONE
    for lane in range(_PACKET):
        top = _mx(top, best[lane])
    while True:
        go = False
        if ref >= 0:
            anx, any_, anz = nodes[ref, nx], nodes[ref, ny], nodes[ref, nz]
            afx, afy, afz = nodes[ref, fx], nodes[ref, fy], nodes[ref, fz]
            bnx, bny, bnz = nodes[ref, 6 + nx], nodes[ref, 6 + ny], nodes[ref, 6 + nz]
            bfx, bfy, bfz = nodes[ref, 6 + fx], nodes[ref, 6 + fy], nodes[ref, 6 + fz]
            for lane in range(_PACKET):
                x, y, z = ox[lane], oy[lane], oz[lane]
                gx, gy, gz = ix[lane], iy[lane], iz[lane]
                tn = _mx(_mx(_mx((anx - x) * gx, (any_ - y) * gy), (anz - z) * gz), _ZERO)
                tf = _mn(_mn(_mn((afx - x) * gx, (afy - y) * gy), (afz - z) * gz), best[lane])
                e0[lane] = tn if tn <= tf * _T_FAR_SCALE else _INF
                tn = _mx(_mx(_mx((bnx - x) * gx, (bny - y) * gy), (bnz - z) * gz), _ZERO)
                tf = _mn(_mn(_mn((bfx - x) * gx, (bfy - y) * gy), (bfz - z) * gz), best[lane])
                e1[lane] = tn if tn <= tf * _T_FAR_SCALE else _INF
            m0 = _INF
            m1 = _INF
            for lane in range(_PACKET):
                m0 = _mn(m0, e0[lane])
                m1 = _mn(m1, e1[lane])
            c0 = refs[ref, 12]
            c1 = refs[ref, 13]
            h0 = m0 < _INF
            h1 = m1 < _INF
            if h0 and h1:
                # Nearer child first, judged by the packet's earliest entry.
                if m1 < m0:
                    stack_ref[sp] = c0
                    stack_t[sp] = m0
                    ref = c1
                else:
                    stack_ref[sp] = c1
                    stack_t[sp] = m1
                    ref = c0
                sp += 1
                go = True
            elif h0:
                ref = c0
                go = True
            elif h1:
                ref = c1
                go = True
        else:
            code = ~ref
            first = code >> 3
            for k in range(first, first + (code & 7) + 1):
                # _watertight, written out so that the lane loop vectorises, with the vertices'
                # coordinates in the packet's (kx, ky, kz) order. Lanes with an edge function of
                # exactly 0 are rejected here (strict signs) and flagged in zf (by the product,
                # which may also flag an underflow: harmless), for the scalar test below with
                # its float64 fallback. A reduction inside the loop would keep LLVM from using
                # 8-lane vectors, hence the flags array. Signs by min/max: fewer compares.
                pax, pay, paz = tri[k, ti], tri[k, tj], tri[k, kz]
                pbx, pby, pbz = tri[k, 3 + ti], tri[k, 3 + tj], tri[k, 3 + kz]
                pcx, pcy, pcz = tri[k, 6 + ti], tri[k, 6 + tj], tri[k, 6 + kz]
                kk = np.int32(k)
                for lane in range(_PACKET):
                    x, y, z = qx[lane], qy[lane], qz[lane]
                    hx, hy, hz = sx[lane], sy[lane], sz[lane]
                    az = paz - z
                    bz = pbz - z
                    cz = pcz - z
                    ax = (pax - x) - hx * az
                    ay = (pay - y) - hy * az
                    bx = (pbx - x) - hx * bz
                    by = (pby - y) - hy * bz
                    cx = (pcx - x) - hx * cz
                    cy = (pcy - y) - hy * cz
                    u = cx * by - cy * bx
                    v = ax * cy - ay * cx
                    w = bx * ay - by * ax
                    det = u + v + w
                    t = ((u * az + v * bz + w * cz) * hz) / det
                    b = best[lane]
                    zf[lane] = np.int32(1) if u * v * w == _ZERO else np.int32(0)
                    ok = ((_mn(_mn(u, v), w) > _ZERO) | (_mx(_mx(u, v), w) < _ZERO)) & (t > _ZERO) & (t < b)
                    best[lane] = t if ok else b
                    hit[lane] = kk if ok else hit[lane]
                flagged = np.int32(0)
                for lane in range(_PACKET):
                    flagged |= zf[lane]
                if flagged != 0:
                    for lane in range(_PACKET):
                        x, y, z = qx[lane], qy[lane], qz[lane]
                        if _has_zero_edge(tri, k, ti, tj, kz, x, y, z, sx[lane], sy[lane]):
                            u, v, w, det, tt = _watertight(tri, k, ti, tj, kz, x, y, z, sx[lane], sy[lane],
                                                           sz[lane])
                            t = tt / det
                            if _accept(u, v, w, t, best[lane]):
                                best[lane] = t
                                hit[lane] = kk
            if any_hit:
                # A lane that has found a blocker is done: a negative best takes it out.
                for lane in range(_PACKET):
                    best[lane] = -_ONE if hit[lane] >= 0 else best[lane]
            top = -_ONE
            for lane in range(_PACKET):
                top = _mx(top, best[lane])
        if not go:
            while sp > 0:
                sp -= 1
                if stack_t[sp] <= top * _T_FAR_SCALE:
                    ref = stack_ref[sp]
                    go = True
                    break
            if not go:
                return


@njit(cache=True, nogil=True, parallel=True, error_model="numpy")
def _barycentrics_kernel(vertices, faces, prim, o, d, out):
    """Barycentrics (b1, b2) and t of each ray in its triangle ``prim``, Möller–Trumbore in float64."""
    o_step = 1 if o.shape[0] > 1 else 0
    for i in prange(d.shape[0]):
        f = faces[prim[i]]
        oi = i * o_step
        ax = np.float64(vertices[f[0], 0])
        ay = np.float64(vertices[f[0], 1])
        az = np.float64(vertices[f[0], 2])
        e1x, e1y, e1z = vertices[f[1], 0] - ax, vertices[f[1], 1] - ay, vertices[f[1], 2] - az
        e2x, e2y, e2z = vertices[f[2], 0] - ax, vertices[f[2], 1] - ay, vertices[f[2], 2] - az
        dx, dy, dz = np.float64(d[i, 0]), np.float64(d[i, 1]), np.float64(d[i, 2])
        tx, ty, tz = o[oi, 0] - ax, o[oi, 1] - ay, o[oi, 2] - az
        px, py, pz = dy * e2z - dz * e2y, dz * e2x - dx * e2z, dx * e2y - dy * e2x
        qx, qy, qz = ty * e1z - tz * e1y, tz * e1x - tx * e1z, tx * e1y - ty * e1x
        inv = 1.0 / (e1x * px + e1y * py + e1z * pz)
        out[i, 0] = (tx * px + ty * py + tz * pz) * inv
        out[i, 1] = (dx * qx + dy * qy + dz * qz) * inv
        out[i, 2] = (e2x * qx + e2y * qy + e2z * qz) * inv


@njit(cache=True, nogil=True, parallel=True, error_model="numpy")
def _trace_kernel(nodes, refs, root_box, root_ref, tri, prim, o, d, t_max, any_hit,
                  out_t, out_prim, out_b1, out_b2):
    """Nearest hit (any_hit False) or any hit (True) of every ray, by packets of _PACKET rays.

    ``o`` and ``t_max`` have one row per ray or a single row shared by all rays.
    Writes t (inf on a miss), the original face index (-1), b1 and b2 (0 on a miss).
    """
    n = d.shape[0]
    o_step = 1 if o.shape[0] > 1 else 0
    t_step = 1 if t_max.shape[0] > 1 else 0
    n_packets = (n + _PACKET - 1) // _PACKET
    n_items = (n_packets + _ITEM_PACKETS - 1) // _ITEM_PACKETS
    empty = tri.shape[0] == 0
    for item in prange(n_items):
        stack_ref = np.empty(_STACK, np.int32)
        stack_t = np.empty(_STACK, np.float32)
        lanes = np.empty((15, _PACKET), np.float32)
        ox, oy, oz = lanes[0], lanes[1], lanes[2]
        qx, qy, qz = lanes[3], lanes[4], lanes[5]
        ix, iy, iz = lanes[6], lanes[7], lanes[8]
        sx, sy, sz = lanes[9], lanes[10], lanes[11]
        best, e0, e1 = lanes[12], lanes[13], lanes[14]
        hit = np.empty(_PACKET, np.int32)
        kz = np.empty(_PACKET, np.int32)
        zf = np.empty(_PACKET, np.int32)
        for pk in range(item * _ITEM_PACKETS, min(n_packets, (item + 1) * _ITEM_PACKETS)):
            r0 = pk * _PACKET
            live = min(_PACKET, n - r0)
            coherent = True
            for lane in range(_PACKET):
                # Lanes past the last ray copy the first one and take no part (best < 0).
                r = r0 + lane if lane < live else r0
                ro = r * o_step
                x, y, z = o[ro, 0], o[ro, 1], o[ro, 2]
                ddx, ddy, ddz = d[r, 0], d[r, 1], d[r, 2]
                ox[lane], oy[lane], oz[lane] = x, y, z
                ix[lane], iy[lane], iz[lane] = _inv(ddx), _inv(ddy), _inv(ddz)
                kz[lane], qx[lane], qy[lane], qz[lane], sx[lane], sy[lane], sz[lane] = _ray_frame(
                    x, y, z, ddx, ddy, ddz)
                best[lane] = t_max[r * t_step] if lane < live else -_ONE
                hit[lane] = -1
                if (ix[lane] >= 0) != (ix[0] >= 0) or (iy[lane] >= 0) != (iy[0] >= 0) or \
                        (iz[lane] >= 0) != (iz[0] >= 0) or kz[lane] != kz[0]:
                    coherent = False
            if not empty:
                if coherent and live > 1:
                    enter = False
                    for lane in range(live):
                        if _box_entry(root_box, ox[lane], oy[lane], oz[lane], ix[lane], iy[lane], iz[lane],
                                      best[lane]) < _INF:
                            enter = True
                    if enter:
                        _trace_packet(nodes, refs, tri, root_ref, ox, oy, oz, ix, iy, iz, kz[0], qx, qy, qz,
                                      sx, sy, sz, best, hit, any_hit, stack_ref, stack_t, e0, e1, zf)
                else:
                    for lane in range(live):
                        if _box_entry(root_box, ox[lane], oy[lane], oz[lane], ix[lane], iy[lane], iz[lane],
                                      best[lane]) < _INF:
                            best[lane], hit[lane] = _trace_one(
                                nodes, refs, tri, root_ref, ox[lane], oy[lane], oz[lane], ix[lane], iy[lane],
                                iz[lane], kz[lane], qx[lane], qy[lane], qz[lane], sx[lane], sy[lane],
                                sz[lane], best[lane], any_hit, stack_ref, stack_t)
            for lane in range(live):
                r = r0 + lane
                k = hit[lane]
                if k >= 0 and any_hit:
                    # Shadow rays need only whether something is hit.
                    out_t[r] = _ZERO
                    out_prim[r] = prim[k]
                    out_b1[r] = _ZERO
                    out_b2[r] = _ZERO
                elif k >= 0:
                    # Recompute the winner's barycentrics (the SIMD loop keeps only t and k):
                    # the same operations on the same values give the same U, V, W and det.
                    # best already holds t = T / det, bit for bit.
                    c = kz[lane]
                    u, v, w, det, tt = _watertight(tri, k, (c + 1) % 3, (c + 2) % 3, c, qx[lane], qy[lane],
                                                   qz[lane], sx[lane], sy[lane], sz[lane])
                    b1 = v / det
                    b2 = w / det
                    if b1 + b2 > _ONE:
                        b2 = _ONE - b1
                    out_t[r] = best[lane]
                    out_prim[r] = prim[k]
                    out_b1[r] = b1
                    out_b2[r] = b2
                else:
                    out_t[r] = _INF
                    out_prim[r] = -1
                    out_b1[r] = _ZERO
                    out_b2[r] = _ZERO


# --------------------------------------------------------------------------------------------------
# Clearance: how far each ray passes from the boundaries of the triangles near it (label margins)
#
# For the label-aware comparison (phongref.native.margins, which derives the coefficients): every
# triangle whose box, widened by the ray's reach, meets the ray is measured in float64 in the plane
# perpendicular to the ray. Its signed clearance σ (in units of the rounding bound ρ of the edge that
# decides it: + inside, − outside), the ray parameter t of its plane and that t's rounding bound ρ_t.

# The coefficients' slots (phongref.native.margins.triangle_coefficients fills them).
_C_U, _C_T, _C_COS, _C_REACH, _C_RAY, _C_DONE = range(6)


@njit(cache=True, nogil=True, error_model="numpy")
def _segment_distance(px, py, qx, qy):
    """Distance from the 2-D origin to the segment from (px, py) to (qx, qy)."""
    ex, ey = qx - px, qy - py
    ll = ex * ex + ey * ey
    lam = 0.0
    if ll > 0.0:
        lam = -(px * ex + py * ey) / ll
        lam = 0.0 if lam < 0.0 else (1.0 if lam > 1.0 else lam)
    x, y = px + lam * ex, py + lam * ey
    return np.sqrt(x * x + y * y)


@njit(cache=True, nogil=True, error_model="numpy")
def _sheared_bound(v, i, kx, ky, kz, sx, sy, u, out):
    """The native test's sheared coordinates of vertex i (``v[i]`` = vertex − origin) and their rounding
    bounds, into ``out[i]`` = (x', y', δx', δy').

    ``x' = a[kx] − Sx·a[kz]``: the subtraction ``a`` (u·|a[kx]|), Sx, the
    product and ``a[kz]`` (3u·|Sx·a[kz]|), the outer subtraction (u·|x'|).
    """
    x = v[i, kx] - sx * v[i, kz]
    y = v[i, ky] - sy * v[i, kz]
    out[i, 0] = x
    out[i, 1] = y
    out[i, 2] = u * (abs(v[i, kx]) + 3.0 * abs(sx * v[i, kz]) + abs(x))
    out[i, 3] = u * (abs(v[i, ky]) + 3.0 * abs(sy * v[i, kz]) + abs(y))


@njit(cache=True, nogil=True, error_model="numpy")
def _native_edge_bound(sh, i, j, u):
    """Rounding bound of the native edge function ``Cx·By − Cy·Bx`` of sheared vertices i (B) and j (C)."""
    bx, by, dbx, dby = sh[i, 0], sh[i, 1], sh[i, 2], sh[i, 3]
    cx, cy, dcx, dcy = sh[j, 0], sh[j, 1], sh[j, 2], sh[j, 3]
    e = cx * by - cy * bx
    return (dcx * abs(by) + abs(cx) * dby + dcy * abs(bx) + abs(cy) * dbx
            + u * (abs(cx * by) + abs(cy * bx)) + u * abs(e))


@njit(cache=True, nogil=True, error_model="numpy")
def _cross_component(ax, ay, az, bx, by, bz, i, u):
    """Component i of ``a × b`` and its rounding bound, for float32 ``a``, ``b`` already rounded by
    u·|a|, u·|b| (two products and a subtraction: 3u·(|a_j·b_k| + |a_k·b_j|) + u·|result|)."""
    if i == 0:
        p, q = ay * bz, az * by
    elif i == 1:
        p, q = az * bx, ax * bz
    else:
        p, q = ax * by, ay * bx
    r = p - q
    return r, 3.0 * u * (abs(p) + abs(q)) + u * abs(r)


@njit(cache=True, nogil=True, error_model="numpy")
def _embree_bounds(v, d, u):
    """Rounding bounds of Embree's three edge tests (Möller–Trumbore, ``triangle_intersector_moeller.h``).

    ``C = v0 − o``, ``R = C × D``, ``U = R·e2`` (edge v0–v2), ``V = R·e1``
    (edge v0–v1) with ``e1 = v0 − v1``, ``e2 = v2 − v0``, and the third edge as
    ``U + V ≤ |Ng·D|``, ``Ng = e2 × e1``; ``v`` rows relative to the ray origin
    (D is Mitsuba's own ray: counting its rounding too only loosens the bound).
    Returns the bounds of U, V and ``|Ng·D| − U − V``: the edge functions
    of edges (v0, v2), (v0, v1), (v1, v2).
    """
    e1x, e1y, e1z = v[0, 0] - v[1, 0], v[0, 1] - v[1, 1], v[0, 2] - v[1, 2]
    e2x, e2y, e2z = v[2, 0] - v[0, 0], v[2, 1] - v[0, 1], v[2, 2] - v[0, 2]
    du = 0.0
    dv = 0.0
    dden = 0.0
    uu = 0.0
    vv = 0.0
    for i in range(3):
        r, dr = _cross_component(v[0, 0], v[0, 1], v[0, 2], d[0], d[1], d[2], i, u)
        ng, dng = _cross_component(e2x, e2y, e2z, e1x, e1y, e1z, i, u)
        e1 = e1x if i == 0 else (e1y if i == 1 else e1z)
        e2 = e2x if i == 0 else (e2y if i == 1 else e2z)
        du += dr * abs(e2) + abs(r) * u * abs(e2) + 3.0 * u * abs(r * e2)
        dv += dr * abs(e1) + abs(r) * u * abs(e1) + 3.0 * u * abs(r * e1)
        dden += dng * abs(d[i]) + 3.0 * u * abs(ng * d[i])
        uu += r * e2
        vv += r * e1
    return du, dv, du + dv + dden + u * abs(uu + vv)


@njit(cache=True, nogil=True, error_model="numpy")
def _clearance(tri, k, o, d, b1, b2, onorm, so, sd, coef, v, p, sh):
    """(σ, t, ρ_t) of triangle k (leaf order) and the ray o + t·d; b1, b2 span the plane ⟂ d.

    σ: the lateral clearance of the ray from the triangle's boundary (+ inside,
    − outside) over the rounding bound of the edge that decides it, the sum
    of the native watertight test's and Embree's (:func:`_native_edge_bound`,
    :func:`_embree_bounds`) and the rays' spread ``so + t·sd``. ``v`` (3, 3),
    ``p`` (3, 3) and ``sh`` (3, 4) are scratch.
    """
    u = coef[_C_U]
    for i in range(3):
        for a in range(3):
            v[i, a] = np.float64(tri[k, 3 * i + a]) - o[a]
    for i in range(3):  # projected on the plane ⟂ d (x, y) and the depth along d
        p[i, 0] = v[i, 0] * b1[0] + v[i, 1] * b1[1] + v[i, 2] * b1[2]
        p[i, 1] = v[i, 0] * b2[0] + v[i, 1] * b2[1] + v[i, 2] * b2[2]
        p[i, 2] = v[i, 0] * d[0] + v[i, 1] * d[1] + v[i, 2] * d[2]
    # The native ray frame: kz the axis of the largest |d|, the shear Sx, Sy.
    a0, a1, a2 = abs(d[0]), abs(d[1]), abs(d[2])
    kz = 0 if a0 >= a1 and a0 >= a2 else (1 if a1 >= a2 else 2)
    kx, ky = (kz + 1) % 3, (kz + 2) % 3
    sx, sy = d[kx] / d[kz], d[ky] / d[kz]
    for i in range(3):
        _sheared_bound(v, i, kx, ky, kz, sx, sy, u, sh)
    du, dv, dw = _embree_bounds(v, d, u)
    # Edge i runs from vertex i to i + 1. Its bound: the native one (a sheared area is the orthogonal
    # one over |d_kz|), Embree's (edges (0, 1), (1, 2), (2, 0) are its V, third, U), and the spread.
    total = 0.0
    for i in range(3):
        j = (i + 1) % 3
        total += p[i, 0] * p[j, 1] - p[i, 1] * p[j, 0]
    sgn = 1.0 if total >= 0.0 else -1.0
    inside = total != 0.0
    sigma_in = np.inf
    sigma_out = -np.inf
    for i in range(3):
        j = (i + 1) % 3
        e = sgn * (p[i, 0] * p[j, 1] - p[i, 1] * p[j, 0])
        ell = np.sqrt((p[j, 0] - p[i, 0]) ** 2 + (p[j, 1] - p[i, 1]) ** 2)
        embree = dv if i == 0 else (dw if i == 1 else du)
        native = _native_edge_bound(sh, i, j, u) * abs(d[kz])
        spread = so + max(p[i, 2], p[j, 2], 0.0) * sd
        rho = (native + embree) / ell + spread if ell > 0.0 else np.inf
        if e < 0.0:
            inside = False
        if ell > 0.0:
            sigma_in = min(sigma_in, e / ell / rho)
        sigma_out = max(sigma_out, -_segment_distance(p[i, 0], p[i, 1], p[j, 0], p[j, 1]) / rho)
    sigma = sigma_in if inside else sigma_out
    # The plane's ray parameter, and its rounding (both renderers), which grows as 1/cos at grazing.
    n0 = (v[1, 1] - v[0, 1]) * (v[2, 2] - v[0, 2]) - (v[1, 2] - v[0, 2]) * (v[2, 1] - v[0, 1])
    n1 = (v[1, 2] - v[0, 2]) * (v[2, 0] - v[0, 0]) - (v[1, 0] - v[0, 0]) * (v[2, 2] - v[0, 2])
    n2 = (v[1, 0] - v[0, 0]) * (v[2, 1] - v[0, 1]) - (v[1, 1] - v[0, 1]) * (v[2, 0] - v[0, 0])
    nn = np.sqrt(n0 * n0 + n1 * n1 + n2 * n2)
    nd = n0 * d[0] + n1 * d[1] + n2 * d[2]
    cos = abs(nd) / nn if nn > 0.0 else 0.0
    if cos > coef[_C_COS]:
        t = (n0 * v[0, 0] + n1 * v[0, 1] + n2 * v[0, 2]) / nd
    else:
        t = min(p[0, 2], p[1, 2], p[2, 2])
    cos = max(cos, coef[_C_COS])
    big_p = 0.0
    for a in range(9):
        big_p = max(big_p, abs(np.float64(tri[k, a])))
    rho_t = (coef[_C_T] * (onorm + abs(t) + big_p) + so + abs(t) * sd) / cos
    return sigma, t, rho_t


@njit(cache=True, nogil=True, error_model="numpy")
def _orthonormal(d, b1, b2):
    """Fill b1, b2 so that (b1, b2, d) is orthonormal (Duff et al. 2017), float64."""
    s = 1.0 if d[2] >= 0.0 else -1.0
    a = -1.0 / (s + d[2])
    b = d[0] * d[1] * a
    b1[0], b1[1], b1[2] = 1.0 + s * d[0] * d[0] * a, s * b, -s * d[0]
    b2[0], b2[1], b2[2] = b, s + d[1] * d[1] * a, -d[1]


@njit(cache=True, nogil=True, error_model="numpy")
def _box_meets(nodes, ref, side, o, d, reach, t_lo, t_hi):
    """Whether child ``side`` (0, 1) of inner node ``ref``, widened by ``reach``, meets o + t·d for some
    t_lo ≤ t ≤ t_hi (float64)."""
    tn, tf = t_lo, t_hi
    for a in range(3):
        lo = np.float64(nodes[ref, 6 * side + a]) - reach
        hi = np.float64(nodes[ref, 6 * side + 3 + a]) + reach
        if d[a] == 0.0:
            if o[a] < lo or o[a] > hi:
                return False
            continue
        t0 = (lo - o[a]) / d[a]
        t1 = (hi - o[a]) / d[a]
        tn = max(tn, min(t0, t1))
        tf = min(tf, max(t0, t1))
    return tn <= tf


@njit(cache=True, nogil=True, parallel=True, error_model="numpy")
def _clearance_kernel(nodes, refs, root_box, root_ref, tri, prim, o, d, so, sd, t_ref, rho_ref, ref_prim,
                      nearest, coef, out):
    """Each ray's margin against the triangles near it (see :meth:`BVH.clearance`)."""
    n = d.shape[0]
    o_step = 1 if o.shape[0] > 1 else 0
    extent = 0.0
    for a in range(6):
        extent = max(extent, abs(np.float64(root_box[a])))
    items = (n + 63) // 64
    for item in prange(items):
        stack = np.empty(_STACK, np.int32)
        oo = np.empty(3)
        dd = np.empty(3)
        b1 = np.empty(3)
        b2 = np.empty(3)
        scratch_v = np.empty((3, 3))
        scratch_p = np.empty((3, 3))
        scratch_s = np.empty((3, 4))
        for r in range(item * 64, min(n, (item + 1) * 64)):
            for a in range(3):
                oo[a] = o[r * o_step, a]
                dd[a] = d[r, a]
            length = np.sqrt(dd[0] * dd[0] + dd[1] * dd[1] + dd[2] * dd[2])
            for a in range(3):
                dd[a] /= length
            _orthonormal(dd, b1, b2)
            onorm = max(abs(oo[0]), abs(oo[1]), abs(oo[2]))
            # Beyond the mesh's box, or the far end of the interval the ray's decision reads.
            far = min(np.sqrt(3.0) * extent + np.sqrt(oo[0] ** 2 + oo[1] ** 2 + oo[2] ** 2), t_ref[r])
            reach = coef[_C_REACH] * (coef[_C_RAY] * (onorm + far + extent) + so[r] + far * sd[r])
            t_hi = far + reach + (coef[_C_REACH] * 2.0 * rho_ref[r] if nearest else 0.0)
            best = np.inf if nearest else -np.inf
            if tri.shape[0] == 0:
                out[r] = best
                continue
            sp = 0
            ref = root_ref
            while True:
                if ref >= 0:
                    h0 = _box_meets(nodes, ref, 0, oo, dd, reach, -reach, t_hi)
                    h1 = _box_meets(nodes, ref, 1, oo, dd, reach, -reach, t_hi)
                    c0 = refs[ref, 12]
                    c1 = refs[ref, 13]
                    if h0 and h1:
                        stack[sp] = c1
                        sp += 1
                        ref = c0
                        continue
                    if h0:
                        ref = c0
                        continue
                    if h1:
                        ref = c1
                        continue
                else:
                    code = ~ref
                    first = code >> 3
                    for k in range(first, first + (code & 7) + 1):
                        sigma, t, rho_t = _clearance(tri, k, oo, dd, b1, b2, onorm, so[r], sd[r], coef,
                                                     scratch_v, scratch_p, scratch_s)
                        v = min(sigma, t / rho_t)
                        if nearest:
                            if prim[k] != ref_prim[r]:
                                v = min(v, (t_ref[r] - t) / (rho_t + rho_ref[r]))
                            best = min(best, abs(v))
                        else:
                            best = max(best, min(v, (t_ref[r] - t) / rho_t))
                    # Decided: a blocker beyond reach, or a nearest margin too small to need refining.
                    if (not nearest and best >= coef[_C_REACH]) or (nearest and best <= coef[_C_DONE]):
                        sp = 0
                if sp == 0:
                    break
                sp -= 1
                ref = stack[sp]
            out[r] = best


# --------------------------------------------------------------------------------------------------
# Python API


@dataclass(frozen=True, eq=False)
class BVH:
    """A triangle BVH built by :func:`build_bvh`; arrays as described in the module docstring.

    Attributes
    ----------
    vertices : numpy.ndarray
        (V, 3) float32, the mesh's vertices as given.
    faces : numpy.ndarray
        (F, 3) int32, the mesh's faces as given (vertex indices).
    nodes : numpy.ndarray
        (M, 16) float32, one 64-byte row per inner node: the boxes of its two children
        (``[lo, hi]`` each, columns 0–5 and 6–11, slightly padded outwards) and, as int32
        bits in columns 12 and 13 (see :attr:`refs`), the children's references.
    root_box : numpy.ndarray
        (6,) float32 box of the whole mesh (padded like the others).
    root_ref : int
        Reference of the root: ``r >= 0`` is inner node r, ``r < 0`` a leaf with
        ``~r = first << 3 | (count − 1)``: triangles ``first … first + count − 1`` in leaf order.
    tri : numpy.ndarray
        (F, 9) float32 ``p0, p1, p2`` per triangle, in leaf order.
    prim : numpy.ndarray
        (F,) int32 original face index of each triangle in leaf order.
    """

    vertices: np.ndarray
    faces: np.ndarray
    nodes: np.ndarray
    root_box: np.ndarray
    root_ref: int
    tri: np.ndarray
    prim: np.ndarray

    @property
    def refs(self) -> np.ndarray:
        """(M, 16) int32 view of :attr:`nodes`; columns 12 and 13 are the children's references."""
        return self.nodes.view(np.int32)

    @property
    def n_nodes(self) -> int:
        """Number of inner nodes."""
        return int(self.nodes.shape[0])

    def leaves(self) -> np.ndarray:
        """(L, 2) int32 ``(first, count)`` of every leaf, in leaf order; for diagnostics and tests."""
        if self.n_triangles == 0:
            return np.zeros((0, 2), np.int32)
        codes = ~np.concatenate([[self.root_ref], self.refs[:, 12:14].ravel()]).astype(np.int64)
        codes = np.sort(codes[codes >= 0])
        return np.stack([codes >> 3, (codes & 7) + 1], axis=1).astype(np.int32)

    @property
    def n_triangles(self) -> int:
        """Number of triangles (faces), degenerate ones included."""
        return int(self.prim.shape[0])

    @property
    def nbytes(self) -> int:
        """Memory of the BVH's arrays and of the mesh arrays it holds, in bytes."""
        arrays = (self.vertices, self.faces, self.nodes, self.root_box, self.tri, self.prim)
        return sum(a.nbytes for a in arrays)

    def depth(self) -> int:
        """Depth of the tree (a single leaf has depth 1); for diagnostics and tests."""
        refs = self.refs
        deepest, todo = 0, [(self.root_ref, 1)]
        while todo:
            ref, level = todo.pop()
            deepest = max(deepest, level)
            if ref >= 0:
                todo += [(int(refs[ref, 12]), level + 1), (int(refs[ref, 13]), level + 1)]
        return deepest

    def intersect(self, o, d, t_max=np.inf) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Nearest hit of each ray.

        Parameters
        ----------
        o : array_like
            Ray origins, (N, 3), or (3,) for one origin shared by all rays.
        d : array_like
            Ray directions, (N, 3) or (3,); need not be unit vectors (t is in units of d).
        t_max : float or array_like, optional
            Hits need ``0 < t < t_max``; a scalar or one value per ray. Default: no limit.

        Returns
        -------
        t : numpy.ndarray
            (N,) float32 ray parameter of the nearest hit, ``inf`` where a ray hits nothing.
        prim : numpy.ndarray
            (N,) int32 face index of the hit, -1 on a miss.
        b1, b2 : numpy.ndarray
            (N,) float32 barycentrics of the hit, 0 on a miss: the hit point is
            ``(1 − b1 − b2)·p0 + b1·p1 + b2·p2`` of face ``prim`` (Mitsuba's ``prim_uv``).
        """
        o, d, t_max = _rays(o, d, t_max)
        n = d.shape[0]
        t = np.empty(n, np.float32)
        prim = np.empty(n, np.int32)
        b1 = np.empty(n, np.float32)
        b2 = np.empty(n, np.float32)
        self._trace(o, d, t_max, False, t, prim, b1, b2)
        return t, prim, b1, b2

    def barycentrics(self, o, d, prim) -> np.ndarray:
        """Barycentrics ``(b1, b2)`` of rays in given triangles, formed in float64, ``(N, 2)`` float32.

        :meth:`intersect`'s float32 watertight test decides which triangle a
        ray hits; its barycentrics lose up to ~6e-5 where a triangle projects
        small (its edge functions cancel). Interpolated shading needs them to
        the last float: this forms them again (Möller–Trumbore on the same
        float32 ray and vertices, in float64) and rounds once.

        Parameters
        ----------
        o, d
            As for :meth:`intersect`, one row per ray (or one shared origin).
        prim
            (N,) face index each ray is known to hit.
        """
        return exact_hits(self.vertices, self.faces, prim, o, d)[:, :2].astype(np.float32)


    def occluded(self, o, d, t_max=np.inf) -> np.ndarray:
        """Whether anything lies on each ray within ``0 < t < t_max`` (shadow rays).

        Parameters
        ----------
        o, d, t_max
            As for :meth:`intersect`; a shadow ray towards a light at ``o + d`` has
            ``t_max`` just below 1 (the caller chooses the margin).

        Returns
        -------
        numpy.ndarray
            (N,) bool, True where some triangle is hit in the interval. Stops at the
            first hit found, so it is cheaper than :meth:`intersect`.
        """
        o, d, t_max = _rays(o, d, t_max)
        n = d.shape[0]
        t = np.empty(n, np.float32)
        prim = np.empty(n, np.int32)
        b = np.empty(n, np.float32)
        self._trace(o, d, t_max, True, t, prim, b, b)
        return prim >= 0

    def clearance(self, o, d, spread_o, spread_d, t_ref, coef, rho_ref=None, ref_prim=None) -> np.ndarray:
        """How far each ray is, in rounding bounds, from changing what it hits of this mesh (float64 (N,)).

        For every triangle near the ray (its box widened by the ray's reach,
        ``coef[_C_REACH]`` rounding bounds) the float64 state ``v = min(σ, t/ρ_t, …)``:
        σ the clearance from its boundary (+ inside, − outside) over the
        rounding bound of the edge that decides it, t/ρ_t the margin of
        ``t > 0``. ``spread_o``, ``spread_d`` (N,) widen every bound by what the
        two renderers' rays may differ by (origin, unit direction).

        *Nearest hit* (``ref_prim`` given: the face this mesh's native hit
        is, -1 where the ray hit something else or nothing; ``t_ref`` its t,
        inf for none, ``rho_ref`` that t's rounding): the smallest ``|v|`` over
        the triangles, with ``(t_ref − t)/(ρ_t + rho_ref)`` (in front of the
        hit) joining v for all but the hit face. *Shadow ray* (``ref_prim``
        None, ``t_ref`` the ray's t_max): the largest v with ``(t_ref − t)/ρ_t``
        joining it; |that| is the margin of "blocked". ±inf where nothing is
        within reach. ``coef``: see :func:`phongref.native.margins.triangle_coefficients`.
        """
        o, d, _ = _rays(o, d, np.inf)
        n = d.shape[0]
        out = np.empty(n, np.float64)
        if n == 0:
            return out
        nearest = ref_prim is not None

        def per_ray(x, fill, dtype=np.float64):
            x = np.full(n, fill, dtype) if x is None else np.broadcast_to(np.asarray(x, dtype), (n,))
            return np.ascontiguousarray(x)

        with _lock:
            _clearance_kernel(self.nodes, self.refs, self.root_box, self.root_ref, self.tri, self.prim, o, d,
                              per_ray(spread_o, 0.0), per_ray(spread_d, 0.0), per_ray(t_ref, np.inf),
                              per_ray(rho_ref, 0.0), per_ray(ref_prim, -1, np.int32), nearest,
                              np.ascontiguousarray(coef, np.float64), out)
        return out

    def _trace(self, o, d, t_max, any_hit, t, prim, b1, b2) -> None:
        if d.shape[0] == 0:
            return
        with _lock:
            # Rays cost very different amounts (misses vs. grazing hits): hand out
            # chunks dynamically rather than one static block per thread.
            previous = numba.set_parallel_chunksize(4)
            try:
                _trace_kernel(self.nodes, self.refs, self.root_box, self.root_ref, self.tri, self.prim, o, d,
                              t_max, any_hit, t, prim, b1, b2)
            finally:
                numba.set_parallel_chunksize(previous)


def _rays(o, d, t_max) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Rays as the kernel takes them: C-contiguous float32, o and t_max of length 1 or N."""
    d = np.ascontiguousarray(d, dtype=np.float32)
    if d.ndim == 1:
        d = d.reshape(1, 3)
    o = np.ascontiguousarray(o, dtype=np.float32)
    if o.ndim == 1:
        o = o.reshape(1, 3)
    if d.ndim != 2 or d.shape[1] != 3 or o.ndim != 2 or o.shape[1] != 3:
        raise ValueError(f"ray origins and directions must be (N, 3) or (3,), got {o.shape} and {d.shape}")
    if o.shape[0] != d.shape[0] and o.shape[0] != 1:
        if d.shape[0] == 1:
            d = np.ascontiguousarray(np.broadcast_to(d, o.shape))
        else:
            raise ValueError(f"{o.shape[0]} ray origins for {d.shape[0]} directions")
    t_max = np.ascontiguousarray(t_max, dtype=np.float32).reshape(-1)
    if t_max.shape[0] not in (1, d.shape[0]):
        raise ValueError(f"{t_max.shape[0]} values of t_max for {d.shape[0]} rays")
    return o, d, t_max


def build_bvh(vertices, faces, *, nbins: int = 16, max_leaf: int = 8, cost_traversal: float = 4.0,
              cost_intersect: float = 1.0) -> BVH:
    """Build a BVH over a triangle mesh (binned SAH).

    Parameters
    ----------
    vertices : array_like
        (V, 3) vertex positions; converted to float32 (the precision of every ray test).
    faces : array_like
        (F, 3) integer vertex indices (int32 or int64), one row per triangle. Degenerate
        triangles are kept (see the module docstring for which of them rays can hit).
    nbins : int, optional
        SAH bins per axis and node (fewer for nodes of fewer triangles).
    max_leaf : int, optional
        Largest leaf (at most 8); the SAH may stop earlier.
    cost_traversal, cost_intersect : float, optional
        The SAH's relative costs of one node step and of one triangle test. A node step
        costs about four triangle tests here: the tests of a leaf's triangles run over
        16 rays at once from contiguous memory, while every step down the tree waits for
        a node to arrive from memory (measured on icospheres of 5 120 to 1 310 720
        triangles, 512² camera rays: 4 was the fastest of 1 to 4 at every size, 35 % faster
        than 1 at 1.3 M,
        and gives leaves of about 5.7 triangles and 70 bytes per triangle).

    Returns
    -------
    BVH

    Raises
    ------
    ValueError
        Wrong shapes, vertex indices out of range, or non-finite vertices that a face uses.
    """
    vertices = np.ascontiguousarray(vertices, dtype=np.float32)
    faces = np.asarray(faces)
    if vertices.ndim != 2 or vertices.shape[1] != 3:
        raise ValueError(f"vertices must be (V, 3), got {vertices.shape}")
    if faces.ndim != 2 or faces.shape[1] != 3 or (faces.size and not np.issubdtype(faces.dtype, np.integer)):
        raise ValueError(f"faces must be (F, 3) integers, got {faces.shape} {faces.dtype}")
    if faces.size and (faces.min() < 0 or faces.max() >= vertices.shape[0]):
        raise ValueError(f"faces index vertices outside 0..{vertices.shape[0] - 1}")
    if faces.shape[0] >= 2**28:
        raise ValueError("at most 2**28 triangles (a leaf reference packs first << 3 | count - 1 in int32)")
    if not (2 <= nbins <= 256) or not (1 <= max_leaf <= 8):
        raise ValueError("nbins must be in 2..256 and max_leaf in 1..8")
    faces = np.ascontiguousarray(faces, dtype=np.int32)
    if faces.size and not np.isfinite(vertices).all() and not np.isfinite(vertices[faces.ravel()]).all():
        raise ValueError("vertices used by faces must be finite")

    n = faces.shape[0]
    ri = np.empty((n, 8), np.int32)
    rf = ri.view(np.float32)
    if n:
        _init_refs(vertices, faces, ri, rf)
    bounds, offset, count, n_nodes = _build(rf, ri, int(nbins), int(max_leaf), float(cost_traversal),
                                            float(cost_intersect))
    n_inner = int(np.count_nonzero(count[:n_nodes] == 0)) if n else 0
    nodes = _aligned_rows(n_inner, 16)
    root_box = np.empty(6, np.float32)
    root_ref = int(_pack(bounds, offset, count, n_nodes, nodes, nodes.view(np.int32), root_box))
    del bounds, offset, count, rf
    tri = np.empty((n, 9), np.float32)
    prim = np.empty(n, np.int32)
    _gather_triangles(vertices, faces, ri, tri, prim)
    return BVH(vertices=vertices, faces=faces, nodes=nodes, root_box=root_box, root_ref=root_ref, tri=tri,
               prim=prim)


def _build(rf, ri, nbins, max_leaf, cost_traversal, cost_intersect):
    """Binned SAH build over the reference rows; (bounds, offset, count, slots used).

    The top of the tree, every node of more than ``defer_min`` triangles, is built
    serially; the subtrees below it are built in parallel (_build_deferred). A slot
    left unused has count −1.
    """
    n = rf.shape[0]
    box = np.empty(6, np.float32)
    cbox = np.empty(6, np.float32)
    _range_bounds(rf, 0, n, box, cbox)
    defer_min = max(n // _PAR_TASKS, _PAR_MIN_TRIANGLES)
    # Serial nodes have more than n / _PAR_TASKS triangles each, so at most _PAR_TASKS
    # of them per level, on at most _MAX_DEPTH levels, each adding two slots and
    # deferring at most two subtrees; the subtrees take at most 2·n slots together.
    top = 2 * _PAR_TASKS * _MAX_DEPTH + 1
    bounds = np.empty((top + 2 * n, 6), np.float32)
    offset = np.zeros(top + 2 * n, np.int32)
    count = np.full(top + 2 * n, -1, np.int32)
    bounds[0] = box
    if n == 0:
        count[0] = 0
        return bounds, offset, count, 1
    d_node = np.empty(top, np.int64)
    d_start = np.empty(top, np.int64)
    d_end = np.empty(top, np.int64)
    d_depth = np.empty(top, np.int64)
    d_cbox = np.empty((top, 6), np.float32)
    next_node, n_deferred = _build_subtree(rf, ri, 0, 0, n, 0, cbox, bounds, offset, count, 1, nbins,
                                           max_leaf, cost_traversal, cost_intersect,
                                           defer_min if n > defer_min else 0, d_node, d_start, d_end, d_depth,
                                           d_cbox)
    if n_deferred:
        # Subtree j of n_j triangles needs at most 2·n_j − 2 slots: give each its own
        # range, so that they can be built at the same time. _build_subtree releases the
        # GIL, so plain threads run them in parallel (and need no second, parallel
        # compilation of the builder).
        sizes = d_end[:n_deferred] - d_start[:n_deferred]
        order = np.argsort(-sizes, kind="stable")    # largest first: the small ones fill in
        base = next_node + np.concatenate([[0], np.cumsum(2 * sizes[order])[:-1]])
        next_node += int(2 * sizes.sum())

        def work(jj: int) -> None:
            j = order[jj]
            _build_subtree(rf, ri, d_node[j], d_start[j], d_end[j], d_depth[j], d_cbox[j], bounds, offset,
                           count, base[jj], nbins, max_leaf, cost_traversal, cost_intersect, 0, d_node,
                           d_start, d_end, d_depth, d_cbox)

        with ThreadPoolExecutor(max_workers=max(1, numba.get_num_threads())) as pool:
            list(pool.map(work, range(n_deferred)))
    return bounds, offset, count, next_node


def _aligned_rows(rows: int, cols: int) -> np.ndarray:
    """A (rows, cols) float32 array whose rows start on 64-byte boundaries (one cache line per node)."""
    raw = np.zeros(rows * cols + 16, np.float32)
    skip = (-raw.ctypes.data % 64) // 4
    return raw[skip:skip + rows * cols].reshape(rows, cols)


def exact_hits(vertices, faces, prim, o, d) -> np.ndarray:
    """``(b1, b2, t)`` of rays ``o + t·d`` in triangles ``prim`` they are known to hit, float64 ``(N, 3)``.

    Möller–Trumbore in float64 on the float32 rays and vertices (see
    :meth:`BVH.barycentrics`); the scanline rasterizer's perspective mode
    forms its hits the same way.
    """
    o, d, _ = _rays(o, d, np.inf)
    out = np.empty((d.shape[0], 3), np.float64)
    if d.shape[0]:
        _barycentrics_kernel(np.ascontiguousarray(vertices, np.float32),
                             np.ascontiguousarray(faces, np.int32), np.ascontiguousarray(prim, np.int32),
                             o.astype(np.float64), d, out)
    return out
