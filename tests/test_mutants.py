"""The comparison with Mitsuba notices small errors: every mutant of ``tests/mutants.py`` is caught.

Each mutant is applied to a copy of the ``phongref`` package, and ``phongref
compare SETUPS --against mitsuba --json`` runs in a separate process with
that copy first on the path: it must exit 1 with at least one of its setups
failing (a mutant that crashes, or whose setups all pass, is reported). A
mutant marked ``equivalent`` (it changes nothing observable) or ``gap`` (a
known blind spot of the comparison) must instead pass, which pins the claim.
The unmodified copy first runs the same setups at the same sizes and must
pass them all (the control: a failure is the mutant's, not the harness's).

The processes are forked, two at a time, from a multiprocessing forkserver
that has imported the third-party modules phongref's CLI preloads (numpy,
Mitsuba, colour-science, matplotlib, …): that saves ~3 s per process, most
of a small comparison. Each worker then imports phongref from its copy
(:func:`mutants.compare_in_copy`); one mutant also runs as a plain
``python -m phongref.cli`` subprocess, which must give the same verdicts.

``python tests/mutants.py`` runs them all and prints the table: each mutant,
the setups that caught it, and the failing metrics (:func:`main`).
"""

from __future__ import annotations

import json
import multiprocessing
import os
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

import pytest
from mutants import MUTANTS, SMALL, Mutant, apply, check, compare_argv, compare_in_copy, copy_package

import phongref
from phongref import models, setups
from phongref.references import reference_dir

#: The package under test (its files are copied, never changed).
PACKAGE = Path(phongref.__file__).resolve().parent
#: Worker processes at a time (the development machine has 2 cores).
WORKERS = 2
#: What the forkserver imports once: phongref's CLI preloads (phongref.interrupts), Mitsuba, the
#: driver module (which imports nothing of phongref) and pytest (each worker imports the parent's
#: main module again, pytest's under pytest; hence also ``python tests/mutants.py``, not this file).
PRELOAD = ["numpy", "PIL.Image", "OpenEXR", "colour", "matplotlib.pyplot", "rich.progress", "skimage.metrics",
           "flip_evaluator", "jinja2", "scipy.ndimage", "mitsuba", "drjit", "numba", "pytest", "mutants"]
#: The mutant that also runs as a plain CLI subprocess.
CROSS_CHECK = "fatt_foley_no_clamp"

Run = tuple[tuple[str, ...], str, tuple[str, ...]]  # setups, against, size arguments


@dataclass
class Outcome:
    """One ``phongref compare --json`` run: its exit code and, per failing setup, the failed checks."""

    rc: int | None
    seconds: float
    failed: dict[str, list[tuple[str, float, float]]] = field(default_factory=dict)  # metric, measured, limit
    passed: list[str] = field(default_factory=list)
    error: str = ""  # stderr's tail where the output held no verdicts
    flips: dict[str, str] = field(default_factory=dict)  # setup → its flips, where it had any

    @property
    def caught(self) -> bool:
        """A comparison failed (exit 1 with verdicts), not a crash."""
        return self.rc == 1 and not self.error and bool(self.failed)

    @property
    def clean(self) -> bool:
        """Every comparison passed."""
        return self.rc == 0 and not self.error and not self.failed


def outcome(rc: int | None, stdout: str, stderr: str, seconds: float) -> Outcome:
    """The verdicts of a ``compare --json`` run from its exit code and output."""
    out = Outcome(rc, seconds)
    try:
        results = json.loads(stdout)["results"]
    except (ValueError, KeyError, TypeError):
        out.error = (stderr.strip() or stdout.strip())[-3000:] or f"exit {rc}, no output"
        return out
    for r in results:
        flips = r.get("edge_flips") or {}
        if flips.get("count"):
            out.flips[r["name"]] = (f"{flips['count']} flips, {flips.get('ties', '?')} ties (largest margin "
                                    f"{flips.get('largest_tie_margin', float('nan')):.2g}), max_rel "
                                    f"{flips.get('raw_max_rel', float('nan')):.3g} with them")
        if r["passed"]:
            out.passed.append(r["name"])
        else:
            out.failed[r["name"]] = [(c["metric"], c["measured"], c["threshold"]) for c in r["checks"]
                                     if not c["passed"]]
    return out


