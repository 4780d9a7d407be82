"""The spoon's imagined test: how many beans the imagined scoop holds, whether the hand stays out of the
bowl, and whether its joint carries them.

Reduced, not simulated: the scoop's cup is read from its perceived top surface (its
:func:`toolmacgyver.predict.tool.columns`): filled up to the lowest point of its rim, it holds the volume
between that level and the surface inside; loosely poured beans fill :data:`.BEAN_PACKING` of it. The test
dips the scoop pitched :data:`.SCOOP_PITCH_DEG` with the handle rising behind it, so the grip must be far
enough from the scoop to stay above the bowl's rim. The joint then bears the scoop and its beans held still
(:func:`toolmacgyver.predict.tool.static_joint_load`). A part used whole (a rigid tool) has no joint to let
go, but nothing is said of it: the test's scoop motion fills a cup that gives on its magnet joint as it is
dragged, and a rigid spoon of the same shape carried at most 2 of 3 beans at every pitch and depth tried.
"""

from __future__ import annotations

import math

import numpy as np

from ...predict import Prediction
from ...predict.tool import COLUMN_CELL, static_joint_load
from . import BEAN_PACKING, SCOOP_PITCH_DEG


def cup_volume(
    centres: np.ndarray, halves: np.ndarray, cell: float = COLUMN_CELL
) -> tuple[float, np.ndarray]:
    """The volume [m^3] a part's columns hold when filled to the lowest top of the columns on its outline
    (those with a side that has no neighbour), and the centre (3,) [m] of what they hold (NaN when none)."""
    tops = centres[:, 2] + halves[:, 2]
    keys = np.floor((centres[:, :2]) / cell).astype(np.int64)
    occupied = {tuple(k) for k in keys.tolist()}
    steps = ((1, 0), (-1, 0), (0, 1), (0, -1))
    outline = np.array(
        [any((k[0] + dx, k[1] + dy) not in occupied for dx, dy in steps) for k in keys.tolist()]
    )
    if outline.all():
        return 0.0, np.full(3, np.nan)
    level = float(tops[outline].min())
    depth = np.clip(level - tops, 0.0, None)
    depth[outline] = 0.0
    areas = 4.0 * halves[:, 0] * halves[:, 1]
    volume = float((depth * areas).sum())
    if volume <= 0.0:
        return 0.0, np.full(3, np.nan)
    weights = depth * areas
    centre = np.array([*(centres[:, :2] * weights[:, None]).sum(axis=0) / weights.sum(), level])
    return volume, centre


def predict_scoop(tool, bowl) -> Prediction:
    """The imagined scoop carries ``beans`` (its cup's volume x :data:`BEAN_PACKING` over a bean's, at most
    the bowl's); it works when that is at least ``success_beans``, the grip rises above the bowl's rim as the
    scoop dips (:func:`grip_height`) and the joint holds them.

    ``margin``: ``beans`` predicted, ``cup_cm3``, ``grip_above_rim`` [m], ``load`` [N], ``rating`` [N],
    ``ratio`` (0 for a part used whole, which has no joint, and ``rigid``). A part used whole is said
    nothing of (``works`` None) unless its cup or its grip rules it out.
    """
    centres, halves = tool.solids[tool.head]
    r, t = tool.placed[tool.head]
    volume, centre = cup_volume(centres, halves)
    bean = 4.0 / 3.0 * math.pi * bowl.bean_radius**3
    beans = min(int(BEAN_PACKING * volume / bean), bowl.beans)
    clearance = grip_height(tool) - bowl.depth
    margin = {"beans": beans, "cup_cm3": round(volume * 1e6, 2), "grip_above_rim": round(clearance, 4)}
    load = 0.0
    if tool.joint.rigid:
        margin.update(load=0.0, ratio=0.0, rigid=True)
    else:
        payload_at = None if not np.isfinite(centre).all() else r @ centre + t
        load = static_joint_load(tool, beans * bowl.bean_mass, payload_at)
        margin["load"] = round(load, 3)
        rating = tool.joint.rating
        if rating is not None:
            margin.update(rating=rating, ratio=round(load / rating, 3))
    if beans < bowl.success_beans:
        return Prediction(False, margin, f"the cup holds {beans} beans of {bowl.success_beans} needed")
    if clearance < 0.0:
        return Prediction(
            False,
            margin,
            f"the hand dips {-clearance * 1e3:.0f} mm into the bowl: the grip is too near the scoop",
        )
    if tool.joint.rigid:  # measured: the scoop motion fills a cup that gives on its joint, not a rigid one
        return Prediction(
            None,
            margin,
            f"the cup holds {beans} beans, but the scoop test is not known to fill a rigid spoon",
        )
    rating = tool.joint.rating
    if rating is None:
        return Prediction(None, margin, f"the cup holds {beans} beans; the magnets' rating is not known")
    if load > rating:
        return Prediction(False, margin, f"the joint lets go: {load:.1f} N on a {rating:g} N joint")
    return Prediction(True, margin, f"the cup holds {beans} beans; the joint {load:.1f} N of {rating:g} N")


def grip_height(tool) -> float:
    """How high [m] the grip stands above the scoop's near edge when the scoop is pitched
    :data:`SCOOP_PITCH_DEG` with the handle rising behind it, as the test dips it: the grip's distance from
    the nearest point of the head along the handle, times the sine of the pitch."""
    axis = tool.handle_axis
    reach = float(((tool.points[tool.head] - tool.grip) @ axis).min())
    return max(reach, 0.0) * math.sin(math.radians(SCOOP_PITCH_DEG))
