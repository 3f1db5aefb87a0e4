"""The ``phongref_height`` texture: the procedural height fields of :mod:`phongref.heights`, in drjit.

Mitsuba's ``bumpmap`` reads a height only through a texture's
``eval_1_grad``; its own textures are bitmaps (whose gradient is the
bilinear one) and a checkerboard. This Python texture supplies the sine and
gradient-noise heights and their analytic gradients, written out again from
the definitions (Perlin 2002) in drjit, so ``bumpmap`` perturbs the normal
from the same height field the native renderer sees. The noise's hash table
is the seeded permutation that defines the field
(:func:`phongref.heights.noise_permutation`).

Properties: ``kind`` (``sine`` | ``noise``), ``fu``, ``fv`` (frequencies in
cycles per unit of uv), ``seed``.
"""

from __future__ import annotations

import math

__all__ = ["NAME", "define"]

NAME = "phongref_height"

#: Perlin's eight 2-D gradients (x, y), indexed by the low 3 bits of the lattice hash.
_GX = (1.0, -1.0, 1.0, -1.0, 1.0, -1.0, 0.0, 0.0)
_GY = (1.0, 1.0, -1.0, -1.0, 0.0, 0.0, 1.0, -1.0)


def define() -> type:
    """The texture class for the current variant."""
    import drjit as dr
    import mitsuba as mi

    from phongref.heights import noise_permutation

    jit = dr.is_jit_v(mi.Float)

    def table(values, kind):
        return kind(values) if jit else list(values)

    def lookup(values, index, kind):
        if jit:
            return dr.gather(kind, values, index)
        return kind(values[int(index)])

    def fade(t):
        return t * t * t * (t * (6.0 * t - 15.0) + 10.0)

    def fade_slope(t):
        return 30.0 * t * t * (t - 1.0) * (t - 1.0)

    def wrap(i, period: float):
        return i - period * dr.floor(i / period)

    class ProceduralHeight(mi.Texture):
        """A sine or seeded gradient-noise height ``h(u, v)`` with its analytic gradient."""

        def __init__(self, props: mi.Properties) -> None:
            mi.Texture.__init__(self, props)
            self.kind = str(props.get("kind", "sine"))
            if self.kind not in ("sine", "noise"):
                raise ValueError(f"phongref_height: unknown kind {self.kind!r} (sine or noise)")
            self.fu = float(props.get("fu", 8.0))
            self.fv = float(props.get("fv", 8.0))
            perm = noise_permutation(int(props.get("seed", 0))).tolist()
            self.perm = table(perm, mi.UInt32)
            self.gx, self.gy = table(_GX, mi.Float), table(_GY, mi.Float)

        def _corner(self, i, j):
            """Lattice corner (i, j)'s gradient (wrapped floats): ``perm[(perm[i] + j) mod 256] mod 8``."""
            h = lookup(self.perm, mi.UInt32(i), mi.UInt32)
            h = lookup(self.perm, (h + mi.UInt32(j)) % 256, mi.UInt32) % 8
            return lookup(self.gx, h, mi.Float), lookup(self.gy, h, mi.Float)

        def _height(self, si):
            """``(h, ∂h/∂u, ∂h/∂v)`` at ``si.uv``."""
            u, v = si.uv.x, si.uv.y
            if self.kind == "sine":
                a, b = 2.0 * math.pi * self.fu, 2.0 * math.pi * self.fv
                su, cu, sv, cv = dr.sin(a * u), dr.cos(a * u), dr.sin(b * v), dr.cos(b * v)
                return su * sv, a * cu * sv, b * su * cv
            x, y = u * self.fu, v * self.fv
            ix, iy = dr.floor(x), dr.floor(y)
            fx, fy = x - ix, y - iy
            i0, i1 = wrap(ix, self.fu), wrap(ix + 1.0, self.fu)
            j0, j1 = wrap(iy, self.fv), wrap(iy + 1.0, self.fv)
            g00, g10, g01, g11 = self._corner(i0, j0), self._corner(i1, j0), self._corner(i0, j1), \
                self._corner(i1, j1)
            a = g00[0] * fx + g00[1] * fy
            b = g10[0] * (fx - 1.0) + g10[1] * fy
            c = g01[0] * fx + g01[1] * (fy - 1.0)
            d = g11[0] * (fx - 1.0) + g11[1] * (fy - 1.0)
            sx, sy, dsx, dsy = fade(fx), fade(fy), fade_slope(fx), fade_slope(fy)
            lo, hi = dr.lerp(a, b, sx), dr.lerp(c, d, sx)
            dlo_x = dr.lerp(g00[0], g10[0], sx) + dsx * (b - a)
            dhi_x = dr.lerp(g01[0], g11[0], sx) + dsx * (d - c)
            dlo_y, dhi_y = dr.lerp(g00[1], g10[1], sx), dr.lerp(g01[1], g11[1], sx)
            return (dr.lerp(lo, hi, sy), self.fu * dr.lerp(dlo_x, dhi_x, sy),
                    self.fv * (dr.lerp(dlo_y, dhi_y, sy) + dsy * (hi - lo)))

        def eval_1(self, si, active=True):
            return self._height(si)[0]

        def eval_1_grad(self, si, active=True):
            _, du, dv = self._height(si)
            return mi.Vector2f(du, dv)

        def eval_3(self, si, active=True):
            return mi.Color3f(self.eval_1(si, active))

        def eval(self, si, active=True):
            return mi.Color3f(self.eval_1(si, active))

        def mean(self):
            return 0.0

        def max(self):
            return 1.0

        def is_spatially_varying(self):
            return True

        def to_string(self):
            return f"ProceduralHeight[kind={self.kind}, frequency=({self.fu}, {self.fv})]"

    return ProceduralHeight
