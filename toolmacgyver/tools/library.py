"""The reference-tool library: parametric tools at real-world size with a component label per face.

A reference tool R = (r1..rm) of the paper is a mesh split into its m components, grasp part first (handle,
then head / scoop / blade). :func:`make_tool` builds one from a registered :class:`ToolSpec` with validated
parameters (lengths in metres); :func:`random_tool_params` draws plausible random proportions for tests and
benchmarks.

Frame of every tool: the handle runs along +z from its butt at the origin; the head / blade / scoop sits
beyond the handle's top end; x is the width direction of the head or blade.

Watertightness: there is no boolean backend (``manifold3d``) in the stack, so a tool is the concatenation of
closed bodies, one or more per component, that overlap where the components join (the handle enters the
head's eye, the blade's tang enters the handle, tines enter the rake's bar). Every body is closed and
outward-wound, so each component (and the whole mesh) passes ``trimesh``'s ``is_watertight``; the mesh is
not a boolean union: it self-intersects at the joints and its ``volume`` counts the overlaps twice.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass, field
from types import MappingProxyType

import numpy as np
import trimesh

from ..errors import InputError


@dataclass(frozen=True)
class LabelledMesh:
    """A mesh whose faces carry component labels, components ordered grasp part first.

    Attributes
    ----------
    mesh : trimesh.Trimesh
        The tool surface [m] (treat as read-only).
    face_labels : (f,) int64
        Component index of every face, in ``range(len(component_names))``; every component has faces.
    component_names : tuple of str
        Component names, grasp part first (e.g. ``("handle", "head")``).
    name : str
        Tool name (``"hammer"``) or a free label.
    params : Mapping[str, float]
        The parameters the tool was built with [m, rad].
    """

    mesh: trimesh.Trimesh
    face_labels: np.ndarray
    component_names: tuple[str, ...]
    name: str = ""
    params: Mapping[str, float] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if not isinstance(self.mesh, trimesh.Trimesh) or len(self.mesh.faces) == 0:
            raise InputError(f"LabelledMesh {self.name!r}: mesh must be a non-empty trimesh.Trimesh")
        labels = np.asarray(self.face_labels)
        if labels.shape != (len(self.mesh.faces),) or labels.dtype.kind not in "iu":
            raise InputError(
                f"LabelledMesh {self.name!r}: face_labels must be ({len(self.mesh.faces)},) int, "
                f"got {labels.shape} {labels.dtype}"
            )
        names = tuple(self.component_names)
        if not names or len(set(names)) != len(names):
            raise InputError(
                f"LabelledMesh {self.name!r}: component_names {names} must be distinct, non-empty"
            )
        counts = np.bincount(labels, minlength=len(names)) if labels.min() >= 0 else None
        if counts is None or len(counts) != len(names) or np.any(counts == 0):
            raise InputError(
                f"LabelledMesh {self.name!r}: labels must cover 0..{len(names) - 1} (one per component of "
                f"{names}), got values {np.unique(labels).tolist()}"
            )
        labels = labels.astype(np.int64)
        labels.flags.writeable = False
        object.__setattr__(self, "face_labels", labels)
        object.__setattr__(self, "component_names", names)
        object.__setattr__(self, "params", MappingProxyType(dict(self.params)))

    @property
    def m(self) -> int:
        """Number of components."""
        return len(self.component_names)

    def component(self, i: int) -> trimesh.Trimesh:
        """The faces of component ``i`` as their own mesh (unused vertices dropped)."""
        self._check_index(i)
        faces = np.flatnonzero(self.face_labels == i)
        return self.mesh.submesh([faces], append=True, repair=False)

    def component_points(self, i: int, n: int, rng: np.random.Generator) -> np.ndarray:
        """``n`` points (n, 3) [m] sampled uniformly by area on component ``i``."""
        self._check_index(i)
        if not isinstance(n, int | np.integer) or n < 1:
            raise InputError(f"component_points: n must be a positive int, got {n!r}")
        faces = np.flatnonzero(self.face_labels == i)
        return sample_faces(self.mesh, faces, n, rng)

    def transformed(self, world_from_tool: np.ndarray) -> LabelledMesh:
        """A copy moved by the rigid transform ``world_from_tool`` (4, 4); labels unchanged."""
        matrix = np.asarray(world_from_tool, float)
        if matrix.shape != (4, 4):
            raise InputError(f"world_from_tool must be (4, 4), got {matrix.shape}")
        mesh = self.mesh.copy()
        mesh.apply_transform(matrix)
        return LabelledMesh(mesh, self.face_labels, self.component_names, self.name, self.params)

    def _check_index(self, i: int) -> None:
        if not isinstance(i, int | np.integer) or not 0 <= i < self.m:
            raise InputError(
                f"component index {i!r} out of range for {self.m} components {self.component_names}"
            )


def sample_faces(
    mesh: trimesh.Trimesh, faces: np.ndarray, n: int, rng: np.random.Generator, *, return_faces: bool = False
):
    """``n`` points (n, 3) uniformly by area on the faces ``faces`` (k,) int of ``mesh``.

    With ``return_faces`` also the face (n,) int each point lies on.
    """
    area = mesh.area_faces[faces]
    chosen = faces[rng.choice(len(faces), size=n, p=area / area.sum())]
    u, v = rng.random((2, n))
    flip = u + v > 1.0
    u[flip], v[flip] = 1.0 - u[flip], 1.0 - v[flip]
    tri = mesh.triangles[chosen]
    points = tri[:, 0] + u[:, None] * (tri[:, 1] - tri[:, 0]) + v[:, None] * (tri[:, 2] - tri[:, 0])
    return (points, chosen) if return_faces else points


@dataclass(frozen=True)
class Param:
    """A tool parameter: a length [m] (or an angle [rad]) with its valid and its plausible random range.

    ``low <= random_low <= default <= random_high <= high`` is checked when built.
    """

    name: str
    default: float
    low: float
    high: float
    doc: str
    random_low: float | None = None
    random_high: float | None = None
    unit: str = "m"

    def __post_init__(self) -> None:
        lo = self.low if self.random_low is None else self.random_low
        hi = self.high if self.random_high is None else self.random_high
        if not (self.low <= lo <= self.default <= hi <= self.high) or not self.low < self.high:
            raise InputError(
                f"Param {self.name!r}: need low <= random_low <= default <= random_high <= high, got "
                f"{self.low}, {lo}, {self.default}, {hi}, {self.high}"
            )
        object.__setattr__(self, "random_low", lo)
        object.__setattr__(self, "random_high", hi)

    def validate(self, value: object, tool: str) -> float:
        if isinstance(value, bool) or not isinstance(value, int | float | np.integer | np.floating):
            raise InputError(f"{tool}: parameter {self.name!r} must be a number [{self.unit}], got {value!r}")
        value = float(value)
        if not math.isfinite(value) or not self.low <= value <= self.high:
            raise InputError(
                f"{tool}: parameter {self.name!r} = {value:g} {self.unit} is outside the valid range "
                f"[{self.low:g}, {self.high:g}] {self.unit}"
            )
        return value


Builder = Callable[[Mapping[str, float], float], list[tuple[trimesh.Trimesh, int]]]
"""``build(params, max_edge)``: the closed bodies of a tool, ``[(body, component index), ...]``, from its
validated parameters, tessellated with edges of about ``max_edge`` [m]."""


@dataclass(frozen=True)
class ToolSpec:
    """A registered tool: its name, components (grasp part first), parameters and builder.

    ``check`` may reject combinations of individually valid parameters (returning a message, or None);
    ``overall_length`` gives the tool's extent along its handle axis z [m] from its parameters.
    """

    name: str
    components: tuple[str, ...]
    params: tuple[Param, ...]
    build: Builder
    doc: str
    check: Callable[[Mapping[str, float]], str | None] | None = None
    overall_length: Callable[[Mapping[str, float]], float] | None = None

    def __post_init__(self) -> None:
        names = [p.name for p in self.params]
        if len(set(names)) != len(names):
            raise InputError(f"tool {self.name!r}: duplicate parameter names in {names}")
        if len(self.components) < 2:
            raise InputError(f"tool {self.name!r}: needs at least 2 components, got {self.components}")

    @property
    def defaults(self) -> dict[str, float]:
        return {p.name: p.default for p in self.params}


class _Registry(Mapping[str, ToolSpec]):
    """Name -> ToolSpec; refuses a second tool of the same name."""

    def __init__(self) -> None:
        self._specs: dict[str, ToolSpec] = {}

    def register(self, spec: ToolSpec) -> ToolSpec:
        if spec.name in self._specs:
            raise InputError(f"a tool named {spec.name!r} is already registered")
        self._specs[spec.name] = spec
        return spec

    def __getitem__(self, name: str) -> ToolSpec:
        try:
            return self._specs[name]
        except KeyError:
            raise InputError(f"unknown tool {name!r}; valid: {', '.join(sorted(self._specs))}") from None

    def __contains__(self, name: object) -> bool:  # Mapping's would call __getitem__, which raises InputError
        return name in self._specs

    def __iter__(self) -> Iterator[str]:
        return iter(self._specs)

    def __len__(self) -> int:
        return len(self._specs)


TOOLS = _Registry()
"""Every registered reference tool, by name."""


def register_tool(spec: ToolSpec) -> ToolSpec:
    """Add ``spec`` to :data:`TOOLS`; InputError if the name is taken."""
    return TOOLS.register(spec)


def _resolve(spec: ToolSpec, params: Mapping[str, object]) -> dict[str, float]:
    by_name = {p.name: p for p in spec.params}
    unknown = sorted(set(params) - set(by_name))
    if unknown:
        raise InputError(f"{spec.name} has no parameter {unknown[0]!r}; valid: {', '.join(by_name)}")
    values = spec.defaults
    values.update({k: by_name[k].validate(v, spec.name) for k, v in params.items()})
    problem = spec.check(values) if spec.check else None
    if problem:
        raise InputError(f"{spec.name}: {problem}")
    return values


def tool_params(name: str, **params: object) -> dict[str, float]:
    """All parameter values [m, rad] of tool ``name``: its defaults overridden by ``params``, checked as
    :func:`make_tool` checks them, without building the mesh.

    Raises
    ------
    InputError
        Unknown tool or parameter (the message lists the valid ones), a value out of range.
    """
    return _resolve(TOOLS[name], params)


def random_tool_params(name: str, rng: np.random.Generator) -> dict[str, float]:
    """Random plausible parameters for tool ``name``: log-uniform in each parameter's random range.

    Combinations that the tool's ``check`` rejects are redrawn.
    """
    spec = TOOLS[name]
    for _ in range(100):
        values = {
            p.name: float(np.exp(rng.uniform(np.log(p.random_low), np.log(p.random_high))))
            if p.random_low > 0
            else float(rng.uniform(p.random_low, p.random_high))
            for p in spec.params
        }
        if spec.check is None or spec.check(values) is None:
            return values
    raise InputError(
        f"{name}: could not draw parameters that pass its check in 100 tries"
    )  # pragma: no cover


EDGES_PER_LENGTH = 60
"""Default tessellation: no edge longer than the tool's overall length over this number."""


