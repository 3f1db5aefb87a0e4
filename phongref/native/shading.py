"""The local model on a buffer of hits (Foley et al. eq. 16.15 plus emission), in three shading modes.

Phong shading (and every analytic shape) evaluates the model at each
sample. Flat and Gouraud shading evaluate it at fixed points of a mesh first
(:func:`bake_meshes`: each triangle's centroid with its face normal, each
vertex with its vertex normal) and a sample then takes its triangle's value
or the barycentric blend of its corners' (:func:`shade_hits`).
"""

from __future__ import annotations

import dataclasses

import numpy as np

from phongref import models
from phongref.models import dot
from phongref.native.hits import Hits
from phongref.native.lights import fatt as light_fatt
from phongref.native.lights import light_blocked, light_vectors
from phongref.native.materials import ShadingTables, gather, textured
from phongref.native.shapes import Geometry, vec_take
from phongref.native.terms import term_index
from phongref.scene import DirectionalLight, MeshObject, Scene

__all__ = ["shade", "shade_hits", "bake_meshes", "evaluation_points"]

f32 = np.float32


def shade(hits: Hits, scene: Scene, tables: ShadingTables, geometry: Geometry | None = None,
          seen: np.ndarray | None = None, terms: np.ndarray | None = None) -> np.ndarray:
    """Radiance of each hit under the local model (Foley et al. eq. 16.15 plus emission).

    ``I = ki + Ia·ka·Od + Σ_lights fatt·Ip·[kd·Od·(N·L) + ks·Os·(R·V)^n]``,
    then depth cueing by the distance from the eye when the scene asks for
    it. ``hits`` must all be valid. With ``scene.render.shadows`` a shadow ray
    against ``geometry`` decides each light's visibility. R·V and N·H are
    formed from dot products (:func:`~phongref.models.reflect_dot_view`), not
    from R and H vectors.

    ``seen``, when given, is an ``(N, L)`` bool array that receives, for each
    hit and light, whether the light reaches it (N·L > 0 and not shadowed):
    the labels of the label-aware comparison (:mod:`phongref.native.film`).

    ``terms``, when given, is a zeroed ``(T, N, 3)`` float32 array in the
    order of :func:`phongref.native.terms.term_names` that receives each
    term of the sum separately (emission, ambient, each light's diffuse and
    specular term with its visibility, depth cueing's fog); they sum to the
    result up to float32 rounding.
    """
    index = term_index(scene) if terms is not None else {}

    def keep(name: str, value) -> None:
        if terms is not None:
            terms[index[name]] = value

    # The labels' N·L is the surface's own (Mitsuba's classic integrator sees the unperturbed frame).
    label_N = surface_ns = None
    if (tables.bumps or tables.normal_maps) and geometry is not None:
        label_N, surface_ns = hits.n, hits.ns
        hits = perturbed(hits, tables, geometry)
    m = hits.material
    N, V, P = hits.n, hits.v, hits.p

    def field(name: str):  # a material field per hit, its textures looked up at the hit's uv
        return textured(tables, name, gather(getattr(tables, name), m), m, hits.uv)

    Od, kd = field("Od"), field("kd")
    I = models.ambient(tables.Ia, field("ka"), Od)
    keep("ambient", I)
    if tables.has("ki"):
        ki = models.emission(field("ki"))
        keep("emission", ki)
        I += ki
    specular = tables.has("ks")
    if specular:
        # The specular term only where ks ≠ 0 (elsewhere it is exactly +0, as fatt, Os and the lobe are
        # finite, and adding it changes no I ≥ 0): a floor without highlights under a shiny ball takes
        # no powers.
        ks = field("ks")
        spec = _nonzero_rows(ks)
        sub = _rows(spec)
        ks, Os, n = sub(ks), sub(field("Os")), sub(gather(tables.n, m))
        blinn = sub(gather(tables.blinn, m))
        any_blinn, all_blinn = bool(np.any(blinn)), bool(np.all(blinn))
        N_s, V_s = sub(N), sub(V)
        N_dot_V = dot(N_s, V_s).astype(np.float64)
    shadows = scene.render.shadows and geometry is not None
    for j, light in enumerate(scene.lights):
        Ip = np.asarray(light.intensity, f32)
        L, dist, N_dot_L, L_dot_V = light_vectors(light, P, N, V, geometry)
        fatt = f32(1) if isinstance(light, DirectionalLight) else light_fatt(light, dist)
        blocked = None
        if shadows:
            blocked = light_blocked(geometry, P, hits.ng, L, light, hits.obj)
        if label_N is not None:
            # A perturbed normal lights a point only where it and the surface's own normal put the
            # light on the same side (as Mitsuba's bumpmap and normalmap: cos θ_o in both frames of one sign).
            N_dot_L = N_dot_L * (dot(surface_ns, L) * dot(hits.ns, L) > 0)
        if seen is not None:
            lit = N_dot_L > 0 if label_N is None else dot(label_N, L) > 0
            seen[:, j] = lit if blocked is None else lit & ~blocked
        if blocked is not None:
            N_dot_L = N_dot_L * ~blocked
        diffuse = models.lambert_diffuse(Ip, kd, Od, N_dot_L, fatt)
        keep(f"diffuse_{j}", diffuse)
        I += diffuse
        if specular:
            N_dot_L_s = sub(N_dot_L)
            # (A directional light's L is one (3,) vector.)
            L_dot_V_s = dot(sub(L) if L.ndim == 2 else L, V_s) if L_dot_V is None else sub(L_dot_V)
            lobe = _lobe_cosine(N_dot_L_s, N_dot_V, L_dot_V_s, blinn, any_blinn, all_blinn)
            highlight = models.phong_specular(Ip, ks, Os, lobe, n, N_dot_L_s, sub(fatt))
            if spec is None:
                keep(f"specular_{j}", highlight)
                I += highlight
            else:
                if terms is not None:
                    terms[index[f"specular_{j}"], spec] = highlight
                _add_rows(I, spec, highlight)
    cue = scene.depth_cue
    if cue is not None:
        # The distance from the eye, not the ray's t (they differ after a bounce).
        to_eye = P - np.asarray(scene.camera.origin, f32)
        so = models.depth_cue_factor(np.sqrt(dot(to_eye, to_eye)), cue.near, cue.far, cue.s_near, cue.s_far)
        I = models.depth_cue(I, np.asarray(cue.colour, f32), so)
        if terms is not None:  # each term dimmed by so, and the fog's share (1 − so)·Idc
            fog = index["depth_cue"]
            terms[:fog] *= so[None, :, None]
            terms[fog] = (1 - so)[:, None] * np.asarray(cue.colour, f32)
    return I


