"""The spoon (paper, section VI): a bowl of beans; the built spoon digs into the heap and lifts beans out.

Success: ``success_beans`` beans carried on the tool above the bowl's rim.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np

from ...scenario import _validate as check
from ...scenario._validate import ScenarioError
from ...scenario._validate import set_field as _set
from .. import ToolTask, register

#: Fraction of a bowl's volume that loosely poured spheres can fill (random loose packing is about 0.55).
BEAN_PACKING = 0.5
#: The test dips the scoop pitched this much [deg] towards the drag (see :mod:`.motion`).
SCOOP_PITCH_DEG = 35.0


@dataclass(frozen=True, kw_only=True)
class BowlSpec:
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


TASK = register(
    ToolTask(
        name="scoop",
        fixture_type="bowl",
        fixture_spec=BowlSpec,
        fixture=f"{__name__}.fixture:BowlFixture",
        test=f"{__name__}.motion:scoop",
        env_name="ToolConstructionSpoon",
        scenario="spoon",
        predict=f"{__name__}.predict:predict_scoop",
        summary="Build a spoon from two handles and two scoops; test it by scooping beans (``tasks/spoon.toml``).",
    )
)
