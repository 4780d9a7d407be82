"""Bringing a held part's attachment point to a point on another part until magnets engage (or refuse, or
never meet): the magnet-attachment motion of the build (paper, section V.C).

Its planning, which moves nothing (the attachment point, the pose off the target, the grasps that allow it),
is :mod:`toolmacgyver.control.attach_planning`; its names are importable from here too.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np
from numpy.typing import ArrayLike

from .. import _checks as checks
from ..errors import InputError
from ..sim.boundary import ToolEnv
from ._common import SLOW_SPEED, _arm, _part_pose, _stage
from .arm import CLOSE, Arm
from .attach_planning import CARRY_CLEARANCE as CARRY_CLEARANCE
from .attach_planning import GRASP_STATIONS as GRASP_STATIONS
from .attach_planning import OVERSHOOT as OVERSHOOT
from .attach_planning import SAME_GRASP_TOL as SAME_GRASP_TOL
from .attach_planning import STANDOFF as STANDOFF
from .attach_planning import TWIST_STEPS_DEG as TWIST_STEPS_DEG
from .attach_planning import _plan_attach_pose, _site_for
from .attach_planning import held_attachment as held_attachment
from .attach_planning import plan_pick_for_attach as plan_pick_for_attach
from .motions import move_to
from .pose import Pose
from .results import MotionResult, Status

#: Integral gain (per step), bound [m] and settling tolerance [m] of the held-point servo, and how many
#: steps it may take to settle at the standoff.
SERVO_GAIN = 0.4
SERVO_LIMIT = 0.03
SERVO_TOL = 0.001
SERVO_SETTLE_STEPS = 20
#: The held part is carried this much higher [m] than the start and end of the carry.
CARRY_HEIGHT = 0.06
#: A carrying move has arrived within these [m], [rad]: the part sags in the hand; the servo corrects it.
CARRY_TOL = 0.015
CARRY_ANGLE_TOL = 0.06
#: Steps the arm holds still once the magnets are seated.
SEAT_STEPS = 4


def attach(
    env: ToolEnv,
    held_part: str,
    held_point: int | ArrayLike,
    target_part: str,
    target_point: ArrayLike,
    target_axis: ArrayLike,
    *,
    held_axis: ArrayLike | None = None,
    standoff: float = STANDOFF,
    approach_speed: float = 0.02,
    timeout: float = 4.0,
    arm: Arm | None = None,
) -> MotionResult:
    """Bring the held part's attachment point to ``target_point`` along ``target_axis`` until magnets engage.

    Parameters
    ----------
    held_part : str
        The part in the gripper.
    held_point : int or (3,) float
        A magnet index of the held part, or (unknown attachments) a point [m] in the held part's frame with
        its outward axis ``held_axis`` (3,) in that frame.
    target_part : str
        The part lying on the table (it may be pushed).
    target_point, target_axis : (3,) float
        The point [m, world] to bring the held point to, and the outward axis there (world): the held axis is
        made anti-parallel to it.
    standoff : float
        The final approach starts this far [m] out along ``target_axis``, and runs at ``approach_speed`` [m/s].
    timeout : float
        Simulated time [s] the final approach may take.

    Returns
    -------
    MotionResult
        ``ok`` when a magnet pair between the two parts engaged (``details["pair"]``, ``details["magnets"]``);
        otherwise status ``REFUSED`` (like poles), ``TIMEOUT``, ``UNREACHABLE``, ``BROKE`` (the joint let go
        while seating) or ``GRASP_FAILED`` (the part is not in the hand). With the table in the way, the held point is
        raised until the part clears the table (``details["raised"]`` [m]); capture works within the magnets'
        capture distance.
    """
    arm = _arm(env, arm)
    record = arm.record()
    _check_pair(env, held_part, target_part)
    point_part, axis_part = held_attachment(env, held_part, held_point, held_axis)
    goal_point = checks.point(target_point, "target_point")
    goal_axis = checks.direction(target_axis, "target_axis")
    if arm.held != held_part:
        return record.result(Status.GRASP_FAILED, f"part {held_part} is not in the hand (holding {arm.held})")
    if _engaged_between(env, held_part, target_part):
        return record.result(Status.OK, already=True, **_engagement_details(env, held_part, target_part))

    world_from_site, world_from_part = arm.site_pose, _part_pose(env, held_part)
    site_from_part = world_from_site.inverse().compose(world_from_part)
    plan = _plan_attach_pose(
        env, arm, held_part, site_from_part, point_part, axis_part, goal_point, goal_axis, standoff
    )
    if plan is None:
        return record.result(
            Status.UNREACHABLE,
            f"no grasp-preserving pose puts part {held_part}'s attachment "
            f"point {standoff * 100:.0f} cm off the target on part {target_part}",
        )
    part_at_standoff, raised = plan
    stages: list = []
    failed = _carry(env, arm, record, world_from_site, _site_for(part_at_standoff, site_from_part), stages)
    if failed:
        return failed
    servo = _HeldPointServo(env, held_part, point_part, site_from_part)
    approach = _Approach(part_at_standoff, goal_axis, standoff, approach_speed, timeout)
    return _final_approach(env, arm, record, servo, target_part, approach, stages=stages, raised=raised)


def _check_pair(env: ToolEnv, held_part: str, target_part: str) -> None:
    for pid in (held_part, target_part):
        if pid not in env.parts:
            raise InputError(f"unknown part {pid!r}; the scene has: {', '.join(env.parts)}")
    if held_part == target_part:
        raise InputError(f"held_part and target_part are both {held_part!r}")


def _carry(env: ToolEnv, arm: Arm, record, start: Pose, site_at: Pose, stages: list) -> MotionResult | None:
    """Carry the held part from the grip site at ``start`` to ``site_at`` high (up, across, down), so that it
    clears everything on the table on the way, and align there slowly; the failed stage's result, or None."""
    height = max(start.position[2], site_at.position[2]) + CARRY_HEIGHT
    up = Pose([*start.position[:2], height], start.quat_wxyz)
    across = Pose([*site_at.position[:2], height], site_at.quat_wxyz)
    for name, pose, speed in (
        ("lift", up, None),
        ("carry", across, None),
        ("lower", site_at, None),
        ("align", site_at, SLOW_SPEED),
    ):
        kwargs = {"speed": speed} if speed else {}
        moved = move_to(
            env, pose, gripper=CLOSE, arm=arm, tolerance=CARRY_TOL, angle_tolerance=CARRY_ANGLE_TOL, **kwargs
        )
        failed = _stage(record, name, moved, stages)
        if failed:
            return failed
    return None


