"""Planning an attachment, nothing moves: where a held part's attachment point is (:func:`held_attachment`),
a reachable pose of the held part that puts it off the target, and the grasps of a part lying still from which
the attachment can then be made (:func:`plan_pick_for_attach`)."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from .. import _checks as checks
from .. import rotations
from ..errors import InputError
from ..sim.boundary import ToolEnv
from ._common import _arm, _part_pose
from .arm import Arm
from .grasping import GraspPlan, part_world_mesh, plan_grasp
from .pose import Pose
from .results import Status

#: The held magnet starts its final approach this far [m] out along the target's axis.
STANDOFF = 0.04
#: How far past the target point the approach goes before it gives up [m].
OVERSHOOT = 0.008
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