def environment() -> dict[str, str]:
    """What the workers add to their environment: the stored references of this checkout."""
    return {"PHONGREF_REFERENCE_DIR": str(reference_dir())}


def control_runs(mutants: tuple[Mutant, ...] = MUTANTS) -> list[Run]:
    """Each (against, sizes) of the table with the union of its setups: what the control runs."""
    groups: dict[tuple[str, tuple[str, ...]], list[str]] = {}
    for m in mutants:
        names = groups.setdefault((m.against, m.args if m.against == "mitsuba" else ()), [])
        names.extend(n for n in m.setups if n not in names)
    return [(tuple(names), against, args) for (against, args), names in groups.items()]


def run_all(work: Path, mutants: tuple[Mutant, ...] = MUTANTS
            ) -> tuple[list[tuple[Run, Outcome]], dict[str, Outcome]]:
    """The control runs (unmutated copy) and every mutant's run, ``WORKERS`` processes at a time.

    Every mutant's old text is checked first (AssertionError naming all that do not occur exactly once).
    """
    stale = []
    for m in mutants:
        try:
            check(m, PACKAGE)
        except AssertionError as exc:
            stale.append(str(exc))
    if stale:
        raise AssertionError("\n".join(stale))
    template_root = work / "control"
    template = copy_package(PACKAGE, template_root)
    env = environment()
    runs = control_runs(mutants)
    # numba reads NUMBA_CACHE_DIR when it is imported (in the forkserver): its cache must be the
    # in-tree one of each copy (copied with it), not one keyed by the copy's path.
    os.environ.pop("NUMBA_CACHE_DIR", None)
    context = multiprocessing.get_context("forkserver")
    context.set_forkserver_preload(PRELOAD)
    with context.Pool(WORKERS, maxtasksperchild=1) as pool:
        # The control first: it also fills the template's numba cache, which each mutant's copy inherits.
        jobs = [(str(template_root), compare_argv(*run), env) for run in runs]
        controls = list(zip(runs, [outcome(*r) for r in pool.starmap(compare_in_copy, jobs, chunksize=1)],
                            strict=True))
        # The slowest first (big renders, then many setups), so that the workers finish together.
        order = sorted(mutants, key=lambda m: (m.args != SMALL, len(m.setups)), reverse=True)
        jobs = [(str(work / m.name), compare_argv(m.setups, m.against, m.args), env, str(template), m)
                for m in order]
        results = pool.starmap(compare_in_copy, jobs, chunksize=1)
    outcomes = {m.name: outcome(*result) for m, result in zip(order, results, strict=True)}
    return controls, outcomes


def run_cli(work: Path, mutant: Mutant) -> Outcome:
    """The mutant run as a plain ``python -m phongref.cli`` subprocess, its copy first on PYTHONPATH."""
    root = work / f"cli-{mutant.name}"
    apply(mutant, copy_package(PACKAGE, root))
    env = {**os.environ, **environment()}
    env["PYTHONPATH"] = os.pathsep.join([str(root), *filter(None, [env.get("PYTHONPATH")])])
    env.pop("NUMBA_CACHE_DIR", None)
    t0 = time.perf_counter()
    proc = subprocess.run([sys.executable, "-m", "phongref.cli",
                           *compare_argv(mutant.setups, mutant.against, mutant.args)],
                          cwd=root, env=env, capture_output=True, text=True, timeout=600)
    return outcome(proc.returncode, proc.stdout, proc.stderr, time.perf_counter() - t0)


def problems(controls: list[tuple[Run, Outcome]], outcomes: dict[str, Outcome],
             mutants: tuple[Mutant, ...] = MUTANTS) -> list[str]:
    """What went wrong: a control that did not pass, a mutant not caught, an equivalent or gap one caught."""
    found = []
    for (_names, against, args), out in controls:
        if not out.clean:
            found.append(f"control ({against} {' '.join(args)}): exit {out.rc}; failed {sorted(out.failed)} "
                         f"{out.error}")
    for m in mutants:
        out = outcomes[m.name]
        if m.equivalent or m.gap:
            if not out.clean:
                kind = "equivalent" if m.equivalent else "a gap of the comparison (make it a plain mutant)"
                found.append(f"{m.name}: declared {kind}, but exit {out.rc}: failed {out.failed} {out.error}")
        elif not out.caught:
            found.append(f"{m.name} ({m.description}): not caught on {', '.join(m.setups)}: exit {out.rc} "
                         f"{out.error}")
    return found


