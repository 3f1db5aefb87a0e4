"""Time a large shaded mesh with a shadowed light, native against Mitsuba llvm, in each shading mode.

Usage::

    python benchmarks/bench_mesh_render.py                     # teapot of ~300 k triangles, 512², 16 spp
    python benchmarks/bench_mesh_render.py --resolution 20 --size 256 --spp 4 --modes phong

The scene: the Utah teapot (``resolution`` quads per patch side, 64·r²
triangles) on a floor rectangle, one point light, shadows on. Native times
are the best of ``--repeat`` renders after one warm-up (the warm-up builds
nothing that a render does not: each render builds its BVH and, for flat and
Gouraud shading, evaluates the model at the mesh's centroids or vertices).
Mitsuba times are warm (the first render, which compiles kernels, is
reported apart); a Mitsuba render includes loading the scene (its
acceleration structure build), as the native one includes its BVH build.
"""

from __future__ import annotations

import argparse
import time

from common import best_of  # benchmarks/ is the script's own folder


def scene(resolution: int, size: int, spp: int, shading: str):
    from phongref import parse_scene

    return parse_scene({
        "ambient": [0.25, 0.25, 0.25],
        "render": {"width": size, "height": size, "spp": spp, "shadows": True},
        "camera": {"origin": [0.3, 2.2, 6.0], "target": [0.0, 0.4, 0.0], "up": [0.0, 1.0, 0.0], "fov": 40.0},
        "lights": [{"type": "point", "position": [-3.0, 5.0, 4.0], "intensity": [1.0, 1.0, 0.95]}],
        "materials": {"china": {"ka": 0.3, "kd": 0.6, "ks": 0.5, "n": 40.0, "Od": [0.9, 0.9, 0.85]},
                      "floor": {"ka": 0.3, "kd": 0.7, "Od": [0.5, 0.6, 0.8]}},
        "objects": [
            {"type": "mesh", "material": "china", "shading": shading,
             "generate": {"kind": "teapot", "resolution": resolution, "scale": 0.6},
             "transform": [{"rotate": [1.0, 0.0, 0.0], "angle": -90.0},
                           {"rotate": [0.0, 1.0, 0.0], "angle": 30.0}]},
            {"type": "rectangle", "material": "floor",
             "transform": [{"scale": 4.0}, {"rotate": [1.0, 0.0, 0.0], "angle": -90.0}]},
        ]}, "<bench_mesh_render>")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--resolution", type=int, default=69,
                    help="teapot quads per patch side (69: 304 704 triangles)")
    ap.add_argument("--size", type=int, default=512)
    ap.add_argument("--spp", type=int, default=16)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--modes", nargs="+", default=["phong", "gouraud", "flat"])
    ap.add_argument("--no-mitsuba", action="store_true")
    args = ap.parse_args()

    from phongref.native import render

    mitsuba = None
    if not args.no_mitsuba:
        from phongref.mitsuba.render import render_mitsuba
        from phongref.mitsuba.variant import FAST_VARIANT, probe_variant

        if probe_variant(FAST_VARIANT) is None:
            mitsuba = lambda s: render_mitsuba(s, FAST_VARIANT)  # noqa: E731
        else:
            print(f"{FAST_VARIANT} is not usable here: native only")

    print("| shading | triangles | native s | Mitsuba llvm first s | Mitsuba llvm warm s | native/Mitsuba |")
    print("|---|---:|---:|---:|---:|---:|")
    for mode in args.modes:
        s = scene(args.resolution, args.size, args.spp, mode)
        triangles = s.objects[0].faces.shape[0]
        render(s)  # warm-up: numba kernels compiled (or loaded from cache)
        native = best_of(lambda s=s: render(s), args.repeat)
        first = warm = float("nan")
        if mitsuba is not None:
            t0 = time.perf_counter()
            mitsuba(s)
            first = time.perf_counter() - t0
            warm = best_of(lambda s=s: mitsuba(s), args.repeat)
        ratio = native / warm if warm == warm else float("nan")
        count = f"{triangles:,}".replace(",", " ")
        print(f"| {mode} | {count} | {native:.3f} | {first:.3f} | {warm:.3f} | {ratio:.2f} |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
