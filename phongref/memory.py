"""Refusing work that cannot fit in memory, before allocating it.

A render the machine cannot hold would otherwise die half-way with a
``MemoryError`` (or be killed by the kernel, or swap the machine to a halt).
The renderers ask :func:`require_memory` first, with an estimate of what
they will hold; the estimates are deliberately generous.

Measured on the development VM (``/usr/bin/time -v``, peak RSS, ``shadows``):

- native: the image itself, ``(H, W, 3)`` float32, plus tiles of at most
  65 536 samples per worker thread (about 260 bytes per sample: rays, hits,
  shading terms); 4096² at 1 spp peaked 230 MiB above the interpreter;
- Mitsuba ``llvm_ad_rgb``: the whole image is one wavefront, but Dr.Jit fuses
  the per-sample work into one kernel, so memory grows with the pixels, not
  the samples: 39 bytes per pixel over about 250 MiB (512² 16 spp: 250 MiB;
  4096² 1 and 4 spp: 880 MiB both; 8192² 4 spp: 2.8 GiB).
"""

from __future__ import annotations

import os
from pathlib import Path

from phongref.errors import PhongrefError

__all__ = ["available_bytes", "require_memory", "format_bytes", "native_render_bytes",
           "native_samples_bytes", "mitsuba_render_bytes", "png_write_bytes", "texture_read_bytes",
           "bake_bytes", "scene_input_bytes", "require_render_memory"]

#: Native: working set of one tile sample (measured ~260 B), with a margin.
NATIVE_BYTES_PER_TILE_SAMPLE = 1024
#: Mitsuba: film, developed image and the numpy copy per pixel (measured 39 B).
MITSUBA_BYTES_PER_PIXEL = 96
#: Mitsuba: the compiled kernel, scene and Dr.Jit's pools (measured ~150 MiB).
MITSUBA_BASE_BYTES = 384 * 2**20
#: Native Whitted: one ray of a depth while it is traced and shaded (origin, direction, weight,
#: sample, path; its hit, shading terms and children): measured 300–370 B, the glass-in-a-mirror-box
#: tree at 1.2 M and 2.3 M live rays.
NATIVE_BYTES_PER_WHITTED_RAY = 512
#: Mitsuba Whitted (llvm): one ray of a depth in the wavefront while it is traced (measured ~360 B,
#: the same tree at 512×384, 0.7 M and 2 M live rays).
MITSUBA_BYTES_PER_WHITTED_RAY = 512


def _meminfo_available() -> int | None:
    try:
        for line in Path("/proc/meminfo").read_text().splitlines():
            if line.startswith("MemAvailable:"):
                return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    return None


def _cgroup_available() -> int | None:
    """What the process's cgroup (v2, else v1) still allows, if it sets a limit."""
    for limit_file, usage_file in (("/sys/fs/cgroup/memory.max", "/sys/fs/cgroup/memory.current"),
                                   ("/sys/fs/cgroup/memory/memory.limit_in_bytes",
                                    "/sys/fs/cgroup/memory/memory.usage_in_bytes")):
        try:
            limit = Path(limit_file).read_text().strip()
            usage = int(Path(usage_file).read_text().strip())
        except (OSError, ValueError):
            continue
        if limit.isdigit() and int(limit) < 2**60:  # "max" or a huge v1 value: no limit
            return max(int(limit) - usage, 0)
    return None


def available_bytes() -> int:
    """Memory a new allocation can use without swapping, in bytes.

    ``MemAvailable`` of ``/proc/meminfo`` (the kernel's own estimate, page
    cache included), else free physical pages from :func:`os.sysconf`; the
    lower of that and what a cgroup memory limit still allows.
    """
    found = _meminfo_available()
    if found is None:
        try:
            found = os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
        except (OSError, ValueError, AttributeError):
            found = 2**62  # nothing to go by: let the allocation itself decide
    cgroup = _cgroup_available()
    return found if cgroup is None else min(found, cgroup)


def format_bytes(n: float) -> str:
    """``n`` bytes as ``"3.2 GiB"`` (MiB below 1 GiB)."""
    return f"{n / 2**30:.1f} GiB" if n >= 2**30 else f"{n / 2**20:.0f} MiB"


