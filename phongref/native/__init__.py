"""The native renderer: camera samples → hits → shading → film → image.

One file per stage: :mod:`~phongref.native.camera` (pinhole camera and
strata), :mod:`~phongref.native.shapes` (ray casting of analytic shapes into
the :mod:`~phongref.native.hits` record), :mod:`~phongref.native.lights`
(attenuation, shadow rays), :mod:`~phongref.native.materials` (per-hit
parameters), :mod:`~phongref.native.shading` (the local model),
:mod:`~phongref.native.film` (samples, labels, box filter) and
:mod:`~phongref.native.pipeline` (tiles and threads).
"""

import phongref.native.numba_cache  # noqa: F401 - first: where numba may cache the kernels (a read-only install)
from phongref.native.materials import ShadingTables
from phongref.native.pipeline import render, render_samples, render_terms
from phongref.native.shading import shade

__all__ = ["render", "render_samples", "render_terms", "shade", "ShadingTables"]
