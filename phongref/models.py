"""The local illumination models of the lecture, one function per equation.

Conventions (colour-science style): colours are linear RGB on the last axis,
shape ``(..., 3)``; scalar quantities (coefficients, cosines, distances) have
shape ``(...)`` and broadcast against them. Vectors are on the last axis too.
Nothing is clamped here: clamping happens only when a display image is
written.

References
----------
Foley, van Dam, Feiner, Hughes, *Computer Graphics: Principles and Practice*,
2nd ed., Addison-Wesley 1990, chapter 16 ("Illumination and Shading").
Blinn, "Models of light reflection for computer synthesized pictures",
SIGGRAPH 1977.
Gouraud, "Continuous shading of curved surfaces", IEEE Trans. Computers
C-20(6), 1971. Phong, "Illumination for computer generated pictures",
CACM 18(6), 1975.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from phongref.elementary import pow as epow
from phongref.elementary import powf

__all__ = [
    "dot",
    "emission",
    "ambient",
    "lambert_diffuse",
    "fatt_none",
    "fatt_inverse_square",
    "fatt_foley",
    "depth_cue_factor",
    "depth_cue",
    "reflect_dot_view",
    "halfway_dot_normal",
    "phong_specular",
    "barycentric_interpolation",
    "phong_normal",
    "flat_point",
    "blinn_bump_normal",
    "coordinate_system",
    "tangent_frame",
    "normal_map_normal",
    "reflect",
    "refract",
    "fresnel_dielectric",
]


def _scalar(x: ArrayLike) -> np.ndarray:
    """A scalar quantity with a trailing axis so it broadcasts over RGB."""
    return np.asarray(x)[..., None]


def dot(a: ArrayLike, b: ArrayLike) -> np.ndarray:
    """Dot product over the last axis of two arrays of 3-vectors."""
    a, b = np.asarray(a), np.asarray(b)
    return a[..., 0] * b[..., 0] + a[..., 1] * b[..., 1] + a[..., 2] * b[..., 2]


def emission(ki: ArrayLike) -> np.ndarray:
    """Intensity of a self-luminous object, ``I = ki`` (Foley et al. eq. 16.1).

    Examples
    --------
    >>> emission([0.2, 0.4, 0.6])
    array([0.2, 0.4, 0.6])
    """
    return np.asarray(ki)


def ambient(Ia: ArrayLike, ka: ArrayLike, Od: ArrayLike) -> np.ndarray:
    """Ambient reflection ``Iλ = Iaλ·ka·Odλ`` (Foley et al. eqs. 16.2, 16.9).

    Parameters
    ----------
    Ia
        Ambient light intensity, RGB ``(..., 3)``.
    ka
        Ambient-reflection coefficient, ``(...)``.
    Od
        Object diffuse colour, RGB ``(..., 3)``.

    Examples
    --------
    >>> ambient([1.0, 1.0, 1.0], 0.3, [1.0, 0.5, 0.0])
    array([0.3 , 0.15, 0.  ])
    """
    # Per-sample arrays first: numpy then keeps their memory layout (fast).
    return np.asarray(Od) * _scalar(ka) * np.asarray(Ia)


def lambert_diffuse(Ip: ArrayLike, kd: ArrayLike, Od: ArrayLike, N_dot_L: ArrayLike,
                    fatt: ArrayLike = 1.0) -> np.ndarray:
    """Lambertian reflection ``Iλ = fatt·Ipλ·kd·Odλ·max(N·L, 0)`` (Foley et al. eqs. 16.4, 16.9).

    Parameters
    ----------
    Ip
        Light-source intensity, RGB ``(..., 3)``.
    kd
        Diffuse-reflection coefficient, ``(...)``.
    Od
        Object diffuse colour, RGB ``(..., 3)``.
    N_dot_L
        Cosine between the unit normal N and the unit direction L to the
        light, ``(...)``; clamped at 0 (a surface turned away gets nothing).
    fatt
        Light-source attenuation (:func:`fatt_foley` and friends), ``(...)``.

    Examples
    --------
    >>> lambert_diffuse([1.0, 1.0, 1.0], 0.5, [1.0, 1.0, 1.0], [1.0, 0.5, -0.2])
    array([[0.5 , 0.5 , 0.5 ],
           [0.25, 0.25, 0.25],
           [0.  , 0.  , 0.  ]])
    """
    # fmax, not maximum: an undefined (NaN) cosine contributes nothing.
    scale = np.asarray(fatt) * np.asarray(kd) * np.fmax(N_dot_L, 0)
    return np.asarray(Od) * _scalar(scale) * np.asarray(Ip)


def fatt_none(d: ArrayLike) -> np.ndarray:
    """No attenuation, ``fatt = 1`` (Foley et al. §16.1.5; directional lights)."""
    return np.ones_like(np.asarray(d))


def fatt_inverse_square(d: ArrayLike) -> np.ndarray:
    """Physical attenuation of a point light, ``fatt = 1/d²`` (Foley et al. §16.1.5)."""
    d = np.asarray(d)
    return 1 / (d * d)


def fatt_foley(d: ArrayLike, c1: float, c2: float, c3: float) -> np.ndarray:
    """Foley's attenuation ``fatt = min(1/(c1 + c2·d + c3·d²), 1)`` (Foley et al. eq. 16.8).

    The quadratic softens the 1/d² fall-off, and the clamp at 1 keeps a near
    light from amplifying.

    Examples
    --------
    >>> fatt_foley([0.5, 2.0], 0.25, 0.0, 0.25)
    array([1. , 0.8])
    """
    d = np.asarray(d)
    with np.errstate(over="ignore", divide="ignore"):  # 1/0 → inf, clamped to 1 below
        return np.minimum(1 / (c1 + c2 * d + c3 * d * d), 1)


def depth_cue_factor(d: ArrayLike, near: float, far: float, s_near: float, s_far: float) -> np.ndarray:
    """Depth-cue weight ``so`` (Foley et al. §16.1.6, eq. 16.11).

    ``so = s_far + (d − far)(s_near − s_far)/(near − far)`` between the two
    reference distances, ``s_near`` in front of ``near`` and ``s_far`` behind
    ``far``. Foley's z_f / z_b (front / back) are ``near`` / ``far`` here,
    measured as distance from the eye.
    """
    d = np.asarray(d)
    w = np.clip((d - near) / (far - near), 0, 1)
    return (s_near + w * (s_far - s_near)).astype(d.dtype, copy=False)


def depth_cue(I: ArrayLike, Idc: ArrayLike, so: ArrayLike) -> np.ndarray:
    """Depth cueing ``I'λ = so·Iλ + (1 − so)·Idcλ`` (Foley et al. eq. 16.11)."""
    # Written Idc + so·(I − Idc): the same blend, with the per-sample array first.
    Idc = np.asarray(Idc)
    return (np.asarray(I) - Idc) * _scalar(so) + Idc


