"""numba kernels for the native renderer's hot loops: camera rays, nearest hits, light and shadow rays, film.

Each kernel computes **the same float32 operations, in the same order**, as
the numpy code it accelerates, which stays the reference implementation (and
the path for small renders, small batches, float64 rays and meshes' own hit
records; :func:`phongref.native.shapes.kernels_pay` decides):

==========================  ================================================
kernel                      numpy reference
==========================  ================================================
:func:`camera_directions`   :func:`~phongref.native.camera.primary_rays`
:func:`nearest_analytic`    :func:`~phongref.native.shapes.intersect_sphere`,
                            :func:`~phongref.native.shapes.intersect_rectangle`
                            and the loop of ``Geometry.nearest``
:func:`analytic_hits`       the hit record of ``Geometry.trace`` (no meshes)
                            and ``Hits.n``
:func:`light_vectors`       :func:`~phongref.native.lights.light_vectors`
:func:`shadow_rays`         :func:`~phongref.native.lights.shadow_origins` and
                            the ray of :func:`~phongref.native.lights.shadowed`
:func:`occluded_analytic`   ``Geometry.occluded`` over spheres and rectangles
:func:`film_tile`           the background fill and
                            :func:`~phongref.native.pipeline.filter_tile`
==========================  ================================================

so their results are bit-identical (``tests/test_native_kernels.py`` checks
it). What that takes: every constant is a float32 (a Python float or int in
an expression would promote it to float64), sums are written in numpy's
left-to-right order, nothing is fused (numba does not contract ``a·b + c``
into an FMA without ``fastmath``), and square roots are float32 (``math.sqrt``
of a float32 is one). The models themselves (:mod:`phongref.models`: the
attenuation, diffuse and specular terms, the power) stay numpy.

Why: a tile of 64k samples is ~100 numpy calls, each a pass over memory
(the tile's arrays do not fit in cache, so every pass streams); one kernel
replaces a dozen passes by one, without temporaries. Loops run over rays
with loop-invariant scalars and no branches that LLVM cannot turn into
selects, so that they vectorise. They release the GIL (``nogil``) and are
serial: the parallelism is the pipeline's tiles'. ``cache=True`` compiles
them once per install (``benchmarks/bench_render.py`` measures it); helpers
are ``inline="always"``, so only the kernels themselves are cached and
loaded.

Layout: 3-vectors are ``(3, N)`` float32 C-contiguous (the memory behind the
``(N, 3)`` views the renderer passes around); an origin shared by every ray
is ``(3, 1)``. Objects are described by ``kinds`` (``SPHERE``, ``RECTANGLE``
or ``SKIP`` for a mesh, which the BVH handles) and a ``(K, 12)`` float32
``params`` row each: a sphere's centre and radius, a rectangle's ``to_local``
rows 0–2 (float32, as :func:`~phongref.native.shapes.intersect_rectangle`
rounds them).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

__all__ = ["SPHERE", "RECTANGLE", "SKIP", "camera_directions", "nearest_analytic", "analytic_hits",
           "shadow_rays", "occluded_analytic", "film_tile", "light_vectors"]

SPHERE, RECTANGLE, SKIP = 0, 1, -1

_ZERO = np.float32(0)
_ONE = np.float32(1)
_MINUS_ONE = np.float32(-1)
_INF = np.float32(np.inf)
_TINY = np.float32(1e-12)  # lights.shadowed's guard against a light on the surface


@njit(inline="always", error_model="numpy")
def _sphere_t(fx, fy, fz, dx, dy, dz, r2):
    """``intersect_sphere`` for one ray, with ``f = o − centre`` and ``r2 = radius²`` (inf on a miss)."""
    b = -(fx * dx + fy * dy + fz * dz)
    lx = fx + dx * b
    ly = fy + dy * b
    lz = fz + dz * b
    disc = r2 - (lx * lx + ly * ly + lz * lz)
    q = b + math.copysign(math.sqrt(max(disc, _ZERO)), b)
    c = (fx * fx + fy * fy + fz * fz) - r2
    t0 = c / q
    # np.minimum / np.maximum, NaN aside (a NaN t0, from 0/0, is a miss there too: both become NaN).
    near = t0 if t0 < q else q
    far = q if t0 < q else t0
    t = near if near > _ZERO else far
    return t if (disc >= _ZERO) & (t > _ZERO) & (t0 == t0) else _INF


@njit(inline="always", error_model="numpy")
def _rect_t(m, lxo, lyo, lzo, dx, dy, dz):
    """``intersect_rectangle`` for one ray: ``(t or inf, x, y)``.

    ``m`` holds the 12 float32 entries of ``to_local``'s rows 0–2 as a tuple
    (loop-invariant scalars, so that the loop over rays vectorises), ``l·o``
    the origin's local coordinates.
    """
    lzd = m[8] * dx + m[9] * dy + m[10] * dz
    t = -lzo / lzd
    x = lxo + t * (m[0] * dx + m[1] * dy + m[2] * dz)
    y = lyo + t * (m[4] * dx + m[5] * dy + m[6] * dz)
    hit = (t > _ZERO) & (abs(x) <= _ONE) & (abs(y) <= _ONE)
    return (t if hit else _INF), x, y


@njit(inline="always", error_model="numpy")
def _rect_origin(m, ox, oy, oz):
    """The origin's local (x, y, z) in the rectangle's frame (``local(row, o, True)``)."""
    return (m[0] * ox + m[1] * oy + m[2] * oz + m[3], m[4] * ox + m[5] * oy + m[6] * oz + m[7],
            m[8] * ox + m[9] * oy + m[10] * oz + m[11])


@njit(inline="always", error_model="numpy")
def _row(p):
    """An object's 12 float32 parameters as a tuple of scalars."""
    return (p[0], p[1], p[2], p[3], p[4], p[5], p[6], p[7], p[8], p[9], p[10], p[11])


