"""Refusing work that cannot fit in memory, before allocating it.

A render the machine cannot hold would otherwise die half-way with a
``MemoryError`` (or be killed by the kernel, or swap the machine to a halt).
The renderers ask :func:`require_memory` first, with an estimate of what
they will hold; the estimates are deliberately generous.

Measured on the development VM (``/usr/bin/time -v``, peak RSS, ``shadows``):

- native: the image itself, ``(H, W, 3)`` float32, plus tiles of at most
  65 536 samples per worker thread (about 260 bytes per sample: rays, hits,
  shading terms); 4096² at 1 spp peaked 230 MiB above the interpreter;
- Mitsuba ``llvm_ad_rgb``: the whole image is one wavefront, but Dr.Jit fuses
  the per-sample work into one kernel, so memory grows with the pixels, not
  the samples: 39 bytes per pixel over about 250 MiB (512² 16 spp: 250 MiB;
  4096² 1 and 4 spp: 880 MiB both; 8192² 4 spp: 2.8 GiB).
"""

from __future__ import annotations

import os
from pathlib import Path

from phongref.errors import PhongrefError

__all__ = ["available_bytes", "require_memory", "format_bytes", "native_render_bytes",
           "native_samples_bytes", "mitsuba_render_bytes", "png_write_bytes"]

#: Native: working set of one tile sample (measured ~260 B), with a margin.
NATIVE_BYTES_PER_TILE_SAMPLE = 1024
#: Mitsuba: film, developed image and the numpy copy per pixel (measured 39 B).
MITSUBA_BYTES_PER_PIXEL = 96
#: Mitsuba: the compiled kernel, scene and Dr.Jit's pools (measured ~150 MiB).
MITSUBA_BASE_BYTES = 384 * 2**20


def _meminfo_available() -> int | None:
    try:
        for line in Path("/proc/meminfo").read_text().splitlines():
            if line.startswith("MemAvailable:"):
                return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    return None


def _cgroup_available() -> int | None:
    """What the process's cgroup (v2, else v1) still allows, if it sets a limit."""
    for limit_file, usage_file in (("/sys/fs/cgroup/memory.max", "/sys/fs/cgroup/memory.current"),
                                   ("/sys/fs/cgroup/memory/memory.limit_in_bytes",
                                    "/sys/fs/cgroup/memory/memory.usage_in_bytes")):
        try:
            limit = Path(limit_file).read_text().strip()
            usage = int(Path(usage_file).read_text().strip())
        except (OSError, ValueError):
            continue
        if limit.isdigit() and int(limit) < 2**60:  # "max" or a huge v1 value: no limit
            return max(int(limit) - usage, 0)
    return None


def available_bytes() -> int:
    """Memory a new allocation can use without swapping, in bytes.

    ``MemAvailable`` of ``/proc/meminfo`` (the kernel's own estimate, page
    cache included), else free physical pages from :func:`os.sysconf`; the
    lower of that and what a cgroup memory limit still allows.
    """
    found = _meminfo_available()
    if found is None:
        try:
            found = os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
        except (OSError, ValueError, AttributeError):
            found = 2**62  # nothing to go by: let the allocation itself decide
    cgroup = _cgroup_available()
    return found if cgroup is None else min(found, cgroup)


def format_bytes(n: float) -> str:
    """``n`` bytes as ``"3.2 GiB"`` (MiB below 1 GiB)."""
    return f"{n / 2**30:.1f} GiB" if n >= 2**30 else f"{n / 2**20:.0f} MiB"


def require_memory(nbytes: int, what: str) -> None:
    """Raise :class:`PhongrefError` unless about ``nbytes`` are available.

    ``what`` names the work, e.g. ``"a native render of 4096×4096 at 16 spp"``;
    the message reads ``"<what> needs about X GiB, more than the Y GiB
    available"``.
    """
    available = available_bytes()
    if nbytes > available:
        raise PhongrefError(f"{what} needs about {format_bytes(nbytes)}, more than the "
                            f"{format_bytes(available)} available")


def native_render_bytes(width: int, height: int, spp: int, tile_samples: int = 65536,
                        threads: int | None = None) -> int:
    """Estimated peak memory of :func:`phongref.native.render`, in bytes."""
    threads = threads or min(os.cpu_count() or 1, 8)
    tile = min(width * height * spp, max(tile_samples, spp))
    return width * height * 3 * 4 + threads * tile * NATIVE_BYTES_PER_TILE_SAMPLE


def native_samples_bytes(width: int, height: int, spp: int, n_lights: int) -> int:
    """Estimated peak memory of :func:`phongref.native.render_samples`, in bytes.

    Every sample is kept: float32 RGB and int32 labels (1 + one per light),
    twice over for the tile being copied in, plus the tiles' working set.
    """
    kept = width * height * spp * (3 + 1 + n_lights) * 4
    return 2 * kept + min(width * height * spp, 65536) * NATIVE_BYTES_PER_TILE_SAMPLE


def native_terms_bytes(width: int, height: int, spp: int, n_terms: int) -> int:
    """Estimated peak memory of :func:`phongref.native.pipeline.render_terms`, in bytes.

    One float32 RGB image per term, and per tile each term of each sample
    (twice: the buffer and the hits' share), plus the tiles' working set.
    """
    tile = min(width * height * spp, 65536)
    return width * height * n_terms * 12 + tile * (2 * n_terms * 12 + NATIVE_BYTES_PER_TILE_SAMPLE)


def mitsuba_render_bytes(width: int, height: int, spp: int, extra_channels: int = 0) -> int:
    """Estimated peak memory of a Mitsuba render, in bytes (see the module notes).

    ``spp`` does not enter: Dr.Jit keeps a sample's work in registers.
    ``extra_channels`` are AOVs beyond RGB (film, developed image and numpy
    copies: 16 bytes per pixel each).
    """
    del spp
    return MITSUBA_BASE_BYTES + width * height * (MITSUBA_BYTES_PER_PIXEL + 16 * extra_channels)


def png_write_bytes(width: int, height: int) -> int:
    """Estimated memory of writing a PNG: 8-bit pixels, Pillow's RGBX copy, zlib's buffers."""
    return width * height * (3 + 4 + 4) + 64 * 2**20
