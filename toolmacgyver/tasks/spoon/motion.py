"""The spoon test (paper, section VI): dip the held spoon into the bowl, drag it through the beans, lift."""

from __future__ import annotations

import numpy as np

from ... import rotations
from ...control._common import _part_pose
from ...control._tool import PeakLoads, head_geometry, holding_tool, intact
from ...control.motions import CLOSE, Arm, MotionResult, Status, move_to
from ...control.pose import Pose
from ...sim.boundary import ToolEnv

#: The scoop enters the bowl pitched SCOOP_PITCH_DEG [deg] towards the drag (its far rim low, its opening
#: facing the beans), its back SCOOP_BACK_MARGIN [m] inside the bowl's near wall and its lowest point
#: SCOOP_CLEARANCE [m] above the floor; it drags along the floor through the heap in the bowl's middle until
#: its centre is SCOOP_PAST [m] beyond the bowl's centre, levels there (the beans that rode in are trapped)
#: in LEVEL_STEPS equal turns, rising LEVEL_RISE [m] on the way, and lifts SCOOP_LIFT [m], all at SCOOP_SPEED
#: [m/s]. Levelling in one straight move swung the rim down through the heap: 8 N on the 8 N joint of a
#: Sawyer's spoon, which broke (measured); in four rising turns, 6 N.
SCOOP_PITCH_DEG = 35.0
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
    arm = arm if arm is not None else Arm(env)
    record = arm.record()
    failed = holding_tool(env, arm, handle_part, record)
    if failed:
        return failed
    data, model = env.mj_data, env.mj_model
    spec = env.fixture.spec
    bowl = data.xpos[model.body("fixture_bowl").id].copy()
    floor = bowl[2] + spec.wall_thickness
    site = arm.site_pose
    points, handle, _ = head_geometry(env, handle_part, site.position)
    opening = _opening(points)
    part = _part_pose(env, handle_part)
    part_from_site = part.inverse().compose(site)
    points_part = part.inverse().apply(points)
    opening_part = part.rotation.T @ opening
    handle_axis = part.rotation.T @ handle
    handle_axis = handle_axis - (handle_axis @ opening_part) * opening_part
    handle_axis /= np.linalg.norm(handle_axis)
    centre_part = points_part.mean(axis=0)
    base = np.asarray(env.robots[0].base_pos)
    radial = np.array([*(bowl[:2] - base[:2]), 0.0])
    radial /= np.linalg.norm(radial)
    inner = spec.radius - spec.wall_thickness
    plan = None
    for heading_deg in SCOOP_HEADINGS_DEG:
        forward = rotations.matrix_from_yaw(np.radians(heading_deg)) @ radial
        side = np.cross([0.0, 0.0, 1.0], forward)

        def placed(pitch_deg, along, up, forward=forward, side=side):
            """The hand pose that puts the scoop pitched ``pitch_deg``, its centre ``along`` [m] from the
            bowl's centre towards ``forward`` and its lowest point ``up`` [m] above the dragging height."""
            pitch = rotations.matrix_from_rotvec(side * np.radians(pitch_deg))
            target = np.column_stack([pitch @ [0.0, 0.0, 1.0], pitch @ forward])
            rotation = rotations.align_vectors(
                target.T, np.column_stack([opening_part, handle_axis]).T, weights=[10.0, 1.0]
            )
            world = (points_part - centre_part) @ rotation.T
            if along is None:  # the scoop's back just inside the near wall
                along = -inner + SCOOP_BACK_MARGIN - float((world @ forward).min())
            centre = bowl + forward * along
            low = floor + SCOOP_CLEARANCE - world[:, 2].min() + up
            origin = np.array([*centre[:2], low]) - rotation @ centre_part
            pose = Pose.from_matrix(origin, rotation).compose(part_from_site)
            return pose, along

        dip, start = placed(SCOOP_PITCH_DEG, None, 0.0)
        poses = [
            placed(SCOOP_PITCH_DEG, start, 0.08)[0],
            dip,
            placed(SCOOP_PITCH_DEG, SCOOP_PAST, 0.0)[0],
            *(
                placed(SCOOP_PITCH_DEG * (1.0 - f), SCOOP_PAST, LEVEL_RISE * f)[0]
                for f in np.linspace(0.0, 1.0, LEVEL_STEPS + 1)[1:]
            ),
            placed(0.0, SCOOP_PAST, SCOOP_LIFT)[0],
        ]
        if all(arm.reach(p).converged for p in poses):
            plan = (heading_deg, poses)
            break
    if plan is None:
        return record.result(Status.UNREACHABLE, "no heading puts the spoon into the bowl")
    heading_deg, (above, dip, dragged, *levelling, lifted_pose) = plan
    peaks = PeakLoads(env)
    stages = (
        ("above", above, None),
        ("dip", dip, SCOOP_SPEED),
        ("drag", dragged, SCOOP_SPEED),
        *(("level", pose, SCOOP_SPEED) for pose in levelling),
        ("lift", lifted_pose, SCOOP_SPEED),
    )
    for name, pose, speed in stages:
        kwargs = {"speed": speed, "angular_speed": 0.8} if speed else {}
        moved = move_to(env, pose, gripper=CLOSE, arm=arm, tolerance=0.01, angle_tolerance=0.06, **kwargs)
        if not moved.ok and moved.status is not Status.BLOCKED:
            return record.failure_of(moved, f"during {name}", heading_deg=heading_deg)
    for _ in range(10):
        arm.step(arm.commanded_pose, CLOSE)
    loads = peaks.finish()
    measured = env.fixture.measure(data)
    details = {
        "beans_carried": int(measured["beans_carried"]),
        "beans_above_rim": int(measured["beans_above_rim"]),
        "peak_loads": loads,
        "heading_deg": heading_deg,
    }
    if env._check_success():
        return record.result(Status.OK, **details)
    if not intact(env, handle_part):
        return record.result(Status.BROKE, "the scoop came off", **details)
    return record.result(
        Status.MISSED, f"{details['beans_carried']} beans carried of {spec.success_beans}", **details
    )
