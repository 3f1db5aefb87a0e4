"""Choosing a Mitsuba variant without ever crashing the caller.

The LLVM variants need a working libLLVM; with the wrong one drjit aborts
the whole process (docs/design.md, "Mitsuba variant: probe and fallback").
So the fast variant is first tried in a subprocess that renders a tiny scene
with phongref's plugins; only if that succeeds is it used here. Otherwise
phongref falls back to ``scalar_rgb`` with one warning that says why.
``PHONGREF_MITSUBA_VARIANT`` forces a variant.

Probe results are cached per process, and on disk keyed by everything that
decides the outcome (versions, ``DRJIT_LIBLLVM_PATH``, the libLLVM files
present), so a CLI call does not pay for the probe every time.
"""

from __future__ import annotations

import glob
import hashlib
import json
import os
import signal
import subprocess
import sys
import warnings
from dataclasses import dataclass
from functools import cache
from importlib import metadata
from pathlib import Path

__all__ = ["FAST_VARIANT", "FALLBACK_VARIANT", "ENV_VARIANT", "VariantChoice", "choose_variant",
           "probe_variant", "libllvm_candidates", "MitsubaFallbackWarning"]

FAST_VARIANT = "llvm_ad_rgb"
FALLBACK_VARIANT = "scalar_rgb"
ENV_VARIANT = "PHONGREF_MITSUBA_VARIANT"
SUPPORTED = (FAST_VARIANT, FALLBACK_VARIANT)
_PROBE_OK = "PHONGREF_PROBE_OK"
#: Set in the probe's own process: it must never start a probe itself.
_PROBE_CHILD = "PHONGREF_PROBE_CHILD"
_PROBE_TIMEOUT_S = 180


class MitsubaFallbackWarning(RuntimeWarning):
    """The fast LLVM variant was refused; phongref uses scalar_rgb instead."""


@dataclass(frozen=True)
class VariantChoice:
    """The variant phongref uses, and why the faster one was refused (if it was)."""

    name: str
    forced: bool = False
    refused: str | None = None


def libllvm_candidates() -> list[str]:
    """The libLLVM files drjit would look at, in its order of preference."""
    found = []
    env = os.environ.get("DRJIT_LIBLLVM_PATH")
    if env:
        found.append(env)
    for pattern in ("/usr/lib/libLLVM.so", "/usr/lib/*/libLLVM.so", "/usr/local/lib/libLLVM.so"):
        found.extend(sorted(glob.glob(pattern)))
    found.extend(sorted(glob.glob("/usr/lib/*/libLLVM*.so.*") + glob.glob("/usr/lib/libLLVM*.so.*"),
                        reverse=True))
    return list(dict.fromkeys(found))


def _cache_key(variant: str) -> str:
    parts = [variant, sys.executable, os.environ.get("DRJIT_LIBLLVM_PATH", "")]
    for pkg in ("mitsuba", "drjit"):
        try:
            parts.append(metadata.version(pkg))
        except metadata.PackageNotFoundError:
            parts.append("-")
    for path in libllvm_candidates():
        try:
            parts.append(f"{path}:{os.stat(path).st_mtime_ns}")
        except OSError:
            parts.append(f"{path}:missing")
    return hashlib.sha256("\n".join(parts).encode()).hexdigest()[:16]


def _cache_file() -> Path:
    root = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(root) / "phongref" / "variant-probe.json"


def _valid_entry(entry: object) -> bool:
    return (isinstance(entry, dict) and isinstance(entry.get("variant"), str)
            and (entry.get("refused") is None or isinstance(entry.get("refused"), str)))


def _read_cache() -> dict:
    """The probe cache, ``{key: {"variant": str, "refused": str | None}}``.

    Anything else (not JSON, JSON of another shape, a bad entry) counts as
    absent: a damaged cache costs one probe and is rewritten after it, never
    breaks a command.
    """
    try:
        data = json.loads(_cache_file().read_text(encoding="utf-8"))
    except (OSError, ValueError, RecursionError):
        return {}
    if not isinstance(data, dict):
        return {}
    return {k: v for k, v in data.items() if isinstance(k, str) and _valid_entry(v)}


def _write_cache(data: dict) -> None:
    path = _cache_file()
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_suffix(f".{os.getpid()}.tmp")
        tmp.write_text(json.dumps(data, indent=1))
        os.replace(tmp, path)
    except OSError:
        pass  # a cache we cannot write only costs time


