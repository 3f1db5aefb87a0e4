"""Texture images for bitmap textures: read as Mitsuba reads them.

An 8-bit PNG (grey, grey + alpha, RGB or RGBA) is decoded from sRGB per
texel to linear values — before any interpolation, as Mitsuba's ``bitmap``
does unless ``raw`` — and an OpenEXR image is taken as linear RGB. Alpha is
dropped, grey is repeated to RGB. Row 0 of the file is v = 0 (Mitsuba does
not flip v).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from phongref.errors import PhongrefError
from phongref.memory import require_memory, texture_read_bytes
from phongref.scene.model import Bitmap, Checkerboard, MeshObject, Scene

__all__ = ["MAX_TEXELS", "check_texels", "load_texture", "srgb_to_linear", "label_cells", "colour_planes"]

#: The largest texture phongref reads (texels): 8192².
MAX_TEXELS = 8192 * 8192


def srgb_to_linear(v: np.ndarray) -> np.ndarray:
    """The sRGB electro-optical transfer function (IEC 61966-2-1), as colour-science writes it, with
    :func:`phongref.elementary.pow` (numpy's power differs by an ulp between CPUs)."""
    from phongref.elementary import pow as epow

    v = np.asarray(v, np.float64)
    return np.where(v <= 0.0031308 * 12.92, v / 12.92, epow((v + 0.055) / 1.055, 2.4))


def load_texture(path: str | Path, raw: bool = False) -> np.ndarray:
    """A texture file as ``(H, W, 3)`` float32 linear RGB; one line naming the file on any problem.

    ``raw``: an 8-bit PNG's values are taken as they are (``code/255``), not
    sRGB-decoded (height maps, as Mitsuba's ``raw`` bitmaps).
    """
    path = Path(path)
    if path.is_dir():
        raise PhongrefError(f"{path}: a directory, not a texture file")
    if not path.is_file():
        raise PhongrefError(f"{path}: no such texture file")
    suffix = path.suffix.lower()
    if suffix == ".exr":
        import OpenEXR

        from phongref.image import read_exr, silenced_stderr

        try:  # the size from the header first, as for PNGs: a small file may claim a huge image
            with silenced_stderr(), OpenEXR.File(str(path), header_only=True) as f:
                lo, hi = f.header()["dataWindow"]
            width, height = int(hi[0] - lo[0] + 1), int(hi[1] - lo[1] + 1)
        except Exception:  # read_exr below names what is wrong with it
            width = height = 0
        texels = width * height
        if texels > MAX_TEXELS:
            raise PhongrefError(f"{path}: {texels} texels, more than the {MAX_TEXELS} phongref reads")
        # RGBA float at worst, then its RGB copy.
        require_memory(texture_read_bytes(width, height, 4, 4),
                       f"{path}: reading the {width}x{height} texture")
        try:
            data = read_exr(path)
        except PhongrefError as refused:
            data = _rgba_exr(path, refused)
    elif suffix == ".png":
        data = _read_png(path, raw)
    else:
        raise PhongrefError(f"{path}: unknown texture format (phongref reads 8-bit .png and .exr)")
    if data.ndim != 3 or not data.shape[0] or not data.shape[1]:
        raise PhongrefError(f"{path}: an image of {data.shape[1] if data.ndim > 1 else 0}x{data.shape[0]} "
                            "texels: it holds none")
    check_texels(path, data, 0.0, None)
    return np.ascontiguousarray(data, dtype=np.float32)


_CHANNELS = ("red", "green", "blue")


def check_texels(path: str | Path, data: np.ndarray, minimum: float, maximum: float | None,
                 why: str = "") -> None:
    """Every texel finite and in ``[minimum, maximum]``; else one line naming the file and the first texel.

    ``why`` ends the message (the key whose limit it is). Row 0 is the file's
    first row (v = 0).
    """
    finite = np.isfinite(data)
    with np.errstate(invalid="ignore"):
        bad = ~finite | (data < minimum)
        if maximum is not None:
            bad |= data > maximum
    if not bad.any():
        return
    y, x, c = (int(i) for i in np.argwhere(bad)[0])
    value = float(data[y, x, c])
    where = f"{path}: texel (row {y}, column {x}) {_CHANNELS[c]} is {value:g}"
    if not finite[y, x, c]:
        raise PhongrefError(f"{where}: a texture's values must be finite")
    if value < minimum:
        raise PhongrefError(f"{where}: must be >= {minimum:g}{why}")
    raise PhongrefError(f"{where}: must be <= {maximum:g}{why}")


def colour_planes(path: str | Path) -> int:
    """How many colour channels a texture file holds: 1 (grey, grey + alpha PNG) or 3.

    Mitsuba keeps a grey bitmap grey (it then has no ``eval_3``), so a map that
    must be RGB (a normal map) is checked with this. Call after :func:`load_texture`.
    """
    if Path(path).suffix.lower() != ".png":
        return 3  # phongref reads RGB and RGBA EXRs only
    import png

    _, _, _, info = png.Reader(filename=str(path)).read()
    return 3 if info["planes"] >= 3 else 1


def _rgba_exr(path: Path, refused: PhongrefError) -> np.ndarray:
    """An RGBA EXR's RGB (alpha ignored, as Mitsuba's bitmap does); else read_exr's refusal stands."""
    import OpenEXR

    from phongref.image import silenced_stderr

    try:
        with silenced_stderr(), OpenEXR.File(str(path)) as f:
            channels = f.channels()
            if "RGBA" not in channels:
                raise refused
            return np.asarray(channels["RGBA"].pixels, dtype=np.float32)[..., :3]
    except PhongrefError:
        raise
    except Exception:
        raise refused from None


def _read_png(path: Path, raw: bool = False) -> np.ndarray:
    import png

    try:
        reader = png.Reader(filename=str(path))
        width, height, rows, info = reader.read()
        if width * height > MAX_TEXELS:
            raise PhongrefError(f"{path}: {width}x{height} texels, more than the {MAX_TEXELS} phongref reads")
        if info.get("bitdepth") != 8 or info.get("palette"):
            kind = f"{info.get('bitdepth')}-bit{' palette' if info.get('palette') else ''}"
            raise PhongrefError(f"{path}: {'an' if kind.startswith('8') else 'a'} {kind} PNG; phongref "
                                "reads 8-bit grey, grey+alpha, RGB or RGBA PNGs")
        if not width or not height:
            raise PhongrefError(f"{path}: a PNG of {width}x{height} texels: it holds none")
        planes = info["planes"]
        require_memory(texture_read_bytes(width, height, planes),
                       f"{path}: reading the {width}x{height} texture")
        texels = np.empty((height, width * planes), np.uint8)  # filled row by row: one copy of the file
        for i, row in enumerate(rows):
            texels[i] = row
        texels = texels.reshape(height, width, planes)
    except PhongrefError:
        raise
    except Exception as exc:  # pypng raises its own FormatError, and zlib/struct errors
        detail = " ".join(str(exc).split())[:120].removeprefix(f"{type(exc).__name__}: ")
        raise PhongrefError(f"{path}: not a readable PNG image ({type(exc).__name__}"
                            f"{': ' + detail if detail else ''})") from None
    # Each code's value looked up, float32: the same numbers as decoding every texel in float64 (the
    # function is per value), without 8 float64 copies of the image (9 GiB for 8192² RGB). In bands of
    # rows, indexed by intp (5x faster than by uint8); grey is broadcast to RGB.
    codes = _decoded_codes(raw)
    linear = np.empty((height, width, 3), np.float32)
    rows = max(1, _BAND_TEXELS // width)
    for i in range(0, height, rows):
        linear[i:i + rows] = codes[texels[i:i + rows, :, :3 if planes >= 3 else 1].astype(np.intp)]
    return linear


#: Texels decoded at a time by :func:`_read_png`.
_BAND_TEXELS = 1 << 20


def _decoded_codes(raw: bool) -> np.ndarray:
    """What each 8-bit code 0..255 decodes to, float32: ``code/255``, sRGB-decoded unless ``raw``."""
    codes = np.arange(256) / 255.0
    return (codes if raw else srgb_to_linear(codes)).astype(np.float32)


def label_cells(scene: Scene) -> dict[int, tuple[Bitmap | Checkerboard, bool]]:
    """The objects whose shading jumps at texel-cell edges: object index → (the map, whether a mesh).

    A bitmap bump map (its bilinear slope jumps between cells), a
    nearest-filtered normal map or texture (its texels jump) and a
    checkerboard (its colour jumps at cell edges); a bilinear map is
    continuous, a procedural height smooth. The first such map of an
    object's material labels it.
    """
    out = {}
    for i, obj in enumerate(scene.objects):
        mat = scene.materials[obj.material]
        tex = None
        if mat.bump is not None and isinstance(mat.bump.height, Bitmap):
            tex = mat.bump.height
        elif mat.normal_map is not None and mat.normal_map.filter == "nearest":
            tex = mat.normal_map
        else:
            tex = next((t for t in mat.textures.values()
                        if isinstance(t, Checkerboard) or t.filter == "nearest"), None)
        if tex is not None:
            out[i] = (tex, isinstance(obj, MeshObject))
    return out
