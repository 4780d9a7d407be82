"""Reading known attachments A (magnets) from a JSON or TOML file.

Schema (the same in both formats)::

    units = "mm"                      # optional: m | cm | mm; default the unit of the part files
    [parts]                           # part name (the part file's stem) -> list of attachments
    B = [{ position = [0, 0, 50], axis = [0, 0, 1], polarity = "N", strength = 20.0, name = "m1" }]
    D = []                            # known to have none: e_att = ∞

or in JSON ``{"units": "mm", "parts": {"B": [{"position": [0, 0, 50], ...}], "D": []}}``.

Each attachment needs ``position`` (3 numbers, the part's own frame: the frame of its point file); ``axis``
(outward direction, default +z), ``polarity`` ("N" / "S" or 1 / −1, default "N"), ``strength`` (rated
force [N]) and ``name`` are optional. Parts the file does not list have no attachments. A name that is not one
of the parts is an error that lists the valid names.
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from ..errors import EnvironmentProblem, InputError
from .types import Attachment

TOP_KEYS = ("units", "parts")
ATTACHMENT_KEYS = ("position", "axis", "polarity", "strength", "name")


def _read(path: Path) -> dict[str, Any]:
    if path.is_dir():
        raise InputError(f"attachments file {str(path)!r} is a folder; give a .json or .toml file")
    suffix = path.suffix.lower()
    if suffix not in (".json", ".toml"):
        raise InputError(
            f"attachments file {str(path)!r}: unknown extension {suffix or '(none)'!r}; valid: .json, .toml"
        )
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as error:
        raise InputError(f"cannot read attachments file {str(path)!r}: {error.strerror or error}") from None
    except UnicodeDecodeError as error:
        raise InputError(
            f"attachments file {str(path)!r} is not UTF-8 text (byte {error.start}: {error.reason}); save it "
            f"as UTF-8 {suffix[1:].upper()}"
        ) from None
    try:
        if suffix == ".json":
            data = json.loads(text)
        else:
            try:
                import tomllib
            except ModuleNotFoundError:  # Python 3.10
                raise EnvironmentProblem(
                    "reading TOML needs Python >= 3.11 (tomllib); use a .json file"
                ) from None
            data = tomllib.loads(text)
    except (json.JSONDecodeError, ValueError) as error:
        raise InputError(
            f"attachments file {str(path)!r} is not valid {suffix[1:].upper()}: {error}"
        ) from None
    if not isinstance(data, dict):
        raise InputError(f"attachments file {str(path)!r}: the top level must be an object/table")
    return data


def load_attachments(
    path: str | Path, part_names: Sequence[str], *, units: str = "m"
) -> dict[str, tuple[Attachment, ...]]:
    """Known attachments of every part, positions in metres, from a JSON or TOML file (schema above).

    Parameters
    ----------
    path : str or Path
        ``.json`` or ``.toml``.
    part_names : sequence of str
        The valid part names.
    units : {"m", "cm", "mm"}
        Unit of the positions when the file has no ``units`` key.

    Returns
    -------
    dict
        part name -> tuple of Attachment (empty for parts not listed).

    Raises
    ------
    InputError
        Unreadable or malformed file, an unknown key, an unknown part name (listing the valid ones), a bad
        value.
    """
    from ..tools.loading import UNIT_SCALE  # lazily: the planner itself needs no mesh loading

    path = Path(path)
    data = _read(path)
    where = f"attachments file {str(path)!r}"
    extra = sorted(set(data) - set(TOP_KEYS))
    if extra:
        raise InputError(f"{where}: unknown key(s) {extra}; valid: {list(TOP_KEYS)}")
    unit = data.get("units", units)
    if unit not in UNIT_SCALE:
        raise InputError(f"{where}: units {unit!r} is not valid; valid: {sorted(UNIT_SCALE)}")
    factor = UNIT_SCALE[unit]
    parts = data.get("parts")
    if not isinstance(parts, dict):
        raise InputError(f"{where}: needs a 'parts' table mapping part names to lists of attachments")
    valid = list(part_names)
    out: dict[str, list[Attachment]] = {name: [] for name in valid}
    for name, entries in parts.items():
        if name not in out:
            raise InputError(f"{where}: unknown part {name!r}; valid parts: {', '.join(sorted(valid))}")
        if not isinstance(entries, list):
            raise InputError(
                f"{where}: parts.{name} must be a list of attachments, got {type(entries).__name__}"
            )
        for index, entry in enumerate(entries):
            field = f"{where}: parts.{name}[{index}]"
            if not isinstance(entry, dict):
                raise InputError(f"{field} must be an object/table with a 'position'")
            unknown = sorted(set(entry) - set(ATTACHMENT_KEYS))
            if unknown:
                raise InputError(f"{field}: unknown key(s) {unknown}; valid: {list(ATTACHMENT_KEYS)}")
            if "position" not in entry:
                raise InputError(f"{field}: missing 'position' (3 numbers, the part's own frame)")
            position = entry["position"]
            if (
                not isinstance(position, list)
                or len(position) != 3
                or not all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in position)
            ):
                raise InputError(f"{field}: position must be 3 numbers, got {position!r}")
            try:
                attachment = Attachment(
                    part=name,
                    position=[factor * v for v in position],
                    axis=entry.get("axis", [0.0, 0.0, 1.0]),
                    polarity=entry.get("polarity", "N"),
                    strength=entry.get("strength"),
                    name=entry.get("name", f"{name}{index + 1}"),
                )
            except InputError as error:
                raise InputError(f"{field}: {error}") from None
            out[name].append(attachment)
    return {name: tuple(entries) for name, entries in out.items()}
