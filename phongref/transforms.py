"""Affine 4×4 transforms with Mitsuba's conventions (row-major, column vectors)."""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from typing import Any

import numpy as np

from phongref.elementary import sincos
from phongref.linalg import matmul, norm

__all__ = ["look_at", "scale", "rotate", "translate", "compose", "normalize"]


def normalize(v: np.ndarray) -> np.ndarray:
    """``v / |v|`` along the last axis."""
    v = np.asarray(v, dtype=np.float64)
    return v / norm(v)[..., None]


def look_at(origin: Sequence[float], target: Sequence[float], up: Sequence[float]) -> np.ndarray:
    """Camera-to-world matrix of Mitsuba's ``Transform4f.look_at``.

    Camera space looks along +z with +x to the image's left and +y up, so
    the columns are (left, up', forward, origin).
    """
    origin = np.asarray(origin, dtype=np.float64)
    forward = normalize(np.subtract(target, origin))
    left = normalize(np.cross(up, forward))
    new_up = np.cross(forward, left)
    m = np.eye(4)
    m[:3, 0], m[:3, 1], m[:3, 2], m[:3, 3] = left, new_up, forward, origin
    return m


def scale(s: Sequence[float]) -> np.ndarray:
    """Scaling matrix."""
    return np.diag([*map(float, s), 1.0])


def translate(t: Sequence[float]) -> np.ndarray:
    """Translation matrix."""
    m = np.eye(4)
    m[:3, 3] = t
    return m


def rotate(axis: Sequence[float], angle: float) -> np.ndarray:
    """Rotation by ``angle`` degrees about ``axis`` (right-handed, Rodrigues)."""
    x, y, z = normalize(axis)
    s, c = (float(v) for v in sincos(np.radians(angle)))  # (radians: a multiplication by π/180)
    cc = 1.0 - c
    m = np.eye(4)
    m[:3, :3] = [
        [c + x * x * cc, x * y * cc - z * s, x * z * cc + y * s],
        [x * y * cc + z * s, c + y * y * cc, y * z * cc - x * s],
        [x * z * cc - y * s, y * z * cc + x * s, c + z * z * cc],
    ]
    return m


def compose(steps: Iterable[tuple[str, Any]]) -> np.ndarray:
    """The matrix of ``steps`` applied in order (first step first).

    Each step is ``("scale", (sx, sy, sz))``, ``("rotate", (axis, angle))`` or
    ``("translate", (tx, ty, tz))``, as in a Mitsuba ``<transform>``.
    """
    m = np.eye(4)
    for kind, value in steps:
        if kind == "scale":
            step = scale(value)
        elif kind == "rotate":
            step = rotate(*value)
        elif kind == "translate":
            step = translate(value)
        else:  # pragma: no cover - the parser only produces the three kinds
            raise ValueError(f"unknown transform step {kind!r}")
        m = matmul(step, m)
    return m