def reflect_dot_view(N_dot_L: ArrayLike, N_dot_V: ArrayLike, L_dot_V: ArrayLike) -> np.ndarray:
    """``R·V = 2(N·L)(N·V) − L·V``: eq. 16.16 dotted with V, without forming R.

    Examples
    --------
    >>> float(reflect_dot_view(1.0, 1.0, 1.0))  # light, normal and viewer aligned
    1.0
    """
    return 2 * np.asarray(N_dot_L) * N_dot_V - L_dot_V


def halfway_dot_normal(N_dot_L: ArrayLike, N_dot_V: ArrayLike, L_dot_V: ArrayLike) -> np.ndarray:
    """``N·H = (N·L + N·V)/|L + V|`` with ``|L + V| = √(2 + 2 L·V)`` (Foley et al. eq. 16.19).

    Examples
    --------
    >>> float(halfway_dot_normal(0.0, 1.0, 0.0))  # L at 90° from V = N: H at 45°
    0.7071067811865475
    """
    return (np.asarray(N_dot_L) + N_dot_V) / np.sqrt(2 + 2 * np.asarray(L_dot_V))


def phong_specular(
    Ip: ArrayLike, ks: ArrayLike, Os: ArrayLike, R_dot_V: ArrayLike, n: ArrayLike, N_dot_L: ArrayLike,
    fatt: ArrayLike = 1.0,
) -> np.ndarray:
    """Phong's specular term ``Iλ = fatt·Ipλ·ks·Osλ·max(R·V, 0)^n`` (Foley et al. eqs. 16.14, 16.15).

    There is no highlight where ``N·L <= 0``: the light is behind the surface.
    Blinn's variant (Foley et al. §16.2.5; Blinn 1977) is the same term with
    ``N·H`` (:func:`halfway_dot_normal`) passed in place of ``R·V``; an
    exponent about 4× Phong's gives a similar highlight.

    Parameters
    ----------
    Ip
        Light-source intensity, RGB ``(..., 3)``.
    ks
        Specular-reflection coefficient, ``(...)``.
    Os
        Specular colour, RGB ``(..., 3)`` (white for plastic-like highlights).
    R_dot_V
        Cosine between the mirror direction R and the direction V to the
        viewer (:func:`reflect_dot_view`), or ``N·H`` for Blinn's variant,
        ``(...)``.
    n
        Specular-reflection exponent, ``(...)``, > 0.
    N_dot_L
        Cosine between N and L, ``(...)``.
    fatt
        Light-source attenuation, ``(...)``.

    Examples
    --------
    >>> phong_specular([1.0, 1.0, 1.0], 0.5, [1.0, 1.0, 1.0], 0.5, 2.0, 1.0)
    array([0.125, 0.125, 0.125])
    """
    # The cosine is kept in [0, 1] (above 1 only by rounding; NaN where L = -V
    # leaves H undefined), so the power never overflows before it is masked.
    lobe = _lit_power(np.fmin(np.fmax(R_dot_V, 0), 1), np.asarray(n), np.asarray(N_dot_L) > 0)
    scale = np.asarray(fatt) * np.asarray(ks) * lobe
    return np.asarray(Os) * _scalar(scale) * np.asarray(Ip)


