"""Procedural height fields for bump mapping, with their analytic derivatives.

A procedural height ``h(u, v)`` (dimensionless, about ±1) is scaled by the
bump's amplitude to Blinn's displacement ``F = amplitude·h`` along the
surface's normal, as a height bitmap is scaled by the bump's ``scale``.
Both kinds tile the unit uv square when their frequencies are whole
numbers, so the u seam of a sphere or a uv-sphere mesh shows nothing:

- ``sine``: ``h = sin(2π·fu·u)·sin(2π·fv·v)``, an egg-crate of bumps;
- ``noise``: two-dimensional gradient noise (Perlin 2002, "Improving
  noise": the quintic fade ``6t⁵ − 15t⁴ + 10t³`` and the eight gradients
  (±1, ±1), (±1, 0), (0, ±1)) on the lattice ``(u·fu, v·fv)``, wrapped with
  periods ``(fu, fv)``, hashed through a permutation of 0..255 drawn from
  ``numpy.random.default_rng(seed)`` — "the random alteration of the
  normals" of Blinn (1978) that makes a flat object rough. It is 0 at every
  lattice point and C², so its slope has no jumps.

The functions return ``(F, ∂F/∂u, ∂F/∂v)`` in float64. The Mitsuba side
evaluates the same definitions again in drjit
(:mod:`phongref.mitsuba.textures`); the permutation is part of the field's
definition and is drawn from the seed by both.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from phongref.elementary import sincos

if TYPE_CHECKING:
    from phongref.scene.model import ProceduralHeight

__all__ = ["GRADIENTS", "noise_permutation", "sine_height", "gradient_noise", "procedural_height",
           "fade", "fade_slope"]

#: Perlin's eight 2-D gradients, indexed by the low 3 bits of the lattice hash.
GRADIENTS = np.array([(1, 1), (-1, 1), (1, -1), (-1, -1), (1, 0), (-1, 0), (0, 1), (0, -1)], dtype=np.float64)


def noise_permutation(seed: int) -> np.ndarray:
    """The noise's hash table: a permutation of 0..255 drawn from ``default_rng(seed)``, int64 ``(256,)``."""
    return np.random.default_rng(seed).permutation(256).astype(np.int64)


def fade(t: np.ndarray) -> np.ndarray:
    """Perlin's quintic interpolant ``6t⁵ − 15t⁴ + 10t³`` (Perlin 2002)."""
    return t * t * t * (t * (6 * t - 15) + 10)


def fade_slope(t: np.ndarray) -> np.ndarray:
    """The derivative of :func:`fade`: ``30t²(t − 1)²``."""
    return 30 * t * t * (t - 1) * (t - 1)


def sine_height(uv: np.ndarray, frequency: tuple[float, float], amplitude: float = 1.0):
    """``F = A·sin(2π·fu·u)·sin(2π·fv·v)`` and its derivatives ``(F, Fu, Fv)`` at ``uv`` ``(N, 2)``."""
    uv = np.asarray(uv, np.float64)
    a, b = 2 * np.pi * frequency[0], 2 * np.pi * frequency[1]
    su, cu = sincos(a * uv[:, 0])
    sv, cv = sincos(b * uv[:, 1])
    return amplitude * su * sv, amplitude * a * cu * sv, amplitude * b * su * cv


def gradient_noise(uv: np.ndarray, frequency: tuple[float, float], amplitude: float = 1.0, seed: int = 0):
    """Seeded, tiling 2-D gradient noise ``F = A·n(u·fu, v·fv)`` and ``(F, Fu, Fv)`` at ``uv`` ``(N, 2)``.

    ``n`` blends the four corner contributions ``g_ij·(x − i, y − j)`` of the
    lattice cell with the quintic fade (Perlin 2002); the corner's gradient
    is ``GRADIENTS[perm[(perm[i mod fu] + j mod fv) mod 256] mod 8]``. The
    frequencies must be whole numbers (the parser checks), so the field
    repeats every unit of u and v.

    >>> F, Fu, Fv = gradient_noise(np.array([[0.0, 0.0], [0.5, 0.25]]), (4, 4), 1.0, seed=7)
    >>> float(F[0])  # zero at every lattice point
    0.0
    """
    uv = np.asarray(uv, np.float64)
    perm = noise_permutation(seed)
    fu, fv = float(frequency[0]), float(frequency[1])
    pu, pv = int(round(fu)), int(round(fv))
    x, y = uv[:, 0] * fu, uv[:, 1] * fv
    ix, iy = np.floor(x), np.floor(y)
    fx, fy = x - ix, y - iy
    ix, iy = ix.astype(np.int64), iy.astype(np.int64)

    def grad(i, j):
        return GRADIENTS[perm[(perm[np.mod(i, pu) % 256] + np.mod(j, pv)) % 256] % 8]

    g00, g10, g01, g11 = grad(ix, iy), grad(ix + 1, iy), grad(ix, iy + 1), grad(ix + 1, iy + 1)
    a = g00[:, 0] * fx + g00[:, 1] * fy
    b = g10[:, 0] * (fx - 1) + g10[:, 1] * fy
    c = g01[:, 0] * fx + g01[:, 1] * (fy - 1)
    d = g11[:, 0] * (fx - 1) + g11[:, 1] * (fy - 1)
    sx, sy, dsx, dsy = fade(fx), fade(fy), fade_slope(fx), fade_slope(fy)
    lo, hi = a + sx * (b - a), c + sx * (d - c)
    n = lo + sy * (hi - lo)
    # ∂/∂x and ∂/∂y of the blend: the corners' own slopes (their gradients) plus the fade's.
    dlo_x = g00[:, 0] + sx * (g10[:, 0] - g00[:, 0]) + dsx * (b - a)
    dhi_x = g01[:, 0] + sx * (g11[:, 0] - g01[:, 0]) + dsx * (d - c)
    dlo_y = g00[:, 1] + sx * (g10[:, 1] - g00[:, 1])
    dhi_y = g01[:, 1] + sx * (g11[:, 1] - g01[:, 1])
    dn_x = dlo_x + sy * (dhi_x - dlo_x)
    dn_y = dlo_y + sy * (dhi_y - dlo_y) + dsy * (hi - lo)
    return amplitude * n, amplitude * fu * dn_x, amplitude * fv * dn_y


def procedural_height(height: ProceduralHeight, uv: np.ndarray, amplitude: float = 1.0):
    """``(F, Fu, Fv)`` of a procedural height at ``uv`` ``(N, 2)``, float64 (see the module doc)."""
    if height.kind == "sine":
        return sine_height(uv, height.frequency, amplitude)
    return gradient_noise(uv, height.frequency, amplitude, height.seed)
