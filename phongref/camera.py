"""Pinhole camera and stratified pixel sampling, with Mitsuba's conventions.

Film coordinates run from (0, 0) at the top-left corner of the image to
(1, 1) at the bottom-right. Pixel (i, j) (row i, column j) with k×k strata is
sampled at the stratum centres ``((j + (a + ½)/k)/W, (i + (b + ½)/k)/H)``,
which is what Mitsuba's ``stratified`` sampler with ``jitter = false`` gives.
"""

from __future__ import annotations

import math

import numpy as np

from phongref.scene import Camera

__all__ = ["strata_offsets", "primary_rays"]


def strata_offsets(k: int) -> np.ndarray:
    """Centres of a k×k grid of strata inside the unit pixel, ``(k,)``."""
    return (np.arange(k, dtype=np.float64) + 0.5) / k


def primary_rays(camera: Camera, width: int, height: int, k: int,
                 rows: slice | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Camera rays through the stratum centres of a band of image rows.

    Parameters
    ----------
    camera
        The pinhole camera (horizontal field of view ``camera.fov``).
    width, height
        Image size in pixels.
    k
        Strata per pixel side (spp = k²).
    rows
        The band of rows to generate (all rows by default).

    Returns
    -------
    origin
        The eye position, ``(3,)`` float32: every primary ray starts there.
    directions
        Unit ray directions, float32, shape ``(R, W, k, k, 3)`` ordered
        (row, column, sub-row b, sub-column a).
    """
    rows = rows or slice(0, height)
    to_world = camera.to_world()
    left, up, forward = to_world[:3, 0], to_world[:3, 1], to_world[:3, 2]
    tan_half = math.tan(math.radians(camera.fov) / 2)
    offsets = strata_offsets(k)
    sx = (np.arange(width)[:, None] + offsets[None, :]) / width  # (W, k)
    sy = (np.arange(rows.start, rows.stop)[:, None] + offsets[None, :]) / height  # (R, k)
    # Camera +x points to the image's left (Mitsuba's look_at), so sx = 0 maps to +x.
    x = (tan_half * (1 - 2 * sx)).astype(np.float32)
    y = (tan_half * height / width * (1 - 2 * sy)).astype(np.float32)
    f32 = np.float32
    d = (forward.astype(f32)
         + x[None, :, None, :, None] * left.astype(f32)
         + y[:, None, :, None, None] * up.astype(f32))
    d /= np.sqrt(d[..., 0] ** 2 + d[..., 1] ** 2 + d[..., 2] ** 2)[..., None]
    return to_world[:3, 3].astype(f32), d
