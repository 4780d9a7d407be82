"""Bringing a held part's attachment point to a point on another part until magnets engage (or refuse, or
never meet): the magnet-attachment motion of the build (paper, section V.C)."""

from __future__ import annotations

import mujoco
import numpy as np
from numpy.typing import ArrayLike

from .. import _checks as checks
from .. import rotations
from ..errors import InputError
from ..sim.boundary import ToolEnv
from ._common import SLOW_SPEED, _arm, _part_pose, _stage
from .arm import CLOSE, Arm
from .grasping import GraspPlan, part_world_mesh, plan_grasp
from .motions import move_to
from .pose import Pose
from .results import MotionResult, Status

#: The held magnet starts its final approach this far [m] out along the target's axis.
STANDOFF = 0.04
#: How far past the target point the approach goes before it gives up [m].
OVERSHOOT = 0.008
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
#: A carried part keeps at least this clearance [m] above the table.
CARRY_CLEARANCE = 0.002
#: Rotations of the held part about the magnet axis that are tried, in [deg] from the best one.
TWIST_STEPS_DEG = (0, 30, -30, 60, -60, 90, -90, 120, -120, 150, -150, 180)
#: Where along the held part's length a grasp may be (fractions of its half length from the middle,
#: middle first): when the middle grasp leaves the attachment out of reach, the hand takes the part elsewhere.
GRASP_STATIONS = (0.0, -0.35, 0.35, -0.7, 0.7)
#: Two grasps closer than this (metres and radians alike: 1 mm, 0.06 deg) are the same grasp.
SAME_GRASP_TOL = 1e-3


def held_attachment(env: ToolEnv, part_id: str, point: int | ArrayLike, axis: ArrayLike | None = None):
    """(point (3,), outward axis (3,)) in the frame of ``part_id``: magnet ``point`` (an index) or a given point."""
    spec = env.parts[part_id].spec
    if isinstance(point, int | np.integer):
        if not 0 <= int(point) < len(spec.magnets):
            raise InputError(f"part {part_id} has {len(spec.magnets)} magnet(s); got magnet index {point}")
        magnet = spec.magnets[int(point)]
        return np.asarray(magnet.position, dtype=float), checks.direction(magnet.axis, "magnet axis")
    if axis is None:
        raise InputError("an attachment point without a magnet index needs its outward axis (held_axis)")
    return checks.point(point, "held_point"), checks.direction(axis, "held_axis")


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
    for pid in (held_part, target_part):
        if pid not in env.parts:
            raise InputError(f"unknown part {pid!r}; the scene has: {', '.join(env.parts)}")
    if held_part == target_part:
        raise InputError(f"held_part and target_part are both {held_part!r}")
    point_part, axis_part = held_attachment(env, held_part, held_point, held_axis)
    goal_point, goal_axis = (
        checks.point(target_point, "target_point"),
        checks.direction(target_axis, "target_axis"),
    )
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
    site_at = _site_for(part_at_standoff, site_from_part)
    # Carry high (up, across, down), so the held part clears everything on the table on the way.
    height = max(world_from_site.position[2], site_at.position[2]) + CARRY_HEIGHT
    up = Pose([*world_from_site.position[:2], height], world_from_site.quat_wxyz)
    across = Pose([*site_at.position[:2], height], site_at.quat_wxyz)
    stages: list = []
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
    # Final approach along -axis, a few millimetres per step, until an event decides. The held point is
    # servoed: its measured offset (the carried part sags in the hand) is integrated into the command.
    # After the magnets engage, the approach goes on to the target point, so the joint is seated.
    servo = _HeldPointServo(env, held_part, point_part)
    for _ in range(SERVO_SETTLE_STEPS):
        arm.step(_site_for(servo.corrected(part_at_standoff), site_from_part), CLOSE)
        if servo.error < SERVO_TOL:
            break
    travel = standoff + OVERSHOOT
    steps = int(np.ceil(travel / (approach_speed * arm.controller.period)))
    max_steps = max(steps, int(np.ceil(timeout / arm.controller.period)))
    start, engaged_at = part_at_standoff, None
    for k in range(max_steps):
        fraction = min(1.0, (k + 1) / steps)
        if engaged_at is not None:
            fraction = min(fraction, standoff / travel)
        part_pose = start.translated(-fraction * travel * goal_axis)
        arm.step(_site_for(servo.corrected(part_pose), site_from_part), CLOSE)
        outcome = _approach_outcome(env, record, held_part, target_part)
        if outcome == "engaged" and engaged_at is None:
            engaged_at = k
        if engaged_at is not None and (fraction >= standoff / travel or k - engaged_at > steps):
            for _ in range(SEAT_STEPS):  # let the weld settle before anyone moves
                arm.step(arm.commanded_pose, CLOSE)
            stages.append({"stage": "approach", "ok": True, "status": "ok", "reason": "ok", "steps": k + 1})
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
        if outcome == "refused":
            back = arm.commanded_pose.translated(standoff * goal_axis)
            move_to(env, back, gripper=CLOSE, arm=arm)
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
    back = arm.commanded_pose.translated(standoff * goal_axis)
    move_to(env, back, gripper=CLOSE, arm=arm)
    return record.result(
        Status.TIMEOUT,
        f"no magnets of {held_part} and {target_part} engaged; closest pair {gap * 100:.1f} cm apart",
        stages=stages,
        raised=raised,
        closest_magnets=gap,
    )


class _HeldPointServo:
    """Integral correction of where a held part's attachment point really is: a part carried at arm's
    length sags in the hand (the grasp weld and the joint servos are stiff, not rigid), by millimetres,
    which is as much as the magnets' capture distance allows."""

    def __init__(self, env: ToolEnv, part_id: str, point_part: np.ndarray):
        self.env, self.part_id, self.point_part = env, part_id, point_part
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