def _power(c: np.ndarray, n: np.ndarray) -> np.ndarray:
    """``c**n`` in the precision of ``c`` and ``n``: :func:`phongref.elementary.powf` for float32, else
    :func:`phongref.elementary.pow` (numpy's power rounds differently on different CPUs)."""
    if np.result_type(c, n) == np.float32:
        return powf(c, n)
    return epow(c, n)


def _lit_power(c: np.ndarray, n: np.ndarray, lit: np.ndarray) -> np.ndarray:
    """``c**n · lit`` for cosines ``c`` in [0, 1] and exponents ``n > 0``, as :func:`_power` gives it.

    Most samples need no power: ``0**n = 0`` and ``1**n = 1``, unlit samples
    are 0, and where ``c**n`` is below an eighth of the smallest subnormal
    (``2**-152`` in float32) the power rounds to 0. Only the lit cosines in
    between are raised, by the same power (``tests/test_native_kernels.py``
    checks it against the whole array's); in a highlight of exponent 100
    that skips every cosine below 0.35.
    """
    c, lit = np.broadcast_arrays(c, lit)
    if c.ndim == 0 or np.broadcast_shapes(c.shape, n.shape) != c.shape:
        return _power(c, n) * lit
    # c in the power's precision, 0 where unlit.
    lobe = np.multiply(c, lit, dtype=np.result_type(c, n), order="C")
    flat = lobe.reshape(-1)  # a view (lobe is a new C-contiguous array)
    # (Indices, not a boolean mask: numpy gathers and scatters by index several times faster.)
    rows = np.flatnonzero((flat > 0) & (flat < 1))
    # A scalar n stays a scalar (the power's n = 2 is c·c, here as for the whole array).
    exponent = n if n.ndim == 0 else np.take(np.broadcast_to(n, c.shape).reshape(-1), rows)
    base = np.take(c.reshape(-1), rows)
    # c**n is below an eighth of the smallest subnormal (float32: 2**-149, and half of it rounds to 0)
    # where c < 2**(-152/n): the threshold's own rounding (float64) is far inside that margin (a
    # factor 8**(1/n) ≥ 1 + 2e-6 for n ≤ MAX_EXPONENT = 1e6). (log2 of a power of two is exact.)
    raised = np.zeros(base.shape, lobe.dtype)
    dtype = lobe.dtype.type
    underflow = dtype(np.log2(np.finfo(dtype).smallest_subnormal) - 3)
    big = np.flatnonzero(base >= epow(2.0, np.float64(underflow) / np.asarray(exponent, np.float64)))
    raised[big] = _power(np.take(base, big), exponent if n.ndim == 0 else np.take(exponent, big))
    flat[rows] = raised
    return lobe


