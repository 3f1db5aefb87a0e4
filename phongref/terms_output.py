"""``phongref render SCENE --terms -o DIR/``: the render and its terms, written as one folder.

The folder is written whole or not at all: every image goes into a fresh
folder beside ``DIR``, which then takes ``DIR``'s place (the previous one, if
phongref wrote it, is removed only after the new one is in place). A folder
that holds anything phongref did not write there is refused, so no earlier
output is lost and no stale term of an earlier scene stays beside new ones.
"""

from __future__ import annotations

import json
import os
import shutil
import tempfile
from pathlib import Path

import numpy as np

from phongref.errors import PhongrefError
from phongref.image import write_exr, write_png
from phongref.interrupts import deferred_interrupts
from phongref.native.terms import sum_terms, term_label
from phongref.text import printable

__all__ = ["check_terms_folder", "write_terms_folder", "describe", "SUMMARY"]

#: The summary file that marks a folder as a terms output.
SUMMARY = "terms.json"
#: Suffixes that name a file, not a folder.
_FILE_SUFFIXES = (".png", ".exr", ".jpg", ".jpeg", ".tif", ".tiff", ".hdr", ".pfm", ".json", ".toml")


def check_terms_folder(out: str) -> Path:
    """The folder ``-o`` names, checked before any rendering (one clear error if it cannot be used)."""
    if not out.strip():
        raise PhongrefError("-o: with --terms, -o names a directory; got an empty name")
    path = Path(out)
    if path.suffix.lower() in _FILE_SUFFIXES:
        raise PhongrefError(f"{printable(out)}: with --terms, -o names a directory (one image per term "
                            f"goes there), not a {path.suffix} file")
    if path.exists() and not path.is_dir():
        raise PhongrefError(f"{printable(out)}: with --terms, -o names a directory; this is a file")
    if path.is_dir():
        entries = [p for p in path.iterdir()]
        if entries and not (path / SUMMARY).is_file():
            raise PhongrefError(f"{printable(out)}: holds files phongref did not write (no {SUMMARY}); "
                                "give an empty or new directory for --terms")
    parent = path.resolve().parent
    if not parent.is_dir():
        raise PhongrefError(f"{printable(out)}: its parent {printable(str(parent))} is not a directory")
    return path


def write_terms_folder(out: Path, image: np.ndarray, terms: dict[str, np.ndarray], summary: dict,
                       encoding: str) -> float:
    """Write ``render`` and every term as .exr and .png with :data:`SUMMARY`; return the sum's error.

    ``summary`` (scene, renderer, …) is completed with the size, each
    term's name, caption, file, maximum and mean, and ``sum_max_rel``: how
    far the terms' sum departs from the render, over its maximum.
    """
    peak = max(float(image.max()), 1e-30)
    sum_error = float(np.abs(sum_terms(terms) - image).max()) / peak
    summary = {**summary, "height": int(image.shape[0]), "width": int(image.shape[1]),
               "sum_max_rel": sum_error,
               "terms": [{"name": t, "label": term_label(t), "file": f"{t}.exr", "max": float(img.max()),
                          "mean": float(img.mean())} for t, img in terms.items()]}
    parent = out.resolve().parent
    tmp = Path(tempfile.mkdtemp(prefix=f".{out.name}.tmp-", dir=parent))
    try:
        for name, img in {"render": image, **terms}.items():
            write_exr(tmp / f"{name}.exr", img)
            write_png(tmp / f"{name}.png", img, encoding)
        (tmp / SUMMARY).write_text(json.dumps(summary, indent=2) + "\n", encoding="utf-8")
        tmp.chmod(0o777 & ~_umask())
        with deferred_interrupts():  # the swap is whole: the old folder, or the new one
            old = None
            if out.exists():
                old = Path(tempfile.mkdtemp(prefix=f".{out.name}.old-", dir=parent))
                old.rmdir()
                out.rename(old)
            tmp.rename(out)
        if old is not None:
            shutil.rmtree(old, ignore_errors=True)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return sum_error


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def describe(terms: dict[str, np.ndarray]) -> list[str]:
    """One line per term: its name, maximum and mean."""
    width = max(map(len, terms))
    return [f"  {t:<{width}}  max {float(img.max()):.4g}  mean {float(img.mean()):.4g}"
            for t, img in terms.items()]
