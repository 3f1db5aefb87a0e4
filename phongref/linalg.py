"""Small linear algebra that gives the same bits on every machine.

numpy hands ``@``, ``np.dot``, ``np.linalg.inv`` and the norm of a 1-D
vector to BLAS and LAPACK, whose kernels are chosen by the CPU (and by
``OPENBLAS_CORETYPE``): Haswell's kernel fuses multiply-adds that SkylakeX's
rounds apart, so a transformed teapot normal came out as 3.19e-33 on one
machine and 0.0 on another, and the stored scene files differed. Everything
here is written as numpy's elementwise multiplies and adds in a fixed order,
each rounded once (IEEE 754), which no CPU feature or library changes.
Use these for anything that reaches a file or an image; the matrices here are
3×3 or 4×4, so nothing is lost by not calling BLAS.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

__all__ = ["matmul", "transform_points", "transform_vectors", "inverse", "det3", "norm", "solve2"]


def matmul(a: ArrayLike, b: ArrayLike) -> np.ndarray:
    """``a @ b`` with :func:`numpy.matmul`'s shapes, summed over the inner axis first index first.

    A 1-D ``a`` is a row vector, a 1-D ``b`` a column vector (their axis is
    dropped from the result), as for ``@``.

    >>> matmul([[1.0, 2.0], [3.0, 4.0]], [1.0, 1.0])
    array([3., 7.])
    """
    a, b = np.asarray(a), np.asarray(b)
    row, column = a.ndim == 1, b.ndim == 1
    if row:
        a = a[None, :]
    if column:
        b = b[:, None]
    k = a.shape[-1]
    if b.shape[-2] != k:
        raise ValueError(f"matmul: inner sizes differ, {a.shape} and {b.shape}")
    out = a[..., :, 0:1] * b[..., 0:1, :]
    for i in range(1, k):
        out = out + a[..., :, i:i + 1] * b[..., i:i + 1, :]
    if column:
        out = out[..., 0]
    if row:
        out = out[..., 0, :]
    return out


def transform_points(m: ArrayLike, p: ArrayLike) -> np.ndarray:
    """Points ``(..., 3)`` through the affine 4×4 (or linear 3×3) matrix ``m`` (column vectors).

    >>> transform_points(np.eye(4) * 2, [[1.0, 0.0, 0.0]])
    array([[2., 0., 0.]])
    """
    m = np.asarray(m)
    out = transform_vectors(m[:3, :3], p)
    return out + m[:3, 3] if m.shape == (4, 4) else out


def transform_vectors(m: ArrayLike, v: ArrayLike) -> np.ndarray:
    """Vectors ``(..., 3)`` through the linear part of ``m``: ``v @ m[:3, :3].T``."""
    m, v = np.asarray(m), np.asarray(v)
    return v[..., 0:1] * m[:3, 0] + v[..., 1:2] * m[:3, 1] + v[..., 2:3] * m[:3, 2]


def det3(m: ArrayLike) -> float:
    """The determinant of a 3×3 matrix (the first row's cofactor expansion)."""
    m = np.asarray(m, dtype=np.float64)
    return float(m[0, 0] * (m[1, 1] * m[2, 2] - m[1, 2] * m[2, 1])
                 - m[0, 1] * (m[1, 0] * m[2, 2] - m[1, 2] * m[2, 0])
                 + m[0, 2] * (m[1, 0] * m[2, 1] - m[1, 1] * m[2, 0]))


def _inverse3(m: np.ndarray) -> np.ndarray:
    """The inverse of a 3×3 matrix: its adjugate over its determinant."""
    cof = np.empty((3, 3))
    for i in range(3):
        for j in range(3):
            r = [x for x in range(3) if x != i]
            c = [x for x in range(3) if x != j]
            cof[i, j] = (-1) ** (i + j) * (m[r[0], c[0]] * m[r[1], c[1]] - m[r[0], c[1]] * m[r[1], c[0]])
    det = m[0, 0] * cof[0, 0] + m[0, 1] * cof[0, 1] + m[0, 2] * cof[0, 2]
    if det == 0:
        raise np.linalg.LinAlgError("singular matrix")
    return cof.T / det


def inverse(m: ArrayLike) -> np.ndarray:
    """The inverse of a 3×3 matrix, or of an affine 4×4 one (last row 0, 0, 0, 1).

    >>> inverse([[2.0, 0, 0], [0, 4.0, 0], [0, 0, 1.0]])
    array([[0.5 , 0.  , 0.  ],
           [0.  , 0.25, 0.  ],
           [0.  , 0.  , 1.  ]])
    """
    m = np.asarray(m, dtype=np.float64)
    if m.shape == (3, 3):
        return _inverse3(m)
    if m.shape != (4, 4) or not np.array_equal(m[3], [0.0, 0.0, 0.0, 1.0]):
        raise ValueError(f"inverse: a 3x3 or an affine 4x4 matrix, got shape {m.shape}")
    out = np.eye(4)
    out[:3, :3] = _inverse3(m[:3, :3])
    out[:3, 3] = -transform_vectors(out, m[:3, 3])
    return out


def norm(v: ArrayLike) -> np.ndarray:
    """The Euclidean length along the last axis, its squares summed first component first."""
    v = np.asarray(v)
    total = v[..., 0] * v[..., 0]
    for i in range(1, v.shape[-1]):
        total = total + v[..., i] * v[..., i]
    return np.sqrt(total)


def solve2(a: ArrayLike, b: ArrayLike) -> np.ndarray:
    """The solution of the 2×2 system ``a·x = b`` (Cramer's rule)."""
    a, b = np.asarray(a, dtype=np.float64), np.asarray(b, dtype=np.float64)
    det = a[0, 0] * a[1, 1] - a[0, 1] * a[1, 0]
    if det == 0:
        raise np.linalg.LinAlgError("singular matrix")
    return np.array([b[0] * a[1, 1] - a[0, 1] * b[1], a[0, 0] * b[1] - b[0] * a[1, 0]]) / det
