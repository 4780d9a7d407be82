"""The spatula test (paper, section VI): slide the held spatula's blade under the lettuce and lift it."""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from ._common import _part_pose
from ._tool import PeakLoads, head_geometry, holding_tool, intact
from .motions import CLOSE, Arm, MotionResult, move_to
from .pose import Pose, wxyz_from_rotation

#: The blade meets the table nose-down at this angle [deg], starts this far [m] short of the lettuce's
#: near edge, slides this far [m] past its far edge, and lifts it this high [m].
SLIDE_TILT_DEG = 12.0
SLIDE_START = 0.03
SLIDE_PAST = 0.01
SLIDE_SPEED = 0.08
LIFT_HEIGHT = 0.09
#: The blade's lowest edge is pressed this far [m] below the table top while it slides.
SLIDE_PRESS = 0.002
SLIDE_HEADINGS_DEG = (0.0, 30.0, -30.0, 60.0, -60.0, 90.0, -90.0)


def slide_and_lift(env, handle_part: str, *, arm: Arm | None = None) -> MotionResult:
    """Slide the held spatula's blade along the table under the lettuce, then level it and lift.

    The blade is turned face up, nose down by :data:`SLIDE_TILT_DEG`, pointing at the lettuce; its lowest
    edge is put on the table :data:`SLIDE_START` short of the lettuce and slid at :data:`SLIDE_SPEED` [m/s]
    past its far edge, then the blade is levelled and lifted :data:`LIFT_HEIGHT`. ``ok`` is the
    environment's success check (lettuce lifted at least ``success_height`` and resting on the tool);
    ``details``: ``lettuce_height`` [m], ``on_tool``, ``peak_loads`` [N], ``heading_deg``.
    """
    arm = arm if arm is not None else Arm(env)
    record = arm.record()
    failed = holding_tool(env, arm, handle_part, record)
    if failed:
        return failed
    data, model = env.sim.data._data, env.sim.model._model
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
    radial = np.array([*(lettuce[:2] - base[:2]), 0.0])
    radial /= np.linalg.norm(radial)
    tilt = np.radians(SLIDE_TILT_DEG)
    plan = None
    for heading_deg in SLIDE_HEADINGS_DEG:
        forward = Rotation.from_rotvec([0, 0, np.radians(heading_deg)]).apply(radial)
        side = np.cross([0.0, 0.0, 1.0], forward)
        tilted_forward = Rotation.from_rotvec(side * tilt).apply(forward)  # nose down
        tilted_normal = Rotation.from_rotvec(side * tilt).apply([0.0, 0.0, 1.0])
        source = np.column_stack(
            [normal_part, handle_axis_part - (handle_axis_part @ normal_part) * normal_part]
        )
        source[:, 1] /= np.linalg.norm(source[:, 1])
        poses = []
        for up, ahead in ((0.06, 0.0), (0.0, 0.0), (0.0, 1.0)):
            rotation = Rotation.align_vectors(
                np.column_stack([tilted_normal, tilted_forward]).T, source.T, weights=[10.0, 1.0]
            )[0].as_matrix()
            world = points_part @ rotation.T
            lead = world[np.argmax(world @ forward)]
            lowest = world[:, 2].min()
            reach = float(abs(half[:2] @ np.abs(forward[:2])))  # the lettuce's half length along the slide
            start = lettuce - forward * (reach + SLIDE_START)
            start[2] = table - SLIDE_PRESS
            travel = 2 * reach + SLIDE_START + SLIDE_PAST
            origin = start - [lead[0], lead[1], lowest] + forward * (ahead * travel) + [0, 0, up]
            poses.append(
                Pose(origin, wxyz_from_rotation(Rotation.from_matrix(rotation))).compose(part_from_site)
            )
        if all(arm.reach(p).converged for p in poses):
            plan = (heading_deg, poses)
            break
    if plan is None:
        return record.result(False, "unreachable: no heading puts the blade on the table before the lettuce")
    heading_deg, (above, start_pose, end_pose) = plan
    peaks = PeakLoads(env)
    for name, pose, speed in (
        ("above", above, None),
        ("down", start_pose, SLIDE_SPEED),
        ("slide", end_pose, SLIDE_SPEED),
    ):
        kwargs = {"speed": speed} if speed else {}
        moved = move_to(env, pose, gripper=CLOSE, arm=arm, tolerance=0.01, angle_tolerance=0.06, **kwargs)
        if not moved.ok and not moved.reason.startswith("blocked"):
            return record.result(False, f"{moved.reason} (during {name})", heading_deg=heading_deg)
    level = end_pose.translated([0.0, 0.0, LIFT_HEIGHT])
    level = Pose(level.position, above.quat_wxyz)
    lifted = move_to(env, level, gripper=CLOSE, arm=arm, speed=0.1, tolerance=0.02, angle_tolerance=0.08)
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
        return record.result(True, **details)
    if not intact(env, handle_part):
        return record.result(False, "broke: the blade came off", **details)
    return record.result(
        False,
        f"missed: the lettuce is {measured['lettuce_height'] * 100:.1f} cm up"
        f"{' on the tool' if measured['lettuce_on_part'] else ', not on the tool'}",
        **details,
    )
