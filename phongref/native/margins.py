"""Label margins: how far each native sample lies from changing one of its labels, in rounding bounds.

Every label of a sample (:mod:`phongref.native.film`) is the sign of a
quantity that both renderers compute in float32, each with its own formulas:
which side of a triangle's edge, of a sphere's silhouette or of a
rectangle's border the ray passes; whether another surface is nearer; N·L;
whether a shadow ray passes a blocker; which texel cell a uv falls in. The
*margin* of a label is that quantity's float64 value at the native sample
over ρ, the first-order bound of ``|q̂_native − q| + |q̂_Mitsuba − q|`` (both
renderers' float32 rounding of q together). Two correct renderers can give
the label different values only where ``|q| ≤ ρ``: margin ≤ 1 to first
order. The comparison calls a flip a *tie* when its margin is within
:data:`~phongref.compare.thresholds.TIE_BOUND` (2: a safety factor of 2 over
the first-order bound, for second-order terms and for the approximations
below, each of which rounds its coefficient up), and fails any other.

Error analysis
--------------
``u = 2⁻²⁴``. "Lateral" means perpendicular to the ray; a clearance is
measured there, in world units, in float64, from the native float32 ray.

*The rays.* Native camera rays: ``d = normalize(fwd + x·left + y·up)`` in
float32 from float32 x, y (:func:`~phongref.native.camera.primary_rays`):
lateral error ≤ 5u·(1 + |x| + |y|)/|d| ≤ 5√3·u (normalising only scales d).
Mitsuba's perspective camera applies a float32 projective ``sample_to_camera``
(entries rounded, apply and divide: ~5u), normalises and applies ``to_world``
(entries and 3-term sums: ~5u), adding ~16u: together ``K_DIR = 25``·u of
lateral direction error (measured: ≤ 3u per component over 53 253 rays).
Mitsuba moves the origin by ``d·near_clip``: ≤ u·|o|∞ per component, with
the translation's own rounding ``K_ORG = 7``·u·|o|∞ laterally. A spawned ray
(Whitted's bounces, shadow rays) inherits its hit point's uncertainty as its
origin's and its normal's as its direction's (:func:`child_spread`). Every
bound below adds ``spread_o + t·spread_d``, t the depth of the boundary.

*Triangles* (an edge of a triangle, its vertices projected on the plane ⟂ d
about the ray, ℓ its projected length): both renderers' float32 edge
functions are bounded term by term, from the actual float64 magnitudes of
each ray and triangle (a running error bound: every operation adds u times
the magnitude of its result; :mod:`phongref.native.bvh`, ``_clearance``).
The native watertight test forms the sheared vertex coordinates
``x' = (v − o)[kx] − Sx·(v − o)[kz]`` (≤ u·(|(v − o)[kx]| + 3|Sx·(v − o)[kz]| +
|x'|)) and ``Cx·By − Cy·Bx`` from them; a sheared area is the orthogonal one
over |d[kz]|. Embree's Möller–Trumbore (Mitsuba's CPU variants; its scene is
not robust, so not watertight) forms ``C = v0 − o``, ``R = C × D``,
``U = R·e2``, ``V = R·e1`` (``e1 = v0 − v1``, ``e2 = v2 − v0``) and tests the
third edge as ``U + V ≤ |Ng·D|`` with ``Ng = e2 × e1`` (each product and sum
3-term bounded). An edge function over ℓ is the ray's lateral distance from
the edge's line, so each bound over ℓ is a lateral one; the edge's ρ is the
native plus Embree's plus the spread. Outside the triangle the clearance is
the distance to the nearest edge segment, inside to the nearest edge line.
*Depth* (which of two surfaces is nearer, and t > 0): t of a plane or a
quadratic in either renderer is within ``K_T = 16``·u·(|o|∞ + t + |p|∞)
(8u each), plus the spread, over cos θ (θ between the ray and the normal):
the hit slides along a grazed surface. That is also a hit's position
uncertainty along its surface, ``δs``; on a mesh both renderers'
barycentrics (edge functions over the projected area, the triangle terms
above) make it ``K_P_MESH = 64``.

*Spheres* (clearance ``r − |l|``, l the centre's offset from the ray line,
f = o − c): natively ``l = f + d·b``, ``b = −f·d`` (≤ 10u·|f|) and
``r² − l·l`` (≤ 2u·r in |l|); Mitsuba's ``ray_intersect`` first moves the
origin to the plane through c ⟂ d (≤ √3·u·(|o|∞ + |c|∞ + 7|f|)) and solves
``|o'|² − r²`` (≤ 2u·r): ``K_SPH_R = 4``, ``K_SPH_F = 22``, ``K_SPH_C = 2``.
Its shadow rays' ``ray_test`` solves ``B² − 4AC`` from the origin itself
(C = |f|² − r²: ≤ 1.5u·|f|²/r in |l|): ``K_SPH_TEST = 2``.

*Rectangles* (clearance ``1 − |x|``, ``1 − |y|`` in local units): both
renderers transform the ray to local float32 (entries rounded: 5u per
3-term row), ``t = −o_z/d_z`` and ``x = o_x + t·d_x``: the bound
:func:`_rectangle_surface` sums, twice (``K_RECT = 2``), plus the spread
over cos θ times the local scale.

*N·L* (the lit label): the normal is uncertain by ``κ·δs`` (κ: 1/r on a
sphere, 0 on a rectangle, the largest difference of a Phong triangle's
vertex normals over its smallest altitude) plus its own formula (sphere:
``normalize(p − c)``, 6u + 4u·(|p|∞ + |c|∞)/r; else 8u), L by ``δs/dist``
plus 6u + 4u·(|light|∞ + |p|∞)/dist (6u for a directional light), and the
two dot products by 6u.

*Shadow rays*: the nearest-hit bounds above, from the spawned origin
(``spread_o = δs + 2u·|p|∞``: the offset ``(1 + |p|∞)·RayEpsilon·ng`` is the
same formula in both), towards the light (``spread_d`` = δL), within
``(0, t_max)``; "blocked" is the largest state ``min(σ, t/ρ_t, (t_max −
t)/ρ_t)`` over the blockers (it flips when the best blocker stops blocking),
"unblocked" the same maximum below 0 (when the nearest miss starts to).

*Texel cells* (``floor(s)``, ``s = u'·F − ½`` or ``u'·F``): the float32
scaling (≤ 3u·(|s| + 1) each), the uv formulas (≤ 2u·(|u| + 2)), and the
hit's ``δs`` through the gradient of u on the surface, |∂P/∂v|/|∂P/∂u × ∂P/∂v|.

Limits: a triangle is only measured when its box, widened by :data:`REACH`
times the ray's typical bound, meets the ray: an edge seen almost end-on
(ℓ → 0, its bound without limit) beyond that reach is missed and the
sample's margin comes out too large — a tie then reads as unexplained, never
the reverse. Margins at and above REACH are reported as inf; below
:data:`EXACT_BELOW` a triangle search may stop at the first it finds.
"""