def require_memory(nbytes: int, what: str) -> None:
    """Raise :class:`PhongrefError` unless about ``nbytes`` are available.

    ``what`` names the work, e.g. ``"a native render of 4096×4096 at 16 spp"``;
    the message reads ``"<what> needs about X GiB, more than the Y GiB
    available"``.
    """
    available = available_bytes()
    if nbytes > available:
        raise PhongrefError(f"{what} needs about {format_bytes(nbytes)}, more than the "
                            f"{format_bytes(available)} available")


def native_render_bytes(width: int, height: int, spp: int, tile_samples: int = 65536,
                        threads: int | None = None) -> int:
    """Estimated peak memory of :func:`phongref.native.render`, in bytes."""
    threads = threads or min(os.cpu_count() or 1, 8)
    tile = min(width * height * spp, max(tile_samples, spp))
    return width * height * 3 * 4 + threads * tile * NATIVE_BYTES_PER_TILE_SAMPLE


def native_samples_bytes(width: int, height: int, spp: int, n_lights: int) -> int:
    """Estimated peak memory of :func:`phongref.native.render_samples`, in bytes.

    Every sample is kept: float32 RGB, int32 labels and their float32
    margins (2 + one per light each), twice over for the tile being copied
    in, plus the tiles' working set.
    """
    kept = width * height * spp * (3 + 2 * (2 + n_lights)) * 4
    return 2 * kept + min(width * height * spp, 65536) * NATIVE_BYTES_PER_TILE_SAMPLE


def native_terms_bytes(width: int, height: int, spp: int, n_terms: int) -> int:
    """Estimated peak memory of :func:`phongref.native.pipeline.render_terms`, in bytes.

    One float32 RGB image per term, and per tile each term of each sample
    (twice: the buffer and the hits' share), plus the tiles' working set.
    """
    tile = min(width * height * spp, 65536)
    return width * height * n_terms * 12 + tile * (2 * n_terms * 12 + NATIVE_BYTES_PER_TILE_SAMPLE)


def mitsuba_render_bytes(width: int, height: int, spp: int, extra_channels: int = 0) -> int:
    """Estimated peak memory of a Mitsuba render, in bytes (see the module notes).

    ``spp`` does not enter: Dr.Jit keeps a sample's work in registers.
    ``extra_channels`` are AOVs beyond RGB (film, developed image and numpy
    copies: 16 bytes per pixel each).
    """
    del spp
    return MITSUBA_BASE_BYTES + width * height * (MITSUBA_BYTES_PER_PIXEL + 16 * extra_channels)


def texture_read_bytes(width: int, height: int, planes: int, file_bytes_per_value: int = 1) -> int:
    """Estimated peak memory of reading a texture file (:func:`phongref.scene.textures.load_texture`).

    The file's decoded values (``planes`` per texel, ``file_bytes_per_value``
    each: 1 for an 8-bit PNG, 2 or 4 for a half or float EXR), the float32
    RGB texture (grey looked up first, then repeated), and the value checks'
    boolean temporaries (four per value).
    """
    per_texel = planes * file_bytes_per_value + 12 + (4 if planes < 3 else 0) + 4 * 3
    return width * height * per_texel


#: Baking: the full-map arrays of :func:`phongref.native.bake.bake_normal_map` per texel, at the
#: worst of its phases (coverage: owner, barycentrics, counts; tracing: those, the texel list, the
#: float64 map; dilation: the map, the nearest-texel indices and the gathered values).
BAKE_BYTES_PER_TEXEL = 80
#: Baking: the chunks of texels traced at a time (2¹⁸ texels, ~500 B each), and the write's bands.
BAKE_CHUNK_BYTES = 192 * 2**20
#: Baking: the high-poly mesh's BVH and its float64 face normals, per triangle.
BAKE_BYTES_PER_TRIANGLE = 160


