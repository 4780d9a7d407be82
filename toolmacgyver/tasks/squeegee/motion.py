"""The squeegee's test: bring the held squeegee down beyond the beads and sweep them along the table into the
goal.

The tool is held as a floor squeegee is: the handle slopes down from the hand to the blade (by one of
:data:`HANDLE_SLOPES_DEG`), the blade's longest axis lies across the sweep and its lowest edge just clears the
table. The motion knows the tool only through its geometry: a blade narrower than the lane sweeps only the beads
in its width.
"""

from __future__ import annotations

import numpy as np

from ... import rotations
from ...control.motions import Arm, MotionResult
from ...control.pose import Pose
from ...control.tool_test import UP, HeldTool, Stage, ToolTest, run_tool_test
from ...sim.boundary import ToolEnv

#: The handle slopes down from the hand to the blade by one of these [deg], the first reachable at a heading
#: (steeper keeps the hand higher and nearer the robot).
HANDLE_SLOPES_DEG = (60.0, 45.0)
#: Headings [deg] of the handle about the vertical, from straight along the sweep.
SWEEP_HEADINGS_DEG = (0.0, 15.0, -15.0, 30.0, -30.0)
#: The blade comes down this far [m] beyond the lane's far side, from this high [m] above, its lowest point
#: this high [m] above the table top; it sweeps at SWEEP_SPEED [m/s] until its face is this many bead
#: diameters short of the goal's centre, and then lifts LIFT [m].
START_GAP = 0.03
ABOVE = 0.08
TABLE_CLEARANCE = 0.002
SWEEP_SPEED = 0.04
STOP_SHORT_BEADS = 1.0
LIFT = 0.06


class SweepBeads(ToolTest):
    """Sweep the beads into the goal (see the module docstring)."""

    headings_deg = SWEEP_HEADINGS_DEG
    unreachable = "no heading of the handle puts the blade down beyond the beads"
    head_name = "the blade"

    def options(self, context):
        # the blade's long axis across the sweep either way round (the tool rolled half a turn about its handle)
        return [
            (h, (slope, roll))
            for h in self.headings_deg
            for slope in HANDLE_SLOPES_DEG
            for roll in (1.0, -1.0)
        ]

    def prepare(self, env: ToolEnv, tool: HeldTool) -> dict:
        beads = env.fixture.bead_positions(env.mj_data)
        centre = beads.mean(axis=0)
        goal = np.array([*env.fixture.goal_xy, centre[2]])
        along = goal - centre
        along[2] = 0.0
        sweep = along / np.linalg.norm(along)
        centred = tool.head_points - tool.head_points.mean(axis=0)
        return {
            "target": centre,
            "sweep": sweep,
            "far": float((beads @ sweep).min()),  # the bead farthest from the goal
            "goal": float(goal @ sweep),
            "long_axis": np.linalg.eigh(np.cov(centred.T))[1][:, 2],
            "table": float(env.table_offset[2]),
            "grip": tool.site.position,
            "bead_radius": float(env.fixture.spec.bead_radius),
        }

    def direction(self, env: ToolEnv, context: dict) -> np.ndarray:
        return -context["sweep"]  # the handle points from the hand out over the beads

    def plan(self, env: ToolEnv, tool: HeldTool, heading: np.ndarray, context: dict, option=(60.0, 1.0)):
        slope_deg, roll = option
        sweep, centre = context["sweep"], context["target"]
        slope = np.radians(slope_deg)
        handle = np.cos(slope) * heading - np.sin(slope) * UP
        across = np.cross(UP, sweep)
        long_axis = roll * context["long_axis"]
        long_axis = long_axis - (long_axis @ tool.handle_axis) * tool.handle_axis
        rotation = rotations.align_vectors(
            np.array([handle, across]), np.array([tool.handle_axis, long_axis]), weights=[10.0, 1.0]
        )
        world = tool.head_points @ rotation.T
        front = float((world @ sweep).max())  # the blade's face towards the goal
        radius = context["bead_radius"]
        start_front = context["far"] - radius - START_GAP
        end_front = context["goal"] - 2 * radius * STOP_SHORT_BEADS
        origin = (start_front - front) * sweep + (
            float(centre @ across) - float((world @ across).mean())
        ) * across
        origin[2] = context["table"] + TABLE_CLEARANCE - float(world[:, 2].min())
        start = tool.hand_pose(rotation, origin)
        swept = tool.hand_pose(rotation, origin + (end_front - start_front) * sweep)
        above = start.translated(ABOVE * UP)
        paced = {"paced": True, "settle_steps": 30}
        return [
            Stage("turn", Pose(context["grip"], above.quat_wxyz), angle_tolerance=0.05, options=paced),
            Stage("above", above, angle_tolerance=0.05, options=paced),
            Stage("down", start, speed=SWEEP_SPEED, contact_ok=True, options={"paced": True}),
            Stage("sweep", swept, speed=SWEEP_SPEED, tolerance=0.015, contact_ok=True, options={"paced": True}),
            Stage("lift", swept.translated(LIFT * UP), speed=SWEEP_SPEED, contact_ok=True, required=False),
        ]

    def measure(self, env: ToolEnv, plan, context) -> dict:
        measured = env.fixture.measure(env.mj_data)
        return {
            "beads_in_goal": int(measured["beads_in_goal"]),
            "beads_moved": int(measured["beads_moved"]),
            "mean_to_goal": measured["mean_to_goal"],
        }

    def missed(self, env: ToolEnv, details: dict) -> str:
        spec = env.fixture.spec
        return (
            f"{details['beads_in_goal']} of {spec.beads} beads in the goal, {spec.success_beads} needed "
            f"({details['beads_moved']} moved)"
        )


def sweep_beads(env: ToolEnv, handle_part: str, *, arm: Arm | None = None) -> MotionResult:
    """Sweep the beads into the goal with the squeegee held by ``handle_part`` (:class:`SweepBeads`). ``ok`` is
    the environment's success check (``success_beads`` in the goal, the tool whole); ``details``:
    ``beads_in_goal``, ``beads_moved``, ``mean_to_goal`` [m], ``peak_loads`` [N], ``heading_deg``."""
    return run_tool_test(SweepBeads(), env, handle_part, arm=arm)
