"""The scene around the parts: the table, the cameras and the build-loop knobs (each task's fixture spec is the
task's own: :mod:`toolmacgyver.tasks`).

Frozen, self-checking dataclasses like :mod:`.parts`; units are metres, kilograms, newtons, degrees where the
field name says ``_deg``. Fixture positions are xy on the table top, relative to its centre.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from . import _validate as check
from ._validate import ScenarioError
from ._validate import set_field as _set
from .parts import DEFAULT_FRICTION

CAMERA_NAME_PATTERN = r"[A-Za-z0-9_]+"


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
        if self.size[2] > self.offset[2]:
            raise ScenarioError(
                f"a top {self.size[2]:g} m thick reaches below the floor (the top's surface is "
                f"{self.offset[2]:g} m up)",
                path="size",
                allowed=f"a thickness size[2] <= offset[2] = {self.offset[2]:g} m",
            )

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
