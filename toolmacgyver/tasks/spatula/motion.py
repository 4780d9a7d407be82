"""The spatula test (paper, section VI): slide the held spatula's blade under the lettuce and lift it."""

from __future__ import annotations

import numpy as np

from ... import rotations
from ...control._common import _part_pose
from ...control._tool import PeakLoads, head_geometry, intact, take_up
from ...control.motions import CLOSE, Arm, MotionResult, Status, move_to
from ...control.pose import Pose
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


def slide_and_lift(env: ToolEnv, handle_part: str, *, arm: Arm | None = None) -> MotionResult:
    """Slide the held spatula's blade along the table under the lettuce, then level it and lift.

    The tool is first lifted clear of the table (:func:`lift_clear`). The blade is turned face up, nose down
    by :data:`SLIDE_TILT_DEG`, pointing along the leaf's ribs and centred on the leaf; its lowest edge is put
    on the table :data:`SLIDE_START` short of the lettuce and slid at :data:`SLIDE_SPEED` [m/s] past its far
    edge, under the arch, then the blade is levelled and lifted :data:`LIFT_HEIGHT`. ``ok`` is the
    environment's success check (lettuce lifted at least ``success_height`` and resting on the tool);
    ``details``: ``lettuce_height`` [m], ``on_tool``, ``peak_loads`` [N], ``heading_deg``.
    """
    arm = arm if arm is not None else Arm(env)
    record = arm.record()
    failed = take_up(env, arm, handle_part, record)
    if failed:
        return failed
    data, model = env.mj_data, env.mj_model
    lettuce = data.xpos[model.body("fixture_lettuce").id].copy()
    half = np.asarray(env.fixture.spec.size, dtype=float)
    table = float(env.table_offset[2])
    site = arm.site_pose
    points, handle, normal = head_geometry(env, handle_part, site.position)
    if normal @ [0, 0, 1] < 0:
        normal = -normal
    part = _part_pose(env, handle_part)
    part_from_site = part.inverse().compose(site)
    points_part = part.inverse().apply(points)
    normal_part, handle_axis_part = part.rotation.T @ normal, part.rotation.T @ handle
    base = np.asarray(env.robots[0].base_pos)
    ribs = data.xmat[model.body("fixture_lettuce").id].reshape(3, 3)[:, 0]
    ribs = np.array([ribs[0], ribs[1], 0.0]) / np.linalg.norm(ribs[:2])
    if ribs @ (lettuce - base) < 0:
        ribs = -ribs  # away from the robot first
    source = np.column_stack([normal_part, handle_axis_part - (handle_axis_part @ normal_part) * normal_part])
    source[:, 1] /= np.linalg.norm(source[:, 1])
    reach = float(np.abs(half[:2] @ np.abs(ribs[:2])))  # the leaf's half length along the slide

    def blade_rotation(forward: np.ndarray, tilt_deg: float) -> np.ndarray:
        """The handle's rotation that puts the blade face up, nose down by ``tilt_deg``, along ``forward``."""
        side = np.cross([0.0, 0.0, 1.0], forward)
        tilt = rotations.matrix_from_rotvec(side * np.radians(tilt_deg))
        target = np.column_stack([tilt @ [0.0, 0.0, 1.0], tilt @ forward])
        return rotations.align_vectors(target.T, source.T, weights=[10.0, 1.0])

    plan = None
    for heading_deg in SLIDE_HEADINGS_DEG:
        forward = rotations.matrix_from_yaw(np.radians(heading_deg)) @ ribs
        side = np.cross([0.0, 0.0, 1.0], forward)
        rotation = blade_rotation(forward, SLIDE_TILT_DEG)
        world = points_part @ rotation.T
        lead = float(np.max(world @ forward))
        lowest = float(world[:, 2].min())
        centre = float(np.mean(world @ side))  # the blade's middle, across the slide, on the leaf's middle
        start = float(lettuce @ forward) - reach - SLIDE_START  # where the blade's tip starts, along forward
        travel = 2 * reach + SLIDE_START + SLIDE_PAST
        # The handle's origin: the tip at the start, the blade's middle on the leaf's, its lowest edge pressed.
        origin = (start - lead) * forward + (lettuce @ side - centre) * side
        origin[2] = table - SLIDE_PRESS - lowest
        slide_quat = rotations.quat_from_matrix(rotation)
        level_quat = rotations.quat_from_matrix(blade_rotation(forward, LIFT_TILT_DEG))
        parts = [
            Pose(origin + ABOVE * UP, slide_quat),  # above the start
            Pose(origin, slide_quat),  # down on the table
            Pose(origin + travel * forward, slide_quat),  # slid under the leaf
            Pose(origin + travel * forward + LIFT_HEIGHT * UP, level_quat),  # lifted, level
        ]
        poses = [p.compose(part_from_site) for p in parts]
        if all(arm.reach(p).converged for p in poses):
            plan = (heading_deg, poses)
            break
    if plan is None:
        return record.result(
            Status.UNREACHABLE, "no heading puts the blade on the table before the lettuce, along its ribs"
        )
    heading_deg, (above, start_pose, end_pose, level) = plan
    peaks = PeakLoads(env)
    for name, pose, speed in (
        ("above", above, None),
        ("down", start_pose, SLIDE_SPEED),
        ("slide", end_pose, SLIDE_SPEED),
    ):
        kwargs = {"speed": speed} if speed else {}
        moved = move_to(env, pose, gripper=CLOSE, arm=arm, tolerance=0.01, angle_tolerance=0.06, **kwargs)
        if not moved.ok and moved.status is not Status.BLOCKED:
            return record.failure_of(moved, f"during {name}", heading_deg=heading_deg)
    lifted = move_to(
        env, level, gripper=CLOSE, arm=arm, speed=LIFT_SPEED, tolerance=0.02, angle_tolerance=0.08
    )
    for _ in range(10):
        arm.step(arm.commanded_pose, CLOSE)
    loads = peaks.finish()
    measured = env.fixture.measure(data)
    details = {
        "lettuce_height": measured["lettuce_height"],
        "on_tool": bool(measured["lettuce_on_part"]),
        "peak_loads": loads,
        "heading_deg": heading_deg,
        "lifted": lifted.ok,
    }
    if env._check_success():
        return record.result(Status.OK, **details)
    if not intact(env, handle_part):
        return record.result(Status.BROKE, "the blade came off", **details)
    return record.result(
        Status.MISSED,
        f"the lettuce is {measured['lettuce_height'] * 100:.1f} cm up"
        f"{' on the tool' if measured['lettuce_on_part'] else ', not on the tool'}",
        **details,
    )