def _run_probe(variant: str) -> str | None:
    """Render a tiny scene in a subprocess; None if it worked, else why not."""
    cmd = [sys.executable, "-c",
           f"from phongref.mitsuba.variant import _probe_main; _probe_main({variant!r})"]
    try:
        proc = subprocess.run(cmd, capture_output=True, text=True, timeout=_PROBE_TIMEOUT_S,
                              env={**os.environ, _PROBE_CHILD: "1"})
    except subprocess.TimeoutExpired:
        return f"the {variant} probe did not finish within {_PROBE_TIMEOUT_S} s"
    if proc.returncode == 0 and _PROBE_OK in proc.stdout:
        return None
    if proc.returncode == -signal.SIGINT or "KeyboardInterrupt" in proc.stderr:
        # Ctrl-C reached the probe (same process group): not a verdict to cache.
        raise KeyboardInterrupt
    lines = [ln.strip() for ln in (proc.stderr + proc.stdout).splitlines() if ln.strip()]
    detail = next((ln for ln in reversed(lines) if "Error" in ln or "ERROR" in ln),
                  lines[-1] if lines else "no output")
    if proc.returncode < 0:
        try:
            sig = signal.Signals(-proc.returncode).name
        except ValueError:
            sig = f"signal {-proc.returncode}"
        return f"the {variant} probe was killed by {sig}: {detail}"
    return f"the {variant} probe failed (exit {proc.returncode}): {detail}"


def in_probe() -> bool:
    """Whether this process is a variant probe."""
    return os.environ.get(_PROBE_CHILD) == "1"


@cache
def probe_variant(variant: str = FAST_VARIANT, use_disk_cache: bool = True) -> str | None:
    """Whether ``variant`` renders here: None if it does, else the reason it does not."""
    if in_probe():
        raise RuntimeError("a variant probe must not start another probe")
    key = _cache_key(variant)
    if use_disk_cache:
        cached = _read_cache().get(key)
        if cached is not None:
            return cached.get("refused")
    refused = _run_probe(variant)
    if use_disk_cache:
        data = _read_cache()
        data[key] = {"variant": variant, "refused": refused}
        _write_cache(data)
    return refused


@cache
def choose_variant() -> VariantChoice:
    """The variant to render with (probing once per process).

    ``PHONGREF_MITSUBA_VARIANT`` (``llvm_ad_rgb`` or ``scalar_rgb``) forces a
    variant; a forced LLVM variant is still probed, so a broken LLVM gives an
    error rather than an abort.
    """
    from phongref.errors import RenderError

    forced = os.environ.get(ENV_VARIANT, "").strip()
    if forced:
        if forced not in SUPPORTED:
            raise RenderError(f"{ENV_VARIANT}={forced!r}: must be one of {', '.join(SUPPORTED)}")
        if forced.startswith("llvm"):
            refused = probe_variant(forced)
            if refused:
                raise RenderError(f"{ENV_VARIANT}={forced} but that variant cannot render here: "
                                  f"{refused}")
        return VariantChoice(forced, forced=True)
    refused = probe_variant(FAST_VARIANT)
    if refused is None:
        return VariantChoice(FAST_VARIANT)
    warnings.warn(
        f"Mitsuba: using {FALLBACK_VARIANT} (slow) because {refused.rstrip('.')}. For the fast "
        f"{FAST_VARIANT} variant install libLLVM >= 19 (Debian: apt-get install libllvm19) "
        f"or point DRJIT_LIBLLVM_PATH at it.",
        MitsubaFallbackWarning, stacklevel=2)
    return VariantChoice(FALLBACK_VARIANT, refused=refused)


def _probe_main(variant: str) -> None:  # pragma: no cover - runs in the probe subprocess
    """Probe body: render a tiny lit, shadowed, attenuated scene; print a marker."""
    import numpy as np

    from phongref import setups
    from phongref.mitsuba.render import render_mitsuba

    scene = setups.load("multiple_lights").with_render(width=8, height=6, spp=4, shadows=True)
    image = render_mitsuba(scene, variant=variant)
    if image.shape != (6, 8, 3) or not np.isfinite(image).all() or image.max() <= 0:
        print("probe image is wrong", file=sys.stderr)
        sys.exit(3)
    print(_PROBE_OK)
