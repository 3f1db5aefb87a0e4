"""Intersection tests and their share of a Whitted render's time, natively.

Usage::

    python benchmarks/bench_acceleration.py              # 128×96 rays; Whitted setups at 256×192, 1 spp

Part 1: tests per ray for clouds of 1 to 5 000 icosahedra (20 to 100 000
triangles), brute force vs bounding-box culling of objects vs the BVH
(``phongref.native.accel``; all three find the same nearest hits), and the
time each takes for the rays. Part 2: for every Whitted setup, the share of
the native render's time spent in intersection routines (nearest hits and
shadow rays: ``Geometry.trace``'s search and ``Geometry.occluded``), the
lecture's "up to 95 % of the total time".
"""

from __future__ import annotations

import argparse
import time


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rays", type=int, nargs=2, default=(128, 96))
    ap.add_argument("--size", type=int, nargs=2, default=(256, 192))
    args = ap.parse_args()

    from phongref import setups
    from phongref.native import render
    from phongref.native.accel import brute_force, bvh_traversal, object_culling
    from phongref.native.camera import primary_rays
    from phongref.native.shapes import Geometry
    from phongref.report.whitted import OBJECT_COUNTS, icosahedra
    from phongref.scene import Camera

    cam = Camera(origin=(0.0, 0.0, 10.0), target=(0.0, 0.0, 0.0), up=(0.0, 1.0, 0.0), fov=45.0)
    o, d = primary_rays(cam, args.rays[0], args.rays[1], 1)
    v, f, obj = icosahedra(1)
    brute_force(v, f, o[:1] if o.ndim == 2 else o, d[:1])  # compile
    object_culling(v, f, obj, o, d[:1])
    bvh_traversal(v, f, o, d[:1])
    print(f"{args.rays[0]}×{args.rays[1]} camera rays; tests per ray (seconds for all the rays)")
    print("| objects | triangles | brute force | box culling | BVH (boxes + triangles) |")
    print("|---:|---:|---:|---:|---:|")
    for n in OBJECT_COUNTS:
        v, f, obj = icosahedra(n)
        cells = []
        for fn, extra in ((brute_force, ()), (object_culling, (obj,)), (bvh_traversal, ())):
            t0 = time.perf_counter()
            c = fn(v, f, *extra, o, d)
            cells.append(f"{c.tests:.4g} ({time.perf_counter() - t0:.3f} s)")
        print(f"| {n} | {len(f)} | " + " | ".join(cells) + " |")

    from phongref.report.whitted import tests_by_kind

    print("\nA cloud of glass icosahedra, Whitted-traced to depth 4 (32×24 camera rays): tests per ray "
          "by kind")
    print("| objects | kind | rays | brute force | box culling | BVH |")
    print("|---:|---|---:|---:|---:|---:|")
    for r in tests_by_kind():
        print(f"| {r.objects} | {r.kind} | {r.rays} | {r.brute_force:.4g} | {r.culling:.4g} | {r.bvh:.4g} |")

    spent = {"t": 0.0}

    def timed(method):
        def wrapper(*a, **k):
            t0 = time.perf_counter()
            try:
                return method(*a, **k)
            finally:
                spent["t"] += time.perf_counter() - t0
        return wrapper

    nearest, occluded = Geometry.nearest, Geometry.occluded
    print(f"\nWhitted setups at {args.size[0]}×{args.size[1]}, 1 spp: share of the native render in "
          "intersection routines")
    print("| setup | render s | intersections s | share |")
    print("|---|---:|---:|---:|")
    for name in [n for n in setups.names() if n.startswith("whitted_")]:
        s = setups.load(name).with_render(width=args.size[0], height=args.size[1], spp=1)
        render(s)
        Geometry.nearest, Geometry.occluded = timed(nearest), timed(occluded)
        spent["t"] = 0.0
        try:
            t0 = time.perf_counter()
            render(s)
            whole = time.perf_counter() - t0
        finally:
            Geometry.nearest, Geometry.occluded = nearest, occluded
        print(f"| {name} | {whole:.3f} | {spent['t']:.3f} | {100 * spent['t'] / whole:.0f} % |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
