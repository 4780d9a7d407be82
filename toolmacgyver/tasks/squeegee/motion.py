"""The squeegee's test: put the held squeegee's blade down on the table behind the beads and push them along the
table into the goal.

The tool is held as a push broom is: the handle slopes down from the hand to the blade (by one of
:data:`HANDLE_SLOPES_DEG`), the blade's longest axis lies across the sweep and its lowest edge just clears the
table. Pushed, not pulled: the blade is square to the handle, so its face towards the goal leans over the beads
and keeps them on the table; pulled, the face towards the goal leans back like a ramp and the beads ride up it
and pass under the blade (measured, handle at 30 deg: the beads moved 2-3 cm, none reached the goal, the blade
rode 1 cm up).

The motion knows the tool only through its geometry: a blade narrower than the lane sweeps only the beads in its
width, and the others stay where they lay.
"""

from __future__ import annotations

from dataclasses import replace
from typing import Any

import numpy as np

from ... import rotations
from ...control.motions import CLOSE, Arm, MotionResult, Status, waypoints
from ...control.pose import Pose
from ...control.tool_test import UP, HeldTool, Plan, Stage, ToolTest, run_tool_test
from ...sim.boundary import ToolEnv

#: The handle slopes down from the hand to the blade by one of these [deg], the first reachable at a heading.
#: Shallow keeps the blade's face near upright (at 30 deg on a table of friction 1.0 the beads jammed under the
#: overhanging face and the blade rode over them); 60 deg put the Panda's forearm on the table (measured).
HANDLE_SLOPES_DEG = (15.0, 20.0, 30.0)
#: Headings [deg] of the handle about the vertical, from straight along the sweep.
SWEEP_HEADINGS_DEG = (0.0, 15.0, -15.0, 30.0, -30.0)
#: The blade comes down START_GAP [m] short of the lane's near side, from ABOVE [m] over it, its lowest point
#: TABLE_CLEARANCE [m] above the table top (as measured in the hand, see :meth:`SweepBeads.perform`); it pushes
#: at SWEEP_SPEED [m/s] until its face is STOP_SHORT_BEADS bead diameters short of the goal's centre, and then
#: lifts LIFT [m].
START_GAP = 0.03
ABOVE = 0.08
TABLE_CLEARANCE = 0.003
SWEEP_SPEED = 0.04
STOP_SHORT_BEADS = 1.0
LIFT = 0.06
#: Moves to above the start are paced to the joints' torque limits and settle this many steps.
SETTLE_STEPS = 30


class SweepBeads(ToolTest):
    """Push the beads into the goal (see the module docstring)."""

    headings_deg = SWEEP_HEADINGS_DEG
    unreachable = "no heading of the handle puts the blade down behind the beads"
    head_name = "the blade"

    def options(self, context: dict) -> list[tuple[float, Any]]:
        # The blade's long axis lies across the sweep either way round (the tool rolled half a turn about its
        # handle): the roll that turns the tool least from how it hangs in the hand first.
        return [
            (h, (slope, turn)) for h in self.headings_deg for slope in HANDLE_SLOPES_DEG for turn in (0, 1)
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
            "near": float((beads @ sweep).min()),  # the bead farthest from the goal
            "goal": float(goal @ sweep),
            "long_axis": np.linalg.eigh(np.cov(centred.T))[1][:, 2],
            "table": float(env.table_offset[2]),
            "grip": tool.site.position,
            "bead_radius": float(env.fixture.spec.bead_radius),
            "blade": _Blade(env, tool.heads),
        }

    def direction(self, env: ToolEnv, context: dict) -> np.ndarray:
        return context["sweep"]  # pushed: the handle points from the hand over the blade, towards the goal

    def plan(self, env: ToolEnv, tool: HeldTool, heading: np.ndarray, context: dict, option=(30.0, 0)):
        slope_deg, turn = option
        sweep, centre = context["sweep"], context["target"]
        slope = np.radians(slope_deg)
        handle = np.cos(slope) * heading - np.sin(slope) * UP
        across = np.cross(UP, sweep)
        rolls = [_rotation(tool, handle, across, context["long_axis"], roll) for roll in (1.0, -1.0)]
        rolls.sort(key=lambda rotation: _angle(rotation, tool.part.rotation))
        rotation = rolls[turn]
        world = tool.head_points @ rotation.T
        front = float((world @ sweep).max())  # the blade's face towards the goal
        radius = context["bead_radius"]
        start_front = context["near"] - radius - START_GAP
        end_front = context["goal"] - 2 * radius * STOP_SHORT_BEADS
        # The blade's middle on the lane's middle, across the sweep; its lowest point TABLE_CLEARANCE up.
        origin = (start_front - front) * sweep + (
            float(centre @ across) - float((world @ across).mean())
        ) * across
        origin[2] = context["table"] + TABLE_CLEARANCE - float(world[:, 2].min())
        start = tool.hand_pose(rotation, origin)
        pushed = tool.hand_pose(rotation, origin + (end_front - start_front) * sweep)
        above = start.translated(ABOVE * UP)
        paced = {"paced": True, "settle_steps": SETTLE_STEPS}
        return [
            Stage("turn", Pose(context["grip"], above.quat_wxyz), angle_tolerance=0.05, options=paced),
            Stage("above", above, angle_tolerance=0.05, options=paced),
            Stage("down", start, speed=SWEEP_SPEED, contact_ok=True, options={"paced": True}),
            Stage("sweep", pushed),  # along the line, by _push
            Stage("lift", pushed.translated(LIFT * UP), speed=SWEEP_SPEED, contact_ok=True, required=False),
        ]

    def perform(self, env: ToolEnv, arm: Arm, plan: Plan, context: dict, record) -> MotionResult | None:
        """Come above the start; correct the rest of the plan by how far the blade hangs below where the plan
        put it (the grip and the magnet joint give a little under the tool's weight); put the blade down, push
        along the line (:func:`_push`, measuring how high the blade rides), lift it off."""
        moved_by_name = context.setdefault("moved", {})
        blade: _Blade = context["blade"]
        stages = {stage.name: stage for stage in plan.stages}
        for name in ("turn", "above"):
            moved = moved_by_name[name] = stages[name].run(env, arm)
            if not moved.ok:
                return record.failure_of(moved, f"during {name}", heading_deg=plan.heading_deg)
        sag = context["table"] + TABLE_CLEARANCE + ABOVE - blade.lowest()
        context["sag"] = sag
        shift = np.array([0.0, 0.0, sag])
        down = replace(stages["down"], pose=stages["down"].pose.translated(shift))
        moved = moved_by_name["down"] = down.run(env, arm)
        if not moved.ok and moved.status is not Status.BLOCKED:  # blocked: the blade is on the table
            return record.failure_of(moved, "during down", heading_deg=plan.heading_deg)
        context["heights"] = _push(env, arm, stages["sweep"].pose.translated(shift), blade, context["table"])
        lift = replace(stages["lift"], pose=stages["lift"].pose.translated(shift))
        moved_by_name["lift"] = lift.run(env, arm)
        return None

    def measure(self, env: ToolEnv, plan, context) -> dict:
        measured = env.fixture.measure(env.mj_data)
        heights = context.get("heights", np.zeros(1))
        return {
            "beads_in_goal": int(measured["beads_in_goal"]),
            "beads_moved": int(measured["beads_moved"]),
            "mean_to_goal": measured["mean_to_goal"],
            "blade_width": float(context["blade"].width(context["sweep"])),
            "blade_rise": float(np.max(heights)),  # [m] the blade's lowest point's highest, while pushing
            "sag": float(context.get("sag", 0.0)),
        }

    def missed(self, env: ToolEnv, details: dict) -> str:
        spec = env.fixture.spec
        return (
            f"{details['beads_in_goal']} of {spec.beads} beads in the goal, {spec.success_beads} needed "
            f"({details['beads_moved']} moved; blade {details['blade_width'] * 100:.1f} cm wide across a lane of "
            f"{2 * spec.lane_size[1] * 100:.0f} cm, rode up to {details['blade_rise'] * 1000:.0f} mm)"
        )


