"""The hammer's imagined test: the blow of the imagined hammer on an imagined nail, in a private MuJoCo model.

The imagined hammer (:class:`toolmacgyver.predict.ImaginedTool`) is turned as the real test turns it (its
face chosen and aimed by :func:`.geometry.strike_face`, here on the corners of the perceived parts' outlines,
:meth:`~toolmacgyver.predict.ImaginedTool.corners`, where the real test reads its meshes' vertices), held by a hand that
comes down on the nail at the real blow's speed and presses to the same depth, with the nail held by the spec's
friction. The magnet weld's pull-off load is measured as in the main simulation, over the blow.

The hand is the arm's apparent mass on a stiff drive (:data:`toolmacgyver.predict.scene.HAND_MASS`,
``HAND_STIFFNESS``): a rigid hand, or a mocap one, loaded every imagined joint with 100-200 N. From 1 to 4 kg
and 1000 to 4000 N/m the outcomes below are the same (B + C 13.5-23.4 N, B + D 9.6-14.6 N, seed 9 24-29 N).

What it gets wrong (the hammer scene, Panda, seeds 0-2 and 9): B + C's imagined joint peaks at 14.5-20.6 N
(the real one lets go at 13.5 N), but B + D's at 9.6-14.5 N (27 N at seed 9), where the real one holds at
6 N: in the real blow D's lip bears on the handle (up to 26 N of contact at its tip), and the perceived lip
stands 2.2-4.4 mm off the handle's side where the real one stands 0.5 mm off (the camera sees little of
the notch between the lip and the block), so the imagined head turns further on its weld before the lip
bears. B + D is predicted to break, or to hold without margin (9.6 N of 10 N), so the build does not move it
(:attr:`toolmacgyver.predict.Prediction.priority`): the hammer is built in the ranking's order.
"""

from __future__ import annotations

import mujoco
import numpy as np

from ...predict import Prediction, build_scene
from .geometry import STRIKE_DEPTH, STRIKE_HOLD, STRIKE_SPEED, strike_face, tool_rotation

#: The imagined blow starts with the face this far [m] above the nail head (the real blow starts higher and
#: is at full speed long before it arrives; here the hand starts at that speed).
START_GAP = 0.01
#: The nail head's half height [m] (the real fixture's).
NAIL_HEAD_HALF = 0.002


def nail_xml(nail) -> str:
    """The nail fixture of the imagined scene: the block on the table at the origin and the nail standing
    in it on a slide joint held by ``nail.nail_friction`` [N], as the real fixture builds it."""
    half = np.asarray(nail.block_size, float)
    standing = nail.nail_exposed
    return f"""
<body name="block" pos="0 0 {half[2]:.6g}">
  <geom type="box" size="{half[0]:.6g} {half[1]:.6g} {half[2]:.6g}"/>
  <body name="nail" pos="0 0 {half[2] + standing - nail.nail_length / 2:.6g}" gravcomp="1">
    <joint name="nail_slide" type="slide" axis="0 0 1" range="{-standing:.6g} 0" limited="true"
           frictionloss="{nail.nail_friction:.6g}" damping="0.5" armature="0.001"
           solreffriction="0.004 1" solimpfriction="0.99 0.999 0.001"/>
    <geom type="cylinder" size="{nail.nail_radius:.6g} {nail.nail_length / 2:.6g}" contype="0"
          conaffinity="0" mass="0.01"/>
    <geom name="nail_head" type="cylinder" size="{2.5 * nail.nail_radius:.6g} {NAIL_HEAD_HALF}"
          pos="0 0 {nail.nail_length / 2 + NAIL_HEAD_HALF:.6g}" mass="0.005"/>
  </body>
</body>"""


def nail_top(nail) -> float:
    """Height [m] of the nail head's top above the table, before the blow."""
    return 2 * nail.block_size[2] + nail.nail_exposed + 2 * NAIL_HEAD_HALF


def predict_strike(tool, nail) -> Prediction:
    """Strike the imagined nail once with the imagined ``tool``; it works when the nail goes in the spec's
    ``success_depth`` and the joint's peak load stays within the magnets' rating.

    ``margin``: ``load`` (peak pull-off load [N]), ``rating`` [N], ``ratio``, ``nail_depth`` [m],
    ``lever`` [m] (the aim's distance from the joint across the blow).
    """
    if tool.joint.rigid:
        return Prediction(
            None, {}, "a part used whole is not imagined for the strike (only joined tools are)"
        )
    # aimed as the real test aims, by the parts' corners (the real one reads its meshes' vertices)
    head, handle = tool.corners(tool.head), tool.corners(tool.handle)
    normal, face, axis = strike_face(head, handle, tool.grip, tool.joint.point)
    rotation = tool_rotation(normal, axis, np.array([1.0, 0.0, 0.0]))
    start = np.array([0.0, 0.0, nail_top(nail) + START_GAP])
    translation = start - rotation @ face
    scene = build_scene(tool, rotation, translation, nail_xml(nail))
    model, data = scene.model, scene.data
    slide = model.joint("nail_slide")
    qpos = int(slide.qposadr[0])
    velocity = np.array([0.0, 0.0, -STRIKE_SPEED])
    for body in (
        scene.hand,
        scene.bodies[tool.head],
    ):  # the hand is at the blow's speed already, and the tool
        dof = int(model.body_dofadr[body])
        data.qvel[dof : dof + 3] = velocity
    travel = START_GAP + STRIKE_DEPTH
    steps = int(np.ceil(travel / (STRIKE_SPEED * model.opt.timestep)))
    hold = int(np.ceil(STRIKE_HOLD / model.opt.timestep))
    peak = 0.0
    for k in range(steps + hold):
        moving = k < steps
        scene.move_hand(velocity * model.opt.timestep * min(k, steps), velocity if moving else np.zeros(3))
        mujoco.mj_step(model, data)
        peak = max(peak, scene.joint_load())
        if -data.qpos[qpos] >= nail.success_depth:
            break  # driven: what the hand does after is not the blow
    depth = float(-data.qpos[qpos])
    lever_offset = (rotation @ face + translation) - (rotation @ tool.joint.point + translation)
    lever = float(np.linalg.norm(lever_offset[:2]))
    rating = tool.joint.rating
    margin = {"load": round(peak, 3), "nail_depth": round(depth, 4), "lever": round(lever, 4)}
    driven = depth >= nail.success_depth
    if rating is not None:
        margin.update(rating=rating, ratio=round(peak / rating, 3))
        if peak > rating:
            return Prediction(False, margin, f"the joint breaks: {peak:.1f} N on a {rating:g} N joint")
    if not driven:
        return Prediction(
            False, margin, f"the nail goes in {depth * 1e3:.1f} mm of {nail.success_depth * 1e3:.0f}"
        )
    if rating is None:
        return Prediction(None, margin, f"peak joint load {peak:.1f} N; the magnets' rating is not known")
    return Prediction(
        True, margin, f"the joint holds: {peak:.1f} N of {rating:g} N; nail in {depth * 1e3:.0f} mm"
    )
