"""Checks of the paths a command writes to, shared by the commands and the writers they call, so that a folder
given for a file, a file given for a folder, or a folder that cannot be made is one clear error (an
:class:`~toolmacgyver.errors.InputError` naming the option and the path) before any work is done."""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path

from .errors import InputError


def _file_in_the_way(folder: Path) -> Path | None:
    """The nearest existing ancestor of ``folder`` (or ``folder`` itself) when it is a file, else None."""
    for candidate in (folder, *folder.parents):
        if candidate.exists():
            return None if candidate.is_dir() else candidate
    return None


def _make(folder: Path, what: str, path: Path) -> None:
    """Make ``folder`` (and its parents), or raise an InputError saying why it cannot be made."""
    blocker = _file_in_the_way(folder)
    if blocker is not None:
        made = "" if blocker == folder else f", so the folder {folder} cannot be made"
        raise InputError(f"{what} {path}: {blocker} is a file, not a folder{made}")
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as error:
        raise InputError(f"{what} {path}: cannot make the folder {folder} ({error.strerror})") from None
    if not os.access(folder, os.W_OK):
        raise InputError(f"{what} {path}: the folder {folder} is not writable")


def output_folder(path: str | Path, what: str = "--out") -> Path:
    """``path`` made if needed; an :class:`InputError` naming ``what`` when it is a file, cannot be made or
    cannot be written to."""
    path = Path(path)
    if path.exists() and not path.is_dir():
        raise InputError(f"{what} {path} is a file; give a folder (made if it does not exist)")
    _make(path, what, path)
    return path


def output_file(path: str | Path, what: str, suffixes: Sequence[str] = ()) -> Path:
    """``path``, a file to write, with its folder made if needed.

    Parameters
    ----------
    path : str or Path
    what : str
        Names the path in the error (``"--record"``, ``"recording"``).
    suffixes : sequence of str
        The endings the file may have (``(".rrd",)``); empty: any.

    Raises
    ------
    InputError
        When ``path`` has another ending, is a folder, or its folder is a file, cannot be made or written to.
    """
    path = Path(path)
    if suffixes and path.suffix.lower() not in suffixes:
        raise InputError(f"{what} {path}: give a file ending in {', '.join(suffixes)}")
    if path.is_dir():
        example = f", e.g. {path / ('recording' + suffixes[0])}" if suffixes else ""
        raise InputError(f"{what} {path} is a folder; give a file path{example}")
    _make(path.parent, what, path)
    return path
