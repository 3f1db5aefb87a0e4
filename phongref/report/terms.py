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


#: A term is outlined as the one that differs most only where it differs by more than this share of
#: the render's maximum (the pixel threshold max_rel): below it every term is rounding.
OUTLINE_ABOVE = 1e-5


def term_strip(directory: Path, slug: str, prefix: str, scene: Scene, native_image: np.ndarray,
               variant: str | None = None, unsure: np.ndarray | None = None) -> dict:
    """Render ``scene``'s terms in both renderers, write their PNGs, and describe the strip.

    ``native_image`` is the row's native render, which the native terms must
    sum to. Files go to ``directory/{slug}-term-{name}-{native,mitsuba}.png``, linked
    from the page as ``prefix`` + the file name. Terms that are zero in both
    renderers are listed by name, not drawn. Returns ``terms`` (name,
    caption, the two images, ``diff``: max |native − Mitsuba| over the
    render's maximum, away from the pixels ``unsure`` — those of the row's
    label-aware comparison that hold an edge flip, an edge sample or an
    ill-conditioned sample, judged there by checks of their own), ``zero``,
    ``worst`` (the term that differs most, where one differs by more than
    :data:`OUTLINE_ABOVE`) and the sums' largest departures from each
    render, ``sum_native`` and ``sum_mitsuba``.
    """
    from phongref.mitsuba.render import render_mitsuba_terms
    from phongref.native import render_terms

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
        diff = np.abs(a.astype(np.float64) - b).max(axis=-1)
        if unsure is not None:
            diff = diff[~unsure]
        drawn.append({"name": name, "label": term_label(name), **files,
                      "diff": float(diff.max()) / peak if diff.size else 0.0})
    worst = max(drawn, key=lambda t: t["diff"]) if drawn else None
    worst = worst["name"] if worst is not None and worst["diff"] > OUTLINE_ABOVE else None
    own = native_image
    return {"terms": drawn, "zero": zero, "worst": worst,
            "sum_native": float(np.abs(sum_terms(native) - own).max()) / max(float(own.max()), 1e-30),
            "sum_mitsuba": float(np.abs(sum_terms(other) - image).max()) / peak}
