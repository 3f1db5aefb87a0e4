"""Time Whitted ray tracing: the whitted_1980 setup at 512², 1 spp, depth 5, native next to Mitsuba.

Usage::

    python benchmarks/bench_whitted.py                  # 512², 1 spp
    python benchmarks/bench_whitted.py --size 1024 --spp 4

A whole render each (best of ``--repeat``); Mitsuba llvm_ad_rgb warm (after
one render that compiles its kernels), in the same process. Also prints the
live rays per depth of the native wavefront and the share of its time spent
tracing them (intersection tests: the lecture's "up to 95 %"). Target
(issue 11): native within 3× of Mitsuba.
"""

from __future__ import annotations

import argparse
import time

from common import best_of  # benchmarks/ is the script's own folder


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--size", type=int, default=512)
    ap.add_argument("--spp", type=int, default=1)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--setup", default="whitted_1980")
    args = ap.parse_args()

    from phongref import setups
    from phongref.mitsuba.render import render_mitsuba, set_variant
    from phongref.native import render
    from phongref.native.camera import primary_rays
    from phongref.native.materials import ShadingTables
    from phongref.native.shapes import Geometry
    from phongref.native.whitted import WhittedStats, trace_whitted

    s = setups.load(args.setup).with_render(width=args.size, height=args.size, spp=args.spp)
    render(s)
    native = best_of(lambda: render(s), args.repeat)
    set_variant("llvm_ad_rgb")
    render_mitsuba(s, "llvm_ad_rgb")
    mitsuba = best_of(lambda: render_mitsuba(s, "llvm_ad_rgb"), args.repeat)
    r = s.render
    print(f"{args.setup}, {r.width}×{r.height}, {r.spp} spp, max_depth {r.max_depth}")
    print("| native s | Mitsuba llvm warm s | native / Mitsuba |")
    print("|---:|---:|---:|")
    print(f"| {native:.3f} | {mitsuba:.3f} | {native / mitsuba:.2f}× |")

    stats = WhittedStats()
    o, d = primary_rays(s.camera, r.width, r.height, r.strata)
    t0 = time.perf_counter()
    trace_whitted(s, Geometry(s), ShadingTables.from_scene(s), o, d, stats=stats)
    whole = time.perf_counter() - t0
    print("\n| depth | live rays | hits | tracing s |")
    print("|---:|---:|---:|---:|")
    for i, (n, h, sec) in enumerate(zip(stats.rays, stats.hits, stats.trace_seconds, strict=True)):
        print(f"| {i} | {n:,} | {h:,} | {sec:.3f} |".replace(",", " "))
    print(f"\nnearest-hit tracing: {sum(stats.trace_seconds):.3f} s of {whole:.3f} s "
          f"({100 * sum(stats.trace_seconds) / whole:.0f} %; shadow rays are counted in shading)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
