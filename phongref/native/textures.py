"""Texture lookups at the hits' uv, with Mitsuba's conventions (checkerboard, bitmap).

Both renderers see the same values: the cell parity of Mitsuba's
``checkerboard``, and its ``bitmap``'s texel centres (bilinear at
``(u'·W − ½, v'·H − ½)``, nearest at ``floor(u'·W)``), wrap modes and no v
flip, on texels already decoded to linear (:mod:`phongref.scene.textures`).
"""

from __future__ import annotations

import numpy as np

from phongref.linalg import matmul
from phongref.scene import Bitmap, Checkerboard, Texture

__all__ = ["LUMINANCE", "evaluate", "evaluate_scalar", "height_gradient", "texel_cell"]

f32 = np.float32
#: Mitsuba's luminance weights (a scalar coefficient read from an RGB texture).
LUMINANCE = np.array([0.212671, 0.715160, 0.072169])


def _wrap(i: np.ndarray, n: int, mode: str) -> np.ndarray:
    if mode == "repeat":
        return np.mod(i, n)
    if mode == "clamp":
        return np.clip(i, 0, n - 1)
    i = np.mod(i, 2 * n)  # mirror: …, 1, 0 | 0, 1, …, n−1 | n−1, …
    return np.where(i >= n, 2 * n - 1 - i, i)


def _scaled_uv(tex: Texture, uv: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(u', v')``: uv times the texture's scale, in float32 as Mitsuba applies ``to_uv``."""
    return uv[:, 0].astype(f32) * f32(tex.scale[0]), uv[:, 1].astype(f32) * f32(tex.scale[1])


def _cell(tex: Bitmap, u: np.ndarray, v: np.ndarray):
    """The bilinear cell of each ``(u', v')``: its lower texel corner (unwrapped) and the fractions."""
    h, w = tex.data.shape[:2]
    x, y = u * f32(w) - f32(0.5), v * f32(h) - f32(0.5)
    x0, y0 = np.floor(x), np.floor(y)
    return x0.astype(np.int64), y0.astype(np.int64), (x - x0).astype(np.float64), (y - y0).astype(np.float64)


def _corners(tex: Bitmap, x0: np.ndarray, y0: np.ndarray):
    """The wrapped texel indices of a cell's four corners: ``xa, xb, ya, yb``."""
    h, w = tex.data.shape[:2]
    return (_wrap(x0, w, tex.wrap), _wrap(x0 + 1, w, tex.wrap),
            _wrap(y0, h, tex.wrap), _wrap(y0 + 1, h, tex.wrap))


def _bitmap(tex: Bitmap, u: np.ndarray, v: np.ndarray) -> np.ndarray:
    h, w = tex.data.shape[:2]
    data = tex.data
    if tex.filter == "nearest":
        x = _wrap(np.floor(u * f32(w)).astype(np.int64), w, tex.wrap)
        y = _wrap(np.floor(v * f32(h)).astype(np.int64), h, tex.wrap)
        return data[y, x]
    x0, y0, fx, fy = _cell(tex, u, v)
    fx, fy = fx[:, None], fy[:, None]
    xa, xb, ya, yb = _corners(tex, x0, y0)
    top = (1 - fx) * data[ya, xa] + fx * data[ya, xb]
    bottom = (1 - fx) * data[yb, xa] + fx * data[yb, xb]
    return (1 - fy) * top + fy * bottom


def evaluate(tex: Texture, uv: np.ndarray) -> np.ndarray:
    """The texture's RGB at each uv, ``(N, 2)`` → ``(N, 3)`` float32."""
    # In float32, as Mitsuba applies to_uv and finds the cell: a uv exactly on a cell or texel
    # boundary (a uv sphere's vertices are) then falls on the same side in both renderers.
    u, v = _scaled_uv(tex, uv)
    if isinstance(tex, Checkerboard):
        c0 = np.broadcast_to(np.asarray(tex.colour0, np.float64), (3,))
        c1 = np.broadcast_to(np.asarray(tex.colour1, np.float64), (3,))
        first = (u - np.floor(u) > 0.5) == (v - np.floor(v) > 0.5)
        out = np.where(first[:, None], c0, c1)
    else:
        out = _bitmap(tex, u, v)
    return np.ascontiguousarray(out, dtype=f32)


def evaluate_scalar(tex: Texture, uv: np.ndarray) -> np.ndarray:
    """A scalar coefficient from a texture: the luminance of its RGB (Mitsuba's weights), ``(N,)``."""
    return matmul(evaluate(tex, uv).astype(np.float64), LUMINANCE).astype(f32)


def height_gradient(tex: Bitmap, uv: np.ndarray) -> np.ndarray:
    """``(∂h/∂u, ∂h/∂v)`` of a bitmap's luminance at each uv, ``(N, 2)`` float64.

    The derivative of the bilinear interpolant inside its texel cell (as
    Mitsuba's ``eval_1_grad``), times the uv scaling; 0 for ``nearest``.
    """
    if tex.filter == "nearest":
        return np.zeros((uv.shape[0], 2))
    h, w = tex.data.shape[:2]
    x0, y0, fx, fy = _cell(tex, *_scaled_uv(tex, uv))
    xa, xb, ya, yb = _corners(tex, x0, y0)
    # The luminance of the corners only (per texel, as of the whole map, which in float64 would cost
    # 2 GiB per tile of an 8192² map).
    a, b, c, d = (matmul(tex.data[y, x].astype(np.float64), LUMINANCE)
                  for y, x in ((ya, xa), (ya, xb), (yb, xa), (yb, xb)))
    du = ((1 - fy) * (b - a) + fy * (d - c)) * (w * tex.scale[0])
    dv = ((1 - fx) * (c - a) + fx * (d - b)) * (h * tex.scale[1])
    return np.stack([du, dv], axis=1)


def texel_cell(tex: Bitmap | Checkerboard, uv: np.ndarray, prim: np.ndarray | None = None) -> np.ndarray:
    """The texel cell of each uv, as one number (a label: a normal jumps between cells), ``(N,)``.

    The bilinear cell ``x = floor(u'·W − ½)``, ``y = floor(v'·H − ½)`` (where
    a bump map's slope jumps), or the texel ``floor(u'·W)``, ``floor(v'·H)``
    of a nearest-filtered map (where its normal jumps):
    ``x mod 4096 + 4096·(y mod 4096)``. On a mesh, whose tangents jump at
    its triangles' edges too, the triangle ``prim`` joins in:
    ``x mod 1024 + 1024·(y mod 1024) + 2²⁰·(prim mod 16)``. Exact in float32.
    """
    u, v = _scaled_uv(tex, uv)
    if isinstance(tex, Checkerboard):  # its cells: half a period each way (the parity flips at ½)
        x, y = np.floor(u * f32(2)).astype(np.int64), np.floor(v * f32(2)).astype(np.int64)
    elif tex.filter == "nearest":
        h, w = tex.data.shape[:2]
        x, y = np.floor(u * f32(w)).astype(np.int64), np.floor(v * f32(h)).astype(np.int64)
    else:
        x, y, _, _ = _cell(tex, u, v)
    if prim is None:
        return (np.mod(x, 4096) + 4096 * np.mod(y, 4096)).astype(np.int32)
    return (np.mod(x, 1024) + 1024 * np.mod(y, 1024) + 2**20 * np.mod(prim, 16)).astype(np.int32)
