"""Length units of the files read in metres: the unit a file is written in (``"m"``, ``"cm"``, ``"mm"``) or
``"auto"`` to take the one that makes the file a plausible size (:func:`choose_units`; an
:class:`AutoUnitsWarning` says which). When the extents look like another unit (a "metre" tool 150 m long, a
"millimetre" one 0.2 mm long) a :class:`UnitsWarning` says which unit would give a plausible size.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass
from typing import Literal

import numpy as np

from ..errors import InputError

Units = Literal["m", "cm", "mm"]
UnitsOrAuto = Literal["m", "cm", "mm", "auto"]

UNIT_SCALE: dict[str, float] = {"m": 1.0, "cm": 0.01, "mm": 0.001}
"""Metres per file unit."""

AUTO = "auto"
"""The ``units`` value that chooses a file's unit from its size (:func:`choose_units`)."""

PLAUSIBLE_EXTENT = (0.005, 5.0)
"""Largest bounding-box side [m] of a hand tool, part or table scene; outside it a UnitsWarning is issued.

Wider than :data:`HAND_HELD` and :data:`TABLE_SCENE`, so whatever ``units="auto"`` finds plausible is never
warned about, and a real part near the edge of a range (a 7 mm washer, a 2 m scene) is not nagged."""


@dataclass(frozen=True)
class PlausibleSize:
    """The largest bounding-box side [m] that a kind of object plausibly has: ``low`` to ``high``, typically
    ``typical``; :func:`choose_units` picks the unit that puts a file there."""

    low: float
    high: float
    typical: float

    def __post_init__(self) -> None:
        if not 0.0 < self.low <= self.typical <= self.high:
            raise ValueError(f"need 0 < low <= typical <= high, got {self.low}, {self.typical}, {self.high}")


HAND_HELD = PlausibleSize(low=0.01, high=1.5, typical=0.15)
"""A part or tool a hand can hold: from 1 cm (a nut, a key: smaller is no part worth grasping) to 1.5 m (a
rake, a broom), typically 15 cm. 1.5 / 0.01 = 150 < 1000, so no size is plausible both in m and in mm: at
most two of m, cm, mm fit, and the one nearer (in log scale) to 15 cm is chosen."""

TABLE_SCENE = PlausibleSize(low=0.1, high=5.0, typical=1.0)
"""A table-top scene as a depth camera sees it (``segment CLOUD_FILE``): from a 10 cm patch to 5 m with the
room behind, typically 1 m; a hand-held range would read a 2 m scene as 2 cm."""


class UnitsWarning(UserWarning):
    """The extents of a loaded file look like another length unit than the one given.

    ``source`` (the file), ``units`` (the unit given), ``largest`` (its largest side [m], read so),
    ``suggested`` (the unit :func:`choose_units` would take, None when none gives a plausible size) and
    ``expected`` (the size it aimed at) let a caller say it its own way (the command line says ``FILE:mm``)."""

    def __init__(
        self,
        message: str,
        *,
        source: str = "",
        units: str = "",
        largest: float = float("nan"),
        suggested: str | None = None,
        expected: PlausibleSize = HAND_HELD,
    ) -> None:
        super().__init__(message)
        self.source, self.units, self.largest = source, units, largest
        self.suggested, self.expected = suggested, expected


class AutoUnitsWarning(UserWarning):
    """``units="auto"`` chose a file's unit from its size: a guess worth seeing.

    ``source``, ``units`` (the unit chosen), ``largest`` (the largest side [m] read so), ``plausible`` (False
    when no unit gave a plausible size and the nearest was taken), ``also`` (the other unit that gives a
    plausible size too, None if none: sizes a decade apart can both be plausible) and ``expected`` (the range
    aimed at)."""

    def __init__(
        self,
        message: str,
        *,
        source: str = "",
        units: str = "",
        largest: float = float("nan"),
        plausible: bool = True,
        also: str | None = None,
        expected: PlausibleSize = HAND_HELD,
    ) -> None:
        super().__init__(message)
        self.source, self.units, self.largest = source, units, largest
        self.plausible, self.also, self.expected = plausible, also, expected


def unit_scale(units: str) -> float:
    """Metres per unit for ``units`` in ``{"m", "cm", "mm"}``; InputError otherwise."""
    try:
        return UNIT_SCALE[units]
    except (KeyError, TypeError):
        raise InputError(f"units {units!r} is not valid; valid: {sorted(UNIT_SCALE)}") from None


def check_units_arg(units: str) -> None:
    """InputError unless ``units`` is a key of :data:`UNIT_SCALE` or ``"auto"``."""
    if units != AUTO:
        try:
            unit_scale(units)
        except InputError:
            raise InputError(
                f"units {units!r} is not valid; valid: {sorted(UNIT_SCALE)} or {AUTO!r}"
            ) from None