@njit(cache=True, nogil=True, error_model="numpy")
def camera_directions(fwd, left, up, x, y, out):
    """Unit camera ray directions: ``normalize(fwd + x·left + y·up)`` into ``out``.

    ``fwd, left, up`` ``(3,)`` float32; ``x`` ``(k, C)`` and ``y`` ``(k, R)``
    float32 image-plane coordinates; ``out`` ``(3, k, k, R, C)`` float32,
    ordered (sub-row b, sub-column a, row, column) like ``primary_rays``.
    """
    k, cols = x.shape
    rows = y.shape[1]
    f0, f1, f2 = fwd[0], fwd[1], fwd[2]
    l0, l1, l2 = left[0], left[1], left[2]
    for b in range(k):
        for a in range(k):
            for i in range(rows):
                yy = y[b, i]
                uy0, uy1, uy2 = yy * up[0], yy * up[1], yy * up[2]
                for j in range(cols):
                    xx = x[a, j]
                    d0 = (f0 + xx * l0) + uy0
                    d1 = (f1 + xx * l1) + uy1
                    d2 = (f2 + xx * l2) + uy2
                    norm = math.sqrt(d0 * d0 + d1 * d1 + d2 * d2)
                    out[0, b, a, i, j] = d0 / norm
                    out[1, b, a, i, j] = d1 / norm
                    out[2, b, a, i, j] = d2 / norm


