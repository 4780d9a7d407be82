"""The checks of a :class:`~toolmacgyver.scenario.spec.Scenario` that span its fields, which no single part
can make: the reference tool and the grasped component, unique camera names and part ids, 2 to MAX_PARTS
parts, mesh files that exist (with their magnets on the surface), the fixture matching the task, every start
pose on the table and clear of the other parts and the fixture, two parts that can be joined, and every part
in some camera's view.

Each ``check_*`` takes the scenario being built (from its ``__post_init__``), sets the fields it coerces and
raises :class:`~toolmacgyver.scenario._validate.ScenarioError` with the field path and what would be valid.
"""

from __future__ import annotations

import functools
from typing import TYPE_CHECKING, Any

import numpy as np

from ..tasks import all_tasks, get_task, task_names
from . import _validate as check
from ._validate import ScenarioError, suggestion
from ._validate import set_field as _set
from .magnet import check_magnet_on_surface
from .parts import MESH_SUFFIXES, PartSpec
from .scene import CameraSpec

if TYPE_CHECKING:
    from .spec import Scenario

LIBRARY_NAME_PATTERN = r"[a-z0-9_]+"
#: A mesh reference tool is segmented into this many components (the paper's m = 2).
MESH_REFERENCE_COMPONENTS = 2
#: The most parts a scene may hold: the ranking grows with n (n - 1) ordered pairs and robosuite builds the
#: scene part by part; this release is measured with 4 (the paper's scenes) and refuses more than this.
MAX_PARTS = 16


def check_reference(scenario: Scenario) -> None:
    """The reference tool names a library tool (with parameters it takes) or an existing mesh file, and
    ``grasp_component`` indexes one of its components."""
    ref = check.text(scenario.reference_tool, "scenario.reference_tool")
    params = check.table(scenario.reference_params, "scenario.reference_params")
    _set(scenario, "reference_params", check.freeze(params, "scenario.reference_params"))
    if "/" in ref or "\\" in ref or "." in ref:
        if not ref.lower().endswith(MESH_SUFFIXES):
            raise ScenarioError(
                f"got {ref!r}",
                path="scenario.reference_tool",
                allowed="a tools library name, or a mesh file ending " + ", ".join(MESH_SUFFIXES),
            )
        if not scenario.resolve(ref).is_file():
            raise ScenarioError(
                f"no file {scenario.resolve(ref)}",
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
    grasp = check.integer(scenario.grasp_component, "scenario.grasp_component", ge=0)
    if grasp >= components:
        raise ScenarioError(
            f"got {grasp}; the reference tool has {components} components",
            path="scenario.grasp_component",
            allowed=f"0 to {components - 1}",
        )
    _set(scenario, "grasp_component", grasp)


def check_cameras(scenario: Scenario) -> None:
    """The extra cameras are CameraSpecs with names unlike each other's and the overhead camera's."""
    if not isinstance(scenario.extra_cameras, list | tuple):
        raise ScenarioError("expected a list", path="extra_cameras", allowed="a list of CameraSpec")
    _set(scenario, "extra_cameras", tuple(scenario.extra_cameras))
    seen = {scenario.camera.name}
    for i, camera in enumerate(scenario.extra_cameras):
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


def check_parts(scenario: Scenario) -> None:
    """2 to :data:`MAX_PARTS` PartSpecs with unique ids; a mesh part's file exists and its magnets sit on its
    surface."""
    if not isinstance(scenario.parts, list | tuple):
        raise ScenarioError("expected a list", path="parts", allowed="[[parts]] sections")
    _set(scenario, "parts", tuple(scenario.parts))
    if len(scenario.parts) < 2:
        raise ScenarioError(
            f"got {len(scenario.parts)} part(s)", path="parts", allowed="at least 2 [[parts]] (n >= m = 2)"
        )
    if len(scenario.parts) > MAX_PARTS:
        raise ScenarioError(
            f"got {len(scenario.parts)} parts, more than this release builds a scene of",
            path="parts",
            allowed=f"2 to {MAX_PARTS} [[parts]]",
        )
    seen: dict[str, int] = {}
    for i, part in enumerate(scenario.parts):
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
            mesh = scenario.resolve(part.mesh)
            if not mesh.is_file():
                raise ScenarioError(
                    f"no file {mesh}", path=f"parts[{i}].mesh", allowed="a path relative to the spec"
                )
            try:
                for j, magnet in enumerate(part.magnets):
                    surface = functools.partial(part.surface, mesh_bounds=scenario.mesh_bounds(part))
                    check_magnet_on_surface(magnet, surface, f"magnets[{j}]")
            except ScenarioError as error:
                raise error.within(f"parts[{i}]") from None


def check_fixture(scenario: Scenario) -> None:
    """The fixture is the task's fixture dataclass, of the type that tests the task."""
    spec = get_task(scenario.task).fixture_spec
    if not isinstance(scenario.fixture, spec):
        raise ScenarioError(
            f"got {type(scenario.fixture).__name__}", path="fixture", allowed=f"a {spec.__name__}"
        )
    check_fixture_type(scenario.task, scenario.fixture.type)


def check_layout(scenario: Scenario) -> None:
    """Every footprint (over the placement ranges) is on the table, and no two overlap (parts, fixture)."""
    half = scenario.table.half_extent_xy
    footprints = []
    for i, part in enumerate(scenario.parts):
        lo, hi = part.footprint(scenario.mesh_bounds(part) if part.geometry == "mesh" else None)
        _inside_table(lo, hi, half, f"parts[{i}].placement", "the part's footprint")
        footprints.append((f"parts[{i}] ({part.id!r})", lo, hi))
    lo, hi = scenario.fixture.footprint()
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


def check_attachable(scenario: Scenario) -> None:
    """Some two parts can be joined: one carries a magnet whose pole is opposite to one on another."""
    poles = [{magnet.polarity for magnet in part.magnets} for part in scenario.parts]
    for i, mine in enumerate(poles):
        for j, theirs in enumerate(poles):
            if i != j and any(pole != other for pole in mine for other in theirs):
                return
    carrying = [
        f"{part.id}: {','.join(sorted(p))}" for part, p in zip(scenario.parts, poles, strict=True) if p
    ]
    raise ScenarioError(
        "no two parts carry magnets of opposite poles, so no construction can be joined"
        + (f" (magnets: {'; '.join(carrying)})" if carrying else " (no part has a magnet)"),
        path="parts",
        allowed="[[parts.magnets]] with polarity 'N' on one part and 'S' on another",
    )


def check_in_view(scenario: Scenario) -> None:
    """Every part, at every start pose, lies within some camera's view (its circumscribed cone): the corners
    of the box over its footprint, from the table top to the part's height."""
    cameras = (scenario.camera, *scenario.extra_cameras)
    top = float(scenario.table.offset[2])
    centre = np.asarray(scenario.table.offset[:2], dtype=float)
    for i, part in enumerate(scenario.parts):
        bounds = scenario.mesh_bounds(part) if part.geometry == "mesh" else None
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
