"""One cell of a sweep, rendered where it runs (a Dask worker process, or the client itself).

A cell's files go to ``DIR/cells/.tmp-<key>-<host>-<pid>-*/`` and the folder is
renamed to ``DIR/cells/<key>/`` only once every file, ``cell.json`` last, is
written: a cell folder is whole or absent, whatever stops the work (Ctrl-C,
a killed worker, a full disk). The worker writes into ``DIR`` itself, so the
client and every worker must see the same ``DIR`` (one machine, or a shared
file system).

A failing cell never raises: it returns a record with ``status = "error"``
and the error, so the other cells go on.
"""

from __future__ import annotations

import json
import math
import os
import platform
import shutil
import tempfile
import threading
import time
import traceback
import warnings
from dataclasses import dataclass, field
from datetime import datetime, timezone
from pathlib import Path
from typing import Any

import numpy as np

from phongref.errors import PhongrefError
from phongref.linalg import matmul
from phongref.sweep.params import Number

__all__ = ["CellTask", "render_cell", "read_cell", "cells_dir", "CELL_FILE", "TMP_PREFIX", "luminance"]

CELL_FILE = "cell.json"
TMP_PREFIX = ".tmp-"
#: Rec. 709 luminance weights of linear RGB.
LUMA = np.array([0.2126, 0.7152, 0.0722])
#: Mitsuba's variant and its JIT state are per process and not meant to be shared by threads
#: rendering at once; a worker started with several threads takes turns here.
_MITSUBA_LOCK = threading.Lock()


@dataclass(frozen=True)
class CellTask:
    """Everything a worker needs to render one cell, and nothing it would have to look up.

    ``out`` is the sweep folder (absolute); ``source`` the scene file the data
    came from (absolute, as are the file names in the data: a worker's own
    folder does not matter); ``name`` the name whose thresholds judge a
    comparison (the base setup's).
    """

    key: str
    label: str
    params: tuple[tuple[str, Number], ...]
    index: tuple[int, ...]
    data: dict[str, Any] = field(hash=False)
    source: str
    renderer: str
    encoding: str
    name: str
    out: str


def cells_dir(out: str | Path) -> Path:
    """Where the cells of the sweep in ``out`` live."""
    return Path(out) / "cells"


def luminance(image: np.ndarray) -> np.ndarray:
    """Rec. 709 luminance of a linear RGB image, per pixel."""
    return matmul(np.asarray(image, dtype=np.float64), LUMA)


def _finite(x: float) -> float | str:
    """JSON has no infinity: PSNR of identical images is written "inf"."""
    x = float(x)
    return x if math.isfinite(x) else str(x)


def _share_cores() -> None:
    """In a worker of phongref's local cluster, keep Dr.Jit's thread pool to this process's cores.

    Dr.Jit starts one thread per core in every process; with one worker per
    core that is cores² threads, and a sweep with both renderers ran slower on
    two workers than in one process.
    """
    threads = os.environ.get("PHONGREF_SWEEP_THREADS", "")
    if threads.isdigit() and int(threads) > 0:
        import drjit

        if drjit.thread_count() != int(threads):
            drjit.set_thread_count(int(threads))


def _render(task: CellTask, scene) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
    """The cell's images by role (native, mitsuba) and what was measured."""
    info: dict[str, Any] = {}
    images: dict[str, np.ndarray] = {}
    t0 = time.perf_counter()
    if task.renderer == "native":
        from phongref.native import render

        # One thread: the cluster's processes are the parallelism; a pool per cell would oversubscribe.
        images["native"] = render(scene, threads=1)
    else:
        from phongref.mitsuba.variant import choose_variant

        with _MITSUBA_LOCK, warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            choice = choose_variant()
            _share_cores()
            info["variant"] = choice.name
            if task.renderer == "mitsuba":
                from phongref.mitsuba import render_mitsuba

                images["mitsuba"] = render_mitsuba(scene, variant=choice.name)
            else:
                from phongref.compare import compare_setup

                c = compare_setup(task.name, "mitsuba", scene, choice.name)
                images["native"], images["mitsuba"] = c.native, c.other
                m = c.metrics
                info["metrics"] = {k: _finite(getattr(m, k)) for k in (
                    "ssim", "psnr", "max_rel", "max_abs", "mean_abs", "fail_percent", "delta_e_mean",
                    "delta_e_p99", "flip_mean")}
                info["metrics"]["edge_flips"] = c.flips.count if c.flips is not None else 0
                info["passed"] = bool(c.passed)
                info["failures"] = [check.describe() for check in c.failures]
        notes = [str(w.message) for w in caught]
        if notes:
            info["notes"] = notes
    info["seconds"] = time.perf_counter() - t0
    first = images.get("native", images.get("mitsuba"))
    lum = luminance(first)
    info.setdefault("metrics", {}).update(mean_luminance=float(lum.mean()), max_luminance=float(lum.max()),
                                          seconds=info["seconds"])
    return images, info


