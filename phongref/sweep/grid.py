"""The full grid of a sweep: one cell per combination of the parameters' values.

The first parameter runs along a grid's columns, the second along its rows;
each combination of the values of any further parameters is a grid of its
own (a *panel*). Cells are listed panel by panel, row by row, so the first
parameter varies fastest.

A cell is identified by a hash of everything that decides its files (see
:func:`cell_key`), so a rerun finds what is already rendered whatever order
or grid it comes in.

The file names in a scene (textures, bump and normal maps, meshes) are made
absolute before any cell is built (:func:`absolute_files`), so a worker that
runs in another folder reads the same files, and their contents are hashed
into each cell's key (:func:`file_digests`).
"""

from __future__ import annotations

import copy
import dataclasses
import hashlib
import itertools
import json
import warnings
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from phongref.errors import PhongrefError, SceneError, SceneWarning
from phongref.sweep.params import (
    Number,
    Param,
    ParamError,
    Step,
    apply,
    check_overlaps,
    format_value,
    resolve,
)

__all__ = ["Cell", "MAX_CELLS", "build_grid", "validate_cells", "cell_key", "canonical_json", "RENDERERS",
           "absolute_files", "file_digests", "parser_default"]

#: Most cells a sweep may hold (each is a render; a typo such as 0:1:1000 twice is a million).
MAX_CELLS = 10_000
RENDERERS = ("native", "mitsuba", "both")


@dataclass(frozen=True)
class Cell:
    """One combination of the parameters' values and the scene data it makes.

    ``index[i]`` is the position of ``values[i]`` among parameter i's values.
    """

    index: tuple[int, ...]
    values: tuple[Number, ...]
    data: dict[str, Any]

    @property
    def col(self) -> int:
        return self.index[0]

    @property
    def row(self) -> int:
        return self.index[1] if len(self.index) > 1 else 0

    @property
    def panel(self) -> tuple[int, ...]:
        """Indices of the parameters beyond the second: which grid the cell is in."""
        return self.index[2:]

    def label(self, params: list[Param]) -> str:
        """``materials.m.kd=0.4, materials.m.n=27``."""
        return ", ".join(p.label(v) for p, v in zip(params, self.values, strict=True))


def build_grid(base: dict[str, Any], params: list[Param],
               scene: Any = None) -> tuple[list[Param], list[Cell]]:
    """Every cell of the grid of ``params`` over the scene data ``base``.

    Returns the parameters as resolved against ``base`` (integer keys take
    integers, whole arrays their length) and the cells, first parameter
    fastest. ``scene``: ``base`` as parsed, for the defaults of the keys it
    leaves out (parsed here when one is needed and it is not given).

    Raises
    ------
    ParamError
        For a key the scene does not have or that holds no number
        (:func:`~phongref.sweep.params.resolve`), a key swept twice, or a grid of
        more than :data:`MAX_CELLS` cells.
    """
    if not params:
        raise PhongrefError("give at least one --param KEY=VALUES (e.g. materials.m.kd=0.1:1.0:10)")
    check_overlaps(params)
    parsed: list[Any] = [scene]

    def default_of(path: tuple[Step, ...]) -> Any:
        if parsed[0] is None:
            parsed[0] = _parse_quietly(base)
        return parser_default(parsed[0], path)

    params = [resolve(p, base, default_of) for p in params]
    total = 1
    for p in params:
        total *= len(p.values)
    if total > MAX_CELLS:
        sizes = " × ".join(str(len(p.values)) for p in params)
        raise ParamError(params[-1].spec, f"the grid has {sizes} = {total} cells, more than {MAX_CELLS}")
    cells = []
    # product varies its last argument fastest: give it the parameters reversed.
    for rindex in itertools.product(*(range(len(p.values)) for p in reversed(params))):
        index = tuple(reversed(rindex))
        data = copy.deepcopy(base)
        values = tuple(p.values[i] for p, i in zip(params, index, strict=True))
        for p, v in zip(params, values, strict=True):
            apply(data, p, v)
        cells.append(Cell(index, values, data))
    return params, cells


def _parse_quietly(data: dict[str, Any], source: str = "<scene>") -> Any:
    """``data`` parsed without its warnings; None if the parser rejects it."""
    from phongref.scene import parse_scene

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        try:
            return parse_scene(data, source)
        except SceneError:
            return None


