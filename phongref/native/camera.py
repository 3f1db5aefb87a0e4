"""Pinhole camera and stratified pixel sampling, with Mitsuba's conventions.

Film coordinates run from (0, 0) at the top-left corner of the image to
(1, 1) at the bottom-right. Pixel (i, j) (row i, column j) with k×k strata is
sampled at the stratum centres ``((j + (a + ½)/k)/W, (i + (b + ½)/k)/H)``,
which is what Mitsuba's ``stratified`` sampler with ``jitter = false`` gives.
"""

from __future__ import annotations

import functools
import math

import numpy as np

from phongref.elementary import tan
from phongref.native.shapes import KERNEL_MIN_RAYS, kernels_pay
from phongref.scene import Camera

__all__ = ["strata_offsets", "primary_rays"]


def strata_offsets(k: int) -> np.ndarray:
    """Centres of a k×k grid of strata inside the unit pixel, ``(k,)``."""
    return (np.arange(k, dtype=np.float64) + 0.5) / k


@functools.lru_cache(maxsize=32)
def _to_world(camera: Camera) -> np.ndarray:
    """``camera.to_world()``, once per camera (a render asks for it on every tile), read-only."""
    m = camera.to_world()
    m.setflags(write=False)
    return m


def primary_rays(camera: Camera, width: int, height: int, k: int,
                 rows: slice | None = None, cols: slice | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Camera rays through the stratum centres of a tile of the image.

    Parameters
    ----------
    camera
        The pinhole camera (horizontal field of view ``camera.fov``).
    width, height
        Image size in pixels.
    k
        Strata per pixel side (spp = k²).
    rows, cols
        The tile's rows and columns (the whole image by default).

    Returns
    -------
    origin
        The eye position, ``(3,)`` float32: every primary ray starts there.
    directions
        Unit ray directions, float32, shape ``(N, 3)`` with
        ``N = k·k·R·C`` ordered (sub-row b, sub-column a, row, column): each
        stratum's samples for the whole tile are contiguous, so the box
        filter is a sum of k² slabs. The array is a view of ``(3, N)``
        memory (structure of arrays), which keeps numpy's loops contiguous.
    """
    rows = rows or slice(0, height)
    cols = cols or slice(0, width)
    to_world = _to_world(camera)
    left, up, forward = to_world[:3, 0], to_world[:3, 1], to_world[:3, 2]
    tan_half = float(tan(math.radians(camera.fov) / 2))
    offsets = strata_offsets(k)
    sx = (np.arange(cols.start, cols.stop)[None, :] + offsets[:, None]) / width  # (k, C)
    sy = (np.arange(rows.start, rows.stop)[None, :] + offsets[:, None]) / height  # (k, R)
    # Camera +x points to the image's left (Mitsuba's look_at), so sx = 0 maps to +x.
    x = (tan_half * (1 - 2 * sx)).astype(np.float32)[None, :, None, :]  # (1, k_a, 1, C)
    y = (tan_half * height / width * (1 - 2 * sy)).astype(np.float32)[:, None, :, None]  # (k_b, 1, R, 1)
    shape = (k, k, rows.stop - rows.start, cols.stop - cols.start)
    d = np.empty((3, *shape), dtype=np.float32)
    # The same float32 operations in one pass, in a render large enough for the kernels (see shapes).
    if kernels_pay(width * height * k * k) and math.prod(shape) >= KERNEL_MIN_RAYS:
        from phongref.native.kernels import camera_directions

        camera_directions(forward.astype(np.float32), left.astype(np.float32), up.astype(np.float32),
                          np.ascontiguousarray(x[0, :, 0, :]), np.ascontiguousarray(y[:, 0, :, 0]), d)
        return to_world[:3, 3].astype(np.float32), d.reshape(3, -1).T
    for c in range(3):
        d[c] = np.float32(forward[c]) + x * np.float32(left[c]) + y * np.float32(up[c])
    d = d.reshape(3, -1)
    d /= np.sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2])
    return to_world[:3, 3].astype(np.float32), d.T
