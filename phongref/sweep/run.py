"""``phongref sweep``: plan a sweep (every check before any work), run its cells, write its page."""

from __future__ import annotations

import json
import os
import platform
import shutil
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from phongref.errors import PhongrefError
from phongref.outputs import refuse_overwriting_inputs
from phongref.sweep.cell import TMP_PREFIX, CellTask, cells_dir, read_cell
from phongref.sweep.grid import (
    RENDERERS,
    Cell,
    absolute_files,
    build_grid,
    cell_key,
    file_digests,
    validate_cells,
)
from phongref.sweep.metrics import check_metric
from phongref.sweep.params import Param, parse_param

__all__ = ["Plan", "SweepResult", "plan_sweep", "run_sweep", "SUMMARY_FILE"]

#: The sweep's own summary beside its page; it also marks the folder as a sweep's.
SUMMARY_FILE = "sweep.json"
PAGE = "index.html"


@dataclass
class Plan:
    """A checked sweep: its scene, parameters, cells and the task of each cell (same order)."""

    name: str
    source: str
    renderer: str
    params: list[Param]
    cells: list[Cell]
    tasks: list[CellTask]
    out: Path
    metric: str
    encoding: str
    #: Every file the scene names (absolute) and the SHA-256 of its contents (part of each cell's hash).
    files: dict[str, str] = field(default_factory=dict)


@dataclass
class SweepResult:
    """What a run did: one record per cell (in the plan's order), and how long it took.

    ``rendered`` counts the cells this run rendered (failures not included),
    ``skipped`` those that were already in the folder.
    """

    plan: Plan
    records: list[dict[str, Any]]
    rendered: int
    skipped: int
    seconds: float
    where: str
    page: Path
    variants: list[str] = field(default_factory=list)

    @property
    def failed(self) -> list[dict[str, Any]]:
        return [r for r in self.records if r.get("status") != "ok"]

    @property
    def comparisons_failed(self) -> list[dict[str, Any]]:
        return [r for r in self.records if r.get("status") == "ok" and r.get("passed") is False]


def _claim_folder(out: Path) -> None:
    """Refuse an output folder that is a file, or holds a page, summary or heat map that is not a sweep's."""
    for p in (out, *out.parents):
        if p.exists():
            if not p.is_dir():
                raise PhongrefError(f"-o {out}: {p} is not a directory")
            break
    if (out / ".phongref").exists():  # phongref report / gallery / check folders
        raise PhongrefError(f"-o {out}: holds another phongref page (a report or gallery); not replacing it: "
                            "choose another folder")
    # The sweep's own files (the page, its summary, the heat map) may replace only a sweep's: a user's
    # sweep.json or heatmap.png in a folder without a page is not written over either.
    ours = [n for n in _page_files() if (out / n).exists() or (out / n).is_symlink()]
    if ours:
        summary = out / SUMMARY_FILE
        why = ""
        if not summary.exists():
            why = f"no {SUMMARY_FILE}"
        else:
            try:
                data = json.loads(summary.read_text(encoding="utf-8"))
            except (OSError, ValueError) as exc:
                why = f"its {SUMMARY_FILE} is unreadable: {getattr(exc, 'strerror', None) or exc}"
            else:
                if not isinstance(data, dict) or data.get("phongref") != "sweep":
                    why = f"its {SUMMARY_FILE} is not a sweep's"
        if why:
            raise PhongrefError(f"-o {out}: {out / ours[0]} was not written by phongref sweep ({why}); not "
                                "replacing it: choose another folder")


def _page_files() -> tuple[str, ...]:
    """The files a sweep writes beside its cells, the page first."""
    from phongref.sweep.page import HEATMAP

    return (PAGE, SUMMARY_FILE, HEATMAP)


def _base_scene(item: str) -> tuple[str, str, str, dict[str, Any], Any]:
    """A setup or scene file → (display name, thresholds name, source path, TOML data, parsed scene).

    The scene is loaded (and so validated, its warnings shown once) before the
    sweep changes anything in it.
    """
    from phongref import setups
    from phongref.scene import tomllib

    name, scene = setups.resolve(item)
    data = tomllib.loads(Path(scene.source).read_text(encoding="utf-8"))
    # A scene file's thresholds go by its file name, which is never a setup's (phongref compare's rule).
    thresholds = name if setups.is_setup(item) else Path(item).name
    return name, thresholds, scene.source, data, scene