def make_tool(
    name: str, *, rng: np.random.Generator | None = None, max_edge: float | None = None, **params: float
) -> LabelledMesh:
    """Build reference tool ``name``.

    Parameters
    ----------
    name : str
        A key of :data:`TOOLS` (``hammer``, ``spoon``, ...).
    rng : numpy.random.Generator, optional
        When given, the parameters not passed are drawn by :func:`random_tool_params`; otherwise they take
        their defaults.
    max_edge : float, optional
        Longest edge [m] after subdivision (default: overall length / :data:`EDGES_PER_LENGTH`), so that
        faces are small and even, as in scanned or CAD meshes.
    **params : float
        Parameter values [m, rad]; see ``TOOLS[name].params``.

    Returns
    -------
    LabelledMesh
        Closed bodies per component (see the module notes), labels grasp part first.

    Raises
    ------
    InputError
        Unknown tool or parameter (the message lists the valid ones), a value out of range.
    """
    spec = TOOLS[name]
    given = dict(params)
    if rng is not None:
        given = {**random_tool_params(name, rng), **given}
    values = _resolve(spec, given)
    if max_edge is None:
        length = spec.overall_length(values) if spec.overall_length else 0.3
        max_edge = length / EDGES_PER_LENGTH
    elif isinstance(max_edge, bool) or not isinstance(max_edge, int | float) or not max_edge > 0:
        raise InputError(f"max_edge must be a positive length [m], got {max_edge!r}")
    bodies = spec.build(values, float(max_edge))
    mesh = trimesh.util.concatenate([body for body, _ in bodies])
    labels = np.concatenate([np.full(len(body.faces), label, np.int64) for body, label in bodies])
    return LabelledMesh(mesh, labels, spec.components, spec.name, values)


def reference(name: str, **params: float) -> LabelledMesh:
    """Reference tool ``name``: default parameters overridden by ``params`` (see :func:`make_tool`)."""
    return make_tool(name, **params)
