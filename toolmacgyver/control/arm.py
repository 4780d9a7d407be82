"""The arm of a tool-construction environment as the motions drive it (:class:`Arm`): its measured and
commanded state, offline reachability, torque-limited pacing, and stepping the environment with pose actions.

The environment must have been made with the ``MINK_ARM_IK`` controller (:func:`toolmacgyver.control.make_env`
does it).
"""

from __future__ import annotations

from collections.abc import Iterable

import mujoco
import numpy as np

from ..errors import InputError
from ..sim.boundary import ToolEnv
from .controller import MinkArmIK
from .ik import IKResult
from .pose import Pose
from .results import Record

#: Gripper commands of robosuite's parallel grippers.
OPEN, CLOSE = -1.0, 1.0
#: A pose is within reach when the offline IK gets within these [m], [rad] of it.
REACH_IK_TOL = 5e-4
REACH_IK_ANGLE_TOL = 5e-3
#: A paced move lasts long enough that every joint's peak acceleration along the minimum-jerk profile (10/sqrt(3)
#: times its travel over the duration squared) stays within PACE_FRACTION of what its actuator can give it: the
#: torque limit less the present gravity load, over the joint's inertia (mass-matrix diagonal, with the
#: armature). Sawyer's wrist (9 N m, armature 1 kg m^2) is the joint this slows. Measured on the hammer's
#: turn-over (hammer scene, seed 0): unpaced (1.05 s) its joint-4 torque command saturates 20-fold, the hand
#: leaves the path by 19 cm and B+C's joint breaks at 11.2 N before the blow; at 0.5 (1.3 s) still 17-fold and
#: 17 cm (the diagonal ignores the coupling with the other joints); at 0.2 (2.1 s) 6-fold, 5 cm, 4.7 N.
PACE_FRACTION = 0.2
MIN_JERK_PEAK_ACCELERATION = 10.0 / np.sqrt(3.0)
#: A move has arrived when the grip site is this close [m] to its goal ...
REACH_TOL = 0.004
#: ... and turned to within this angle [rad].
TURN_TOL = 0.03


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
