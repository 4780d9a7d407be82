"""The skeleton every tool test shares: take the tool up, plan over headings, run stages, measure, judge.

A task's test motion (the hammer's strike, the spoon's scoop ...) is a :class:`ToolTest` subclass that writes
only its geometry and its stages; :func:`run_tool_test` does the rest, the same way for every task:

1. the hand must hold the handle with something joined to it; the tool is lifted clear of the table
   (:func:`toolmacgyver.control._tool.take_up`), unless the test says not to;
2. the held tool's geometry is read once (:class:`HeldTool`: the parts joined to the handle, their vertices in
   the handle's frame, the grip);
3. the test's headings are tried in order: ``plan(env, tool, heading)`` gives the stages for one heading, and
   the first whose every pose the offline IK reaches (and that ``feasible`` accepts) is taken; none is
   :attr:`Status.UNREACHABLE`;
4. ``approach`` makes the moves that lead up to the test proper (none by default); then the peak magnet loads
   are measured while ``perform`` runs the stages (by default each a ``move_to``; a stage stopped short by
   contact is accepted where the stage says so, e.g. pressing a blade on the table) and the hand holds still
   for :attr:`ToolTest.settle_steps`; ``finish`` makes the moves after (none by default);
5. the result: ``Status.OK`` when the environment's success check holds; :attr:`Status.BROKE` when a magnet
   joint let go (with its load); else :attr:`Status.MISSED` with the test's account of how far it got. The
   details hold the test's measurements, the peak loads [N] and the heading.

The motion knows the tool only through its geometry (which parts are joined to the handle, where their surfaces
are), never which construction it is, so a tool fails only because the physics says so.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .. import rotations
from ._common import _part_pose
from ._tool import PeakLoads, head_vertices, holding_tool, intact, take_up, whole_tool
from .motions import CLOSE, Arm, MotionResult, Status, move_to
from .pose import Pose
from .primitives import tool_parts

#: Steps the hand holds still after the last stage, so that what the tool carries comes to rest before it is
#: measured.
SETTLE_STEPS = 10
UP = np.array([0.0, 0.0, 1.0])


@dataclass(frozen=True)
class Stage:
    """One move of a test: the grip site to ``pose``, at ``speed`` [m/s] (None: the default move speed).

    ``tolerance`` [m] and ``angle_tolerance`` [rad] are how close counts as arrived; ``contact_ok`` accepts a
    move stopped short by contact (:attr:`Status.BLOCKED`: a blade pressed on the table, a spoon in the beans);
    a stage that is not ``required`` never stops the test (its outcome is in the details, ``<name>_ok``); the
    ``options`` go to :func:`toolmacgyver.control.move_to` (``angular_speed``, ``settle_steps``, ``paced``,
    ``posture``).
    """

    name: str
    pose: Pose
    speed: float | None = None
    tolerance: float = 0.01
    angle_tolerance: float = 0.06
    contact_ok: bool = False
    required: bool = True
    options: dict[str, Any] = field(default_factory=dict)

    def run(self, env, arm: Arm) -> MotionResult:
        kwargs = dict(self.options)
        if self.speed is not None:
            kwargs["speed"] = self.speed
        return move_to(
            env,
            self.pose,
            gripper=CLOSE,
            arm=arm,
            tolerance=self.tolerance,
            angle_tolerance=self.angle_tolerance,
            **kwargs,
        )


@dataclass(frozen=True)
class Plan:
    """The stages of a test for one heading [deg], and whatever else the test worked out for them."""

    heading_deg: float
    stages: tuple[Stage, ...]
    extra: dict[str, Any] = field(default_factory=dict)

    def pose(self, name: str) -> Pose:
        return next(stage.pose for stage in self.stages if stage.name == name)


class HeldTool:
    """The tool in the hand, as its geometry: the handle's pose, the grip, and the parts joined to the handle.

    Attributes
    ----------
    handle : str
        The held part.
    heads : list of str
        The parts joined to it (directly or through others).
    part_from_site : Pose
        The grip site in the handle's frame: a hand pose is ``Pose(origin, rotation).compose(part_from_site)``
        for the handle's frame at ``origin``, turned by ``rotation`` (:meth:`hand_pose`).
    head_points : ndarray (n, 3)
        The heads' mesh vertices in the handle's frame [m].
    handle_axis : ndarray (3,)
        Unit direction, in the handle's frame, from the grip towards the heads' centroid.
    """

    def __init__(self, env, arm: Arm, handle: str):
        self.handle = handle
        self.site = arm.site_pose
        self.part = _part_pose(env, handle)
        self.part_from_site = self.part.inverse().compose(self.site)
        self.heads = [p for p in tool_parts(env, handle) if p != handle] or [handle]  # or used whole
        world = head_vertices(env, handle)
        self.head_points = self.part.inverse().apply(world)
        grip = self.part.inverse().apply(self.site.position)
        axis = self.head_points.mean(axis=0) - grip
        self.handle_axis = axis / np.linalg.norm(axis)

    @property
    def head_points_world(self) -> np.ndarray:
        """The heads' vertices (n, 3) in the world now (as read when the tool was taken)."""
        return self.part.apply(self.head_points)

    def thinnest_axis(self) -> np.ndarray:
        """The heads' thinnest principal axis (3,) in the handle's frame (a blade's face normal)."""
        centred = self.head_points - self.head_points.mean(axis=0)
        return np.linalg.eigh(np.cov(centred.T))[1][:, 0]

    def hand_pose(self, rotation: np.ndarray, origin: np.ndarray) -> Pose:
        """The grip-site pose that puts the handle's frame at ``origin`` (3,) [m] turned by ``rotation`` (3, 3)."""
        return Pose.from_matrix(origin, rotation).compose(self.part_from_site)

    def placed(self, rotation: np.ndarray, point: np.ndarray, target: np.ndarray) -> Pose:
        """The grip-site pose that turns the tool by ``rotation`` and puts its ``point`` (3,) (handle frame)
        at ``target`` (3,) in the world."""
        return self.hand_pose(rotation, np.asarray(target, dtype=float) - rotation @ point)


