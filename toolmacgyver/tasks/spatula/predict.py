"""The spatula's imagined test: whether the imagined blade slides under the leaf and its joint lifts it.

Reduced, not simulated: the blade (the head as it lay, :func:`blade_thickness`) must be thinner than the gap
under the leaf's middle (the leaf is arched on two ribs of ``rib_radius``: a gap of two radii), and the joint
must bear the blade and the leaf held still (:func:`toolmacgyver.predict.tool.static_joint_load`); a part used
whole has no joint.
"""

from __future__ import annotations

import numpy as np

from ...predict import Prediction
from ...predict.tool import static_joint_load


def predict_lift(tool, lettuce) -> Prediction:
    """``margin``: ``thickness`` [m] of the blade, ``gap`` [m] under the leaf, ``load`` [N], ``rating``
    [N], ``ratio``."""
    thickness = blade_thickness(tool)
    gap = 2.0 * lettuce.rib_radius
    rigid = tool.joint.rigid  # a part used whole: no joint to bear the leaf
    load = 0.0 if rigid else static_joint_load(tool, lettuce.mass)
    margin = {"thickness": round(thickness, 4), "gap": gap, "load": round(load, 3)}
    rating = tool.joint.rating
    if rigid:
        margin.update(ratio=0.0, rigid=True)
    elif rating is not None:
        margin.update(rating=rating, ratio=round(load / rating, 3))
    if thickness > gap:
        return Prediction(
            False,
            margin,
            f"the blade is {thickness * 1e3:.0f} mm thick; the gap under the leaf {gap * 1e3:.0f} mm",
        )
    if rigid:
        return Prediction(True, margin, "the blade fits under the leaf; one part, no joint")
    if rating is None:
        return Prediction(None, margin, "the blade fits under the leaf; the magnets' rating is not known")
    if load > rating:
        return Prediction(False, margin, f"the joint lets go: {load:.1f} N on a {rating:g} N joint")
    return Prediction(True, margin, f"the blade fits under the leaf; the joint {load:.1f} N of {rating:g} N")


def blade_thickness(tool) -> float:
    """How thick [m] the imagined blade is where it slides under the leaf: the median height of its
    :func:`~toolmacgyver.predict.tool.columns` (each from the head's lowest point to its top), so that a few
    points of a handle's stub on the blade's side of a part's cut (:func:`~toolmacgyver.predict.imagine_whole`)
    do not make a thin blade thick, as the whole cloud's height would."""
    halves = tool.solids[tool.head][1]
    return float(np.median(2.0 * halves[:, 2]))
