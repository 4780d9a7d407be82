"""Finding and reading scenario specs: ``load_scenario("hammer")`` or ``load_scenario("my/spec.toml")``."""

from __future__ import annotations

import os
import re
import sys
from pathlib import Path

from .._data import data_dir
from ._locate import find_line
from ._validate import ScenarioError, suggestion
from .spec import Scenario

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - Python 3.10 needs the tomli backport
    import tomli as tomllib

#: The shipped specs: ``<repo>/tasks``, or their copy in an installed wheel. ``TOOLMACGYVER_TASKS``
#: overrides it.
SCENARIO_DIR = data_dir("tasks")
TASKS_ENV = "TOOLMACGYVER_TASKS"


def scenario_dir() -> Path:
    """Where bare scenario names resolve: ``$TOOLMACGYVER_TASKS`` if set, else :data:`SCENARIO_DIR`."""
    override = os.environ.get(TASKS_ENV, "").strip()
    return Path(override).expanduser() if override else SCENARIO_DIR


def scenario_names() -> list[str]:
    """Names of the spec files (``<name>.toml``) in :func:`scenario_dir`, sorted."""
    folder = scenario_dir()
    return sorted(path.stem for path in folder.glob("*.toml")) if folder.is_dir() else []


def scenario_path(path_or_name: str | Path) -> Path:
    """The spec file for a bare name (``"hammer"`` -> ``<scenario_dir>/hammer.toml``) or a path."""
    text = str(path_or_name)
    is_name = not isinstance(path_or_name, Path) and re.fullmatch(r"[A-Za-z0-9_-]+", text) is not None
    if not is_name:
        path = Path(text).expanduser()
        if path.is_dir():
            raise ScenarioError(f"{text!r} is a folder", allowed="a .toml spec file or a scenario name")
        if not path.is_file():
            raise ScenarioError(f"no such file {text!r}", allowed="a .toml spec file or a scenario name")
        return path
    path = scenario_dir() / f"{text}.toml"
    if not path.is_file():
        names = scenario_names()
        raise ScenarioError(
            f"no scenario {text!r} in {scenario_dir()}{suggestion(text, names)}",
            allowed=", ".join(names) or f"none found; set ${TASKS_ENV} or pass a file path",
        )
    return path


def load_scenario(path_or_name: str | Path) -> Scenario:
    """Read, parse and check a scenario spec.

    Parameters
    ----------
    path_or_name : str or Path
        A bare name such as ``"hammer"`` (looked up in :func:`scenario_dir`) or a path to a ``.toml`` file.

    Raises
    ------
    ScenarioError
        With the file, the line where known, the field path and what is allowed.
    """
    path = scenario_path(path_or_name)
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as error:
        raise ScenarioError(f"cannot read: {error}", file=path, allowed="a UTF-8 TOML file") from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as error:
        found = re.search(r"at line (\d+)", str(error))
        raise ScenarioError(
            f"TOML syntax error: {error}",
            file=path,
            line=int(found.group(1)) if found else None,
            allowed="TOML (https://toml.io); see tasks/README.md",
        ) from None
    try:
        return Scenario.from_dict(data, source=path)
    except ScenarioError as error:
        raise error.located(path, find_line(text, error.path)) from None
