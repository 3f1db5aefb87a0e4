"""Time the native renderer and Mitsuba on every built-in setup.

Usage::

    python benchmarks/bench_render.py                 # 512², 1 and 16 spp, both renderers
    python benchmarks/bench_render.py --no-mitsuba    # native only
    python benchmarks/bench_render.py --size 256 --setups phong shadows

Native times are the best of ``--repeat`` runs, after one warm-up, excluding
interpreter start-up; peak memory is numpy's peak allocation (tracemalloc)
during one 16-spp render. Mitsuba's first run in this process (scene load,
tracing and kernel compilation) is reported apart from warm runs. The
benchmark runs with a fresh, empty Dr.Jit kernel cache (a temporary HOME)
unless ``--keep-kernel-cache`` is given, so "first" really includes
compilation. The scalar variant runs Python per sample, so it is timed at
``--scalar-spp`` (default 1) only.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
import tracemalloc

import numpy as np
from common import best_of  # benchmarks/ is the script's own folder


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

    cols = [f"native {s} spp" for s in args.spp] + [f"peak MiB {max(args.spp)} spp"]
    for v in variants:
        spps = args.spp if v.startswith("llvm") else [args.scalar_spp]
        cols += [f"{v} first"] + [f"{v} warm {s} spp" for s in spps]
    print(f"# {args.size}x{args.size}, times in seconds (best of {args.repeat}), "
          f"{os.cpu_count()} CPUs, numpy {np.__version__}")
    print("| setup | " + " | ".join(cols) + " |")
    print("|---" * (len(cols) + 1) + "|")
    worst = {c: 0.0 for c in cols}
    for name in names:
        row = []
        base = setups.load(name)
        for spp in args.spp:
            scene = base.with_render(width=args.size, height=args.size, spp=spp)
            render(scene)  # warm-up (thread pool, caches)
            row.append(best_of(lambda s=scene: render(s), args.repeat))
        tracemalloc.start()
        render(base.with_render(width=args.size, height=args.size, spp=max(args.spp)))
        row.append(tracemalloc.get_traced_memory()[1] / 2**20)
        tracemalloc.stop()
        for v in variants:
            spps = args.spp if v.startswith("llvm") else [args.scalar_spp]
            first = base.with_render(width=args.size, height=args.size, spp=spps[0])
            t0 = time.perf_counter()
            render_mitsuba(first, variant=v)
            row.append(time.perf_counter() - t0)
            for spp in spps:
                scene = base.with_render(width=args.size, height=args.size, spp=spp)
                render_mitsuba(scene, variant=v)
                reps = args.repeat if v.startswith("llvm") else 1
                row.append(best_of(lambda s=scene, v=v: render_mitsuba(s, variant=v), reps))
        for c, x in zip(cols, row, strict=True):
            worst[c] = max(worst[c], x)
        cells = [f"{x:.1f}" if c.startswith("peak") else f"{x:.3f}" for c, x in zip(cols, row, strict=True)]
        print(f"| {name} | " + " | ".join(cells) + " |", flush=True)
    cells = [f"{worst[c]:.1f}" if c.startswith("peak") else f"{worst[c]:.3f}" for c in cols]
    print("| **worst** | " + " | ".join(cells) + " |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
