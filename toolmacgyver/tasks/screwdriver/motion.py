"""The screwdriver test: put the held blade's tip in the screw's slot and turn the screw a quarter turn.

The motion knows the tool only through its geometry (the blade's long, wide and thin axes and its tip, read
from the vertices of the parts joined to the handle), never which construction it is: a blade too thick for
the slot comes to rest on the jaws and slides over them, and a magnet too weak for the torque lets go, both
because the physics says so.
"""

from __future__ import annotations

import numpy as np

from ... import rotations
from ...control.motions import Arm, MotionResult, Status
from ...control.pose import Pose
from ...control.tool_test import HeldTool, Plan, Stage, ToolTest, run_tool_test
from ...sim.boundary import ToolEnv

#: The tip's centre is the mean of the blade's vertices within this distance [m] of its far end.
TIP_DEPTH = 0.002
#: The tip first comes this high [m] above the slot's floor, then this far [m] above the jaws' tops
#: (ENTER_CLEAR), then goes down at DOWN_SPEED [m/s] to a target PRESS [m] below the floor, so that it rests
#: on the floor (or on the jaws, if it does not fit) with a light push.
ABOVE = 0.08
ENTER_CLEAR = 0.004
DOWN_SPEED = 0.02
PRESS = 0.002
#: The hand turns about the screw's axis by TURN_DEG [deg] (more than the success angle, since the blade
#: has play in the slot and the hand lags the command), in TURN_STAGES moves at TURN_SPEED [rad/s].
TURN_DEG = 115.0
TURN_STAGES = 5
TURN_SPEED = 0.6
#: The blade's wide axis goes along the slot one way or the other (0 or 180 deg from the slot's direction),
#: and the turn may be either way (+1: counter-clockwise seen from above): the (alignment [deg], sense)
#: pairs tried, in order.
OPTIONS = ((0.0, 1.0), (0.0, -1.0), (180.0, 1.0), (180.0, -1.0))
#: Speed [m/s] of the lift off the screw at the end.
LIFT_SPEED = 0.1
DOWN = np.array([0.0, 0.0, -1.0])
UP = -DOWN


def blade_axes(tool: HeldTool) -> dict[str, np.ndarray]:
    """The blade's geometry in the handle's frame: ``long`` (3,) its long axis, pointing away from the grip,
    ``wide`` (3,) its widest cross axis (along the edge of its tip), ``thin`` (3,) its face normal, and
    ``tip`` (3,) [m] the centre of its far end (the mean of the vertices within :data:`TIP_DEPTH` of it)."""
    points = tool.head_points
    centroid = points.mean(axis=0)
    axes = np.linalg.eigh(np.cov((points - centroid).T))[1]  # columns by increasing spread
    thin, wide, long = axes[:, 0], axes[:, 1], axes[:, 2]
    grip = tool.part.inverse().apply(tool.site.position)
    if long @ (centroid - grip) < 0:
        long = -long
    along = points @ long
    tip = points[along >= along.max() - TIP_DEPTH].mean(axis=0)
    return {"long": long, "wide": wide, "thin": thin, "tip": tip}


