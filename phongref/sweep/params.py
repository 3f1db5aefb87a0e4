"""``--param KEY=VALUES``: a numeric key of a scene by its dotted TOML path, and the values it takes.

Keys follow the scene file's own structure: ``render.width``, ``materials.m.kd``,
``lights[0].intensity``, ``objects[1].transform[0].angle``; a segment holding a
dot is quoted (``materials."my.mat".kd``). ``[i]`` indexes an array: an array
of tables (``lights[0]``) or one component of a colour or a point
(``materials.m.Od[1]``). A key naming a whole array of numbers takes a scalar
that sets every component (``materials.m.Od=0.5`` is the grey (0.5, 0.5, 0.5)).
A colour or vector the scene leaves out is swept from the parser's default: with
no ``Od``, ``materials.m.Od[0]=0.2`` is (0.2, 1, 1).

Values are ``start:stop:count`` (inclusive, evenly spaced, as ``numpy.linspace``)
or a comma list (``3,5,10,27,200``). Range values are rounded to 12 significant
digits, so ``0.1:1:10`` gives 0.1, 0.2, … as typed, not 0.30000000000000004:
what a cell's label shows is what its scene holds.
"""

from __future__ import annotations

import math
import re
from collections.abc import Callable
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from phongref.errors import PhongrefError

__all__ = ["Param", "ParamError", "parse_key", "parse_values", "parse_param", "resolve", "apply",
           "format_value", "check_overlaps", "MAX_VALUES"]

#: Most values one parameter takes (a grid is also capped as a whole: phongref.sweep.grid).
MAX_VALUES = 1000

Step = str | int  # a table key or an array index
Number = int | float


class ParamError(PhongrefError):
    """A ``--param`` that cannot be used: the message names it and the problem."""

    def __init__(self, spec: str, problem: str) -> None:
        self.spec = spec
        self.problem = problem
        super().__init__(f"--param {spec}: {problem}")


@dataclass(frozen=True)
class Param:
    """One swept key and its values.

    Attributes
    ----------
    key
        The key as written canonically (``lights[0].intensity``), used in labels.
    path
        Its steps: table keys (str) and array indices (int).
    values
        The values, in the order given; int where the scene holds an integer there.
    spec
        The ``--param`` text (``KEY=VALUES``), for messages.
    whole_array
        Set by :func:`resolve`: the key names an array of numbers, and each value
        sets every component.
    default
        Set by :func:`resolve` for a component of an array the scene leaves at its
        default (``materials.m.Od[0]`` with no ``Od``): the parser's default
        value, which :func:`apply` writes into the scene before the component.
    """

    key: str
    path: tuple[Step, ...]
    values: tuple[Number, ...]
    spec: str
    whole_array: int = 0  # the array's length, 0 for a scalar key
    default: tuple[Number, ...] | None = None

    @classmethod
    def of(cls, key: str, values: list[Number] | tuple[Number, ...]) -> Param:
        """A parameter from a key and values given in code (no text to parse)."""
        path = parse_key(key, key)
        return cls(_key_text(path), path, tuple(values), f"{key}={','.join(map(format_value, values))}")

    def label(self, value: Number) -> str:
        """``key=value`` as a cell's label shows it."""
        return f"{self.key}={format_value(value)}"


_BARE = re.compile(r"[A-Za-z0-9_-]+")
_QUOTED = re.compile(r'"([^"\\\n]*)"')
_INDEX = re.compile(r"\[(\d+)\]")


def parse_key(key: str, spec: str) -> tuple[Step, ...]:
    """``materials.m.Od[1]`` → ``("materials", "m", "Od", 1)``.

    Raises
    ------
    ParamError
        For anything but segments (bare or double-quoted) joined by dots, each
        followed by any number of ``[i]``.
    """
    steps: list[Step] = []
    pos = 0
    expect_segment = True
    while pos < len(key):
        if expect_segment:
            m = _BARE.match(key, pos) or _QUOTED.match(key, pos)
            if m is None:
                what = f"at {key[pos:]!r}" if pos else "at its start"
                raise ParamError(spec, f"malformed key {key!r} {what}: expected a name such as "
                                 "materials.m.kd, lights[0].intensity or materials.m.Od[1]")
            steps.append(m.group(1) if m.re is _QUOTED else m.group(0))
            pos = m.end()
            expect_segment = False
            continue
        m = _INDEX.match(key, pos)
        if m is not None:
            steps.append(int(m.group(1)))
            pos = m.end()
        elif key[pos] == "." and pos + 1 < len(key):
            pos += 1
            expect_segment = True
        else:
            raise ParamError(spec, f"malformed key {key!r} at {key[pos:]!r}: segments are joined by '.', "
                             "array indices written [i] (e.g. lights[0].intensity[1])")
    if not steps:
        raise ParamError(spec, "no key before '=' (e.g. materials.m.kd=0.1:1:10)")
    return tuple(steps)


