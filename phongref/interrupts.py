"""Ctrl-C that never cuts a third-party import short.

A ``KeyboardInterrupt`` raised while an extension module initialises can
leave it half-built: interrupted inside matplotlib's import (which
colour-science pulls in), the process was seen to abort at exit ("Fatal
Python error: PyThreadState_Get"), to die by SIGINT after phongref had
reported the interrupt, or to carry on after colour-science swallowed the
interrupt as a failed optional import. So the heavy imports happen up front,
with Ctrl-C held until they are done; it then interrupts phongref's own code,
which ends with one line.
"""

from __future__ import annotations

import importlib
import signal
import threading
from collections.abc import Iterable, Iterator
from contextlib import contextmanager

__all__ = ["deferred_interrupts", "preload", "CORE_MODULES", "IMAGE_MODULES", "COMPARE_MODULES"]

#: What every command needs.
CORE_MODULES = ("numpy",)
#: Writing images: PNG (Pillow, colour-science for sRGB, which imports
#: matplotlib and scipy) and EXR.
IMAGE_MODULES = ("PIL.Image", "OpenEXR", "colour", "matplotlib.pyplot", "rich.progress")
#: Comparing and publishing: the metrics and the HTML templates.
COMPARE_MODULES = ("skimage.metrics", "flip_evaluator", "jinja2")


@contextmanager
def deferred_interrupts() -> Iterator[None]:
    """Hold SIGINT while the block runs; raise ``KeyboardInterrupt`` after it if one came.

    Only where Python's own Ctrl-C handler is installed and in the main
    thread (elsewhere a handler cannot be set): an ignored SIGINT stays
    ignored.
    """
    if (threading.current_thread() is not threading.main_thread()
            or signal.getsignal(signal.SIGINT) is not signal.default_int_handler):
        yield
        return
    caught: list[int] = []
    signal.signal(signal.SIGINT, lambda signum, frame: caught.append(signum))
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, signal.default_int_handler)
    if caught:
        raise KeyboardInterrupt


def preload(modules: Iterable[str]) -> None:
    """Import ``modules`` with Ctrl-C held (see the module notes); skip missing ones."""
    with deferred_interrupts():
        for name in modules:
            try:
                importlib.import_module(name)
            except Exception:  # noqa: BLE001 - whoever needs it imports it again and says why
                pass