class TurnScrew(ToolTest):
    """The screwdriver's test on the skeleton of :mod:`toolmacgyver.control.tool_test` (see :func:`turn_screw`)."""

    unreachable = "no alignment of the blade with the slot lets the arm turn it a quarter turn"
    head_name = "the blade"

    def prepare(self, env: ToolEnv, tool: HeldTool) -> dict:
        data, model = env.mj_data, env.mj_model
        head = model.body("fixture_screw").id
        slot = data.xmat[head].reshape(3, 3)[:, 0]
        slot = np.array([slot[0], slot[1], 0.0]) / np.linalg.norm(slot[:2])
        return {
            "target": data.xpos[head].copy(),  # the middle of the slot's floor
            "slot": slot,
            "slot_depth": float(env.fixture.spec.slot_depth),
            "needed_deg": float(env.fixture.spec.success_angle_deg),
            "grip": tool.site.position,
            "handle": tool.handle,
            **blade_axes(tool),
        }

    def direction(self, env: ToolEnv, context: dict) -> np.ndarray:
        return context["slot"]

    def options(self, context: dict):
        return list(OPTIONS)

    def plan(self, env: ToolEnv, tool: HeldTool, heading: np.ndarray, context: dict, option=None):
        sense = 1.0 if option is None else float(option)
        # The blade straight down, its tip's edge along ``heading`` (the slot, one way or the other).
        start = rotations.align_vectors(
            np.array([DOWN, heading]), np.array([context["long"], context["wide"]]), weights=[10.0, 1.0]
        )
        floor, tip = context["target"], context["tip"]
        at = lambda rotation, height: tool.placed(rotation, tip, floor + height * UP)  # noqa: E731
        entry = context["slot_depth"] + ENTER_CLEAR
        stages = [
            Stage("turn", Pose(context["grip"], at(start, ABOVE).quat_wxyz), contact_ok=True),
            Stage("above", at(start, ABOVE)),
            Stage("enter", at(start, entry), speed=DOWN_SPEED),
            Stage("down", at(start, -PRESS), speed=DOWN_SPEED, contact_ok=True),
        ]
        for k in range(1, TURN_STAGES + 1):
            yaw = sense * np.radians(TURN_DEG) * k / TURN_STAGES
            stages.append(
                Stage(
                    f"screw{k}",
                    at(rotations.matrix_from_yaw(yaw) @ start, -PRESS),
                    angle_tolerance=0.1,
                    contact_ok=True,
                    options={"angular_speed": TURN_SPEED},
                )
            )
        final = rotations.matrix_from_yaw(sense * np.radians(TURN_DEG)) @ start
        stages.append(Stage("lift", at(final, ABOVE), speed=LIFT_SPEED, tolerance=0.02, required=False))
        return stages

    def perform(self, env: ToolEnv, arm: Arm, plan: Plan, context: dict, record) -> MotionResult | None:
        """The stages as moves (see :meth:`ToolTest.perform`), noting where the tip came to rest after
        ``down`` (``tip_above_floor`` [m]: about 0 in the slot, the slot's depth on the jaws)."""
        moved_by_name = context.setdefault("moved", {})
        for stage in plan.stages:
            moved = moved_by_name[stage.name] = stage.run(env, arm)
            if stage.name == "down":
                position, quat = env.part_pose(context["handle"])
                tip = Pose(position, quat).apply(context["tip"])
                context["tip_above_floor"] = float(tip[2] - context["target"][2])
            if stage.required and not moved.ok and not (stage.contact_ok and moved.status is Status.BLOCKED):
                return record.failure_of(moved, f"during {stage.name}", heading_deg=plan.heading_deg)
        return None

    def measure(self, env: ToolEnv, plan: Plan, context: dict) -> dict:
        return {
            "screw_angle_deg": env.fixture.measure(env.mj_data)["screw_angle_deg"],
            "needed_deg": context["needed_deg"],
            "tip_above_floor": context.get("tip_above_floor"),
            "turn_sense": plan.extra["option"],
        }

    def missed(self, env: ToolEnv, details: dict) -> str:
        turned = abs(details["screw_angle_deg"])
        height = details["tip_above_floor"]
        where = (
            "" if height is None else f"; the blade's tip rested {height * 1e3:.1f} mm above the slot's floor"
        )
        return f"the screw turned {turned:.0f} deg of the {details['needed_deg']:.0f} needed{where}"


def turn_screw(env: ToolEnv, handle_part: str, *, arm: Arm | None = None) -> MotionResult:
    """Put the held screwdriver's blade in the screw's slot and turn the screw about its axis.

    The tool is first lifted clear of the table and turned blade down where it is. Its blade is held
    straight down above the screw, the wide edge of its tip along the slot (:data:`OPTIONS`: either way
    along the slot, turning either way, the first the arm can reach), lowered at :data:`DOWN_SPEED` [m/s]
    towards :data:`PRESS` [m] below the slot's floor, turned :data:`TURN_DEG` [deg] about the screw's axis at
    :data:`TURN_SPEED` [rad/s], and lifted off. ``ok`` is the environment's success check (the screw turned
    ``success_angle_deg`` with the tool whole); ``details``: ``screw_angle_deg`` [deg] (signed),
    ``needed_deg``, ``tip_above_floor`` [m] (after the descent), ``turn_sense``, ``peak_loads`` [N],
    ``heading_deg``.
    """
    return run_tool_test(TurnScrew(), env, handle_part, arm=arm)
