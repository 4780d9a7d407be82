"""The scenario error and the field checks every spec dataclass uses.

A check takes the value, the field path relative to the dataclass being built (``"size"``,
``"magnets[0].axis"``) and the admissible range; it returns the coerced value (floats, tuples) or raises
:class:`ScenarioError`. The loader prefixes the path with where the dataclass sits in the file
(``parts[2].magnets[0].polarity``) and adds the file and line, so one error message tells the user where to
look and what would be valid. The number tests and bounds are the API checks' (:mod:`toolmacgyver._checks`);
the errors here add the file, line and field path.
"""

from __future__ import annotations

import difflib
import math
import re
from collections.abc import Iterable, Mapping, Sequence
from contextlib import contextmanager
from pathlib import Path
from types import MappingProxyType
from typing import Any

from .._checks import bounds_text, in_bounds, is_integer, is_number
from ..errors import InputError

__all__ = ["ScenarioError"]


class ScenarioError(InputError):
    """An invalid scenario spec: names the file, the line (when known), the field path and what is allowed.

    Attributes
    ----------
    problem : str
        What is wrong, e.g. ``"got 'X'"``.
    path : str
        The field path, e.g. ``"parts[2].magnets[0].polarity"`` (indices count from 0); ``""`` for the file.
    allowed : str or None
        What would be valid, e.g. ``"'N' or 'S'"``.
    file : str or None
        The spec file (or ``"<dict>"``), when known.
    line : int or None
        The 1-based line in the file, when known.
    """

    def __init__(
        self,
        problem: str,
        *,
        path: str = "",
        allowed: str | None = None,
        file: str | Path | None = None,
        line: int | None = None,
    ) -> None:
        self.problem = problem
        self.path = path
        self.allowed = allowed
        self.file = None if file is None else str(file)
        self.line = line
        super().__init__(self._message())

    def _message(self) -> str:
        where = ""
        if self.file is not None:
            where = self.file if self.line is None else f"{self.file}:{self.line}"
        head = ": ".join(part for part in (where, self.path) if part)
        text = f"{head}: {self.problem}" if head else self.problem
        return f"{text}; allowed: {self.allowed}" if self.allowed else text

    def within(self, prefix: str) -> ScenarioError:
        """The same error with ``prefix`` put in front of its field path."""
        return ScenarioError(
            self.problem,
            path=join_path(prefix, self.path),
            allowed=self.allowed,
            file=self.file,
            line=self.line,
        )

    def located(self, file: str | Path, line: int | None = None) -> ScenarioError:
        """The same error with its file (and line, if not known yet) set."""
        return ScenarioError(
            self.problem,
            path=self.path,
            allowed=self.allowed,
            file=file,
            line=self.line if self.line is not None else line,
        )


def set_field(obj: Any, name: str, value: Any) -> None:
    """Set a field of a frozen dataclass from its ``__post_init__`` (after coercing it)."""
    object.__setattr__(obj, name, value)


def join_path(prefix: str, path: str) -> str:
    """``join_path("parts[1]", "magnets[0].axis") == "parts[1].magnets[0].axis"``."""
    if not prefix:
        return path
    if not path:
        return prefix
    return prefix + path if path.startswith("[") else f"{prefix}.{path}"


@contextmanager
def within(prefix: str):
    """Prefix the field path of any :class:`ScenarioError` raised in the block."""
    try:
        yield
    except ScenarioError as error:
        raise error.within(prefix) from None


def _describe(value: Any) -> str:
    return f"{value!r} ({type(value).__name__})"


def suggestion(word: str, choices: Iterable[str]) -> str:
    """``" (did you mean 'density'?)"`` for a close match among ``choices``, else ``""``."""
    close = difflib.get_close_matches(word, list(choices), n=1, cutoff=0.6)
    return f" (did you mean {close[0]!r}?)" if close else ""


def real(
    value: Any,
    path: str,
    *,
    gt: float | None = None,
    ge: float | None = None,
    lt: float | None = None,
    le: float | None = None,
) -> float:
    """A finite number (int or float, not bool) within the given bounds, as float."""
    bounds = bounds_text(gt=gt, ge=ge, lt=lt, le=le)
    allowed = f"a number {bounds}".strip()
    if not is_number(value):
        raise ScenarioError(f"expected a number, got {_describe(value)}", path=path, allowed=allowed)
    x = float(value)
    if not math.isfinite(x) or not in_bounds(x, gt=gt, ge=ge, lt=lt, le=le):
        raise ScenarioError(f"got {x:g}", path=path, allowed=allowed)
    return x


def integer(value: Any, path: str, *, ge: int | None = None, le: int | None = None) -> int:
    """An integer (not bool) within the given bounds."""
    allowed = f"an integer {bounds_text(ge=ge, le=le)}".strip()
    if not is_integer(value):
        raise ScenarioError(f"expected an integer, got {_describe(value)}", path=path, allowed=allowed)
    if not in_bounds(value, ge=ge, le=le):
        raise ScenarioError(f"got {value}", path=path, allowed=allowed)
    return int(value)


