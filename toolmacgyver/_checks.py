"""The argument checks of toolmacgyver's API, in one place.

Validate at the boundary, then trust: each check coerces its argument once (an ``ArrayLike`` to a float64
array, a number to ``float`` or ``int``), checks its shape, finiteness and range, and returns the coerced
value, or raises :class:`~toolmacgyver.errors.InputError` whose message names the argument, says what would
be valid and shows what it got (``"Pose.position must be 3 finite numbers, got [0, 0]"``). Plain numpy: the
functional core (rotations, superquadrics, the planner) uses it without robosuite, MuJoCo or scipy.

- Arrays: :func:`array` (a given shape), :func:`vector` (``n`` numbers, any nesting), :func:`nonzero`,
  :func:`point` (3,) [m], :func:`direction` (a unit (3,)), :func:`points` (an (n, 3) cloud). The small ones
  come back as new arrays (a caller may freeze them); a cloud of points is returned uncopied when it is
  already float64.
- Numbers: :func:`positive`, :func:`non_negative` and :func:`at_least` take what ``float()`` / ``int()``
  take (option fields have always accepted ``"1e-3"``); :func:`integer` and the predicates :func:`is_number`
  and :func:`is_integer` are strict (no bool, no string).

The spec-file layer (:mod:`toolmacgyver.scenario._validate`) raises its own ``ScenarioError`` with the file,
line and field path, and builds on the predicates here (:func:`is_number`, :func:`is_integer`,
:func:`bounds_text`, :func:`in_bounds`).
"""

from __future__ import annotations

import math
import numbers
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from .errors import InputError

#: A vector shorter than this is zero: it gives no direction (and a quaternion no rotation).
ZERO_NORM = 1e-9

__all__ = [
    "ZERO_NORM",
    "array",
    "at_least",
    "bounds_text",
    "direction",
    "in_bounds",
    "integer",
    "is_integer",
    "is_number",
    "non_negative",
    "nonzero",
    "point",
    "points",
    "positive",
    "vector",
]


# -- predicates --------------------------------------------------------------------------------------------


def is_number(value: Any) -> bool:
    """Whether ``value`` is a real number: int, float or a numpy scalar of either; never a bool."""
    return isinstance(value, numbers.Real) and not isinstance(value, bool) and type(value).__name__ != "bool_"


def is_integer(value: Any) -> bool:
    """Whether ``value`` is an integer: int or a numpy integer; never a bool."""
    return (
        isinstance(value, numbers.Integral)
        and not isinstance(value, bool)
        and type(value).__name__ != "bool_"
    )


def bounds_text(
    *, gt: float | None = None, ge: float | None = None, lt: float | None = None, le: float | None = None
) -> str:
    """The bounds in words: ``bounds_text(ge=0, lt=1) == ">= 0 and < 1"`` (``""`` for none)."""
    lower = f"> {gt:g}" if gt is not None else f">= {ge:g}" if ge is not None else ""
    upper = f"< {lt:g}" if lt is not None else f"<= {le:g}" if le is not None else ""
    return " and ".join(bound for bound in (lower, upper) if bound)


def in_bounds(
    x: float,
    *,
    gt: float | None = None,
    ge: float | None = None,
    lt: float | None = None,
    le: float | None = None,
) -> bool:
    """Whether ``x`` satisfies every bound given."""
    return (
        (gt is None or x > gt)
        and (ge is None or x >= ge)
        and (lt is None or x < lt)
        and (le is None or x <= le)
    )


# -- numbers -----------------------------------------------------------------------------------------------


def _unit_text(unit: str) -> str:
    return f" [{unit}]" if unit else ""


def positive(value: Any, name: str, *, unit: str = "", finite: bool = False) -> float:
    """``float(value)``, which must be > 0 (and finite, with ``finite``); ``unit`` goes in the message.

    >>> positive(0.05, "dt", unit="s")
    0.05
    """
    try:
        number = float(value)
    except (TypeError, ValueError):
        raise InputError(f"{name} must be a number > 0{_unit_text(unit)}, got {value!r}") from None
    if not (number > 0 and (not finite or math.isfinite(number))):
        raise InputError(
            f"{name} must be {'finite and ' if finite else ''}> 0{_unit_text(unit)}, got {value!r}"
        )
    return number


def non_negative(value: Any, name: str, *, unit: str = "", finite: bool = False) -> float:
    """``float(value)``, which must be >= 0 (and finite, with ``finite``)."""
    try:
        number = float(value)
    except (TypeError, ValueError):
        raise InputError(f"{name} must be a number >= 0{_unit_text(unit)}, got {value!r}") from None
    if not (number >= 0 and (not finite or math.isfinite(number))):
        raise InputError(
            f"{name} must be {'finite and ' if finite else ''}>= 0{_unit_text(unit)}, got {value!r}"
        )
    return number


