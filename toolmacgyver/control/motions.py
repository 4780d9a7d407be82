"""Driving the arm of a tool-construction environment: moves, the gripper, and the environment they need.

Every motion returns a :class:`~toolmacgyver.control.results.MotionResult`; a physical failure (an unreachable
pose, a blocked move, a grasp that did not take) is a :class:`~toolmacgyver.control.results.Status` other than
``OK`` with a reason, never an exception. Exceptions are for programming errors: an environment without the
``MINK_ARM_IK`` controller, a malformed pose.

The environment must have been made with the ``MINK_ARM_IK`` controller (:func:`make_env` does it). The arm
(:mod:`toolmacgyver.control.arm`), the results (:mod:`toolmacgyver.control.results`) and the paths
(:mod:`toolmacgyver.control.paths`) live in their own modules; their names are importable from here too.
"""

from __future__ import annotations

import numpy as np

from ..errors import InputError
from ..sim.boundary import ToolEnv
from .arm import CLOSE as CLOSE
from .arm import MIN_JERK_PEAK_ACCELERATION as MIN_JERK_PEAK_ACCELERATION
from .arm import OPEN as OPEN
from .arm import PACE_FRACTION as PACE_FRACTION
from .arm import REACH_IK_ANGLE_TOL as REACH_IK_ANGLE_TOL
from .arm import REACH_IK_TOL as REACH_IK_TOL
from .arm import REACH_TOL as REACH_TOL
from .arm import TURN_TOL as TURN_TOL
from .arm import Arm as Arm
from .paths import JOINT_PATH_SPEED as JOINT_PATH_SPEED
from .paths import MOVE_SPEED as MOVE_SPEED
from .paths import PATH_CHECK_ITERATIONS as PATH_CHECK_ITERATIONS
from .paths import PATH_CHECKS as PATH_CHECKS
from .paths import PATH_JUMP as PATH_JUMP
from .paths import POSTURE_TOL as POSTURE_TOL
from .paths import TURN_SPEED as TURN_SPEED
from .paths import plan_path as plan_path
from .paths import waypoints as waypoints
from .pose import Pose
from .results import MotionResult as MotionResult
from .results import Record as Record
from .results import Status as Status


def move_to(
    env: ToolEnv,
    pose: Pose,
    *,
    speed: float = MOVE_SPEED,
    angular_speed: float = TURN_SPEED,
    gripper: float | None = None,
    tolerance: float = REACH_TOL,
    angle_tolerance: float = TURN_TOL,
    settle_steps: int = 20,
    posture: np.ndarray | None = None,
    paced: bool = False,
    arm: Arm | None = None,
) -> MotionResult:
    """Move the grip site to ``pose`` through interpolated waypoints (see :func:`waypoints`).

    The goal is checked with the offline IK first: an unreachable one fails at once
    (:attr:`Status.UNREACHABLE`), without moving. A move that ends farther than ``tolerance`` [m] /
    ``angle_tolerance`` [rad] from the goal (stopped by a contact, say) fails with :attr:`Status.BLOCKED`.
    ``gripper`` keeps its last command by default.
    ``posture`` (n,) [rad], an IK solution at ``pose``, is the arm posture to arrive in (a joint-space path
    when the straight line would end in another one). ``paced`` slows the move where the joints' torque
    limits need it (see :func:`plan_path`).
    """
    if not isinstance(pose, Pose):
        raise InputError(f"pose must be a toolmacgyver.control.Pose, got {type(pose).__name__}")
    arm = arm or Arm(env)
    record = arm.record()
    ik = arm.reach(pose)
    if not ik.converged:
        return record.result(
            Status.UNREACHABLE,
            f"IK left {ik.position_error * 1e3:.1f} mm / {np.degrees(ik.orientation_error):.1f}"
            f" deg ({ik.message})",
            ik_position_error=ik.position_error,
            ik_orientation_error=ik.orientation_error,
        )
    if posture is not None:
        posture = np.asarray(posture, dtype=float)
        position_error, angle = arm.controller.ik.forward(posture).distance(pose)
        if position_error > REACH_IK_TOL or angle > REACH_IK_ANGLE_TOL:
            raise InputError(
                f"posture puts the grip site {position_error * 1e3:.1f} mm / {np.degrees(angle):.1f} deg "
                "from the pose: it must be an IK solution at the pose"
            )
    path, mode, joints = plan_path(
        arm,
        pose,
        ik.q if posture is None else posture,
        speed=speed,
        angular_speed=angular_speed,
        arrive_at=posture is not None,
        paced=paced,
    )
    arm.follow(path, gripper, joints=joints)
    position_error, angle = arm.settle(
        pose, gripper=gripper, max_steps=settle_steps, tolerance=tolerance, angle_tolerance=angle_tolerance
    )
    details = {"position_error": position_error, "orientation_error": angle, "path": mode}
    if position_error > tolerance or angle > angle_tolerance:
        return record.result(
            Status.BLOCKED,
            f"{position_error * 1e3:.1f} mm / {np.degrees(angle):.1f} deg from the goal",
            **details,
        )
    return record.result(Status.OK, **details)


def _gripper(env: ToolEnv, command: float, steps: int, arm: Arm | None) -> tuple[Arm, MotionResult]:
    arm = arm or Arm(env)
    record = arm.record()
    hold = arm.commanded_pose
    for _ in range(steps):
        arm.step(hold, command)
    fingers = arm.data.qpos[arm.robot._ref_gripper_joint_pos_indexes[arm.controller.arm]]
    return arm, record.result(Status.OK, finger_qpos=np.asarray(fingers).tolist(), held=arm.held)


def open_gripper(env: ToolEnv, *, steps: int = 8, arm: Arm | None = None) -> MotionResult:
    """Open the fingers in place (the grasp assist lets go of any part)."""
    return _gripper(env, OPEN, steps, arm)[1]


def close_gripper(env: ToolEnv, *, steps: int = 10, arm: Arm | None = None) -> MotionResult:
    """Close the fingers in place; ``details["held"]`` names the part the grasp assist took, if any."""
    return _gripper(env, CLOSE, steps, arm)[1]


def make_env(
    env_name: str = "ToolConstructionHammer", robot: str = "Panda", *, seed: int | None = 0, **kwargs
):
    """``robosuite.make(env_name, robots=robot, controller_configs=<MINK_ARM_IK for robot>, seed=seed, ...)``."""
    import robosuite

    from ..sim import env as _env  # noqa: F401  (robosuite fixes and environment registration)
    from . import controller as _controller

    kwargs.setdefault("controller_configs", _controller.load_controller_config(robot))
    return robosuite.make(env_name, robots=robot, seed=seed, **kwargs)
