"""Time phongref.native.bvh against Mitsuba 3 (llvm_ad_rgb) and Embree through trimesh on icospheres.

Usage::

    python benchmarks/bench_bvh.py                  # subdivisions 4..8: 5 120 .. 1 310 720 triangles
    python benchmarks/bench_bvh.py --max-subdiv 6   # stop at 81 920 triangles
    python benchmarks/bench_bvh.py --size 256 --no-mitsuba --no-embree

For each mesh, in the same process:

- **build**: ``build_bvh`` (best of ``--repeat``, after a warm-up build of a small
  mesh, so numba's compilation is not counted) and Mitsuba's scene build for the same
  arrays (``mi.Mesh`` filled through ``mi.traverse``, then ``mi.load_dict`` timed);
- **rays**: ``--size``² coherent primary rays of a pinhole camera looking at the
  sphere (all of them, hits and misses), nearest hit: ``BVH.intersect``, Mitsuba's
  ``scene.ray_intersect_preliminary`` (evaluated with ``dr.eval``, best of
  ``--repeat`` after a warm-up that compiles the kernel) and, when trimesh and
  embreex are installed, ``RayMeshIntersector.intersects_first``; plus ``BVH.occluded``
  for the same rays with t_max = the distance to the sphere's centre;
- **memory**: ``BVH.nbytes`` (nodes, triangles, and the mesh arrays it holds) per triangle;
- **agreement**: the share of rays on which the BVH and Mitsuba give the same face (or
  both miss), and the largest relative difference of t where both hit.

Targets from the issue, judged on the largest mesh: build within 2× of Mitsuba's,
rays at least half of Mitsuba's throughput and more than Embree-through-trimesh,
memory under 200 bytes per triangle. Other processes on the machine distort every
number; the script says how busy the CPUs were just before it started.
"""

from __future__ import annotations

import argparse
import os
import platform
import sys
import time

import numpy as np
from common import best_of  # benchmarks/ is the script's own folder


def icosphere(subdiv: int) -> tuple[np.ndarray, np.ndarray]:
    """Vertices and faces of phongref's unit icosphere (writable copies)."""
    from phongref.scene.meshes import icosphere as generate

    mesh = generate(subdiv, 1.0)
    return mesh.vertices.copy(), mesh.faces.copy()


def camera_rays(size: int) -> tuple[np.ndarray, np.ndarray]:
    """A pinhole camera at (0.3, 0.2, 3) looking at the origin, 45° horizontal field of view."""
    eye = np.array([0.3, 0.2, 3.0])
    fwd = -eye / np.linalg.norm(eye)
    left = np.cross([0.0, 1.0, 0.0], fwd)
    left /= np.linalg.norm(left)
    up = np.cross(fwd, left)
    s = np.tan(np.radians(45) / 2) * (1 - 2 * (np.arange(size) + 0.5) / size)
    x, y = np.meshgrid(s, s)       # row-major: image rows top to bottom, as a renderer traces them
    d = fwd + x[..., None] * left + y[..., None] * up
    d = (d / np.linalg.norm(d, axis=-1, keepdims=True)).reshape(-1, 3)
    return eye.astype(np.float32), d.astype(np.float32)


def cpu_busy(seconds: float = 1.0) -> float | None:
    """Share of CPU time other processes used over `seconds` (from /proc/stat), or None."""
    try:
        def idle_total():
            with open("/proc/stat") as fh:
                vals = [int(x) for x in fh.readline().split()[1:]]
            return vals[3] + vals[4], sum(vals)
        i0, t0 = idle_total()
        time.sleep(seconds)
        i1, t1 = idle_total()
        return 1 - (i1 - i0) / max(t1 - t0, 1)
    except (OSError, ValueError, IndexError):
        return None


