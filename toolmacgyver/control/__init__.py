"""Arm control for tool construction: mink IK, the ``MINK_ARM_IK`` robosuite controller, motions and the building
primitives (each task's test motion is the task's own: :mod:`toolmacgyver.tasks`).

Importing this package registers the ``MINK_ARM_IK`` composite controller with robosuite::

    from toolmacgyver.control import make_env, pick, attach
    env = make_env("ToolConstructionHammer", "Panda", seed=0)   # robosuite.make with MINK_ARM_IK
    env.reset()
    pick(env, "B")                                               # -> MotionResult(status, reason, ...)

Every motion returns a :class:`MotionResult`; physical failures (unreachable, refused, broke ...) are
``ok=False`` with a reason, never exceptions.
"""

from ._tool import WholeTool as WholeTool
from .arm import Arm as Arm
from .attach_planning import held_attachment as held_attachment
from .attach_planning import plan_pick_for_attach as plan_pick_for_attach
from .attaching import attach as attach
from .controller import CONTROLLER_DIR as CONTROLLER_DIR
from .controller import CONTROLLER_NAME as CONTROLLER_NAME
from .controller import MinkArmIK as MinkArmIK
from .controller import MinkSettings as MinkSettings
from .controller import controller_config_path as controller_config_path
from .controller import load_controller_config as load_controller_config
from .grasping import GraspPlan as GraspPlan
from .grasping import plan_grasp as plan_grasp
from .gripper import GripperGeometry as GripperGeometry
from .gripper import gripper_geometry as gripper_geometry
from .ik import ArmIK as ArmIK
from .ik import IKOptions as IKOptions
from .ik import IKResult as IKResult
from .motions import close_gripper as close_gripper
from .motions import make_env as make_env
from .motions import move_to as move_to
from .motions import open_gripper as open_gripper
from .paths import plan_path as plan_path
from .paths import waypoints as waypoints
from .pose import Pose as Pose
from .pose import frame_from_axes as frame_from_axes
from .primitives import far_end as far_end
from .primitives import free_end as free_end
from .primitives import pick as pick
from .primitives import pick_tool as pick_tool
from .primitives import release as release
from .primitives import tool_parts as tool_parts
from .results import MotionResult as MotionResult
from .results import Status as Status

__all__ = [
    "CONTROLLER_DIR",
    "CONTROLLER_NAME",
    "Arm",
    "ArmIK",
    "GraspPlan",
    "GripperGeometry",
    "IKOptions",
    "IKResult",
    "MinkArmIK",
    "MinkSettings",
    "MotionResult",
    "Pose",
    "Status",
    "WholeTool",
    "attach",
    "close_gripper",
    "controller_config_path",
    "far_end",
    "frame_from_axes",
    "free_end",
    "gripper_geometry",
    "held_attachment",
    "load_controller_config",
    "make_env",
    "move_to",
    "open_gripper",
    "pick",
    "pick_tool",
    "plan_grasp",
    "plan_path",
    "plan_pick_for_attach",
    "release",
    "tool_parts",
    "waypoints",
]
