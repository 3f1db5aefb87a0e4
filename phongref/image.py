"""Reading and writing images: linear float32 EXR and display PNG.

Files are written atomically (a temporary file beside the target, then
``os.replace``), so an interrupted run never leaves a half-written image
over a good one. They get the permissions of any new file (``0666`` less the
umask), not the ``0600`` of a temporary file.
"""

from __future__ import annotations

import os
import sys
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import numpy as np
import OpenEXR
from PIL import Image

from phongref.errors import PhongrefError
from phongref.memory import png_write_bytes, require_memory

__all__ = ["to_display", "write_exr", "read_exr", "write_png", "write_image", "atomic_path",
           "current_umask", "ENCODINGS", "pyplot", "save_figure"]

#: Display encodings: sRGB (the default), or the clamped linear values as
#: Foley's figures show them.
ENCODINGS = ("srgb", "linear")


def current_umask() -> int:
    """The process's umask, read without changing it where Linux allows.

    ``os.umask`` can only be read by setting it, which races with other
    threads creating files; ``/proc/self/status`` says it directly.
    """
    try:
        for line in Path("/proc/self/status").read_text().splitlines():
            if line.startswith("Umask:"):
                return int(line.split()[1], 8)
    except (OSError, ValueError, IndexError):
        pass
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


@contextmanager
def atomic_path(path: str | Path) -> Iterator[Path]:
    """Yield a temporary path beside ``path``; move it into place on success.

    Errors name ``path``, never the temporary file: that is what the user
    asked for.
    """
    path = Path(path)
    tmp: Path | None = None
    for parent in path.parents:  # "File exists" from mkdir would not say which
        if parent.exists():
            if not parent.is_dir():
                raise PhongrefError(f"{parent}: not a directory (in {path})")
            break
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, name = tempfile.mkstemp(prefix=f".{path.stem}.", suffix=path.suffix, dir=path.parent)
        tmp = Path(name)
        # mkstemp makes 0600 files; a written image is a normal file.
        os.fchmod(fd, 0o666 & ~current_umask())
        os.close(fd)
        yield tmp
        os.replace(tmp, path)
    except BaseException as exc:
        if tmp is not None:
            tmp.unlink(missing_ok=True)
        if isinstance(exc, OSError) and (exc.filename is None or tmp is None
                                         or str(exc.filename) == str(tmp)):
            raise OSError(exc.errno, exc.strerror or str(exc), str(path)) from None
        raise


def to_display(image: np.ndarray, encoding: str = "srgb") -> np.ndarray:
    """Linear RGB → display values in [0, 1]: clamp, then encode.

    ``encoding="srgb"`` applies the sRGB transfer function (IEC 61966-2-1)
    as colour-science writes it, with :func:`phongref.elementary.pow` (numpy's
    power differs by an ulp between CPUs, which can move an 8-bit code);
    ``"linear"`` keeps the clamped values.
    """
    if encoding not in ENCODINGS:
        raise PhongrefError(f"unknown encoding {encoding!r}; choose one of {', '.join(ENCODINGS)}")
    clamped = np.clip(np.asarray(image, dtype=np.float64), 0.0, 1.0)
    if encoding == "linear":
        return clamped
    from phongref.elementary import pow as epow

    encoded = np.where(clamped <= 0.0031308, clamped * 12.92, 1.055 * epow(clamped, 1 / 2.4) - 0.055)
    return np.clip(encoded, 0.0, 1.0)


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
        with silenced_stderr(), OpenEXR.File(str(path)) as f:
            channels = f.channels()
            if "RGB" in channels:
                data = channels["RGB"].pixels
            else:
                data = np.stack([channels[c].pixels for c in "RGB"], axis=-1)
    except Exception as exc:  # OpenEXR raises bare RuntimeErrors/KeyErrors
        reason = "no R, G, B channels" if isinstance(exc, KeyError) else "corrupt or truncated"
        raise PhongrefError(f"{path}: not a readable RGB EXR image ({reason})") from None
    if not np.issubdtype(np.asarray(data).dtype, np.floating):
        raise PhongrefError(f"{path}: the EXR's RGB channels hold {np.asarray(data).dtype} values; "
                            "phongref reads linear radiance as half or float")
    return np.asarray(data, dtype=np.float32)


@contextmanager
def silenced_stderr() -> Iterator[None]:
    """Silence what C libraries print straight to file descriptors 1 and 2 (OpenEXR's own
    complaints about a bad file, some on stdout), so phongref's one line is the only one."""
    sys.stdout.flush()
    sys.stderr.flush()
    devnull = os.open(os.devnull, os.O_WRONLY)
    saved = [os.dup(1), os.dup(2)]
    try:
        os.dup2(devnull, 1)
        os.dup2(devnull, 2)
        yield
    finally:
        os.dup2(saved[0], 1)
        os.dup2(saved[1], 2)
        for fd in (*saved, devnull):
            os.close(fd)


#: Pixels encoded at a time by :func:`write_png`: to_display works in float64
#: with colour-science's temporaries (~150 bytes per pixel), so whole large
#: images would need many times the image's own memory.
PNG_BAND_PIXELS = 1 << 20


def write_png(path: str | Path, image: np.ndarray, encoding: str = "srgb") -> None:
    """Write a display PNG: clamped and encoded (see :func:`to_display`)."""
    image = np.asarray(image)
    height, width = image.shape[:2]
    require_memory(png_write_bytes(width, height), f"writing the {width}×{height} PNG {path}")
    pixels = np.empty(image.shape, dtype=np.uint8)
    rows = max(1, PNG_BAND_PIXELS // max(width, 1))
    for i in range(0, height, rows):  # element-wise: bands give the same bytes as the whole
        pixels[i:i + rows] = to_uint8(to_display(image[i:i + rows], encoding))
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


def pyplot():
    """matplotlib's pyplot on the Agg backend (files only, never a window), imported on first use."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def save_figure(fig, path: str | Path, fmt: str = "png", dpi: int = 100, **savefig) -> None:
    """Write a matplotlib figure atomically (:func:`atomic_path`) and close it."""
    with atomic_path(path) as tmp:
        fig.savefig(tmp, format=fmt, dpi=dpi, **savefig)
    pyplot().close(fig)