def at_least(value: Any, name: str, minimum: int) -> int:
    """``int(value)`` (as ``int`` takes it: a float is truncated), which must be >= ``minimum``."""
    try:
        number = int(value)
    except (TypeError, ValueError, OverflowError):
        raise InputError(f"{name} must be an integer >= {minimum}, got {value!r}") from None
    if number < minimum:
        raise InputError(f"{name} must be >= {minimum}, got {value!r}")
    return number


def integer(
    value: Any, name: str, *, ge: int | None = None, le: int | None = None, optional: bool = False
) -> int | None:
    """An integer (not a bool, not a float) within the bounds, as ``int``; with ``optional``, None passes."""
    if optional and value is None:
        return None
    if not is_integer(value) or not in_bounds(value, ge=ge, le=le):
        valid = " ".join(part for part in ("an integer", bounds_text(ge=ge, le=le)) if part)
        raise InputError(f"{name} must be {valid}{' or None' if optional else ''}, got {value!r}")
    return int(value)


# -- arrays ------------------------------------------------------------------------------------------------


def array(value: ArrayLike, name: str, shape: tuple[int, ...]) -> np.ndarray:
    """``value`` as a new finite float64 array of ``shape``; for a 1-d ``shape``, any array of that many
    entries is flattened to it."""
    try:
        out = np.array(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise InputError(f"{name} must be a finite array of shape {shape}, got {value!r}") from None
    if len(shape) == 1 and out.shape != shape and out.size == shape[0]:
        out = out.reshape(shape)
    if out.shape != shape:
        raise InputError(f"{name} must have shape {shape}, got shape {out.shape}")
    if not np.all(np.isfinite(out)):
        raise InputError(f"{name} must be finite, got {out.tolist()}")
    return out


def nonzero(value: ArrayLike, name: str, size: int) -> np.ndarray:
    """``value`` as a new finite float64 array (size,) of norm at least :data:`ZERO_NORM`."""
    out = array(value, name, (size,))
    if np.linalg.norm(out) < ZERO_NORM:
        raise InputError(f"{name} must be non-zero, got {out.tolist()}")
    return out


def vector(value: ArrayLike, name: str, size: int, *, what: str = "numbers") -> np.ndarray:
    """``value`` flattened to a new finite float64 array (size,); ``what`` names its entries in the message
    (``"joint positions [rad]"``)."""
    try:
        out = np.array(value, dtype=np.float64).reshape(-1)
    except (TypeError, ValueError):
        raise InputError(f"{name} must be {size} {what}, got {value!r}") from None
    if out.shape != (size,) or not np.all(np.isfinite(out)):
        raise InputError(f"{name} must be {size} finite {what}, got {value!r}")
    return out


def point(value: ArrayLike, name: str, *, frame: str = "") -> np.ndarray:
    """``value`` flattened to a new finite float64 point (3,) [m]; ``frame`` (``"world"``) goes in the
    message."""
    valid = f"a {frame + ' ' if frame else ''}point (3,) [m] of finite numbers"
    try:
        out = np.array(value, dtype=np.float64).reshape(-1)
    except (TypeError, ValueError):
        raise InputError(f"{name} must be {valid}, got {value!r}") from None
    if out.shape != (3,) or not np.all(np.isfinite(out)):
        raise InputError(f"{name} must be {valid}, got {value!r}")
    return out


def direction(value: ArrayLike, name: str) -> np.ndarray:
    """``value`` flattened to a finite (3,) of norm at least :data:`ZERO_NORM`, returned normalised."""
    try:
        out = np.array(value, dtype=np.float64).reshape(-1)
    except (TypeError, ValueError):
        out = None
    if out is None or out.shape != (3,) or not np.all(np.isfinite(out)) or np.linalg.norm(out) < ZERO_NORM:
        raise InputError(f"{name} must be a non-zero finite 3-vector, got {value!r}")
    return out / np.linalg.norm(out)


def points(
    value: ArrayLike, name: str = "points", *, context: str = "", finite: bool = True, min_count: int = 0
) -> np.ndarray:
    """``value`` as an (n, 3) float64 array (not copied when it is one), n >= ``min_count``, every row finite
    (unless ``finite=False``). ``context`` (``"part 'B'"``) starts the message.

    >>> points([[0, 0, 1]] * 2, context="part 'B'").shape
    (2, 3)
    """
    prefix = f"{context}: " if context else ""
    try:
        out = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError) as error:
        raise InputError(f"{prefix}{name} must be an (n, 3) array of numbers: {error}") from None
    if out.ndim != 2 or out.shape[1] != 3 or len(out) < min_count:
        valid = {0: "an (n, 3) array", 1: "a non-empty (n, 3) array"}.get(
            min_count, f"an (n, 3) array with n >= {min_count}"
        )
        raise InputError(f"{prefix}{name} must be {valid}, got shape {out.shape}")
    if finite:
        bad = ~np.isfinite(out).all(axis=1)
        if bad.any():
            raise InputError(
                f"{prefix}{int(bad.sum())} of {len(out)} {name} are not finite (NaN or inf), first at row "
                f"{int(np.argmax(bad))}"
            )
    return out
