"""The scenario: a reference tool, the candidate parts on a table, the task fixture (paper, section VI).

A :class:`Scenario` checks what no single part can: unique part ids, n >= 2, the fixture matching the task,
every start pose on the table and clear of the other parts and the fixture, mesh files that exist. Those
cross-field checks are :mod:`toolmacgyver.scenario._consistency`'s (``check_task``, ``check_fixture_type``
and the limits are importable from here too).
"""

from __future__ import annotations

import functools
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from types import MappingProxyType
from typing import Any

import numpy as np

from ..tasks import FixtureSpec
from . import _consistency as cross
from . import _validate as check
from ._consistency import LIBRARY_NAME_PATTERN as LIBRARY_NAME_PATTERN
from ._consistency import MAX_PARTS as MAX_PARTS
from ._consistency import MESH_REFERENCE_COMPONENTS as MESH_REFERENCE_COMPONENTS
from ._consistency import check_fixture_type as check_fixture_type
from ._consistency import check_task as check_task
from ._validate import ScenarioError
from ._validate import set_field as _set
from .parts import MESH_SUFFIXES, PartSpec
from .scene import BuildSpec, CameraSpec, TableSpec

NAME_PATTERN = r"[a-z0-9_-]+"


@functools.lru_cache(maxsize=64)
def _mesh_bounds(path: str, mtime: float, scale: float) -> tuple[tuple[float, ...], tuple[float, ...]]:
    import trimesh

    try:
        mesh = trimesh.load(path, force="mesh")
    except Exception as error:  # trimesh raises many types for unreadable files
        raise ScenarioError(
            f"cannot read {path}: {error}", path="mesh", allowed="a readable mesh file"
        ) from None
    lo, hi = np.asarray(mesh.bounds, dtype=float) * scale
    return tuple(lo.tolist()), tuple(hi.tolist())


@dataclass(frozen=True, kw_only=True)
class Scenario:
    """A tool-construction scenario, as read from ``tasks/<name>.toml``.

    Parameters
    ----------
    name : str
        ``[a-z0-9_-]+``.
    task : str
        What the tool is tested on: a registered :class:`toolmacgyver.tasks.ToolTask`'s name; decides the
        fixture's type.
    reference_tool : str
        A :mod:`toolmacgyver.tools` library name, or a mesh path relative to the spec file (:meth:`resolve`).
    reference_params : Mapping
        Keyword parameters for the library tool (read-only; checked by the tools library).
    grasp_component : int
        Index of the reference component the robot grasps (the paper's r1), >= 0.
    parts : tuple of PartSpec
        The candidate parts C, n >= 2, unique ids.
    source : Path or None
        The spec file; relative paths resolve against its folder. Not part of equality.
    """

    name: str
    task: str
    reference_tool: str
    parts: tuple[PartSpec, ...]
    fixture: FixtureSpec  # the task's [fixture] dataclass
    description: str = ""
    reference_params: Mapping[str, Any] = field(default_factory=lambda: MappingProxyType({}), hash=False)
    grasp_component: int = 0
    table: TableSpec = field(default_factory=TableSpec)
    camera: CameraSpec = field(default_factory=CameraSpec)
    extra_cameras: tuple[CameraSpec, ...] = ()
    build: BuildSpec = field(default_factory=BuildSpec)
    source: Path | None = field(default=None, compare=False)

    def __post_init__(self) -> None:
        _set(self, "name", check.text(self.name, "scenario.name", pattern=NAME_PATTERN, allowed=NAME_PATTERN))
        _set(self, "description", check.text(self.description, "scenario.description"))
        _set(self, "task", check_task(self.task))
        if self.source is not None:
            _set(self, "source", Path(self.source))
        cross.check_reference(self)
        for name, cls in (("table", TableSpec), ("camera", CameraSpec), ("build", BuildSpec)):
            if not isinstance(getattr(self, name), cls):
                raise ScenarioError(
                    f"got {type(getattr(self, name)).__name__}", path=name, allowed=f"a {cls.__name__}"
                )
        cross.check_cameras(self)
        cross.check_parts(self)
        cross.check_fixture(self)
        cross.check_layout(self)
        cross.check_attachable(self)
        cross.check_in_view(self)

    # -- access ---------------------------------------------------------------------------------------------
    @property
    def part_ids(self) -> tuple[str, ...]:
        return tuple(part.id for part in self.parts)

    def part(self, part_id: str) -> PartSpec:
        """The part with id ``part_id``; a :class:`ScenarioError` lists the valid ids."""
        for part in self.parts:
            if part.id == part_id:
                return part
        raise ScenarioError(
            f"no part {part_id!r} in scenario {self.name!r}{check.suggestion(str(part_id), self.part_ids)}",
            path="parts",
            allowed=", ".join(self.part_ids),
            file=self.source,
        )

    def resolve(self, relative: str | Path) -> Path:
        """A path from the spec, resolved against the spec file's folder (the working folder without one)."""
        path = Path(relative)
        if path.is_absolute():
            return path
        base = self.source.parent if self.source is not None else Path.cwd()
        return base / path

    @property
    def reference_mesh(self) -> Path | None:
        """The reference tool's mesh file, or ``None`` when ``reference_tool`` names a library tool."""
        if self.reference_tool.lower().endswith(MESH_SUFFIXES):
            return self.resolve(self.reference_tool)
        return None

    def mesh_bounds(self, part: PartSpec) -> tuple[tuple[float, ...], tuple[float, ...]]:
        """``(lo, hi)`` [m] of a mesh part's file, scaled, in its part frame (read with trimesh, cached)."""
        path = self.resolve(part.mesh)
        return _mesh_bounds(str(path), path.stat().st_mtime, part.mesh_scale)

    # -- conversion ---------------------------------------------------------------------------------------
    def to_dict(self) -> dict[str, Any]:
        """The spec as TOML/JSON-ready data; ``Scenario.from_dict(s.to_dict()) == s``."""
        return {
            "scenario": {
                "name": self.name,
                "description": self.description,
                "task": self.task,
                "reference_tool": self.reference_tool,
                "reference_params": check.thaw(self.reference_params),
                "grasp_component": self.grasp_component,
            },
            "table": self.table.to_dict(),
            "camera": self.camera.to_dict(),
            "extra_cameras": [camera.to_dict() for camera in self.extra_cameras],
            "parts": [part.to_dict() for part in self.parts],
            "fixture": self.fixture.to_dict(),
            "build": self.build.to_dict(),
        }

    @classmethod
    def from_dict(cls, data: Mapping[str, Any], *, source: str | Path = "<dict>") -> Scenario:
        """Build and check a scenario from parsed TOML (or :meth:`to_dict`) data.

        ``source`` names the origin in error messages; a path also anchors relative mesh paths.
        """
        from ._read import scenario_from_dict

        return scenario_from_dict(data, source=source)