def table(outcomes: dict[str, Outcome], mutants: tuple[Mutant, ...] = MUTANTS) -> str:
    """Markdown: each mutant, what it covers, the setups that caught it and their failing metrics."""
    lines = ["| mutant | covers | error | caught by | failing metrics (measured / threshold) | s |",
             "|---|---|---|---|---|---|"]
    for m in mutants:
        out = outcomes[m.name]
        where = (" (stored reference)" if m.against == "reference"
                 else "" if m.args == SMALL else f" ({' '.join(m.args)})")
        if out.error:
            caught, metrics = "CRASH", out.error.strip().splitlines()[-1][:100]
        elif out.failed:
            caught = ", ".join(out.failed) + where
            metrics = "; ".join(f"{name}: " + ", ".join(f"{k} {v:.3g} / {t:.3g}" for k, v, t in checks[:3])
                                for name, checks in out.failed.items())
        else:
            caught = "none" + where
            metrics = (f"equivalent: {m.equivalent}" if m.equivalent else f"GAP: {m.gap}" if m.gap
                       else "NOT CAUGHT")
            if out.flips:
                metrics += " — " + "; ".join(f"{name}: {text}" for name, text in out.flips.items())
        cells = (m.name, m.covers, m.description, caught, metrics, f"{out.seconds:.1f}")
        lines.append("| " + " | ".join(c.replace("|", "\\|") for c in cells) + " |")
    return "\n".join(lines)


def test_the_table_follows_the_code():
    """Each mutant's old text occurs exactly once in the package, its setups exist, names are unique."""
    names = set(setups.names())
    seen = set()
    for m in MUTANTS:
        assert m.name not in seen, f"two mutants named {m.name!r}"
        seen.add(m.name)
        check(m, PACKAGE)
        assert m.new != m.old and m.setups and set(m.setups) <= names, m.name
        assert m.against in ("mitsuba", "reference"), m.name
        assert not (m.equivalent and m.gap), m.name


def test_every_model_has_a_mutant():
    covered = {m.covers.removeprefix("models.") for m in MUTANTS if m.covers.startswith("models.")}
    assert set(models.__all__) <= covered, set(models.__all__) - covered


def test_apply_refuses_text_that_is_not_there_once(tmp_path):
    (tmp_path / "models.py").write_text("a = 1\na = 1\n")
    with pytest.raises(AssertionError, match="occurs 2 times"):
        apply(Mutant("x", "models.dot", "models.py", "a = 1", "a = 2", "", ("phong",)), tmp_path)
    with pytest.raises(AssertionError, match="occurs 0 times"):
        apply(Mutant("y", "models.dot", "models.py", "b = 1", "b = 2", "", ("phong",)), tmp_path)


@pytest.mark.slow
def test_every_mutant_is_caught(tmp_path, monkeypatch):
    """Every mutant fails a comparison (each equivalent or gap one passes); the unmutated copy passes them all."""
    monkeypatch.delenv("NUMBA_CACHE_DIR", raising=False)
    controls, outcomes = run_all(tmp_path)
    print(table(outcomes))
    found = problems(controls, outcomes)
    # The worker's verdicts are the command's: one mutant again as a plain subprocess.
    mutant = next(m for m in MUTANTS if m.name == CROSS_CHECK)
    plain = run_cli(tmp_path, mutant)
    if (plain.rc, plain.failed.keys(), plain.error) != (outcomes[CROSS_CHECK].rc, outcomes[CROSS_CHECK].failed.keys(),
                                                        ""):
        found.append(f"{CROSS_CHECK} as a plain subprocess: exit {plain.rc}, failed {sorted(plain.failed)} "
                     f"{plain.error}; in a worker: exit {outcomes[CROSS_CHECK].rc}")
    assert not found, "\n".join(found)


def main() -> None:
    """Run every mutant and print the table (``python tests/mutants.py``)."""
    with tempfile.TemporaryDirectory(prefix="phongref-mutants-") as work:
        t0 = time.perf_counter()
        controls, outcomes = run_all(Path(work))
        print(table(outcomes))
        for line in problems(controls, outcomes):
            print("PROBLEM:", line)
        print(f"\n{len(MUTANTS)} mutants, {len(controls)} control runs: {time.perf_counter() - t0:.0f} s")
