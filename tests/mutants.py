"""Mutants of the native renderer: small deliberate errors the comparison with Mitsuba must catch.

Each :class:`Mutant` is one textual change to one file of the ``phongref``
package (``old`` must occur exactly once there: the table follows the code),
the setups whose comparison must then fail, and how they are compared.
``tests/test_mutants.py`` applies each to a copy of the package and runs
``phongref compare SETUPS --against mitsuba --json`` (or ``--against
reference``) in a separate process that imports phongref from that copy.

Every public function of :mod:`phongref.models` has at least one mutant
(``covers`` names it), and so has every convention of the native code paths
that Mitsuba implements on its own: the facing rule, the ray offsets, the
texture lookups, the uv of spheres and rectangles, the camera, the box
filter, the direction of directional lights, the Whitted tree. A mutant that
no honest setup can catch says why in ``equivalent``; the test then checks
that its setups indeed pass (the claim is measured, not assumed).

Run ``python tests/mutants.py`` for the table of every mutant with the setups
that catch it and the failing metrics (markdown, on stdout). A mutant the
comparison misses although it changes the image says why in ``gap``: a blind
spot of the comparison itself, pinned by the test.

The module imports nothing of phongref: :func:`compare_in_copy` runs in a
worker process and imports phongref from the mutated copy.
"""

from __future__ import annotations

import shutil
from dataclasses import dataclass
from pathlib import Path

#: The size most mutants are compared at (the setups' own spp): small, for speed.
SMALL = ("--width", "64", "--height", "48")
#: A render large enough for the numba kernels (512² samples: kernels_pay), for their mutants.
KERNELS = ("--width", "128", "--height", "128", "--spp", "16")


@dataclass(frozen=True)
class Mutant:
    """One deliberate error.

    Attributes
    ----------
    name
        A short unique id.
    covers
        What it breaks: ``models.NAME`` for a function of :mod:`phongref.models`,
        else the convention (``facing rule``, ``ray offset``, …).
    file
        The file it changes, relative to the ``phongref`` package (``native/lights.py``).
    old, new
        The exact text replaced (it must occur exactly once in ``file``) and its replacement.
    description
        What the error is, in one line.
    setups
        The setups on which it must be caught (at least one of them fails).
    args
        The size options of the comparison.
    against
        ``"mitsuba"`` (a fresh render, label-aware) or ``"reference"`` (the stored
        Mitsuba image at the setup's own size; ``args`` are then ignored).
    equivalent
        Why no honest setup can catch it, for a mutant that changes nothing
        observable; its setups must then pass. Empty for every other mutant.
    gap
        Why the comparison does not catch it although it changes what its
        setups show: a known blind spot of the comparison, pinned (its setups
        must pass now, so that the day they fail the entry is made a plain one).
    """

    name: str
    covers: str
    file: str
    old: str
    new: str
    description: str
    setups: tuple[str, ...]
    args: tuple[str, ...] = SMALL
    against: str = "mitsuba"
    equivalent: str = ""
    gap: str = ""


M = Mutant

MODELS = "models.py"
LIGHTS = "native/lights.py"
TEXTURES = "native/textures.py"
SHAPES = "native/shapes.py"
SHADING = "native/shading.py"
WHITTED = "native/whitted.py"
CAMERA = "native/camera.py"
KERNEL_FILE = "native/kernels.py"


