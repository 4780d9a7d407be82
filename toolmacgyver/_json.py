"""Values to JSON: the one serialiser of the build's attempt log, its summary and the sweep's records.

JSON has no infinity, no NaN, no arrays and no dataclasses; the logs hold all of them (an e_att of ∞, a
measured NaN, a contact point as a numpy array, a value type). :func:`jsonable` turns them into plain JSON
values, :func:`dumps` writes them, and :func:`dumps_line` appends one line to a ``.jsonl`` log and flushes it,
so a run stopped half way keeps every line it finished.

Pure Python and numpy: the planner uses it too.
"""

from __future__ import annotations

import dataclasses
import enum
import json
import math
from collections.abc import Mapping
from pathlib import PurePath
from typing import IO, Any

import numpy as np


def json_float(value: float, *, nan: Any = "nan") -> float | str | Any:
    """``value`` as a float, its infinities as ``"inf"`` / ``"-inf"`` and NaN as ``nan``.

    Parameters
    ----------
    value : float
        Any real number (a Python or numpy float or int).
    nan : any
        What NaN becomes: ``"nan"`` (the build's logs) or, e.g., ``None`` (the planner's ranking output).
    """
    value = float(value)
    if math.isfinite(value):
        return value
    if math.isnan(value):
        return nan
    return "inf" if value > 0 else "-inf"


def jsonable(value: Any) -> Any:
    """``value`` as plain JSON values, recursively.

    Mappings become dicts with ``str`` keys; lists and tuples, lists; numpy arrays, nested lists; numpy
    scalars, Python scalars; floats go through :func:`json_float`; paths become strings, enums their value; a
    dataclass its ``to_dict()`` when it has one, else a dict of its fields. Anything else is returned as it
    is (str, int, bool, None).
    """
    if isinstance(value, enum.Enum):
        return jsonable(value.value)
    if isinstance(value, Mapping):
        return {str(k): jsonable(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [jsonable(v) for v in value]
    if isinstance(value, np.ndarray):
        return jsonable(value.tolist())
    if isinstance(value, np.generic):
        return jsonable(value.item())
    if isinstance(value, float):
        return json_float(value)
    if isinstance(value, PurePath):
        return str(value)
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        to_dict = getattr(value, "to_dict", None)
        if callable(to_dict):
            return jsonable(to_dict())
        return {f.name: jsonable(getattr(value, f.name)) for f in dataclasses.fields(value)}
    return value


def dumps(value: Any, *, indent: int | None = None) -> str:
    """``json.dumps`` of :func:`jsonable` ``(value)``: valid JSON whatever numbers it holds."""
    return json.dumps(jsonable(value), indent=indent, allow_nan=False)


def dumps_line(stream: IO[str], value: Any) -> None:
    """Append ``value`` to a JSON-lines ``stream`` as one line (:func:`dumps`, then ``"\\n"``) and flush it."""
    stream.write(dumps(value) + "\n")
    stream.flush()
