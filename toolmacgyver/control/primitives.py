"""Building primitives: pick a part, release it, pick the assembled tool by its handle (the attachment motion
itself is :mod:`toolmacgyver.control.attaching`).

A handle joined to a head on the table is cantilevered from the magnet once it is let go; the joint may then
break under the handle's own weight (the hammer's B is: 0.075 kg at 11 cm levers more than an 8 N magnet
holds). Keep the handle in the hand from the pick through the test, and pick it near the end away from its
magnet (``pick(env, part, near=far_end(env, part, magnet_point))``) when the test needs a long lever.

Each returns a :class:`toolmacgyver.control.MotionResult`; physical failures (unreachable, a grasp that did not
take, magnets that refuse or never meet) are a failed :class:`toolmacgyver.control.Status` with a reason, never
exceptions.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from .. import _checks as checks
from ..errors import InputError
from ..sim.boundary import ToolEnv
from ._common import SLOW_SPEED, _arm, _part_pose, _stage, _stage_entry
from .arm import CLOSE, OPEN, Arm
from .attaching import attach
from .grasping import GraspPlan, approach_tilt, part_world_mesh, plan_grasp
from .motions import close_gripper, move_to, open_gripper
from .pose import Pose
from .results import MotionResult, Status

#: A pick has lifted the part when it rose at least this fraction of the commanded lift.
LIFT_FRACTION = 0.8
#: Steps a lift may take to settle (a held part weighs on the hand).
LIFT_SETTLE_STEPS = 30
#: pick_tool tries grasps this much [m] farther from the free end each time, and never within this distance
#: [m] of the far end of the handle (where the head is).
INSET_STEP = 0.03
HEAD_CLEARANCE = 0.05


def pick(
    env: ToolEnv,
    part_id: str,
    *,
    grasp: GraspPlan | None = None,
    near: ArrayLike | None = None,
    lift: float = 0.08,
    arm: Arm | None = None,
) -> MotionResult:
    """Pick ``part_id`` from above: open, approach, descend, close (the grasp assist engages), lift ``lift`` [m].

    ``grasp`` defaults to :func:`plan_grasp` (across the narrowest horizontal extent, at the point of the part
    nearest ``near`` (3,) [m, world]).
    """
    arm = _arm(env, arm)
    record = arm.record()
    stages: list = []
    if part_id not in env.parts:
        raise InputError(f"unknown part {part_id!r}; the scene has: {', '.join(env.parts)}")
    if arm.held is not None:
        return record.result(Status.GRASP_FAILED, f"already holding part {arm.held}")
    plan = grasp or plan_grasp(env, part_id, near=near, current=arm.site_pose)
    if not plan.ok:
        return record.result(plan.status, plan.reason, width=plan.width)
    reachable = _first_reachable(arm, plan)
    if reachable is None:
        return record.result(
            Status.UNREACHABLE,
            f"none of the {len(plan.options)} grasps of part {part_id} is within the arm's reach",
            width=plan.width,
        )
    pose, approach = reachable
    start_z = env.part_pose(part_id)[0][2]
    for name, result in (
        ("open", open_gripper(env, arm=arm)),
        ("approach", move_to(env, approach, gripper=OPEN, arm=arm)),
        ("descend", move_to(env, pose, gripper=OPEN, speed=SLOW_SPEED, arm=arm)),
    ):
        failed = _stage(record, name, result, stages)
        if failed:
            return failed
    if not _close_on(env, arm, part_id, stages):
        return record.result(
            Status.GRASP_FAILED,
            f"the fingers did not both touch part {part_id} (holding {arm.held})",
            stages=stages,
        )
    lifted = move_to(
        env, pose.translated([0, 0, lift]), gripper=CLOSE, arm=arm, settle_steps=LIFT_SETTLE_STEPS
    )
    stages.append(_stage_entry("lift", lifted))
    if lifted.status is Status.UNREACHABLE:
        return record.failure_of(lifted, "during lift", stages=stages)
    rise = float(env.part_pose(part_id)[0][2] - start_z)
    if arm.held != part_id or rise < LIFT_FRACTION * lift:
        return record.result(
            Status.GRASP_FAILED,
            f"part {part_id} rose {rise * 100:.1f} cm of {lift * 100:.0f}",
            stages=stages,
            rise=rise,
        )
    return record.result(
        Status.OK,
        stages=stages,
        rise=rise,
        grasp_width=plan.width,
        grasp_position=pose.position.tolist(),
        grasp_tilt_deg=float(np.degrees(approach_tilt(pose))),
    )


def _first_reachable(arm: Arm, plan: GraspPlan) -> tuple[Pose, Pose] | None:
    """The first (grasp pose, approach pose) of ``plan`` whose approach and grasp the arm reaches, or None."""
    return next(
        (
            (pose, approach)
            for pose, approach in plan.options
            if arm.reach(approach).converged and arm.reach(pose).converged
        ),
        None,
    )


def _close_on(env: ToolEnv, arm: Arm, part_id: str, stages: list) -> bool:
    """Close the fingers (a ``"close"`` stage in ``stages``); whether the grasp assist took ``part_id``."""
    closed = close_gripper(env, arm=arm)
    grasped = arm.held == part_id
    stages.append(
        {
            "stage": "close",
            "ok": grasped,
            "status": (Status.OK if grasped else Status.GRASP_FAILED).value,
            "reason": "ok",
            "steps": closed.steps,
        }
    )
    return grasped


def release(env: ToolEnv, *, retreat: float = 0.06, arm: Arm | None = None) -> MotionResult:
    """Open the gripper and back off ``retreat`` [m] along the approach axis (straight up for a top grasp).

    The released part is left to the physics: a cantilevered handle may break its magnet joint (the events
    tell)."""
    arm = _arm(env, arm)
    record = arm.record()
    was_holding = arm.held
    opened = open_gripper(env, arm=arm)
    pose = arm.commanded_pose
    back = pose.translated(-retreat * pose.rotation[:, 2])
    moved = move_to(env, back, gripper=OPEN, arm=arm)
    if arm.held is not None:
        return record.result(Status.BLOCKED, f"part {arm.held} still held after opening")
    details = {"released": was_holding, "finger_qpos": opened.details.get("finger_qpos")}
    if not moved.ok:  # the part is out of the hand; a short retreat is not worth failing the release
        details["retreat"] = moved.message
    return record.result(Status.OK, **details)


def tool_parts(env: ToolEnv, handle_part: str) -> list[str]:
    """The handle and every part joined to it through engaged magnets (a connected component)."""
    joined, frontier = {handle_part}, [handle_part]
    links = env.magnets.connected_parts()
    while frontier:
        part = frontier.pop()
        for a, b in links:
            for x, y in ((a, b), (b, a)):
                if x == part and y not in joined:
                    joined.add(y)
                    frontier.append(y)
    return sorted(joined, key=lambda p: (p != handle_part, p))


def far_end(env: ToolEnv, part_id: str, away_from: ArrayLike, *, inset: float = 0.03) -> np.ndarray:
    """A point (3,) [m, world] on the part's long axis, ``inset`` [m] from its end farther from ``away_from``
    (3,) [m, world]: where to hold a handle whose other end is to be attached (or is attached)."""
    vertices = np.asarray(part_world_mesh(env, part_id).vertices)
    centre = vertices.mean(axis=0)
    axis = np.linalg.eigh(np.cov((vertices - centre).T))[1][:, 2]
    if (checks.point(away_from, "away_from") - centre) @ axis > 0:
        axis = -axis
    extent = float(((vertices - centre) @ axis).max())
    return centre + max(extent - inset, 0.0) * axis


def free_end(env: ToolEnv, handle_part: str, *, inset: float = 0.03) -> np.ndarray:
    """A point (3,) [m, world] on the handle's long axis ``inset`` from the end away from the joined parts
    (from its magnets, when nothing is joined yet)."""
    others = [p for p in tool_parts(env, handle_part) if p != handle_part]
    if others:
        away = np.mean([env.part_pose(p)[0] for p in others], axis=0)
    else:
        pose = _part_pose(env, handle_part)
        magnets = [m.position for m in env.parts[handle_part].spec.magnets] or [[0.0, 0.0, 0.0]]
        away = pose.apply(np.mean(np.asarray(magnets, dtype=float), axis=0))
    return far_end(env, handle_part, away, inset=inset)


def pick_tool(
    env: ToolEnv, handle_part: str, *, inset: float = 0.03, lift: float = 0.1, arm: Arm | None = None
) -> MotionResult:
    """Grasp the assembled tool by its handle ``inset`` [m] from the handle's free end, and lift it.

    When no grasp there is within reach, grasps farther in (by :data:`INSET_STEP` at a time, never closer
    than :data:`HEAD_CLEARANCE` to the joined parts) are tried. Fails (:attr:`Status.BROKE`) when a magnet
    joint of the tool lets go while it is lifted.
    """
    arm = _arm(env, arm)
    record = arm.record()
    parts = tool_parts(env, handle_part)
    starts = {p: env.part_pose(p)[0][2] for p in parts}
    length = _handle_length(env, handle_part)
    insets = np.arange(inset, max(inset, length - HEAD_CLEARANCE) + 1e-9, INSET_STEP)
    picked = None
    for depth in insets:
        plan = plan_grasp(
            env, handle_part, near=free_end(env, handle_part, inset=float(depth)), current=arm.site_pose
        )
        if not plan.ok:
            return record.result(plan.status, plan.reason, width=plan.width)
        if any(arm.reach(a).converged and arm.reach(p).converged for p, a in plan.options):
            picked = pick(env, handle_part, grasp=plan, lift=lift, arm=arm)
            break
    if picked is None:
        return record.result(
            Status.UNREACHABLE, f"no grasp of handle {handle_part} within reach", parts=parts
        )
    if not picked.ok:
        return record.result(picked.status, picked.reason, **dict(picked.details))
    broke = [e for e in record.events() if e["source"] == "magnet" and e["kind"] == "broke"]
    if broke:
        return record.result(
            Status.BROKE,
            f"the joint of parts {'+'.join(broke[0]['parts'])} let go at "
            f"{broke[0]['load']:.1f} N while lifting",
            parts=parts,
        )
    rises = {p: float(env.part_pose(p)[0][2] - starts[p]) for p in parts}
    return record.result(Status.OK, parts=parts, rises=rises, inset=float(depth), **dict(picked.details))


def _handle_length(env: ToolEnv, part_id: str) -> float:
    vertices = np.asarray(part_world_mesh(env, part_id).vertices)
    centred = vertices - vertices.mean(axis=0)
    axis = np.linalg.eigh(np.cov(centred.T))[1][:, 2]
    projection = centred @ axis
    return float(projection.max() - projection.min())


__all__ = ["attach", "far_end", "free_end", "pick", "pick_tool", "release", "tool_parts"]