def parser_default(scene: Any, path: tuple[Step, ...]) -> Any:
    """The value the parsed ``scene`` holds at the TOML key ``path``: a number, a tuple of numbers or None.

    For a key the scene file leaves out this is the parser's default (a
    material's ``Od`` is (1, 1, 1)); an attenuation left out (``"none"``) is
    its polynomial (1, 0, 0). None where the key is not a field of the parsed
    scene or holds something else.
    """
    from phongref.scene.model import Attenuation

    node = scene
    for step in path:
        if node is None:
            return None
        if isinstance(step, int):
            node = node[step] if isinstance(node, list | tuple) and step < len(node) else None
        elif isinstance(node, Mapping):
            node = node.get(step)
        elif dataclasses.is_dataclass(node) and step in {f.name for f in dataclasses.fields(node)}:
            node = getattr(node, step)
        else:
            return None
    if isinstance(node, Attenuation):
        return tuple(node.polynomial()[:3])
    number = (int, float, np.integer, np.floating)
    if isinstance(node, number) and not isinstance(node, bool):
        return node
    if isinstance(node, tuple) and node and all(isinstance(v, number) and not isinstance(v, bool)
                                                 for v in node):
        return tuple(float(v) for v in node)
    return None


def _file_slots(data: Any):
    """``(table, key)`` of every file name in the scene data ``data``, where the parser reads them.

    ``{bitmap = "file"}`` in a material (a texture, a bump or a normal map),
    ``normal_map = "file"``, and an object's ``file`` (a mesh).
    """
    materials = data.get("materials") if isinstance(data, dict) else None
    for material in (materials.values() if isinstance(materials, dict) else ()):
        if not isinstance(material, dict):
            continue
        for key, value in material.items():
            if key == "normal_map" and isinstance(value, str):
                yield material, key
            elif isinstance(value, dict) and isinstance(value.get("bitmap"), str):
                yield value, "bitmap"
    objects = data.get("objects") if isinstance(data, dict) else None
    for obj in (objects if isinstance(objects, list) else ()):
        if isinstance(obj, dict) and isinstance(obj.get("file"), str):
            yield obj, "file"


def absolute_files(data: dict[str, Any], source: str) -> tuple[dict[str, Any], list[str]]:
    """A copy of ``data`` with every file name in it absolute, and those files (sorted, once each).

    Names are resolved as the parser does, against the folder of ``source``
    (the current one for a ``<…>`` source): a worker started in another folder
    then reads the same files.
    """
    base = Path(source).parent if source and not source.startswith("<") else Path.cwd()
    data = copy.deepcopy(data)
    files = set()
    for table, key in _file_slots(data):
        name = table[key]
        if not name.strip():
            continue  # the parser's to refuse
        path = Path(name) if Path(name).is_absolute() else base / name
        table[key] = str(path.resolve())
        files.add(table[key])
    return data, sorted(files)


def file_digests(files: list[str]) -> dict[str, str]:
    """``{path: SHA-256 of its contents}``; a file that cannot be read gets the reason instead."""
    out = {}
    for name in files:
        digest = hashlib.sha256()
        try:
            with open(name, "rb") as f:
                for block in iter(lambda f=f: f.read(1 << 20), b""):
                    digest.update(block)
            out[name] = digest.hexdigest()
        except OSError as exc:
            out[name] = f"unreadable: {exc.strerror or exc}"
    return out


