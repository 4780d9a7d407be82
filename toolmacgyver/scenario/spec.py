"""The scenario: a reference tool, the candidate parts on a table, the task fixture (paper, section VI).

A :class:`Scenario` checks what no single part can: unique part ids, n >= 2, the fixture matching the task,
every start pose on the table and clear of the other parts and the fixture, mesh files that exist.
"""

from __future__ import annotations

import functools
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from types import MappingProxyType
from typing import Any

import numpy as np

from ..tasks import FixtureSpec, all_tasks, get_task, task_names
from . import _validate as check
from ._validate import ScenarioError, suggestion
from ._validate import set_field as _set
from .magnet import check_magnet_on_surface
from .parts import MESH_SUFFIXES, PartSpec
from .scene import BuildSpec, CameraSpec, TableSpec

NAME_PATTERN = r"[a-z0-9_-]+"
LIBRARY_NAME_PATTERN = r"[a-z0-9_]+"
#: A mesh reference tool is segmented into this many components (the paper's m = 2).
MESH_REFERENCE_COMPONENTS = 2
#: The most parts a scene may hold: the ranking grows with n (n - 1) ordered pairs and robosuite builds the
#: scene part by part; this release is measured with 4 (the paper's scenes) and refuses more than this.
MAX_PARTS = 16


def _freeze(value: Any, path: str) -> Any:
    """TOML values made immutable: tables -> read-only mappings, arrays -> tuples."""
    if isinstance(value, Mapping):
        out = {}
        for key, item in value.items():
            check.text(key, path, allowed="string keys")
            out[key] = _freeze(item, check.join_path(path, key))
        return MappingProxyType(out)
    if isinstance(value, list | tuple):
        return tuple(_freeze(item, f"{path}[{i}]") for i, item in enumerate(value))
    if isinstance(value, str | bool | int | float):
        return value
    raise ScenarioError(
        f"got {type(value).__name__}", path=path, allowed="strings, numbers, booleans, arrays and tables"
    )