def _base_record(task: CellTask) -> dict[str, Any]:
    return {"phongref": "sweep-cell", "key": task.key, "label": task.label,
            "params": [list(p) for p in task.params], "index": list(task.index), "renderer": task.renderer,
            "host": platform.node(), "pid": os.getpid()}


def render_cell(task: CellTask) -> dict[str, Any]:
    """Render one cell into ``task.out``; its record (``status`` ``"ok"`` or ``"error"``).

    A cell already in place (another run finished it meanwhile) is not
    rendered again; one that another run puts in place while this one renders
    it stands, and this run's temporary folder is removed.
    """
    from phongref.image import current_umask, write_exr, write_png
    from phongref.scene import parse_scene

    final = cells_dir(task.out) / task.key
    done = read_cell(final)
    if done is not None:
        return done
    record = _base_record(task)
    tmp: Path | None = None
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # the client has shown the scene's own warnings
            scene = parse_scene(task.data, task.source)
        images, info = _render(task, scene)
        cells_dir(task.out).mkdir(parents=True, exist_ok=True)
        tmp = Path(tempfile.mkdtemp(prefix=f"{TMP_PREFIX}{task.key}-{platform.node()}-{os.getpid()}-",
                                    dir=cells_dir(task.out)))
        os.chmod(tmp, 0o777 & ~current_umask())  # mkdtemp makes 0700: a cell is a normal folder
        record["images"], record["exr"] = {}, {}
        for role, image in images.items():
            write_png(tmp / f"{role}.png", image, task.encoding)
            write_exr(tmp / f"{role}.exr", image)
            record["images"][role] = f"{role}.png"
            record["exr"][role] = f"{role}.exr"
        record.update(info, status="ok", finished=datetime.now(timezone.utc).isoformat())
        (tmp / CELL_FILE).write_text(json.dumps(record, indent=1) + "\n", encoding="utf-8")
        winner = _move_into_place(tmp, final)
        if winner is not None:  # another run put the same cell there first: ours goes (finally)
            return winner
        tmp = None
        return record
    except Exception as exc:  # noqa: BLE001 - one cell's failure is reported, the others go on
        return record | {"status": "error", "error": describe_error(exc)}
    finally:
        if tmp is not None:
            shutil.rmtree(tmp, ignore_errors=True)


def describe_error(exc: BaseException) -> str:
    """One line: a phongref error as it stands, anything else with its type and where it came from."""
    if isinstance(exc, PhongrefError):
        return str(exc)
    frames = traceback.extract_tb(exc.__traceback__)
    where = f" (at {Path(frames[-1].filename).name}:{frames[-1].lineno})" if frames else ""
    return f"{type(exc).__name__}: {exc}{where}"


def _move_into_place(tmp: Path, final: Path) -> dict[str, Any] | None:
    """Rename ``tmp`` to ``final``: None once it is there, or the record of the complete cell that
    another run put there first (``tmp`` is then the caller's to remove)."""
    try:
        os.rename(tmp, final)
        return None
    except OSError as exc:
        done = read_cell(final)
        if done is not None:
            return done  # another run rendered the same scene first: its files are as good as ours
        raise PhongrefError(f"{final}: exists and is not a complete sweep cell ({exc.strerror}); "
                            "remove it to render this cell") from None


def read_cell(folder: Path) -> dict[str, Any] | None:
    """The record of a complete cell in ``folder``; None if there is none (or it is not whole)."""
    try:
        if folder.is_symlink() or not folder.is_dir():
            return None
        data = json.loads((folder / CELL_FILE).read_text(encoding="utf-8"))
    except (OSError, ValueError, UnicodeDecodeError):
        return None
    if not isinstance(data, dict) or data.get("phongref") != "sweep-cell" or data.get("status") != "ok":
        return None
    files = [*data.get("images", {}).values(), *data.get("exr", {}).values()]
    if not files or not all(isinstance(f, str) and (folder / f).is_file() for f in files):
        return None
    return data