def validate_cells(cells: list[Cell], params: list[Param], source: str, min_side: int = 1) -> None:
    """Parse every cell's scene, so that no value the parser rejects is found only by a worker.

    ``min_side``: the smallest width and height a cell's image may have (a
    comparison needs 3×3 pixels). A parameter whose values all make the same
    scene, as far as it is rendered (``ior`` with the local integrator, a
    material no object uses), gets one :class:`~phongref.errors.SceneWarning`.

    Raises
    ------
    ParamError
        Naming the ``--param`` whose value the parser rejected (or the first
        one, where the problem lies elsewhere), the cell and the problem.
    """
    from phongref.scene import parse_scene

    # The scenes to compare: the first cell, and one step along each parameter from it.
    zero = (0,) * len(params)
    steps = {tuple(int(j == i) for j in range(len(params))): i for i, p in enumerate(params)
             if len(p.values) > 1}
    kept: dict[tuple[int, ...], Any] = {}
    for cell in cells:
        with warnings.catch_warnings():
            # A warning about the scene itself (kr with the local integrator) would repeat once
            # per cell: the base scene says it once when it is loaded.
            warnings.simplefilter("ignore")
            try:
                scene = parse_scene(cell.data, source)
            except SceneError as exc:
                blamed = next((p for p in params if exc.key == p.key or exc.key.startswith((p.key + ".",
                                                                                             p.key + "["))),
                              None)
                # The value to blame says it all; a problem no parameter owns is the cell's.
                where = f"cell {cell.label(params)}" if blamed is None else ""
                what = (f"the value {format_value(cell.values[params.index(blamed)])} is rejected"
                        if blamed is not None else "the scene is rejected")
                if blamed is not None and exc.key == blamed.key and exc.problem.startswith("unknown key"):
                    what = "not a key of the scene format"  # the value is not to blame
                where = f" ({where})" if where else ""
                raise ParamError((blamed or params[0]).spec,
                                 f"{what}{where}: {exc.key}: {exc.problem}") from None
        r = scene.render
        if min(r.width, r.height) < min_side:
            blamed = next((p for p in params if p.key in ("render.width", "render.height")), params[0])
            raise ParamError(blamed.spec, f"cell {cell.label(params)}: a comparison needs at least "
                             f"{min_side}x{min_side} pixels (SSIM's smallest window), "
                             f"got {r.width}x{r.height}")
        if cell.index == zero or cell.index in steps:
            kept[cell.index] = _rendered_part(scene)
    if zero not in kept:
        return
    ignored = [params[i] for index, i in steps.items() if index in kept and _same(kept[zero], kept[index])]
    if ignored:
        keys = ", ".join(p.key for p in ignored)
        change = "changes" if len(ignored) == 1 else "change"
        why = _why_ignored(ignored[0], kept[zero])
        if len(ignored) == len(steps):
            message = (f"every cell of this sweep is the same scene: {keys} {change} nothing that is "
                       f"rendered ({why}); the cells would be the same image")
        else:
            message = (f"{keys} {change} nothing that is rendered ({why}): the cells along it are the "
                       "same scene")
        warnings.warn(message, SceneWarning, stacklevel=2)


def _rendered_part(scene: Any) -> Any:
    """``scene`` less what no renderer looks at: materials no object uses, Whitted's keys with the
    local integrator, the description and the source."""
    used = {o.material for o in scene.objects}
    materials = {}
    for name, m in scene.materials.items():
        if name not in used:
            continue
        if scene.render.integrator == "local":
            m = dataclasses.replace(m, kr=(0.0, 0.0, 0.0), kt=(0.0, 0.0, 0.0), ior=1.0, fresnel=False)
        materials[name] = m
    return dataclasses.replace(scene, materials=materials, description="", source="")


def _why_ignored(param: Param, scene: Any) -> str:
    path = param.path
    if len(path) > 1 and path[0] == "materials" and path[1] not in scene.materials:
        return f"no object uses material {path[1]!r}"
    if len(path) > 2 and path[0] == "materials" and path[2] in ("kr", "kt", "ior", "fresnel"):
        return ("the local integrator traces no reflected or refracted rays; set "
                'render.integrator = "whitted" to see them')
    return "the scene parser makes the same scene of each of its values"


def _same(a: Any, b: Any) -> bool:
    """Equal parsed scenes (dataclasses, tuples, dicts and numpy arrays), field by field."""
    if type(a) is not type(b):
        return False
    if isinstance(a, np.ndarray):
        return a.shape == b.shape and bool(np.array_equal(a, b))
    if dataclasses.is_dataclass(a):
        return all(_same(getattr(a, f.name), getattr(b, f.name)) for f in dataclasses.fields(a))
    if isinstance(a, Mapping):
        return a.keys() == b.keys() and all(_same(a[k], b[k]) for k in a)
    if isinstance(a, list | tuple):
        return len(a) == len(b) and all(_same(x, y) for x, y in zip(a, b, strict=True))
    return bool(a == b)


def canonical_json(value: Any) -> str:
    """JSON with sorted keys and no spaces: equal data, equal text."""
    return json.dumps(value, sort_keys=True, separators=(",", ":"), ensure_ascii=False, allow_nan=False,
                      default=str)


def cell_key(cell: Cell, renderer: str, source: str, encoding: str, name: str,
             files: Mapping[str, str] | None = None) -> str:
    """The hash that names a cell's folder: 20 hex digits of a SHA-256.

    It covers everything that decides the cell's files: the cell's scene data
    (canonical JSON, its file names absolute: :func:`absolute_files`), the
    contents of every file the scene names (``files``, :func:`file_digests`;
    found from ``cell.data`` and ``source`` when not given), the renderer,
    phongref's version, the PNG encoding, and the name whose thresholds judge
    a comparison.
    """
    from phongref import __version__

    if files is None:
        files = file_digests(absolute_files(cell.data, source)[1])
    payload = {"scene": cell.data, "renderer": renderer, "phongref": __version__, "files": dict(files),
               "encoding": encoding, "thresholds": name if renderer == "both" else None}
    return hashlib.sha256(canonical_json(payload).encode("utf-8")).hexdigest()[:20]
