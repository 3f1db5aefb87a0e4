"""Time the native renderer and Mitsuba on every built-in setup.

Usage::

    python benchmarks/bench_render.py                 # 512², 1 and 16 spp, both renderers
    python benchmarks/bench_render.py --no-mitsuba    # native only
    python benchmarks/bench_render.py --size 256 --setups phong shadows
    python benchmarks/bench_render.py --variants llvm_ad_rgb --repeat 7   # the ratio table only

Native times are the best of ``--repeat`` runs, after one warm-up, excluding
interpreter start-up; peak memory is numpy's peak allocation (tracemalloc)
during one 16-spp render. Mitsuba's first run in this process (scene load,
tracing and kernel compilation) is reported apart from warm runs; warm
llvm runs alternate with the native ones (one native render, one Mitsuba
render, ``--repeat`` times), so that both see the same load on a shared
machine, and ``native/llvm`` is the ratio of the two bests. The benchmark runs
with a fresh, empty Dr.Jit kernel cache (a temporary HOME) unless
``--keep-kernel-cache`` is given, so "first" really includes compilation.
The scalar variant runs Python per sample, so it is timed at
``--scalar-spp`` (default 1) only.

Then, unless ``--no-profile``: where the native time goes, per stage, for
each local-model setup at ``--profile-spp`` (default the largest ``--spp``),
one thread (best of ``--repeat`` by total): camera rays, nearest hits
(``Geometry.trace``), shading, shadow rays, the box filter, and the rest
(tile assembly, tables, thread pool). And unless ``--no-compile-times``: the
one-off compilation of the numba kernels (:mod:`phongref.native.kernels`) in
an empty numba cache, their load from the cache in a new process, and the
wall time of ``phongref render`` of a small image (which does not load them).
"""

from __future__ import annotations

import argparse
import collections
import contextlib
import os
import subprocess
import sys
import tempfile
import time
import tracemalloc

import numpy as np
from common import best_of  # benchmarks/ is the script's own folder

