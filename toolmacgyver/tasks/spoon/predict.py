"""The spoon's imagined test: how many beans the imagined scoop holds, and whether its joint carries them.

Reduced, not simulated: the scoop's cup is read from its perceived top surface (its
:func:`toolmacgyver.predict.tool.columns`): filled up to the lowest point of its rim, it holds the volume
between that level and the surface inside; loosely poured beans fill :data:`.BEAN_PACKING` of it. The joint
then bears the scoop and its beans held still (:func:`toolmacgyver.predict.tool.static_joint_load`).
"""

from __future__ import annotations

import math

import numpy as np

from ...predict import Prediction
from ...predict.tool import COLUMN_CELL, static_joint_load
from . import BEAN_PACKING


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
    the bowl's); it works when that is at least ``success_beans`` and the joint holds them.

    ``margin``: ``beans`` predicted, ``cup_cm3``, ``load`` [N], ``rating`` [N], ``ratio``.
    """
    centres, halves = tool.solids[tool.head]
    r, t = tool.placed[tool.head]
    volume, centre = cup_volume(centres, halves)
    bean = 4.0 / 3.0 * math.pi * bowl.bean_radius**3
    beans = min(int(BEAN_PACKING * volume / bean), bowl.beans)
    payload_at = None if not np.isfinite(centre).all() else r @ centre + t
    load = static_joint_load(tool, beans * bowl.bean_mass, payload_at)
    margin = {"beans": beans, "cup_cm3": round(volume * 1e6, 2), "load": round(load, 3)}
    rating = tool.joint.rating
    if rating is not None:
        margin.update(rating=rating, ratio=round(load / rating, 3))
    if beans < bowl.success_beans:
        return Prediction(False, margin, f"the cup holds {beans} beans of {bowl.success_beans} needed")
    if rating is None:
        return Prediction(None, margin, f"the cup holds {beans} beans; the magnets' rating is not known")
    if load > rating:
        return Prediction(False, margin, f"the joint lets go: {load:.1f} N on a {rating:g} N joint")
    return Prediction(True, margin, f"the cup holds {beans} beans; the joint {load:.1f} N of {rating:g} N")
