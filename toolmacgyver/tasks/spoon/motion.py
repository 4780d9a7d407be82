"""The spoon test (paper, section VI): dip the held spoon into the bowl, drag it through the beans, lift."""

from __future__ import annotations

import numpy as np

from ... import rotations
from ...control._tool import head_geometry
from ...control.motions import Arm, MotionResult
from ...control.pose import Pose
from ...control.tool_test import HeldTool, Stage, ToolTest, run_tool_test
from ...sim.boundary import ToolEnv
from . import SCOOP_PITCH_DEG

#: The scoop enters the bowl pitched SCOOP_PITCH_DEG [deg] towards the drag (its far rim low, its opening
#: facing the beans), its back SCOOP_BACK_MARGIN [m] inside the bowl's near wall and its lowest point
#: SCOOP_CLEARANCE [m] above the floor; it drags along the floor through the heap in the bowl's middle until
#: its centre is SCOOP_PAST [m] beyond the bowl's centre, levels there (the beans that rode in are trapped)
#: in LEVEL_STEPS equal turns, rising LEVEL_RISE [m] on the way, and lifts SCOOP_LIFT [m], all at SCOOP_SPEED
#: [m/s]. Levelling in one straight move swung the rim down through the heap: 8 N on the 8 N joint of a
#: Sawyer's spoon, which broke (measured); in four rising turns, 6 N.
SCOOP_BACK_MARGIN = 0.008
SCOOP_PAST = 0.01
SCOOP_CLEARANCE = 0.016  # 14 mm ploughed deeper: 8.0-8.2 N on the 8 N joint in still air (measured), 16: 2 N
SCOOP_SPEED = 0.04
SCOOP_LIFT = 0.12
LEVEL_STEPS = 4
LEVEL_RISE = 0.01
SCOOP_HEADINGS_DEG = (0.0, 30.0, -30.0, 60.0, -60.0, 90.0, -90.0)
#: Vertices within this distance [m] of a support plane count as lying on it (a scoop's rim).
RIM_TOL = 0.001


def _opening(points: np.ndarray) -> np.ndarray:
    """The opening direction (3,) of a dish-like head: along its thinnest axis, the side whose support plane
    the most vertices touch (the rim), not the single apex of the bowl's outside."""
    centred = points - points.mean(axis=0)
    axis = np.linalg.eigh(np.cov(centred.T))[1][:, 0]
    heights = centred @ axis
    on_top = int(np.sum(heights > heights.max() - RIM_TOL))
    on_bottom = int(np.sum(heights < heights.min() + RIM_TOL))
    return axis if on_top >= on_bottom else -axis


class Scoop(ToolTest):
    """The spoon's test on the skeleton of :mod:`toolmacgyver.control.tool_test` (see :func:`scoop`)."""

    headings_deg = SCOOP_HEADINGS_DEG
    lift_first = False  # the spoon goes into the bowl from where it was built
    unreachable = "no heading puts the spoon into the bowl"
    head_name = "the scoop"

    def prepare(self, env: ToolEnv, tool: HeldTool) -> dict:
        spec = env.fixture.spec
        bowl = env.mj_data.xpos[env.mj_model.body("fixture_bowl").id].copy()
        points, handle, _ = head_geometry(env, tool.handle, tool.site.position)
        opening_part = tool.part.rotation.T @ _opening(points)
        handle_axis = tool.part.rotation.T @ handle
        handle_axis = handle_axis - (handle_axis @ opening_part) * opening_part
        handle_axis /= np.linalg.norm(handle_axis)
        return {
            "target": bowl,
            "floor": bowl[2] + spec.wall_thickness,
            "inner": spec.radius - spec.wall_thickness,
            "source": np.column_stack([opening_part, handle_axis]),
            "centre_part": tool.head_points.mean(axis=0),
        }

    def placed(self, tool: HeldTool, context: dict, forward, pitch_deg, along, up):
        """The hand pose that puts the scoop pitched ``pitch_deg``, its centre ``along`` [m] from the bowl's
        centre towards ``forward`` and its lowest point ``up`` [m] above the dragging height; and ``along``."""
        side = np.cross([0.0, 0.0, 1.0], forward)
        pitch = rotations.matrix_from_rotvec(side * np.radians(pitch_deg))
        target = np.column_stack([pitch @ [0.0, 0.0, 1.0], pitch @ forward])
        rotation = rotations.align_vectors(target.T, context["source"].T, weights=[10.0, 1.0])
        centre_part = context["centre_part"]
        world = (tool.head_points - centre_part) @ rotation.T
        if along is None:  # the scoop's back just inside the near wall
            along = -context["inner"] + SCOOP_BACK_MARGIN - float((world @ forward).min())
        centre = context["target"] + forward * along
        low = context["floor"] + SCOOP_CLEARANCE - world[:, 2].min() + up
        origin = np.array([*centre[:2], low]) - rotation @ centre_part
        return Pose.from_matrix(origin, rotation).compose(tool.part_from_site), along

    def plan(self, env: ToolEnv, tool: HeldTool, forward: np.ndarray, context: dict, option=None):
        def at(pitch_deg, along, up):
            return self.placed(tool, context, forward, pitch_deg, along, up)[0]

        dip, start = self.placed(tool, context, forward, SCOOP_PITCH_DEG, None, 0.0)
        moving = {"speed": SCOOP_SPEED, "contact_ok": True, "options": {"angular_speed": 0.8}}
        levels = np.linspace(0.0, 1.0, LEVEL_STEPS + 1)[1:]
        return [
            Stage("above", at(SCOOP_PITCH_DEG, start, 0.08), contact_ok=True),
            Stage("dip", dip, **moving),
            Stage("drag", at(SCOOP_PITCH_DEG, SCOOP_PAST, 0.0), **moving),
            *(
                Stage("level", at(SCOOP_PITCH_DEG * (1.0 - f), SCOOP_PAST, LEVEL_RISE * f), **moving)
                for f in levels
            ),
            Stage("lift", at(0.0, SCOOP_PAST, SCOOP_LIFT), **moving),
        ]

    def measure(self, env: ToolEnv, plan, context) -> dict:
        measured = env.fixture.measure(env.mj_data)
        return {
            "beans_carried": int(measured["beans_carried"]),
            "beans_above_rim": int(measured["beans_above_rim"]),
        }

    def missed(self, env: ToolEnv, details: dict) -> str:
        return f"{details['beans_carried']} beans carried of {env.fixture.spec.success_beans}"


def scoop(env: ToolEnv, handle_part: str, *, arm: Arm | None = None) -> MotionResult:
    """Dip the held spoon into the bowl beside the heap of beans, drag it through the heap, level it and lift.

    The spoon is pitched :data:`SCOOP_PITCH_DEG` about its side axis so the opening faces the drag and the
    handle rises out of the bowl. It enters with its back just inside the near wall and its lowest point
    :data:`SCOOP_CLEARANCE` above the floor (about one bean above it: skimming the heap's upper layers, which
    flow into the scoop, instead of ploughing the bottom layer, which wedges beans under the rim and loads
    the magnets), drags until its centre is :data:`SCOOP_PAST` beyond the bowl's centre, levels off there in
    :data:`LEVEL_STEPS` rising turns and lifts :data:`SCOOP_LIFT`. ``ok`` is the environment's success check
    (at least ``success_beans`` carried above the rim, the tool in one piece); ``details``: ``beans_carried``,
    ``beans_above_rim``, ``peak_loads`` [N], ``heading_deg``.
    """
    return run_tool_test(Scoop(), env, handle_part, arm=arm)
