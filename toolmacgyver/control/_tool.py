"""What the tool tests share: is the tool in the hand and whole, the peak magnet loads over an interval, and
the geometry of the parts joined to the handle (or of the head of a part used whole as the tool)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import trimesh

from ..errors import NotSupportedError
from ..sim.boundary import ToolEnv
from ._common import _part_pose
from .arm import CLOSE, Arm
from .grasping import part_world_mesh
from .motions import move_to
from .primitives import tool_parts
from .results import MotionResult, Status

#: Every test first lifts the tool straight up until the grip is this high [m] above the table top (at least
#: LIFT_CLEAR_MIN [m] up), at LIFT_CLEAR_SPEED [m/s], so that turning it for the test cannot sweep the action
#: part (up to ~17 cm from the grip) through the table (see :func:`lift_clear`).
LIFT_CLEAR_HEIGHT = 0.25
LIFT_CLEAR_MIN = 0.05
LIFT_CLEAR_SPEED = 0.15


@dataclass(frozen=True)
class WholeTool:
    """A part used whole as the tool (tool substitution, paper section IV): its head is the side of a plane
    through ``point`` (3,) [m] with normal ``normal`` (3,), both in the part's frame, that the normal points
    to; the hand holds the other side, the handle. The build sets ``env.whole_tool`` to one after the
    scene's reset, and the tests then read the head from it instead of from the parts joined to the handle
    (:class:`~toolmacgyver.control.tool_test.HeldTool`, :func:`head_geometry`), as the scoop and the lift do.
    The strike, the squeegee and the screwdriver still read their heads from the joined parts: their tasks
    imagine no part used whole, so no build uses one for them."""

    part: str
    point: np.ndarray
    normal: np.ndarray

    def head_vertices(self, env: ToolEnv) -> np.ndarray:
        """The vertices (n, 3) [m, world] of the part's mesh cut by the plane, on the head's side: its own
        vertices there and those of the cut (a box's corners alone would leave a blade cut at its heel as
        one edge)."""
        pose = _part_pose(env, self.part)
        mesh = part_world_mesh(env, self.part)
        vertices = trimesh.intersections.slice_faces_plane(
            np.asarray(mesh.vertices),
            np.asarray(mesh.faces),
            plane_normal=pose.rotation @ self.normal,
            plane_origin=pose.apply(self.point[None])[0],
        )[0]
        if len(vertices) == 0:
            raise NotSupportedError(
                f"part {self.part}: the cut at {self.point.tolist()} (part frame) leaves nothing of it on the "
                "head's side"
            )
        return np.asarray(vertices)


def whole_tool(env: ToolEnv, handle_part: str) -> WholeTool | None:
    """The :class:`WholeTool` the hand uses when it is ``handle_part``, else None."""
    whole = getattr(env, "whole_tool", None)
    return whole if whole is not None and whole.part == handle_part else None


def head_vertices(env: ToolEnv, handle_part: str) -> np.ndarray:
    """The tool's head, as mesh vertices (n, 3) [m, world]: the parts joined to ``handle_part``, or the head
    of the part used whole (:class:`WholeTool`)."""
    whole = whole_tool(env, handle_part)
    if whole is not None:
        return whole.head_vertices(env)
    heads = [p for p in tool_parts(env, handle_part) if p != handle_part]
    return np.vstack([part_world_mesh(env, p).vertices for p in heads])


def holding_tool(env: ToolEnv, arm: Arm, handle_part: str, record) -> MotionResult | None:
    """A failed result when the hand does not hold ``handle_part`` or nothing is joined to it (unless it is
    used whole, :class:`WholeTool`), else None."""
    if arm.held != handle_part:
        return record.result(Status.GRASP_FAILED, f"the hand holds {arm.held}, not the handle {handle_part}")
    if whole_tool(env, handle_part) is None and len(tool_parts(env, handle_part)) < 2:
        return record.result(Status.BROKE, f"nothing is joined to the handle {handle_part}")
    return None


def lift_clear(env: ToolEnv, arm: Arm, height: float = LIFT_CLEAR_HEIGHT) -> MotionResult:
    """Raise the just-built tool straight up, keeping its orientation, until the grip is ``height`` [m] above
    the table top.

    The action part was attached lying on the table. Turning the tool for a test from there drags that part
    across the table, and a joint-space turn can sweep it into the table top: either loads the fresh joint
    with far more than the test itself (a hammer head knocked off before the blow), so every test first
    lifts the tool clear.
    """
    site = arm.site_pose
    rise = max(LIFT_CLEAR_MIN, float(env.table_offset[2]) + height - site.position[2])
    return move_to(
        env,
        site.translated([0.0, 0.0, rise]),
        gripper=CLOSE,
        arm=arm,
        speed=LIFT_CLEAR_SPEED,
        tolerance=0.02,
        angle_tolerance=0.1,
    )


def take_up(env: ToolEnv, arm: Arm, handle_part: str, record) -> MotionResult | None:
    """Every test's start: a failed result when the hand does not hold the tool (:func:`holding_tool`) or
    cannot lift it clear of the table (:func:`lift_clear`; a lift stopped short still counts), else None."""
    failed = holding_tool(env, arm, handle_part, record)
    if failed:
        return failed
    cleared = lift_clear(env, arm)
    if not cleared.ok and cleared.status is not Status.BLOCKED:
        return record.failure_of(cleared, "lifting the tool off the table")
    return None


def intact(env: ToolEnv, handle_part: str) -> bool:
    """No magnet joint broke since the reset and something is still joined to the handle (or it is used
    whole, :class:`WholeTool`)."""
    if whole_tool(env, handle_part) is not None:
        return env.tool_intact()
    return env.tool_intact() and len(tool_parts(env, handle_part)) > 1


class PeakLoads:
    """Peak pull-off load [N] of every engaged magnet pair over an interval, and the peak normal force [N] of
    the contacts between its two parts (``contacts``, after :meth:`finish`); the pairs' running peaks are
    restarted for the interval and restored to the overall maximum afterwards."""

    def __init__(self, env: ToolEnv):
        self.env = env
        self._events = len(env.magnets.events)
        self._saved = [(pair.peak_load, pair.peak_contact) for pair in env.magnets.pairs]
        self.contacts: dict[str, float] = {}
        for pair in env.magnets.pairs:
            pair.peak_load = pair.peak_contact = 0.0

    def finish(self) -> dict[str, float]:
        peaks = {}
        for pair, (saved, saved_contact) in zip(self.env.magnets.pairs, self._saved, strict=True):
            key = f"{pair.a.part}{pair.a.index}-{pair.b.part}{pair.b.index}"
            if pair.peak_load > 0:
                peaks[key] = float(pair.peak_load)
                self.contacts[key] = round(float(pair.peak_contact), 3)
            pair.peak_load = max(saved, pair.peak_load)
            pair.peak_contact = max(saved_contact, pair.peak_contact)
        breaks = [e for e in self.env.magnets.events[self._events :] if e.kind == "broke"]
        for event in breaks:
            key = f"{event.parts[0]}{event.magnets[0]}-{event.parts[1]}{event.magnets[1]}"
            peaks[key] = max(peaks.get(key, 0.0), float(event.load))
        return peaks


def head_geometry(env: ToolEnv, handle_part: str, grip: np.ndarray):
    """The blade (the parts joined to the handle, :func:`head_vertices`): its vertices (n, 3) in the world,
    the handle's direction (3,) from the grip towards the blade, and the blade's thinnest axis (3,) (its face
    normal)."""
    points = head_vertices(env, handle_part)
    centroid = points.mean(axis=0)
    handle = centroid - grip
    handle /= np.linalg.norm(handle)
    normal = np.linalg.eigh(np.cov((points - centroid).T))[1][:, 0]
    return points, handle, normal
