"""The stored Mitsuba references: exported scenes and regression images.

``reference/scenes/NAME.xml`` is each built-in setup exported as a Mitsuba
XML scene (what Mitsuba rendered, loadable with ``mi.load_file`` once
phongref's plugins are registered); ``reference/images/NAME.exr`` is its
Mitsuba render at the setup's own (test) resolution.

Where they are (:func:`reference_dir`): ``$PHONGREF_REFERENCE_DIR`` if set;
else, in an installed phongref (a wheel), the package data
``phongref/_reference/`` (the checkout's ``reference/`` packaged, see
pyproject.toml); else the checkout's top-level ``reference/`` (an editable
install). ``references --update`` rewrites the checkout's folder, or
``$PHONGREF_REFERENCE_DIR``; it never writes into an installed package,
whose folder may be read-only and is the installer's to replace
(:func:`update_root` says so in one line).
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from phongref import setups
from phongref.errors import PhongrefError
from phongref.image import atomic_path, read_exr, write_exr

__all__ = ["reference_dir", "update_root", "scene_path", "image_path", "RefStatus", "check", "update",
           "IMAGE_TOLERANCE", "PACKAGED_DIR", "CHECKOUT_DIR"]

ENV_DIR = "PHONGREF_REFERENCE_DIR"
#: A stored image is out of date when a fresh render differs by more than
#: this share of its maximum (llvm and scalar agree to ~1e-6).
IMAGE_TOLERANCE = 1e-5


#: The references packaged with an installed phongref (a wheel).
PACKAGED_DIR = Path(__file__).resolve().parent / "_reference"
#: The references of a source checkout (an editable install reads and writes these).
CHECKOUT_DIR = Path(__file__).resolve().parents[1] / "reference"


def reference_dir() -> Path:
    """``$PHONGREF_REFERENCE_DIR``, else the installed package's references, else the checkout's."""
    env = os.environ.get(ENV_DIR)
    if env:
        return Path(env)
    return PACKAGED_DIR if PACKAGED_DIR.is_dir() else CHECKOUT_DIR


def update_root() -> Path:
    """The folder ``references --update`` writes: :func:`reference_dir`, unless that is an
    installed package's.

    Raises
    ------
    PhongrefError
        In an installed phongref without ``$PHONGREF_REFERENCE_DIR`` (before any work).
    """
    root = reference_dir()
    if not os.environ.get(ENV_DIR) and root == PACKAGED_DIR:
        raise PhongrefError(f"references --update: {root} holds the references of an installed phongref "
                            f"and is not rewritten in place; set {ENV_DIR}=DIR to write updated ones to "
                            "DIR (phongref then reads them from there)")
    return root


def scene_path(name: str, root: Path | None = None) -> Path:
    return (root or reference_dir()) / "scenes" / f"{name}.xml"


def image_path(name: str, root: Path | None = None) -> Path:
    return (root or reference_dir()) / "images" / f"{name}.exr"


def load_reference_image(name: str, root: Path | None = None) -> np.ndarray:
    """The stored Mitsuba reference image of a setup."""
    path = image_path(name, root)
    env = os.environ.get(ENV_DIR)
    if root is None and env and not Path(env).is_dir():
        raise PhongrefError(f"{ENV_DIR}={env}: no such folder (it names the reference/ folder to use)")
    if not path.is_file():
        raise PhongrefError(f"{path}: no stored reference image for {name!r}; "
                            "run 'phongref references --update'")
    try:
        return read_exr(path)
    except PhongrefError as exc:
        raise PhongrefError(f"{exc}; run 'phongref references --update' to rewrite it") from None


@dataclass(frozen=True)
class RefStatus:
    """Whether a setup's stored scene and image match a fresh translation/render."""

    name: str
    scene: str  # "ok", "new", "differs" or "corrupt" (unreadable)
    image: str
    image_error: float  # max |stored − fresh| / max(fresh); inf when missing or corrupt

    @property
    def ok(self) -> bool:
        return self.scene == "ok" and self.image == "ok"


def _fresh(name: str, variant: str | None) -> tuple[str, dict[str, bytes], np.ndarray]:
    """A setup's XML, the files it refers to (meshes, textures: name → bytes) and its Mitsuba render."""
    from phongref.mitsuba.render import render_mitsuba
    from phongref.mitsuba.translate import translate
    from phongref.mitsuba.xml import export

    scene = setups.load(name)
    xml, files = export(name, translate(scene), comment=f"phongref setup '{name}': {scene.description}")
    return xml, files, render_mitsuba(scene, variant=variant)


def _scene_state(path: Path, xml: str, plys: dict[str, bytes]) -> str:
    if not path.is_file():
        return "new"
    try:
        if path.read_text(encoding="utf-8") != xml:
            return "differs"
        for file, data in plys.items():
            ply = path.parent / file
            if not ply.is_file():
                return "new"
            if ply.read_bytes() != data:
                return "differs"
        return "ok"
    except (OSError, UnicodeDecodeError):
        return "corrupt"


def _status(name: str, xml: str, plys: dict[str, bytes], image: np.ndarray, root: Path | None) -> RefStatus:
    sp, ip = scene_path(name, root), image_path(name, root)
    scene_state = _scene_state(sp, xml, plys)
    if not ip.is_file():
        return RefStatus(name, scene_state, "new", float("inf"))
    try:
        stored = read_exr(ip)
    except PhongrefError:  # truncated, garbage, not RGB: what update is for
        return RefStatus(name, scene_state, "corrupt", float("inf"))
    if stored.shape != image.shape:
        return RefStatus(name, scene_state, "differs", float("inf"))
    err = float(np.abs(stored - image).max() / max(float(image.max()), 1e-12))
    return RefStatus(name, scene_state, "ok" if err <= IMAGE_TOLERANCE else "differs", err)


def check(names: list[str] | None = None, variant: str | None = None,
          root: Path | None = None) -> list[RefStatus]:
    """Compare the stored references with a fresh translation and render."""
    return [_status(n, *_fresh(n, variant), root) for n in (names or setups.names())]


def update(names: list[str] | None = None, variant: str | None = None,
           root: Path | None = None) -> list[RefStatus]:
    """Rewrite the references that are new or differ; return their prior status."""
    root = root or update_root()
    out = []
    for name in names or setups.names():
        xml, plys, image = _fresh(name, variant)
        status = _status(name, xml, plys, image, root)
        if status.scene != "ok":
            sp = scene_path(name, root)
            for file, data in plys.items():  # the meshes first: the XML refers to them
                with atomic_path(sp.parent / file) as tmp:
                    tmp.write_bytes(data)
            with atomic_path(sp) as tmp:
                tmp.write_text(xml, encoding="utf-8")
        # A scene that changed is rendered anew: the stored image is always the render of the
        # stored scene, even where the change moved it by less than IMAGE_TOLERANCE.
        if status.image != "ok" or status.scene != "ok":
            write_exr(image_path(name, root), image)
        out.append(status)
    return out
