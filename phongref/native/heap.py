"""Keep freed band memory in the process heap (glibc), so that numpy's temporaries do not page-fault.

Every numpy operation on a band of 64k samples allocates its result, 256 KB
to 1.5 MB, and frees it a few lines later. glibc's malloc serves blocks that
large with ``mmap`` (or trims them off the heap when they are freed at its
top) and gives the pages back to the kernel, so the next temporary faults
its pages in again: a 512², 16-spp render took 70 000–120 000 minor page
faults, about half its time on the development VM, and the faults serialise
the tile threads on the kernel's memory-map lock (which is why threads gave
no speed-up). Raising glibc's mmap and trim thresholds keeps those blocks in
the heap for reuse: no faults, the same results.

It is process-wide (what malloc keeps for reuse, at most ``TRIM_THRESHOLD``
bytes of free heap top, not what the renderer allocates), so it is done only
when a large render asks for it, once, and is a no-op where malloc is not
glibc's.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import functools

__all__ = ["keep_freed_memory", "MMAP_THRESHOLD", "TRIM_THRESHOLD"]

#: Blocks below this come from the heap (glibc's upper limit for the setting on 64-bit: 32 MiB).
MMAP_THRESHOLD = 32 << 20
#: Free memory at the heap's top beyond this is returned to the kernel.
TRIM_THRESHOLD = 128 << 20

_M_TRIM_THRESHOLD = -1  # glibc's mallopt parameter numbers (malloc.h)
_M_MMAP_THRESHOLD = -3


@functools.cache
def keep_freed_memory() -> bool:
    """Set glibc's mmap and trim thresholds (once per process); True where that took effect."""
    name = ctypes.util.find_library("c")
    try:
        mallopt = ctypes.CDLL(name).mallopt
    except (OSError, AttributeError, TypeError):  # not glibc (macOS, musl without mallopt, Windows)
        return False
    mallopt.argtypes = [ctypes.c_int, ctypes.c_int]
    mallopt.restype = ctypes.c_int
    mmap = bool(mallopt(_M_MMAP_THRESHOLD, MMAP_THRESHOLD))
    return mmap and bool(mallopt(_M_TRIM_THRESHOLD, TRIM_THRESHOLD))