def bake_bytes(width: int, height: int, triangles: int, vertices: int) -> int:
    """Estimated peak memory of baking a ``width``×``height`` normal map from a mesh of ``triangles``."""
    return (width * height * BAKE_BYTES_PER_TEXEL + BAKE_CHUNK_BYTES + triangles * BAKE_BYTES_PER_TRIANGLE
            + vertices * 24)


#: Native: a mesh's BVH (built per render), triangle records and shading tables, per triangle
#: (measured ~170 B, the 5 M-triangle teapot at resolution 279).
NATIVE_BYTES_PER_TRIANGLE = 256
#: Mitsuba: its copy of a mesh (positions, normals, uvs, faces) and its BVH, per triangle (measured
#: ~150 B, the same teapot).
MITSUBA_BYTES_PER_TRIANGLE = 256
#: Mitsuba: per texel of a bitmap, the file's 8-bit values it reads again, the float32 texture it
#: builds (measured 12 B for RGB, 8192²) and the texels phongref hashes into the material's token.
MITSUBA_BYTES_PER_TEXEL = 32


def scene_input_bytes(scene, renderer: str) -> list[tuple[int, str]]:
    """What a render of ``scene`` allocates for its inputs, largest first: ``(bytes, what)`` pairs.

    ``renderer`` is ``"native"`` (meshes: their BVH and tables; textures
    are read in place) or ``"mitsuba"`` (its own copy of every mesh and
    bitmap). ``what`` names the input by its key, e.g. ``"objects[2], a mesh
    of 5 000 000 triangles (teapot.obj)"`` or ``"materials.floor.Od, the
    8192x8192 texture wood.png"``.
    """
    per_triangle = NATIVE_BYTES_PER_TRIANGLE if renderer == "native" else MITSUBA_BYTES_PER_TRIANGLE
    per_texel = 0 if renderer == "native" else MITSUBA_BYTES_PER_TEXEL
    parts: dict[object, tuple[int, str]] = {}
    for i, obj in enumerate(scene.objects):
        faces = getattr(obj, "faces", None)
        if faces is not None:
            source = getattr(obj, "file", None) or getattr(obj, "source", "")
            parts[i] = (len(faces) * per_triangle, f"objects[{i}], a mesh of {_count(len(faces))} triangles"
                        + (f" ({source})" if source else ""))
    for name, mat in scene.materials.items() if per_texel else ():
        maps = {**mat.textures, "normal_map": mat.normal_map, "bump": mat.bump.height if mat.bump else None}
        for key, tex in maps.items():
            data, path = getattr(tex, "data", None), getattr(tex, "path", None)
            if data is not None and path and path not in parts:  # a file Mitsuba reads once
                h, w = data.shape[:2]
                parts[path] = (w * h * per_texel, f"materials.{name}.{key}, the {w}x{h} texture {path}")
    return sorted(parts.values(), key=lambda part: -part[0])


def require_render_memory(render_bytes: int, what: str, scene, renderer: str) -> None:
    """:func:`require_memory` for a render: ``render_bytes`` (the image and its working set) plus what
    :func:`scene_input_bytes` counts; a refusal names the largest share and what would shrink it.
    """
    inputs = scene_input_bytes(scene, renderer)
    total = render_bytes + sum(n for n, _ in inputs)
    available = available_bytes()
    if total <= available:
        return
    if not inputs or inputs[0][0] <= render_bytes:
        raise PhongrefError(f"{what} needs about {format_bytes(total)}, more than the "
                            f"{format_bytes(available)} available (try a smaller --width/--height or --spp)")
    share, name = inputs[0]
    advice = "a coarser mesh" if name.startswith("objects[") else "a smaller texture"
    raise PhongrefError(f"{scene.source}: {name}: needs about {format_bytes(share)} in {what} "
                        f"({format_bytes(total)} in all), more than the {format_bytes(available)} available; "
                        f"use {advice}")


def _count(n: int) -> str:
    return f"{n:,}".replace(",", " ")


def png_write_bytes(width: int, height: int) -> int:
    """Estimated memory of writing a PNG: 8-bit pixels, Pillow's RGBX copy, zlib's buffers."""
    return width * height * (3 + 4 + 4) + 64 * 2**20