@dataclass(frozen=True)
class _Approach:
    """The final approach of an attachment: from the held part's pose ``start`` [world] at the standoff along
    ``-goal_axis`` (3,) [world], ``standoff`` [m] and OVERSHOOT past it, at ``speed`` [m/s], for at most
    ``timeout`` [s] of simulated time."""

    start: Pose
    goal_axis: np.ndarray
    standoff: float
    speed: float
    timeout: float


def _final_approach(
    env: ToolEnv,
    arm: Arm,
    record,
    servo: _HeldPointServo,
    target_part: str,
    approach: _Approach,
    *,
    stages: list,
    raised: float,
) -> MotionResult:
    """The held part's final approach, a few millimetres per step, until an event decides: the magnets
    engage (and are seated), refuse, or never meet.

    The held point is servoed: its measured offset (the carried part sags in the hand) is integrated into the
    command. After the magnets engage, the approach goes on to the target point, so the joint is seated.
    """
    held_part, start, standoff, goal_axis = (
        servo.part_id,
        approach.start,
        approach.standoff,
        approach.goal_axis,
    )
    for _ in range(SERVO_SETTLE_STEPS):
        arm.step(servo.site_command(start), CLOSE)
        if servo.error < SERVO_TOL:
            break
    travel = standoff + OVERSHOOT
    steps = int(np.ceil(travel / (approach.speed * arm.controller.period)))
    max_steps = max(steps, int(np.ceil(approach.timeout / arm.controller.period)))
    engaged_at = None
    for k in range(max_steps):
        fraction = min(1.0, (k + 1) / steps)
        if engaged_at is not None:
            fraction = min(fraction, standoff / travel)
        part_pose = start.translated(-fraction * travel * goal_axis)
        arm.step(servo.site_command(part_pose), CLOSE)
        outcome = _approach_outcome(env, record, held_part, target_part)
        if outcome == "engaged" and engaged_at is None:
            engaged_at = k
        if engaged_at is not None and (fraction >= standoff / travel or k - engaged_at > steps):
            parts = (held_part, target_part)
            return _seat(env, arm, record, parts, stages=stages, raised=raised, steps=k + 1)
        if outcome == "refused":
            _back_off(env, arm, standoff * goal_axis)
            return record.result(
                Status.REFUSED,
                f"like poles of parts {held_part} and {target_part} repel",
                stages=stages,
                raised=raised,
            )
        if arm.held != held_part:
            return record.result(
                Status.GRASP_FAILED,
                f"part {held_part} slipped out of the hand during the approach",
                stages=stages,
            )
    gap = _closest_magnets(env, held_part, target_part)
    _back_off(env, arm, standoff * goal_axis)
    return record.result(
        Status.TIMEOUT,
        f"no magnets of {held_part} and {target_part} engaged; closest pair {gap * 100:.1f} cm apart",
        stages=stages,
        raised=raised,
        closest_magnets=gap,
    )