MUTANTS: tuple[Mutant, ...] = (
    # --- phongref/models.py: one or more per public function --------------------------------------
    M("dot_z", "models.dot", MODELS,
      "a[..., 1] * b[..., 1] + a[..., 2] * b[..., 2]",
      "a[..., 1] * b[..., 1] + a[..., 2] * b[..., 2] * 1.0001",
      "every dot product's z term 1e-4 too large",
      ("diffuse",)),
    M("emission", "models.emission", MODELS,
      "    return np.asarray(ki)\n",
      "    return np.asarray(ki) * 1.0001\n",
      "emission ki 1e-4 too bright",
      ("emissive",)),
    M("ambient", "models.ambient", MODELS,
      "return np.asarray(Od) * _scalar(ka) * np.asarray(Ia)",
      "return np.asarray(Od) * _scalar(ka) * np.asarray(Ia) * 1.0001",
      "ambient term 1e-4 too bright",
      ("ambient",)),
    M("lambert_kd", "models.lambert_diffuse", MODELS,
      "scale = np.asarray(fatt) * np.asarray(kd) * np.fmax(N_dot_L, 0)",
      "scale = np.asarray(fatt) * np.asarray(kd) * 1.0001 * np.fmax(N_dot_L, 0)",
      "kd × 1.0001 (the reviewer's first mutant)",
      ("diffuse",)),
    M("lambert_no_clamp", "models.lambert_diffuse", MODELS,
      "np.asarray(kd) * np.fmax(N_dot_L, 0)",
      "np.asarray(kd) * np.abs(N_dot_L)",
      "|N·L| instead of max(N·L, 0): a surface turned away from the light is lit",
      ("diffuse",)),
    M("fatt_none", "models.fatt_none", MODELS,
      "return np.ones_like(np.asarray(d))",
      "return np.ones_like(np.asarray(d)) * 0.9999",
      "fatt = 0.9999 instead of 1 for an unattenuated point light",
      ("attenuation_none",)),
    M("fatt_inverse_square", "models.fatt_inverse_square", MODELS,
      "return 1 / (d * d)",
      "return 1 / (d * d * 1.0001)",
      "1/d² 1e-4 too dark",
      ("attenuation_inverse_square",)),
    M("fatt_foley_quadratic", "models.fatt_foley", MODELS,
      "np.minimum(1 / (c1 + c2 * d + c3 * d * d), 1)",
      "np.minimum(1 / (c1 + c2 * d + c3 * d * d * 1.001), 1)",
      "Foley's c3·d² term 1e-3 too large",
      ("attenuation_foley",)),
    M("fatt_foley_no_clamp", "models.fatt_foley", MODELS,
      "np.minimum(1 / (c1 + c2 * d + c3 * d * d), 1)",
      "1 / (c1 + c2 * d + c3 * d * d)",
      "Foley's attenuation without its min(·, 1) (the reviewer's ninth mutant, uncaught before)",
      ("attenuation_foley_near",)),
    M("depth_cue_factor", "models.depth_cue_factor", MODELS,
      "return (s_near + w * (s_far - s_near)).astype(d.dtype, copy=False)",
      "return (s_near + w * (s_far - s_near) * 1.001).astype(d.dtype, copy=False)",
      "the depth-cue factor's fall-off × 1.001 (the reviewer's)",
      ("depth_cue",)),
    M("depth_cue_no_clip", "models.depth_cue_factor", MODELS,
      "w = np.clip((d - near) / (far - near), 0, 1)",
      "w = np.clip((d - near) / (far - near), 0, 2)",
      "so not held at s_far beyond the far distance",
      ("depth_cue",)),
    M("depth_cue_blend", "models.depth_cue", MODELS,
      "return (np.asarray(I) - Idc) * _scalar(so) + Idc",
      "return (np.asarray(I) - Idc) * _scalar(so) + Idc * 1.0001",
      "the fog colour Idc 1e-4 too bright in the blend",
      ("depth_cue",)),
    M("reflect_dot_view", "models.reflect_dot_view", MODELS,
      "return 2 * np.asarray(N_dot_L) * N_dot_V - L_dot_V",
      "return 2 * np.asarray(N_dot_L) * N_dot_V - 1.0001 * L_dot_V",
      "R·V with L·V 1e-4 too large",
      ("phong",)),
    M("halfway_dot_normal", "models.halfway_dot_normal", MODELS,
      "np.sqrt(2 + 2 * np.asarray(L_dot_V))",
      "np.sqrt(2.0001 + 2 * np.asarray(L_dot_V))",
      "|L + V| slightly too long in N·H",
      ("blinn",)),
    M("phong_exponent", "models.phong_specular", MODELS,
      "lobe = _lit_power(np.fmin(np.fmax(R_dot_V, 0), 1), np.asarray(n), np.asarray(N_dot_L) > 0)",
      "lobe = _lit_power(np.fmin(np.fmax(R_dot_V, 0), 1), np.asarray(n) * 1.001, np.asarray(N_dot_L) > 0)",
      "specular exponent n × 1.001 (the reviewer's)",
      ("phong",)),
    M("phong_lit_behind", "models.phong_specular", MODELS,
      "np.asarray(n), np.asarray(N_dot_L) > 0)",
      "np.asarray(n), np.asarray(N_dot_L) > -2)",
      "the highlight not gated by N·L > 0 (a light behind the surface still makes one)",
      ("phong_backlight",)),
    M("phong_ks", "models.phong_specular", MODELS,
      "scale = np.asarray(fatt) * np.asarray(ks) * lobe",
      "scale = np.asarray(fatt) * np.asarray(ks) * 1.0001 * lobe",
      "ks × 1.0001",
      ("phong",)),
    M("lit_power_skip", "models.phong_specular", MODELS,
      "rows = np.flatnonzero((flat > 0) & (flat < 1))",
      "rows = np.flatnonzero((flat > 0) & (flat < 0.999))",
      "_lit_power leaves cosines in [0.999, 1) unraised (the highlight's peak)",
      ("phong",)),
    M("lit_power_underflow", "models.phong_specular", MODELS,
      "underflow = dtype(np.log2(np.finfo(dtype).smallest_subnormal) - 3)",
      "underflow = dtype(np.log2(np.finfo(dtype).smallest_subnormal) + 24)",
      "_lit_power skips powers below 2**-125 instead of 2**-152",
      ("phong", "blinn", "phong_coloured"),
      equivalent="it changes a sample by less than ks·Ip·2**-125 (< 3e-38) absolute, far below every "
                 "threshold (the finest: 1e-5 of the image's maximum); the cut-off is a speed "
                 "optimisation, and its exact place is not observable"),
    M("bary_skew", "models.barycentric_interpolation", MODELS,
      "b1, b2 = bary[..., 0:1], bary[..., 1:2]",
      "b1, b2 = bary[..., 0:1] + 1e-4, bary[..., 1:2]",
      "Gouraud barycentrics skewed by 1e-4 (the reviewer's)",
      ("mesh_sphere_8x6_gouraud",)),
    M("phong_normal_unnormalised", "models.phong_normal", MODELS,
      "return n / np.sqrt(dot(n, n))[..., None]",
      "return n / np.sqrt(dot(n, n) + 1e-4)[..., None]",
      "the interpolated normal not quite renormalised",
      ("mesh_sphere_8x6",)),
    M("flat_point", "models.flat_point", MODELS,
      "return (c[..., 0, :] + c[..., 1, :] + c[..., 2, :]) * third",
      "return (c[..., 0, :] + c[..., 1, :] + c[..., 1, :]) * third",
      "flat shading evaluated at (p0 + 2·p1)/3 instead of the centroid",
      ("mesh_sphere_8x6_flat",)),
    M("flat_point_third", "models.flat_point", MODELS,
      "third = c.dtype.type(1 / 3) if np.issubdtype(c.dtype, np.floating) else 1 / 3",
      "third = 1 / 3",
      "the centroid's ⅓ in float64 instead of the array's float32",
      ("mesh_sphere_8x6_flat", "teapot_flat"),
      equivalent="only a centroid whose float32 rounding decides a texture cell (a flat, textured mesh "
                 "with vertices on cell boundaries) can tell: no flat mesh in the setups is textured"),
    M("flat_vertex_normal", "flat shading: the face normal", SHADING,
      "        n = mesh.face_normals\n",
      "        n = mesh.normals[mesh.faces[:, 0]]\n",
      "flat shading with its first vertex's normal instead of the face normal",
      ("mesh_sphere_8x6_flat",)),
    M("bump_gradient", "models.blinn_bump_normal", MODELS,
      "N = np.cross(Pu, Pv) + Fu * np.cross(n, Pv) - Fv * np.cross(n, Pu)",
      "N = np.cross(Pu, Pv) + 1.01 * Fu * np.cross(n, Pv) - 1.01 * Fv * np.cross(n, Pu)",
      "bump gradients × 1.01 (the reviewer's)",
      ("bump_sine",)),
    M("bump_fv_sign", "models.blinn_bump_normal", MODELS,
      "- Fv * np.cross(n, Pu)",
      "+ Fv * np.cross(n, Pu)",
      "Blinn's Fv term with the wrong sign",
      ("bump_sine",)),
    M("coordinate_system", "models.coordinate_system", MODELS,
      "s = np.stack([1 + sign * a * x * x, sign * b, -sign * x], axis=-1)",
      "s = np.stack([1 + sign * a * x * x, sign * b, sign * x], axis=-1)",
      "Duff's first tangent with its z component negated",
      ("bake_low_mapped", "normal_map_plane_sphere"),
      equivalent="the renderer uses coordinate_system only where dp_du is exactly zero: at a sphere's "
                 "pole (x = y = 0 exactly, which no sample meets) and on a mesh triangle with collinear "
                 "uvs (det = 0: none in any setup's mesh; bake.py's use reaches no render)"),
    M("tangent_frame_no_gram_schmidt", "models.tangent_frame", MODELS,
      "s = dp_du - n * np.sum(n * dp_du, axis=-1, keepdims=True)",
      "s = dp_du - 0 * n",
      "the normal map's s = dp_du without projecting it onto the tangent plane",
      ("bake_low_mapped",)),
    M("tangent_frame_t", "models.tangent_frame", MODELS,
      "return s, np.cross(n, s)",
      "return s, np.cross(s, n)",
      "t = s × n instead of n × s (the map's y flipped)",
      ("normal_map_plane_sphere",)),
    M("normal_map_swap", "models.normal_map_normal", MODELS,
      "n_l[..., :1] * s + n_l[..., 1:2] * t",
      "n_l[..., 1:2] * s + n_l[..., :1] * t",
      "a normal map's x and y swapped (the reviewer's)",
      ("normal_map_plane_sphere",)),
    M("reflect", "models.reflect", MODELS,
      "return d - 2 * np.sum(d * n, axis=-1, keepdims=True) * n",
      "return d - 2.001 * np.sum(d * n, axis=-1, keepdims=True) * n",
      "the mirror direction slightly off (2.001 instead of 2)",
      ("whitted_mirrors",)),
    M("refract", "models.refract", MODELS,
      "T = eta[..., None] * d + (eta * cos_i - cos_t)[..., None] * n",
      "T = eta[..., None] * d + (eta * cos_i - 1.001 * cos_t)[..., None] * n",
      "Snell's transmitted direction slightly off",
      ("whitted_refraction",)),
    M("refract_tir", "models.refract", MODELS,
      "tir = sin2_t > 1.0",
      "tir = sin2_t > 0.9",
      "total internal reflection declared before the critical angle",
      ("whitted_tir", "whitted_refraction")),
    M("fresnel_s_only", "models.fresnel_dielectric", MODELS,
      "0.5 * (rs * rs + rp * rp)",
      "rs * rs",
      "Fresnel reflectance of s-polarised light only (the reviewer's)",
      ("whitted_refraction",)),
    M("fresnel_offset", "models.fresnel_dielectric", MODELS,
      "0.5 * (rs * rs + rp * rp)",
      "0.5 * (rs * rs + rp * rp) + 1e-3",
      "Fresnel reflectance + 1e-3 (the reviewer's)",
      ("whitted_refraction",)),
    # --- conventions of the native code paths ----------------------------------------------------
    M("facing_none", "facing rule", "native/hits.py",
      "return ns * np.where(facing < 0, np.float32(-1), np.float32(1))[:, None]",
      "return ns * np.where(facing < 0, np.float32(1), np.float32(1))[:, None]",
      "surfaces one-sided: the shading normal never turned to face the viewer",
      # (Inside whitted_refraction's glass too, but its flips there count as ties of rounding.)
      ("mesh_sphere_8x6_gouraud",)),
    M("facing_by_ng", "facing rule", "native/hits.py",
      "facing = ns[:, 0] * v[:, 0] + ns[:, 1] * v[:, 1] + ns[:, 2] * v[:, 2]",
      "facing = self.ng[:, 0] * v[:, 0] + self.ng[:, 1] * v[:, 1] + self.ng[:, 2] * v[:, 2]",
      "the geometric normal, not the shading normal, decides which side faces the viewer",
      ("mesh_sphere_8x6",)),
    M("offset_none", "ray offset", LIGHTS,
      "return P + ng * ((1 + largest) * RAY_EPSILON * side)[:, None]",
      "return P + ng * ((1 + largest) * RAY_EPSILON * side * 0)[:, None]",
      "shadow and secondary rays leave from the hit point itself (no offset)",
      ("shadows",)),
    M("offset_one_side", "ray offset", LIGHTS,
      "side = np.where(dot(ng, towards) < 0, f32(-1), f32(1))",
      "side = np.where(dot(ng, towards) < 0, f32(1), f32(1))",
      "the offset always along +ng, whatever side the new ray leaves to",
      ("whitted_refraction",)),
    M("offset_epsilon", "ray offset", LIGHTS,
      "RAY_EPSILON = f32(2.0**-24 * 1500)",
      "RAY_EPSILON = f32(2.0**-24 * 15000)",
      "RayEpsilon 10× Mitsuba's",
      ("whitted_mirrors",)),
    M("offset_unscaled", "ray offset", LIGHTS,
      "((1 + largest) * RAY_EPSILON * side)",
      "((1 + 0 * largest) * RAY_EPSILON * side)",
      "the offset not scaled by (1 + max|p|)",
      ("whitted_tinyraytracer",)),
    M("shadow_epsilon", "ray offset", LIGHTS,
      "SHADOW_EPSILON = f32(2.0**-24 * 15000)",
      "SHADOW_EPSILON = f32(0)",
      "shadow rays run all the way to the light (no ShadowEpsilon)",
      ("attenuation_foley_near",)),
    M("directional_sign", "directional light direction", LIGHTS,
      "    if directional:\n        L = -np.asarray(light.direction, f32)",
      "    if directional:\n        L = np.asarray(light.direction, f32)",
      "a directional light's L = +direction (towards where the light goes, not where it comes from)",
      ("diffuse_ambient",)),
    M("directional_shadow_sign", "directional light direction", LIGHTS,
      "        L = -np.asarray(light.direction, f32) / f32(norm(np.asarray(light.direction, float)))\n"
      "        return geometry.occluded(",
      "        L = np.asarray(light.direction, f32) / f32(norm(np.asarray(light.direction, float)))\n"
      "        return geometry.occluded(",
      "a directional light's shadow rays cast away from the light",
      ("shadows",)),
    M("light_label_no_shadow", "labels: lights seen", SHADING,
      "seen[:, j] = lit if blocked is None else lit & ~blocked",
      "seen[:, j] = lit",
      "a light's label ignores its shadow ray (shadow edges vanish from the labels)",
      # Labels decide only where the values differ: it takes a sample whose shadow ray falls
      # differently in the two renderers, which this size has (one, on the torus's own shadow).
      ("mesh_shadows",), args=("--width", "160", "--height", "120")),
    M("bump_no_turn", "bump: normal turned to ng's side", SHADING,
      "ns[rows] = n2 * np.where(side == 0, 1.0, side)",
      "ns[rows] = n2",
      "a bumped normal not turned to the side of the geometric normal (inward on a sphere)",
      ("bump_sine",)),
    M("bump_light_rule", "bump: both normals see the light", SHADING,
      "N_dot_L = N_dot_L * (dot(surface_ns, L) * dot(hits.ns, L) > 0)",
      "N_dot_L = N_dot_L * (dot(surface_ns, L) * dot(hits.ns, L) > -1)",
      "a bumped point lit even where the light is below the surface's own tangent plane",
      ("bump_noise",)),
    M("depth_cue_ray_t", "depth cue distance from the eye", SHADING,
      "so = models.depth_cue_factor(np.sqrt(dot(to_eye, to_eye)), ",
      "so = models.depth_cue_factor(hits.t, ",
      "depth cueing by the hit's t instead of its distance from the eye (flat and Gouraud "
      "evaluation points have t = 0)",
      ("depth_cue_meshes",)),
    M("procedural_sine", "bump: procedural height", "heights.py",
      "return amplitude * su * sv, amplitude * a * cu * sv, amplitude * b * su * cv",
      "return amplitude * su * sv, amplitude * a * cu * sv, amplitude * b * su * cv * 1.01",
      "the sine height's v slope 1 % too steep",
      ("bump_sine",)),
    M("procedural_noise_fade", "bump: procedural height", "heights.py",
      "return 30 * t * t * (t - 1) * (t - 1)",
      "return 30.3 * t * t * (t - 1) * (t - 1)",
      "the noise's fade slope 1 % too steep",
      ("bump_noise",)),
    M("background", "background", "native/pipeline.py",
      "radiance[:] = tables.background[:, None]",
      "radiance[:] = tables.background[:, None] * f32(1.0001)",
      "the background of camera rays that miss 1e-4 too bright",
      ("depth_cue",)),
    # Textures (phongref/native/textures.py).
    M("wrap_repeat", "texture wrap: repeat", TEXTURES,
      "        return np.mod(i, n)\n",
      "        return np.clip(i, 0, n - 1)\n",
      "repeat wraps as clamp (the bilinear cell across the seam reads the edge texel)",
      ("texture_wrap",)),
    M("wrap_clamp", "texture wrap: clamp", TEXTURES,
      "return np.clip(i, 0, n - 1)",
      "return np.clip(i, 0, n - 2)",
      "clamp holds the last texel but one",
      ("texture_wrap",)),
    M("wrap_mirror", "texture wrap: mirror", TEXTURES,
      "return np.where(i >= n, 2 * n - 1 - i, i)",
      "return np.where(i >= n, 2 * n - 2 - i, i)",
      "mirror without repeating the edge texel (n−1 then n−2 past the edge, instead of n−1 twice)",
      ("texture_wrap",)),
    M("nearest_round", "texture filter: nearest", TEXTURES,
      "x = _wrap(np.floor(u * f32(w)).astype(np.int64), w, tex.wrap)",
      "x = _wrap(np.floor(u * f32(w) + f32(0.5)).astype(np.int64), w, tex.wrap)",
      "nearest rounds u'·W instead of taking its floor",
      ("texture_wrap",)),
    M("bilinear_centre", "texture filter: bilinear texel centres", TEXTURES,
      "x, y = u * f32(w) - f32(0.5), v * f32(h) - f32(0.5)",
      "x, y = u * f32(w), v * f32(h) - f32(0.5)",
      "bilinear without the half-texel shift in u (texels at their corners)",
      ("texture_wrap",)),
    M("bitmap_v_flip", "texture: no v flip", TEXTURES,
      "x, y = u * f32(w) - f32(0.5), v * f32(h) - f32(0.5)",
      "x, y = u * f32(w) - f32(0.5), (1 - v) * f32(h) - f32(0.5)",
      "a bitmap's rows flipped (row 0 at v = 1)",
      ("texture_wrap",)),
    M("checkerboard_parity", "texture: checkerboard", TEXTURES,
      "first = (u - np.floor(u) > 0.5) == (v - np.floor(v) > 0.5)",
      "first = (u - np.floor(u) > 0.5) != (v - np.floor(v) > 0.5)",
      "the checkerboard's two colours swapped",
      ("texture_checkerboard",)),
    M("luminance", "texture: luminance of a scalar field", TEXTURES,
      "LUMINANCE = np.array([0.212671, 0.715160, 0.072169])",
      "LUMINANCE = np.array([0.072169, 0.715160, 0.212671])",
      "a scalar read from a colour texture weighs R and B swapped",
      ("texture_wrap",)),
    M("height_gradient", "bump: bitmap height slope", TEXTURES,
      "du = ((1 - fy) * (b - a) + fy * (d - c)) * (w * tex.scale[0])",
      "du = ((1 - fy) * (b - a) + fy * (d - c)) * (w * tex.scale[0] * 1.01)",
      "a height map's u slope 1 % too steep",
      ("bump_plane_sphere",)),
    M("texel_cell_label", "labels: texel cell", TEXTURES,
      "return (np.mod(x, 4096) + 4096 * np.mod(y, 4096)).astype(np.int32)",
      "return (np.mod(x, 4096) + 0 * np.mod(y, 4096)).astype(np.int32)",
      "the texel-cell label forgets the row (cell edges along u vanish from the labels)",
      # Labels decide only where the values differ: a sample that flips on a lost cell edge.
      ("bump_plane_sphere",), args=("--width", "97", "--height", "61")),
    # The uv of spheres and rectangles, and their tangents (phongref/native/shapes.py).
    M("sphere_u", "sphere uv", SHAPES,
      "u = np.where(phi < 0, phi + 2 * np.pi, phi) / (2 * np.pi)",
      "u = 1 - np.where(phi < 0, phi + 2 * np.pi, phi) / (2 * np.pi)",
      "a sphere's u running the other way round",
      ("texture_checkerboard",)),
    M("sphere_v", "sphere uv", SHAPES,
      "            v = unit_angle_z(q) / np.pi",
      "            v = 1 - unit_angle_z(q) / np.pi",
      "a sphere's v measured from −z",
      ("texture_checkerboard",)),
    M("sphere_v_arccos", "sphere uv", SHAPES,
      "            v = unit_angle_z(q) / np.pi",
      "            v = np.arccos(np.clip(q[:, 2], -1, 1)) / np.pi",
      "v = arccos(q_z)/π in float32, which rounds to 0 near a pole (the bug fixed in 5309835)",
      ("bump_sine",), args=("--width", "97", "--height", "61", "--spp", "9")),
    M("rectangle_v", "rectangle uv", SHAPES,
      "u, v = (xy[0] + 1) / 2, (xy[1] + 1) / 2",
      "u, v = (xy[0] + 1) / 2, (1 - xy[1]) / 2",
      "a rectangle's v running from its top",
      ("texture_checkerboard",)),
    M("sphere_pv", "sphere tangents", SHAPES,
      "np.stack([q[:, 2] * cos_phi, q[:, 2] * sin_phi, -rxy],",
      "np.stack([q[:, 2] * cos_phi, q[:, 2] * sin_phi, rxy],",
      "a sphere's ∂P/∂v with its z component negated",
      ("bump_sine",)),
    M("rectangle_pu", "rectangle tangents", SHAPES,
      "Pu[rows] = transform_vectors(m, np.array([2.0, 0.0, 0.0]))",
      "Pu[rows] = transform_vectors(m, np.array([2.04, 0.0, 0.0]))",
      "a rectangle's ∂P/∂u 2 % too long",
      ("bump_sine", "bump_plane_sphere")),
    M("face_winding", "triangle winding", SHAPES,
      "cross = np.cross(v[f[:, 1]] - v[f[:, 0]], v[f[:, 2]] - v[f[:, 0]])",
      "cross = np.cross(v[f[:, 2]] - v[f[:, 0]], v[f[:, 1]] - v[f[:, 0]])",
      "a triangle's geometric normal against its winding",
      # Only refraction reads which side was hit (Snell's η): the local models turn N to the viewer.
      ("whitted_tir",)),
    M("mesh_dp_du", "mesh tangents", SHAPES,
      "dp_du = np.where(ok, (duv1[:, 1:2] * dp0 - duv0[:, 1:2] * dp1) * inv, fs)",
      "dp_du = np.where(ok, (duv1[:, 1:2] * dp0 + duv0[:, 1:2] * dp1) * inv, fs)",
      "a triangle's dp_du from its uvs with a wrong sign",
      ("bake_low_mapped",)),
    # The camera (phongref/native/camera.py).
    M("fov_vertical", "camera fov axis", CAMERA,
      "tan_half = float(tan(math.radians(camera.fov) / 2))",
      "tan_half = float(tan(math.radians(camera.fov) / 2)) * width / height",
      "the field of view taken as vertical (Mitsuba's fov_axis = 'y')",
      ("diffuse",)),
    M("pixel_corners", "camera pixel centres", CAMERA,
      "return (np.arange(k, dtype=np.float64) + 0.5) / k",
      "return (np.arange(k, dtype=np.float64) + 0.25) / k",
      "strata sampled a quarter stratum off their centres",
      ("diffuse",)),
    M("camera_mirrored", "camera handedness", CAMERA,
      "x = (tan_half * (1 - 2 * sx))",
      "x = (tan_half * (2 * sx - 1))",
      "the image mirrored left–right (camera +x to the right)",
      ("shadows",)),
    # The box filter: shared by both sides of the sample-wise comparison (both SampleImages are
    # filtered by phongref.native.film.box_filter), so only the stored references, filtered by
    # Mitsuba's own film, can catch it.
    M("box_filter_samples", "box filter", "native/film.py",
      "return (blocks.sum(axis=(1, 3), dtype=np.float64) / (k * k)).astype(samples.dtype)",
      "return (blocks.sum(axis=(1, 3), dtype=np.float64) / (k * k - 1e-3)).astype(samples.dtype)",
      "a Whitted render's pixels (the mean of its kept samples) 2.5e-4 too bright",
      ("whitted_mirrors",), against="reference"),
    M("box_filter_tile", "box filter", "native/pipeline.py",
      "band = radiance.reshape(3, k * k, -1).sum(axis=1) * f32(1 / (k * k))",
      "band = radiance.reshape(3, k * k, -1).sum(axis=1) * f32(1.0001 / (k * k))",
      "the render's box filter (numpy tiles) 1e-4 too bright",
      ("phong",), against="reference"),
    M("box_filter_kernel", "box filter", KERNEL_FILE,
      "            out[i, c, 0] = a0 * scale\n",
      "            out[i, c, 0] = a0 * scale * np.float32(1.0001)\n",
      "the render's box filter (numba film_tile, ≥ 512² samples) 1e-4 too bright in red",
      ("problem_silhouette",), against="reference"),
    # The Whitted tree (phongref/native/whitted.py).
    M("whitted_depth", "Whitted max_depth", WHITTED,
      "if depth + 1 > scene.render.max_depth:",
      "if depth + 2 > scene.render.max_depth:",
      "the ray tree cut one level short of max_depth",
      ("whitted_mirrors",)),
    M("whitted_min_weight", "Whitted min_weight", WHITTED,
      "live_r = (wr.max(axis=1) > 0) & (wr.max(axis=1) >= f32(scene.render.min_weight))",
      "live_r = (wr.max(axis=1) > 0) & (wr.min(axis=1) >= f32(scene.render.min_weight))",
      "a reflected ray dropped by its smallest channel instead of its largest",
      ("whitted_min_weight",)),
    M("whitted_eta", "Whitted: Snell's side", WHITTED,
      "eta = np.where(entering, 1.0 / ior[m], ior[m])",
      "eta = np.where(entering, ior[m], 1.0 / ior[m])",
      "η inverted: entering glass as if leaving it",
      ("whitted_refraction",)),
    M("whitted_tir_share", "Whitted: TIR share", WHITTED,
      "wr = np.where(tir[:, None], wr + wt, wr)",
      "wr = np.where(tir[:, None], wr, wr)",
      "at total internal reflection the transmitted share is lost",
      # whitted_tir's glass is Fresnel's (F = 1 there: nothing to lose); whitted_1980's shell has kt.
      ("whitted_1980",)),
    M("node_hash_constant", "labels: node_hash", WHITTED,
      "h ^= h >> u(15)",
      "h ^= h >> u(16)",
      "the ray-tree label's final mix shifted by 16 instead of 15",
      # Every label then differs from Mitsuba's: each sample whose value differs by more than the
      # flip tolerance (a few, through the mirrors) becomes an unexplained flip.
      ("whitted_mirrors",)),
    M("node_hash_lights", "labels: node_hash", WHITTED,
      "        h ^= lights.astype(u) * u(0x27D4EB2F)\n",
      "",
      "the ray-tree label forgets which lights each node sees",
      ("whitted_mirrors",)),
    M("whitted_path", "labels: ray-tree path", WHITTED,
      "children_p.append(path[idx[rows]] * np.uint32(2) + np.uint32(branch))",
      "children_p.append(path[idx[rows]] * np.uint32(2) + np.uint32(1 - branch))",
      "the tree path numbers reflected children 2c + 1 and refracted 2c",
      ("whitted_refraction",)),
    # The numba kernels of large renders (≥ 512² samples).
    M("kernel_offset", "ray offset (kernel)", KERNEL_FILE,
      "    eps = np.float32(2.0**-24 * 1500)  # lights.RAY_EPSILON\n",
      "    eps = np.float32(0)  # lights.RAY_EPSILON\n",
      "the shadow-ray kernel leaves from the hit point itself",
      ("mesh_shadows",), args=KERNELS),
    M("kernel_facing", "facing rule (kernel)", KERNEL_FILE,
      "s = _MINUS_ONE if nx * vx + ny * vy + nz * vz < _ZERO else _ONE",
      "s = _ONE",
      "the hit kernel never turns the normal to face the viewer",
      # Only a Whitted ray inside glass sees an analytic surface from behind.
      ("whitted_refraction",), args=KERNELS),
)


