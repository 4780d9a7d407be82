"""Small helpers the primitives share: the arm, part poses, and stage bookkeeping (their argument checks are
:mod:`toolmacgyver._checks`)."""

from __future__ import annotations

from ..sim.boundary import ToolEnv
from .arm import Arm
from .pose import Pose
from .results import MotionResult

#: Speed of the last, slow part of an approach [m/s] (descending onto a part, closing in on a magnet).
SLOW_SPEED = 0.06


def _arm(env: ToolEnv, arm: Arm | None) -> Arm:
    return arm if arm is not None else Arm(env)


def _stage(record, name: str, result: MotionResult, stages: list) -> MotionResult | None:
    """Append a stage; on failure, the primitive's failed result (the stage's status, its reason followed by
    ``(during <name>)``)."""
    stages.append(_stage_entry(name, result))
    if result.ok:
        return None
    return record.failure_of(result, f"during {name}", stages=stages, **dict(result.details))


def _stage_entry(name: str, result: MotionResult) -> dict:
    """A stage of a primitive as its ``details["stages"]`` list holds it."""
    return {
        "stage": name,
        "ok": result.ok,
        "status": result.status.value,
        "reason": result.reason,
        "steps": result.steps,
    }


def _part_pose(env: ToolEnv, part_id: str) -> Pose:
    position, quat = env.part_pose(part_id)
    return Pose(position, quat)


# -- the assembled tool ------------------------------------------------------------------------------------
