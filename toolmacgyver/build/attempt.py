"""One attempt (paper, section V.C): put the scene back, build the construction with the arm at one place,
and test it on the task with the tool still in hand; and the plan made before it, without moving.

The robot picks the grasp part (the handle, r1), brings its attachment point to the action part lying on
the table until the magnets engage, and tests the tool without letting go: a handle hanging from its magnet
by its own weight loads an 8 N joint with about 9 N, so releasing and regrasping would break every tool
before the test.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from ..errors import NotSupportedError
from .places import JointPlace, Place
from .records import Attempt
from .scene import reset_scene

#: Called as ``on_stage(name, seconds, outcome)`` as each stage ends (see :func:`run_build`).
StageHook = Callable[[str, float, str], None]


@dataclass(frozen=True)
class Candidate:
    """One place of a ranked construction: what an attempt builds.

    Attributes
    ----------
    construction : Construction
        The ranked construction (grasp part first).
    rank : int
        Its index in the ranking.
    plan : int
        The place's index among the construction's places.
    place : Place
        Where each joint is made, in joint order.
    """

    construction: Any
    rank: int
    plan: int
    place: Place


def check_buildable(place: Place) -> None:
    """Raise :class:`~toolmacgyver.errors.NotSupportedError` unless a motion primitive exists for every joint.

    The first joint joins the grasp part in the hand to a part on the table (:func:`toolmacgyver.control.attach`).
    Any further joint (a construction of m > 2 parts) needs the arm to bring the assembly it holds to a third
    part, which no primitive does yet.
    """
    if len(place) > 1:
        parts = [place[0].held.part, *(joint.target.part for joint in place)]
        raise NotSupportedError(
            f"the construction {'+'.join(dict.fromkeys(parts))} has {len(place)} joints; this release builds "
            "tools of two parts (one joint): attaching a further part needs the arm to carry the assembly it "
            "holds to that part, and toolmacgyver.control has no primitive for it yet (attach brings the one "
            "part in the hand to a part on the table)"
        )


def plan_attempt(env, candidate: Candidate, *, seed: int, index: int):
    """Plan an attempt on the scene's initial state without moving: ``(grasp, None)`` with the grasps of the
    handle from which the first joint's attachment is within reach
    (:func:`toolmacgyver.control.plan_pick_for_attach`), or ``(None, refusal)``, a non-physical
    :class:`Attempt` saying why it cannot be built from here.

    Raises
    ------
    NotSupportedError
        The place has joints no primitive can make (:func:`check_buildable`).
    """
    from ..control import Arm, plan_pick_for_attach

    check_buildable(candidate.place)
    started = time.perf_counter()
    reset_scene(env, seed)
    held, target = candidate.place[0]
    held, target = held.in_body_frame(env), target.in_world(env)
    grasp = plan_pick_for_attach(
        env, held.part, held.point, target.point, target.axis, held_axis=held.axis, arm=Arm(env)
    )
    if grasp.ok:
        return grasp, None
    refusal = Attempt.of(
        candidate.construction,
        candidate.rank,
        candidate.plan,
        index,
        attachment={
            "held_part": held.part,
            "target_part": target.part,
            **held.describe(),
            **target.describe(),
        },
        reason=f"plan: {grasp.message}",
        status=grasp.status,
        stage="plan",
        seconds={"plan": round(time.perf_counter() - started, 3)},
        physical=False,
    )
    return None, refusal


def run_attempt(
    env,
    spec,
    candidate: Candidate,
    *,
    seed: int,
    index: int,
    grasp=None,
    on_stage: StageHook | None = None,
) -> Attempt:
    """Reset the scene to ``seed``'s initial state, build ``candidate`` and test it on ``spec.task``.

    ``grasp``: the pick's grasps (from :func:`plan_attempt`; the pick plans its own when None). The stages
    are ``"pick"``, ``"attach"`` (one per joint) and the test, each recorded as it ends; the first that
    fails ends the attempt with its reason (``"attach: timeout: ..."``).

    Raises
    ------
    NotSupportedError
        The place has joints no primitive can make (:func:`check_buildable`), before anything moves.
    """
    from ..control import Arm, Status, attach, pick

    check_buildable(candidate.place)
    started = time.perf_counter()
    handle = candidate.construction.parts[0]
    attempt = Attempt.of(candidate.construction, candidate.rank, candidate.plan, index)
    reset_scene(env, seed)
    arm = Arm(env)  # an Arm keeps the controller's last command: a fresh one after each reset
    attempt.seconds["reset"] = round(time.perf_counter() - started, 3)
    joints, attempt.attachment = _in_scene(env, candidate.place)
    clock = time.perf_counter()
    stage = _Stages(attempt, on_stage)
    built = stage("pick", pick(env, handle, grasp=grasp, arm=arm))
    for number, (held, target) in enumerate(joints):
        if not built:
            break
        built = stage(
            "attach" if number == 0 else f"attach {number + 1}",
            attach(
                env,
                held.part,
                held.point,
                target.part,
                target.point,
                target.axis,
                held_axis=held.axis,
                arm=arm,
            ),
        )
    attempt.seconds["build"] = round(time.perf_counter() - clock, 3)
    if built:
        clock = time.perf_counter()
        attempt.success = stage(spec.task, env.tool_task.run_test(env, handle, arm=arm))
        attempt.seconds["test"] = round(time.perf_counter() - clock, 3)
        if attempt.success:
            attempt.status, attempt.reason = Status.OK, "ok"
    attempt.seconds["total"] = round(time.perf_counter() - started, 3)
    return attempt


def _in_scene(env, place: Place) -> tuple[list[JointPlace], dict[str, Any]]:
    """The joints in the frames :func:`toolmacgyver.control.attach` takes, read from the scene now (after
    the reset: the last attempt may have moved the parts), and the attempt's record of them: the first
    joint's keys, the others' under ``"joints"``."""
    joints, record = [], {}
    for number, (held, target) in enumerate(place):
        held = held.in_body_frame(env)  # the part's pose now: the scene's initial one
        entry = {"held_part": held.part, "target_part": target.part, **held.describe(), **target.describe()}
        target = target.in_world(env)  # read after the reset: the last attempt may have moved the part
        entry.update(target.describe())
        joints.append(JointPlace(held, target))
        if number == 0:
            record.update(entry)
        else:
            record.setdefault("joints", []).append(entry)
    return joints, record


class _Stages:
    """Records each stage of an attempt as it ends (its record, events and peak loads; its reason when it
    fails) and reports it to ``on_stage``; returns whether it succeeded."""

    def __init__(self, attempt: Attempt, on_stage: StageHook | None):
        self.attempt, self.on_stage = attempt, on_stage
        self.last = time.perf_counter()

    def __call__(self, name: str, result) -> bool:
        now = time.perf_counter()
        attempt = self.attempt
        if self.on_stage is not None:
            self.on_stage(
                f"attempt {attempt.index + 1}: {name}",
                now - self.last,
                result.message,
            )
        self.last = now
        details = dict(result.details)
        attempt.stages.append(
            {
                "stage": name,
                "ok": result.ok,
                "status": result.status.value,
                "reason": result.reason,
                "steps": result.steps,
                "sim_time": round(result.sim_time, 3),
                # what the motion measured: beans carried, the nail's depth, the heading used ...
                "details": {k: v for k, v in details.items() if k not in ("peak_loads", "peak_contacts")},
            }
        )
        attempt.events.extend(dict(e) for e in result.events)
        for pair, load in details.get("peak_loads", {}).items():
            attempt.peak_loads[str(pair)] = max(attempt.peak_loads.get(str(pair), 0.0), float(load))
        for pair, load in details.get("peak_contacts", {}).items():
            attempt.peak_contacts[str(pair)] = max(attempt.peak_contacts.get(str(pair), 0.0), float(load))
        if not result.ok:
            attempt.status, attempt.stage, attempt.reason = result.status, name, f"{name}: {result.message}"
        return result.ok