from __future__ import annotations

import numpy as np

from phongref.native.hits import Hits
from phongref.native.shapes import Geometry
from phongref.scene import DirectionalLight, MeshObject, Scene, Sphere

__all__ = ["U", "REACH", "camera_spread", "nearest_margins", "shadow_state", "hit_uncertainty",
           "light_margins", "cell_margins", "sample_margins", "child_spread", "triangle_coefficients"]

#: float32's unit roundoff.
U = 2.0 ** -24
K_DIR, K_ORG = 25.0, 7.0
#: The reach of a ray's triangle search, per unit of |o|∞ + t + the mesh's extent: a typical edge's bound.
K_REACH = 64.0
K_T, K_P_MESH = 16.0, 64.0
K_SPH_R, K_SPH_F, K_SPH_C, K_SPH_TEST = 4.0, 22.0, 2.0, 2.0
K_RECT = 2.0
#: cos θ below this counts as this (a surface seen exactly edge-on).
COS_MIN = 1e-6
#: Margins are measured up to this many rounding bounds (four times the comparison's tie bound);
#: beyond, inf.
REACH = 8.0
#: A search for the smallest margin may stop once it found one this small (its value is then some
#: margin at most this, not the smallest).
EXACT_BELOW = 2.0 ** -10


def triangle_coefficients() -> np.ndarray:
    """The coefficients :meth:`~phongref.native.bvh.BVH.clearance` reads (the slots of
    :mod:`~phongref.native.bvh`)."""
    return np.array([U, U * K_T, COS_MIN, REACH, U * K_REACH, EXACT_BELOW])