# --- Applying a mutant, and the comparison in a worker process -----------------------------------


def check(mutant: Mutant, package: Path) -> str:
    """The text of the mutant's file in ``package``; AssertionError unless its old text occurs exactly once."""
    path = package / mutant.file
    text = path.read_text(encoding="utf-8")
    count = text.count(mutant.old)
    if count != 1:
        raise AssertionError(f"{path}: mutant {mutant.name!r}: its old text occurs {count} times, not once; "
                             "tests/mutants.py must follow the code")
    return text


def apply(mutant: Mutant, package: Path) -> None:
    """Replace the mutant's text in ``package`` (a copy); its old text must occur exactly once."""
    text = check(mutant, package)
    path = package / mutant.file
    path.write_text(text.replace(mutant.old, mutant.new), encoding="utf-8")
    for stale in (path.parent / "__pycache__").glob(f"{path.stem}.*.pyc"):
        stale.unlink()


def copy_package(source: Path, root: Path) -> Path:
    """``source`` copied to ``root/phongref`` with its mtimes, caches included; the copy.

    numba's cache index and Python's bytecode check each source file's mtime
    and size, which the copy keeps: only a mutated module compiles again
    (:func:`apply` removes its bytecode).
    """
    dest = root / "phongref"
    shutil.copytree(source, dest)
    return dest


