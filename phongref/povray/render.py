"""Rendering a scene with POV-Ray 3.7: the ``povray`` program in a temporary directory.

POV-Ray traces one ray through each pixel centre when antialiasing is off
(``-A``). phongref's k×k strata per pixel are the pixel centres of an image
k times larger (:mod:`phongref.native.film`), so :func:`render_povray_samples`
renders that image and :func:`render_povray` takes the mean of each k×k
block, as phongref's box filter does. The image comes back as OpenEXR in
half floats (POV-Ray 3.7 writes no other float format): 11 significant bits,
a relative rounding of at most 2^-11.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import tempfile
from pathlib import Path

import numpy as np

from phongref.errors import RenderError
from phongref.native.film import box_filter
from phongref.povray.export import scene_to_pov
from phongref.scene import Scene
from phongref.text import printable

__all__ = ["find_povray", "require_povray", "povray_version", "render_povray", "render_povray_samples",
           "POVRAY_ENV", "MISSING", "TIMEOUT_S"]

#: An environment variable naming the POV-Ray program, where it is not ``povray`` on the PATH.
POVRAY_ENV = "PHONGREF_POVRAY"
#: What to say where POV-Ray is missing.
MISSING = "POV-Ray is not installed (no 'povray' on the PATH; Debian: apt-get install povray)"
#: The longest a render may take.
TIMEOUT_S = 600
#: The last lines of POV-Ray's messages that an error quotes.
STDERR_LINES = 12


def find_povray() -> str | None:
    """The POV-Ray program: ``$PHONGREF_POVRAY`` or ``povray`` on the PATH; None if there is none."""
    named = os.environ.get(POVRAY_ENV)
    if named:
        return shutil.which(named)
    return shutil.which("povray")


def require_povray() -> str:
    """The POV-Ray program, or a :class:`~phongref.errors.RenderError` saying it is missing."""
    program = find_povray()
    if program is None:
        named = os.environ.get(POVRAY_ENV)
        raise RenderError(f"{POVRAY_ENV}={printable(named)}: no such program" if named else MISSING)
    return program


def povray_version() -> str | None:
    """POV-Ray's version line (``POV-Ray 3.7.0.10.unofficial``), or None without POV-Ray."""
    program = find_povray()
    if program is None:
        return None
    try:
        out = subprocess.run([program, "--version"], capture_output=True, text=True, timeout=30,
                             stdin=subprocess.DEVNULL)
    except (OSError, subprocess.SubprocessError):
        return None
    for line in (out.stdout + out.stderr).splitlines():
        if line.startswith("POV-Ray "):
            return line.strip()
    return None


def _tail(text: str) -> str:
    lines = [line for line in text.splitlines() if line.strip()]
    return " | ".join(printable(line) for line in lines[-STDERR_LINES:])


def render_povray_samples(scene: Scene) -> np.ndarray:
    """POV-Ray's render of ``scene`` on phongref's sample grid, ``(H·k, W·k, 3)`` float32 linear.

    Sample ``(i·k + b, j·k + a)`` is stratum ``(b, a)`` of pixel ``(i, j)``,
    as in :class:`~phongref.native.film.SampleImage`; values are POV-Ray's
    half floats, widened.

    Raises
    ------
    SceneError
        Where POV-Ray cannot render the scene exactly (nothing is run).
    RenderError
        Where POV-Ray is missing, fails (its last messages quoted) or
        writes no image.
    """
    from phongref.image import read_exr

    text = scene_to_pov(scene)  # refuses first, before looking for the program
    program = require_povray()
    r = scene.render
    k = r.strata
    width, height = r.width * k, r.height * k
    # POV-Ray's file-I/O security lets it read and write its working directory: a fresh one,
    # removed with everything in it.
    with tempfile.TemporaryDirectory(prefix="phongref-povray-") as tmp:
        work = Path(tmp)
        (work / "scene.pov").write_text(text, encoding="ascii")
        cmd = [program, "+Iscene.pov", "+Oscene.exr", "+FE", "File_Gamma=1.0", "-A", f"+W{width}",
               f"+H{height}", "-D", "-P", "-V", "-GA", "+GF", "+GW", "Output_Alpha=off"]
        env = dict(os.environ, HOME=tmp)  # no user configuration (nor its "cannot open" message)
        try:
            out = subprocess.run(cmd, cwd=work, capture_output=True, text=True, errors="replace",
                                 timeout=TIMEOUT_S, stdin=subprocess.DEVNULL, env=env)
        except subprocess.TimeoutExpired:
            raise RenderError(f"{scene.source}: POV-Ray took longer than {TIMEOUT_S} s") from None
        except OSError as exc:
            raise RenderError(f"{printable(program)}: cannot run POV-Ray: {exc.strerror or exc}") from None
        image = work / "scene.exr"
        if out.returncode != 0 or not image.is_file():
            raise RenderError(f"{scene.source}: POV-Ray failed (exit {out.returncode}): "
                              f"{_tail(out.stderr + out.stdout) or 'no message'}")
        samples = read_exr(image)
    if samples.shape != (height, width, 3):
        raise RenderError(f"{scene.source}: POV-Ray wrote a {samples.shape[1]}x{samples.shape[0]} image, "
                          f"not {width}x{height}")
    return np.ascontiguousarray(samples, dtype=np.float32)


def render_povray(scene: Scene) -> np.ndarray:
    """POV-Ray's render of ``scene``: ``(H, W, 3)`` float32 linear, the mean of each pixel's k² samples."""
    return box_filter(render_povray_samples(scene), scene.render.strata)
