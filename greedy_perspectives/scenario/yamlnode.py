"""The YAML layer of the scenario reader: a safe loader that refuses duplicate keys and deep
nesting, and :class:`_Node`, a mapping being read with its key path, whose typed getters raise one
:class:`~greedy_perspectives.errors.ScenarioError` naming the file, the key path and what was
expected (an unknown key gets a did-you-mean, :meth:`_Node.check`).

Rules, as :mod:`.reader` documents them for the format: booleans are never numbers; numbers must
be finite; an *integer* also accepts a float with no fractional part; values shown in messages
are cut to 60 characters without being expanded (:func:`_show`).
"""

from __future__ import annotations

import difflib
import math
import reprlib
from collections.abc import Mapping, Sequence
from typing import Any

import yaml

from ..errors import ScenarioError

__all__ = ["MAX_YAML_DEPTH"]


_MISSING = object()


def _type_name(v: Any) -> str:
    return type(v).__name__


_REPR = reprlib.Repr()
_REPR.maxlevel, _REPR.maxlist, _REPR.maxtuple, _REPR.maxdict = 3, 4, 4, 4
_REPR.maxstring, _REPR.maxother = 50, 50


def _show(v: Any) -> str:
    """``v`` for a message, at most 60 characters; never expands more than a few levels and items
    of it (``repr`` of an aliased YAML value, a "billion laughs", would take minutes and gigabytes)."""
    text = _REPR.repr(v)
    return text if len(text) <= 60 else text[:57] + "..."


MAX_YAML_DEPTH = 64  # levels of nested YAML collections: scenario files use 5; deeper would recurse in Python


class _UniqueKeyLoader(yaml.SafeLoader):
    """``yaml.SafeLoader`` that refuses a key given twice in one mapping (YAML keeps the last) and
    collections nested deeper than :data:`MAX_YAML_DEPTH` (stopped while composing, before the rest
    of the file is read)."""

    _depth = 0

    def compose_node(self, parent: Any, index: Any) -> Any:
        self._depth += 1
        try:
            if self._depth > MAX_YAML_DEPTH:
                mark = self.peek_event().start_mark
                raise yaml.composer.ComposerError(None, None, f"nested more than {MAX_YAML_DEPTH} levels deep "
                                                              f"(MAX_YAML_DEPTH)", mark)
            return super().compose_node(parent, index)
        finally:
            self._depth -= 1

    def construct_mapping(self, node: yaml.MappingNode, deep: bool = False) -> dict[Any, Any]:
        seen: dict[Any, int] = {}
        for key_node, _ in node.value:
            key = self.construct_object(key_node, deep=deep)
            try:
                first = seen.get(key)
            except TypeError:  # an unhashable key: SafeLoader's own error follows
                continue
            if first is not None:
                raise yaml.constructor.ConstructorError(
                    None, None, f"duplicate key {_show(key)} (first at line {first}; YAML would keep only "
                                f"the last)", key_node.start_mark)
            seen[key] = key_node.start_mark.line + 1
        return super().construct_mapping(node, deep=deep)