@njit(cache=True, nogil=True, error_model="numpy")
def nearest_analytic(o, d, kinds, params, t, which, xy):
    """The nearest hit of each ray over the spheres and rectangles, in object order.

    ``t`` (inf) and ``which`` (-1), ``(N,)``, are updated in place: object k
    takes a ray where its distance is strictly smaller (``Geometry.nearest``:
    ties go to the lower index). ``xy`` ``(2, N)`` receives the winning
    rectangle's local (x, y) (for uv), or is ``(2, 0)`` when not wanted.
    """
    n = d.shape[1]
    shared = o.shape[1] == 1
    want_xy = xy.shape[1] == n
    # One pass over the rays per object, with loop-invariant scalars, so that LLVM vectorises it.
    for k in range(kinds.shape[0]):
        m = _row(params[k])
        if kinds[k] == SPHERE:
            r2 = m[3] * m[3]
            if shared:
                fx, fy, fz = o[0, 0] - m[0], o[1, 0] - m[1], o[2, 0] - m[2]
                for i in range(n):
                    ti = _sphere_t(fx, fy, fz, d[0, i], d[1, i], d[2, i], r2)
                    if ti < t[i]:
                        t[i] = ti
                        which[i] = k
            else:
                for i in range(n):
                    fx, fy, fz = o[0, i] - m[0], o[1, i] - m[1], o[2, i] - m[2]
                    ti = _sphere_t(fx, fy, fz, d[0, i], d[1, i], d[2, i], r2)
                    if ti < t[i]:
                        t[i] = ti
                        which[i] = k
        elif kinds[k] == RECTANGLE:
            lxo, lyo, lzo = _rect_origin(m, o[0, 0], o[1, 0], o[2, 0])
            if shared and not want_xy:  # camera rays: the loop that vectorises
                for i in range(n):
                    ti = _rect_t(m, lxo, lyo, lzo, d[0, i], d[1, i], d[2, i])[0]
                    if ti < t[i]:
                        t[i] = ti
                        which[i] = k
                continue
            for i in range(n):
                if not shared:
                    lxo, lyo, lzo = _rect_origin(m, o[0, i], o[1, i], o[2, i])
                ti, x, y = _rect_t(m, lxo, lyo, lzo, d[0, i], d[1, i], d[2, i])
                if ti < t[i]:
                    t[i] = ti
                    which[i] = k
                    if want_xy:
                        xy[0, i] = x
                        xy[1, i] = y


