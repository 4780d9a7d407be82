"""``MINK_ARM_IK``: a robosuite composite controller that takes a gripper pose and solves mink IK for it.

The action of one arm is ``[x, y, z, ax, ay, az, gripper]``: the grip site's target position [m] and
orientation (rotation vector, [rad]) in the **world** frame, then robosuite's gripper command (-1 open, +1
close). On every policy step the controller runs a few mink iterations (:class:`toolmacgyver.control.ArmIK`)
from the joint goal of the previous step, each bounded by ``max_joint_speed``, and hands the joint goal to a
``JOINT_POSITION`` part controller with ``input_type: absolute``. Large jumps in the commanded pose therefore
become a speed-limited approach, not a lunge.

Load it like any robosuite controller, after importing this module (which registers the type)::

    import toolmacgyver.control  # registers MINK_ARM_IK
    from robosuite.controllers import load_composite_controller_config
    config = load_composite_controller_config(controller="controllers/mink_ik_panda.json")
    env = robosuite.make("ToolConstructionHammer", robots="Panda", controller_configs=config)
"""

from __future__ import annotations

import json
from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any

import numpy as np
from robosuite.controllers.composite.composite_controller import (
    CompositeController,
    register_composite_controller,
)

from .. import _checks as checks
from .._data import data_dir
from ..errors import EnvironmentProblem, InputError
from ..sim.boundary import mj_model
from .ik import ArmIK, IKOptions, IKResult
from .pose import Pose

#: The controller configs shipped with the project: ``<repo>/controllers/mink_ik_<robot>.json``, or their
#: copy in an installed wheel.
CONTROLLER_DIR = data_dir("controllers")
CONTROLLER_NAME = "MINK_ARM_IK"


@dataclass(frozen=True)
class MinkSettings:
    """The ``composite_controller_specific_configs`` of a ``MINK_ARM_IK`` config (all optional).

    Parameters
    ----------
    ik_iterations : int
        mink iterations per policy step (it stops earlier once within the IK tolerances).
    max_joint_speed : float
        Bound on every arm joint's goal speed [rad/s].
    workspace_radius : float
        The position part of the action space is the robot base +- this [m] (robosuite's ``action_spec``).
    position_cost, orientation_cost, posture_cost, lm_damping, damping, solver, position_tol, orientation_tol
        As in :class:`toolmacgyver.control.IKOptions`.
    """

    ik_iterations: int = 4
    max_joint_speed: float = 3.0
    workspace_radius: float = 1.2
    position_cost: float = 1.0
    orientation_cost: float = 1.0
    posture_cost: float = 1e-3
    lm_damping: float = 1e-3
    damping: float = 1e-6
    solver: str = "daqp"
    position_tol: float = 1e-4
    orientation_tol: float = 1e-3

    def __post_init__(self) -> None:
        checks.at_least(self.ik_iterations, "MINK_ARM_IK ik_iterations", 1)
        for name in ("max_joint_speed", "workspace_radius"):
            checks.positive(getattr(self, name), f"MINK_ARM_IK {name}")

    @classmethod
    def from_config(cls, config: dict[str, Any] | None) -> MinkSettings:
        config = dict(config or {})
        config.pop("body_part_ordering", None)  # robosuite's own key
        valid = [f.name for f in fields(cls)]
        unknown = sorted(set(config) - set(valid))
        if unknown:
            raise InputError(
                f"MINK_ARM_IK composite_controller_specific_configs: unknown key(s) {unknown}; valid: {valid}"
            )
        return cls(**config)

    @property
    def ik_options(self) -> IKOptions:
        names = (
            "position_cost",
            "orientation_cost",
            "posture_cost",
            "lm_damping",
            "damping",
            "solver",
            "position_tol",
            "orientation_tol",
        )
        return IKOptions(**{name: getattr(self, name) for name in names})


