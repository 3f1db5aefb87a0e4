"""Where a command writes, checked before it renders: nothing a user owns is lost.

Every command that writes calls these before any work, and a refusal is one
line (exit 2) that leaves every file as it was:

- :func:`file_output`: ``-o`` names one file. A trailing slash names a
  folder, so it is refused; so is a directory, or something that is not a
  regular file (``/dev/null``). A symlink is written through: the file it
  points to is replaced (atomically), the link stays a link (a link to a
  file of another type, ``a.png`` → ``notes.txt``, is refused).
- :func:`folder_output`: ``-o`` names a folder (not a file, not under one).
- :func:`refuse_overwriting_inputs`: no output is one of the files the
  command reads (the scene file, its meshes, textures, height and normal
  maps, the image ``check`` reads, ``bake``'s meshes), compared by resolved
  path and by inode, so a symlink or a hard link to an input is caught too;
  and no folder whose contents the command may replace or delete holds one.

:func:`scene_inputs` lists the files scenes read
(:meth:`phongref.scene.Scene.input_files`).
"""

from __future__ import annotations

import os
import stat
from collections.abc import Iterable, Mapping
from pathlib import Path

from phongref.errors import PhongrefError
from phongref.text import printable

__all__ = ["file_output", "folder_output", "refuse_overwriting_inputs", "scene_inputs"]


def file_output(flag: str, text: str) -> Path:
    """The file ``flag`` names, checked: the path to write (a symlink's target).

    Raises
    ------
    PhongrefError
        For an empty name, a name ending in a slash (a folder), a directory,
        a dangling symlink, or an existing file that is not a regular file.
    """
    if not text.strip():
        raise PhongrefError(f"{flag}: an empty file name; name the file to write")
    shown = printable(text)
    if text.endswith(("/", os.sep)) or (os.altsep and text.endswith(os.altsep)) \
            or os.path.basename(text) in ("", ".", ".."):
        raise PhongrefError(f"{flag} {shown}: a trailing slash names a folder; name the file to write")
    path = Path(text)
    _refuse_file_above(flag, text, path, itself=False)
    target = Path(os.path.realpath(path)) if path.is_symlink() else path
    try:
        st = os.stat(target)
    except FileNotFoundError:
        if path.is_symlink():
            raise PhongrefError(f"{flag} {shown}: a symlink to {printable(str(target))}, which does not "
                                "exist; not writing through it") from None
        return path
    except OSError as exc:
        raise PhongrefError(f"{flag} {shown}: cannot be written ({exc.strerror or exc})") from None
    if stat.S_ISDIR(st.st_mode):
        raise PhongrefError(f"{flag} {shown}: is a directory; name the file to write")
    if target.suffix.lower() != path.suffix.lower():  # the format goes by the name: both must agree
        raise PhongrefError(f"{flag} {shown}: a symlink to {printable(str(target))}, a file of another type; "
                            "not writing through it")
    if not stat.S_ISREG(st.st_mode):
        raise PhongrefError(f"{flag} {shown}: not a regular file (a device, FIFO or socket); "
                            "not replacing it")
    return target


def folder_output(flag: str, text: str) -> Path:
    """The folder ``flag`` names, checked: not empty, not a file, not under a file."""
    if not text.strip():
        raise PhongrefError(f"{flag}: an empty folder name")
    path = Path(text)
    _refuse_file_above(flag, text, path)
    return path


def _refuse_file_above(flag: str, text: str, path: Path, itself: bool = True) -> None:
    """Refuse a path that lies under (or, with ``itself``, is) something other than a directory."""
    for p in (path, *path.parents)[0 if itself else 1:]:
        if p.exists():
            if not p.is_dir():
                where = "" if p == path else f" {printable(str(p))}:"
                raise PhongrefError(f"{flag} {printable(text)}:{where} not a directory")
            return


def scene_inputs(*scenes) -> dict[str, str]:
    """The files ``scenes`` read, each once: path → what it is (the first scene's words)."""
    files: dict[str, str] = {}
    for scene in scenes:
        for path, what in scene.input_files().items():
            files.setdefault(path, what)
    return files


def refuse_overwriting_inputs(flag: str, outputs: Iterable[str | Path], inputs: Mapping[str | Path, str],
                              folders: Iterable[str | Path] = ()) -> None:
    """Refuse, before any work, outputs that are inputs.

    Parameters
    ----------
    flag
        The option that named the outputs (``-o``, ``--report``), for the message.
    outputs
        Files the command will write or replace.
    inputs
        Files the command reads: path → what it is (``"the scene file"``).
    folders
        Folders whose contents the command may replace or delete (a page's
        earlier run folders): none may hold an input.

    Raises
    ------
    PhongrefError
        Naming the flag, the output and the input it would destroy.
    """
    known = [(Path(p), what, _identity(Path(p))) for p, what in inputs.items()]
    for out in outputs:
        out = Path(out)
        ident = _identity(out)
        for path, what, theirs in known:
            if _real(out) == _real(path) or (ident is not None and ident == theirs):
                raise PhongrefError(f"{flag} {printable(str(out))}: is {what} ({printable(str(path))}), "
                                    "an input of this command; not overwriting it: choose another name")
    for folder in folders:
        folder = Path(folder)
        ident = _identity(folder)
        if ident is None:
            continue
        for path, what, _ in known:
            if any(_identity(p) == ident for p in Path(_real(path)).parents):
                raise PhongrefError(f"{flag} {printable(str(folder))}: holds {what} "
                                    f"({printable(str(path))}), which this run would replace or delete; "
                                    "choose another folder, or move the input out of it")


def _real(path: Path) -> str:
    """The absolute path with every symlink resolved (the file a write would reach)."""
    return os.path.realpath(os.path.abspath(path))


def _identity(path: Path) -> tuple[int, int] | None:
    """``(device, inode)`` of what ``path`` reaches (None if nothing): equal for hard links."""
    try:
        st = os.stat(path)
    except (OSError, ValueError):
        return None
    return st.st_dev, st.st_ino
