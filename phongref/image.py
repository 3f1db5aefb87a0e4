"""Reading and writing images: linear float32 EXR and display PNG.

Files are written atomically (a temporary file beside the target, then
``os.replace``), so an interrupted run never leaves a half-written image
over a good one.
"""

from __future__ import annotations

import os
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import colour
import numpy as np
import OpenEXR
from PIL import Image

from phongref.errors import PhongrefError

__all__ = ["to_display", "write_exr", "read_exr", "write_png", "write_image", "atomic_path",
           "ENCODINGS"]

#: Display encodings: sRGB (the default), or the clamped linear values as
#: Foley's figures show them.
ENCODINGS = ("srgb", "linear")


@contextmanager
def atomic_path(path: str | Path) -> Iterator[Path]:
    """Yield a temporary path beside ``path``; move it into place on success."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.stem}.", suffix=path.suffix, dir=path.parent)
    os.close(fd)
    try:
        yield Path(tmp)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def to_display(image: np.ndarray, encoding: str = "srgb") -> np.ndarray:
    """Linear RGB → display values in [0, 1]: clamp, then encode.

    ``encoding="srgb"`` applies the sRGB transfer function (IEC 61966-2-1)
    through colour-science; ``"linear"`` keeps the clamped values.
    """
    if encoding not in ENCODINGS:
        raise PhongrefError(f"unknown encoding {encoding!r}; choose one of {', '.join(ENCODINGS)}")
    clamped = np.clip(np.asarray(image, dtype=np.float64), 0.0, 1.0)
    if encoding == "linear":
        return clamped
    return np.clip(colour.cctf_encoding(clamped, function="sRGB"), 0.0, 1.0)


def to_uint8(display: np.ndarray) -> np.ndarray:
    """Quantise display values in [0, 1] to 8 bits (round to nearest)."""
    return np.round(np.clip(display, 0, 1) * 255).astype(np.uint8)


def write_exr(path: str | Path, image: np.ndarray) -> None:
    """Write linear float32 RGB to an OpenEXR file (ZIP compression)."""
    data = np.ascontiguousarray(image, dtype=np.float32)
    header = {"compression": OpenEXR.ZIP_COMPRESSION, "type": OpenEXR.scanlineimage}
    with atomic_path(path) as tmp:
        OpenEXR.File(header, {"RGB": data}).write(str(tmp))


def read_exr(path: str | Path) -> np.ndarray:
    """Read an RGB OpenEXR file as float32 ``(H, W, 3)``."""
    path = Path(path)
    if not path.is_file():
        raise PhongrefError(f"{path}: no such image file")
    try:
        with OpenEXR.File(str(path)) as f:
            channels = f.channels()
            if "RGB" in channels:
                data = channels["RGB"].pixels
            else:
                data = np.stack([channels[c].pixels for c in "RGB"], axis=-1)
    except Exception as exc:  # OpenEXR raises bare RuntimeErrors/KeyErrors
        raise PhongrefError(f"{path}: not a readable RGB EXR image ({exc})") from None
    return np.asarray(data, dtype=np.float32)


def write_png(path: str | Path, image: np.ndarray, encoding: str = "srgb") -> None:
    """Write a display PNG: clamped and encoded (see :func:`to_display`)."""
    pixels = to_uint8(to_display(image, encoding))
    with atomic_path(path) as tmp:
        Image.fromarray(pixels, mode="RGB").save(tmp, format="PNG")


def write_image(path: str | Path, image: np.ndarray, encoding: str = "srgb") -> None:
    """Write ``image`` as EXR (linear) or PNG (display), chosen by the suffix."""
    suffix = Path(path).suffix.lower()
    if suffix == ".exr":
        write_exr(path, image)
    elif suffix == ".png":
        write_png(path, image, encoding)
    else:
        raise PhongrefError(f"{path}: unsupported image type {suffix or '(none)'}; use .png or .exr")