STAGES = ("camera", "intersection", "shading", "shadow rays", "box filter", "other")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--size", type=int, default=512)
    ap.add_argument("--spp", type=int, nargs="+", default=[1, 16])
    ap.add_argument("--setups", nargs="*")
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--no-mitsuba", action="store_true")
    ap.add_argument("--variants", nargs="+", default=["llvm_ad_rgb", "scalar_rgb"])
    ap.add_argument("--scalar-spp", type=int, default=1)
    ap.add_argument("--keep-kernel-cache", action="store_true")
    ap.add_argument("--no-profile", action="store_true", help="skip the per-stage profile")
    ap.add_argument("--profile-spp", type=int, help="spp of the stage profile (default: the largest --spp)")
    ap.add_argument("--no-compile-times", action="store_true",
                    help="skip timing the numba kernels' compilation")
    args = ap.parse_args()

    if not args.no_mitsuba and not args.keep_kernel_cache and "PHONGREF_BENCH_CHILD" not in os.environ:
        with tempfile.TemporaryDirectory(prefix="phongref-bench-home-") as home:
            env = dict(os.environ, HOME=home, PHONGREF_BENCH_CHILD="1")
            return subprocess.call([sys.executable, *sys.argv], env=env)

    from phongref import setups
    from phongref.native import render

    names = args.setups or setups.names()
    variants = []
    if not args.no_mitsuba:
        from phongref.mitsuba.render import render_mitsuba
        from phongref.mitsuba.variant import FAST_VARIANT, probe_variant

        for v in args.variants:
            if v == FAST_VARIANT and probe_variant(v) is not None:
                print(f"# {v} unavailable: {probe_variant(v)}")
                continue
            variants.append(v)
    llvm = next((v for v in variants if v.startswith("llvm")), None)

    cols = [f"native {s} spp" for s in args.spp] + [f"peak MiB {max(args.spp)} spp"]
    for v in variants:
        spps = args.spp if v.startswith("llvm") else [args.scalar_spp]
        cols += [f"{v} first"] + [f"{v} warm {s} spp" for s in spps]
    if llvm:
        cols += [f"native/llvm {s} spp" for s in args.spp]
    print(f"# {args.size}x{args.size}, times in seconds (best of {args.repeat}), "
          f"{os.cpu_count()} CPUs, numpy {np.__version__}, load average at start {_load()}")
    print("| setup | " + " | ".join(cols) + " |")
    print("|---" * (len(cols) + 1) + "|")
    worst = {c: 0.0 for c in cols}
    for name in names:
        base = setups.load(name)
        cell: dict[str, float] = {}
        if llvm:  # the first render compiles: before the warm ones it alternates with
            first = base.with_render(width=args.size, height=args.size, spp=args.spp[0])
            t0 = time.perf_counter()
            render_mitsuba(first, variant=llvm)
            cell[f"{llvm} first"] = time.perf_counter() - t0
        for spp in args.spp:
            scene = base.with_render(width=args.size, height=args.size, spp=spp)
            render(scene)  # warm-up (thread pool, caches, numba kernels)
            runs = {"native": lambda s=scene: render(s)}
            if llvm:
                render_mitsuba(scene, variant=llvm)
                runs[llvm] = lambda s=scene: render_mitsuba(s, variant=llvm)
            best = _alternating_bests(runs, args.repeat)
            cell[f"native {spp} spp"] = best["native"]
            if llvm:
                cell[f"{llvm} warm {spp} spp"] = best[llvm]
                cell[f"native/llvm {spp} spp"] = best["native"] / best[llvm]
        tracemalloc.start()
        render(base.with_render(width=args.size, height=args.size, spp=max(args.spp)))
        cell[f"peak MiB {max(args.spp)} spp"] = tracemalloc.get_traced_memory()[1] / 2**20
        tracemalloc.stop()
        for v in variants:
            if v == llvm:
                continue
            spps = args.spp if v.startswith("llvm") else [args.scalar_spp]
            first = base.with_render(width=args.size, height=args.size, spp=spps[0])
            t0 = time.perf_counter()
            render_mitsuba(first, variant=v)
            cell[f"{v} first"] = time.perf_counter() - t0
            for spp in spps:
                scene = base.with_render(width=args.size, height=args.size, spp=spp)
                render_mitsuba(scene, variant=v)
                reps = args.repeat if v.startswith("llvm") else 1
                cell[f"{v} warm {spp} spp"] = best_of(lambda s=scene, v=v: render_mitsuba(s, variant=v), reps)
        for c in cols:
            worst[c] = max(worst[c], cell[c])
        print(f"| {name} | " + " | ".join(_fmt(c, cell[c]) for c in cols) + " |", flush=True)
    print("| **worst** | " + " | ".join(_fmt(c, worst[c]) for c in cols) + " |")
    print(f"# load average at end {_load()}")

    if not args.no_profile:
        spp = args.profile_spp or max(args.spp)
        local = [n for n in names if setups.load(n).render.integrator == "local"]
        print(f"\n# where the native time goes: {args.size}x{args.size}, {spp} spp, 1 thread, seconds "
              f"(best of {args.repeat} by total); shading excludes the shadow rays")
        print("| setup | " + " | ".join(STAGES) + " | total |")
        print("|---" * (len(STAGES) + 2) + "|")
        for name in local:
            scene = setups.load(name).with_render(width=args.size, height=args.size, spp=spp)
            stages, total = stage_profile(scene, args.repeat)
            print(f"| {name} | " + " | ".join(f"{stages[s]:.3f}" for s in STAGES) + f" | {total:.3f} |",
                  flush=True)

    if not args.no_compile_times:
        print("\n# numba kernels (phongref.native.kernels), each in a new process")
        for line in kernel_times():
            print(line)
    return 0


def _fmt(col: str, x: float) -> str:
    if col.startswith("peak"):
        return f"{x:.1f}"
    if col.startswith("native/"):
        return f"{x:.2f}×"
    return f"{x:.3f}"


