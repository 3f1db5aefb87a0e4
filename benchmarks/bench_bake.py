"""Time ``phongref bake``'s core: a 1024² normal map from a ~300 k-triangle high-poly mesh.

Usage::

    python benchmarks/bench_bake.py                 # displaced uv sphere 300×500 (299 000 triangles), 1024²
    python benchmarks/bench_bake.py --size 2048 --rings 400 --segments 800

The high-poly mesh is a uv sphere displaced by seeded gradient noise (as the
``bake_high`` setup, finer), the low-poly one a 16×32 uv sphere (960
triangles). Each bake is whole: the high-poly BVH build, the uv coverage,
the cage rays and the dilation (best of ``--repeat`` after one warm-up that
compiles the numba kernels). Target (issue 10): under 10 s natively.
"""

from __future__ import annotations

import argparse

from common import best_of  # benchmarks/ is the script's own folder


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--size", type=int, default=1024)
    ap.add_argument("--rings", type=int, default=300)
    ap.add_argument("--segments", type=int, default=500)
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()

    from phongref.native.bake import bake_normal_map
    from phongref.scene import ProceduralHeight, meshes

    high = meshes.displace(meshes.uv_sphere(args.rings, args.segments),
                           ProceduralHeight("noise", (24.0, 12.0), 7), 0.03)
    low = meshes.uv_sphere(16, 32)
    bake_normal_map(high, low, 64)  # compiles the kernels
    seconds = best_of(lambda: bake_normal_map(high, low, args.size), args.repeat)
    result = bake_normal_map(high, low, args.size)
    print("| high-poly triangles | low-poly triangles | map | texels covered | found the high-poly "
          "| seconds |")
    print("|---:|---:|---|---:|---:|---:|")
    covered = int(result.covered.sum())
    print(f"| {len(high.faces):,} | {len(low.faces):,} | {args.size}² | {covered:,} | "
          f"{int(result.hit.sum()) / covered:.1%} | {seconds:.2f} |".replace(",", " "))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
