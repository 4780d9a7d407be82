"""Driving the arm of a tool-construction environment: waypoints, moves, the gripper, and their results.

Every motion returns a :class:`MotionResult`; a physical failure (an unreachable pose, a blocked move, a grasp
that did not take) is a :class:`Status` other than ``OK`` with a reason, never an exception. Exceptions are for
programming errors: an environment without the ``MINK_ARM_IK`` controller, a malformed pose.

The environment must have been made with the ``MINK_ARM_IK`` controller (:func:`make_env` does it).
"""

from __future__ import annotations

import dataclasses
import enum
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from typing import Any

import mujoco
import numpy as np

from .. import _checks as checks
from ..errors import InputError
from ..sim.boundary import ToolEnv
from .controller import MinkArmIK
from .ik import IKResult
from .pose import Pose

#: Gripper commands of robosuite's parallel grippers.
OPEN, CLOSE = -1.0, 1.0
#: Default Cartesian speed [m/s] and angular speed [rad/s] of a move.
MOVE_SPEED = 0.25
TURN_SPEED = 1.5
#: A pose is within reach when the offline IK gets within these [m], [rad] of it.
REACH_IK_TOL = 5e-4
REACH_IK_ANGLE_TOL = 5e-3
#: Straight-line paths are checked at this many points; a joint jump [rad] bigger than PATH_JUMP between two
#: of them (or a point the IK misses) means the line is not followable, and a joint-space path at
#: JOINT_PATH_SPEED [rad/s] is taken instead.
PATH_CHECKS = 12
PATH_CHECK_ITERATIONS = 60
PATH_JUMP = 0.6
JOINT_PATH_SPEED = 1.0
#: A paced move lasts long enough that every joint's peak acceleration along the minimum-jerk profile (10/sqrt(3)
#: times its travel over the duration squared) stays within PACE_FRACTION of what its actuator can give it: the
#: torque limit less the present gravity load, over the joint's inertia (mass-matrix diagonal, with the
#: armature). Sawyer's wrist (9 N m, armature 1 kg m^2) is the joint this slows. Measured on the hammer's
#: turn-over (hammer scene, seed 0): unpaced (1.05 s) its joint-4 torque command saturates 20-fold, the hand
#: leaves the path by 19 cm and B+C's joint breaks at 11.2 N before the blow; at 0.5 (1.3 s) still 17-fold and
#: 17 cm (the diagonal ignores the coupling with the other joints); at 0.2 (2.1 s) 6-fold, 5 cm, 4.7 N.
PACE_FRACTION = 0.2
MIN_JERK_PEAK_ACCELERATION = 10.0 / np.sqrt(3.0)
#: A move told which arm posture to arrive in takes the straight line only when the IK following it ends within
#: this [rad] (every joint) of that posture.
POSTURE_TOL = 0.05
#: A move has arrived when the grip site is this close [m] to its goal ...
REACH_TOL = 0.004
#: ... and turned to within this angle [rad].
TURN_TOL = 0.03


class Status(enum.Enum):
    """What became of a motion: ``OK``, or the kind of failure. Callers branch on this, never on the reason.

    A value is the word the logs use (``"grasp failed"``, with its space, as the sweep's failure counts and
    earlier ``runs.jsonl`` files have it); ``Status(value)`` reads one back from a log.
    """

    OK = "ok"
    #: The IK cannot put the hand there (or no heading, grasp or swing of a plan is within reach).
    UNREACHABLE = "unreachable"
    #: A move stopped short of its goal (a contact in the way), or a part stayed in the opened hand.
    BLOCKED = "blocked"
    #: The part cannot be held (too wide, too thin), did not come up with the fingers, or is not in the hand.
    GRASP_FAILED = "grasp failed"
    #: Like poles repelled.
    REFUSED = "refused"
    #: No magnets engaged within the approach's time.
    TIMEOUT = "timeout"
    #: A magnet joint let go.
    BROKE = "broke"
    #: The tool test ran with the tool whole and did not achieve the task (nail not in, too few beans ...).
    MISSED = "missed"

    def message(self, reason: str) -> str:
        """``"<status>: <reason>"`` (``"ok"`` for OK): one line for people to read, never to parse."""
        return "ok" if self is Status.OK else f"{self.value}: {reason}"