def _load() -> str:
    return " ".join(f"{x:.2f}" for x in os.getloadavg())


def _alternating_bests(runs: dict, repeat: int) -> dict[str, float]:
    """The best time of each of ``runs`` (name → callable), run in turn ``repeat`` times."""
    best = {name: float("inf") for name in runs}
    for _ in range(repeat):
        for name, fn in runs.items():
            best[name] = min(best[name], best_of(fn, 1))
    return best


@contextlib.contextmanager
def _timed(acc: collections.Counter, owner, name: str, stage: str):
    """Time every call of ``owner.name`` into ``acc[stage]`` while the context is open."""
    fn = getattr(owner, name)

    def timed(*a, **k):
        t0 = time.perf_counter()
        try:
            return fn(*a, **k)
        finally:
            acc[stage] += time.perf_counter() - t0

    setattr(owner, name, timed)
    try:
        yield
    finally:
        setattr(owner, name, fn)


def stage_profile(scene, repeat: int) -> tuple[dict[str, float], float]:
    """Seconds per stage of a one-thread native render of ``scene`` (the run with the best total)."""
    from phongref.native import kernels, pipeline, render, shading
    from phongref.native.shapes import Geometry

    render(scene, threads=1)  # warm-up
    best: tuple[float, collections.Counter] | None = None
    for _ in range(repeat):
        acc: collections.Counter = collections.Counter()
        with contextlib.ExitStack() as stack:
            for owner, name, stage in ((pipeline, "primary_rays", "camera"),
                                       (Geometry, "trace", "intersection"),
                                       (pipeline, "shade_hits", "shading"),
                                       (shading, "light_blocked", "shadow rays"),
                                       (pipeline, "filter_tile", "box filter"),
                                       (kernels, "film_tile", "box filter")):
                stack.enter_context(_timed(acc, owner, name, stage))
            t0 = time.perf_counter()
            render(scene, threads=1)
            total = time.perf_counter() - t0
        if best is None or total < best[0]:
            best = (total, acc)
    total, acc = best
    stages = {s: acc[s] for s in STAGES}
    stages["shading"] -= stages["shadow rays"]  # shade_hits contains them
    stages["other"] = total - sum(stages.values())
    return stages, total


_CHILD = """
import time
from phongref import setups
from phongref.native import render
s = setups.load("shadows").with_render(width=512, height=512, spp=1)
t0 = time.perf_counter(); render(s); t1 = time.perf_counter(); render(s); t2 = time.perf_counter()
print(t1 - t0, t2 - t1)
"""


def kernel_times() -> list[str]:
    """The kernels' compile time (empty numba cache), load time (cached), and ``phongref render`` times."""
    lines = []
    with tempfile.TemporaryDirectory(prefix="phongref-numba-") as cache:
        env = dict(os.environ, NUMBA_CACHE_DIR=cache)
        for label in ("compile (empty numba cache, once per install)", "load from the numba cache"):
            out = subprocess.run([sys.executable, "-c", _CHILD], env=env, capture_output=True, text=True,
                                 check=True).stdout.split()
            first, second = float(out[0]), float(out[1])
            lines.append(f"# {label}: {first - second:.2f} s (first 512² 1-spp render {first:.2f} s, "
                         f"second {second:.3f} s)")
    with tempfile.TemporaryDirectory(prefix="phongref-render-") as out:
        for extra, label in (([], "a small image (128×96, 4 spp; below the kernels' 512²·1 samples)"),
                             (["--width", "512", "--height", "512", "--spp", "1"],
                              "512², 1 spp (loads them)")):
            cmd = [sys.executable, "-m", "phongref.cli", "render", "shadows", "-o", f"{out}/x.png", *extra]
            t0 = time.perf_counter()
            subprocess.run(cmd, capture_output=True, check=True)
            lines.append(f"# `phongref render shadows` of {label}: {time.perf_counter() - t0:.2f} s "
                         "wall, interpreter start-up and imports included")
    return lines


if __name__ == "__main__":
    sys.exit(main())
