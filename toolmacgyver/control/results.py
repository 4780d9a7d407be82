"""What became of a motion: its :class:`Status`, its :class:`MotionResult`, and the :class:`Record` that
counts a motion's steps, simulated time and events while it runs.

A physical failure (an unreachable pose, a blocked move, a grasp that did not take) is a :class:`Status` other
than ``OK`` with a reason, never an exception; exceptions are for programming errors.
"""

from __future__ import annotations

import dataclasses
import enum
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

from .._json import jsonable
from ..errors import InputError

if TYPE_CHECKING:
    from .arm import Arm


class Status(enum.Enum):
    """What became of a motion: ``OK``, or the kind of failure. Callers branch on this, never on the reason.

    A value is the word the logs use (``"grasp failed"``, with its space, as the sweep's failure counts and
    earlier ``runs.jsonl`` files have it); ``Status(value)`` reads one back from a log.
    """

    OK = "ok"
    #: The IK cannot put the hand there (or no heading, grasp or swing of a plan is within reach).
    UNREACHABLE = "unreachable"
    #: A move stopped short of its goal (a contact in the way), or a part stayed in the opened hand.
    BLOCKED = "blocked"
    #: The part cannot be held (too wide, too thin), did not come up with the fingers, or is not in the hand.
    GRASP_FAILED = "grasp failed"
    #: Like poles repelled.
    REFUSED = "refused"
    #: No magnets engaged within the approach's time.
    TIMEOUT = "timeout"
    #: A magnet joint let go.
    BROKE = "broke"
    #: The tool test ran with the tool whole and did not achieve the task (nail not in, too few beans ...).
    MISSED = "missed"

    def message(self, reason: str) -> str:
        """``"<status>: <reason>"`` (``"ok"`` for OK): one line for people to read, never to parse."""
        return "ok" if self is Status.OK else f"{self.value}: {reason}"


@dataclass(frozen=True)
class MotionResult:
    """What a motion or a primitive did.

    Parameters
    ----------
    status : Status
        ``Status.OK`` when it achieved what it was asked, else the kind of failure.
    reason : str
        ``"ok"``, or why not in plain words, without the status (``"IK left 36.9 mm / 1.1 deg (stalled)
        (during carry)"``); :attr:`message` puts the two together.
    steps : int
        Environment (policy) steps taken.
    sim_time : float
        Simulated time they took [s].
    events : tuple of dict
        Magnet events (``source="magnet"``: ``kind`` engaged / refused / broke, ``parts``, ``magnets``,
        ``load`` [N], ``time`` [s]) and grasp events (``source="grasp"``) that happened meanwhile, in order.
    details : Mapping
        Measured figures particular to the motion (errors, loads, heights ...), JSON-friendly.
    """

    status: Status
    reason: str = "ok"
    steps: int = 0
    sim_time: float = 0.0
    events: tuple = ()
    details: Mapping[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if not isinstance(self.status, Status):
            raise InputError(
                f"a MotionResult's status must be a toolmacgyver.control.Status "
                f"({', '.join(s.name for s in Status)}), got {self.status!r}"
            )

    @property
    def ok(self) -> bool:
        """Whether it achieved what it was asked (``status is Status.OK``)."""
        return self.status is Status.OK

    @property
    def message(self) -> str:
        """``"<status>: <reason>"`` (``"ok"`` when ok), for printing."""
        return self.status.message(self.reason)

    def to_dict(self) -> dict[str, Any]:
        """A JSON-serialisable dict (for attempt logs)."""
        return {
            "ok": self.ok,
            "status": self.status.value,
            "reason": self.reason,
            "steps": self.steps,
            "sim_time": self.sim_time,
            "events": [dict(e) for e in self.events],
            "details": jsonable(self.details),
        }


class Record:
    """The steps, simulated time and events of an :class:`Arm` from its creation until :meth:`result`."""

    def __init__(self, arm: Arm):
        self.arm = arm
        self._magnets = len(arm.env.magnets.events)
        self._grasps = len(arm.env.grasp_assist.events)
        self._steps = arm.steps_taken
        self._time = float(arm.data.time)

    def events(self) -> tuple[dict, ...]:
        """Magnet and grasp events since the record began, in time order."""
        env = self.arm.env
        magnet = [{"source": "magnet", **_event_dict(e)} for e in env.magnets.events[self._magnets :]]
        grasp = [
            {"source": "grasp", "time": t, "kind": kind, "part": part}
            for t, kind, part in env.grasp_assist.events[self._grasps :]
        ]
        return tuple(sorted(magnet + grasp, key=lambda e: e["time"]))

    def result(self, status: Status, reason: str = "ok", **details) -> MotionResult:
        """The motion's result: ``status`` and ``reason`` (plain words, without the status), with the steps,
        time and events since the record began and ``details`` (JSON-friendly measurements)."""
        return MotionResult(
            status=status,
            reason=reason,
            steps=self.arm.steps_taken - self._steps,
            sim_time=float(self.arm.data.time) - self._time,
            events=self.events(),
            details=details,
        )

    def failure_of(self, cause, context: str, **details) -> MotionResult:
        """This motion failed because ``cause`` (a failed :class:`MotionResult` or grasp plan) did: the same
        status, its reason followed by ``(context)`` (``"during lift"``); steps, time and events are this
        record's."""
        if cause.ok:
            raise InputError(f"failure_of needs a failed result, got one with status {cause.status.name}")
        return self.result(cause.status, f"{cause.reason} ({context})", **details)


def _event_dict(event) -> dict:
    values = dataclasses.asdict(event)
    values["parts"] = list(values["parts"])
    values["magnets"] = list(values["magnets"])
    return values