def _nonzero_rows(x) -> np.ndarray | None:
    """The rows where a per-hit coefficient is non-zero, or None for all of them."""
    if np.ndim(x) == 0:
        return None
    rows = np.flatnonzero(x)
    return None if rows.size == np.shape(x)[0] else rows


def _rows(rows: np.ndarray | None):
    """``sub(x)``: the rows ``rows`` of a per-hit array, ``(N,)`` or ``(N, 3)`` (its layout kept), or
    ``x`` itself if it is a scalar or ``rows`` is None."""
    def sub(x):
        return x if rows is None or np.ndim(x) == 0 else vec_take(x, rows)

    return sub


def _add_rows(I: np.ndarray, rows: np.ndarray, x: np.ndarray) -> None:
    """``I[rows] += x`` for ``(N, 3)`` and ``(M, 3)`` arrays in ``(3, N)`` memory, one component at a
    time (numpy gathers and scatters a contiguous component by index several times faster)."""
    for c in range(3):
        Ic = I[:, c]
        Ic[rows] = np.take(Ic, rows) + x[:, c]


def _lobe_cosine(N_dot_L: np.ndarray, N_dot_V: np.ndarray, L_dot_V: np.ndarray, blinn,
                 any_blinn: bool, all_blinn: bool) -> np.ndarray:
    """R·V (Phong) or N·H (Blinn) per sample, from the three dot products.

    The cosine is raised to n, which multiplies its relative rounding error by
    n (hundreds): it is formed in float64 from the float32 dot products and
    rounded once, which takes the native error at n = 108 from 8e-6 to 5e-6
    of the image maximum (against a float64 evaluation).
    """
    N_dot_L = N_dot_L.astype(np.float64)
    L_dot_V = L_dot_V.astype(np.float64)
    if all_blinn:
        lobe = models.halfway_dot_normal(N_dot_L, N_dot_V, L_dot_V)
    else:
        lobe = models.reflect_dot_view(N_dot_L, N_dot_V, L_dot_V)
        if any_blinn:
            lobe = np.where(blinn, models.halfway_dot_normal(N_dot_L, N_dot_V, L_dot_V), lobe)
    return lobe.astype(f32)