@njit(cache=True, nogil=True, error_model="numpy")
def analytic_hits(o, d, t, which, idx, kinds, params, normals, renormalise, materials):
    """The hit record of ``Geometry.trace`` for the rays ``idx`` that hit a sphere or rectangle.

    Returns, for those rays, ``p = o + d·t``, the unit normal ``n`` (a
    sphere's ``p − centre``, a rectangle's ``normals[k]``; all renormalised
    when ``renormalise``, as ``trace`` does in a scene with a sphere),
    ``v = −d``, the normal turned to the viewer (``Hits.n``: ``−n`` where
    ``n·v < 0``) (``(3, M)`` each), ``front = n·d ≤ 0``, and their ``t``,
    object and ``materials[object]`` ``(M,)``. ``t``, ``which`` are per ray
    (``(N,)``); ``idx`` lists the rays that hit.
    """
    count = idx.shape[0]
    shared = o.shape[1] == 1
    p = np.empty((3, count), np.float32)
    nrm = np.empty((3, count), np.float32)
    v = np.empty((3, count), np.float32)
    facing = np.empty((3, count), np.float32)
    front = np.empty(count, np.bool_)
    obj = np.empty(count, np.int32)
    tc = np.empty(count, np.float32)
    ox, oy, oz = o[0, 0], o[1, 0], o[2, 0]
    if shared and count == d.shape[1]:  # every ray hit: idx[h] = h, a loop that vectorises
        for h in range(count):
            ti = t[h]
            dx, dy, dz = d[0, h], d[1, h], d[2, h]
            p[0, h], p[1, h], p[2, h] = ox + dx * ti, oy + dy * ti, oz + dz * ti
            v[0, h], v[1, h], v[2, h] = -dx, -dy, -dz
            obj[h], tc[h] = which[h], ti
    else:
        # Gather the hits (a scalar loop), and their normals with them. trace sums each object's
        # masked normal into zeros: 0 + x (which turns −0 into +0).
        for h in range(count):
            i = idx[h]
            if not shared:
                ox, oy, oz = o[0, i], o[1, i], o[2, i]
            ti = t[i]
            dx, dy, dz = d[0, i], d[1, i], d[2, i]
            px, py, pz = ox + dx * ti, oy + dy * ti, oz + dz * ti
            p[0, h], p[1, h], p[2, h] = px, py, pz
            v[0, h], v[1, h], v[2, h] = -dx, -dy, -dz
            k = which[i]
            obj[h], tc[h] = k, ti
            if kinds[k] == SPHERE:
                nrm[0, h] = _ZERO + (px - params[k, 0])
                nrm[1, h] = _ZERO + (py - params[k, 1])
                nrm[2, h] = _ZERO + (pz - params[k, 2])
            else:
                nrm[0, h] = _ZERO + normals[k, 0]
                nrm[1, h] = _ZERO + normals[k, 1]
                nrm[2, h] = _ZERO + normals[k, 2]
    # Every ray hit: the normals one object at a time (dense, branch-free passes vectorise).
    for k in range(kinds.shape[0] if shared and count == d.shape[1] else 0):
        if kinds[k] == SPHERE:
            cx, cy, cz = params[k, 0], params[k, 1], params[k, 2]
            for h in range(count):
                mine = obj[h] == k
                nrm[0, h] = (_ZERO + (p[0, h] - cx)) if mine else nrm[0, h]
                nrm[1, h] = (_ZERO + (p[1, h] - cy)) if mine else nrm[1, h]
                nrm[2, h] = (_ZERO + (p[2, h] - cz)) if mine else nrm[2, h]
        elif kinds[k] == RECTANGLE:
            gx, gy, gz = _ZERO + normals[k, 0], _ZERO + normals[k, 1], _ZERO + normals[k, 2]
            for h in range(count):
                mine = obj[h] == k
                nrm[0, h] = gx if mine else nrm[0, h]
                nrm[1, h] = gy if mine else nrm[1, h]
                nrm[2, h] = gz if mine else nrm[2, h]
    for h in range(count):
        nx, ny, nz = nrm[0, h], nrm[1, h], nrm[2, h]
        if renormalise:
            inv = _ONE / math.sqrt(nx * nx + ny * ny + nz * nz)
            nx, ny, nz = nx * inv, ny * inv, nz * inv
            nrm[0, h], nrm[1, h], nrm[2, h] = nx, ny, nz
        vx, vy, vz = v[0, h], v[1, h], v[2, h]
        # d = −v exactly (negation is exact).
        front[h] = nx * -vx + ny * -vy + nz * -vz <= _ZERO
        s = _MINUS_ONE if nx * vx + ny * vy + nz * vz < _ZERO else _ONE
        facing[0, h], facing[1, h], facing[2, h] = nx * s, ny * s, nz * s
    material = np.empty(count, materials.dtype)
    for h in range(count):
        material[h] = materials[obj[h]]
    return p, nrm, v, facing, front, tc, obj, material


@njit(inline="always", error_model="numpy")
def _shadow_origin(P, ng, i, tx, ty, tz, origin):
    """Shadow ray i's origin (see :func:`shadow_rays`), off to the side of ``(tx, ty, tz)``."""
    eps = np.float32(2.0**-24 * 1500)  # lights.RAY_EPSILON
    px, py, pz = P[0, i], P[1, i], P[2, i]
    gx, gy, gz = ng[0, i], ng[1, i], ng[2, i]
    largest = max(max(abs(px), abs(py)), abs(pz))
    side = _MINUS_ONE if gx * tx + gy * ty + gz * tz < _ZERO else _ONE
    s = (_ONE + largest) * eps * side
    origin[0, i], origin[1, i], origin[2, i] = px + gx * s, py + gy * s, pz + gz * s