def _seat(
    env: ToolEnv, arm: Arm, record, parts: tuple[str, str], *, stages: list, raised: float, steps: int
) -> MotionResult:
    """Hold still while the engaged weld settles; the attachment's result (BROKE if the joint let go)."""
    held_part, target_part = parts
    for _ in range(SEAT_STEPS):  # let the weld settle before anyone moves
        arm.step(arm.commanded_pose, CLOSE)
    stages.append({"stage": "approach", "ok": True, "status": "ok", "reason": "ok", "steps": steps})
    if not _engaged_between(env, held_part, target_part):
        return record.result(
            Status.BROKE,
            f"the joint of {held_part} and {target_part} let go while seating",
            stages=stages,
            raised=raised,
        )
    return record.result(
        Status.OK, stages=stages, raised=raised, **_engagement_details(env, held_part, target_part)
    )


def _back_off(env: ToolEnv, arm: Arm, offset: np.ndarray) -> None:
    """Move the hand back by ``offset`` (3,) [m, world] from its commanded pose (an approach that failed)."""
    move_to(env, arm.commanded_pose.translated(offset), gripper=CLOSE, arm=arm)


class _HeldPointServo:
    """Integral correction of where a held part's attachment point really is: a part carried at arm's
    length sags in the hand (the grasp weld and the joint servos are stiff, not rigid), by millimetres,
    which is as much as the magnets' capture distance allows."""

    def __init__(self, env: ToolEnv, part_id: str, point_part: np.ndarray, site_from_part: Pose):
        self.env, self.part_id, self.point_part = env, part_id, point_part
        self.site_from_part = site_from_part
        self.offset = np.zeros(3)
        self.error = np.inf
        self._last: Pose | None = None

    def corrected(self, desired: Pose) -> Pose:
        """The pose to command so the held point ends where ``desired`` puts it."""
        if self._last is not None:
            actual = _part_pose(self.env, self.part_id).apply(self.point_part)
            error = self._last.apply(self.point_part) - actual
            self.error = float(np.linalg.norm(error))
            self.offset = self.offset + SERVO_GAIN * error
            norm = np.linalg.norm(self.offset)
            if norm > SERVO_LIMIT:
                self.offset *= SERVO_LIMIT / norm
        self._last = desired
        return desired.translated(self.offset)

    def site_command(self, desired: Pose) -> Pose:
        """The grip-site pose to command so the held point ends where the part pose ``desired`` puts it."""
        return _site_for(self.corrected(desired), self.site_from_part)


def _pairs_between(env: ToolEnv, a: str, b: str):
    return [(k, p) for k, p in enumerate(env.magnets.pairs) if {p.a.part, p.b.part} == {a, b}]


def _engaged_between(env: ToolEnv, a: str, b: str) -> bool:
    return any(p.state == "engaged" for _, p in _pairs_between(env, a, b))


def _engagement_details(env: ToolEnv, a: str, b: str) -> dict:
    for k, pair in _pairs_between(env, a, b):
        if pair.state == "engaged":
            return {"pair": k, "magnets": {pair.a.part: pair.a.index, pair.b.part: pair.b.index}}
    return {}


def _approach_outcome(env: ToolEnv, record, a: str, b: str) -> str | None:
    for event in record.events():
        if (
            event["source"] == "magnet"
            and set(event["parts"]) == {a, b}
            and event["kind"] in ("engaged", "refused")
        ):
            return event["kind"]
    return None


def _closest_magnets(env: ToolEnv, a: str, b: str) -> float:
    data = env.mj_data
    best = np.inf
    for _, pair in _pairs_between(env, a, b):
        pa = data.site_xpos[mujoco.mj_name2id(env.mj_model, mujoco.mjtObj.mjOBJ_SITE, pair.a.site)]
        pb = data.site_xpos[mujoco.mj_name2id(env.mj_model, mujoco.mjtObj.mjOBJ_SITE, pair.b.site)]
        best = min(best, float(np.linalg.norm(pa - pb)))
    return best
