"""Argument types and checks shared by the commands, so every command refuses a bad value the same way."""

from __future__ import annotations

import argparse
import sys
import warnings
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

from .._paths import output_file as output_file
from .._paths import output_folder as output_folder
from ..errors import InputError


def add_predict_flags(parser, *, order_help: str, log_help: str) -> None:
    """``--predict`` and ``--predict-log``: flags without values (a value would swallow a scenario after them),
    mutually exclusive, into ``args.predict`` ("off", "order" or "log": :attr:`BuildOptions.predict`)."""
    group = parser.add_mutually_exclusive_group()
    group.add_argument(
        "--predict", dest="predict", action="store_const", const="order", default="off", help=order_help
    )
    group.add_argument("--predict-log", dest="predict", action="store_const", const="log", help=log_help)


def scenario_choices() -> str:
    """The shipped scenarios in words, for help texts and errors: ``"hammer, rake, ..., or a .toml path"``."""
    from ..scenario.load import scenario_names

    names = scenario_names()
    return f"{', '.join(names)}, or a path to a scenario .toml" if names else "a path to a scenario .toml"


def seed(text: str) -> int:
    """``--seed``: a non-negative integer (numpy's generators take no negative seed)."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not an integer; give a seed >= 0") from None
    if value < 0:
        raise argparse.ArgumentTypeError(f"{value} is negative; give a seed >= 0")
    return value


def record_file(path: Path | None) -> Path | None:
    """``--record PATH.rrd`` checked before the work it records: an :class:`InputError` when it does not end in
    ``.rrd``, is a folder, or its folder cannot be made (None: no recording asked for)."""
    return None if path is None else output_file(path, "--record", (".rrd",))


UNITS = ("m", "cm", "mm")
"""The length units a file can be written in: the keys of :data:`toolmacgyver.tools.loading.UNIT_SCALE`,
repeated so that building the parsers (``--help``) does not import the loaders."""
AUTO = "auto"
"""The unit that is chosen per file from its size (:func:`toolmacgyver.tools.loading.choose_units`)."""
UNIT_CHOICES = (*UNITS, AUTO)
"""What ``--units`` and a ``FILE:UNIT`` suffix accept."""


@dataclass(frozen=True)
class UnitFile:
    """A file named on the command line, and the unit written after it (``scan.ply:cm``) if any.

    ``units`` is None when no unit was given: the command's ``--units`` applies.
    """

    path: Path
    units: str | None = None

    def __post_init__(self) -> None:
        if self.units is not None and self.units not in UNIT_CHOICES:
            raise ValueError(f"units {self.units!r} is not one of {UNIT_CHOICES}")

    def units_or(self, default: str) -> str:
        """The unit to read the file in: its own, else ``default`` (the command's ``--units``)."""
        return self.units or default


def unit_file(text: str) -> UnitFile:
    """A file argument, ``FILE`` or ``FILE:UNIT`` with UNIT in :data:`UNIT_CHOICES` (``b.ply:cm``).

    Split only at the last ``:`` and only when what follows it is a unit, so a path with a ``:`` in it
    (``scan:v2.ply``) stays whole and so does a mistyped unit (``b.ply:furlong``: then no such file). A file
    whose own name ends in ``:cm`` is given with a unit after it: ``name:cm:m``.
    """
    head, sep, tail = text.rpartition(":")
    if sep and head and tail in UNIT_CHOICES:
        return UnitFile(Path(head), tail)
    return UnitFile(Path(text))


def missing_hint(path: Path) -> str:
    """For a file that does not exist: a hint when the text before its last ``:`` does, since what follows
    the ``:`` was then probably meant as a unit; else ``""``."""
    head, sep, tail = str(path).rpartition(":")
    if sep and head and Path(head).exists():
        return f" ({head} exists; a unit after ':' is one of {', '.join(UNIT_CHOICES)}, not {tail!r})"
    return ""


def existing(file: UnitFile, what: str) -> Path:
    """``file``'s path; an :class:`InputError` naming it (as ``what``) when nothing is there."""
    if not file.path.exists():
        raise InputError(f"{what} {str(file.path)!r}: no such file{missing_hint(file.path)}")
    return file.path


def _units_line(warning: Warning) -> tuple[str, str] | None:
    """(prefix, text) of the one line a units warning of the loaders is said in; None for another warning."""
    from ..tools.loading import PLAUSIBLE_EXTENT, UNIT_SCALE, AutoUnitsWarning, UnitsWarning

    def side(metres: float, units: str) -> str:
        in_units = f"{metres / UNIT_SCALE[units]:.4g} {units}"
        return in_units if units == "m" else f"{in_units} ({metres:.4g} m)"

    every = ", ".join(UNITS)
    if isinstance(warning, AutoUnitsWarning):
        text = f"{warning.source}: read in {warning.units} (units auto): largest side "
        text += side(warning.largest, warning.units)
        if warning.plausible and warning.also:
            metres = warning.largest / UNIT_SCALE[warning.units] * UNIT_SCALE[warning.also]
            return (
                "note",
                f"{text}; in {warning.also} it would be {side(metres, warning.also)}, plausible too",
            )
        if warning.plausible:
            return "note", text
        low, high = warning.expected.low, warning.expected.high
        return "warning", f"{text}, the nearest to plausible: no unit of {every} makes it {low:g}-{high:g} m"
    if isinstance(warning, UnitsWarning):
        low, high = PLAUSIBLE_EXTENT
        text = f"{warning.source}: largest side {side(warning.largest, warning.units)} read in "
        text += f"{warning.units}, outside the plausible {low:g}-{high:g} m; "
        if warning.suggested is None:
            low, high = warning.expected.low, warning.expected.high
            return "warning", text + f"no unit of {every} makes it {low:g}-{high:g} m"
        metres = warning.largest / UNIT_SCALE[warning.units] * UNIT_SCALE[warning.suggested]
        text += f"in {warning.suggested} it is {side(metres, warning.suggested)}: "
        return "warning", text + f"give {warning.source}:{warning.suggested} or --units auto"
    return None


@contextmanager
def units_said(notes: list[str] | None = None, *, echo: bool = True) -> Iterator[dict[str, str]]:
    """Load files inside: each units warning of the loaders (the unit ``auto`` chose, a size implausible in
    every unit) is one line on stderr (``note: ...`` / ``warning: ...``; stdout stays clean for ``--json``),
    not a Python warning with its source line. A size implausible in the unit given but plausible in another
    is a unit mistake: :class:`InputError` naming the file and the fix (``FILE:mm`` or ``--units auto``),
    once the block is done. Other warnings are shown as before.

    Parameters
    ----------
    notes : list of str, optional
        Also gets each line, without its prefix (for a JSON report).
    echo : bool
        Print the lines (False: a second load of the same files, said once already).

    Yields
    ------
    dict
        Filled on exit: file (as the loaders name it) -> the unit ``auto`` chose for it.
    """
    from ..tools.loading import AutoUnitsWarning, UnitsWarning

    chosen: dict[str, str] = {}
    caught: list[warnings.WarningMessage] = []
    mistakes: list[str] = []
    try:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always", UnitsWarning)
            warnings.simplefilter("always", AutoUnitsWarning)
            yield chosen
    finally:
        for record in caught:
            line = _units_line(record.message)
            if line is None:
                warnings.warn_explicit(record.message, record.category, record.filename, record.lineno)
                continue
            if isinstance(record.message, AutoUnitsWarning):
                chosen[record.message.source] = record.message.units
            elif getattr(record.message, "suggested", None) is not None:
                mistakes.append(line[1])  # another unit makes it plausible: a unit mistake, refused below
                continue
            if echo:
                print(f"{line[0]}: {line[1]}", file=sys.stderr)
            if notes is not None:
                notes.append(line[1])
    if mistakes:  # e.g. a cloud in mm read as metres: a 200 m "tool" is no result
        raise InputError(mistakes[0])


VIEWPOINT_HELP = (
    "camera centre of a single depth view, in the cloud's frame and metres: X,Y,Z; 'origin' for a raw depth "
    "scan in the camera frame; 'none'; default 'auto': a PLY header's 'comment viewpoint X Y Z' (file units) "
    "if present, else none. With a viewpoint the fit keeps the superquadric out of the free space the camera "
    "saw through"
)


def viewpoint(text: str):
    """``--viewpoint``: 'auto', 'none', 'origin' or X,Y,Z [m]; returns the text or a (3,) array."""
    import numpy as np

    if text in ("auto", "none"):
        return text
    if text == "origin":
        return np.zeros(3)
    try:
        values = np.array([float(v) for v in text.split(",")])
    except ValueError:
        values = np.array([])
    if values.shape != (3,) or not np.all(np.isfinite(values)):
        raise argparse.ArgumentTypeError(
            f"--viewpoint must be auto, none, origin or X,Y,Z (3 finite numbers, metres), got {text!r}"
        )
    return values


def resolve_viewpoint(option, path: Path, unit: str, *, sampled: bool):
    """The (3,) viewpoint [m] of one cloud file, or None: an explicit ``--viewpoint``, else (``auto``) the
    file's header in its unit (``unit``: the one it was read in); a mesh sampled on its surface has none."""
    from ..tools import UNIT_SCALE, file_viewpoint

    if sampled or (isinstance(option, str) and option == "none"):
        return None
    if not isinstance(option, str):
        return option
    written = file_viewpoint(path)
    return None if written is None else written * UNIT_SCALE[unit]
