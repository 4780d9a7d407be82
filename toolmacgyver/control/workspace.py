"""What an arm can reach, for refusing a scene up front that no grasp could build (a part beyond the arm).

The bound is rigorous and cheap: a serial arm's hand is never farther from its first joint's anchor than the
sum of the distances between consecutive joint anchors (each fixed in one link) and from the last anchor to the
hand, whatever the joint angles; the gripper adds at most :data:`GRIPPER_ALLOWANCE`. A part whose footprint
lies wholly beyond that sphere (measured horizontally: the robot's mount height is not in its bare model)
cannot be picked at any start pose. The robot stands where the env puts it:
robosuite's ``base_xpos_offset["table"]`` for the table's length.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import mujoco
import numpy as np

from ..errors import InputError

#: Beyond the hand body, robosuite's grippers hold a part within this [m] (Panda hand to fingertips 0.11 m,
#: Robotiq 85 about 0.15 m): generous, since the bound only refuses what is clearly out of reach.
GRIPPER_ALLOWANCE = 0.2


@dataclass(frozen=True)
class Reach:
    """The sphere the robot's gripper stays in: ``radius`` [m] about its first joint's anchor, which sits at
    ``anchor`` [m] in the bare robot model; the env puts the model's base at ``base_offset(table_length)``
    (and on its mount, which only raises it)."""

    robot: str
    anchor: np.ndarray
    radius: float
    base_offset: object

    def centre(self, table_length: float) -> np.ndarray:
        """World position [m] of the first joint's anchor for a table ``table_length`` [m] long, ignoring the
        mount's height (x and y are exact)."""
        return np.asarray(self.base_offset(float(table_length)), dtype=float) + self.anchor


@functools.cache
def arm_reach(robot: str) -> Reach:
    """The reach of robosuite robot ``robot`` (e.g. ``"Panda"``), from its model alone (no env is built)."""
    import robosuite.models.robots as robots

    from .. import sim  # noqa: F401  (the robosuite fixes: the Sawyer model compiles only with them)

    cls = getattr(robots, robot, None)
    if not isinstance(cls, type):
        raise InputError(f"robosuite has no robot model {robot!r}")
    model_xml = cls()
    model = model_xml.get_model(mode="mujoco")
    data = mujoco.MjData(model)
    mujoco.mj_kinematics(model, data)
    hand = model.body(
        model_xml.eef_name["right"] if isinstance(model_xml.eef_name, dict) else model_xml.eef_name
    )
    chain, body = [], hand.id
    while body != 0:
        chain.append(body)
        body = int(model.body_parentid[body])
    joints = [
        j
        for body in reversed(chain)
        for j in range(int(model.body_jntadr[body]), int(model.body_jntadr[body] + model.body_jntnum[body]))
    ]
    if not joints:
        raise InputError(f"robot {robot!r}: no joints between its base and hand {hand.name!r}")
    anchors = np.array([data.xanchor[j] for j in joints])
    links = np.linalg.norm(np.diff(anchors, axis=0), axis=1).sum()
    radius = float(links + np.linalg.norm(data.xpos[hand.id] - anchors[-1]) + GRIPPER_ALLOWANCE)
    return Reach(robot, anchors[0].copy(), radius, model_xml.base_xpos_offset["table"])


def check_reach(spec, robot: str) -> None:
    """Refuse (:class:`~toolmacgyver.scenario.ScenarioError`, naming the part, file and line) a scenario with a
    part that ``robot`` cannot pick at any start pose: the nearest point of its footprint beyond
    :func:`arm_reach`."""
    from ..scenario import ScenarioError

    reach = arm_reach(robot)
    centre = reach.centre(spec.table.size[0])
    top = np.asarray(spec.table.offset, dtype=float)
    if (
        spec.table.size[0] / 2.0 > reach.radius
    ):  # the robot stands at the edge: the table's middle is out of reach
        raise ScenarioError(
            f"the {robot} stands at the table's edge, {spec.table.size[0] / 2.0:.2f} m from its middle; its arm "
            f"and gripper reach at most {reach.radius:.2f} m",
            path="table.size",
            allowed=f"a table at most {2.0 * reach.radius:.2f} m long (size[0])",
            file=spec.source,
            line=_line(spec, "table.size"),
        )
    for i, part in enumerate(spec.parts):
        lo, hi = part.footprint(spec.mesh_bounds(part) if part.geometry == "mesh" else None)
        # Horizontally only: the mount's height is not in the bare model, and 3D distance >= horizontal.
        nearest = np.clip(centre[:2], top[:2] + lo, top[:2] + hi)
        distance = float(np.linalg.norm(nearest - centre[:2]))
        if distance <= reach.radius:
            continue
        path = f"parts[{i}].placement"
        raise ScenarioError(
            f"part {part.id!r} lies at least {distance:.2f} m (horizontally) from the {robot}'s shoulder; its "
            f"arm and gripper reach at most {reach.radius:.2f} m",
            path=path,
            allowed=f"placements within {reach.radius:.2f} m of x, y = ({centre[0]:.2f}, {centre[1]:.2f}) m, "
            "where the robot stands at the table's edge",
            file=spec.source,
            line=_line(spec, path),
        )


def _line(spec, path: str) -> int | None:
    """The spec file's line of ``path``, if the spec came from a file that can be read."""
    from ..scenario._locate import find_line

    if spec.source is None:
        return None
    try:
        return find_line(spec.source.read_text(encoding="utf-8"), path)
    except (OSError, UnicodeDecodeError):
        return None