@dataclass(frozen=True)
class MotionResult:
    """What a motion or a primitive did.

    Parameters
    ----------
    status : Status
        ``Status.OK`` when it achieved what it was asked, else the kind of failure.
    reason : str
        ``"ok"``, or why not in plain words, without the status (``"IK left 36.9 mm / 1.1 deg (stalled)
        (during carry)"``); :attr:`message` puts the two together.
    steps : int
        Environment (policy) steps taken.
    sim_time : float
        Simulated time they took [s].
    events : tuple of dict
        Magnet events (``source="magnet"``: ``kind`` engaged / refused / broke, ``parts``, ``magnets``,
        ``load`` [N], ``time`` [s]) and grasp events (``source="grasp"``) that happened meanwhile, in order.
    details : Mapping
        Measured figures particular to the motion (errors, loads, heights ...), JSON-friendly.
    """

    status: Status
    reason: str = "ok"
    steps: int = 0
    sim_time: float = 0.0
    events: tuple = ()
    details: Mapping[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if not isinstance(self.status, Status):
            raise InputError(
                f"a MotionResult's status must be a toolmacgyver.control.Status "
                f"({', '.join(s.name for s in Status)}), got {self.status!r}"
            )

    @property
    def ok(self) -> bool:
        """Whether it achieved what it was asked (``status is Status.OK``)."""
        return self.status is Status.OK

    @property
    def message(self) -> str:
        """``"<status>: <reason>"`` (``"ok"`` when ok), for printing."""
        return self.status.message(self.reason)

    def to_dict(self) -> dict[str, Any]:
        """A JSON-serialisable dict (for attempt logs)."""
        return {
            "ok": self.ok,
            "status": self.status.value,
            "reason": self.reason,
            "steps": self.steps,
            "sim_time": self.sim_time,
            "events": [dict(e) for e in self.events],
            "details": _jsonable(self.details),
        }


def _jsonable(value: Any) -> Any:
    if isinstance(value, Mapping):
        return {str(k): _jsonable(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_jsonable(v) for v in value]
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, MotionResult):
        return value.to_dict()
    if isinstance(value, Status):
        return value.value
    return value


class Arm:
    """The arm of a tool-construction environment, as the primitives drive it.

    Wraps the env's ``MINK_ARM_IK`` controller: reads the grip site's pose, checks reachability offline with
    the same mink solver, and steps the environment with pose actions. One ``Arm`` may serve a whole build;
    :meth:`record` starts the record (steps, time, magnet and grasp events) of one motion.
    """

    def __init__(self, env: ToolEnv):
        robot = env.robots[0]
        controller = robot.composite_controller
        if not isinstance(controller, MinkArmIK):
            raise InputError(
                f"the environment's controller is {type(controller).__name__}; the motion primitives need "
                "MINK_ARM_IK (make the env with controller_configs=toolmacgyver.control.load_controller_config"
                "(robot), or use toolmacgyver.control.make_env)"
            )
        self.env = env
        self.robot = robot
        self.controller = controller
        self.site_id = robot.eef_site_id[controller.arm]
        self.steps_taken = 0

    # -- state -------------------------------------------------------------------------------------------

    @property
    def data(self) -> mujoco.MjData:
        return self.env.mj_data

    @property
    def model(self) -> mujoco.MjModel:
        return self.env.mj_model

    @property
    def joints(self) -> np.ndarray:
        """Measured arm joint positions (n,) [rad]."""
        return self.data.qpos[self.controller.ik.qpos_indices].copy()

    @property
    def site_pose(self) -> Pose:
        """Measured world pose of the grip site."""
        return Pose.from_matrix(
            self.data.site_xpos[self.site_id], self.data.site_xmat[self.site_id].reshape(3, 3)
        )

    @property
    def commanded_pose(self) -> Pose:
        """The last commanded grip-site pose (the measured one before the first command)."""
        action = self.controller.last_action
        if action is None:
            return self.site_pose
        return Pose.from_axis_angle(action[:3], action[3:6])

    @property
    def gripper_command(self) -> float:
        action = self.controller.last_action
        return OPEN if action is None else float(action[-1])

    @property
    def held(self) -> str | None:
        """The part the grasp assist holds, if any."""
        return self.env.grasp_assist.held

    def reach(self, pose: Pose, *, q_start: np.ndarray | None = None) -> IKResult:
        """Offline IK for the grip site at ``pose`` from ``q_start`` (default: the measured joints), within
        :data:`REACH_IK_TOL` [m] and :data:`REACH_IK_ANGLE_TOL` [rad]."""
        start = self.joints if q_start is None else q_start
        ik = self.controller.ik
        tolerances = {"position_tol": REACH_IK_TOL, "orientation_tol": REACH_IK_ANGLE_TOL}
        result = ik.solve(pose, start, **tolerances)
        if not result.converged:  # a second start at the rest posture gets out of a poor local minimum
            retry = ik.solve(pose, ik.rest, **tolerances)
            if retry.converged or retry.position_error < result.position_error:
                result = retry
        return result

    def paced_duration(self, travel: np.ndarray) -> float:
        """The shortest duration [s] of a minimum-jerk move of the arm joints by ``travel`` (n,) [rad] within
        the joints' torque limits (see :data:`PACE_FRACTION`)."""
        model, data = self.model, self.data
        dofs = self.controller.ik.dof_indices
        inertia = data.qM[model.dof_Madr[dofs]]
        part = self.controller.part_controllers[self.controller.arm]
        limit = np.abs(np.asarray(part.actuator_max, dtype=float))
        available = np.maximum(limit - np.abs(data.qfrc_bias[dofs]), 0.1 * limit)
        acceleration = PACE_FRACTION * available / inertia
        return float(np.sqrt(MIN_JERK_PEAK_ACCELERATION * np.abs(travel) / acceleration).max())

    # -- stepping ----------------------------------------------------------------------------------------

    def record(self) -> Record:
        """Start recording a motion: its steps, sim time and events until :meth:`Record.result`."""
        return Record(self)

    def step(self, pose: Pose, gripper: float | None = None) -> dict:
        """One environment step towards ``pose`` with gripper command ``gripper`` (default: unchanged)."""
        grip = self.gripper_command if gripper is None else float(gripper)
        action = np.concatenate([pose.position, pose.axis_angle, [grip]])
        _, _, _, info = self.env.step(action)
        self.steps_taken += 1
        return info

    # -- motions -----------------------------------------------------------------------------------------

    def follow(self, poses: Iterable[Pose], gripper: float | None = None, *, joints=None) -> None:
        """Step through ``poses``; with ``joints`` (one (n,) joint vector [rad] per pose, from a joint-space
        plan), the controller's IK starts each step at the planned joints, so it stays on the plan's branch."""
        if joints is None:
            for pose in poses:
                self.step(pose, gripper)
            return
        for pose, q in zip(poses, joints, strict=True):
            self.controller.seed(q)
            self.step(pose, gripper)

    def settle(
        self,
        goal: Pose,
        *,
        gripper: float | None = None,
        max_steps: int = 20,
        tolerance: float = REACH_TOL,
        angle_tolerance: float = TURN_TOL,
    ) -> tuple[float, float]:
        """Hold ``goal`` until the grip site is within the tolerances (or ``max_steps``); returns the errors."""
        position_error, angle = self.site_pose.distance(goal)
        for _ in range(max_steps):
            if position_error <= tolerance and angle <= angle_tolerance:
                break
            self.step(goal, gripper)
            position_error, angle = self.site_pose.distance(goal)
        return position_error, angle


class Record:
    """The steps, simulated time and events of an :class:`Arm` from its creation until :meth:`result`."""

    def __init__(self, arm: Arm):
        self.arm = arm
        self._magnets = len(arm.env.magnets.events)
        self._grasps = len(arm.env.grasp_assist.events)
        self._steps = arm.steps_taken
        self._time = float(arm.data.time)

    def events(self) -> tuple[dict, ...]:
        """Magnet and grasp events since the record began, in time order."""
        env = self.arm.env
        magnet = [{"source": "magnet", **_event_dict(e)} for e in env.magnets.events[self._magnets :]]
        grasp = [
            {"source": "grasp", "time": t, "kind": kind, "part": part}
            for t, kind, part in env.grasp_assist.events[self._grasps :]
        ]
        return tuple(sorted(magnet + grasp, key=lambda e: e["time"]))

    def result(self, status: Status, reason: str = "ok", **details) -> MotionResult:
        """The motion's result: ``status`` and ``reason`` (plain words, without the status), with the steps,
        time and events since the record began and ``details`` (JSON-friendly measurements)."""
        return MotionResult(
            status=status,
            reason=reason,
            steps=self.arm.steps_taken - self._steps,
            sim_time=float(self.arm.data.time) - self._time,
            events=self.events(),
            details=details,
        )

    def failure_of(self, cause, context: str, **details) -> MotionResult:
        """This motion failed because ``cause`` (a failed :class:`MotionResult` or grasp plan) did: the same
        status, its reason followed by ``(context)`` (``"during lift"``); steps, time and events are this
        record's."""
        if cause.ok:
            raise InputError(f"failure_of needs a failed result, got one with status {cause.status.name}")
        return self.result(cause.status, f"{cause.reason} ({context})", **details)


def _event_dict(event) -> dict:
    values = dataclasses.asdict(event)
    values["parts"] = list(values["parts"])
    values["magnets"] = list(values["magnets"])
    return values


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
