"""Start poses of a part on the table: uniform ranges for seeded variation."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from .. import rotations
from . import _validate as check
from ._validate import ScenarioError
from ._validate import set_field as _set


@dataclass(frozen=True, kw_only=True)
class PlacementSpec:
    """Where a part starts on the table: uniform ranges, xy relative to the table top's centre.

    ``x``, ``y`` : ``(min, max)`` [m]; ``yaw_deg`` : ``(min, max)`` [deg] about the world z axis, applied
    after ``euler_deg``, the fixed resting orientation of the part frame (``[0, 90, 0]`` lays a cylinder
    down along x).
    """

    x: tuple[float, float]
    y: tuple[float, float]
    yaw_deg: tuple[float, float] = (0.0, 0.0)
    euler_deg: tuple[float, float, float] = (0.0, 0.0, 0.0)

    def __post_init__(self) -> None:
        _set(self, "x", check.interval(self.x, "x"))
        _set(self, "y", check.interval(self.y, "y"))
        _set(self, "yaw_deg", check.interval(self.yaw_deg, "yaw_deg"))
        if self.yaw_deg[1] - self.yaw_deg[0] > 360.0:
            raise ScenarioError(
                f"spans {self.yaw_deg}", path="yaw_deg", allowed="a range at most 360 deg wide"
            )
        _set(self, "euler_deg", check.vector(self.euler_deg, "euler_deg", 3))

    def rotation(self, yaw_deg: float = 0.0) -> np.ndarray:
        """``(3, 3)`` world_from_part rotation for a sampled ``yaw_deg``: ``Rz(yaw) @ R(euler_deg)``."""
        return rotations.matrix_from_euler_deg((0.0, 0.0, yaw_deg)) @ rotations.matrix_from_euler_deg(
            self.euler_deg
        )

    def sample(self, rng: np.random.Generator) -> tuple[float, float, float]:
        """``(x, y, yaw_deg)`` drawn uniformly from the ranges with ``rng``."""
        low = np.array([self.x[0], self.y[0], self.yaw_deg[0]])
        high = np.array([self.x[1], self.y[1], self.yaw_deg[1]])
        x, y, yaw = rng.uniform(low, high)
        return float(x), float(y), float(yaw)

    def to_dict(self) -> dict[str, Any]:
        return {
            "x": list(self.x),
            "y": list(self.y),
            "yaw_deg": list(self.yaw_deg),
            "euler_deg": list(self.euler_deg),
        }
