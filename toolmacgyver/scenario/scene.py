"""The scene around the parts: the table, the cameras, the task fixture and the build-loop knobs.

Frozen, self-checking dataclasses like :mod:`.parts`; units are metres, kilograms, newtons, degrees where the
field name says ``_deg``. Fixture positions are xy on the table top, relative to its centre.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np

from . import _validate as check
from ._validate import ScenarioError
from ._validate import set_field as _set
from .parts import DEFAULT_FRICTION

CAMERA_NAME_PATTERN = r"[A-Za-z0-9_]+"
#: Fraction of a bowl's volume that loosely poured spheres can fill (random loose packing is about 0.55).
BEAN_PACKING = 0.5


@dataclass(frozen=True, kw_only=True)
class TableSpec:
    """The table: full ``size`` [m], MuJoCo ``friction`` (sliding, torsional, rolling), ``offset`` [m] of the
    centre of its top surface in the world (robosuite's ``table_offset``)."""

    size: tuple[float, float, float] = (0.8, 0.8, 0.05)
    friction: tuple[float, float, float] = DEFAULT_FRICTION
    offset: tuple[float, float, float] = (0.0, 0.0, 0.8)

    def __post_init__(self) -> None:
        _set(self, "size", check.vector(self.size, "size", 3, gt=0.0))
        _set(self, "friction", check.vector(self.friction, "friction", 3, ge=0.0))
        _set(self, "offset", check.vector(self.offset, "offset", 3))

    @property
    def half_extent_xy(self) -> np.ndarray:
        """``(2,)`` half size [m] of the table top."""
        return np.array(self.size[:2]) / 2.0

    def to_dict(self) -> dict[str, Any]:
        return {"size": list(self.size), "friction": list(self.friction), "offset": list(self.offset)}


@dataclass(frozen=True, kw_only=True)
class CameraSpec:
    """A pinhole camera looking from ``position`` [m, world] at ``look_at`` [m, world], vertical field of view
    ``fovy_deg`` in (0, 180), ``width`` x ``height`` pixels."""

    name: str = "overhead"
    position: tuple[float, float, float] = (0.0, 0.0, 1.75)
    look_at: tuple[float, float, float] = (0.0, 0.0, 0.8)
    fovy_deg: float = 45.0
    width: int = 640
    height: int = 480

    def __post_init__(self) -> None:
        _set(
            self,
            "name",
            check.text(self.name, "name", pattern=CAMERA_NAME_PATTERN, allowed="letters, digits, _"),
        )
        _set(self, "position", check.vector(self.position, "position", 3))
        _set(self, "look_at", check.vector(self.look_at, "look_at", 3))
        if np.linalg.norm(np.subtract(self.look_at, self.position)) < 1e-6:
            raise ScenarioError("equals position", path="look_at", allowed="a point away from the camera")
        _set(self, "fovy_deg", check.real(self.fovy_deg, "fovy_deg", gt=0.0, lt=180.0))
        _set(self, "width", check.integer(self.width, "width", ge=1, le=8192))
        _set(self, "height", check.integer(self.height, "height", ge=1, le=8192))

    def to_dict(self) -> dict[str, Any]:
        return {
            "name": self.name,
            "position": list(self.position),
            "look_at": list(self.look_at),
            "fovy_deg": self.fovy_deg,
            "width": self.width,
            "height": self.height,
        }


@dataclass(frozen=True, kw_only=True)
class NailFixture:
    """Hammer test: a nail standing in a block.

    ``block_size`` (3,) half extents [m] of the block; the nail (``nail_radius``, ``nail_length`` [m]) stands
    upright in the block's centre with ``nail_exposed`` [m] above its top; it slides into the block when a
    blow exceeds ``nail_friction`` [N], its holding friction. Success: driven ``success_depth`` [m] further.
    """

    position: tuple[float, float]
    type: Literal["nail"] = "nail"
    block_size: tuple[float, float, float] = (0.04, 0.04, 0.03)
    nail_radius: float = 0.003
    nail_length: float = 0.06
    nail_exposed: float = 0.03
    nail_friction: float = 10.0
    success_depth: float = 0.01

    def __post_init__(self) -> None:
        check.literal(self.type, "type", ("nail",))
        _set(self, "position", check.vector(self.position, "position", 2))
        _set(self, "block_size", check.vector(self.block_size, "block_size", 3, gt=0.0))
        _set(
            self,
            "nail_radius",
            check.real(self.nail_radius, "nail_radius", gt=0.0, lt=min(self.block_size[:2])),
        )
        _set(self, "nail_length", check.real(self.nail_length, "nail_length", gt=0.0))
        _set(self, "nail_exposed", check.real(self.nail_exposed, "nail_exposed", gt=0.0, lt=self.nail_length))
        _set(self, "nail_friction", check.real(self.nail_friction, "nail_friction", gt=0.0))
        _set(
            self,
            "success_depth",
            check.real(self.success_depth, "success_depth", gt=0.0, le=self.nail_exposed),
        )

    def footprint(self) -> tuple[np.ndarray, np.ndarray]:
        """``(lo, hi)`` (2,) [m] of the fixture on the table, relative to its centre."""
        half = np.array(self.block_size[:2])
        return np.array(self.position) - half, np.array(self.position) + half

    def to_dict(self) -> dict[str, Any]:
        return {
            "type": self.type,
            "position": list(self.position),
            "block_size": list(self.block_size),
            "nail_radius": self.nail_radius,
            "nail_length": self.nail_length,
            "nail_exposed": self.nail_exposed,
            "nail_friction": self.nail_friction,
            "success_depth": self.success_depth,
        }


@dataclass(frozen=True, kw_only=True)
class BowlFixture:
    """Spoon test: an open cylindrical bowl (inner ``radius``, inner ``depth``, ``wall_thickness`` [m])
    holding ``beans`` spheres of ``bean_radius`` [m] and ``bean_mass`` [kg]. Success: at least
    ``success_beans`` beans carried in the scoop above the bowl's rim."""

    position: tuple[float, float]
    type: Literal["bowl"] = "bowl"
    radius: float = 0.07
    depth: float = 0.04
    wall_thickness: float = 0.004
    beans: int = 12
    bean_radius: float = 0.008
    bean_mass: float = 0.002
    success_beans: int = 3

    def __post_init__(self) -> None:
        check.literal(self.type, "type", ("bowl",))
        _set(self, "position", check.vector(self.position, "position", 2))
        _set(self, "radius", check.real(self.radius, "radius", gt=0.0))
        _set(self, "depth", check.real(self.depth, "depth", gt=0.0))
        _set(self, "wall_thickness", check.real(self.wall_thickness, "wall_thickness", gt=0.0))
        _set(self, "beans", check.integer(self.beans, "beans", ge=10))
        _set(self, "bean_radius", check.real(self.bean_radius, "bean_radius", gt=0.0, lt=self.radius / 2.0))
        _set(self, "bean_mass", check.real(self.bean_mass, "bean_mass", gt=0.0))
        _set(self, "success_beans", check.integer(self.success_beans, "success_beans", ge=1, le=self.beans))
        beans_volume = self.beans * 4.0 / 3.0 * math.pi * self.bean_radius**3
        capacity = BEAN_PACKING * math.pi * self.radius**2 * self.depth
        if beans_volume > capacity:
            raise ScenarioError(
                f"{self.beans} beans of radius {self.bean_radius:g} m ({beans_volume * 1e6:.0f} cm^3) "
                "do not fit in the bowl",
                path="beans",
                allowed=f"a total bean volume <= {BEAN_PACKING:g} x the bowl's ({capacity * 1e6:.0f} cm^3)",
            )

    def footprint(self) -> tuple[np.ndarray, np.ndarray]:
        """``(lo, hi)`` (2,) [m] of the fixture on the table, relative to its centre."""
        outer = self.radius + self.wall_thickness
        return np.array(self.position) - outer, np.array(self.position) + outer

    def to_dict(self) -> dict[str, Any]:
        return {
            "type": self.type,
            "position": list(self.position),
            "radius": self.radius,
            "depth": self.depth,
            "wall_thickness": self.wall_thickness,
            "beans": self.beans,
            "bean_radius": self.bean_radius,
            "bean_mass": self.bean_mass,
            "success_beans": self.success_beans,
        }


@dataclass(frozen=True, kw_only=True)
class LettuceFixture:
    """Spatula test: a piece of lettuce (a leaf of half extents ``size`` [m], ``mass`` [kg], MuJoCo
    ``friction``) on the table, arched on two ribs (cylinders of radius ``rib_radius`` [m] along its x axis,
    under its long edges), so its middle stands clear of the table and a blade can slide under it.
    Success: lifted at least ``success_height`` [m], resting on the tool."""

    position: tuple[float, float]
    type: Literal["lettuce"] = "lettuce"
    size: tuple[float, float, float] = (0.04, 0.05, 0.0015)
    mass: float = 0.01
    friction: tuple[float, float, float] = DEFAULT_FRICTION
    rib_radius: float = 0.004
    success_height: float = 0.05

    def __post_init__(self) -> None:
        check.literal(self.type, "type", ("lettuce",))
        _set(self, "position", check.vector(self.position, "position", 2))
        _set(self, "size", check.vector(self.size, "size", 3, gt=0.0))
        _set(self, "mass", check.real(self.mass, "mass", gt=0.0))
        _set(self, "friction", check.vector(self.friction, "friction", 3, ge=0.0))
        _set(self, "rib_radius", check.real(self.rib_radius, "rib_radius", ge=0.0))
        _set(self, "success_height", check.real(self.success_height, "success_height", gt=0.0))

    def footprint(self) -> tuple[np.ndarray, np.ndarray]:
        """``(lo, hi)`` (2,) [m] of the fixture on the table, relative to its centre."""
        half = np.array(self.size[:2])
        return np.array(self.position) - half, np.array(self.position) + half

    def to_dict(self) -> dict[str, Any]:
        return {
            "type": self.type,
            "position": list(self.position),
            "size": list(self.size),
            "mass": self.mass,
            "friction": list(self.friction),
            "rib_radius": self.rib_radius,
            "success_height": self.success_height,
        }


FixtureSpec = NailFixture | BowlFixture | LettuceFixture
#: Fixture class per ``fixture.type``.
FIXTURE_TYPES: dict[str, type] = {"nail": NailFixture, "bowl": BowlFixture, "lettuce": LettuceFixture}


@dataclass(frozen=True, kw_only=True)
class BuildSpec:
    """Knobs of the build loop: two magnets engage within ``capture_distance`` [m] when their axes are
    anti-parallel within ``capture_angle_deg`` [deg]; at most ``max_attempts`` attempts are made (one per
    construction with known attachments; with unknown ones, where each construction is tried at several
    places, :data:`toolmacgyver.build.UNKNOWN_ATTEMPTS_FACTOR` times as many)."""

    capture_distance: float = 0.015
    capture_angle_deg: float = 30.0
    max_attempts: int = 8

    def __post_init__(self) -> None:
        _set(self, "capture_distance", check.real(self.capture_distance, "capture_distance", gt=0.0, le=0.1))
        _set(
            self,
            "capture_angle_deg",
            check.real(self.capture_angle_deg, "capture_angle_deg", gt=0.0, le=90.0),
        )
        _set(self, "max_attempts", check.integer(self.max_attempts, "max_attempts", ge=1))

    def to_dict(self) -> dict[str, Any]:
        return {
            "capture_distance": self.capture_distance,
            "capture_angle_deg": self.capture_angle_deg,
            "max_attempts": self.max_attempts,
        }