@register_composite_controller
class MinkArmIK(CompositeController):
    """A single-arm composite controller: world-frame gripper pose in, mink IK, absolute joint goals out.

    After each policy step, :attr:`last_ik` holds the IK result of that step and :attr:`last_action` the
    action, so callers (the motion primitives) can tell an unreachable command from a slow one.
    """

    name = CONTROLLER_NAME

    def _validate_composite_controller_specific_config(self) -> None:
        if len(self.arms) != 1:
            raise InputError(f"MINK_ARM_IK drives one arm; this robot has arms {list(self.arms)}")
        self.arm = self.arms[0]
        part = self.part_controllers.get(self.arm)
        if part is None or part.name != "JOINT_POSITION" or part.input_type != "absolute":
            raise InputError(
                "MINK_ARM_IK needs body_parts.arms."
                f"{self.arm} to be a JOINT_POSITION controller with input_type 'absolute' (see controllers/*.json)"
            )
        if part.impedance_mode != "fixed":
            raise InputError("MINK_ARM_IK needs the JOINT_POSITION controller's impedance_mode to be 'fixed'")
        self.settings = MinkSettings.from_config(self.composite_controller_specific_config)
        model = mj_model(self.sim)
        self.joints = [model.joint(int(j)).name for j in part.joint_index]
        gripper = self.grippers.get(f"{self.arm}_gripper")
        site = gripper.important_sites["grip_site"] if gripper is not None else part.ref_name
        rest = np.asarray(self.robot_model.init_qpos, dtype=float)[: len(self.joints)]
        self.ik = ArmIK(model, self.joints, site, rest=rest, options=self.settings.ik_options)
        self.period = 1.0 / float(part.control_freq)
        self.max_joint_speed = float(self.settings.max_joint_speed)
        self.last_ik: IKResult | None = None
        self.last_action: np.ndarray | None = None
        self._goal_q: np.ndarray | None = None

    # -- robosuite's composite-controller interface --------------------------------------------------------

    def setup_action_split_idx(self) -> None:
        start = 0
        for part_name, controller in self.part_controllers.items():
            if part_name == self.arm:
                width = 6  # position (3) + rotation vector (3)
            elif part_name in self.grippers:
                width = self.grippers[part_name].dof
            else:
                width = controller.control_dim
            self._action_split_indexes[part_name] = (start, start + width)
            start += width

    @property
    def action_limits(self) -> tuple[np.ndarray, np.ndarray]:
        base = np.asarray(self.sim.data.get_body_xpos(self.robot_model.root_body), dtype=float)
        reach = self.settings.workspace_radius
        low, high = [], []
        for part_name, controller in self.part_controllers.items():
            if part_name == self.arm:
                low += [*(base - reach), -np.pi, -np.pi, -np.pi]
                high += [*(base + reach), np.pi, np.pi, np.pi]
            elif part_name in self.grippers:
                low += [-1.0] * self.grippers[part_name].dof
                high += [1.0] * self.grippers[part_name].dof
            else:
                lo, hi = controller.control_limits
                low += list(np.broadcast_to(lo, (controller.control_dim,)))
                high += list(np.broadcast_to(hi, (controller.control_dim,)))
        return np.array(low), np.array(high)

    def set_goal(self, all_action) -> None:
        action = np.asarray(all_action, dtype=float)
        start, end = self._action_split_indexes[self.arm]
        target = Pose.from_axis_angle(action[start : start + 3], action[start + 3 : end])
        part = self.part_controllers[self.arm]
        q_from = self._goal_q if self._goal_q is not None else np.asarray(part.joint_pos, dtype=float)
        result = self.ik.solve(
            target,
            q_from,
            max_iterations=self.settings.ik_iterations,
            dt=self.period / self.settings.ik_iterations,
            max_joint_speed=self.max_joint_speed,
        )
        self._goal_q = np.array(result.q)
        self.last_ik, self.last_action = result, action.copy()
        part.set_goal(self._goal_q)
        for part_name, controller in self.part_controllers.items():
            if part_name == self.arm:
                continue
            lo, hi = self._action_split_indexes[part_name]
            piece = action[lo:hi]
            if part_name in self.grippers:
                piece = self.grippers[part_name].format_action(piece)
            controller.set_goal(piece)

    def reset(self) -> None:
        super().reset()
        self._goal_q = np.array(self.part_controllers[self.arm].joint_pos, dtype=float)
        self.last_ik, self.last_action = None, None

    # -- for callers ---------------------------------------------------------------------------------------

    @property
    def goal_joints(self) -> np.ndarray:
        """The current joint goal (n,) [rad] handed to the joint-position controller."""
        return np.array(self._goal_q)

    def seed(self, q) -> None:
        """Start the next step's IK at joints ``q`` (n,) [rad] (a joint-space plan's waypoint)."""
        q = checks.vector(q, "seed", len(self.joints), what="joint positions [rad]")
        self._goal_q = np.clip(q, self.ik.lower, self.ik.upper)

    def hold_current(self) -> None:
        """Make the measured joint positions the goal (e.g. after the arm was stopped by a contact)."""
        self._goal_q = np.array(self.part_controllers[self.arm].joint_pos, dtype=float)


def controller_config_path(robot: str) -> Path:
    """The shipped config file for ``robot`` (``"Panda"`` or ``"Sawyer"``)."""
    path = CONTROLLER_DIR / f"mink_ik_{robot.lower()}.json"
    if not path.is_file():
        shipped = sorted(p.stem.removeprefix("mink_ik_") for p in CONTROLLER_DIR.glob("mink_ik_*.json"))
        if not CONTROLLER_DIR.is_dir():
            raise EnvironmentProblem(
                f"no controller folder {CONTROLLER_DIR}: this installation lacks the package data; "
                "reinstall toolmacgyver (pip install .) or run from a source checkout"
            )
        raise InputError(f"no MINK_ARM_IK config for robot {robot!r} in {CONTROLLER_DIR}; shipped: {shipped}")
    return path


def available_robots() -> tuple[str, ...]:
    """The robosuite robots (their names, e.g. ``"Panda"``) with a shipped ``MINK_ARM_IK`` config, sorted."""
    from robosuite.robots import ROBOT_CLASS_MAPPING

    by_lower = {name.lower(): name for name in ROBOT_CLASS_MAPPING}
    stems = (path.stem.removeprefix("mink_ik_") for path in CONTROLLER_DIR.glob("mink_ik_*.json"))
    return tuple(sorted(by_lower[stem] for stem in stems if stem in by_lower))


def load_controller_config(robot: str = "Panda", path: str | Path | None = None) -> dict:
    """robosuite's composite-controller config dict for ``MINK_ARM_IK`` (the file for ``robot``, or ``path``).

    Pass it to ``robosuite.make(..., controller_configs=...)``. The type is registered by importing this module.
    """
    from robosuite.controllers import load_composite_controller_config

    file = Path(path) if path is not None else controller_config_path(robot)
    if not file.is_file():
        raise InputError(f"no controller config file {file}")
    try:
        kind = json.loads(file.read_text()).get("type")
    except json.JSONDecodeError as error:
        raise InputError(f"{file}: not valid JSON ({error})") from None
    if kind != CONTROLLER_NAME:
        raise InputError(f"{file}: type is {kind!r}; this loader is for {CONTROLLER_NAME!r} configs")
    return load_composite_controller_config(controller=str(file))
