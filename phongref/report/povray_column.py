"""The report's POV-Ray column: each setup's POV-Ray render and verdict, or why there is none.

A setup POV-Ray can render exactly (:func:`phongref.povray.refusals` finds
nothing) is rendered by POV-Ray and compared with the native render within
half-float rounding (:func:`phongref.compare.povray.compare_povray`); for the
others the cell says which key POV-Ray cannot express and why. Where
``povray`` is not installed the page says so once (:func:`povray_status`).
"""

from __future__ import annotations

from pathlib import Path

from phongref.errors import PhongrefError
from phongref.image import write_png
from phongref.scene import Scene

__all__ = ["povray_status", "povray_cell"]


def povray_status() -> dict:
    """``{"available": bool, "version": str | None, "note": str | None}`` for the page header."""
    from phongref.povray import povray_version, require_povray

    try:
        require_povray()
    except PhongrefError as exc:
        return {"available": False, "version": None, "note": f"{exc}: the POV-Ray column is left empty."}
    return {"available": True, "version": povray_version() or "POV-Ray (version unknown)", "note": None}


def povray_cell(setup_dir: Path, rel: str, slug: str, name: str, scene: Scene,
                available: bool) -> dict | None:
    """One row's POV-Ray cell: its image and verdict, or the reason there is none.

    Returns None where POV-Ray is not installed (the page's note says so),
    else a dict with ``status`` ``"compared"`` (``image``, ``passed``, ``max_rel``,
    ``unexplained``, ``failures``), ``"refused"`` (``key``, ``reason``) or
    ``"error"`` (``reason``: POV-Ray failed on an exportable scene, which
    counts as a failure).
    """
    if not available:
        return None
    from phongref.compare.povray import compare_povray
    from phongref.povray import refusals

    found = refusals(scene)
    if found:
        return {"status": "refused", "passed": True, "key": found[0].key, "reason": found[0].reason,
                "more": [f.key for f in found[1:]]}
    try:
        c = compare_povray(name, scene)
    except PhongrefError as exc:
        return {"status": "error", "passed": False, "reason": str(exc)}
    write_png(setup_dir / f"{slug}-povray.png", c.other)
    return {"status": "compared", "passed": c.passed, "image": f"{rel}-povray.png",
            "max_rel": c.metrics.max_rel, "unexplained": c.unexplained, "samples": c.other.shape[0]
            * c.other.shape[1] * scene.render.spp, "failures": [x.describe() for x in c.failures],
            "seconds": c.seconds.get("povray", 0.0)}