def plan_pick_for_attach(
    env: ToolEnv,
    held_part: str,
    held_point: int | ArrayLike,
    target_point: ArrayLike,
    target_axis: ArrayLike,
    *,
    held_axis: ArrayLike | None = None,
    standoff: float = STANDOFF,
    arm: Arm | None = None,
) -> GraspPlan:
    """Grasps of ``held_part`` (lying still) from which :func:`attach` can make this attachment.

    A person picks a handle where the joint can then be made: the grasps of :func:`plan_grasp` at the
    stations of :data:`GRASP_STATIONS` along the part (middle first) are kept, in that order, when the arm
    reaches them and, holding the part that way, reaches a pose that puts the attachment point ``standoff``
    off the target (the check :func:`attach` makes after the pick). Planning only: nothing moves.

    Returns
    -------
    GraspPlan
        ``ok`` with the feasible options; else the grasp planner's failure (``GRASP_FAILED``: the part cannot
        be held) or ``UNREACHABLE`` (it can, but from no grasp is the attachment within reach).
    """
    arm = _arm(env, arm)
    point_part, axis_part = held_attachment(env, held_part, held_point, held_axis)
    goal_point, goal_axis = (
        checks.point(target_point, "target_point"),
        checks.direction(target_axis, "target_axis"),
    )
    world_from_part = _part_pose(env, held_part)
    vertices = np.asarray(part_world_mesh(env, held_part).vertices)[:, :2]
    centre = vertices.mean(axis=0)
    _, vectors = np.linalg.eigh(np.cov((vertices - centre).T))
    major = vectors[:, 1]
    half_length = 0.5 * float(np.ptp((vertices - centre) @ major))
    feasible, first, seen = [], None, []
    for station in GRASP_STATIONS:
        near = np.array([*(centre + station * half_length * major), world_from_part.position[2]])
        plan = plan_grasp(env, held_part, near=near, current=arm.site_pose)
        first = first or plan
        if not plan.ok:
            # judged at the middle: a part narrower elsewhere (a neck, a lip) is not yet taken there
            return plan
        for pose, approach in plan.options:
            if any(max(pose.distance(p)) < SAME_GRASP_TOL for p in seen):
                continue  # a station clipped to the end of the part gives the grasp of the one before
            seen.append(pose)
            if not (arm.reach(approach).converged and arm.reach(pose).converged):
                continue
            site_from_part = pose.inverse().compose(world_from_part)
            if _plan_attach_pose(
                env, arm, held_part, site_from_part, point_part, axis_part, goal_point, goal_axis, standoff
            ):
                feasible.append((pose, approach))
        if feasible:
            return GraspPlan(
                held_part, Status.OK, "ok", tuple(feasible), width=first.width, height=first.height
            )
    return GraspPlan(
        held_part,
        Status.UNREACHABLE,
        f"from none of {len(seen)} grasps of part {held_part} can the arm bring its attachment "
        f"point {standoff * 100:.0f} cm off the target",
        width=first.width,
        height=first.height,
    )


def _site_for(world_from_part: Pose, site_from_part: Pose) -> Pose:
    return world_from_part.compose(site_from_part.inverse())


def _plan_attach_pose(
    env: ToolEnv, arm, held_part, site_from_part, point_part, axis_part, goal_point, goal_axis, standoff
):
    """A reachable pose of the held part with its attachment point ``standoff`` out along ``goal_axis``,
    its axis along ``-goal_axis``, twisted about it so the gripper stays as upright as it can; the part is
    raised to clear the table."""
    # Base alignment: the shortest rotation taking the current held axis to -goal_axis.
    current = _part_pose(env, held_part)
    axis_world = current.rotation @ axis_part
    align = _rotation_between(axis_world, -goal_axis)
    table = float(env.table_offset[2]) + CARRY_CLEARANCE
    vertices = np.asarray(env.parts[held_part].mesh.vertices)
    candidates = []
    for twist in TWIST_STEPS_DEG:
        rotation = rotations.matrix_from_axis_angle(goal_axis, np.radians(twist)) @ align @ current.rotation
        origin = goal_point + standoff * goal_axis - rotation @ point_part
        lowest = float((vertices @ rotation.T)[:, 2].min() + origin[2])
        raised = max(0.0, table - lowest)
        part_pose = Pose.from_matrix(origin + np.array([0.0, 0.0, raised]), rotation)
        site = _site_for(part_pose, site_from_part)
        upright = float(-site.rotation[2, 2])  # 1 when the gripper points straight down
        candidates.append((-upright, abs(twist), part_pose, raised, site))
    candidates.sort(key=lambda c: (round(c[0], 3), c[1]))
    for _, _, part_pose, raised, site in candidates:
        if (
            arm.reach(site).converged
            and arm.reach(site.translated(-(standoff + OVERSHOOT) * goal_axis)).converged
        ):
            return part_pose, raised
    return None


def _rotation_between(u: np.ndarray, v: np.ndarray) -> np.ndarray:
    u, v = u / np.linalg.norm(u), v / np.linalg.norm(v)
    cross, dot = np.cross(u, v), float(u @ v)
    if dot < -1 + 1e-9:
        perpendicular = np.cross(u, [1.0, 0, 0]) if abs(u[0]) < 0.9 else np.cross(u, [0, 1.0, 0])
        return rotations.matrix_from_axis_angle(perpendicular / np.linalg.norm(perpendicular), np.pi)
    skew = np.array([[0, -cross[2], cross[1]], [cross[2], 0, -cross[0]], [-cross[1], cross[0], 0]])
    return np.eye(3) + skew + skew @ skew / (1 + dot)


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
