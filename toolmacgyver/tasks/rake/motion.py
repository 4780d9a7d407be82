"""The rake's test: reach behind the puck with the held rake, lower the head to the table and pull the puck
into the goal.

The handle is held level, or sloping gently down to the head (one of :data:`HANDLE_SLOPES_DEG`), with the
head's longest axis across the pull, so the head's face that meets the puck stands upright. (Every face of a
box head is parallel or square to the handle, so a handle sloping down by ``s`` turns a face square to it up
by ``s``, and a face along it down by ``90 - s``: a face that leans over the puck wedges it onto the table,
and the force to pull it grows as ``mu m g / (1 - mu tan(90 - s))``; at s = 60 deg the horizontal contact
force on the puck peaked at 2-7 times its sliding friction, 0.15-0.34 kg pucks, and the puck stuck and
slipped.) The motion knows the tool only through its geometry.
"""

from __future__ import annotations

import numpy as np

from ... import rotations
from ...control.motions import Arm, MotionResult
from ...control.pose import Pose
from ...control.tool_test import UP, HeldTool, Stage, ToolTest, run_tool_test

#: The handle slopes down from the hand to the head by one of these [deg], the first that is reachable at a
#: heading (level first: the face that meets the puck upright).
HANDLE_SLOPES_DEG = (0.0, 10.0, 20.0)
#: The head comes down this far [m] behind the puck's far face, this high [m] above the table first, and its
#: lowest point stops this high [m] above the table top.
START_GAP = 0.03
ABOVE = 0.08
TABLE_CLEARANCE = 0.01
#: The pull goes this far [m] past the goal's centre, at PULL_SPEED [m/s]; the head then lifts LIFT [m].
PULL_PAST = 0.01
PULL_SPEED = 0.03
LIFT = 0.06


class Pull(ToolTest):
    """Pull the puck from beyond reach into the goal (see the module docstring)."""

    #: Headings [deg] of the handle about the vertical, from straight along the pull.
    headings_deg = (0.0, 20.0, -20.0, 40.0, -40.0)
    unreachable = "no heading of the handle puts the head behind the puck on the table"

    def prepare(self, env, tool: HeldTool) -> dict:
        puck = env.fixture.puck_position(env.mj_data)
        goal = np.array([*env.fixture.goal_xy, puck[2]])
        along = goal - puck
        along[2] = 0.0
        distance = float(np.linalg.norm(along))
        centred = tool.head_points - tool.head_points.mean(axis=0)
        axes = np.linalg.eigh(np.cov(centred.T))[1]
        return {
            "target": puck,
            "puck": puck,
            "pull": along / distance,
            "distance": distance,
            "long_axis": axes[:, 2],
            "table": float(env.table_offset[2]),
            "grip": tool.site.position,
        }

    def options(self, context):
        # the head's long axis across the pull either way round (the tool rolled half a turn about its handle)
        return [
            (heading, (slope, roll))
            for heading in self.headings_deg
            for slope in HANDLE_SLOPES_DEG
            for roll in (1.0, -1.0)
        ]

    def direction(self, env, context) -> np.ndarray:
        return -context["pull"]  # the handle points from the hand out over the puck

    def plan(self, env, tool: HeldTool, heading: np.ndarray, context: dict, option=(45.0, 1.0)):
        pull, puck = context["pull"], context["puck"]
        slope_deg, roll = option
        slope = np.radians(slope_deg)
        handle = np.cos(slope) * heading - np.sin(slope) * UP
        across = np.cross(UP, pull)
        long_axis = roll * context["long_axis"]
        long_axis = long_axis - (long_axis @ tool.handle_axis) * tool.handle_axis
        rotation = rotations.align_vectors(
            np.array([handle, across]), np.array([tool.handle_axis, long_axis]), weights=[10.0, 1.0]
        )
        world = tool.head_points @ rotation.T
        front = float((world @ pull).max())  # the head's face towards the goal
        origin = np.zeros(3)
        origin += (float(puck @ pull) - env.fixture.half_along(pull) - START_GAP - front) * pull
        origin += (float(puck @ across) - float((world @ across).mean())) * across
        origin[2] = context["table"] + TABLE_CLEARANCE - float(world[:, 2].min())
        travel = context["distance"] + PULL_PAST + START_GAP
        start = tool.hand_pose(rotation, origin)
        pulled = tool.hand_pose(rotation, origin + travel * pull)
        above = start.translated(ABOVE * UP)
        turn = Pose(context["grip"], above.quat_wxyz)  # turned where the tool was lifted, clear of the table
        paced = {"paced": True, "settle_steps": 30}
        return [
            Stage("turn", turn, tolerance=0.01, angle_tolerance=0.05, options=paced),
            Stage("above", above, tolerance=0.01, angle_tolerance=0.05, options=paced),
            Stage("down", start, speed=PULL_SPEED, contact_ok=True),
            Stage("pull", pulled, speed=PULL_SPEED, tolerance=0.015, contact_ok=True),
            Stage("lift", pulled.translated(LIFT * UP), speed=PULL_SPEED, contact_ok=True),
        ]

    def measure(self, env, plan, context) -> dict:
        measured = env.fixture.measure(env.mj_data)
        return {
            "to_goal": measured["to_goal"],
            "pulled": measured["pulled"],
            "in_goal": bool(measured["in_goal"]),
        }

    def missed(self, env, details) -> str:
        return (
            f"the puck is {details['to_goal'] * 100:.1f} cm from the goal's centre "
            f"(pulled {details['pulled'] * 100:.1f} cm nearer)"
        )


def pull(env, handle_part: str, *, arm: Arm | None = None) -> MotionResult:
    """Pull the puck into the goal with the rake held by ``handle_part`` (:class:`Pull`). ``ok`` is the
    environment's success check (the puck's centre in the goal, the tool whole); ``details``: ``to_goal`` [m],
    ``pulled`` [m], ``in_goal``, ``peak_loads`` [N], ``heading_deg``."""
    return run_tool_test(Pull(), env, handle_part, arm=arm)