class ToolTest:
    """A task's test motion: subclasses give the headings and the geometry; :func:`run_tool_test` runs it.

    Override :meth:`plan` (the stages for one heading), :meth:`measure` (the figures to report) and
    :meth:`missed` (why the task was not done, in words); optionally :meth:`prepare` (geometry read once, before
    the headings), :meth:`feasible` (a further check of a reachable plan) and :meth:`perform` (stages that are
    more than moves, such as a blow).
    """

    #: Headings tried, [deg] about the vertical, relative to :meth:`direction` (by default the line from the
    #: robot's base to the fixture): the first reachable one is used.
    headings_deg: Sequence[float] = (0.0,)
    #: Lift the tool clear of the table before the test (see :func:`toolmacgyver.control._tool.lift_clear`).
    lift_first: bool = True
    #: What "no heading is reachable" means for this test, in words.
    unreachable: str = "no heading puts the tool where the test needs it"
    #: What the test calls the heads coming off (``"the head"``, ``"the blade"`` ...).
    head_name: str = "the head"
    #: Steps the hand holds still after :meth:`perform`, before the loads and the outcome are read.
    settle_steps: int = SETTLE_STEPS

    def prepare(self, env, tool: HeldTool) -> dict[str, Any]:
        """Geometry read once before the headings (the fixture's pose, the tool's faces ...)."""
        return {}

    def options(self, context: dict[str, Any]) -> Sequence[tuple[float, Any]]:
        """The (heading [deg], option) pairs to plan, in order of preference: by default each of
        :attr:`headings_deg` with no option (a test may vary more than the heading, e.g. a handle's slope)."""
        return [(float(h), None) for h in self.headings_deg]

    def plan(
        self, env, tool: HeldTool, heading: np.ndarray, context: dict[str, Any], option: Any = None
    ) -> Sequence[Stage] | None:
        """The stages for the horizontal unit ``heading`` (3,) and ``option`` (see :meth:`options`), or None
        when the geometry rules it out."""
        raise NotImplementedError

    def feasible(self, env, arm: Arm, plan: Plan, context: dict[str, Any]) -> Plan | None:
        """A reachable plan, checked further (and possibly extended), or None to try the next heading."""
        return plan

    def approach(self, env, arm: Arm, plan: Plan, context: dict[str, Any], record) -> MotionResult | None:
        """Moves before the measured part of the test (none by default); a failed result stops the test."""
        return None

    def perform(self, env, arm: Arm, plan: Plan, context: dict[str, Any], record) -> MotionResult | None:
        """Run the stages; a failed result stops the test (default: each stage a move, see :class:`Stage`;
        ``context["moved"]`` holds each stage's result by name)."""
        moved_by_name = context.setdefault("moved", {})
        for stage in plan.stages:
            moved = moved_by_name[stage.name] = stage.run(env, arm)
            if stage.required and not moved.ok and not (stage.contact_ok and moved.status is Status.BLOCKED):
                return record.failure_of(moved, f"during {stage.name}", heading_deg=plan.heading_deg)
        return None

    def finish(self, env, arm: Arm, plan: Plan, context: dict[str, Any]) -> None:
        """Moves after the loads are read and before the outcome is (none by default), e.g. lifting off."""

    def measure(self, env, plan: Plan, context: dict[str, Any]) -> dict[str, Any]:
        """The figures of the outcome (JSON-friendly), e.g. the nail's depth, the beans carried."""
        return {}

    def missed(self, env, details: dict[str, Any]) -> str:
        """Why the task was not done with the tool whole, in words (the :attr:`Status.MISSED` reason)."""
        return "the task was not done"

    def direction(self, env, context: dict[str, Any]) -> np.ndarray:
        """The horizontal unit vector (3,) the headings turn from: by default from the robot's base towards
        ``context["target"]`` (the fixture)."""
        return radial(env, context["target"])