def _key_text(path: tuple[Step, ...]) -> str:
    out = ""
    for step in path:
        if isinstance(step, int):
            out += f"[{step}]"
        else:
            name = step if _BARE.fullmatch(step) else f'"{step}"'
            out += f".{name}" if out else name
    return out


def _number(text: str, spec: str, what: str) -> Number:
    t = text.strip()
    if not t:
        raise ParamError(spec, f"an empty {what} (values are START:STOP:COUNT or a comma list)")
    if "_" in t or not t.isascii():  # Python reads 1_0 as 10 and "١" as 1: a typo, not a number
        raise ParamError(spec, f"{what} {t!r} is not a number")
    try:
        value: Number = int(t) if re.fullmatch(r"[+-]?\d+", t) else float(t)
    except ValueError:
        raise ParamError(spec, f"{what} {t!r} is not a number") from None
    if isinstance(value, float) and not math.isfinite(value):
        raise ParamError(spec, f"{what} {t!r} is not a finite number")
    if isinstance(value, int) and abs(value) > 2**53:
        raise ParamError(spec, f"{what} {t!r} is too large")
    return value


def parse_values(text: str, spec: str) -> tuple[Number, ...]:
    """``start:stop:count`` (inclusive) or ``a,b,c`` → the values.

    Raises
    ------
    ParamError
        For a malformed spec, a count that is not an integer in 2..MAX_VALUES, or a
        value given twice.
    """
    if ":" in text:
        parts = text.split(":")
        if len(parts) != 3:
            raise ParamError(spec, f"a range is START:STOP:COUNT, got {text!r}")
        start, stop = (_number(p, spec, w) for p, w in zip(parts[:2], ("start", "stop"), strict=True))
        count = _number(parts[2], spec, "count")
        if not isinstance(count, int) or not 2 <= count <= MAX_VALUES:
            raise ParamError(spec, f"the count of a range must be an integer in 2..{MAX_VALUES}, got "
                             f"{parts[2].strip()!r} (for one value, give it alone)")
        if start == stop:
            raise ParamError(spec, f"a range from {format_value(start)} to itself gives one value "
                             f"{count} times")
        values: tuple[Number, ...] = tuple(float(f"{v:.12g}") for v in np.linspace(start, stop, count))
    else:
        values = tuple(_number(p, spec, "value") for p in text.split(","))
        if len(values) > MAX_VALUES:
            raise ParamError(spec, f"{len(values)} values, more than {MAX_VALUES}")
    seen: set[float] = set()
    for v in values:
        if float(v) in seen:
            raise ParamError(spec, f"the value {format_value(v)} appears twice (two cells would be one "
                             "scene)")
        seen.add(float(v))
    return values


def parse_param(text: str) -> Param:
    """``KEY=VALUES`` → a :class:`Param` (not yet checked against a scene: :func:`resolve`)."""
    key, sep, values = text.partition("=")
    if not sep:
        raise ParamError(text, "expected KEY=VALUES, e.g. materials.m.kd=0.1:1.0:10 or materials.m.n=3,5,27")
    path = parse_key(key.strip(), text)
    return Param(_key_text(path), path, parse_values(values, text), text)


def _describe(value: Any) -> str:
    if isinstance(value, bool):
        return f"a boolean ({str(value).lower()})"
    if isinstance(value, str):
        return f"a string ({value!r})" if len(value) <= 40 else "a string"
    if isinstance(value, dict):
        return "a table" + (" (a texture?)" if {"checkerboard", "bitmap"} & set(value) else "")
    if isinstance(value, list):
        return f"an array of {len(value)} entries"
    return type(value).__name__


def _is_number(value: Any) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool)


#: ``default_of(path)``: the value the scene parser gives a key the scene leaves out (a number, or
#: a tuple of numbers for a colour or a point), None where it is not known.
DefaultOf = Callable[[tuple[Step, ...]], Any]