def barycentric_interpolation(values: ArrayLike, bary: ArrayLike) -> np.ndarray:
    """``b0·v0 + b1·v1 + b2·v2`` with ``b0 = 1 − b1 − b2``: Gouraud's interpolation of intensities.

    Gouraud (1971; Foley et al. §16.2.4) interpolates the intensities computed
    at a polygon's vertices across it. ``values`` holds each sample's three
    corner values, shape ``(..., 3, C)``; ``bary`` the barycentrics
    ``(b1, b2)`` of the sample in its triangle, shape ``(..., 2)``. These are
    3-D (perspective-correct) barycentrics, as a ray caster finds them; Foley's
    scanline form, linear in screen space, differs on a receding surface.

    Examples
    --------
    >>> barycentric_interpolation([[[0.0], [1.0], [2.0]]], [[0.25, 0.5]]).tolist()
    [[1.25]]
    """
    values, bary = np.asarray(values), np.asarray(bary)
    b1, b2 = bary[..., 0:1], bary[..., 1:2]
    return (1 - b1 - b2) * values[..., 0, :] + b1 * values[..., 1, :] + b2 * values[..., 2, :]


def phong_normal(normals: ArrayLike, bary: ArrayLike) -> np.ndarray:
    """``N = normalize(Σ b_i·N_i)``: Phong's interpolated normal (Phong 1975; Foley et al. §16.2.5).

    ``normals`` holds each sample's three unit vertex normals ``(..., 3, 3)``;
    the model is then evaluated with N at every sample. Mitsuba forms its
    shading normal the same way.
    """
    n = barycentric_interpolation(normals, bary)
    return n / np.sqrt(dot(n, n))[..., None]


def flat_point(corners: ArrayLike) -> np.ndarray:
    """The point where flat shading evaluates the model: the triangle's centroid ``(p0 + p1 + p2)/3``.

    Flat (constant) shading evaluates the model once per polygon (Foley et
    al. §16.2.3) and leaves open where; phongref takes the centroid, with the
    face normal, so the value is the one at the polygon's mean point.
    ``corners`` is ``(..., 3, 3)``: three vertices per triangle (or three uvs,
    ``(..., 3, 2)``). The sum is multiplied by 1/3 rounded to the array's
    precision, as Mitsuba (drjit) divides by a constant, so that a centroid
    exactly on a texture's cell boundary falls on the same side in both.
    """
    c = np.asarray(corners)
    third = c.dtype.type(1 / 3) if np.issubdtype(c.dtype, np.floating) else 1 / 3
    return (c[..., 0, :] + c[..., 1, :] + c[..., 2, :]) * third