def radial(env, target: np.ndarray) -> np.ndarray:
    """The horizontal unit vector (3,) from the robot's base towards ``target`` (3,)."""
    base = np.asarray(getattr(env.robots[0], "base_pos", np.zeros(3)), dtype=float)
    out = np.array([target[0] - base[0], target[1] - base[1], 0.0])
    return out / np.linalg.norm(out)


def heading_vector(direction: np.ndarray, heading_deg: float) -> np.ndarray:
    """``direction`` (3,) turned by ``heading_deg`` [deg] about the vertical."""
    return rotations.matrix_from_yaw(np.radians(heading_deg)) @ direction


def run_tool_test(test: ToolTest, env, handle_part: str, *, arm: Arm | None = None) -> MotionResult:
    """Run ``test`` with the tool held by ``handle_part`` (see the module docstring)."""
    arm = arm if arm is not None else Arm(env)
    record = arm.record()
    failed = (
        take_up(env, arm, handle_part, record)
        if test.lift_first
        else holding_tool(env, arm, handle_part, record)
    )
    if failed:
        return failed
    if whole_tool(env, handle_part) is None and len(tool_parts(env, handle_part)) < 2:
        # the joint let go while the tool was lifted clear
        return judge(test, env, handle_part, record, {})
    tool = HeldTool(env, arm, handle_part)
    context = test.prepare(env, tool)
    towards = test.direction(env, context)
    plan = None
    for heading_deg, option in test.options(context):
        stages = test.plan(env, tool, heading_vector(towards, heading_deg), context, option)
        if stages is None or not all(arm.reach(stage.pose).converged for stage in stages):
            continue
        plan = test.feasible(env, arm, Plan(float(heading_deg), tuple(stages), {"option": option}), context)
        if plan is not None:
            break
    if plan is None:
        return record.result(Status.UNREACHABLE, test.unreachable)
    failed = test.approach(env, arm, plan, context, record)
    if failed:
        return failed
    peaks = PeakLoads(env)
    failed = test.perform(env, arm, plan, context, record)
    if failed:
        return failed
    for _ in range(test.settle_steps):
        arm.step(arm.commanded_pose, CLOSE)
    loads = peaks.finish()
    test.finish(env, arm, plan, context)
    details = {
        **test.measure(env, plan, context),
        "peak_loads": loads,
        "peak_contacts": peaks.contacts,
        "heading_deg": plan.heading_deg,
        **{f"{name}_ok": moved.ok for name, moved in context.get("moved", {}).items() if not moved.ok},
    }
    return judge(test, env, handle_part, record, details)


def judge(test: ToolTest, env, handle_part: str, record, details: dict[str, Any]) -> MotionResult:
    """The test's result from the environment's success check, the magnet events and the test's account."""
    if env._check_success():
        return record.result(Status.OK, **details)
    broke = [e for e in record.events() if e["source"] == "magnet" and e["kind"] == "broke"]
    if broke:
        return record.result(
            Status.BROKE, f"a magnet joint of the tool let go at {broke[0]['load']:.1f} N", **details
        )
    if not intact(env, handle_part):
        earlier = next((e for e in env.magnets.events if e.kind == "broke"), None)
        if earlier is None:
            return record.result(Status.BROKE, f"{test.head_name} came off", **details)
        return record.result(
            Status.BROKE,
            f"a magnet joint of the tool let go before the test ({earlier.load:.1f} N at t={earlier.time:.2f} s)",
            **details,
        )
    return record.result(Status.MISSED, test.missed(env, details), **details)