@njit(cache=True, nogil=True, error_model="numpy")
def shadow_rays(P, ng, towards, light, point, t_scale):
    """Shadow rays leaving hits ``P`` (``(3, N)``) towards a light: ``(origin, direction, t_max)``.

    The origin is :func:`~phongref.native.lights.shadow_origins`' (off the
    surface along ±``ng`` by ``(1 + max|p|)·RayEpsilon``, to the side of
    ``towards``, ``(3, N)`` or ``(3, 1)``). For a point light (``point``) at
    ``light`` the direction runs from that origin to it and ``t_max`` is the
    distance times ``t_scale`` (1 − ShadowEpsilon), as in
    :func:`~phongref.native.lights.shadowed`; for a directional light
    ``light`` is the unit direction to it and ``t_max`` is inf.
    """
    n = P.shape[1]
    origin = np.empty((3, n), np.float32)
    direction = np.empty((3, n), np.float32)
    t_max = np.empty(n, np.float32)
    # A loop per case, each free of branches, so that each vectorises.
    if towards.shape[1] == 1:
        tx, ty, tz = towards[0, 0], towards[1, 0], towards[2, 0]
        for i in range(n):
            _shadow_origin(P, ng, i, tx, ty, tz, origin)
    else:
        for i in range(n):
            _shadow_origin(P, ng, i, towards[0, i], towards[1, i], towards[2, i], origin)
    l0, l1, l2 = light[0], light[1], light[2]
    if point:
        for i in range(n):
            lx, ly, lz = l0 - origin[0, i], l1 - origin[1, i], l2 - origin[2, i]
            dist = math.sqrt(lx * lx + ly * ly + lz * lz)
            guard = max(dist, _TINY)
            direction[0, i], direction[1, i], direction[2, i] = lx / guard, ly / guard, lz / guard
            t_max[i] = dist * t_scale
    else:
        for i in range(n):
            direction[0, i], direction[1, i], direction[2, i] = l0, l1, l2
            t_max[i] = _INF
    return origin, direction, t_max


@njit(cache=True, nogil=True, error_model="numpy")
def occluded_analytic(o, d, t_max, start, kinds, params, blocked):
    """Whether a sphere or rectangle lies on each ray before ``t_max``, or'ed into ``blocked``.

    ``o``, ``d`` ``(3, N)``, ``t_max`` ``(N,)``; ``start`` ``(N,)`` the
    object each ray leaves, or ``(0,)``. As ``Geometry.occluded``: a ray
    leaving a rectangle, or leaving a sphere outwards, skips that object, but
    only where such rays are more than a quarter of the batch (below that the
    numpy version traces them all).
    """
    n = d.shape[1]
    has_start = start.shape[0] == n
    for k in range(kinds.shape[0]):
        kind = kinds[k]
        if kind == SKIP:
            continue
        m = _row(params[k])
        skip_own = False
        if has_start:
            own = 0
            for i in range(n):
                own += _is_own(o, d, start, kind, m, k, i)
            skip_own = own / n > 0.25
        r2 = m[3] * m[3]
        # Every ray is tested, branch-free (a blocked ray stays blocked), so that the loop vectorises.
        for i in range(n):
            ox, oy, oz = o[0, i], o[1, i], o[2, i]
            dx, dy, dz = d[0, i], d[1, i], d[2, i]
            if kind == SPHERE:
                ti = _sphere_t(ox - m[0], oy - m[1], oz - m[2], dx, dy, dz, r2)
            else:
                lxo, lyo, lzo = _rect_origin(m, ox, oy, oz)
                ti = _rect_t(m, lxo, lyo, lzo, dx, dy, dz)[0]
            tested = not (skip_own and _is_own(o, d, start, kind, m, k, i))
            blocked[i] = blocked[i] | (tested & (ti < t_max[i]))