class MitsubaPeer:
    """Mitsuba 3's scene build and ray_intersect_preliminary on the same arrays."""

    def __init__(self):
        import drjit as dr
        import mitsuba as mi
        mi.set_variant("llvm_ad_rgb")
        self.mi, self.dr = mi, dr
        self.version = f"mitsuba {mi.__version__}, drjit {dr.__version__}, embree {bool(mi.MI_ENABLE_EMBREE)}"

    def mesh(self, v: np.ndarray, f: np.ndarray):
        mi = self.mi
        mesh = mi.Mesh("m", len(v), len(f), has_vertex_normals=False)
        params = mi.traverse(mesh)
        # mi.Float(ndarray) may share the numpy memory in llvm variants: pass copies.
        params["vertex_positions"] = type(params["vertex_positions"])(v.ravel().copy())
        params["faces"] = type(params["faces"])(f.astype(np.uint32).ravel().copy())
        params.update()
        return mesh

    def build(self, v: np.ndarray, f: np.ndarray, repeat: int) -> tuple[float, object]:
        times, scene = [], None
        for _ in range(repeat):
            mesh = self.mesh(v, f)
            t0 = time.perf_counter()
            scene = self.mi.load_dict({"type": "scene", "m": mesh})
            times.append(time.perf_counter() - t0)
        return min(times), scene

    def rays(self, o: np.ndarray, d: np.ndarray):
        mi = self.mi
        n = len(d)
        return mi.Ray3f(mi.Point3f(*[mi.Float(np.full(n, o[k], np.float32)) for k in range(3)]),
                        mi.Vector3f(*[mi.Float(np.ascontiguousarray(d[:, k])) for k in range(3)]))

    def trace(self, scene, ray, repeat: int) -> tuple[float, np.ndarray, np.ndarray]:
        dr = self.dr

        def run():
            pi = scene.ray_intersect_preliminary(ray)
            dr.eval(pi)
            dr.sync_thread()
            return pi

        pi = run()      # warm-up: compiles (or loads) the kernel
        seconds = best_of(run, repeat)
        t = np.array(pi.t)
        prim = np.where(np.isfinite(t), np.array(pi.prim_index).astype(np.int64), -1)
        return seconds, t, prim


