"""Candidate parts: geometry, mass, start pose range and magnets (the paper's C = {c1..cn} and A).

Each dataclass is frozen and checks itself when built; its error paths are relative to itself
(``"magnets[0].axis"``) and the loader puts the part's place in the file in front (``parts[2].``).
Units: metres, kilograms, newtons; angles in degrees where the name says ``_deg``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Literal, get_args

import numpy as np

from .. import rotations
from . import _geometry as geo
from . import _validate as check
from ._validate import ScenarioError
from ._validate import set_field as _set
from .magnet import MagnetSpec, check_magnet_on_surface
from .placement import PlacementSpec

Geometry = Literal["box", "cylinder", "capsule", "ellipsoid", "composite", "mesh", "scoop", "plate"]
GEOMETRIES: tuple[str, ...] = get_args(Geometry)
#: Number of values in ``size`` per primitive geometry (half extents, or radius and half length).
SIZE_ARITY = {"box": 3, "plate": 3, "ellipsoid": 3, "cylinder": 2, "capsule": 2}
MESH_SUFFIXES = (".stl", ".obj", ".ply", ".off", ".glb", ".gltf")
PART_ID_PATTERN = r"[A-Za-z0-9_]+"

DEFAULT_FRICTION = (1.0, 0.005, 0.0001)
DEFAULT_COLOR = (0.76, 0.60, 0.42, 1.0)


@dataclass(frozen=True, kw_only=True)
class BoxSpec:
    """One box of a ``composite`` part: half extents [m], centre [m], orientation [deg], in the part frame."""

    half_size: tuple[float, float, float]
    position: tuple[float, float, float] = (0.0, 0.0, 0.0)
    euler_deg: tuple[float, float, float] = (0.0, 0.0, 0.0)

    def __post_init__(self) -> None:
        _set(self, "half_size", check.vector(self.half_size, "half_size", 3, gt=0.0))
        _set(self, "position", check.vector(self.position, "position", 3))
        _set(self, "euler_deg", check.vector(self.euler_deg, "euler_deg", 3))

    def rotation(self) -> np.ndarray:
        """``(3, 3)`` part_from_box rotation."""
        return rotations.matrix_from_euler_deg(self.euler_deg)

    def to_dict(self) -> dict[str, Any]:
        return {
            "half_size": list(self.half_size),
            "position": list(self.position),
            "euler_deg": list(self.euler_deg),
        }


@dataclass(frozen=True, kw_only=True)
class ScoopSpec:
    """A concave bowl (spherical-cap shell, opening +z, rim centre at the part origin).

    ``radius`` [m] of the rim (inner surface), ``depth`` [m] from the rim plane to the lowest inner point
    (``0 < depth <= radius``; ``depth == radius`` is a hemisphere), wall ``thickness`` [m] (< depth).
    """

    radius: float
    depth: float
    thickness: float

    def __post_init__(self) -> None:
        _set(self, "radius", check.real(self.radius, "radius", gt=0.0))
        _set(self, "depth", check.real(self.depth, "depth", gt=0.0, le=self.radius))
        _set(self, "thickness", check.real(self.thickness, "thickness", gt=0.0, lt=self.depth))

    @property
    def sphere_radius(self) -> float:
        """Radius [m] of the inner sphere."""
        return geo.scoop_sphere(self.radius, self.depth)[0]

    @property
    def rim_radius(self) -> float:
        """Outer radius [m] of the rim."""
        return geo.scoop_rim_radius(self.radius, self.depth, self.thickness)

    def to_mesh(self, *, segments: int = 32, rings: int = 8):
        """The shell as a closed ``trimesh.Trimesh`` in the part frame (e.g. for convex decomposition)."""
        import trimesh

        vertices, faces = geo.scoop_mesh_arrays(
            self.radius, self.depth, self.thickness, segments=segments, rings=rings
        )
        return trimesh.Trimesh(vertices=vertices, faces=faces, process=True)

    def to_dict(self) -> dict[str, Any]:
        return {"radius": self.radius, "depth": self.depth, "thickness": self.thickness}


@dataclass(frozen=True, kw_only=True)
class PartSpec:
    """A candidate part c_i: geometry, mass, contact friction, colour, start pose range and magnets.

    Parameters
    ----------
    id : str
        ``[A-Za-z0-9_]+``, unique in the scenario (the paper's A, B, C, D).
    geometry : Geometry
        ``box``, ``plate``, ``ellipsoid`` (``size`` = half extents [m]), ``cylinder``, ``capsule``
        (``size = [radius, half_length]`` [m], axis along part z), ``composite`` (``boxes``), ``scoop``
        (``scoop``), ``mesh`` (``mesh`` path relative to the spec file, times ``mesh_scale``).
    density, mass : float
        Exactly one: [kg/m^3] or [kg].
    friction : (3,) float
        MuJoCo sliding, torsional, rolling friction.
    color : (4,) float
        RGBA in [0, 1].
    placement : PlacementSpec
    magnets : tuple of MagnetSpec
        Each within ``MAGNET_SURFACE_TOL`` of the surface, its axis within ``MAGNET_AXIS_TOL_DEG`` of the
        outward normal (checked here for every geometry but ``mesh``, which the scenario checks against the
        mesh's bounding box once it knows where the file is).
    """

    id: str
    geometry: Geometry
    placement: PlacementSpec
    size: tuple[float, ...] | None = None
    boxes: tuple[BoxSpec, ...] = ()
    scoop: ScoopSpec | None = None
    mesh: str | None = None
    mesh_scale: float = 1.0
    density: float | None = None
    mass: float | None = None
    friction: tuple[float, float, float] = DEFAULT_FRICTION
    color: tuple[float, float, float, float] = DEFAULT_COLOR
    magnets: tuple[MagnetSpec, ...] = field(default=())

    def __post_init__(self) -> None:
        _set(self, "id", check.text(self.id, "id", pattern=PART_ID_PATTERN, allowed="letters, digits, _"))
        _set(self, "geometry", check.literal(self.geometry, "geometry", GEOMETRIES))
        self._check_shape_fields()
        if (self.density is None) == (self.mass is None):
            got = "both" if self.density is not None else "neither"
            raise ScenarioError(
                f"got {got} of density and mass", path="density", allowed="exactly one of density, mass"
            )
        if self.density is not None:
            _set(self, "density", check.real(self.density, "density", gt=0.0))
        if self.mass is not None:
            _set(self, "mass", check.real(self.mass, "mass", gt=0.0))
        _set(self, "friction", check.vector(self.friction, "friction", 3, ge=0.0))
        _set(self, "color", check.vector(self.color, "color", 4, ge=0.0, le=1.0))
        if not isinstance(self.placement, PlacementSpec):
            raise ScenarioError(
                f"got {type(self.placement).__name__}", path="placement", allowed="a PlacementSpec"
            )
        _set(self, "magnets", _instances(self.magnets, MagnetSpec, "magnets"))
        if self.geometry != "mesh":
            for i, magnet in enumerate(self.magnets):
                check_magnet_on_surface(magnet, self.surface, f"magnets[{i}]")

    def _check_shape_fields(self) -> None:
        g = self.geometry
        if g in SIZE_ARITY:
            n = SIZE_ARITY[g]
            if self.size is None:
                raise ScenarioError(f"geometry {g!r} needs size", path="size", allowed=_size_help(g))
            _set(self, "size", check.vector(self.size, "size", n, gt=0.0))
            if g == "plate" and self.size[2] > min(self.size[0], self.size[1]):
                raise ScenarioError(
                    f"half thickness {self.size[2]:g} is not the smallest half extent",
                    path="size",
                    allowed="[hx, hy, hz] with hz <= hx, hy (a plate is flat in its part z)",
                )
        elif self.size is not None:
            raise ScenarioError(f"size is not used with geometry {g!r}", path="size", allowed=_size_help(g))
        _set(self, "boxes", _instances(self.boxes, BoxSpec, "boxes"))
        if (g == "composite") != bool(self.boxes):
            problem = (
                "geometry 'composite' needs at least one box" if g == "composite" else f"unused by {g!r}"
            )
            raise ScenarioError(
                problem, path="boxes", allowed="[[parts.boxes]] only with geometry 'composite'"
            )
        if (g == "scoop") != (self.scoop is not None):
            problem = "geometry 'scoop' needs a scoop table" if g == "scoop" else f"unused by {g!r}"
            raise ScenarioError(
                problem, path="scoop", allowed="scoop = {radius, depth, thickness} with 'scoop'"
            )
        if self.scoop is not None and not isinstance(self.scoop, ScoopSpec):
            raise ScenarioError(f"got {type(self.scoop).__name__}", path="scoop", allowed="a ScoopSpec")
        if (g == "mesh") != (self.mesh is not None):
            problem = "geometry 'mesh' needs a mesh file" if g == "mesh" else f"unused by {g!r}"
            raise ScenarioError(problem, path="mesh", allowed="a mesh path only with geometry 'mesh'")
        if self.mesh is not None:
            mesh = check.text(self.mesh, "mesh", allowed="a mesh file path")
            if not mesh.lower().endswith(MESH_SUFFIXES):
                raise ScenarioError(
                    f"got {mesh!r}", path="mesh", allowed="a file ending " + ", ".join(MESH_SUFFIXES)
                )
        _set(self, "mesh_scale", check.real(self.mesh_scale, "mesh_scale", gt=0.0))
        if g != "mesh" and self.mesh_scale != 1.0:
            raise ScenarioError(
                f"unused by {g!r}", path="mesh_scale", allowed="mesh_scale only with geometry 'mesh'"
            )

    # -- derived geometry ------------------------------------------------------------------------------------
    @property
    def volume(self) -> float | None:
        """Material volume [m^3]; ``None`` for a mesh. Overlapping composite boxes count twice, as in MuJoCo,
        where each geom carries its own mass."""
        g, s = self.geometry, self.size
        if g in ("box", "plate"):
            return 8.0 * s[0] * s[1] * s[2]
        if g == "ellipsoid":
            return 4.0 / 3.0 * math.pi * s[0] * s[1] * s[2]
        if g == "cylinder":
            return math.pi * s[0] ** 2 * 2.0 * s[1]
        if g == "capsule":
            return math.pi * s[0] ** 2 * 2.0 * s[1] + 4.0 / 3.0 * math.pi * s[0] ** 3
        if g == "composite":
            return sum(8.0 * math.prod(box.half_size) for box in self.boxes)
        if g == "scoop":
            return geo.scoop_volume(self.scoop.radius, self.scoop.depth, self.scoop.thickness)
        return None

    @property
    def mass_estimate(self) -> float | None:
        """``mass``, or ``density * volume`` [kg]; ``None`` for a mesh given by density."""
        if self.mass is not None:
            return self.mass
        volume = self.volume
        return None if volume is None else self.density * volume

    def local_bounds(self, mesh_bounds: tuple | None = None) -> tuple[np.ndarray, np.ndarray]:
        """``(lo, hi)`` ``(3,)`` corners [m] of the part's axis-aligned bounding box in its part frame.

        A mesh part needs ``mesh_bounds`` (see :meth:`Scenario.mesh_bounds`).
        """
        g, s = self.geometry, self.size
        if g in ("box", "plate", "ellipsoid"):
            half = np.array(s)
        elif g == "cylinder":
            half = np.array([s[0], s[0], s[1]])
        elif g == "capsule":
            half = np.array([s[0], s[0], s[1] + s[0]])
        elif g == "composite":
            return geo.composite_bounds(self.boxes)
        elif g == "scoop":
            rim = self.scoop.rim_radius
            return np.array([-rim, -rim, -(self.scoop.depth + self.scoop.thickness)]), np.array(
                [rim, rim, 0.0]
            )
        else:
            if mesh_bounds is None:
                raise ScenarioError(
                    "a mesh part's bounds need mesh_bounds", path="mesh", allowed="mesh_bounds="
                )
            lo, hi = (np.asarray(b, dtype=float) for b in mesh_bounds)
            return lo, hi
        return -half, half

    def surface(self, point, mesh_bounds: tuple | None = None) -> tuple[float, np.ndarray]:
        """Signed distance [m] (< 0 inside) from ``point`` (3,) [m, part frame] to the surface, and the
        outward unit normal ``(3,)`` of the nearest surface (a mesh is taken as its bounding box)."""
        p = np.asarray(point, dtype=float)
        g, s = self.geometry, self.size
        if g in ("box", "plate"):
            return geo.box_sdf(p, np.array(s))
        if g == "ellipsoid":
            return geo.ellipsoid_sdf(p, np.array(s))
        if g == "cylinder":
            return geo.cylinder_sdf(p, s[0], s[1])
        if g == "capsule":
            return geo.capsule_sdf(p, s[0], s[1])
        if g == "composite":
            return geo.composite_sdf(p, self.boxes)
        if g == "scoop":
            return geo.scoop_sdf(p, self.scoop.radius, self.scoop.depth, self.scoop.thickness)
        lo, hi = self.local_bounds(mesh_bounds)
        return geo.box_sdf(p - (lo + hi) / 2.0, (hi - lo) / 2.0)

    def rest_height(self, yaw_deg: float = 0.0, mesh_bounds: tuple | None = None) -> float:
        """Height [m] of the part origin above the table top when resting on it (lowest bounding point)."""
        lo, _ = geo.rotated_bounds(*self.local_bounds(mesh_bounds), self.placement.rotation(yaw_deg))
        return float(-lo[2])

    def height(self, mesh_bounds: tuple | None = None) -> float:
        """How high [m] the part stands on the table at rest (its resting orientation; yaw does not change it)."""
        lo, hi = geo.rotated_bounds(*self.local_bounds(mesh_bounds), self.placement.rotation(0.0))
        return float(hi[2] - lo[2])

    def footprint(self, mesh_bounds: tuple | None = None) -> tuple[np.ndarray, np.ndarray]:
        """``(lo, hi)`` ``(2,)`` [m]: the xy box, relative to the table centre, that the part may cover at any
        start pose of its placement ranges."""
        place = self.placement
        yaws = np.linspace(place.yaw_deg[0], place.yaw_deg[1], 65)
        local = self.local_bounds(mesh_bounds)
        boxes = [geo.rotated_bounds(*local, place.rotation(yaw)) for yaw in yaws]
        lo = np.min([b[0][:2] for b in boxes], axis=0) + np.array([place.x[0], place.y[0]])
        hi = np.max([b[1][:2] for b in boxes], axis=0) + np.array([place.x[1], place.y[1]])
        return lo, hi

    def start_pose(
        self, rng: np.random.Generator, *, table_top, mesh_bounds: tuple | None = None
    ) -> tuple[np.ndarray, np.ndarray]:
        """A start pose drawn with ``rng``: ``(position (3,) [m], quat_wxyz (4,))`` of the part frame in the
        world, resting on the table top whose centre is ``table_top`` (3,) [m] (``TableSpec.offset``)."""
        x, y, yaw = self.placement.sample(rng)
        top = np.asarray(table_top, dtype=float)
        z = top[2] + self.rest_height(yaw, mesh_bounds)
        position = np.array([top[0] + x, top[1] + y, z])
        return position, rotations.quat_from_matrix(
            self.placement.rotation(yaw),
            arithmetic="shepperd",  # bit for bit the start poses of the seeded builds
        )

    def to_dict(self) -> dict[str, Any]:
        out: dict[str, Any] = {"id": self.id, "geometry": self.geometry}
        if self.size is not None:
            out["size"] = list(self.size)
        if self.boxes:
            out["boxes"] = [box.to_dict() for box in self.boxes]
        if self.scoop is not None:
            out["scoop"] = self.scoop.to_dict()
        if self.mesh is not None:
            out["mesh"] = self.mesh
            out["mesh_scale"] = self.mesh_scale
        out["density" if self.density is not None else "mass"] = (
            self.density if self.density is not None else self.mass
        )
        out["friction"] = list(self.friction)
        out["color"] = list(self.color)
        out["placement"] = self.placement.to_dict()
        out["magnets"] = [magnet.to_dict() for magnet in self.magnets]
        return out


def _size_help(geometry: str) -> str:
    if geometry in ("box", "plate", "ellipsoid"):
        return "size = [hx, hy, hz], half extents > 0 [m]"
    if geometry in ("cylinder", "capsule"):
        return "size = [radius, half_length] > 0 [m], axis along part z"
    return "no size: composite uses [[parts.boxes]], scoop uses scoop = {...}, mesh uses mesh = '...'"


def _instances(values: Any, cls: type, path: str) -> tuple:
    if not isinstance(values, list | tuple):
        raise ScenarioError(f"got {type(values).__name__}", path=path, allowed=f"a list of {cls.__name__}")
    for i, value in enumerate(values):
        if not isinstance(value, cls):
            raise ScenarioError(
                f"got {type(value).__name__}", path=f"{path}[{i}]", allowed=f"a {cls.__name__}"
            )
    return tuple(values)
