"""Magnets: the attachment points A of the paper, each a point on a part's surface with an outward axis, a
pole and a rated holding force."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Literal, get_args

import numpy as np

from . import _validate as check
from ._validate import ScenarioError
from ._validate import set_field as _set

Polarity = Literal["N", "S"]
POLARITIES: tuple[str, ...] = get_args(Polarity)

#: A magnet must lie within this distance [m] of its part's surface ...
MAGNET_SURFACE_TOL = 0.005
#: ... and its axis within this angle [deg] of the surface's outward normal there.
MAGNET_AXIS_TOL_DEG = 45.0
#: An axis whose norm differs from 1 by less than this is kept as written (so specs round-trip exactly).
_UNIT_TOL = 1e-9


@dataclass(frozen=True, kw_only=True)
class MagnetSpec:
    """A magnet on a part: an attachment point of A.

    Parameters
    ----------
    position : (3,) float
        Centre of the magnet's face [m], part frame; on the part's surface.
    axis : (3,) float
        Outward normal of the magnet's face, part frame; normalised when built (zero is an error).
    polarity : {"N", "S"}
        The pole that faces out. Two magnets engage only with opposite poles.
    strength : float
        Rated holding force [N], > 0: an engaged joint lets go when its force exceeds the weaker magnet's.
    """

    position: tuple[float, float, float]
    axis: tuple[float, float, float]
    polarity: Polarity
    strength: float

    def __post_init__(self) -> None:
        _set(self, "position", check.vector(self.position, "position", 3))
        axis = check.vector(self.axis, "axis", 3)
        norm = math.sqrt(sum(a * a for a in axis))
        if norm < 1e-9:
            raise ScenarioError(
                f"got {list(axis)}, a zero vector", path="axis", allowed="a non-zero 3-vector"
            )
        if abs(norm - 1.0) > _UNIT_TOL:
            axis = tuple(a / norm for a in axis)
        _set(self, "axis", axis)
        _set(self, "polarity", check.literal(self.polarity, "polarity", POLARITIES))
        _set(self, "strength", check.real(self.strength, "strength", gt=0.0))

    def to_dict(self) -> dict[str, Any]:
        return {
            "position": list(self.position),
            "axis": list(self.axis),
            "polarity": self.polarity,
            "strength": self.strength,
        }


def check_magnet_on_surface(magnet: MagnetSpec, surface, path: str) -> None:
    """Raise unless ``magnet`` lies within MAGNET_SURFACE_TOL of ``surface(point) -> (distance, normal)`` and
    its axis is within MAGNET_AXIS_TOL_DEG of the outward normal there."""
    distance, normal = surface(magnet.position)
    if abs(distance) > MAGNET_SURFACE_TOL:
        where = "inside" if distance < 0 else "outside"
        raise ScenarioError(
            f"{list(magnet.position)} is {abs(distance) * 1000:.1f} mm {where} the part's surface",
            path=f"{path}.position",
            allowed=f"a point within {MAGNET_SURFACE_TOL * 1000:g} mm of the surface (part frame, metres)",
        )
    cos_angle = float(np.clip(np.dot(magnet.axis, normal), -1.0, 1.0))
    angle = math.degrees(math.acos(cos_angle))
    if angle > MAGNET_AXIS_TOL_DEG:
        raise ScenarioError(
            f"{[round(a, 4) for a in magnet.axis]} is {angle:.0f} deg from the surface's outward normal "
            f"{[round(float(n), 3) for n in normal]}",
            path=f"{path}.axis",
            allowed=f"an outward axis within {MAGNET_AXIS_TOL_DEG:g} deg of the surface normal",
        )