def blinn_bump_normal(n: ArrayLike, Pu: ArrayLike, Pv: ArrayLike, Fu: ArrayLike, Fv: ArrayLike) -> np.ndarray:
    """Blinn's perturbed normal ``N' = N + [Fu·(N × Pv) − Fv·(N × Pu)]/|N|`` (Blinn 1978, eq. 5).

    The surface ``P(u, v)`` is displaced by ``F(u, v)`` along its unit normal
    ``n``: ``P' = P + F·n``. To first order in F (Blinn's approximation) its
    normal is ``P'u × P'v = Pu × Pv + Fu·(n × Pv) − Fv·(n × Pu)``: Blinn's
    formula with ``N = Pu × Pv``, written with ``n`` so that it also holds
    where ``Pu × Pv`` points against the surface's normal (a sphere's uv, as
    Mitsuba defines it, does; Blinn's N/|N| is then ``−n``). ``Pu, Pv`` are the
    tangents ``∂P/∂u, ∂P/∂v`` (``(..., 3)``), ``Fu, Fv`` shape ``(...)``.
    Returns the unit ``N'`` (oriented as ``Pu × Pv``; the caller turns it to
    the surface's side).

    Examples
    --------
    >>> blinn_bump_normal([0, 0, 1], [1, 0, 0], [0, 1, 0], 0.5, 0.0).round(4).tolist()  # a slope 0.5 in u
    [-0.4472, 0.0, 0.8944]
    """
    n, Pu, Pv = (np.asarray(a, dtype=np.float64) for a in (n, Pu, Pv))
    Fu, Fv = np.asarray(Fu, dtype=np.float64)[..., None], np.asarray(Fv, dtype=np.float64)[..., None]
    N = np.cross(Pu, Pv) + Fu * np.cross(n, Pv) - Fv * np.cross(n, Pu)
    return N / np.linalg.norm(N, axis=-1, keepdims=True)