def _thaw(value: Any) -> Any:
    if isinstance(value, Mapping):
        return {key: _thaw(item) for key, item in value.items()}
    if isinstance(value, tuple):
        return [_thaw(item) for item in value]
    return value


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
        self._check_reference()
        for name, cls in (("table", TableSpec), ("camera", CameraSpec), ("build", BuildSpec)):
            if not isinstance(getattr(self, name), cls):
                raise ScenarioError(
                    f"got {type(getattr(self, name)).__name__}", path=name, allowed=f"a {cls.__name__}"
                )
        self._check_cameras()
        self._check_parts()
        self._check_fixture()
        self._check_layout()
        self._check_attachable()
        self._check_in_view()

    def _check_reference(self) -> None:
        ref = check.text(self.reference_tool, "scenario.reference_tool")
        params = check.table(self.reference_params, "scenario.reference_params")
        _set(self, "reference_params", _freeze(params, "scenario.reference_params"))
        if "/" in ref or "\\" in ref or "." in ref:
            if not ref.lower().endswith(MESH_SUFFIXES):
                raise ScenarioError(
                    f"got {ref!r}",
                    path="scenario.reference_tool",
                    allowed="a tools library name, or a mesh file ending " + ", ".join(MESH_SUFFIXES),
                )
            if not self.resolve(ref).is_file():
                raise ScenarioError(
                    f"no file {self.resolve(ref)}",
                    path="scenario.reference_tool",
                    allowed="a mesh path relative to the spec file",
                )
            if params:
                raise ScenarioError(
                    f"got {sorted(params)} for a mesh reference",
                    path="scenario.reference_params",
                    allowed="parameters only with a tools library name (see `toolmacgyver tools`)",
                )
            components = MESH_REFERENCE_COMPONENTS
        else:
            from ..errors import InputError
            from ..tools import TOOLS, tool_params

            check.text(
                ref, "scenario.reference_tool", pattern=LIBRARY_NAME_PATTERN, allowed="a tools library name"
            )
            if ref not in TOOLS:
                raise ScenarioError(
                    f"no tool {ref!r} in the tools library{suggestion(ref, list(TOOLS))}",
                    path="scenario.reference_tool",
                    allowed=", ".join(sorted(TOOLS)) + ", or a mesh path relative to the spec file",
                )
            try:
                tool_params(ref, **params)
            except InputError as error:
                raise ScenarioError(
                    str(error), path="scenario.reference_params", allowed=f"see `toolmacgyver tools {ref}`"
                ) from None
            components = len(TOOLS[ref].components)
        grasp = check.integer(self.grasp_component, "scenario.grasp_component", ge=0)
        if grasp >= components:
            raise ScenarioError(
                f"got {grasp}; the reference tool has {components} components",
                path="scenario.grasp_component",
                allowed=f"0 to {components - 1}",
            )
        _set(self, "grasp_component", grasp)

    def _check_cameras(self) -> None:
        if not isinstance(self.extra_cameras, list | tuple):
            raise ScenarioError("expected a list", path="extra_cameras", allowed="a list of CameraSpec")
        _set(self, "extra_cameras", tuple(self.extra_cameras))
        seen = {self.camera.name}
        for i, camera in enumerate(self.extra_cameras):
            if not isinstance(camera, CameraSpec):
                raise ScenarioError(
                    f"got {type(camera).__name__}", path=f"extra_cameras[{i}]", allowed="a CameraSpec"
                )
            if camera.name in seen:
                raise ScenarioError(
                    f"duplicate camera name {camera.name!r}",
                    path=f"extra_cameras[{i}].name",
                    allowed=f"a name not in {sorted(seen)}",
                )
            seen.add(camera.name)

    def _check_parts(self) -> None:
        if not isinstance(self.parts, list | tuple):
            raise ScenarioError("expected a list", path="parts", allowed="[[parts]] sections")
        _set(self, "parts", tuple(self.parts))
        if len(self.parts) < 2:
            raise ScenarioError(
                f"got {len(self.parts)} part(s)", path="parts", allowed="at least 2 [[parts]] (n >= m = 2)"
            )
        if len(self.parts) > MAX_PARTS:
            raise ScenarioError(
                f"got {len(self.parts)} parts, more than this release builds a scene of",
                path="parts",
                allowed=f"2 to {MAX_PARTS} [[parts]]",
            )
        seen: dict[str, int] = {}
        for i, part in enumerate(self.parts):
            if not isinstance(part, PartSpec):
                raise ScenarioError(f"got {type(part).__name__}", path=f"parts[{i}]", allowed="a PartSpec")
            if part.id in seen:
                raise ScenarioError(
                    f"duplicate id {part.id!r} (also parts[{seen[part.id]}])",
                    path=f"parts[{i}].id",
                    allowed=f"an id not in {sorted(seen)}",
                )
            seen[part.id] = i
            if part.geometry == "mesh":
                mesh = self.resolve(part.mesh)
                if not mesh.is_file():
                    raise ScenarioError(
                        f"no file {mesh}", path=f"parts[{i}].mesh", allowed="a path relative to the spec"
                    )
                try:
                    for j, magnet in enumerate(part.magnets):
                        surface = functools.partial(part.surface, mesh_bounds=self.mesh_bounds(part))
                        check_magnet_on_surface(magnet, surface, f"magnets[{j}]")
                except ScenarioError as error:
                    raise error.within(f"parts[{i}]") from None

    def _check_fixture(self) -> None:
        spec = get_task(self.task).fixture_spec
        if not isinstance(self.fixture, spec):
            raise ScenarioError(
                f"got {type(self.fixture).__name__}", path="fixture", allowed=f"a {spec.__name__}"
            )
        check_fixture_type(self.task, self.fixture.type)

    def _check_layout(self) -> None:
        half = self.table.half_extent_xy
        footprints = []
        for i, part in enumerate(self.parts):
            lo, hi = part.footprint(self.mesh_bounds(part) if part.geometry == "mesh" else None)
            _inside_table(lo, hi, half, f"parts[{i}].placement", "the part's footprint")
            footprints.append((f"parts[{i}] ({part.id!r})", lo, hi))
        lo, hi = self.fixture.footprint()
        _inside_table(lo, hi, half, "fixture.position", "the fixture's footprint")
        fixture = ("the fixture", lo, hi)
        for i, (name, lo, hi) in enumerate(footprints):
            for other, other_lo, other_hi in [*footprints[:i], fixture]:
                if np.all(lo < other_hi) and np.all(other_lo < hi):
                    raise ScenarioError(
                        f"{name} may overlap {other} at its start poses: footprint x {_span(lo, hi, 0)}, "
                        f"y {_span(lo, hi, 1)} vs x {_span(other_lo, other_hi, 0)}, "
                        f"y {_span(other_lo, other_hi, 1)}",
                        path=f"parts[{i}].placement",
                        allowed="placements whose footprints (bounds over the x, y, yaw ranges) are apart",
                    )

    def _check_attachable(self) -> None:
        """Some two parts can be joined: one carries a magnet whose pole is opposite to one on another."""
        poles = [{magnet.polarity for magnet in part.magnets} for part in self.parts]
        for i, mine in enumerate(poles):
            for j, theirs in enumerate(poles):
                if i != j and any(pole != other for pole in mine for other in theirs):
                    return
        carrying = [
            f"{part.id}: {','.join(sorted(p))}" for part, p in zip(self.parts, poles, strict=True) if p
        ]
        raise ScenarioError(
            "no two parts carry magnets of opposite poles, so no construction can be joined"
            + (f" (magnets: {'; '.join(carrying)})" if carrying else " (no part has a magnet)"),
            path="parts",
            allowed="[[parts.magnets]] with polarity 'N' on one part and 'S' on another",
        )

    def _check_in_view(self) -> None:
        """Every part, at every start pose, lies within some camera's view (its circumscribed cone): the corners
        of the box over its footprint, from the table top to the part's height."""
        cameras = (self.camera, *self.extra_cameras)
        top = float(self.table.offset[2])
        centre = np.asarray(self.table.offset[:2], dtype=float)
        for i, part in enumerate(self.parts):
            bounds = self.mesh_bounds(part) if part.geometry == "mesh" else None
            lo, hi = part.footprint(bounds)
            corners = [
                np.array([centre[0] + x, centre[1] + y, z])
                for z in (top, top + part.height(bounds))
                for x in (lo[0], hi[0])
                for y in (lo[1], hi[1])
            ]
            for corner in corners:
                if not any(_in_view(camera, corner) for camera in cameras):
                    names = ", ".join(camera.name for camera in cameras)
                    raise ScenarioError(
                        f"the part reaches {_fmt_point(corner)} m, outside the view of camera(s) {names}",
                        path=f"parts[{i}].placement",
                        allowed="placements that the cameras see (move the part or the camera, or widen "
                        "fovy_deg)",
                    )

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
                "reference_params": _thaw(self.reference_params),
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


