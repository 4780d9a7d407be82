"""The screwdriver (issue 19): a slotted screw head on a post; the built screwdriver turns it a quarter turn.

The screw is a head on a vertical hinge held by friction (``turn_torque`` [N m]), with a slot across its top
between two jaws. A blade turns it only from inside the slot (the head's surface is slippery, so a blade
resting on the jaws slides over them), and only if the magnet joint carries the torque. Success: turned
``success_angle_deg`` by a tool whose magnet joint is engaged at the end (a handle alone cannot enter the slot
anyway, but a tool must be built).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Literal

import numpy as np

from ...scenario import _validate as check
from ...scenario._validate import set_field as _set
from .. import ToolTask, register

#: The screw head's surface friction by default (MuJoCo sliding, torsional, rolling): slippery, so that only
#: a blade in the slot, pushing on the jaws' sides, turns it.
SCREW_FRICTION = (0.1, 0.005, 0.0001)
#: Each jaw's half length along the slot, as a fraction of the head's radius (its corners stand 1.25 radii
#: from the axis).
JAW_HALF_LENGTH = 0.75


@dataclass(frozen=True, kw_only=True)
class ScrewSpec:
    """Screwdriver test: a slotted screw head on a post standing on the table.

    The head, a disc of ``head_radius`` [m] whose top (the slot's floor) is ``head_height`` [m] above the
    table, turns about the vertical against the friction torque ``turn_torque`` [N m] (MuJoCo
    ``frictionloss``: a torque below it does not turn the screw). Two jaws stand ``slot_depth`` [m] high on
    the head, ``slot_width`` [m] apart; the slot runs at ``slot_yaw_deg`` [deg] from the world x axis at the
    start. ``friction`` is the head's surface friction (MuJoCo sliding, torsional, rolling). Success: turned
    at least ``success_angle_deg`` [deg], either way.
    """

    position: tuple[float, float]
    type: Literal["screw"] = "screw"
    head_radius: float = 0.02
    head_height: float = 0.04
    slot_width: float = 0.006
    slot_depth: float = 0.005
    slot_yaw_deg: float = 0.0
    turn_torque: float = 0.05
    friction: tuple[float, float, float] = SCREW_FRICTION
    success_angle_deg: float = 90.0

    def __post_init__(self) -> None:
        check.literal(self.type, "type", ("screw",))
        _set(self, "position", check.vector(self.position, "position", 2))
        _set(self, "head_radius", check.real(self.head_radius, "head_radius", gt=0.0))
        # Narrower than the head's radius: each jaw is then at least half the slot's width.
        _set(
            self,
            "slot_width",
            check.real(self.slot_width, "slot_width", gt=0.0, lt=self.head_radius),
        )
        _set(self, "slot_depth", check.real(self.slot_depth, "slot_depth", gt=0.0))
        # The head is a disc at least as thick as the slot is deep, on a post: its top stands above that.
        _set(
            self,
            "head_height",
            check.real(self.head_height, "head_height", gt=2 * self.slot_depth),
        )
        _set(
            self,
            "slot_yaw_deg",
            check.real(self.slot_yaw_deg, "slot_yaw_deg", ge=-180.0, le=180.0),
        )
        _set(self, "turn_torque", check.real(self.turn_torque, "turn_torque", gt=0.0))
        _set(self, "friction", check.vector(self.friction, "friction", 3, ge=0.0))
        _set(
            self,
            "success_angle_deg",
            check.real(self.success_angle_deg, "success_angle_deg", gt=0.0, le=360.0),
        )

    @property
    def jaw_width(self) -> float:
        """Width [m] of each jaw across the slot: from the slot's side to the head's rim."""
        return self.head_radius - self.slot_width / 2

    def footprint(self) -> tuple[np.ndarray, np.ndarray]:
        """``(lo, hi)`` (2,) [m] of the fixture on the table, relative to its centre."""
        half = np.full(2, np.hypot(JAW_HALF_LENGTH, 1.0) * self.head_radius)
        return np.array(self.position) - half, np.array(self.position) + half

    def to_dict(self) -> dict[str, Any]:
        return {
            "type": self.type,
            "position": list(self.position),
            "head_radius": self.head_radius,
            "head_height": self.head_height,
            "slot_width": self.slot_width,
            "slot_depth": self.slot_depth,
            "slot_yaw_deg": self.slot_yaw_deg,
            "turn_torque": self.turn_torque,
            "friction": list(self.friction),
            "success_angle_deg": self.success_angle_deg,
        }


TASK = register(
    ToolTask(
        name="turn",
        fixture_type="screw",
        fixture_spec=ScrewSpec,
        fixture=f"{__name__}.fixture:ScrewFixture",
        test=f"{__name__}.motion:turn_screw",
        env_name="ToolConstructionScrewdriver",
        scenario="screwdriver",
        summary=(
            "Build a screwdriver from handles and blades; test it by turning a slotted screw a quarter turn "
            "(``tasks/screwdriver.toml``)."
        ),
        needs_engaged_joint=True,
    )
)
