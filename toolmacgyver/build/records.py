"""What a build leaves: an :class:`Attempt` per construction (place) tried, and the :class:`BuildReport`."""

from __future__ import annotations

from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

from .._json import json_float, jsonable
from .options import AttachmentMode

if TYPE_CHECKING:
    from ..control.motions import Status


@dataclass
class Attempt:
    """One construction really built and tested: what was tried, what happened, why, how long it took.

    ``rank`` is the construction's index in the ranking; -1 for a part used whole as the tool (tool
    substitution, whose ``construction`` is that one part and ``e_const`` its substitution score).

    ``physical`` is False for a construction the planner found it could not build from where the parts lie
    (no grasp, or no grasp from which the attachment is within reach): nothing moved, and it does not count
    against the attempt budget (``stage`` is ``"plan"``).

    ``status`` is the :class:`toolmacgyver.control.Status` of the stage that failed (``OK`` on success, None
    until the attempt ends) and ``stage`` its name (``"pick"``, ``"attach"``, the test's, ``"plan"``; ``""`` on
    success): code branches on those. ``reason`` is for people: ``"<stage>: <status>: <why>"``
    (``"pick: grasp failed: part A is 8.0 cm wide ..."``), or ``"ok"``.
    """

    index: int
    construction: tuple[str, ...]
    rank: int
    plan: int
    e_const: float
    attachment: dict[str, Any]
    success: bool
    reason: str
    status: Status | None = None
    stage: str = ""
    stages: list[dict[str, Any]] = field(default_factory=list)
    events: list[dict[str, Any]] = field(default_factory=list)
    peak_loads: dict[str, float] = field(default_factory=dict)
    peak_contacts: dict[str, float] = field(default_factory=dict)
    """Per magnet pair, the peak normal force [N] of the contacts between its two parts during the test: the
    load their shapes bore beside the magnets (``peak_loads``)."""
    seconds: dict[str, float] = field(default_factory=dict)
    physical: bool = True
    prediction: dict[str, Any] | None = None
    """With ``--predict``: what the imagined test said of this construction before it was built
    (:meth:`toolmacgyver.predict.Prediction.to_dict`), beside what happened."""

    @classmethod
    def of(cls, construction, rank: int, plan: int, index: int, **fields) -> Attempt:
        """A not-yet-successful attempt at ``construction`` (a ranked Construction); ``fields`` as above."""
        fields = {"attachment": {}, "success": False, "reason": "", **fields}
        return cls(
            index=index,
            construction=tuple(construction.parts),
            rank=rank,
            plan=plan,
            e_const=construction.e_const,
            **fields,
        )

    def to_dict(self) -> dict[str, Any]:
        """The attempt as one JSON-friendly record: a line of ``attempts.jsonl``."""
        record = asdict(self)
        record["construction"] = list(self.construction)
        record["e_const"] = json_float(self.e_const)
        return jsonable(record)


@dataclass
class BuildReport:
    """The outcome of :func:`~toolmacgyver.build.run_build`: the ranking, every attempt in order, and where
    the logs are."""

    scenario: str
    robot: str
    attachments: AttachmentMode
    seed: int
    ranking: Any
    perception: Any
    attempts: list[Attempt]
    log_path: Path
    summary_path: Path
    seconds: dict[str, float]
    planning: list[Attempt] = field(default_factory=list)
    interrupted: bool = False
    """The run was stopped (Ctrl-C, SIGTERM) before it ended; the report holds what had finished."""
    predictions: list[dict[str, Any]] = field(default_factory=list)
    """With ``--predict``: each construction predicted, in the order the build tries them (rank, parts,
    magnets, prediction)."""
    wholes: list[dict[str, Any]] = field(default_factory=list)
    """With ``--predict``: each part imagined used whole as the tool (tool substitution): those predicted to
    work with margin, scored, best first, then the rest by name (part, substitution score when scored,
    prediction, and ``first``: the one the choice puts before the constructions, tried with ``"order"``)."""
    seen_magnets: dict[str, list[dict[str, Any]]] | None = None
    """Unknown attachments with ``see_magnets``: part -> the magnets seen on it (point, axis [world frame],
    pixels, views); None when the build did not look."""

    @property
    def success(self) -> bool:
        return any(a.success for a in self.attempts)

    @property
    def constructions_tried(self) -> int:
        return len({a.construction for a in self.attempts})

    def summary(self) -> dict[str, Any]:
        """The report as JSON-friendly values: the content of ``summary.json``."""
        return jsonable(
            {
                "scenario": self.scenario,
                "robot": self.robot,
                "attachments": self.attachments,
                "seed": self.seed,
                "success": self.success,
                "attempts": [
                    {
                        "construction": list(a.construction),
                        "rank": a.rank,
                        "plan": a.plan,
                        "success": a.success,
                        "status": a.status,
                        "stage": a.stage,
                        "reason": a.reason,
                        "seconds": a.seconds,
                        "prediction": a.prediction,
                    }
                    for a in self.attempts
                ],
                "planning_failures": [
                    {
                        "construction": list(p.construction),
                        "rank": p.rank,
                        "plan": p.plan,
                        "status": p.status,
                        "reason": p.reason,
                    }
                    for p in self.planning
                ],
                "constructions_tried": self.constructions_tried,
                "configurations": int(self.ranking.n_configurations) if self.ranking is not None else None,
                "ranking": [
                    _construction_row(c) for c in (self.ranking[:10] if self.ranking is not None else [])
                ],
                "log": str(self.log_path),
                "summary": str(self.summary_path),
                "seconds": self.seconds,
                "interrupted": self.interrupted,
                "predictions": self.predictions,
                "wholes": self.wholes,
                "seen_magnets": self.seen_magnets,
            }
        )


def _construction_row(construction) -> dict[str, Any]:
    return {
        "parts": list(construction.parts),
        "e_const": json_float(construction.e_const),
        "e_shape": json_float(construction.e_shape),
        "e_scale": json_float(construction.e_scale),
        "e_ratio": json_float(construction.e_ratio),
        "e_att": json_float(construction.e_att),
    }
