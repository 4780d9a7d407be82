"""Argument types and checks shared by the commands, so every command refuses a bad value the same way."""

from __future__ import annotations

import argparse
import os
from pathlib import Path

from ..errors import InputError


def seed(text: str) -> int:
    """``--seed``: a non-negative integer (numpy's generators take no negative seed)."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not an integer; give a seed >= 0") from None
    if value < 0:
        raise argparse.ArgumentTypeError(f"{value} is negative; give a seed >= 0")
    return value


def output_folder(path: Path, option: str = "--out") -> Path:
    """``path`` made if needed; an :class:`InputError` naming ``option`` when it is a file, cannot be made
    or cannot be written to."""
    path = Path(path)
    if path.exists() and not path.is_dir():
        raise InputError(f"{option} {path} is a file; give a folder (made if it does not exist)")
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as error:
        raise InputError(f"{option} {path}: cannot make the folder ({error.strerror})") from None
    if not os.access(path, os.W_OK):
        raise InputError(f"{option} {path}: the folder is not writable")
    return path