def compare_argv(names: tuple[str, ...], against: str, args: tuple[str, ...]) -> list[str]:
    """The ``phongref compare`` arguments (sizes only against a fresh Mitsuba render)."""
    return ["compare", *names, "--against", against, "--json", *(args if against == "mitsuba" else ())]


def compare_in_copy(root: str, argv: list[str], env: dict[str, str], template: str = "",
                    mutant: Mutant | None = None) -> tuple[int | None, str, str, float]:
    """``phongref`` ``argv`` with the package under ``root`` imported: ``(exit code, stdout, stderr, s)``.

    Runs in a fresh worker process forked from a server that imported only
    third-party modules (numpy, Mitsuba, colour-science, …: ~3 s a process
    otherwise), so phongref is imported here, from ``root`` (checked). With
    ``template`` and ``mutant``, ``root`` is first made a copy of the
    package ``template`` with the mutant applied (and removed afterwards).
    The exit code is None where the command crashed (its traceback on stderr);
    ``s`` is the seconds it took.
    """
    import contextlib
    import io
    import os
    import sys
    import time
    import traceback

    t0 = time.perf_counter()
    os.environ.update(env)
    out, err = io.StringIO(), io.StringIO()
    code = None
    try:
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            try:
                if mutant is not None:
                    apply(mutant, copy_package(Path(template), Path(root)))
                else:  # the control: its bytecode, kept in the template, spares each mutant compiling it
                    sys.dont_write_bytecode = False
                sys.path.insert(0, root)
                import phongref

                where = Path(phongref.__file__).resolve()
                if not where.is_relative_to(Path(root).resolve()):
                    raise RuntimeError(f"phongref was imported from {where}, not from the copy in {root}")
                from phongref import cli

                code = cli.main(argv)
            except BaseException:  # noqa: BLE001 - a crash is reported, not raised in the pool
                traceback.print_exc()
    finally:
        if mutant is not None:
            shutil.rmtree(root, ignore_errors=True)
    return code, out.getvalue(), err.getvalue(), time.perf_counter() - t0


if __name__ == "__main__":  # (here, not in test_mutants: each worker imports the main module again)
    import test_mutants

    test_mutants.main()