class _Node:
    """A mapping being read, with its key path for messages."""

    def __init__(self, data: Any, path: str, file: str):
        self.file = file
        self.path = path
        if not isinstance(data, Mapping):
            raise ScenarioError(file, path or "(top level)",
                                f"expected a mapping, got {_show(data)} ({_type_name(data)})")
        self.data = data

    def key(self, k: str) -> str:
        return f"{self.path}.{k}" if self.path else k

    def error(self, k: str, message: str) -> ScenarioError:
        return ScenarioError(self.file, self.key(k), message)

    def raw(self, k: str, default: Any = _MISSING, expected: str = "") -> Any:
        if k not in self.data or self.data[k] is None:
            if default is _MISSING:
                raise self.error(k, f"missing ({expected})" if expected else "missing")
            return default
        return self.data[k]

    def number(self, k: str, *, default: Any = _MISSING, minimum: float | None = None,
               positive: bool = False, integer: bool = False, maximum: float | None = None,
               why: str = "") -> Any:
        """The number at ``k``; ``maximum`` (with ``why``, the named limit and its reason) bounds it."""
        if default is not _MISSING and self.data.get(k) is None:
            return default
        v = self.raw(k, _MISSING, _expected(integer, minimum, positive))
        v = _check_number(v, self.file, self.key(k), integer=integer, minimum=minimum, positive=positive)
        if maximum is not None and v > maximum:
            raise self.error(k, f"must be <= {maximum:g} ({why}), got {v if isinstance(v, int) else f'{v:g}'}")
        return v

    def boolean(self, k: str, default: Any = _MISSING) -> bool:
        v = self.raw(k, default, "true or false")
        if not isinstance(v, bool):
            raise self.error(k, f"expected true or false, got {_show(v)} ({_type_name(v)})")
        return v

    def string(self, k: str, default: Any = _MISSING) -> str:
        v = self.raw(k, default, "a string")
        if not isinstance(v, str):
            raise self.error(k, f"expected a string, got {_show(v)} ({_type_name(v)})")
        return v

    def child(self, k: str, default: Any = _MISSING) -> _Node | None:
        v = self.raw(k, default, "a mapping")
        if v is None:
            return None
        return _Node(v, self.key(k), self.file)

    def section(self, k: str) -> _Node:
        """The required mapping ``k`` (missing: the error of :meth:`child`)."""
        node = self.child(k)
        assert node is not None  # child() without a default raises for a missing key
        return node

    def items(self, k: str, expected: str) -> list[Any]:
        v = self.raw(k, _MISSING, expected)
        if not isinstance(v, list):
            raise self.error(k, f"expected {expected}, got {_show(v)} ({_type_name(v)})")
        return v

    def check(self, allowed: Sequence[str]) -> None:
        """Reject keys not in ``allowed``, with a did-you-mean suggestion (before anything is read,
        so a misspelt required key is reported as misspelt, not as missing)."""
        for k in self.data:
            if k not in allowed:
                name = str(k)
                close = difflib.get_close_matches(name, list(allowed), n=1, cutoff=0.6)
                hint = f" (did you mean '{close[0]}'?)" if close else f" (expected one of: {', '.join(allowed)})"
                raise ScenarioError(self.file, self.key(name), f"unknown key{hint}")


def _expected(integer: bool, minimum: float | None, positive: bool) -> str:
    what = "an integer" if integer else "a number"
    if positive:
        return f"{what} > 0"
    if minimum is not None:
        return f"{what} >= {minimum:g}"
    return what


def _check_number(v: Any, file: str, key: str, *, integer: bool = False, minimum: float | None = None,
                  positive: bool = False) -> Any:
    expected = _expected(integer, minimum, positive)
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise ScenarioError(file, key, f"expected {expected}, got {_show(v)} ({_type_name(v)})")
    if isinstance(v, float) and not math.isfinite(v):
        raise ScenarioError(file, key, f"must be finite, got {v}")
    if integer:
        if isinstance(v, float):
            if not v.is_integer():
                raise ScenarioError(file, key, f"expected {expected}, got {v}")
            v = int(v)
    else:
        v = float(v)
    if positive and not v > 0:
        raise ScenarioError(file, key, f"must be > 0, got {v:g}")
    if minimum is not None and v < minimum:
        raise ScenarioError(file, key, f"must be >= {minimum:g}, got {v:g}")
    return v


def _number_list(v: Any, file: str, key: str, length: int, what: str) -> list[float]:
    if not isinstance(v, (list, tuple)) or len(v) != length:
        raise ScenarioError(file, key, f"expected {what} ({length} numbers), got {_show(v)}")
    return [_check_number(x, file, f"{key}[{i}]") for i, x in enumerate(v)]
