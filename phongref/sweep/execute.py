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

import hashlib
import logging
import os
import uuid
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

from phongref.errors import PhongrefError
from phongref.sweep.cell import CellTask, cells_dir, describe_error, render_cell

__all__ = ["SCHEDULER_ENV", "THREADS_ENV", "default_workers", "scheduler_address", "choose_scheduler",
           "open_executor", "worker_check"]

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


def choose_scheduler(flag: str | None, workers: int | None) -> tuple[str | None, str]:
    """``(address, what names it)`` from ``--scheduler``, ``--workers`` and ``$DASK_SCHEDULER_ADDRESS``.

    ``--scheduler`` names a cluster; ``--workers`` (0: none, this process; N:
    a local cluster of N) wins over the environment variable, which is used
    only when neither flag is given. The second item names the address in
    messages (``--scheduler tcp://…`` or ``$DASK_SCHEDULER_ADDRESS=tcp://…``);
    the address is None for a local cluster.

    Raises
    ------
    PhongrefError
        For an empty ``--scheduler``, a negative ``--workers``, or both flags.
    """
    if flag is not None and not flag.strip():
        raise PhongrefError("--scheduler: an empty address; give a Dask scheduler's (e.g. "
                            "tcp://127.0.0.1:8786), or leave --scheduler out for a local cluster")
    if workers is not None:
        if workers < 0:
            raise PhongrefError(f"--workers: must be 0 (this process) or more, got {workers}")
        if flag:
            raise PhongrefError(f"--workers: sizes the local cluster; the cluster at {flag} (--scheduler) "
                                "has its own workers")
        return None, ""
    if flag:
        return flag.strip(), f"--scheduler {flag.strip()}"
    env = os.environ.get(SCHEDULER_ENV, "").strip()
    return (env, f"${SCHEDULER_ENV}={env}") if env else (None, "")


def worker_check(out: str, probe: str, files: tuple[str, ...] = ()) -> dict[str, Any]:
    """Run on every worker before a sweep: its phongref version, whether it sees the output folder, and
    which of the scene's ``files`` it does not see."""
    import phongref

    return {"phongref": phongref.__version__, "sees_output": (Path(out) / probe).is_file(),
            "missing": [f for f in files if not Path(f).is_file()], "pid": os.getpid()}


def _in_process(tasks: list[CellTask]) -> Iterator[tuple[CellTask, dict[str, Any]]]:
    for task in tasks:
        yield task, render_cell(task)


@contextmanager
def open_executor(kind: str, out: Path, n_tasks: int, scheduler: str | None = None,
                  workers: int | None = None, via: str | None = None,
                  files: tuple[str, ...] = ()) -> Iterator[tuple[Runner, str]]:
    """Yield ``(run, description)``: ``run(tasks)`` renders the cells and yields their records.

    ``kind`` is ``"dask"`` or ``"local"`` (in this process, one cell after
    the other: no cluster, for small sweeps inside a report). ``via`` names
    the scheduler's address in messages (default ``--scheduler ADDRESS``;
    :func:`choose_scheduler`); ``files``: the absolute paths of the files the
    scene names, which every worker of an outside cluster must see.

    Raises
    ------
    PhongrefError
        When the scheduler cannot be reached, has no workers, or its workers run
        another phongref or do not see ``out`` or the scene's files.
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
        with dask.config.set({"distributed.nanny.pre-spawn-environ.MALLOC_TRIM_THRESHOLD_": None}), \
                _one_line_warnings():
            # Processes, one thread each: Mitsuba (and numpy's GIL-bound loops) run one cell per
            # process; each process's Dr.Jit pool gets its share of the cores, not all of them.
            # With no dashboard the scheduler still serves a few HTTP routes, on port 8787 unless told:
            # any free port of this host, so that a dashboard already there raises no warning.
            cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True, dashboard_address=None,
                                   scheduler_kwargs={"dashboard_address": "127.0.0.1:0"},
                                   silence_logs=logging.ERROR, preload=["phongref.sweep.worker"],
                                   env={THREADS_ENV: str(cores)})
            client = Client(cluster)
        where = f"a local cluster of {n} worker process{'es' if n > 1 else ''}"
    else:
        via = via or f"--scheduler {scheduler}"
        try:
            with _one_line_warnings():
                client = Client(scheduler, timeout=CONNECT_TIMEOUT_S)
        except (OSError, TimeoutError, ValueError) as exc:
            raise PhongrefError(f"{via}: cannot connect to a Dask scheduler there ({exc})") from None
        where = f"the cluster at {scheduler}"
    try:
        if cluster is None:
            _check_workers(client, via or "", scheduler or "", out, files)
            where += f" ({len(client.nthreads())} workers)"
        yield _dask_runner(client), where
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


@contextmanager
def _one_line_warnings() -> Iterator[None]:
    """Dask's warnings, such as "Port 8787 is already in use.\\nPerhaps …", said again as one line each."""
    import warnings

    with warnings.catch_warnings(record=True) as caught:  # under the filters in force
        try:
            yield
        finally:
            said: list[tuple[str, type[Warning]]] = []
            for w in caught:
                text = (" ".join(str(w.message).split()), w.category)
                if text not in said:
                    said.append(text)
    for text, category in said:
        warnings.warn(text, category, stacklevel=3)


