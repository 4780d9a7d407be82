"""Where a move goes: minimum-jerk :func:`waypoints` between two poses, and :func:`plan_path`, which takes the
straight line when the IK can follow it and a joint-space path when it cannot."""

from __future__ import annotations

import numpy as np

from .. import _checks as checks
from .arm import REACH_IK_ANGLE_TOL, REACH_IK_TOL, Arm
from .pose import Pose

#: Default Cartesian speed [m/s] and angular speed [rad/s] of a move.
MOVE_SPEED = 0.25
TURN_SPEED = 1.5
#: Straight-line paths are checked at this many points; a joint jump [rad] bigger than PATH_JUMP between two
#: of them (or a point the IK misses) means the line is not followable, and a joint-space path at
#: JOINT_PATH_SPEED [rad/s] is taken instead.
PATH_CHECKS = 12
PATH_CHECK_ITERATIONS = 60
PATH_JUMP = 0.6
JOINT_PATH_SPEED = 1.0
#: A move told which arm posture to arrive in takes the straight line only when the IK following it ends within
#: this [rad] (every joint) of that posture.
POSTURE_TOL = 0.05


def waypoints(
    start: Pose, goal: Pose, *, period: float, speed: float = MOVE_SPEED, angular_speed: float = TURN_SPEED
) -> list[Pose]:
    """Poses, one per control period [s], from ``start`` to ``goal`` (the last is ``goal``).

    Position is linear and orientation slerped, both along a minimum-jerk time profile
    ``s(t) = 10 t^3 - 15 t^4 + 6 t^5``, so the motion starts and stops without a jolt (what a carried part
    and its magnet joint feel); the duration is set so the *average* speed is at most ``speed`` [m/s] and
    ``angular_speed`` [rad/s].
    """
    checks.positive(speed, "speed", unit="m/s")
    checks.positive(angular_speed, "angular_speed", unit="rad/s")
    checks.positive(period, "period", unit="s")
    distance, angle = start.distance(goal)
    duration = max(distance / speed, angle / angular_speed, period)
    count = int(np.ceil(duration / period))
    t = np.arange(1, count + 1) / count
    return start.interpolate(goal, 10 * t**3 - 15 * t**4 + 6 * t**5)


def plan_path(
    arm: Arm,
    goal: Pose,
    q_goal: np.ndarray,
    *,
    speed: float = MOVE_SPEED,
    angular_speed: float = TURN_SPEED,
    arrive_at: bool = False,
    paced: bool = False,
) -> tuple[list[Pose], str, list[np.ndarray] | None]:
    """Waypoints from the commanded pose to ``goal``: a straight line (``"cartesian"``) when the IK can follow
    it continuously from the present joint goal, else (``"joint"``) the poses along a joint-space path to
    ``q_goal`` (n,) [rad], an IK solution at ``goal`` (joint limits or a change of arm posture in the way),
    with the path's joint vectors (None for a straight line). With ``arrive_at``, the straight line must also
    end within :data:`POSTURE_TOL` of ``q_goal`` (a 7-joint arm reaches one pose in many postures). With
    ``paced``, the move is slowed where the joints' torque limits need it (:meth:`Arm.paced_duration`), and a
    straight line comes with its joint vectors too (the IK traced along it offline), so that the controller
    follows the traced posture instead of drifting in the arm's null space.
    """
    period = arm.controller.period
    path = waypoints(arm.commanded_pose, goal, period=period, speed=speed, angular_speed=angular_speed)
    ik = arm.controller.ik
    q = arm.controller.goal_joints
    stride = max(1, len(path) // PATH_CHECKS)
    feasible, travel = True, np.zeros(len(q))
    for pose in [*path[stride - 1 :: stride], path[-1]]:
        result = ik.solve(
            pose,
            q,
            max_iterations=PATH_CHECK_ITERATIONS,
            position_tol=REACH_IK_TOL,
            orientation_tol=REACH_IK_ANGLE_TOL,
        )
        if not result.converged or np.abs(result.q - q).max() > PATH_JUMP:
            feasible = False
            break
        travel += np.abs(result.q - q)
        q = np.array(result.q)
    if feasible and arrive_at:
        feasible = bool(np.abs(q - np.asarray(q_goal)).max() <= POSTURE_TOL)
    if feasible and not paced:
        return path, "cartesian", None
    if feasible:
        joints = _trace(ik, path, arm.controller.goal_joints)
        travel = np.abs(np.diff([arm.controller.goal_joints, *joints], axis=0)).sum(axis=0)
        needed = arm.paced_duration(travel)
        if needed > len(path) * period:
            scale = len(path) * period / needed
            path = waypoints(
                arm.commanded_pose,
                goal,
                period=period,
                speed=speed * scale,
                angular_speed=angular_speed * scale,
            )
            joints = _trace(ik, path, arm.controller.goal_joints)
        return path, "cartesian", joints
    q_start = arm.controller.goal_joints
    duration = max(len(path) * period, float(np.abs(q_goal - q_start).max()) / JOINT_PATH_SPEED)
    if paced:
        duration = max(duration, arm.paced_duration(q_goal - q_start))
    count = int(np.ceil(duration / period))
    t = np.arange(1, count + 1) / count
    s = 10 * t**3 - 15 * t**4 + 6 * t**5
    joints = [q_start + f * (q_goal - q_start) for f in s]
    return [ik.forward(q) for q in joints], "joint", joints


def _trace(ik, path: list[Pose], q: np.ndarray) -> list[np.ndarray]:
    """IK solutions along ``path``, each started from the one before (the first from ``q``)."""
    joints = []
    for pose in path:
        q = np.array(ik.solve(pose, q, position_tol=REACH_IK_TOL, orientation_tol=REACH_IK_ANGLE_TOL).q)
        joints.append(q)
    return joints
