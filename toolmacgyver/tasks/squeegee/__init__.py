"""The squeegee (issue 19): beads lie in a lane across the table; the built squeegee's blade comes down behind
them and pushes them along the table into a goal region beyond.

What matters is the blade: it moves only the beads in its own width, so a blade narrower than the lane leaves
the others where they lay, and it must stay on the table, or the beads pass under it.

Success: at least ``success_beads`` beads inside the goal region, swept there by a tool whose magnet joint is
engaged.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Literal

import numpy as np

from ...scenario import _validate as check
from ...scenario._validate import ScenarioError
from ...scenario._validate import set_field as _set
from .. import ToolTask, register


@dataclass(frozen=True, kw_only=True)
class BeadsSpec:
    """Squeegee test: ``beads`` spheres of ``bead_radius`` [m] and ``bead_mass`` [kg] lie in ``rows`` rows across
    a lane of half extents ``lane_size`` [m] centred at ``position`` (xy on the table, relative to its centre);
    the goal is the rectangle of half extents ``goal_size`` [m] around ``goal_position``. Success: at least
    ``success_beads`` bead centres inside the goal."""

    position: tuple[float, float]
    goal_position: tuple[float, float]
    type: Literal["beads"] = "beads"
    lane_size: tuple[float, float] = (0.02, 0.09)
    beads: int = 10
    rows: int = 2
    bead_radius: float = 0.006
    bead_mass: float = 0.003
    goal_size: tuple[float, float] = (0.06, 0.13)
    success_beads: int = 8

    def __post_init__(self) -> None:
        check.literal(self.type, "type", ("beads",))
        _set(self, "position", check.vector(self.position, "position", 2))
        _set(self, "goal_position", check.vector(self.goal_position, "goal_position", 2))
        _set(self, "lane_size", check.vector(self.lane_size, "lane_size", 2, gt=0.0))
        _set(self, "beads", check.integer(self.beads, "beads", ge=1, le=200))
        _set(self, "rows", check.integer(self.rows, "rows", ge=1, le=self.beads))
        _set(self, "bead_radius", check.real(self.bead_radius, "bead_radius", gt=0.0, lt=min(self.lane_size)))
        _set(self, "bead_mass", check.real(self.bead_mass, "bead_mass", gt=0.0))
        _set(self, "goal_size", check.vector(self.goal_size, "goal_size", 2, gt=0.0))
        _set(self, "success_beads", check.integer(self.success_beads, "success_beads", ge=1, le=self.beads))
        if self.rows * 2 * self.bead_radius > 2 * self.lane_size[0]:
            raise ScenarioError(
                f"{self.rows} rows of beads of radius {self.bead_radius:g} m do not fit along the lane",
                path="rows",
                allowed=f"at most {int(self.lane_size[0] / self.bead_radius)} rows",
            )
        per_row = -(-self.beads // self.rows)
        if per_row * 2 * self.bead_radius > 2 * self.lane_size[1]:
            raise ScenarioError(
                f"{per_row} beads of radius {self.bead_radius:g} m do not fit in a row across the lane",
                path="beads",
                allowed=f"at most {int(self.lane_size[1] / self.bead_radius)} beads per row",
            )
        lane_lo, lane_hi = self._lane()
        goal, half = np.array(self.goal_position), np.array(self.goal_size)
        if np.all(lane_hi > goal - half) and np.all(lane_lo < goal + half):
            raise ScenarioError(
                "the lane and the goal overlap", path="goal_position", allowed="a goal apart from the lane"
            )

    def _lane(self) -> tuple[np.ndarray, np.ndarray]:
        centre, half = np.array(self.position), np.array(self.lane_size)
        return centre - half, centre + half

    def footprint(self) -> tuple[np.ndarray, np.ndarray]:
        """``(lo, hi)`` (2,) [m] of the lane and the goal together, relative to the table's centre."""
        lane_lo, lane_hi = self._lane()
        goal, half = np.array(self.goal_position), np.array(self.goal_size)
        return np.minimum(lane_lo, goal - half), np.maximum(lane_hi, goal + half)

    def to_dict(self) -> dict[str, Any]:
        return {
            "type": self.type,
            "position": list(self.position),
            "goal_position": list(self.goal_position),
            "lane_size": list(self.lane_size),
            "beads": self.beads,
            "rows": self.rows,
            "bead_radius": self.bead_radius,
            "bead_mass": self.bead_mass,
            "goal_size": list(self.goal_size),
            "success_beads": self.success_beads,
        }


TASK = register(
    ToolTask(
        name="sweep_beads",
        fixture_type="beads",
        fixture_spec=BeadsSpec,
        fixture=f"{__name__}.fixture:BeadsFixture",
        test=f"{__name__}.motion:sweep_beads",
        env_name="ToolConstructionSqueegee",
        scenario="squeegee",
        summary=(
            "Build a squeegee from a handle and a blade; test it by pushing beads into a goal "
            "(``tasks/squeegee.toml``)."
        ),
        needs_engaged_joint=True,
    )
)
