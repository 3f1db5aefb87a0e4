"""``phongref doctor``: what Mitsuba setup phongref found, and why."""

from __future__ import annotations

import os
import platform
from importlib import metadata

from phongref.mitsuba import variant as v

__all__ = ["report"]


def _version(pkg: str) -> str:
    try:
        return metadata.version(pkg)
    except metadata.PackageNotFoundError:
        return "not installed"


def report() -> str:
    """A few lines: variant in use, versions, libLLVM, refusals.

    Raises
    ------
    RenderError
        When ``PHONGREF_MITSUBA_VARIANT`` forces a variant that every render
        would refuse (unknown, or an LLVM variant that cannot render here).
    """
    if os.environ.get(v.ENV_VARIANT, "").strip():
        v.choose_variant()  # refuses a bad forced variant as a render would
    lines = [f"python        {platform.python_version()} ({platform.machine()}, {os.cpu_count()} CPUs)",
             f"mitsuba       {_version('mitsuba')}",
             f"drjit         {_version('drjit')}"]
    candidates = v.libllvm_candidates()
    lines.append(f"libLLVM       {candidates[0] if candidates else 'none found'}")
    for other in candidates[1:]:
        lines.append(f"              (also {other})")
    if os.environ.get("DRJIT_LIBLLVM_PATH"):
        lines.append(f"DRJIT_LIBLLVM_PATH={os.environ['DRJIT_LIBLLVM_PATH']}")
    refused = v.probe_variant(v.FAST_VARIANT)
    lines.append(f"{v.FAST_VARIANT:<13} {'renders' if refused is None else 'refused: ' + refused}")
    forced = os.environ.get(v.ENV_VARIANT, "").strip()
    if forced:
        lines.append(f"{v.ENV_VARIANT}={forced} (forced)")
        chosen = forced
    else:
        chosen = v.FAST_VARIANT if refused is None else v.FALLBACK_VARIANT
    lines.append(f"variant       {chosen}")
    if chosen == v.FALLBACK_VARIANT and refused:
        lines.append("hint          install libLLVM >= 19 (Debian: apt-get install libllvm19) "
                     "or set DRJIT_LIBLLVM_PATH for the fast variant")
    return "\n".join(lines)
