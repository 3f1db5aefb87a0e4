"""The full grid of a sweep: one cell per combination of the parameters' values.

The first parameter runs along a grid's columns, the second along its rows;
each combination of the values of any further parameters is a grid of its
own (a *panel*). Cells are listed panel by panel, row by row, so the first
parameter varies fastest.

A cell is identified by a hash of everything that decides its files (see
:func:`cell_key`), so a rerun finds what is already rendered whatever order
or grid it comes in.
"""

from __future__ import annotations

import copy
import hashlib
import itertools
import json
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from phongref.errors import PhongrefError, SceneError
from phongref.sweep.params import Number, Param, ParamError, apply, check_overlaps, format_value, resolve

__all__ = ["Cell", "MAX_CELLS", "build_grid", "validate_cells", "cell_key", "canonical_json", "RENDERERS"]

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


def build_grid(base: dict[str, Any], params: list[Param]) -> tuple[list[Param], list[Cell]]:
    """Every cell of the grid of ``params`` over the scene data ``base``.

    Returns the parameters as resolved against ``base`` (integer keys take
    integers, whole arrays their length) and the cells, first parameter
    fastest.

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
    params = [resolve(p, base) for p in params]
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


def validate_cells(cells: list[Cell], params: list[Param], source: str, min_side: int = 1) -> None:
    """Parse every cell's scene, so that no value the parser rejects is found only by a worker.

    ``min_side``: the smallest width and height a cell's image may have (a
    comparison needs 3×3 pixels).

    Raises
    ------
    ParamError
        Naming the ``--param`` whose value the parser rejected (or the first
        one, where the problem lies elsewhere), the cell and the problem.
    """
    from phongref.scene import parse_scene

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


def canonical_json(value: Any) -> str:
    """JSON with sorted keys and no spaces: equal data, equal text."""
    return json.dumps(value, sort_keys=True, separators=(",", ":"), ensure_ascii=False, allow_nan=False,
                      default=str)


def cell_key(cell: Cell, renderer: str, source: str, encoding: str, name: str) -> str:
    """The hash that names a cell's folder: 20 hex digits of a SHA-256.

    It covers everything that decides the cell's files: the cell's scene data
    (canonical JSON), the renderer, phongref's version, the folder that file
    names in the scene (meshes, textures) are relative to, the PNG encoding, and
    the name whose thresholds judge a comparison.
    """
    from phongref import __version__

    base = str(Path(source).resolve().parent) if not source.startswith("<") else source
    payload = {"scene": cell.data, "renderer": renderer, "phongref": __version__, "files": base,
               "encoding": encoding, "thresholds": name if renderer == "both" else None}
    return hashlib.sha256(canonical_json(payload).encode("utf-8")).hexdigest()[:20]
