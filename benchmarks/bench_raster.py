"""Time the scanline rasterizer on a ~100 k-triangle mesh at 512², next to the native ray caster.

Usage::

    python benchmarks/bench_raster.py                    # uv sphere 224×224 (99 904 triangles), 512², 1 spp
    python benchmarks/bench_raster.py --size 1024 --spp 4

A whole native render (mesh preparation, rasterization or ray casting,
shading, film), best of ``--repeat`` after one warm-up, for Gouraud and
Phong shading in the rasterizer's two interpolation modes and with the ray
caster. The rasterizer scans the uv sphere's quads whole in screen mode and
its triangles in perspective mode.
"""

from __future__ import annotations

import argparse

from common import best_of  # benchmarks/ is the script's own folder


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--size", type=int, default=512)
    ap.add_argument("--spp", type=int, default=1)
    ap.add_argument("--segments", type=int, default=224,
                    help="uv sphere rings = segments (224: 99 904 triangles)")
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()

    from phongref import parse_scene
    from phongref.native import render

    print("| shading | triangles | raster screen s | raster perspective s | ray caster s |")
    print("|---|---:|---:|---:|---:|")
    for shading in ("gouraud", "phong"):
        s = parse_scene({
            "ambient": [0.2, 0.2, 0.2],
            "render": {"width": args.size, "height": args.size, "spp": args.spp},
            "camera": {"origin": [0.0, 0.5, 5.0], "target": [0.0, 0.0, 0.0], "up": [0.0, 1.0, 0.0]},
            "lights": [{"type": "point", "position": [-3.0, 3.0, 5.0], "intensity": [1.0, 1.0, 1.0]}],
            "materials": {"m": {"ka": 0.2, "kd": 0.6, "ks": 0.4, "n": 20.0, "Od": [0.8, 0.2, 0.1]}},
            "objects": [{"type": "mesh", "material": "m", "shading": shading,
                         "generate": {"kind": "uv_sphere", "rings": args.segments, "segments": args.segments,
                                      "radius": 1.5}}]}, "<bench_raster>")
        times = []
        for raster in ("screen", "perspective", None):
            render(s, raster=raster)  # warm-up: numba kernels compiled (or loaded from cache)
            times.append(best_of(lambda s=s, r=raster: render(s, raster=r), args.repeat))
        count = f"{s.objects[0].faces.shape[0]:,}".replace(",", " ")
        print(f"| {shading} | {count} | " + " | ".join(f"{t:.3f}" for t in times) + " |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