def check_task(task: Any) -> str:
    """``task`` if a registered task has that name, else a :class:`ScenarioError` listing the names."""
    names = task_names()
    name = check.text(task, "scenario.task")
    if name not in names:
        raise ScenarioError(
            f"unknown task {name!r}{suggestion(name, names)}",
            path="scenario.task",
            allowed=", ".join(map(repr, names)),
        )
    return name


def check_fixture_type(task: str, fixture_type: str) -> None:
    """Raise unless ``fixture_type`` is the one that tests ``task`` (its :class:`toolmacgyver.tasks.ToolTask`)."""
    if fixture_type != get_task(task).fixture_type:
        raise ScenarioError(
            f"{fixture_type!r} does not test task {task!r}",
            path="fixture.type",
            allowed=", ".join(f"{t.fixture_type!r} for {t.name!r}" for t in all_tasks()),
        )


def _span(lo: np.ndarray, hi: np.ndarray, axis: int) -> str:
    return f"[{lo[axis]:.3f}, {hi[axis]:.3f}]"


def _inside_table(lo: np.ndarray, hi: np.ndarray, half: np.ndarray, path: str, what: str) -> None:
    for axis, name in enumerate("xy"):
        if lo[axis] < -half[axis] or hi[axis] > half[axis]:
            raise ScenarioError(
                f"{what} spans {name} {_span(lo, hi, axis)} m, off the table",
                path=f"{path}.{name}" if path.endswith("placement") else path,
                allowed=f"all of it within {name} [{-half[axis]:.3f}, {half[axis]:.3f}] m (table.size / 2)",
            )


def _in_view(camera: CameraSpec, point: np.ndarray) -> bool:
    """Whether ``point`` (3,) [m, world] is within the cone that circumscribes ``camera``'s image (a point
    outside it is outside the image at any roll of the camera)."""
    forward = np.subtract(camera.look_at, camera.position)
    ray = np.subtract(point, camera.position)
    cosine = float(forward @ ray / (np.linalg.norm(forward) * np.linalg.norm(ray) + 1e-12))
    half_diagonal = np.arctan(
        np.tan(np.radians(camera.fovy_deg) / 2.0) * np.hypot(1.0, camera.width / camera.height)
    )
    return cosine >= np.cos(half_diagonal)


def _fmt_point(point: np.ndarray) -> str:
    return "(" + ", ".join(f"{v:.3g}" for v in point) + ")"
