"""The strip of a report row: each term of the model, native above Mitsuba, and how far they differ.

A student sees which term makes the highlight; a failing comparison shows
which term differs (:mod:`phongref.native.terms` for the terms).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from phongref.image import write_png
from phongref.native.terms import sum_terms, term_label
from phongref.scene import Scene

__all__ = ["term_strip"]


def term_strip(directory: Path, slug: str, prefix: str, scene: Scene, variant: str | None = None) -> dict:
    """Render ``scene``'s terms in both renderers, write their PNGs, and describe the strip.

    Files go to ``directory/{slug}-term-{name}-{native,mitsuba}.png``, linked
    from the page as ``prefix`` + the file name. Terms that are zero in both
    renderers are listed by name, not drawn. Returns ``terms`` (name,
    caption, the two images, ``diff``: max |native − Mitsuba| over the
    render's maximum), ``zero``, ``worst`` (the term that differs most) and
    the sums' largest departures from each render, ``sum_native`` and
    ``sum_mitsuba``.
    """
    from phongref.mitsuba.render import render_mitsuba_terms
    from phongref.native import render, render_terms

    native = render_terms(scene)
    image, other = render_mitsuba_terms(scene, variant)
    peak = max(float(image.max()), 1e-30)
    drawn, zero = [], []
    for name, a in native.items():
        b = other[name]
        if not a.any() and not b.any():
            zero.append(term_label(name))
            continue
        files = {}
        for which, img in (("native", a), ("mitsuba", b)):
            file = f"{slug}-term-{name}-{which}.png"
            write_png(directory / file, img)
            files[which] = prefix + file
        drawn.append({"name": name, "label": term_label(name), **files,
                      "diff": float(np.abs(a.astype(np.float64) - b).max()) / peak})
    worst = max(drawn, key=lambda t: t["diff"])["name"] if drawn else None
    own = render(scene)
    return {"terms": drawn, "zero": zero, "worst": worst,
            "sum_native": float(np.abs(sum_terms(native) - own).max()) / max(float(own.max()), 1e-30),
            "sum_mitsuba": float(np.abs(sum_terms(other) - image).max()) / peak}