def choose_units(largest: float, *, expected: PlausibleSize = HAND_HELD) -> tuple[str, bool]:
    """The unit in which a largest side of ``largest`` file units is a plausible ``expected`` size.

    Among the units whose metres fall in ``[expected.low, expected.high]``, the one nearest
    ``expected.typical`` in log scale; when none does (a 1 um or a 10 km cloud), the nearest of all, flagged.

    Parameters
    ----------
    largest : float
        Largest bounding-box side, in the file's own (unknown) unit.
    expected : PlausibleSize
        What the file holds.

    Returns
    -------
    units : str
        A key of :data:`UNIT_SCALE`.
    plausible : bool
        Whether ``largest * UNIT_SCALE[units]`` is in the range.
    """
    if not np.isfinite(largest) or largest <= 0.0:  # one point, or all at one place: nothing to go on
        return "m", False

    def distance(unit: str) -> float:
        return abs(np.log(largest * UNIT_SCALE[unit] / expected.typical))

    inside = _plausible_units(largest, expected)
    return min(inside or UNIT_SCALE, key=distance), bool(inside)


def _plausible_units(largest: float, expected: PlausibleSize) -> list[str]:
    """The units in which a largest side of ``largest`` file units is in ``expected``'s range."""
    return [u for u, s in UNIT_SCALE.items() if expected.low <= largest * s <= expected.high]


def check_units(
    extents_m: np.ndarray, units: str, source: str, *, expected: PlausibleSize = HAND_HELD
) -> None:
    """Warn (:class:`UnitsWarning`) when the largest side ``extents_m`` [m] looks like another unit.

    Parameters
    ----------
    extents_m : (3,) float
        Bounding-box sides after conversion to metres.
    units : str
        The unit the file was read in.
    source : str
        The file (or other origin) named in the warning.
    expected : PlausibleSize
        What the file holds, for the unit suggested (:func:`choose_units`).
    """
    largest = float(np.max(extents_m)) if np.size(extents_m) else 0.0
    low, high = PLAUSIBLE_EXTENT
    if largest == 0.0 or low <= largest <= high:
        return
    raw = largest / UNIT_SCALE[units]
    better, plausible = choose_units(raw, expected=expected)
    suggested = better if plausible and better != units else None
    if suggested:
        hint = (
            f"; as {suggested!r} it would be {raw * UNIT_SCALE[suggested]:.3g} m (pass units={suggested!r})"
        )
    elif not plausible:  # a cloud 5 km or 5 um across has no better unit to suggest
        hint = f"; no unit of {', '.join(UNIT_SCALE)} makes it {expected.low:g}-{expected.high:g} m"
    else:  # plausible as read for ``expected``, though outside PLAUSIBLE_EXTENT
        hint = ""
    warnings.warn(
        UnitsWarning(
            f"{source}: largest side is {largest:.4g} m when read as {units!r}, outside the plausible "
            f"{low}-{high} m" + hint,
            source=source,
            units=units,
            largest=largest,
            suggested=suggested,
            expected=expected,
        ),
        stacklevel=4,
    )


def file_scale(extents: np.ndarray, units: str, source: str, expected: PlausibleSize) -> float:
    """Metres per unit of a file whose bounding-box sides are ``extents`` (3,) in its own unit: ``units``'s
    (with a :class:`UnitsWarning` when implausible), or for ``"auto"`` the one :func:`choose_units` takes,
    said by an :class:`AutoUnitsWarning`."""
    largest = float(np.max(extents)) if np.size(extents) else 0.0
    if units != AUTO:
        check_units(np.asarray(extents) * UNIT_SCALE[units], units, source, expected=expected)
        return UNIT_SCALE[units]
    chosen, plausible = choose_units(largest, expected=expected)
    metres = largest * UNIT_SCALE[chosen]
    also = next((u for u in _plausible_units(largest, expected) if u != chosen), None)
    if not plausible:
        found = f" (no unit makes it {expected.low:g}-{expected.high:g} m; the nearest taken)"
    elif also:
        found = f" (as {also!r} it would be {largest * UNIT_SCALE[also]:.3g} m, plausible too)"
    else:
        found = ""
    warnings.warn(
        AutoUnitsWarning(
            f"{source}: units 'auto' read it as {chosen!r}: largest side {metres:.3g} m" + found,
            source=source,
            units=chosen,
            largest=metres,
            plausible=plausible,
            also=also,
            expected=expected,
        ),
        stacklevel=3,
    )
    return UNIT_SCALE[chosen]
