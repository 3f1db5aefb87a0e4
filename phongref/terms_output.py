"""``phongref render SCENE --terms -o DIR/``: the render and its terms, written into one folder.

phongref marks the folder it writes with :data:`MARKER` (``DIR/.phongref-terms``,
JSON), which lists every file it wrote there with its size and SHA-256. Only
those files are ever replaced or removed, and only while they are as phongref
wrote them:

- A new or empty folder is claimed. A folder that holds anything and no
  marker (a ``terms.json`` of the user's own included) is refused before
  anything renders.
- In a marked folder, this run writes its files and removes the ones of an
  earlier run it no longer writes (``diffuse_1.exr`` of a scene with two
  lights), so no stale term stays beside new ones. A file or folder the user
  added stays as it is: it is the user's, keeping it loses nothing, and
  refusing would fail every rerun until the user moved their notes out. Only
  where this run would write over one (a file of the user's where a term goes,
  or a file phongref wrote that the user changed since) is the run refused,
  before rendering, naming that file.
- ``DIR`` may be a symlink to a folder: the files go into that folder and the
  link stays a link.
- The files are written into a hidden folder inside ``DIR`` first and moved
  into place together, with Ctrl-C held, so ``DIR`` holds the earlier run's
  files or this run's, never a mix; during the move the marker lists both, so
  a run killed in the middle leaves files a later run still knows as its own.
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from phongref.errors import PhongrefError
from phongref.image import atomic_path, current_umask, write_exr, write_png
from phongref.interrupts import deferred_interrupts
from phongref.native.terms import sum_terms, term_label
from phongref.text import printable

__all__ = ["TermsFolder", "check_terms_folder", "write_terms_folder", "describe", "SUMMARY", "MARKER"]

#: The summary of the render and its terms.
SUMMARY = "terms.json"
#: Marks a folder as phongref's terms output and lists the files phongref wrote there.
MARKER = ".phongref-terms"
#: The hidden folder inside DIR where a run writes its files before moving them into place.
STAGING_PREFIX = ".phongref-terms.tmp-"
#: Suffixes that name a file, not a folder.
_FILE_SUFFIXES = (".png", ".exr", ".jpg", ".jpeg", ".tif", ".tiff", ".hdr", ".pfm", ".json", ".toml")
#: Largest marker file read (a marker is a few KiB).
_MAX_MARKER_BYTES = 2**20


@dataclass(frozen=True)
class TermsFolder:
    """A checked ``--terms`` folder: where the files go, which this run writes and which it removes.

    ``path`` is the folder written (a symlink's target), ``shown`` the name the
    user gave; ``files`` the names this run writes; ``stale`` phongref's files
    of an earlier run that this run removes; ``owned`` the marker's record
    (size and SHA-256) of each file there that is as phongref wrote it.
    """

    path: Path
    shown: str
    files: tuple[str, ...]
    stale: tuple[str, ...]
    owned: dict[str, dict]

    @property
    def outputs(self) -> list[Path]:
        """Every file this run writes, replaces or removes."""
        return [self.path / name for name in (*self.files, *self.stale)]


def file_names(terms: list[str]) -> tuple[str, ...]:
    """The files a run writes for ``terms``: the render and each term as .exr and .png, the summary."""
    return (*(f"{t}{ext}" for t in ("render", *terms) for ext in (".exr", ".png")), SUMMARY)


def check_terms_folder(out: str, terms: list[str]) -> TermsFolder:
    """The folder ``-o`` names for a render of ``terms``, checked before any rendering.

    Raises
    ------
    PhongrefError
        One line, when ``out`` is a file, an unmarked folder holding anything,
        or a marked one where this run would write over a file phongref did
        not write (or one changed since phongref wrote it).
    """
    if not out.strip():
        raise PhongrefError("-o: with --terms, -o names a directory; got an empty name")
    shown = printable(out)
    path = Path(out)
    if path.suffix.lower() in _FILE_SUFFIXES:
        raise PhongrefError(f"{shown}: with --terms, -o names a directory (one image per term "
                            f"goes there), not a {path.suffix} file")
    if path.is_symlink():  # written through: the link stays, its folder gets the files
        path = Path(os.path.realpath(path))
        if not path.exists():
            raise PhongrefError(f"{shown}: a symlink to {printable(str(path))}, which does not exist; "
                                "with --terms, -o names a directory")
    if path.exists() and not path.is_dir():
        raise PhongrefError(f"{shown}: with --terms, -o names a directory; this is a file")
    parent = path.resolve().parent
    if not parent.is_dir():
        raise PhongrefError(f"{shown}: its parent {printable(str(parent))} is not a directory")
    files = file_names(terms)
    if not path.is_dir():
        return TermsFolder(path, shown, files, (), {})
    records = _read_marker(path, shown)
    entries = [p.name for p in path.iterdir() if not p.name.startswith(STAGING_PREFIX)]
    if records is None:
        if entries:
            raise PhongrefError(f"{shown}: holds files phongref did not write (no {MARKER} marker, e.g. "
                                f"{printable(sorted(entries)[0])}); give an empty or new directory for "
                                "--terms")
        return TermsFolder(path, shown, files, (), {})
    owned = {name: rec for name, recs in records.items() for rec in recs if _as_written(path / name, rec)}
    for name in files:
        p = path / name
        if (p.exists() or p.is_symlink()) and name not in owned:
            why = "changed since phongref wrote it" if name in records else "not written by phongref"
            raise PhongrefError(f"{printable(str(Path(out) / name))}: {why}; not replacing it: move it "
                                "out of the folder or choose another -o directory")
    stale = tuple(sorted(name for name in owned if name not in files))
    return TermsFolder(path, shown, files, stale, owned)


def write_terms_folder(folder: TermsFolder, image: np.ndarray, terms: dict[str, np.ndarray], summary: dict,
                       encoding: str) -> float:
    """Write ``render`` and every term as .exr and .png with :data:`SUMMARY`; return the sum's error.

    ``folder`` is checked again (it may have changed during the render).
    ``summary`` (scene, renderer, …) is completed with the size, each
    term's name, caption, file, maximum and mean, and ``sum_max_rel``: how
    far the terms' sum departs from the render, over its maximum.
    """
    folder = check_terms_folder(folder.shown, list(terms))
    peak = max(float(image.max()), 1e-30)
    sum_error = float(np.abs(sum_terms(terms) - image).max()) / peak
    summary = {**summary, "height": int(image.shape[0]), "width": int(image.shape[1]),
               "sum_max_rel": sum_error,
               "terms": [{"name": t, "label": term_label(t), "file": f"{t}.exr", "max": float(img.max()),
                          "mean": float(img.mean())} for t, img in terms.items()]}
    out = folder.path
    made = not out.exists()
    if made:
        out.mkdir()
    staging: Path | None = None
    try:
        staging = Path(tempfile.mkdtemp(prefix=STAGING_PREFIX, dir=out))
        for name, img in {"render": image, **terms}.items():
            write_exr(staging / f"{name}.exr", img)
            write_png(staging / f"{name}.png", img, encoding)
        (staging / SUMMARY).write_text(json.dumps(summary, indent=2) + "\n", encoding="utf-8")
        os.chmod(staging / SUMMARY, 0o666 & ~current_umask())
        written = {name: _record(staging / name) for name in folder.files}
        with deferred_interrupts():  # the swap is whole: the earlier run's files, or this run's
            replaced = {n: folder.owned[n] for n in (*folder.files, *folder.stale) if n in folder.owned}
            _write_marker(out, written, replaced)
            for name in folder.files:
                os.replace(staging / name, out / name)
            for name in folder.stale:
                (out / name).unlink(missing_ok=True)
            _write_marker(out, written, {})
    except BaseException:
        if made:  # made by this run: removed if it failed before any file was in place
            _remove(staging)
            try:
                out.rmdir()
            except OSError:
                pass
        raise
    finally:
        _remove(staging)
    return sum_error


def _remove(staging: Path | None) -> None:
    if staging is not None:
        shutil.rmtree(staging, ignore_errors=True)


def _record(path: Path) -> dict:
    """What the marker keeps of a file phongref wrote: its size and SHA-256."""
    digest = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            digest.update(block)
    return {"size": path.stat().st_size, "sha256": digest.hexdigest()}


def _as_written(path: Path, record: object) -> bool:
    """Whether ``path`` is a regular file (not a link) with the size and digest phongref recorded."""
    if not isinstance(record, dict):
        return False
    try:
        st = path.lstat()
    except OSError:
        return False
    if not path.is_file() or path.is_symlink() or st.st_size != record.get("size"):
        return False
    try:
        return _record(path)["sha256"] == record.get("sha256")
    except OSError:
        return False


def _read_marker(folder: Path, shown: str) -> dict[str, list[dict]] | None:
    """The marker's records, name → records (two while a swap was under way); None if there is none."""
    marker = folder / MARKER
    if not marker.exists() and not marker.is_symlink():
        return None
    try:
        if marker.is_symlink() or not marker.is_file() or marker.stat().st_size > _MAX_MARKER_BYTES:
            raise ValueError("not a small regular file")
        data = json.loads(marker.read_text(encoding="utf-8"))
        if not isinstance(data, dict) or data.get("phongref") != "terms":
            raise ValueError("not a phongref terms marker")
        records: dict[str, list[dict]] = {}
        for key in ("files", "replacing"):
            part = data.get(key, {})
            if not isinstance(part, dict):
                raise ValueError(f"{key!r} is not an object")
            for name, rec in part.items():
                if _plain_name(str(name)):
                    records.setdefault(str(name), []).append(rec)
        return records
    except (OSError, UnicodeDecodeError, ValueError, RecursionError) as exc:
        raise PhongrefError(f"{shown}: {MARKER} is unreadable ({exc}); choose another -o directory") from None


def _plain_name(name: str) -> bool:
    """A file name in the folder itself: a marker never names a path elsewhere (``../x``)."""
    return bool(name) and name not in (".", "..", MARKER) and "/" not in name and os.sep not in name


def _write_marker(folder: Path, files: dict[str, dict], replacing: dict[str, dict]) -> None:
    data: dict = {"phongref": "terms", "files": files}
    if replacing:
        data["replacing"] = replacing
    with atomic_path(folder / MARKER) as tmp:
        tmp.write_text(json.dumps(data, indent=1) + "\n", encoding="utf-8")


def describe(terms: dict[str, np.ndarray]) -> list[str]:
    """One line per term: its name, maximum and mean."""
    width = max(map(len, terms))
    return [f"  {t:<{width}}  max {float(img.max()):.4g}  mean {float(img.mean()):.4g}"
            for t, img in terms.items()]
