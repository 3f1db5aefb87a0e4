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
from phongref.scene.model import Bitmap, Checkerboard, MeshObject, Scene

__all__ = ["MAX_TEXELS", "load_texture", "srgb_to_linear", "label_cells", "colour_planes"]

#: The largest texture phongref reads (texels): 8192².
MAX_TEXELS = 8192 * 8192


def srgb_to_linear(v: np.ndarray) -> np.ndarray:
    """The sRGB electro-optical transfer function (IEC 61966-2-1), via colour-science."""
    import colour

    return np.asarray(colour.cctf_decoding(np.asarray(v, np.float64), function="sRGB"))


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
            texels = int(hi[0] - lo[0] + 1) * int(hi[1] - lo[1] + 1)
        except Exception:  # read_exr below names what is wrong with it
            texels = 0
        if texels > MAX_TEXELS:
            raise PhongrefError(f"{path}: {texels} texels, more than the {MAX_TEXELS} phongref reads")
        try:
            data = read_exr(path)
        except PhongrefError as refused:
            data = _rgba_exr(path, refused)
    elif suffix == ".png":
        data = _read_png(path, raw)
    else:
        raise PhongrefError(f"{path}: unknown texture format (phongref reads 8-bit .png and .exr)")
    if not np.isfinite(data).all() or (data < 0).any():
        raise PhongrefError(f"{path}: the texture holds negative or non-finite values")
    return np.ascontiguousarray(data, dtype=np.float32)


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
        planes = info["planes"]
        texels = np.vstack([np.asarray(r, dtype=np.uint8) for r in rows]).reshape(height, width, planes)
    except PhongrefError:
        raise
    except Exception as exc:  # pypng raises its own FormatError, and zlib/struct errors
        raise PhongrefError(f"{path}: not a readable PNG image ({type(exc).__name__})") from None
    colour_planes = 3 if planes >= 3 else 1
    texels = texels[..., :colour_planes]
    linear = texels / 255.0 if raw else srgb_to_linear(texels / 255.0)
    return np.repeat(linear, 3, axis=-1) if colour_planes == 1 else linear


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
