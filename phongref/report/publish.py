"""Writing HTML pages and their images so an interrupted run loses nothing.

A page's files go to a fresh ``run-<stamp>/`` folder beside it; only when
everything is written is the page itself replaced (atomically), and the
folders of earlier runs are removed. An interrupted run leaves the previous
page and its files whole.

Several runs may write to one folder at once, and the folder may hold the
user's own files, so phongref marks what it made and removes nothing else:

- ``DIR/.phongref`` (JSON) says that ``DIR/index.html`` is phongref's and which
  kind of page it is (``report``, ``gallery``, ``check``). A page phongref did
  not write, or a page of another kind, is never replaced: the run stops
  before it renders anything, with one line saying why.
- ``DIR/run-*/.phongref-run`` (JSON) marks a run folder: the pid, start time
  and host of the process writing it, and its state, ``building`` or
  ``published``.
- Publishing the page and cleaning up happen under an exclusive lock on
  ``DIR/.phongref.lock`` (``flock``). Cleanup removes only marked folders that
  are published but not the page's current run, or still building for a
  process of this host that no longer exists. A run in progress, a folder
  without a marker (``run-experiments/``) and anything else stay.
"""

from __future__ import annotations

import json
import os
import platform
import shutil
import stat
import tempfile
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from datetime import datetime, timezone
from importlib import metadata
from pathlib import Path

import jinja2
import markupsafe
import matplotlib
import numpy as np

from phongref.errors import PhongrefError
from phongref.image import atomic_path, current_umask, write_png
from phongref.text import printable

try:
    import fcntl
except ImportError:  # pragma: no cover - not on POSIX: no locking, markers still protect
    fcntl = None  # type: ignore[assignment]

__all__ = ["publish", "check_folder", "owned_paths", "render_template", "heatmap_png", "colourbar_css",
           "environment_info"]

RUN_PREFIX = "run-"
#: In the output folder: what phongref page it holds.
FOLDER_MARKER = ".phongref"
#: In each run folder: whose it is and whether it is published.
RUN_MARKER = ".phongref-run"
LOCK_FILE = ".phongref.lock"
PAGE_KINDS = ("report", "gallery", "check", "problems")
#: How messages name each kind of page.
_KIND_NAMES = {"report": "report", "gallery": "gallery", "check": "check page",
               "problems": "problems page"}


def _require_folder(path: Path) -> None:
    """Refuse an output folder that is a file, or lies under one (one line, before any work)."""
    for p in (path, *path.parents):
        if p.exists():
            if not p.is_dir():
                raise PhongrefError(f"{p}: not a directory" + ("" if p == path else f" (in {path})"))
            return


def _env() -> jinja2.Environment:
    from phongref.compare.thresholds import format_number

    env = jinja2.Environment(loader=jinja2.PackageLoader("phongref.report", "templates"),
                             autoescape=jinja2.select_autoescape(["html", "j2"]),
                             undefined=jinja2.StrictUndefined, trim_blocks=True, lstrip_blocks=True,
                             finalize=_visible)
    env.filters["num"] = format_number
    return env


def _visible(value: object) -> object:
    """Every string a page shows, with invisible characters escaped (``\u202e``).

    Autoescaping stops markup; this stops a bidi override in a file name or a
    description from reversing the rest of a heading. Newlines and tabs stay
    (a scene's TOML is shown as it is); the page's own markup is untouched.
    """
    if isinstance(value, str) and not isinstance(value, markupsafe.Markup) and not value.isprintable():
        return "\n".join("\t".join(printable(part) for part in line.split("\t"))
                         for line in value.split("\n"))
    return value


def render_template(name: str, **context) -> str:
    """Render one of phongref's Jinja2 templates (autoescaped)."""
    return _env().get_template(name).render(**context)