def camera_spread(scene: Scene) -> tuple[float, float]:
    """What the two renderers' camera rays may differ by: (origin, unit direction), laterally."""
    return K_ORG * U * float(np.max(np.abs(scene.camera.origin))), K_DIR * U


def _inf_norm(p: np.ndarray) -> np.ndarray:
    """max(|x|, |y|, |z|) of each row of an (N, 3) array (or of a (3,) one), float64."""
    p = np.asarray(p, np.float64)
    if p.ndim == 1:
        return np.float64(np.max(np.abs(p)))
    return np.maximum(np.maximum(np.abs(p[:, 0]), np.abs(p[:, 1])), np.abs(p[:, 2]))


def _dot(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Row-wise dot products of (N, 3) arrays, summed in a fixed order (no BLAS: the same bits everywhere)."""
    return a[:, 0] * b[:, 0] + a[:, 1] * b[:, 1] + a[:, 2] * b[:, 2]


def _rho_t(onorm, t, pnorm, cos, so, sd) -> np.ndarray:
    """The rounding of a depth t (both renderers), over cos θ."""
    t = np.abs(t)
    return (U * K_T * (onorm + t + pnorm) + so + t * sd) / np.maximum(cos, COS_MIN)


def _sphere_surfaces(o, d, center, radius, onorm, so, sd, shadow):
    """The sphere's two crossings of each ray: [(σ, t, ρ_t), …] (σ in rounding bounds, + inside)."""
    c = np.asarray(center, np.float64)
    r = float(radius)
    f = o - c
    b = -_dot(f, d)
    l = f + d * b[:, None]
    ll = np.sqrt(_dot(l, l))
    fn = np.sqrt(_dot(f, f))
    rho = U * (K_SPH_R * r + K_SPH_F * fn + K_SPH_C * (onorm + np.max(np.abs(c)))) \
        + so + np.maximum(b, 0) * sd
    if shadow:
        rho = rho + U * K_SPH_TEST * fn * fn / r
    sigma = (r - ll) / rho
    h = np.sqrt(np.maximum(r * r - ll * ll, 0.0))
    cos = h / r
    pnorm = np.max(np.abs(c)) + r
    return [(sigma, t, _rho_t(onorm, t, pnorm, cos, so, sd)) for t in (b - h, b + h)]


def _rectangle_surface(o, d, to_local, normal, onorm, so, sd):
    """The rectangle's crossing of each ray: [(σ, t, ρ_t)] (σ in rounding bounds, + inside)."""
    m = np.asarray(to_local, np.float64)
    lin, off = m[:3, :3], m[:3, 3]
    ao, ad = np.abs(o), np.abs(d)

    def rows(a, v, shift):  # each row of the 3×3 ``a`` applied to v, plus shift: columns (N,) each
        return [a[i, 0] * v[:, 0] + a[i, 1] * v[:, 1] + a[i, 2] * v[:, 2] + shift[i] for i in range(3)]

    zero = np.zeros(3)
    ol, dl = rows(lin, o, off), rows(lin, d, zero)
    mo, md = rows(np.abs(lin), ao, np.abs(off)), rows(np.abs(lin), ad, zero)
    with np.errstate(divide="ignore", invalid="ignore"):
        t = -ol[2] / dl[2]
        rel_t = 5 * mo[2] / np.abs(ol[2]) + 5 * md[2] / np.abs(dl[2]) + 1
        ok = np.isfinite(t)
        t = np.where(ok, t, np.inf)
        cos = np.abs(_dot(d, np.broadcast_to(np.asarray(normal, np.float64), d.shape)))
        scale = float(np.max(np.sqrt(lin[:2, 0] ** 2 + lin[:2, 1] ** 2 + lin[:2, 2] ** 2)))
        sides = []
        for a in (0, 1):
            x = ol[a] + t * dl[a]
            rho = (K_RECT * U * (5 * mo[a] + 5 * np.abs(t) * md[a] + np.abs(dl[a] * t) * rel_t)
                   + (so + np.abs(t) * sd) * scale / np.maximum(cos, COS_MIN))
            sides.append((1 - np.abs(x)) / rho)
    # Inside needs both |x| ≤ 1 and |y| ≤ 1: the smaller slack leaves first, the larger violation enters last.
    sigma = np.where(ok, np.minimum(*sides), -np.inf)
    pnorm = _inf_norm(o + d * np.where(ok, t, 0)[:, None])
    return [(sigma, t, _rho_t(onorm, t, pnorm, cos, so, sd))]


def _analytic_surfaces(geometry: Geometry, i: int, o, d, onorm, so, sd, shadow):
    obj = geometry.objects[i]
    if isinstance(obj, Sphere):
        center, radius = geometry._prep[i]
        return _sphere_surfaces(o, d, center, radius, onorm, so, sd, shadow)
    to_local, normal = geometry._prep[i]
    return _rectangle_surface(o, d, to_local, normal, onorm, so, sd)


def _rays64(o, d):
    d = np.asarray(d, np.float64)
    o = np.broadcast_to(np.asarray(o, np.float64), d.shape)
    return o, d


def nearest_margins(geometry: Geometry, o: np.ndarray, d: np.ndarray, which: np.ndarray, prim: np.ndarray,
                    t_hit: np.ndarray, cos_hit: np.ndarray, so, sd) -> np.ndarray:
    """The margin of each ray's nearest-hit labels (object and triangle), float64 ``(N,)``.

    ``which``, ``prim``, ``t_hit``, ``cos_hit`` (N,): the native hit's object (-1:
    none), triangle (-1), t (inf) and ``|ng·d|``. The smallest over every
    surface near the ray of ``|min(σ, t/ρ_t, (t_hit − t)/(ρ_t + ρ_hit))|``
    (the last term left out for the hit itself): the hit leaving its
    boundary, another surface entering or passing it in depth. ``so``,
    ``sd``: the rays' spread (scalars or (N,)).
    """
    o, d = _rays64(o, d)
    n = d.shape[0]
    so = np.broadcast_to(np.asarray(so, np.float64), (n,))
    sd = np.broadcast_to(np.asarray(sd, np.float64), (n,))
    onorm = _inf_norm(o)
    t_hit = np.asarray(t_hit, np.float64)
    hit = np.isfinite(t_hit)
    pnorm = _inf_norm(o + d * np.where(hit, t_hit, 0)[:, None])
    rho_hit = np.where(hit, _rho_t(onorm, np.where(hit, t_hit, 0), pnorm, cos_hit, so, sd), 0.0)
    best = np.full(n, np.inf)
    for i, obj in enumerate(geometry.objects):
        own = which == i
        if isinstance(obj, MeshObject):
            m = geometry.mesh(i).bvh.clearance(o.astype(np.float32), d.astype(np.float32), so, sd, t_hit,
                                               triangle_coefficients(), rho_hit, np.where(own, prim, -1))
            best = np.minimum(best, m)
            continue
        surfaces = _analytic_surfaces(geometry, i, o, d, onorm, so, sd, shadow=False)
        # The hit's own crossing: the one nearest the native t.
        nearest = np.argmin([np.abs(t - t_hit) for _, t, _ in surfaces], axis=0) if own.any() else None
        for k, (sigma, t, rho_t) in enumerate(surfaces):
            # (fmin: a ray in a rectangle's plane has t = inf, ρ_t = inf, t/ρ_t = NaN: no crossing.)
            with np.errstate(invalid="ignore"):
                v = np.fmin(sigma, t / rho_t)
                gap = (t_hit - t) / (rho_t + rho_hit)
            mine = own & (nearest == k) if nearest is not None else own & False
            v = np.where(mine, v, np.fmin(v, gap))
            best = np.fmin(best, np.abs(v))
    best[best >= REACH] = np.inf
    return best


def shadow_state(geometry: Geometry, o: np.ndarray, d: np.ndarray, t_max, start: np.ndarray, so, sd
                 ) -> np.ndarray:
    """The signed state of each shadow ray, float64 ``(N,)``: > 0 blocked, |it| the margin.

    The largest ``min(σ, t/ρ_t, (t_max − t)/ρ_t)`` over every blocker near the
    ray (spheres and rectangles it leaves, ``start``, are skipped as the
    native test skips them, a sphere only when the ray leaves it outwards);
    -inf where nothing is within reach.
    """
    o, d = _rays64(o, d)
    n = d.shape[0]
    so = np.broadcast_to(np.asarray(so, np.float64), (n,))
    sd = np.broadcast_to(np.asarray(sd, np.float64), (n,))
    t_max = np.broadcast_to(np.asarray(t_max, np.float64), (n,))
    onorm = _inf_norm(o)
    best = np.full(n, -np.inf)
    for i, obj in enumerate(geometry.objects):
        if isinstance(obj, MeshObject):
            v = geometry.mesh(i).bvh.clearance(o.astype(np.float32), d.astype(np.float32), so, sd, t_max,
                                               triangle_coefficients())
            best = np.maximum(best, v)
            continue
        skip = start == i
        if isinstance(obj, Sphere):
            skip &= _dot(o - np.asarray(geometry._prep[i][0], np.float64), d) >= 0
        for sigma, t, rho_t in _analytic_surfaces(geometry, i, o, d, onorm, so, sd, shadow=True):
            with np.errstate(invalid="ignore"):
                v = np.minimum(np.minimum(sigma, t / rho_t), (t_max - t) / rho_t)
            v = np.where(skip | np.isnan(v), -np.inf, v)
            best = np.maximum(best, v)
    return best


def _normal_rate(geometry: Geometry, hits: Hits) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per hit: κ (how fast the normal turns along the surface), the normal's own rounding, and
    whether the hit is on a mesh."""
    n = hits.t.size
    kappa = np.zeros(n)
    own = np.full(n, 8 * U)
    mesh = np.zeros(n, bool)
    for i in np.unique(hits.obj):
        rows = np.flatnonzero(hits.obj == i)
        obj = geometry.objects[int(i)]
        if isinstance(obj, Sphere):
            center, radius = geometry._prep[int(i)]
            kappa[rows] = 1.0 / float(radius)
            own[rows] = U * (6 + 4 * (_inf_norm(hits.p[rows]) + np.max(np.abs(center))) / float(radius))
        elif isinstance(obj, MeshObject):
            mesh[rows] = True
            prep = geometry.mesh(int(i))
            if prep.shading != "flat":
                kappa[rows] = prep.normal_rate[hits.prim[rows]]
    return kappa, own, mesh


def hit_uncertainty(geometry: Geometry, hits: Hits, o: np.ndarray, so, sd) -> np.ndarray:
    """δs: how far each hit may lie from the other renderer's along its surface, float64 ``(M,)``."""
    o = np.broadcast_to(np.asarray(o, np.float64), hits.p.shape)
    d = -np.asarray(hits.v, np.float64)
    cos = np.abs(_dot(np.asarray(hits.ng, np.float64), d))
    t = np.asarray(hits.t, np.float64)
    _, _, mesh = _normal_rate(geometry, hits)
    k = np.where(mesh, K_P_MESH, K_T)
    return (U * k * (_inf_norm(o) + t + _inf_norm(hits.p)) + so + t * sd) / np.maximum(cos, COS_MIN)


def _light_errors(light, p: np.ndarray, ds: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
    """δL and the distance to a point light (None for a directional one) of hits ``p``."""
    if isinstance(light, DirectionalLight):
        return np.full(p.shape[0], 6 * U), None, None
    pos = np.asarray(light.position, np.float64)
    dist = np.sqrt(_dot(pos - np.asarray(p, np.float64), pos - np.asarray(p, np.float64)))
    dist_safe = np.maximum(dist, 1e-12)
    dl = ds / dist_safe + U * (6 + 4 * (np.max(np.abs(pos)) + _inf_norm(p)) / dist_safe)
    return dl, dist, pos


def light_margins(scene: Scene, geometry: Geometry, hits: Hits, o: np.ndarray, so, sd,
                  baked: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The margin of each hit's light labels, float64 ``(M, L)``, its δs and its normal's uncertainty δN.

    lit = N·L > 0 (the surface's own normal turned to the viewer) and, with
    shadows, unblocked. Lit and unblocked: the smaller of N·L's margin and the
    shadow ray's; lit and blocked: the shadow ray's; unlit: N·L's, or, where
    the shadow ray is blocked too, the larger of both (both must change).
    ``baked`` (M,) bool: hits whose lights are decided elsewhere (flat and
    Gouraud meshes' evaluation points, no label): inf.
    """
    from phongref.native.lights import light_vectors, shadow_origins

    m = hits.t.size
    out = np.full((m, len(scene.lights)), np.inf)
    ds = hit_uncertainty(geometry, hits, o, so, sd)
    kappa, own, _ = _normal_rate(geometry, hits)
    dn = kappa * ds + own
    if not m:
        return out, ds, dn
    N = hits.n
    pnorm = _inf_norm(hits.p)
    for j, light in enumerate(scene.lights):
        L, _, N_dot_L, _ = light_vectors(light, hits.p, N, hits.v)
        dl, dist, pos = _light_errors(light, hits.p, ds)
        nl = np.asarray(N_dot_L, np.float64)
        with np.errstate(divide="ignore", invalid="ignore"):
            m_nl = np.abs(nl) / (dn + dl + 6 * U)
        m_j = m_nl
        if scene.render.shadows:
            lit = nl > 0
            want = lit | (m_nl < REACH)
            rows = np.flatnonzero(want)
            state = np.full(m, -np.inf)
            if rows.size:
                Lr = np.broadcast_to(L, hits.p.shape)[rows] if L.ndim == 1 else L[rows]
                origin = shadow_origins(hits.p[rows], hits.ng[rows], Lr)
                so_sh = ds[rows] + 2 * U * pnorm[rows]
                if pos is None:
                    direction, t_max = np.broadcast_to(Lr, origin.shape), np.inf
                else:
                    to_light = pos - origin.astype(np.float64)
                    length = np.sqrt(_dot(to_light, to_light))
                    direction = to_light / np.maximum(length, 1e-12)[:, None]
                    t_max = length * (1 - 2.0 ** -24 * 15000)
                state[rows] = shadow_state(geometry, origin, direction, t_max, hits.obj[rows], so_sh,
                                           dl[rows])
            m_sh = np.abs(state)
            blocked = state > 0
            m_j = np.where(lit, np.where(blocked, m_sh, np.minimum(m_nl, m_sh)),
                           np.where(blocked, np.maximum(m_nl, m_sh), m_nl))
        out[:, j] = m_j
    if baked is not None:
        out[baked] = np.inf
    out[out >= REACH] = np.inf
    return out, ds, dn


def cell_margins(scene: Scene, geometry: Geometry, hits: Hits, ds: np.ndarray) -> np.ndarray:
    """The margin of each hit's texel-cell label (:func:`~phongref.scene.textures.label_cells`), ``(M,)``."""
    from phongref.native.textures import _scaled_uv
    from phongref.scene import Checkerboard
    from phongref.scene.textures import label_cells

    out = np.full(hits.t.size, np.inf)
    cells = label_cells(scene)
    if not cells or hits.uv is None:
        return out
    for i, (tex, _) in cells.items():
        rows = np.flatnonzero(hits.obj == i)
        obj = geometry.objects[i]
        if not rows.size or (isinstance(obj, MeshObject) and obj.uvs is None):  # no uvs: one cell
            continue
        uv = hits.uv[rows]
        su, sv = _scaled_uv(tex, uv)
        if isinstance(tex, Checkerboard):
            fx = fy = 2.0
            half = 0.0
        else:
            h, w = tex.data.shape[:2]
            fx, fy = float(w), float(h)
            half = 0.0 if tex.filter == "nearest" else 0.5
        pu, pv = geometry.tangents(hits.obj[rows], np.asarray(hits.p[rows], np.float64), hits.prim[rows])
        normal = np.cross(pu, pv)
        area = np.sqrt(_dot(normal, normal))
        with np.errstate(divide="ignore", invalid="ignore"):
            grad = (np.sqrt(_dot(pv, pv)) / area, np.sqrt(_dot(pu, pu)) / area)
        m = np.full(rows.size, np.inf)
        for s_uv, f, scale, g, raw in ((su, fx, tex.scale[0], grad[0], uv[:, 0]),
                                       (sv, fy, tex.scale[1], grad[1], uv[:, 1])):
            s = np.asarray(s_uv, np.float64) * f - half
            rho = 2 * U * (3 * (np.abs(s) + 1) + f * abs(scale) * (np.abs(raw) + 2)) \
                + f * abs(scale) * g * ds[rows]
            with np.errstate(invalid="ignore"):
                m = np.minimum(m, np.nan_to_num(np.abs(s - np.rint(s)) / rho, nan=0.0))
        out[rows] = m
    out[out >= REACH] = np.inf
    return out


def sample_margins(scene: Scene, geometry: Geometry, o: np.ndarray, d: np.ndarray, idx: np.ndarray,
                   hits: Hits, so, sd, baked: dict | None = None
                   ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The margins of every ray's labels, float32 ``(N, 2 + L)`` (columns as the labels'), and the
    hits' δs and δN (for :func:`child_spread`).

    Column 0 (the object): the nearest-hit margin; column 1 (triangle or
    texel cell): the smaller of that and the cell's; then one per light.
    Misses have inf light margins (no light label to flip).
    """
    n = d.shape[0]
    lights = len(scene.lights)
    out = np.full((n, 2 + lights), np.inf)
    which = np.full(n, -1, np.int32)
    prim = np.full(n, -1, np.int32)
    t = np.full(n, np.inf)
    cos = np.ones(n)
    which[idx] = hits.obj
    if hits.prim is not None:
        prim[idx] = hits.prim
    t[idx] = hits.t
    cos[idx] = np.abs(_dot(np.asarray(hits.ng, np.float64), np.asarray(hits.v, np.float64)))
    so_r = np.broadcast_to(np.asarray(so, np.float64), (n,))
    sd_r = np.broadcast_to(np.asarray(sd, np.float64), (n,))
    hit_m = nearest_margins(geometry, o, d, which, prim, t, cos, so_r, sd_r)
    out[:, 0] = hit_m
    out[:, 1] = hit_m
    ds = dn = np.zeros(0)
    if idx.size:
        origin = np.broadcast_to(np.asarray(o), d.shape)[idx] if np.ndim(o) == 2 else o
        is_baked = np.isin(hits.obj, list(baked)) if baked else None
        lm, ds, dn = light_margins(scene, geometry, hits, origin, so_r[idx], sd_r[idx], is_baked)
        out[idx, 2:] = lm
        out[idx, 1] = np.minimum(out[idx, 1], cell_margins(scene, geometry, hits, ds))
    return out.astype(np.float32), ds, dn


def child_spread(ds: np.ndarray, dn: np.ndarray, sd: np.ndarray, refraction: bool = False,
                 eta: np.ndarray | None = None, cos_t: np.ndarray | None = None
                 ) -> tuple[np.ndarray, np.ndarray]:
    """The spread of rays spawned at hits (Whitted's bounces): origin δs, direction from the parent's.

    A mirror turns the direction by twice the normal's error, ``R = d − 2(d·N)N``:
    ``δd + 2δN``; refraction by ``(η·δd + (1 + η)·δN)/cos θt`` (first order in
    Snell's law), plus 8u for forming and normalising the new direction.
    """
    if not refraction:
        return ds, sd + 2 * dn + 8 * U
    return ds, (eta * sd + (1 + eta) * dn) / np.maximum(cos_t, COS_MIN) + 8 * U
