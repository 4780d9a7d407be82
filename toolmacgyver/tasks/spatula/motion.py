"""The spatula test (paper, section VI): slide the held spatula's blade under the lettuce and lift it."""

from __future__ import annotations

import numpy as np

from ... import rotations
from ...control._tool import head_geometry
from ...control.motions import Arm, MotionResult
from ...control.pose import Pose
from ...control.tool_test import HeldTool, Stage, ToolTest, run_tool_test
from ...sim.boundary import ToolEnv

#: The blade meets the table nose-down at this angle [deg], starts this far [m] short of the lettuce's
#: near edge, slides this far [m] past its far edge at SLIDE_SPEED [m/s], then lifts it this high [m]
#: while turning level (nose-down LIFT_TILT_DEG [deg]) at LIFT_SPEED [m/s].
SLIDE_TILT_DEG = 12.0
SLIDE_START = 0.03
SLIDE_PAST = 0.01
SLIDE_SPEED = 0.08
LIFT_HEIGHT = 0.09
LIFT_TILT_DEG = 0.0
LIFT_SPEED = 0.1
#: The blade's lowest edge is pressed this far [m] below the table top while it slides.
SLIDE_PRESS = 0.002
#: Slide directions tried, [deg] about the vertical from the leaf's rib axis (its x axis): the blade goes in
#: under the arch between the ribs, from the side away from the robot's base first.
SLIDE_HEADINGS_DEG = (0.0, 8.0, -8.0, 180.0, 172.0, -172.0)
#: The blade first comes this high [m] above its start on the table.
ABOVE = 0.06
UP = np.array([0.0, 0.0, 1.0])


class SlideAndLift(ToolTest):
    """The spatula's test on the skeleton of :mod:`toolmacgyver.control.tool_test` (see :func:`slide_and_lift`)."""

    headings_deg = SLIDE_HEADINGS_DEG
    unreachable = "no heading puts the blade on the table before the lettuce, along its ribs"
    head_name = "the blade"

    def prepare(self, env: ToolEnv, tool: HeldTool) -> dict:
        data, model = env.mj_data, env.mj_model
        lettuce = data.xpos[model.body("fixture_lettuce").id].copy()
        half = np.asarray(env.fixture.spec.size, dtype=float)
        _, handle, normal = head_geometry(env, tool.handle, tool.site.position)
        if normal @ [0, 0, 1] < 0:
            normal = -normal
        normal_part, handle_axis_part = tool.part.rotation.T @ normal, tool.part.rotation.T @ handle
        base = np.asarray(env.robots[0].base_pos)
        ribs = data.xmat[model.body("fixture_lettuce").id].reshape(3, 3)[:, 0]
        ribs = np.array([ribs[0], ribs[1], 0.0]) / np.linalg.norm(ribs[:2])
        if ribs @ (lettuce - base) < 0:
            ribs = -ribs  # away from the robot first
        source = np.column_stack(
            [normal_part, handle_axis_part - (handle_axis_part @ normal_part) * normal_part]
        )
        source[:, 1] /= np.linalg.norm(source[:, 1])
        return {
            "target": lettuce,
            "ribs": ribs,
            "source": source,
            "reach": float(np.abs(half[:2] @ np.abs(ribs[:2]))),  # the leaf's half length along the slide
            "table": float(env.table_offset[2]),
        }

    def direction(self, env: ToolEnv, context: dict) -> np.ndarray:
        return context["ribs"]

    @staticmethod
    def blade_rotation(source: np.ndarray, forward: np.ndarray, tilt_deg: float) -> np.ndarray:
        """The handle's rotation that puts the blade face up, nose down by ``tilt_deg``, along ``forward``."""
        side = np.cross([0.0, 0.0, 1.0], forward)
        tilt = rotations.matrix_from_rotvec(side * np.radians(tilt_deg))
        target = np.column_stack([tilt @ [0.0, 0.0, 1.0], tilt @ forward])
        return rotations.align_vectors(target.T, source.T, weights=[10.0, 1.0])

    def plan(self, env: ToolEnv, tool: HeldTool, forward: np.ndarray, context: dict, option=None):
        lettuce, reach = context["target"], context["reach"]
        side = np.cross([0.0, 0.0, 1.0], forward)
        rotation = self.blade_rotation(context["source"], forward, SLIDE_TILT_DEG)
        world = tool.head_points @ rotation.T
        lead = float(np.max(world @ forward))
        lowest = float(world[:, 2].min())
        centre = float(np.mean(world @ side))  # the blade's middle, across the slide, on the leaf's middle
        start = float(lettuce @ forward) - reach - SLIDE_START  # where the blade's tip starts, along forward
        travel = 2 * reach + SLIDE_START + SLIDE_PAST
        # The handle's origin: the tip at the start, the blade's middle on the leaf's, its lowest edge pressed.
        origin = (start - lead) * forward + (lettuce @ side - centre) * side
        origin[2] = context["table"] - SLIDE_PRESS - lowest
        slide_quat = rotations.quat_from_matrix(rotation)
        level_quat = rotations.quat_from_matrix(
            self.blade_rotation(context["source"], forward, LIFT_TILT_DEG)
        )
        at = lambda position, quat: Pose(position, quat).compose(tool.part_from_site)  # noqa: E731
        slid = origin + travel * forward
        return [
            Stage("above", at(origin + ABOVE * UP, slide_quat), contact_ok=True),  # above the start
            Stage("down", at(origin, slide_quat), speed=SLIDE_SPEED, contact_ok=True),  # on the table
            Stage("slide", at(slid, slide_quat), speed=SLIDE_SPEED, contact_ok=True),  # under the leaf
            Stage(  # lifted, level
                "lift",
                at(slid + LIFT_HEIGHT * UP, level_quat),
                speed=LIFT_SPEED,
                tolerance=0.02,
                angle_tolerance=0.08,
                required=False,
            ),
        ]

    def measure(self, env: ToolEnv, plan, context) -> dict:
        measured = env.fixture.measure(env.mj_data)
        return {
            "lettuce_height": measured["lettuce_height"],
            "on_tool": bool(measured["lettuce_on_part"]),
            "lifted": context["moved"]["lift"].ok,
        }

    def missed(self, env: ToolEnv, details: dict) -> str:
        where = " on the tool" if details["on_tool"] else ", not on the tool"
        return f"the lettuce is {details['lettuce_height'] * 100:.1f} cm up{where}"


def slide_and_lift(env: ToolEnv, handle_part: str, *, arm: Arm | None = None) -> MotionResult:
    """Slide the held spatula's blade along the table under the lettuce, then level it and lift.

    The tool is first lifted clear of the table (:func:`lift_clear`). The blade is turned face up, nose down
    by :data:`SLIDE_TILT_DEG`, pointing along the leaf's ribs and centred on the leaf; its lowest edge is put
    on the table :data:`SLIDE_START` short of the lettuce and slid at :data:`SLIDE_SPEED` [m/s] past its far
    edge, under the arch, then the blade is levelled and lifted :data:`LIFT_HEIGHT`. ``ok`` is the
    environment's success check (lettuce lifted at least ``success_height`` and resting on the tool);
    ``details``: ``lettuce_height`` [m], ``on_tool``, ``peak_loads`` [N], ``heading_deg``.
    """
    return run_tool_test(SlideAndLift(), env, handle_part, arm=arm)
