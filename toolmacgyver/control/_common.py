"""Small helpers the primitives share: argument checks, part poses, and stage bookkeeping."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from ..errors import InputError
from ..sim.boundary import ToolEnv
from .motions import Arm, MotionResult
from .pose import Pose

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


def _unit(vector: ArrayLike, what: str) -> np.ndarray:
    v = np.asarray(vector, dtype=float).reshape(-1)
    if v.shape != (3,) or not np.all(np.isfinite(v)) or np.linalg.norm(v) < 1e-9:
        raise InputError(f"{what} must be a non-zero finite 3-vector, got {vector!r}")
    return v / np.linalg.norm(v)


def _point(value: ArrayLike, what: str) -> np.ndarray:
    p = np.asarray(value, dtype=float).reshape(-1)
    if p.shape != (3,) or not np.all(np.isfinite(p)):
        raise InputError(f"{what} must be a finite point (3,) [m], got {value!r}")
    return p


def _part_pose(env: ToolEnv, part_id: str) -> Pose:
    position, quat = env.part_pose(part_id)
    return Pose(position, quat)


# -- the assembled tool ------------------------------------------------------------------------------------