def perturbed(hits: Hits, tables: ShadingTables, geometry: Geometry) -> Hits:
    """The hits with the shading normals of bump- and normal-mapped materials perturbed.

    Bump maps (Blinn 1978): ``F = scale·h(u, v)`` displaces each surface along
    its own normal ``ns``; ``Pu, Pv`` are the surface's tangents as Mitsuba
    defines them (:meth:`Geometry.tangents`: the sphere's and rectangle's
    analytic ones, a mesh triangle's from its uvs), projected onto the
    tangent plane of ``ns`` (which changes nothing where they already lie in
    it: spheres, rectangles). The new normal is turned to the side of ``ng``
    (as Mitsuba's ``bumpmap`` does).

    Normal maps: ``n_l = 2·rgb − 1`` of the raw texel, bilinear or nearest,
    in the frame ``(s, t, ns)`` of :func:`~phongref.models.tangent_frame`
    (:func:`~phongref.models.normal_map_normal`); not turned (Mitsuba's
    ``normalmap`` does not).
    """
    from phongref import heights
    from phongref.native.textures import evaluate, height_gradient
    from phongref.scene import Bitmap

    ns = np.array(hits.ns, dtype=f32)
    for mat in sorted(set(tables.bumps) | set(tables.normal_maps)):
        rows = np.flatnonzero(hits.material == mat)
        if not rows.size:
            continue
        n = hits.ns[rows].astype(np.float64)
        prim = hits.prim[rows]
        Pu, Pv = geometry.tangents(hits.obj[rows], hits.p[rows].astype(np.float64), prim)
        if mat in tables.normal_maps:
            s, t = models.tangent_frame(n, Pu)
            n_l = 2.0 * evaluate(tables.normal_maps[mat], hits.uv[rows]).astype(np.float64) - 1.0
            ns[rows] = models.normal_map_normal(n_l, s, t, n)
            continue
        bump = tables.bumps[mat]
        Pu = Pu - n * np.sum(n * Pu, axis=1, keepdims=True)
        Pv = Pv - n * np.sum(n * Pv, axis=1, keepdims=True)
        if isinstance(bump.height, Bitmap):
            g = bump.scale * height_gradient(bump.height, hits.uv[rows])
            Fu, Fv = g[:, 0], g[:, 1]
        else:
            _, Fu, Fv = heights.procedural_height(bump.height, hits.uv[rows], bump.scale)
        n2 = models.blinn_bump_normal(n, Pu, Pv, Fu, Fv)
        side = np.sign(np.sum(n2 * hits.ng[rows], axis=1, keepdims=True))
        ns[rows] = n2 * np.where(side == 0, 1.0, side)
    return dataclasses.replace(hits, ns=np.ascontiguousarray(ns.T).T)


def evaluation_points(geometry: Geometry, i: int, eye: np.ndarray) -> Hits:
    """Where flat or Gouraud shading of mesh object ``i`` evaluates the model, as a hit record.

    Flat: each triangle's centroid (:func:`~phongref.models.flat_point`) with
    its face normal. Gouraud: each vertex with its vertex normal. V points
    from the point to ``eye``; the normal used is ``ng = ns`` (shadow rays
    leave along it) and, as everywhere, it is turned to face the viewer when
    the model is evaluated (:attr:`Hits.n`). ``prim`` is the triangle (flat)
    or -1 (Gouraud).
    """
    mesh = geometry.mesh(i)
    if mesh.shading == "flat":
        p = models.flat_point(mesh.vertices[mesh.faces])
        n = mesh.face_normals
        prim = np.arange(len(mesh.faces), dtype=np.int32)
    else:
        p, n = mesh.vertices, mesh.normals
        prim = np.full(len(p), -1, dtype=np.int32)
    p = np.ascontiguousarray(p.T).T  # the (3, N) memory of the hit record
    n = np.ascontiguousarray(np.asarray(n, f32).T).T
    to_eye = np.asarray(eye, f32) - p
    length = np.sqrt(dot(to_eye, to_eye))
    # The eye exactly at a vertex: V is undefined there; take the normal (the point is not in view).
    v = np.where((length > 0)[:, None], to_eye / np.maximum(length, f32(1e-30))[:, None], n)
    count = p.shape[0]
    uv = None
    if mesh.uvs is not None:  # textures are looked up at the evaluation point too
        uv = models.flat_point(mesh.uvs[mesh.faces]) if mesh.shading == "flat" else mesh.uvs
        uv = np.ascontiguousarray(uv, dtype=f32)
    return Hits(t=np.zeros(count, f32), p=p, ng=n, ns=n, front=dot(n, v) >= 0, v=v,
                material=np.full(count, geometry.material[i], np.int32), obj=np.full(count, i, np.int32),
                prim=prim, uv=uv)


