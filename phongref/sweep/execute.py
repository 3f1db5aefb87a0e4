"""Running a sweep's cells: on a Dask cluster (a local one by default), or in this process.

By default phongref starts a :class:`distributed.LocalCluster` of worker
*processes*, one thread each, as many as the machine has cores (and no more
than there are cells): each cell is one task, and each worker process chooses
and holds its own Mitsuba variant. ``--scheduler ADDRESS`` (or the
``DASK_SCHEDULER_ADDRESS`` environment variable) sends the cells to a running
cluster instead; its workers must import the same phongref and see the same
output folder (one machine, or a shared file system), which is checked before
any cell is sent.
"""

from __future__ import annotations

import logging
import os
import uuid
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

from phongref.errors import PhongrefError
from phongref.sweep.cell import CellTask, cells_dir, describe_error, render_cell

__all__ = ["SCHEDULER_ENV", "THREADS_ENV", "default_workers", "scheduler_address", "open_executor",
           "worker_check"]

SCHEDULER_ENV = "DASK_SCHEDULER_ADDRESS"
#: In the local cluster's workers: how many cores each worker process's Dr.Jit thread pool may use.
THREADS_ENV = "PHONGREF_SWEEP_THREADS"
#: How long to wait for a scheduler to answer, and for a cluster to have a worker.
CONNECT_TIMEOUT_S = 10

#: ``run(tasks)`` yields ``(task, record)`` as cells finish.
Runner = Callable[[list[CellTask]], Iterator[tuple[CellTask, dict[str, Any]]]]


def default_workers() -> int:
    """The cores this process may use (its CPU affinity), at least 1."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except (AttributeError, OSError):
        return max(1, os.cpu_count() or 1)


def scheduler_address(flag: str | None) -> str | None:
    """``--scheduler``, else ``$DASK_SCHEDULER_ADDRESS``, else None (a local cluster)."""
    return flag or os.environ.get(SCHEDULER_ENV) or None


def worker_check(out: str, probe: str) -> dict[str, Any]:
    """Run on every worker before a sweep: its phongref version and whether it sees the output folder."""
    import phongref

    return {"phongref": phongref.__version__, "sees_output": (Path(out) / probe).is_file(),
            "pid": os.getpid()}


def _in_process(tasks: list[CellTask]) -> Iterator[tuple[CellTask, dict[str, Any]]]:
    for task in tasks:
        yield task, render_cell(task)


@contextmanager
def open_executor(kind: str, out: Path, n_tasks: int, scheduler: str | None = None,
                  workers: int | None = None) -> Iterator[tuple[Runner, str]]:
    """Yield ``(run, description)``: ``run(tasks)`` renders the cells and yields their records.

    ``kind`` is ``"dask"`` or ``"local"`` (in this process, one cell after
    the other: no cluster, for small sweeps inside a report).

    Raises
    ------
    PhongrefError
        When the scheduler cannot be reached, has no workers, or its workers run
        another phongref or do not see ``out``.
    """
    if kind == "local":
        yield _in_process, "this process"
        return
    import dask
    from distributed import Client, LocalCluster

    cluster = None
    if scheduler is None:
        n = max(1, min(workers or default_workers(), n_tasks))
        cores = max(1, default_workers() // n)
        # Dask's nannies set MALLOC_TRIM_THRESHOLD_=65536 in their workers, which fixes glibc's mmap
        # threshold: every large numpy temporary is then mapped and unmapped afresh, and the native
        # renderer ran 1.5-1.8x slower in a worker than here (measured, 512x512 at 16 spp).
        with dask.config.set({"distributed.nanny.pre-spawn-environ.MALLOC_TRIM_THRESHOLD_": None}):
            # Processes, one thread each: Mitsuba (and numpy's GIL-bound loops) run one cell per
            # process; each process's Dr.Jit pool gets its share of the cores, not all of them.
            cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True, dashboard_address=None,
                                   silence_logs=logging.ERROR, preload=["phongref.sweep.worker"],
                                   env={THREADS_ENV: str(cores)})
        client = Client(cluster)
        where = f"a local cluster of {n} worker process{'es' if n > 1 else ''}"
    else:
        try:
            client = Client(scheduler, timeout=CONNECT_TIMEOUT_S)
        except (OSError, TimeoutError, ValueError) as exc:
            raise PhongrefError(f"--scheduler {scheduler}: cannot connect to a Dask scheduler there "
                                f"({exc})") from None
        where = f"the cluster at {scheduler}"
    try:
        if cluster is None:
            _check_workers(client, scheduler or "", out)
            where += f" ({len(client.nthreads())} workers)"
        yield _dask_runner(client), where
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


def _check_workers(client, scheduler: str, out: Path) -> None:
    """Refuse a cluster without workers, or whose workers run another phongref or cannot see ``out``."""
    import phongref

    try:
        client.wait_for_workers(1, timeout=CONNECT_TIMEOUT_S)
    except TimeoutError:
        raise PhongrefError(f"--scheduler {scheduler}: no worker joined within {CONNECT_TIMEOUT_S} s "
                            f"(start some: dask worker {scheduler} --nworkers 2 --nthreads 1)") from None
    probe = f".probe-{uuid.uuid4().hex}"
    path = cells_dir(out) / probe
    path.write_text("phongref sweep: can the workers see this folder?\n", encoding="utf-8")
    try:
        answers = client.run(worker_check, str(out.resolve() / "cells"), probe, on_error="return")
    finally:
        path.unlink(missing_ok=True)
    for worker, answer in sorted(answers.items()):
        if isinstance(answer, BaseException):
            raise PhongrefError(f"--scheduler {scheduler}: worker {worker} cannot run phongref "
                                f"({describe_error(answer)}); install it there") from None
        if answer["phongref"] != phongref.__version__:
            raise PhongrefError(f"--scheduler {scheduler}: worker {worker} runs phongref "
                                f"{answer['phongref']}, this client {phongref.__version__}")
        if not answer["sees_output"]:
            raise PhongrefError(f"--scheduler {scheduler}: worker {worker} does not see {out}/ (each worker "
                                "writes its cells there itself: the cluster must share this file system)")


def _dask_runner(client) -> Runner:
    from distributed import as_completed

    def run(tasks: list[CellTask]) -> Iterator[tuple[CellTask, dict[str, Any]]]:
        if not tasks:
            return
        # The cell's hash as the task key: a cell that is submitted twice is computed once.
        futures = client.map(render_cell, tasks, key=[f"phongref-cell-{t.key}" for t in tasks], pure=False)
        by_key = {f.key: t for f, t in zip(futures, tasks, strict=True)}
        try:
            for future, result in as_completed(futures, with_results=True, raise_errors=False):
                task = by_key[future.key]
                if isinstance(result, BaseException):  # e.g. KilledWorker: the process died, repeatedly
                    yield task, _lost(task, result)
                else:
                    yield task, result
        finally:
            client.cancel(futures)  # an interrupted sweep leaves no cells queued on a shared cluster

    return run


def _lost(task: CellTask, exc: BaseException) -> dict[str, Any]:
    """The record of a cell whose task did not return (its worker died, the cluster went away)."""
    why = describe_error(exc)
    if type(exc).__name__ == "KilledWorker":
        why = f"the worker process rendering it died, on every try ({why})"
    return {"phongref": "sweep-cell", "key": task.key, "label": task.label,
            "params": [list(p) for p in task.params], "index": list(task.index), "renderer": task.renderer,
            "status": "error", "error": why}