@contextmanager
def publish(out_dir: str | Path, page: str = "index.html", kind: str = "report"
            ) -> Iterator[tuple[Path, Callable[[str], None]]]:
    """Yield ``(run_dir, write_page)``; files go to ``run_dir``, the page is written last.

    ``run_dir`` is ``out_dir/run-<stamp>``. ``write_page(html)`` stores the
    page; it replaces ``out_dir/page`` only when the block finishes without
    error, after which run folders no page points at are deleted (see the
    module notes for which). ``kind`` names the page (``report``,
    ``gallery``, ``check``).

    Raises
    ------
    PhongrefError
        Before anything is rendered, when ``out_dir`` holds a page phongref
        did not write or a page of another kind.
    """
    if kind not in PAGE_KINDS:
        raise ValueError(f"publish: unknown page kind {kind!r}")
    out = Path(out_dir)
    _require_folder(out)
    if out.is_dir():
        _claim(out, page, kind, write=False)  # a refusal leaves no lock file behind
    out.mkdir(parents=True, exist_ok=True)
    with _locked(out):
        _claim(out, page, kind)
        run_dir = _new_run(out)
    html: list[str] = []
    committed = False  # once the page points at run_dir, run_dir must stay
    try:
        yield run_dir, html.append
        if not html:
            raise RuntimeError("publish: no page was written")
        with _locked(out):
            _claim(out, page, kind)  # again: the folder may have changed while we rendered
            _write_json(run_dir / RUN_MARKER, _run_marker("published"))
            with atomic_path(out / page) as tmp:
                tmp.write_text(html[-1], encoding="utf-8")
            committed = True
            _write_json(out / FOLDER_MARKER, _folder_marker(kind, page, run_dir.name))
            _clean(out, keep=run_dir)
    except BaseException:
        if not committed:
            shutil.rmtree(run_dir, ignore_errors=True)
        raise


def check_folder(out_dir: str | Path, page: str = "index.html", kind: str = "report") -> None:
    """Refuse, before any work, a folder :func:`publish` would refuse (it writes nothing)."""
    out = Path(out_dir)
    _require_folder(out)
    if out.is_dir():
        _claim(out, page, kind, write=False)


def owned_paths(out_dir: str | Path, page: str = "index.html") -> tuple[list[Path], list[Path]]:
    """What publishing into ``out_dir`` may replace or remove: its files, and the run folders of
    earlier pages (marked by phongref; cleanup removes them)."""
    out = Path(out_dir)
    files = [out / page, out / FOLDER_MARKER, out / LOCK_FILE]
    runs = [] if not out.is_dir() else [
        p for p in out.iterdir() if p.name.startswith(RUN_PREFIX) and not p.is_symlink() and p.is_dir()
        and _read_run_marker(p) is not None]
    return files, runs


# --------------------------------------------------------------------------
# Markers, lock and cleanup


@contextmanager
def _locked(out: Path) -> Iterator[None]:
    """Hold an exclusive lock on ``out/.phongref.lock`` (released when the file closes)."""
    fd = os.open(out / LOCK_FILE, os.O_RDWR | os.O_CREAT | getattr(os, "O_CLOEXEC", 0), 0o666)
    try:
        if fcntl is not None:
            try:
                fcntl.flock(fd, fcntl.LOCK_EX)
            except OSError:  # a file system without locks (some NFS): the markers still protect
                pass
        yield
    finally:
        os.close(fd)


def _read_json(path: Path) -> object:
    """The JSON in ``path``; None if it is absent. Raises ValueError if unreadable."""
    try:
        st = path.stat()
        if not stat.S_ISREG(st.st_mode) or st.st_size > 2**16:  # a marker is a few lines
            raise ValueError("not a small regular file")
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        return None
    except (OSError, UnicodeDecodeError) as exc:
        raise ValueError(str(exc)) from None
    try:
        return json.loads(text)
    except (ValueError, RecursionError) as exc:
        raise ValueError(f"not JSON: {exc}") from None


def _write_json(path: Path, data: dict) -> None:
    with atomic_path(path) as tmp:
        tmp.write_text(json.dumps(data, indent=1) + "\n", encoding="utf-8")


def _claim(out: Path, page: str, kind: str, write: bool = True) -> None:
    """Make sure ``out`` may hold a ``kind`` page: refuse other kinds and foreign pages.

    With ``write``, also mark ``out`` as holding a ``kind`` page (the caller
    holds the lock).
    """
    marker = out / FOLDER_MARKER
    try:
        data = _read_json(marker)
    except ValueError as exc:
        raise PhongrefError(f"{marker}: unreadable phongref marker ({exc}); "
                            f"choose another -o folder, or remove it if {out}/ holds nothing of yours"
                            ) from None
    if data is None:
        if _read_run_marker(out) is not None:
            raise PhongrefError(f"{out}: is a run folder of the page in {out.parent}/; "
                                "choose another -o folder")
        if (out / page).exists() or (out / page).is_symlink():
            raise PhongrefError(f"{out / page}: not written by phongref (no {marker} marker); "
                                "not replacing it: choose another -o folder")
        if write:
            _write_json(marker, _folder_marker(kind, page, None))
        return
    held = data.get("phongref") if isinstance(data, dict) else None
    if held not in PAGE_KINDS:
        raise PhongrefError(f"{marker}: not a phongref marker; choose another -o folder, "
                            f"or remove it if {out}/ holds nothing of yours")
    if held != kind:
        if not (out / page).exists():  # claimed by a run that never published: nothing to lose
            if write:
                _write_json(marker, _folder_marker(kind, page, None))
            return
        raise PhongrefError(f"{out}: holds a phongref {_KIND_NAMES.get(held, held)}, not a "
                            f"{_KIND_NAMES.get(kind, kind)}; not replacing it: choose another -o folder")