class _Blade:
    """The parts joined to the handle, followed in the world as they are (not as the plan supposes)."""

    def __init__(self, env: ToolEnv, heads: list[str]):
        self.env = env
        self.heads = heads
        self.local = {p: np.asarray(env.parts[p].mesh.vertices, dtype=float) for p in heads}

    def points(self) -> np.ndarray:
        """The blade's vertices (n, 3) [m] in the world now."""
        out = []
        for part, local in self.local.items():
            position, quat = self.env.part_pose(part)
            out.append(local @ rotations.matrix_from_quat(quat, arithmetic="mujoco").T + position)
        return np.vstack(out)

    def lowest(self) -> float:
        """The blade's lowest point's height [m] in the world."""
        return float(self.points()[:, 2].min())

    def width(self, sweep: np.ndarray) -> float:
        """The blade's extent [m] across the horizontal unit ``sweep`` (3,)."""
        across = self.points() @ np.cross(UP, sweep)
        return float(across.max() - across.min())


def _push(env: ToolEnv, arm: Arm, goal: Pose, blade: _Blade, table: float) -> np.ndarray:
    """Push along the straight line from the commanded pose to ``goal`` at :data:`SWEEP_SPEED`, then hold;
    returns the blade's lowest point's height [m] above ``table`` [m] at every step."""
    path = waypoints(arm.commanded_pose, goal, period=arm.controller.period, speed=SWEEP_SPEED)
    heights = []
    for pose in [*path, *[goal] * SETTLE_STEPS]:
        arm.step(pose, CLOSE)
        heights.append(blade.lowest() - table)
    return np.array(heights)


def _rotation(tool: HeldTool, handle: np.ndarray, across: np.ndarray, long_axis: np.ndarray, roll: float):
    """The handle's rotation (3, 3) that points its axis along ``handle`` (3,) and the blade's long axis
    (``roll`` times ``long_axis``, handle frame) along ``across`` (3,)."""
    long_axis = roll * long_axis - (roll * long_axis @ tool.handle_axis) * tool.handle_axis
    return rotations.align_vectors(
        np.array([handle, across]), np.array([tool.handle_axis, long_axis]), weights=[10.0, 1.0]
    )


def _angle(a: np.ndarray, b: np.ndarray) -> float:
    """The angle [rad] of the rotation between the rotation matrices ``a`` and ``b`` (3, 3)."""
    return float(np.arccos(np.clip((np.trace(a.T @ b) - 1.0) / 2.0, -1.0, 1.0)))


def sweep_beads(env: ToolEnv, handle_part: str, *, arm: Arm | None = None) -> MotionResult:
    """Push the beads into the goal with the squeegee held by ``handle_part`` (:class:`SweepBeads`). ``ok`` is
    the environment's success check (``success_beads`` in the goal, the tool whole); ``details``:
    ``beads_in_goal``, ``beads_moved``, ``mean_to_goal`` [m], ``blade_width`` [m] across the sweep,
    ``blade_rise`` [m] (the blade's lowest point's greatest height above the table while it pushed), ``sag``
    [m] (how far the blade hung below the plan), ``peak_loads`` [N], ``heading_deg``."""
    return run_tool_test(SweepBeads(), env, handle_part, arm=arm)