def text(value: Any, path: str, *, pattern: str | None = None, allowed: str | None = None) -> str:
    """A string, matching ``pattern`` (a full match) if given."""
    if not isinstance(value, str):
        raise ScenarioError(
            f"expected a string, got {_describe(value)}", path=path, allowed=allowed or "a string"
        )
    if pattern is not None and re.fullmatch(pattern, value) is None:
        raise ScenarioError(f"got {value!r}", path=path, allowed=allowed or f"a string matching {pattern}")
    return value


def literal(value: Any, path: str, choices: Sequence[str]) -> str:
    """One of ``choices``; a near miss gets a suggestion."""
    allowed = ", ".join(repr(c) for c in choices)
    if not isinstance(value, str):
        raise ScenarioError(f"expected a string, got {_describe(value)}", path=path, allowed=allowed)
    if value not in choices:
        raise ScenarioError(f"got {value!r}{suggestion(value, choices)}", path=path, allowed=allowed)
    return value


def vector(
    value: Any,
    path: str,
    n: int,
    *,
    gt: float | None = None,
    ge: float | None = None,
    lt: float | None = None,
    le: float | None = None,
) -> tuple[float, ...]:
    """A list of ``n`` finite numbers, each within the given bounds, as a tuple of floats."""
    bounds = bounds_text(gt=gt, ge=ge, lt=lt, le=le)
    allowed = f"a list of {n} numbers" + (f", each {bounds}" if bounds else "")
    if (
        isinstance(value, str | bytes | Mapping)
        or not hasattr(value, "__len__")
        or not hasattr(value, "__iter__")
    ):
        raise ScenarioError(f"expected a list, got {_describe(value)}", path=path, allowed=allowed)
    if len(value) != n:
        raise ScenarioError(f"got {len(value)} values: {list(value)!r}", path=path, allowed=allowed)
    out = []
    for i, item in enumerate(value):
        if not is_number(item):
            raise ScenarioError(f"item {i} is {_describe(item)}", path=path, allowed=allowed)
        x = float(item)
        if not math.isfinite(x) or not in_bounds(x, gt=gt, ge=ge, lt=lt, le=le):
            raise ScenarioError(f"item {i} is {x:g}", path=path, allowed=allowed)
        out.append(x)
    return tuple(out)


def interval(value: Any, path: str) -> tuple[float, float]:
    """A ``[min, max]`` pair of numbers with ``min <= max``."""
    low, high = vector(value, path, 2)
    if low > high:
        raise ScenarioError(f"min {low:g} > max {high:g}", path=path, allowed="[min, max] with min <= max")
    return low, high


def table(value: Any, path: str) -> Mapping[str, Any]:
    """A TOML table (a mapping with string keys)."""
    if not isinstance(value, Mapping):
        raise ScenarioError(f"expected a table, got {_describe(value)}", path=path, allowed="a TOML table")
    return value


def array_of_tables(value: Any, path: str) -> list[Mapping[str, Any]]:
    """A TOML array of tables (``[[name]]`` sections or a list of inline tables)."""
    if not isinstance(value, list | tuple) or not all(isinstance(item, Mapping) for item in value):
        raise ScenarioError(
            f"expected an array of tables, got {_describe(value)}",
            path=path,
            allowed="[[...]] sections or a list of inline tables",
        )
    return list(value)


def check_keys(
    data: Mapping[str, Any], path: str, *, required: Sequence[str], optional: Sequence[str]
) -> None:
    """Unknown keys (with a suggestion) and missing required keys are errors."""
    known = [*required, *optional]
    for key in data:
        if key not in known:
            raise ScenarioError(
                f"unknown field {key!r}{suggestion(key, known)}",
                path=join_path(path, key),
                allowed=", ".join(known),
            )
    missing = [key for key in required if key not in data]
    if missing:
        raise ScenarioError(
            f"missing required field {missing[0]!r}", path=path, allowed="required: " + ", ".join(required)
        )


def freeze(value: Any, path: str) -> Any:
    """TOML values made immutable: tables -> read-only mappings, arrays -> tuples."""
    if isinstance(value, Mapping):
        out = {}
        for key, item in value.items():
            text(key, path, allowed="string keys")
            out[key] = freeze(item, join_path(path, key))
        return MappingProxyType(out)
    if isinstance(value, list | tuple):
        return tuple(freeze(item, f"{path}[{i}]") for i, item in enumerate(value))
    if isinstance(value, str | bool | int | float):
        return value
    raise ScenarioError(
        f"got {type(value).__name__}", path=path, allowed="strings, numbers, booleans, arrays and tables"
    )


def thaw(value: Any) -> Any:
    """:func:`freeze` undone: read-only mappings -> dicts, tuples -> lists (TOML/JSON-ready)."""
    if isinstance(value, Mapping):
        return {key: thaw(item) for key, item in value.items()}
    if isinstance(value, tuple):
        return [thaw(item) for item in value]
    return value