@njit(inline="always", error_model="numpy")
def _is_own(o, d, start, kind, m, k, i):
    """Whether ray i leaves object k on the side it cannot meet it again (``Geometry.occluded``'s ``own``)."""
    fx, fy, fz = o[0, i] - m[0], o[1, i] - m[1], o[2, i] - m[2]
    outwards = fx * d[0, i] + fy * d[1, i] + fz * d[2, i] >= _ZERO
    return (start[i] == k) & ((kind != SPHERE) | outwards)


@njit(cache=True, nogil=True, error_model="numpy")
def film_tile(shaded, idx, count, background, k, scale, out):
    """A tile's pixels from the radiance of its hits: ``pipeline.filter_tile`` of the tile's samples.

    ``shaded`` ``(3, M)``: the radiance of the samples ``idx`` (ascending, in
    camera order) of the tile's ``count = k²·R·C``; the others take
    ``background`` ``(3,)``. Each pixel gets the float32 sum of its k²
    strata in stratum order (as numpy's ``sum(axis=1)``, from +0), times
    ``scale`` (1/k²), written into ``out`` ``(R, C, 3)`` (a view of the image).
    """
    rows, cols = out.shape[0], out.shape[1]
    pixels = rows * cols
    strata = k * k
    m = idx.shape[0]
    # Stratum j's samples are the slab [j·pixels, (j + 1)·pixels); next[j] walks its hits in order.
    nxt = np.searchsorted(idx, np.arange(strata) * pixels)
    b0, b1, b2 = background[0], background[1], background[2]
    for i in range(rows):
        for c in range(cols):
            q = i * cols + c
            a0, a1, a2 = _ZERO, _ZERO, _ZERO
            for j in range(strata):
                h = nxt[j]
                if h < m and idx[h] == j * pixels + q:
                    a0 += shaded[0, h]
                    a1 += shaded[1, h]
                    a2 += shaded[2, h]
                    nxt[j] = h + 1
                else:
                    a0 += b0
                    a1 += b1
                    a2 += b2
            out[i, c, 0] = a0 * scale
            out[i, c, 1] = a1 * scale
            out[i, c, 2] = a2 * scale


@njit(cache=True, nogil=True, error_model="numpy")
def light_vectors(P, N, V, light, point):
    """``lights.light_vectors`` in one pass: ``(L, dist, N·L, L·V)`` of hits ``P``, ``N``, ``V`` (``(3, M)``).

    For a point light at ``light`` L is ``(3, M)`` (``(P_light − P)/max(d, 1e-12)``)
    and ``dist`` ``(M,)`` the held distance; for a directional light ``light``
    is L itself and both are empty.
    """
    n = P.shape[1]
    N_dot_L = np.empty(n, np.float32)
    L_dot_V = np.empty(n, np.float32)
    l0, l1, l2 = light[0], light[1], light[2]
    if point:
        L = np.empty((3, n), np.float32)
        dist = np.empty(n, np.float32)
        for i in range(n):
            tx, ty, tz = l0 - P[0, i], l1 - P[1, i], l2 - P[2, i]
            d = max(math.sqrt(tx * tx + ty * ty + tz * tz), _TINY)
            lx, ly, lz = tx / d, ty / d, tz / d
            L[0, i], L[1, i], L[2, i] = lx, ly, lz
            dist[i] = d
            N_dot_L[i] = N[0, i] * lx + N[1, i] * ly + N[2, i] * lz
            L_dot_V[i] = lx * V[0, i] + ly * V[1, i] + lz * V[2, i]
        return L, dist, N_dot_L, L_dot_V
    for i in range(n):
        N_dot_L[i] = N[0, i] * l0 + N[1, i] * l1 + N[2, i] * l2
        L_dot_V[i] = l0 * V[0, i] + l1 * V[1, i] + l2 * V[2, i]
    return np.empty((3, 0), np.float32), np.empty(0, np.float32), N_dot_L, L_dot_V
