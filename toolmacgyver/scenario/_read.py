"""Parsed TOML data -> checked spec dataclasses: the keys of every table, nesting, and error paths.

The keys a table may have are the fields of its dataclass (required = no default), so the file format and the
dataclasses cannot drift apart. Values are checked by the dataclasses themselves.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

from ..tasks import all_tasks, task_names
from . import _validate as check
from ._validate import ScenarioError, join_path
from .magnet import MagnetSpec
from .parts import BoxSpec, PartSpec, ScoopSpec
from .placement import PlacementSpec
from .scene import BuildSpec, CameraSpec, TableSpec
from .spec import Scenario, check_fixture_type

#: Top-level tables of a spec file.
TOP_REQUIRED = ("scenario", "parts", "fixture")
TOP_OPTIONAL = ("table", "camera", "extra_cameras", "build")
#: Keys of the [scenario] table: the Scenario fields that are not tables of their own.
SCENARIO_REQUIRED = ("name", "task", "reference_tool")
SCENARIO_OPTIONAL = ("description", "reference_params", "grasp_component")


def _keys(cls: type, *, always_required: tuple[str, ...] = ()) -> tuple[list[str], list[str]]:
    required, optional = [], []
    for f in dataclasses.fields(cls):
        no_default = f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING
        (required if no_default or f.name in always_required else optional).append(f.name)
    return required, optional


Reader = Callable[[Any, str], Any]


def _build(cls: type, data: Any, path: str, nested: Mapping[str, Reader] | None = None, **keys: Any) -> Any:
    """``cls(**data)`` after checking the keys; ``nested`` readers turn sub-tables into dataclasses first."""
    data = check.table(data, path)
    required, optional = _keys(cls, **keys)
    check.check_keys(data, path, required=required, optional=optional)
    kwargs = dict(data)
    for key, reader in (nested or {}).items():
        if key in kwargs:
            kwargs[key] = reader(kwargs[key], join_path(path, key))
    with check.within(path):
        return cls(**kwargs)


def _each(cls: type, nested: Mapping[str, Reader] | None = None, **keys: Any) -> Reader:
    def read(value: Any, path: str) -> tuple:
        items = check.array_of_tables(value, path)
        return tuple(_build(cls, item, f"{path}[{i}]", nested, **keys) for i, item in enumerate(items))

    return read


def _one(cls: type) -> Reader:
    return lambda value, path: _build(cls, value, path)


_read_part = _each(
    PartSpec,
    {
        "placement": _one(PlacementSpec),
        "boxes": _each(BoxSpec),
        "scoop": _one(ScoopSpec),
        "magnets": _each(MagnetSpec),
    },
)


def _read_fixture(value: Any, path: str, task: Any) -> Any:
    data = check.table(value, path)
    specs = {t.fixture_type: t.fixture_spec for t in all_tasks()}
    if "type" not in data:
        raise ScenarioError("missing required field 'type'", path=path, allowed=", ".join(map(repr, specs)))
    kind = check.literal(data["type"], join_path(path, "type"), tuple(specs))
    if task in task_names():  # a wrong type says so before the fields of the wrong fixture do
        check_fixture_type(task, kind)
    return _build(specs[kind], data, path, always_required=("type",))


def scenario_from_dict(data: Mapping[str, Any], *, source: str | Path = "<dict>") -> Scenario:
    """Check and convert parsed spec data; every :class:`ScenarioError` names ``source``."""
    try:
        return _scenario(data, source)
    except ScenarioError as error:
        raise error.located(source) from None


def _scenario(data: Any, source: str | Path) -> Scenario:
    data = check.table(data, "")
    check.check_keys(data, "", required=TOP_REQUIRED, optional=TOP_OPTIONAL)
    head = check.table(data["scenario"], "scenario")
    check.check_keys(head, "scenario", required=SCENARIO_REQUIRED, optional=SCENARIO_OPTIONAL)
    kwargs: dict[str, Any] = dict(head)
    kwargs["parts"] = _read_part(data["parts"], "parts")
    kwargs["fixture"] = _read_fixture(data["fixture"], "fixture", head.get("task"))
    if "table" in data:
        kwargs["table"] = _build(TableSpec, data["table"], "table")
    if "camera" in data:
        kwargs["camera"] = _build(CameraSpec, data["camera"], "camera")
    if "extra_cameras" in data:
        kwargs["extra_cameras"] = _each(CameraSpec, always_required=("name",))(
            data["extra_cameras"], "extra_cameras"
        )
    if "build" in data:
        kwargs["build"] = _build(BuildSpec, data["build"], "build")
    path = Path(source) if source != "<dict>" else None
    return Scenario(**kwargs, source=path)