def _folder_marker(kind: str, page: str, current: str | None) -> dict:
    return {"phongref": kind, "page": page, "current": current}


def _process_start(pid: int) -> str | None:
    """When process ``pid`` started (clock ticks since boot), to tell a reused pid apart."""
    try:
        line = Path(f"/proc/{pid}/stat").read_text()
        return line.rsplit(")", 1)[1].split()[19]  # field 22; the name may hold spaces
    except (OSError, IndexError):
        return None


def _run_marker(state: str) -> dict:
    pid = os.getpid()
    return {"phongref": "run", "state": state, "pid": pid, "start": _process_start(pid),
            "host": platform.node(), "created": datetime.now(timezone.utc).isoformat()}


def _new_run(out: Path) -> Path:
    stamp = datetime.now(timezone.utc).strftime("%Y%m%dT%H%M%S")
    run_dir = Path(tempfile.mkdtemp(prefix=f"{RUN_PREFIX}{stamp}-", dir=out))
    os.chmod(run_dir, 0o777 & ~current_umask())  # mkdtemp makes 0700: a run folder is a normal folder
    _write_json(run_dir / RUN_MARKER, _run_marker("building"))
    return run_dir


def _read_run_marker(folder: Path) -> dict | None:
    try:
        data = _read_json(folder / RUN_MARKER)
    except ValueError:
        return None
    if not isinstance(data, dict) or data.get("phongref") != "run":
        return None
    return data


def _alive(marker: dict) -> bool:
    """Whether the process that wrote a run marker may still be writing (always, if unsure)."""
    pid, start = marker.get("pid"), marker.get("start")
    if marker.get("host") != platform.node() or not isinstance(pid, int) or isinstance(pid, bool):
        return True  # another machine's process: cannot tell
    if pid <= 0:
        return True
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except OSError:  # e.g. another user's process: it exists
        pass
    now = _process_start(pid)
    return start is None or now is None or now == start  # a different start time: the pid was reused


def _clean(out: Path, keep: Path) -> None:
    """Remove the marked run folders no page needs (caller holds the lock)."""
    for folder in out.iterdir():
        if (not folder.name.startswith(RUN_PREFIX) or folder == keep or folder.is_symlink()
                or not folder.is_dir()):
            continue
        marker = _read_run_marker(folder)
        if marker is None:  # not phongref's
            continue
        if marker.get("state") == "published" or (marker.get("state") == "building"
                                                   and not _alive(marker)):
            shutil.rmtree(folder, ignore_errors=True)


def heatmap_png(path: Path, values: np.ndarray, vmin: float, vmax: float, cmap: str) -> None:
    """Write a scalar map as a colour-mapped PNG (matplotlib colormap)."""
    span = vmax - vmin if vmax > vmin else 1.0
    rgba = matplotlib.colormaps[cmap](np.clip((values - vmin) / span, 0, 1))
    write_png(path, rgba[..., :3], encoding="linear")


def colourbar_css(cmap: str, stops: int = 9) -> str:
    """A CSS ``linear-gradient`` of a matplotlib colormap, for a scale bar."""
    cm = matplotlib.colormaps[cmap]
    parts = []
    for i in range(stops):
        r, g, b, _ = cm(i / (stops - 1))
        parts.append(f"rgb({int(r * 255)},{int(g * 255)},{int(b * 255)}) {100 * i / (stops - 1):.0f}%")
    return "linear-gradient(to right, " + ", ".join(parts) + ")"


def environment_info(variant: str | None) -> dict[str, str]:
    """Who made a report: versions, Mitsuba variant, date and machine."""

    def version(pkg: str) -> str:
        try:
            return metadata.version(pkg)
        except metadata.PackageNotFoundError:
            return "-"

    return {
        "date": datetime.now(timezone.utc).strftime("%Y-%m-%d %H:%M UTC"),
        "machine": f"{platform.node()} ({platform.system()} {platform.machine()}, "
                   f"{os.cpu_count()} CPUs, {platform.processor() or 'unknown CPU'})",
        "python": platform.python_version(),
        "phongref": version("phongref"),
        "mitsuba": version("mitsuba"),
        "drjit": version("drjit"),
        "numpy": np.__version__,
        "variant": variant or "-",
    }
