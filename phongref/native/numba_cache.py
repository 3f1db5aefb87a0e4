"""Where numba keeps the kernels it compiles (``cache=True``), so that a read-only install still runs.

numba caches a kernel beside its source (``phongref/native/__pycache__``),
else in the user's cache folder (``$XDG_CACHE_HOME/numba``, ``~/.cache/numba``).
Where neither can be written (an installed package in a read-only folder, run
by a user without a writable home) it does not fall back to compiling
without a cache: defining the kernel fails ("cannot cache function …: no
locator available"). Imported by :mod:`phongref.native` before any kernel is
defined, this module then points ``$NUMBA_CACHE_DIR`` at a private folder
under the temporary directory (its own, mode 0700: a cache is code numba
loads). A ``$NUMBA_CACHE_DIR`` the user set is left alone.
"""

from __future__ import annotations

import os
import stat
import sys
import tempfile
from pathlib import Path

__all__ = ["choose_cache_dir"]

#: numba's in-tree cache folder of phongref's kernels (all of them live in this package).
IN_TREE = Path(__file__).resolve().parent / "__pycache__"


def _writable(folder: Path) -> bool:
    """Whether ``folder`` exists or can be made, and takes a new file (numba's own test)."""
    try:
        folder.mkdir(parents=True, exist_ok=True)
        tempfile.TemporaryFile(dir=folder).close()
        return True
    except OSError:
        return False


def _private_temp_dir() -> Path:
    """``$TMPDIR/phongref-numba-<uid>``, if it is this user's own folder no one else can write; else a
    fresh one."""
    uid = os.getuid() if hasattr(os, "getuid") else 0
    folder = Path(tempfile.gettempdir()) / f"phongref-numba-{uid}"
    try:
        folder.mkdir(mode=0o700, exist_ok=True)
        st = folder.lstat()
        if stat.S_ISDIR(st.st_mode) and st.st_uid == uid and not st.st_mode & 0o022:
            return folder
    except OSError:
        pass
    return Path(tempfile.mkdtemp(prefix="phongref-numba-"))


def choose_cache_dir() -> str | None:
    """Set ``$NUMBA_CACHE_DIR`` where numba would find no cache folder; return it (None: not needed)."""
    if os.environ.get("NUMBA_CACHE_DIR") or _writable(IN_TREE):
        return None
    from numba.misc.appdirs import AppDirs  # numba's own choice of the user's cache folder

    if _writable(Path(AppDirs(appname="numba", appauthor=False).user_cache_dir)):
        return None
    try:
        folder = str(_private_temp_dir())
    except OSError:  # no writable temporary folder either: numba says why when a kernel is defined
        return None
    os.environ["NUMBA_CACHE_DIR"] = folder
    config = sys.modules.get("numba.core.config")
    if config is not None:  # numba already read its environment
        config.CACHE_DIR = folder
    return folder


choose_cache_dir()