def plan_sweep(scene: str, params: list[str | Param], out: str | Path, renderer: str = "native",
               metric: str | None = None, encoding: str = "srgb") -> Plan:
    """Check everything about a sweep and list its cells, before any is rendered.

    Parameters
    ----------
    scene
        A built-in setup's name or a TOML scene file.
    params
        ``KEY=VALUES`` texts (or :class:`~phongref.sweep.params.Param`).
    out
        The sweep's folder.
    renderer
        ``native``, ``mitsuba`` or ``both`` (both, compared).
    metric
        What the heat map shows (default by renderer; :mod:`phongref.sweep.metrics`).
    encoding
        The display encoding of the cells' PNGs (``srgb`` or ``linear``).

    Raises
    ------
    PhongrefError
        For an unknown scene, a malformed or unknown ``--param`` (the message
        names it), a value the scene parser rejects in any cell, an unknown
        metric, or an output folder that holds something else.
    """
    from phongref.compare import MIN_SIDE

    if renderer not in RENDERERS:
        raise PhongrefError(f"--renderer {renderer}: choose from {', '.join(RENDERERS)}")
    out = Path(out)
    _claim_folder(out)
    metric = check_metric(metric, renderer)
    name, thresholds, source, data, base = _base_scene(scene)
    parsed = [parse_param(p) if isinstance(p, str) else p for p in params]
    # File names absolute, so that a worker in another folder reads the same files; their contents
    # go into each cell's hash, so that an edited texture or mesh renders its cells again.
    data, files = absolute_files(data, source)
    refuse_overwriting_inputs("-o", [out / n for n in _page_files()],
                              {**dict.fromkeys(files, "a file the scene names"), **base.input_files()})
    digests = file_digests(files)
    resolved, cells = build_grid(data, parsed, base)
    validate_cells(cells, resolved, source, MIN_SIDE if renderer == "both" else 1)
    folder = str(out.resolve())
    where = str(Path(source).resolve()) if not source.startswith("<") else source
    tasks = [CellTask(key=cell_key(c, renderer, source, encoding, thresholds, digests),
                      label=c.label(resolved),
                      params=tuple((p.key, v) for p, v in zip(resolved, c.values, strict=True)),
                      index=c.index, data=c.data, source=where, renderer=renderer, encoding=encoding,
                      name=thresholds, out=folder)
             for c in cells]
    return Plan(name, source, renderer, resolved, cells, tasks, out, metric, encoding, digests)


def _clean_stale(folder: Path) -> None:
    """Remove half-written cells of runs on this host whose process is gone (a killed worker)."""
    if not folder.is_dir():
        return
    host = platform.node()
    for tmp in folder.glob(f"{TMP_PREFIX}*"):
        try:
            _key, rest = tmp.name[len(TMP_PREFIX):].split("-", 1)
            where, pid, _rand = rest.rsplit("-", 2)
            pid_n = int(pid)
        except ValueError:
            continue  # not named by phongref: not ours to remove
        if where != host or not tmp.is_dir() or tmp.is_symlink() or pid_n <= 0:
            continue
        try:
            os.kill(pid_n, 0)
        except ProcessLookupError:
            shutil.rmtree(tmp, ignore_errors=True)
        except OSError:  # another user's live process
            pass


def run_sweep(plan: Plan, executor: str = "dask", scheduler: str | None = None, workers: int | None = None,
              command: str | None = None, via: str | None = None) -> SweepResult:
    """Render the cells of ``plan`` not yet in its folder, then write the page.

    ``executor``: ``"dask"`` (a local cluster, or the one at ``scheduler``) or
    ``"local"`` (this process, one cell after another). ``via`` names the
    scheduler's address in messages (``$DASK_SCHEDULER_ADDRESS=…``; default
    ``--scheduler …``). Should the cluster not be reached (or anything stop
    the run before a cell is written), the folders this run made are removed.
    """
    from phongref.sweep.page import write_page

    start = time.perf_counter()
    folder = cells_dir(plan.out)
    made, p = [], folder  # the folders this run makes, deepest first
    while not p.exists() and p != p.parent:
        made.append(p)
        p = p.parent
    folder.mkdir(parents=True, exist_ok=True)
    try:
        _clean_stale(folder)
        found = {t.key: read_cell(folder / t.key) for t in plan.tasks}
        todo = [t for t in plan.tasks if found[t.key] is None]
        records, where = _render_missing(plan, todo, found, executor, scheduler, workers, via)
    except BaseException:
        for p in made:  # a folder that holds anything now stays
            try:
                p.rmdir()
            except OSError:
                break
        raise
    ordered = [records[t.key] for t in plan.tasks]
    seconds = time.perf_counter() - start
    variants = sorted({r["variant"] for r in ordered if r.get("variant")})
    rendered = sum(records[t.key].get("status") == "ok" for t in todo)
    result = SweepResult(plan, ordered, rendered, len(plan.tasks) - len(todo), seconds, where,
                         plan.out / PAGE, variants)
    write_page(result, command)
    return result


def _render_missing(plan: Plan, todo: list[CellTask], found: dict[str, dict[str, Any] | None], executor: str,
                    scheduler: str | None, workers: int | None,
                    via: str | None) -> tuple[dict[str, dict[str, Any]], str]:
    """Render ``todo``: the record of every cell by key, and what rendered them."""
    from phongref.progress import progress_bar
    from phongref.sweep.execute import open_executor

    folder = cells_dir(plan.out)
    records = {k: v for k, v in found.items() if v is not None}
    where = "nothing to render"
    with progress_bar(f"sweep {plan.name}", len(plan.tasks)) as advance:
        if len(plan.tasks) > len(todo):
            advance("already rendered", steps=len(plan.tasks) - len(todo))
        if todo:
            with open_executor(executor, plan.out, len(todo), scheduler, workers, via,
                               tuple(plan.files)) as (run, where):
                for task, record in run(todo):
                    if record.get("status") == "ok" and read_cell(folder / task.key) is None:
                        record = record | {"status": "error", "error": (
                            f"rendered on {record.get('host')}, but {folder / task.key} is not here: the "
                            "workers must write to this machine's file system (one machine, or a shared "
                            "one)")}
                    records[task.key] = record
                    advance(task.label)
    return records, where
