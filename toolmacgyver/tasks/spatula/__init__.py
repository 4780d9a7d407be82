"""The spatula (paper, section VI): a lettuce leaf on the table; the built spatula slides under it and lifts.

Success: the leaf lifted ``success_height`` while it rests on the tool (touching neither table nor fingers).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Literal

import numpy as np

from ...scenario import _validate as check
from ...scenario._validate import set_field as _set
from ...scenario.parts import DEFAULT_FRICTION
from .. import ToolTask, register


@dataclass(frozen=True, kw_only=True)
class LettuceSpec:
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


TASK = register(
    ToolTask(
        name="lift",
        fixture_type="lettuce",
        fixture_spec=LettuceSpec,
        fixture=f"{__name__}.fixture:LettuceFixture",
        test=f"{__name__}.motion:slide_and_lift",
        env_name="ToolConstructionSpatula",
        scenario="spatula",
        predict=f"{__name__}.predict:predict_lift",
        summary=(
            "Build a spatula from three handles and a flat piece; test it by lifting lettuce (``tasks/spatula.toml``)."
        ),
    )
)