def _check_workers(client, via: str, scheduler: str, out: Path, files: tuple[str, ...] = ()) -> None:
    """Refuse a cluster without workers, or whose workers run another phongref or cannot see ``out``
    or the scene's ``files``."""
    import phongref

    try:
        client.wait_for_workers(1, timeout=CONNECT_TIMEOUT_S)
    except TimeoutError:
        raise PhongrefError(f"{via}: no worker joined within {CONNECT_TIMEOUT_S} s "
                            f"(start some: dask worker {scheduler} --nworkers 2 --nthreads 1)") from None
    probe = f".probe-{uuid.uuid4().hex}"
    path = cells_dir(out) / probe
    path.write_text("phongref sweep: can the workers see this folder?\n", encoding="utf-8")
    try:
        answers = client.run(worker_check, str(out.resolve() / "cells"), probe, tuple(files),
                             on_error="return")
    finally:
        path.unlink(missing_ok=True)
    for worker, answer in sorted(answers.items()):
        if isinstance(answer, BaseException):
            raise PhongrefError(f"{via}: worker {worker} cannot run phongref "
                                f"({describe_error(answer)}); install it there") from None
        if answer["phongref"] != phongref.__version__:
            raise PhongrefError(f"{via}: worker {worker} runs phongref "
                                f"{answer['phongref']}, this client {phongref.__version__}")
        if not answer["sees_output"]:
            raise PhongrefError(f"{via}: worker {worker} does not see {out}/ (each worker "
                                "writes its cells there itself: the cluster must share this file system)")
        if answer.get("missing"):
            raise PhongrefError(f"{via}: worker {worker} does not see {answer['missing'][0]}, which the "
                                "scene uses (the cluster must share this file system)")


def _dask_runner(client) -> Runner:
    from distributed import as_completed

    def run(tasks: list[CellTask]) -> Iterator[tuple[CellTask, dict[str, Any]]]:
        if not tasks:
            return
        # The cell's hash names its task, with this run's folder and a token of this run: two sweeps on
        # one cluster that share a cell (into other folders, or one interrupted) must not share its task.
        run_id = uuid.uuid4().hex[:12]
        keys = [f"phongref-cell-{t.key}-{_folder_tag(t.out)}-{run_id}" for t in tasks]
        futures = client.map(render_cell, tasks, key=keys, pure=False)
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


def _folder_tag(out: str) -> str:
    """8 hex digits that tell output folders apart in task keys."""
    return hashlib.sha256(out.encode("utf-8", "surrogateescape")).hexdigest()[:8]


def _lost(task: CellTask, exc: BaseException) -> dict[str, Any]:
    """The record of a cell whose task did not return (its worker died, the cluster went away)."""
    why = describe_error(exc)
    if type(exc).__name__ == "KilledWorker":
        why = f"the worker process rendering it died, on every try ({why})"
    return {"phongref": "sweep-cell", "key": task.key, "label": task.label,
            "params": [list(p) for p in task.params], "index": list(task.index), "renderer": task.renderer,
            "status": "error", "error": why}