def resolve(param: Param, data: dict, default_of: DefaultOf | None = None) -> Param:
    """Check ``param`` against a scene's data; return it with integer or whole-array values settled.

    The last table key may be absent (a field left at its default, such as a
    material's ``ks``): the scene parser then judges the value. So may an array
    whose component is swept (``materials.m.Od[0]`` with no ``Od``), where
    ``default_of`` knows the parser's default for it: the other components
    keep their default values. Every other step must exist.

    Raises
    ------
    ParamError
        Naming the first step that does not exist, or a key that does not hold a
        number (or an array of numbers), or a non-integral value for an integer key.
    """
    param = replace(param, whole_array=0, default=None)
    node: Any = data
    for i, step in enumerate(param.path):
        here = _key_text(param.path[:i]) or "the scene"
        last = i == len(param.path) - 1
        if isinstance(step, int):
            if not isinstance(node, list):
                raise ParamError(param.spec, f"{here} is {_describe(node)}, not an array: [{step}] indexes "
                                 "nothing")
            if step >= len(node):
                raise ParamError(param.spec, f"{here} has {len(node)} entr{'y' if len(node) == 1 else 'ies'} "
                                 f"(indices 0..{len(node) - 1}), no [{step}]")
            node = node[step]
            continue
        if isinstance(node, list):
            if step.isdigit():  # lights.0.intensity
                fixed = _key_text((*param.path[:i], int(step), *param.path[i + 1:]))
                raise ParamError(param.spec, f"{here} is an array: index it with [i], not .{step} "
                                 f"(write {fixed})")
            fixed = _key_text((*param.path[:i], 0, *param.path[i:]))
            raise ParamError(param.spec, f"{here} is an array: index it with [i] before .{step} "
                             f"(e.g. {fixed})")
        if not isinstance(node, dict):
            raise ParamError(param.spec, f"{here} is {_describe(node)}, it has no key {step!r}")
        if step not in node:
            whole = _key_text(param.path[:i + 1])
            default = default_of(param.path[:i + 1]) if default_of is not None else None
            array = _is_array(default)
            if last:
                if array:  # a whole colour left at its default: each value sets every component
                    return replace(param, values=tuple(float(v) for v in param.values),
                                   whole_array=len(default))
                return _settle(param, None)
            if array and i == len(param.path) - 2 and isinstance(param.path[-1], int):
                k = param.path[-1]
                if k >= len(default):
                    raise ParamError(param.spec, f"{whole} has {len(default)} components (indices "
                                     f"0..{len(default) - 1}), no [{k}]")
                return replace(param, values=tuple(float(v) for v in param.values), default=tuple(default))
            known = ", ".join(sorted(map(str, node))) or "nothing"
            hint = ""
            if _is_number(default) and isinstance(param.path[i + 1], int):
                hint = f"; it is a number (default {format_value(default)}), not an array: sweep {whole}=..."
            raise ParamError(param.spec, f"{whole} is not in the scene ({here} holds {known}){hint}")
        node = node[step]
    return _settle(param, node)


def _is_array(value: Any) -> bool:
    return isinstance(value, list | tuple) and bool(value) and all(_is_number(v) for v in value)


def _settle(param: Param, current: Any) -> Param:
    """Integer values for integer keys; the array length for a whole-array key."""
    if current is None:  # absent: whole numbers as integers (the parser wants them for spp, width, …)
        return replace(param, values=tuple(int(v) if float(v).is_integer() else v for v in param.values))
    if _is_array(current):
        return replace(param, values=tuple(float(v) for v in param.values), whole_array=len(current))
    if not _is_number(current):
        raise ParamError(param.spec, f"{param.key} is {_describe(current)}, not a number")
    if isinstance(current, int):
        bad = [v for v in param.values if not float(v).is_integer()]
        if bad:
            raise ParamError(param.spec, f"{param.key} holds an integer; the value {format_value(bad[0])} "
                             "is not a whole number")
        return replace(param, values=tuple(int(v) for v in param.values))
    return replace(param, values=tuple(float(v) for v in param.values))


def apply(data: Any, param: Param, value: Number) -> None:
    """Set ``param`` to ``value`` in ``data`` (a copy the caller owns), in place.

    A component of an array the scene leaves out first puts the parser's
    default array there (:attr:`Param.default`).
    """
    node = data
    for step in param.path[:-1]:
        if param.default is not None and isinstance(node, dict) and step not in node:
            node[step] = list(param.default)
        node = node[step]
    node[param.path[-1]] = [value] * param.whole_array if param.whole_array else value


def format_value(value: Number, digits: int = 12) -> str:
    """A value as labels show it: integers as such, floats in up to ``digits`` significant digits.

    Cell labels use 12 (all a range value holds); axes 6, which is enough to tell values apart.
    """
    if isinstance(value, int) and not isinstance(value, bool):
        return str(value)
    return f"{value:.{digits}g}"


def check_overlaps(params: list[Param]) -> None:
    """Refuse a key given twice, or a key inside another (``Od`` and ``Od[1]``)."""
    for i, a in enumerate(params):
        for b in params[:i]:
            if a.path == b.path:
                raise ParamError(a.spec, f"{a.key} is already swept by --param {b.spec}")
            shorter, longer = sorted((a, b), key=lambda p: len(p.path))
            if longer.path[:len(shorter.path)] == shorter.path:
                raise ParamError(a.spec, f"{longer.key} lies inside {shorter.key}, which --param "
                                 f"{(b if b is shorter else a).spec} sweeps as well")