def embree_peer(v: np.ndarray, f: np.ndarray, o: np.ndarray, d: np.ndarray, repeat: int):
    """(build seconds, rays seconds) of Embree through trimesh + embreex, or None if not installed."""
    try:
        import trimesh
        from trimesh.ray.ray_pyembree import RayMeshIntersector
    except ImportError:
        return None
    mesh = trimesh.Trimesh(vertices=v, faces=f, process=False)
    origins = np.ascontiguousarray(np.broadcast_to(o, d.shape))
    t0 = time.perf_counter()
    rmi = RayMeshIntersector(mesh)
    rmi.intersects_first(origins[:1], d[:1])       # the Embree scene is built on first use
    build = time.perf_counter() - t0
    rmi.intersects_first(origins, d)
    return build, best_of(lambda: rmi.intersects_first(origins, d), repeat)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--min-subdiv", type=int, default=4, help="smallest icosphere (4: 5 120 triangles)")
    ap.add_argument("--max-subdiv", type=int, default=8, help="largest icosphere (8: 1 310 720 triangles)")
    ap.add_argument("--size", type=int, default=512, help="image side: size² primary rays")
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--no-mitsuba", action="store_true")
    ap.add_argument("--no-embree", action="store_true")
    args = ap.parse_args()

    import numba

    from phongref.native.bvh import build_bvh

    busy = cpu_busy()
    o, d = camera_rays(args.size)
    # Warm-up: compile (or load from numba's cache) the build and both traversals.
    warm = build_bvh(*icosphere(3))
    warm.intersect(o, d[:4096])
    warm.occluded(o, d[:4096], 3.0)

    peer = None if args.no_mitsuba else MitsubaPeer()
    print(f"# phongref.native.bvh benchmark: {args.size}² primary rays, best of {args.repeat}")
    print()
    print(f"- machine: {platform.processor() or platform.machine()}, {os.cpu_count()} CPUs; "
          f"numba {numba.__version__}, {numba.get_num_threads()} threads ({numba.threading_layer()} layer); "
          f"numpy {np.__version__}; Python {sys.version.split()[0]}")
    if peer:
        print(f"- {peer.version} (llvm_ad_rgb)")
    if busy is not None:
        print(f"- CPU busy with other work just before the run: {100 * busy:.0f} %"
              + ("  **(numbers are distorted)**" if busy > 0.1 else ""))
    print()
    head = ["triangles", "BVH build ms", "Mitsuba build ms", "build ×Mitsuba", "BVH Mrays/s",
            "Mitsuba Mrays/s", "Embree (trimesh) Mrays/s", "BVH occluded Mrays/s", "bytes/tri",
            "same face as Mitsuba", "max Δt/t, same face"]
    print("| " + " | ".join(head) + " |")
    print("|" + "---:|" * len(head))
    n_rays = len(d)
    last = {}
    for s in range(args.min_subdiv, args.max_subdiv + 1):
        v, f = icosphere(s)
        bvh = build_bvh(v, f)
        t_build = best_of(lambda v=v, f=f: build_bvh(v, f), args.repeat)
        bvh.intersect(o, d)
        t_rays = best_of(lambda bvh=bvh: bvh.intersect(o, d), args.repeat)
        t_occ = best_of(lambda bvh=bvh: bvh.occluded(o, d, np.linalg.norm(o)), args.repeat)
        t, prim, _, _ = bvh.intersect(o, d)
        row = {"n": len(f), "build": t_build, "rays": n_rays / t_rays / 1e6, "occ": n_rays / t_occ / 1e6,
               "bytes": bvh.nbytes / len(f)}
        if peer:
            row["mi_build"], scene = peer.build(v, f, args.repeat)
            secs, mt, mprim = peer.trace(scene, peer.rays(o, d), args.repeat)
            row["mi_rays"] = n_rays / secs / 1e6
            row["agree"] = np.mean(prim == mprim)
            same = (prim >= 0) & (prim == mprim)
            row["t_rel"] = float(np.max(np.abs(t[same] - mt[same]) / mt[same])) if same.any() else 0.0
            del scene
        if not args.no_embree:
            emb = embree_peer(v, f, o, d, args.repeat)
            if emb:
                row["emb_rays"] = n_rays / emb[1] / 1e6

        def fmt(key, spec, r=row):
            return format(r[key], spec) if key in r else "–"

        ratio = f"{row['build'] / row['mi_build']:.2f}" if "mi_build" in row else "–"
        agree = f"{100 * row['agree']:.3f} % | {row['t_rel']:.1e}" if "agree" in row else "– | –"
        print(f"| {row['n']:,} | {1e3 * row['build']:.1f} | "
              + (f"{1e3 * row['mi_build']:.1f}" if "mi_build" in row else "–")
              + f" | {ratio} | {fmt('rays', '.2f')} | {fmt('mi_rays', '.2f')} | {fmt('emb_rays', '.2f')} | "
              f"{fmt('occ', '.2f')} | {fmt('bytes', '.1f')} | {agree} |", flush=True)
        last = row

    print()
    print(f"Targets, on the largest mesh ({last['n']:,} triangles):")
    checks = [("memory under 200 bytes per triangle", last["bytes"] < 200, f"{last['bytes']:.1f} B")]
    if "mi_build" in last:
        checks.append(("build within 2× of Mitsuba's scene build", last["build"] <= 2 * last["mi_build"],
                       f"{last['build']:.3f} s vs {last['mi_build']:.3f} s"))
        checks.append(("rays at least half of Mitsuba's ray_intersect_preliminary",
                       last["rays"] >= 0.5 * last["mi_rays"],
                       f"{last['rays']:.2f} vs {last['mi_rays']:.2f} Mrays/s"))
    if "emb_rays" in last:
        checks.append(("rays faster than Embree through trimesh", last["rays"] > last["emb_rays"],
                       f"{last['rays']:.2f} vs {last['emb_rays']:.2f} Mrays/s"))
    for what, ok, numbers in checks:
        print(f"- {'met' if ok else 'NOT met'}: {what} ({numbers})")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