def bake_meshes(scene: Scene, tables: ShadingTables, geometry: Geometry, terms: bool = False
                ) -> dict[int, np.ndarray]:
    """The radiance of the model at the evaluation points of every flat and Gouraud mesh.

    Returns, per mesh object index, ``(F, 3)`` (flat: one value per
    triangle) or ``(V, 3)`` (Gouraud: one per vertex) float32: the whole
    local model of :func:`shade` there, shadows and depth cueing included, so
    each light's visibility is decided at the evaluation point, as a
    per-vertex shader decides it. With ``terms``, ``(T, F or V, 3)``: each
    term there (:func:`shade`'s ``terms``), interpolated like the sum.
    """
    baked = {}
    eye = np.asarray(scene.camera.origin, f32)
    for i, obj in enumerate(scene.objects):
        if isinstance(obj, MeshObject) and obj.shading in ("flat", "gouraud"):
            points = evaluation_points(geometry, i, eye)
            if terms:
                parts = np.zeros((len(term_index(scene)), points.t.size, 3), f32)
                shade(points, scene, tables, geometry, terms=parts)
                baked[i] = parts
            else:
                baked[i] = np.ascontiguousarray(shade(points, scene, tables, geometry), dtype=f32)
    return baked


def shade_hits(hits: Hits, scene: Scene, tables: ShadingTables, geometry: Geometry,
               baked: dict[int, np.ndarray], seen: np.ndarray | None = None,
               terms: np.ndarray | None = None, baked_terms: dict[int, np.ndarray] | None = None
               ) -> np.ndarray:
    """Radiance of each hit in its object's shading mode.

    Hits on a flat mesh take their triangle's value, hits on a Gouraud mesh
    the barycentric blend of their triangle's vertex values
    (:func:`~phongref.models.barycentric_interpolation`), both from
    :func:`bake_meshes`; every other hit runs the model itself (:func:`shade`).
    ``seen`` (see :func:`shade`) stays False for baked hits: their lights'
    visibility was decided at the evaluation points, not at the sample.
    ``terms`` (see :func:`shade`) receives the terms, those of baked hits
    interpolated from ``baked_terms`` (:func:`bake_meshes` with ``terms``).
    """
    own = np.isin(hits.obj, list(baked)) if baked else None
    if own is None or not own.any():
        return shade(hits, scene, tables, geometry, seen, terms)
    out = np.empty((3, hits.t.size), dtype=f32).T
    rest = np.flatnonzero(~own)
    if rest.size:
        sub_seen = None if seen is None else np.zeros((rest.size, seen.shape[1]), dtype=bool)
        sub_terms = None if terms is None else np.zeros((terms.shape[0], rest.size, 3), f32)
        out[rest] = shade(hits.take(rest), scene, tables, geometry, sub_seen, sub_terms)
        if seen is not None:
            seen[rest] = sub_seen
        if terms is not None:
            terms[:, rest] = sub_terms
    for i, values in baked.items():
        rows = np.flatnonzero(hits.obj == i)
        if not rows.size:
            continue
        out[rows] = _baked_values(values, geometry.mesh(i), hits, rows)
        if terms is not None:
            for k in range(terms.shape[0]):
                terms[k, rows] = _baked_values(baked_terms[i][k], geometry.mesh(i), hits, rows)
        if seen is not None:
            seen[rows] = False
    return out


def _baked_values(values: np.ndarray, mesh, hits: Hits, rows: np.ndarray) -> np.ndarray:
    """The baked ``values`` (per triangle or per vertex) at the hits ``rows`` of ``mesh``."""
    prim = hits.prim[rows]
    if mesh.shading == "flat":
        return values[prim]
    if hits.corners is not None and (hits.corners[rows, 0] >= 0).all():
        # The scanline rasterizer's screen-space blend of the polygon's corners.
        w = hits.weights[rows]
        return (values[hits.corners[rows]] * w[..., None]).sum(axis=1)
    return models.barycentric_interpolation(values[mesh.faces[prim]], hits.bary[rows])
