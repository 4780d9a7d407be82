"""The spatula's imagined test: whether the imagined blade slides under the leaf and its joint lifts it.

Reduced, not simulated: the blade (the head as it lay) must be thinner than the gap under the leaf's middle
(the leaf is arched on two ribs of ``rib_radius``: a gap of two radii), and the joint must bear the blade and
the leaf held still (:func:`toolmacgyver.predict.tool.static_joint_load`).
"""

from __future__ import annotations

from ...predict import Prediction
from ...predict.tool import static_joint_load


def predict_lift(tool, lettuce) -> Prediction:
    """``margin``: ``thickness`` [m] of the blade, ``gap`` [m] under the leaf, ``load`` [N], ``rating``
    [N], ``ratio``."""
    seen = tool.seen[tool.head]
    thickness = float(seen[:, 2].max() - seen[:, 2].min())
    gap = 2.0 * lettuce.rib_radius
    load = static_joint_load(tool, lettuce.mass)
    margin = {"thickness": round(thickness, 4), "gap": gap, "load": round(load, 3)}
    rating = tool.joint.rating
    if rating is not None:
        margin.update(rating=rating, ratio=round(load / rating, 3))
    if thickness > gap:
        return Prediction(
            False,
            margin,
            f"the blade is {thickness * 1e3:.0f} mm thick; the gap under the leaf {gap * 1e3:.0f} mm",
        )
    if rating is None:
        return Prediction(None, margin, "the blade fits under the leaf; the magnets' rating is not known")
    if load > rating:
        return Prediction(False, margin, f"the joint lets go: {load:.1f} N on a {rating:g} N joint")
    return Prediction(True, margin, f"the blade fits under the leaf; the joint {load:.1f} N of {rating:g} N")
