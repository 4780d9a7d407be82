"""The hammer (paper, section VI): a nail standing in a wooden block, driven by a blow of the built tool.

Success: the nail driven ``success_depth`` further, by a tool whose magnet joint is engaged at the end (a
handle alone that taps the nail is not a built hammer).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Literal

import numpy as np

from ...scenario import _validate as check
from ...scenario._validate import set_field as _set
from .. import ToolTask, register


@dataclass(frozen=True, kw_only=True)
class NailSpec:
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


TASK = register(
    ToolTask(
        name="strike",
        fixture_type="nail",
        fixture_spec=NailSpec,
        fixture=f"{__name__}.fixture:NailFixture",
        test=f"{__name__}.motion:strike",
        env_name="ToolConstructionHammer",
        scenario="hammer",
        predict=f"{__name__}.predict:predict_strike",
        summary="Build a hammer from four wooden blocks; test it by driving a nail (``tasks/hammer.toml``).",
        needs_engaged_joint=True,
    )
)
