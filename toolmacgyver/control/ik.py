"""Inverse kinematics of one arm with mink: a site (the gripper's grip site) to a world pose.

The solver works on a kinematic copy of the environment's model: the chain of bodies and joints from the
world to the site, nothing else (:func:`~toolmacgyver.control.chain.kinematic_chain`), in its own ``MjData``
(mink's ``Configuration``), so nothing it does touches the running simulation and its QP has the arm's few
degrees of freedom rather than the scene's hundreds (every free part and bean is 6 more). A joint of the chain
that is not an arm joint is frozen at the model's ``qpos0``; the arm's redundancy is resolved by a weak posture
task towards a rest posture. "Did not converge" is a result (:class:`IKResult`), never an exception.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import mink
import mujoco
import numpy as np
from numpy.typing import ArrayLike

from .. import _checks as checks
from ..errors import InputError
from .chain import kinematic_chain
from .pose import Pose


@dataclass(frozen=True)
class IKOptions:
    """Settings of :class:`ArmIK`.

    Parameters
    ----------
    position_cost, orientation_cost : float
        Weights of the frame task [1/m], [1/rad]: a 1 mm error weighs as much as a 1 mrad one.
    posture_cost : float
        Weight of the rest-posture task on the arm joints [1/rad]; small, it only picks among redundant
        solutions.
    lm_damping : float
        Levenberg-Marquardt damping of the frame task: keeps steps bounded near singularities and for
        unreachable targets.
    damping : float
        Global Tikhonov damping of the QP.
    solver : str
        A qpsolvers backend (``"daqp"`` or ``"quadprog"``).
    position_tol : float
        Converged when the site is within this distance [m] of the target ...
    orientation_tol : float
        ... and within this angle [rad].
    max_iterations : int
        Iterations of one offline solve.
    stall_iterations : int
        An offline solve stops early when the error has not improved by 1 % for this many iterations.
    """

    position_cost: float = 1.0
    orientation_cost: float = 1.0
    posture_cost: float = 1e-3
    lm_damping: float = 1e-3
    damping: float = 1e-6
    solver: str = "daqp"
    position_tol: float = 1e-4
    orientation_tol: float = 1e-3
    max_iterations: int = 150
    stall_iterations: int = 20

    def __post_init__(self) -> None:
        for name in ("position_cost", "orientation_cost", "position_tol", "orientation_tol"):
            checks.positive(getattr(self, name), f"IKOptions.{name}")
        for name in ("posture_cost", "lm_damping", "damping"):
            checks.non_negative(getattr(self, name), f"IKOptions.{name}")
        for name in ("max_iterations", "stall_iterations"):
            checks.at_least(getattr(self, name), f"IKOptions.{name}", 1)
        import qpsolvers

        if self.solver not in qpsolvers.available_solvers:
            raise InputError(
                f"IKOptions.solver {self.solver!r} is not installed; available: "
                + ", ".join(sorted(qpsolvers.available_solvers))
            )


@dataclass(frozen=True)
class IKResult:
    """The outcome of one IK solve.

    ``q`` (n,) are the arm joint positions [rad] (in the order of ``ArmIK.joints``) reached by the solver,
    ``position_error`` [m] and ``orientation_error`` [rad] what is left at ``q``, ``iterations`` how many QP
    steps were taken, ``converged`` whether both errors are within the tolerances. ``message`` says why a
    solve stopped when it did not converge.
    """

    q: np.ndarray
    position_error: float
    orientation_error: float
    iterations: int
    converged: bool
    message: str = ""


class ArmIK:
    """mink IK for the joints ``joints`` of ``model`` driving the site ``site`` to a world pose.

    Parameters
    ----------
    model : mujoco.MjModel
        The model (shared, read-only); the solver keeps its own ``MjData``.
    joints : sequence of str
        The arm's hinge/slide joints, in the order of ``IKResult.q``.
    site : str
        The controlled site (e.g. ``"gripper0_right_grip_site"``).
    rest : (n,) float, optional
        The posture [rad] the posture task pulls towards; default: ``qpos0`` of the arm joints.
    options : IKOptions
    """

    def __init__(
        self,
        model: mujoco.MjModel,
        joints: Sequence[str],
        site: str,
        *,
        rest: ArrayLike | None = None,
        options: IKOptions | None = None,
    ):
        self.model = model
        self.options = options or IKOptions()
        self.joints = tuple(joints)
        if not self.joints:
            raise InputError("ArmIK needs at least one arm joint")
        ids = []
        for name in self.joints:
            jid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, name)
            if jid < 0:
                raise InputError(f"ArmIK: no joint {name!r} in the model")
            if int(model.jnt_type[jid]) not in (
                int(mujoco.mjtJoint.mjJNT_HINGE),
                int(mujoco.mjtJoint.mjJNT_SLIDE),
            ):
                raise InputError(f"ArmIK: joint {name!r} is not a hinge or slide joint")
            ids.append(jid)
        self.site = site
        if mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, site) < 0:
            raise InputError(f"ArmIK: no site {site!r} in the model")
        # Indices into the environment's model (what callers read the measured joints with) ...
        self.qpos_indices = np.array([model.jnt_qposadr[j] for j in ids], dtype=int)
        self.dof_indices = np.array([model.jnt_dofadr[j] for j in ids], dtype=int)
        self.lower = np.where(model.jnt_limited[ids], model.jnt_range[ids, 0], -np.inf)
        self.upper = np.where(model.jnt_limited[ids], model.jnt_range[ids, 1], np.inf)
        rest_q = self._arm_vector(rest, "rest") if rest is not None else model.qpos0[self.qpos_indices]
        self.rest = np.array(rest_q, dtype=float)

        # ... and into the chain model the solver works on.
        self.kinematics = kinematic_chain(model, site)
        chain = self.kinematics
        self._site_id = mujoco.mj_name2id(chain, mujoco.mjtObj.mjOBJ_SITE, site)
        chain_ids = []
        for name in self.joints:
            jid = mujoco.mj_name2id(chain, mujoco.mjtObj.mjOBJ_JOINT, name)
            if jid < 0:
                raise InputError(f"ArmIK: joint {name!r} does not move site {site!r}")
            chain_ids.append(jid)
        self._chain_qpos = np.array([chain.jnt_qposadr[j] for j in chain_ids], dtype=int)
        chain_dofs = {int(chain.jnt_dofadr[j]) for j in chain_ids}
        self._q0 = chain.qpos0.copy()

        opts = self.options
        self.configuration = mink.Configuration(chain, self._q0)
        self._frame_task = mink.FrameTask(
            site,
            "site",
            position_cost=opts.position_cost,
            orientation_cost=opts.orientation_cost,
            lm_damping=opts.lm_damping,
        )
        posture_cost = np.zeros(chain.nv)
        posture_cost[sorted(chain_dofs)] = opts.posture_cost
        self._posture_task = mink.PostureTask(chain, cost=posture_cost)
        target = self._q0.copy()
        target[self._chain_qpos] = self.rest
        self._posture_task.set_target(target)
        frozen = sorted(set(range(chain.nv)) - chain_dofs)
        self._constraints = [mink.DofFreezingTask(chain, dof_indices=frozen)] if frozen else []
        self._limits: list = [mink.ConfigurationLimit(chain)]
        self._velocity_limits: dict[float, mink.VelocityLimit] = {}

    def _arm_vector(self, value: ArrayLike, name: str) -> np.ndarray:
        return checks.vector(value, name, len(self.joints), what=f"joint positions [rad] for {self.joints}")

    # -- kinematics --------------------------------------------------------------------------------------

    def forward(self, q: ArrayLike) -> Pose:
        """The site's world pose at arm joint positions ``q`` (n,) [rad]."""
        self._set(self._arm_vector(q, "q"))
        return self._site_pose()

    def _set(self, q_arm: np.ndarray) -> None:
        full = self._q0.copy()
        full[self._chain_qpos] = np.clip(q_arm, self.lower, self.upper)
        self.configuration.update(full)

    def _site_pose(self) -> Pose:
        data = self.configuration.data
        return Pose.from_matrix(data.site_xpos[self._site_id], data.site_xmat[self._site_id].reshape(3, 3))

    def _errors(self, target: Pose) -> tuple[float, float]:
        data = self.configuration.data
        position_error = float(np.linalg.norm(data.site_xpos[self._site_id] - target.position))
        rotation = data.site_xmat[self._site_id].reshape(3, 3)
        relative = target.rotation.T @ rotation
        angle = float(np.arccos(np.clip((np.trace(relative) - 1.0) / 2.0, -1.0, 1.0)))
        return position_error, angle

    # -- solving -----------------------------------------------------------------------------------------

    def solve(
        self,
        target: Pose,
        q_start: ArrayLike,
        *,
        max_iterations: int | None = None,
        dt: float = 1.0,
        max_joint_speed: float | None = None,
        orientation: bool = True,
        position_tol: float | None = None,
        orientation_tol: float | None = None,
    ) -> IKResult:
        """Joint positions that put the site at ``target``, starting from ``q_start`` (n,) [rad].

        Parameters
        ----------
        target : Pose
            World pose of the site.
        q_start : (n,) float
            Where the iteration starts (the current or the previously commanded joints).
        max_iterations : int, optional
            Default ``options.max_iterations``; the stall test applies only to offline solves (> 5 iterations).
        dt : float
            Time step [s] of one iteration; with ``max_joint_speed`` [rad/s] each iteration moves every joint
            by at most ``max_joint_speed * dt`` (what the controller uses to bound the arm's speed).
        orientation : bool
            ``False`` ignores the orientation of the target (position-only IK).
        position_tol, orientation_tol : float, optional
            Override the options' tolerances [m], [rad] for this solve.
        """
        tol_p, tol_r, limit, limits = self._solve_settings(
            target,
            max_iterations=max_iterations,
            dt=dt,
            max_joint_speed=max_joint_speed,
            position_tol=position_tol,
            orientation_tol=orientation_tol,
        )
        opts = self.options
        self._frame_task.set_orientation_cost(opts.orientation_cost if orientation else 0.0)
        self._frame_task.set_target(
            mink.SE3.from_rotation_and_translation(mink.SO3(wxyz=target.quat_wxyz), target.position)
        )
        self._set(self._arm_vector(q_start, "q_start"))
        converged, iterations, message, position_error, angle = self._iterate(
            target, dt=dt, limits=limits, limit=limit, tol_p=tol_p, tol_r=tol_r, orientation=orientation
        )
        q = self.configuration.q[self._chain_qpos].copy()
        q.setflags(write=False)
        if not converged and not message:
            message = f"not within tolerance after {iterations} iterations"
        return IKResult(
            q=q,
            position_error=position_error,
            orientation_error=angle,
            iterations=iterations,
            converged=bool(converged),
            message="" if converged else message,
        )

    def _solve_settings(
        self,
        target: Pose,
        *,
        max_iterations: int | None,
        dt: float,
        max_joint_speed: float | None,
        position_tol: float | None,
        orientation_tol: float | None,
    ) -> tuple[float, float, int, list]:
        """A solve's arguments checked: its tolerances [m], [rad], iteration limit and mink limits."""
        if not isinstance(target, Pose):
            raise InputError(f"target must be a Pose, got {type(target).__name__}")
        opts = self.options
        tol_p = (
            opts.position_tol
            if position_tol is None
            else checks.positive(position_tol, "position_tol", unit="m")
        )
        tol_r = (
            opts.orientation_tol
            if orientation_tol is None
            else checks.positive(orientation_tol, "orientation_tol", unit="rad")
        )
        limit = (
            opts.max_iterations
            if max_iterations is None
            else checks.at_least(max_iterations, "max_iterations", 0)
        )
        checks.positive(dt, "dt", unit="s")
        limits = self._limits
        if max_joint_speed is not None:
            speed = checks.positive(max_joint_speed, "max_joint_speed", unit="rad/s")
            limits = [*limits, self._velocity_limit(speed)]
        return tol_p, tol_r, limit, limits

    def _iterate(
        self,
        target: Pose,
        *,
        dt: float,
        limits: list,
        limit: int,
        tol_p: float,
        tol_r: float,
        orientation: bool,
    ) -> tuple[bool, int, str, float, float]:
        """QP steps from the present configuration until the site is within the tolerances of ``target``,
        ``limit`` steps were taken, the error stalled or the QP failed: (converged, iterations, message,
        position error [m], angle [rad])."""
        opts = self.options
        position_error, angle = self._errors(target)
        best, since_best, iterations, message = np.inf, 0, 0, ""
        while True:
            error = position_error / tol_p + (angle / tol_r if orientation else 0.0)
            converged = position_error <= tol_p and (not orientation or angle <= tol_r)
            if converged or iterations >= limit:
                break
            if error < 0.99 * best:
                best, since_best = error, 0
            else:
                since_best += 1
                if limit > 5 and since_best >= opts.stall_iterations:
                    message = f"stalled after {iterations} iterations"
                    break
            try:
                velocity = mink.solve_ik(
                    self.configuration,
                    [self._frame_task, self._posture_task],
                    dt,
                    opts.solver,
                    damping=opts.damping,
                    limits=limits,
                    constraints=self._constraints,
                )
            except mink.NoSolutionFound:
                message = f"QP solver {opts.solver} found no solution at iteration {iterations}"
                break
            self.configuration.integrate_inplace(velocity, dt)
            iterations += 1
            position_error, angle = self._errors(target)
        return converged, iterations, message, position_error, angle

    def _velocity_limit(self, speed: float) -> mink.VelocityLimit:
        if speed not in self._velocity_limits:
            self._velocity_limits[speed] = mink.VelocityLimit(
                self.kinematics, {j: speed for j in self.joints}
            )
        return self._velocity_limits[speed]