def coordinate_system(n: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
    """Two unit tangents ``(s, t)`` completing the unit normal ``n`` to a right-handed frame.

    Duff et al., "Building an Orthonormal Basis, Revisited" (JCGT 6(1),
    2017), the branchless form Mitsuba uses where a surface has no usable
    ``dp_du``: with ``σ = ±1`` the sign of ``n_z`` (+1 at 0), ``a = −1/(σ + n_z)``
    and ``b = n_x·n_y·a``: ``s = (1 + σ·a·n_x², σ·b, −σ·n_x)``,
    ``t = (b, σ + a·n_y², −n_y)``.

    >>> [v.tolist() for v in coordinate_system([0.0, 0.0, 1.0])]
    [[1.0, -0.0, -0.0], [-0.0, 1.0, -0.0]]
    """
    n = np.asarray(n, dtype=np.float64)
    x, y, z = n[..., 0], n[..., 1], n[..., 2]
    sign = np.where(z >= 0, 1.0, -1.0)
    a = -1.0 / (sign + z)
    b = x * y * a
    s = np.stack([1 + sign * a * x * x, sign * b, -sign * x], axis=-1)
    t = np.stack([b, sign + a * y * y, -y], axis=-1)
    return s, t


def tangent_frame(n: ArrayLike, dp_du: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
    """The shading frame's tangents ``s = normalize(dp_du − n(n·dp_du))``, ``t = n × s``.

    Gram–Schmidt of the surface's ``∂P/∂u`` against the unit shading normal
    ``n``: the frame in which a tangent-space normal map is expressed, as
    Mitsuba 3 builds it (``SurfaceInteraction3f::initialize_sh_frame``), and
    :func:`coordinate_system` where ``dp_du`` is zero (a sphere's pole). ``t``
    is ``n × s``, whatever way ``∂P/∂v`` points (it points against it on a
    sphere, whose ``Pu × Pv`` faces inwards).

    >>> [v.tolist() for v in tangent_frame([0.0, 0.0, 1.0], [2.0, 0.0, 0.5])]
    [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]
    """
    n, dp_du = np.broadcast_arrays(np.asarray(n, np.float64), np.asarray(dp_du, np.float64))
    s = dp_du - n * np.sum(n * dp_du, axis=-1, keepdims=True)
    length = np.linalg.norm(s, axis=-1, keepdims=True)
    zero = np.all(dp_du == 0, axis=-1, keepdims=True)
    s = np.where(zero, coordinate_system(n)[0], s / np.where(length > 0, length, 1.0))
    return s, np.cross(n, s)


def normal_map_normal(n_l: ArrayLike, s: ArrayLike, t: ArrayLike, n: ArrayLike) -> np.ndarray:
    """A tangent-space normal map's normal in the world: ``normalize(x·s + y·t + z·n)``.

    ``n_l = 2·rgb − 1`` is the texel's normal in the frame ``(s, t, n)`` of
    :func:`tangent_frame` (Cohen, Olano & Manocha 1998, "Appearance-preserving
    simplification"; Mitsuba 3's ``normalmap``). A map of constant
    (0.5, 0.5, 1) gives ``n`` back.

    >>> normal_map_normal([0.0, 0.0, 1.0], [1, 0, 0], [0, 1, 0], [0, 0, 1]).tolist()
    [0.0, 0.0, 1.0]
    """
    n_l, s, t, n = (np.asarray(a, dtype=np.float64) for a in (n_l, s, t, n))
    out = n_l[..., :1] * s + n_l[..., 1:2] * t + n_l[..., 2:3] * n
    return out / np.linalg.norm(out, axis=-1, keepdims=True)


def reflect(d: ArrayLike, n: ArrayLike) -> np.ndarray:
    """The mirror direction ``R = d − 2(d·n)n`` of an incident direction ``d`` about the unit normal ``n``.

    Whitted (1980), eq. 1's reflected ray; either side of ``n`` works.

    >>> reflect([1.0, -1.0, 0.0], [0.0, 1.0, 0.0]).tolist()
    [1.0, 1.0, 0.0]
    """
    d, n = np.asarray(d, np.float64), np.asarray(n, np.float64)
    return d - 2 * np.sum(d * n, axis=-1, keepdims=True) * n


def refract(d: ArrayLike, n: ArrayLike, eta: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
    """Snell's law for a unit ``d`` through a surface whose unit normal ``n`` faces the incoming side.

    ``eta = η_i/η_t`` (outside over inside when entering). With
    ``cos θ_i = −d·n`` and ``sin² θ_t = η²(1 − cos² θ_i)``: ``T = η·d +
    (η·cos θ_i − cos θ_t)·n`` (Whitted 1980; Heckbert's form). Returns
    ``(T, tir)``: where ``sin² θ_t > 1`` (total internal reflection) ``T`` is 0
    and ``tir`` True.

    >>> T, tir = refract([0.0, -1.0, 0.0], [0.0, 1.0, 0.0], 1 / 1.5)
    >>> T.tolist(), bool(tir)
    ([0.0, -1.0, 0.0], False)
    """
    d, n = np.asarray(d, np.float64), np.asarray(n, np.float64)
    eta = np.asarray(eta, np.float64)
    cos_i = -np.sum(d * n, axis=-1)
    sin2_t = eta * eta * np.maximum(0.0, 1.0 - cos_i * cos_i)
    tir = sin2_t > 1.0
    cos_t = np.sqrt(np.maximum(0.0, 1.0 - sin2_t))
    T = eta[..., None] * d + (eta * cos_i - cos_t)[..., None] * n
    return np.where(tir[..., None], 0.0, T), tir


def fresnel_dielectric(cos_i: ArrayLike, eta: ArrayLike) -> np.ndarray:
    """Exact unpolarised Fresnel reflectance ``F = (r_s² + r_p²)/2`` of a dielectric boundary.

    ``cos_i`` is the cosine of the incident angle (≥ 0), ``eta = η_i/η_t``;
    ``r_s = (η_i cos θ_i − η_t cos θ_t)/(η_i cos θ_i + η_t cos θ_t)``,
    ``r_p = (η_t cos θ_i − η_i cos θ_t)/(η_t cos θ_i + η_i cos θ_t)``
    (Hecht, *Optics*, §4.6), written with η = η_i/η_t. ``F = 1`` beyond the
    critical angle; at normal incidence ``((1 − η)/(1 + η))²``.

    >>> round(float(fresnel_dielectric(1.0, 1 / 1.5)), 6)
    0.04
    """
    cos_i = np.clip(np.asarray(cos_i, np.float64), 0.0, 1.0)
    eta = np.asarray(eta, np.float64)
    sin2_t = eta * eta * (1.0 - cos_i * cos_i)
    cos_t = np.sqrt(np.maximum(0.0, 1.0 - sin2_t))
    rs = (eta * cos_i - cos_t) / (eta * cos_i + cos_t)
    rp = (cos_i - eta * cos_t) / (cos_i + eta * cos_t)
    return np.where(sin2_t >= 1.0, 1.0, 0.5 * (rs * rs + rp * rp))
