"""Preloaded into each worker process of phongref's local cluster (``LocalCluster(preload=…)``).

Ctrl-C in a terminal reaches every process of its process group, the local
cluster's workers included, which then died each with its own traceback
while the client was already stopping them. The client alone answers Ctrl-C
(it cancels the cells and closes the cluster, and each cell is whole or
absent, :mod:`phongref.sweep.cell`), so the workers ignore it.
"""

from __future__ import annotations

import signal
import threading


def dask_setup(worker) -> None:  # noqa: ARG001 - dask's preload hook, called with the worker
    """Ignore SIGINT in this worker process (where a handler can be set: the main thread)."""
    if threading.current_thread() is threading.main_thread():
        signal.signal(signal.SIGINT, signal.SIG_IGN)
