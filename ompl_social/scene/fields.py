"""Located YAML: a loader that records lines, and typed field access with located errors.

:func:`read_yaml` parses a file into mappings and lists that remember the 1-based line of
each key and item; the ``as_*`` readers check one field and raise a
:class:`~ompl_social.errors.ScenarioError` naming the source, the line, the field's dotted
path and what is accepted. The scenario schema (:mod:`ompl_social.scene.loader`) is built
on these; they also accept plain dicts and lists, whose lines are unknown.

Examples
--------
>>> ctx = Ctx("lab.yaml")
>>> as_number(ctx, {"r": 0.5}, "r", "robot.radius", positive=True)
0.5
>>> as_number(ctx, {"r": -1}, "r", "robot.radius", positive=True)
Traceback (most recent call last):
...
ompl_social.errors.ScenarioError: lab.yaml: robot.radius: expected a number > 0, got -1
"""

from __future__ import annotations

import math
import re
import reprlib
from pathlib import Path
from typing import Any

import yaml

from ompl_social.errors import ScenarioError
from ompl_social.inputs import read_text

__all__ = ["Ctx", "read_yaml", "line_of", "as_mapping", "as_list", "as_number", "as_angle",
           "as_pair", "quote", "MAX_EXPANDED", "MAX_YAML_BYTES",
           "MAX_MAGNITUDE"]


class _Map(dict[Any, Any]):
    """A YAML mapping that remembers its own line and the line of each key (1-based)."""

    line: int = 0
    lines: dict[Any, int]


class _Seq(list[Any]):
    """A YAML sequence that remembers its own line and the line of each item (1-based)."""

    line: int = 0
    lines: list[int]


#: Most values a document may expand to through anchors and aliases (a "billion laughs"
#: document expands exponentially); a scenario has a few thousand.
MAX_EXPANDED = 1_000_000
#: Largest magnitude of any number of a scenario: far beyond any map (200 m), time (30
#: years) or parameter, and small enough that squares and products stay finite.
MAX_MAGNITUDE = 1e9
#: Largest YAML file read (bytes): 4 MiB, parsed in a few seconds; a scenario is a few
#: kB, one of a thousand people about 60 kB (recorded crowds come in by ``crowd:``).
MAX_YAML_BYTES = 4 * 2**20

_QUOTE = reprlib.Repr()
_QUOTE.maxstring = _QUOTE.maxother = _QUOTE.maxlong = 60
_QUOTE.maxlist = _QUOTE.maxdict = 6
_QUOTE.maxlevel = 3


def quote(value: Any) -> str:
    """A short ``repr`` of ``value`` for messages (never the whole of a huge value).

    Examples
    --------
    >>> q = quote(10 ** 400)
    >>> q[:6], "..." in q, len(q) <= 60
    ('100000', True, True)
    """
    return _QUOTE.repr(value)


#: libyaml's parser when PyYAML has it: 6x faster, and it refuses nesting deeper than 1000
#: levels itself; the pure-Python parser otherwise (its recursion limit is caught).
_BASE = getattr(yaml, "CSafeLoader", yaml.SafeLoader)


class _LineLoader(_BASE):  # type: ignore[misc, valid-type]  # PyYAML ships no type stubs
    """``yaml.SafeLoader`` (libyaml's when available) building :class:`_Map` and
    :class:`_Seq` for mappings and lists, refusing documents that expand to more than
    :data:`MAX_EXPANDED` values and integers too long to convert."""

    def __init__(self, stream: str) -> None:
        super().__init__(stream)
        self.expanded: dict[int, int] = {}


def _expanded(loader: _LineLoader, node: Any, children: list[Any]) -> None:
    """Record how many values ``node`` expands to; refuse an alias bomb."""
    n = 1 + sum(loader.expanded.get(id(c), 1) for c in children)
    if n > MAX_EXPANDED:
        raise ScenarioError(f"the document expands to more than {MAX_EXPANDED} values "
                            "through anchors and aliases", line=node.start_mark.line + 1)
    loader.expanded[id(node)] = n


def _construct_map(loader: _LineLoader, node: yaml.MappingNode) -> _Map:
    out = _Map()
    out.line = node.start_mark.line + 1
    out.lines = {}
    for knode, vnode in node.value:
        key = loader.construct_object(knode, deep=True)
        if isinstance(key, (list, dict)):
            raise ScenarioError(f"a mapping key must be a name, got {_kind(key)}",
                                line=knode.start_mark.line + 1)
        if key in out:
            raise ScenarioError(
                f"duplicate key {key!r}", line=knode.start_mark.line + 1, field=str(key)
            )
        out[key] = loader.construct_object(vnode, deep=True)
        out.lines[key] = knode.start_mark.line + 1
    _expanded(loader, node, [v for pair in node.value for v in pair])
    return out


def _construct_seq(loader: _LineLoader, node: yaml.SequenceNode) -> _Seq:
    out = _Seq(loader.construct_object(v, deep=True) for v in node.value)
    out.line = node.start_mark.line + 1
    out.lines = [v.start_mark.line + 1 for v in node.value]
    _expanded(loader, node, list(node.value))
    return out


def _construct_int(loader: _LineLoader, node: yaml.ScalarNode) -> Any:
    """YAML 1.1 integers; one of thousands of digits (Python refuses to convert more than
    4300) is a located error, not a ValueError."""
    try:
        return yaml.SafeLoader.construct_yaml_int(loader, node)
    except ValueError:
        raise ScenarioError(f"a number of {len(node.value)} characters; expected a number of "
                            "reasonable size", line=node.start_mark.line + 1) from None


_LineLoader.add_constructor("tag:yaml.org,2002:int", _construct_int)
_LineLoader.add_constructor(yaml.resolver.BaseResolver.DEFAULT_MAPPING_TAG, _construct_map)
_LineLoader.add_constructor(yaml.resolver.BaseResolver.DEFAULT_SEQUENCE_TAG, _construct_seq)


def read_yaml(path: Path) -> Any:
    """Parse the YAML file at ``path``; every failure is a located :class:`ScenarioError`."""
    text = read_text(path, lambda why: ScenarioError(why, source=str(path)),
                     max_bytes=MAX_YAML_BYTES)
    try:
        return yaml.load(text, Loader=_LineLoader)  # a SafeLoader: builds no arbitrary objects
    except ScenarioError as exc:
        raise ScenarioError(exc.detail, source=str(path), field=exc.field, line=exc.line) from None
    except RecursionError:
        raise ScenarioError("not valid YAML: nested too deeply", source=str(path)) from None
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        line = mark.line + 1 if mark is not None else None
        problem = getattr(exc, "problem", None) or str(exc).splitlines()[0]
        raise ScenarioError(f"not valid YAML: {problem}", source=str(path), line=line) from None


class Ctx:
    """Error context: the source name and the angle unit of the document being read."""

    def __init__(self, source: str, angle_unit: str = "rad") -> None:
        self.source = source
        self.angle_unit = angle_unit

    def fail(self, msg: str, path: str, line: int | None) -> ScenarioError:
        """The error for field ``path`` (dotted; empty for the document) at ``line``."""
        return ScenarioError(msg, source=self.source, field=path or None, line=line)


def line_of(container: Any, key: Any) -> int | None:
    """Line of ``container[key]`` (of the container itself when the key has none)."""
    if isinstance(container, _Map):
        return container.lines.get(key, container.line)
    if isinstance(container, _Seq) and isinstance(key, int) and key < len(container.lines):
        return container.lines[key]
    line = getattr(container, "line", None)
    return line if isinstance(line, int) else None


def _kind(value: Any) -> str:
    """What a YAML value is, in the file's terms."""
    if isinstance(value, dict):
        return "a mapping"
    if isinstance(value, list):
        return "a list"
    if value is None:
        return "nothing"
    return quote(value)


def as_mapping(ctx: Ctx, value: Any, path: str, line: int | None,
               keys: dict[str, bool]) -> dict[Any, Any]:
    """Check ``value`` is a mapping whose keys are among ``keys`` (name -> required)."""
    if not isinstance(value, dict):
        raise ctx.fail(f"expected a mapping with keys {', '.join(keys)}, got {_kind(value)}",
                       path, line)
    unknown = [k for k in value if k not in keys]
    if unknown:
        k = unknown[0]
        raise ctx.fail(f"unknown key {k!r}; accepted: {', '.join(keys)}",
                       f"{path}.{k}" if path else str(k), line_of(value, k))
    missing = [k for k, req in keys.items() if req and k not in value]
    if missing:
        raise ctx.fail(f"missing required key {missing[0]!r}", path, line)
    return value


def as_list(ctx: Ctx, container: Any, key: Any, path: str) -> list[Any]:
    """``container[key]`` as a list."""
    value = container[key]
    if not isinstance(value, list):
        raise ctx.fail(f"expected a list, got {_kind(value)}", path, line_of(container, key))
    return value


_FLOAT = re.compile(r"^[-+]?(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?$")


def as_number(ctx: Ctx, container: Any, key: Any, path: str, *, positive: bool = False,
              nonneg: bool = False) -> float:
    """``container[key]`` as a finite float of magnitude <= :data:`MAX_MAGNITUDE` (> 0 with
    ``positive``, >= 0 with ``nonneg``)."""
    value = container[key]
    line = line_of(container, key)
    if isinstance(value, str) and _FLOAT.match(value.strip()):
        value = float(value)  # YAML 1.1 reads 1e-1 (no dot) as a string
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ctx.fail(f"expected a number, got {_kind(value)}", path, line)
    try:
        v = float(value)
    except OverflowError:
        v = math.inf
    if not math.isfinite(v):
        raise ctx.fail(f"expected a finite number, got {quote(value)}", path, line)
    if abs(v) > MAX_MAGNITUDE:
        raise ctx.fail(f"expected a number of magnitude at most {MAX_MAGNITUDE:g}, got "
                       f"{quote(value)}", path, line)
    if positive and v <= 0:
        raise ctx.fail(f"expected a number > 0, got {quote(value)}", path, line)
    if nonneg and v < 0:
        raise ctx.fail(f"expected a number >= 0, got {quote(value)}", path, line)
    return v


def as_angle(ctx: Ctx, container: Any, key: Any, path: str) -> float:
    """An angle in the document's ``angle_unit``, returned in radians."""
    v = as_number(ctx, container, key, path)
    return math.radians(v) if ctx.angle_unit == "deg" else v


def as_pair(ctx: Ctx, container: Any, key: Any, path: str) -> tuple[float, float]:
    """``container[key]`` as a list [x, y] of two numbers."""
    value = container[key]
    if not isinstance(value, list) or len(value) != 2:
        raise ctx.fail(f"expected a list [x, y] of two numbers, got {_kind(value)}", path,
                       line_of(container, key))
    return (as_number(ctx, value, 0, f"{path}[0]"), as_number(ctx, value, 1, f"{path}[1]"))
