"""Substitute or construct (paper, section IV; beyond the paper, with the prediction): a part on the table that
can do the job as it is is tried before any construction when it is predicted to work and it is the better tool.

Every perceived part is imagined used whole, held by either side of where its width changes
(:func:`toolmacgyver.predict.predict_whole`). A part predicted to work with the margin a construction needs
(:attr:`toolmacgyver.predict.Prediction.priority` 0) is scored as a whole tool against the reference, O_S^eq
(:func:`toolmacgyver.planner.rank_substitutes`: λ1 e_scale + λ2 e_shape + λ3 e_ratio of its two sides). The
best scoring one is tried first when that score is no worse than the same terms of every construction
predicted to work with margin (or, when none is, of every construction with magnets): the paper's geometric
comparison of substitution with construction, made between tools the prediction expects to work. A plate
alone or a cup without a handle may be predicted to lift or to hold, but it does not have the reference's
form, and a construction that has it is built instead.

The attempt holds the part by its handle side and runs the task's test on it as the tool
(:class:`toolmacgyver.control.WholeTool` tells the test where its head is).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Any

import numpy as np

from .attempt import StageHook, _Stages
from .records import Attempt
from .scene import reset_scene

#: The matching of a part's (held, working) sides to the reference's (grasp part r1, other) that the attempt
#: builds: the held side is the handle.
HELD_FIRST = (0, 1)
#: Fewest points a side keeps for its fit once the band at the cut is left out (:func:`scored`): the SQ fit
#: needs 13, and a side of a few dozen points is one the band has all but emptied.
MIN_SIDE_POINTS = 50


@dataclass(frozen=True)
class WholeCandidate:
    """A part to use whole as the tool, as perceived and predicted.

    Attributes
    ----------
    part : str
    prediction : Prediction
        The better way round of :func:`toolmacgyver.predict.predict_whole`.
    handle, head : ndarray (n, 3)
        Its perceived cloud's two sides [m, world at perception]: the one held and the one that works.
    cut : (point (3,), axis (3,))
        The plane between them [m, world at perception], ``axis`` pointing from the handle to the head.
    score : float
        Its tool-substitution score O_S^eq against the reference (:func:`toolmacgyver.planner.rank_substitutes`:
        λ1 e_scale + λ2 e_shape + λ3 e_ratio; lower is better; NaN until scored).
    """

    part: str
    prediction: Any
    handle: np.ndarray
    head: np.ndarray
    cut: tuple[np.ndarray, np.ndarray]
    score: float = math.nan

    @property
    def parts(self) -> tuple[str]:
        """What an :class:`Attempt` records as its construction: the one part."""
        return (self.part,)

    @property
    def e_const(self) -> float:
        """The substitution score, recorded where a construction's e_const is."""
        return self.score

    def to_dict(self) -> dict[str, Any]:
        """JSON-friendly: ``part``, ``score`` (None until scored) and the prediction's fields."""
        return {
            "part": self.part,
            "score": None if math.isnan(self.score) else round(self.score, 4),
            **self.prediction.to_dict(),
        }


def whole_candidates(task, fixture, clouds, *, density: float) -> list[WholeCandidate]:
    """Every perceived part imagined used whole (:func:`toolmacgyver.predict.predict_whole`), those
    predicted to work with margin first, then the rest, each by name."""
    from ..predict import predict_whole

    out = []
    for part, cloud in clouds.items():
        prediction, tool = predict_whole(task, fixture, part, cloud, density=density)
        joint = tool.joint
        out.append(
            WholeCandidate(
                part,
                prediction,
                tool.seen[tool.handle],
                tool.seen[tool.head],
                (np.asarray(joint.point), np.asarray(joint.axis)),
            )
        )
    return sorted(out, key=lambda c: (not _confident(c.prediction), c.part))


def _confident(prediction) -> bool:
    """Predicted to work with the margin a construction needs to go first."""
    return bool(prediction.works) and prediction.priority == 0


def base_score(construction, weights) -> float:
    """λ1 e_scale + λ2 e_shape + λ3 e_ratio of a ranked construction: its e_const without e_att, the terms
    a whole tool's O_S^eq has."""
    return float(
        weights.scale * construction.e_scale
        + weights.shape * construction.e_shape
        + weights.ratio * construction.e_ratio
    )


def choose(candidates: list[WholeCandidate], ranking, predictions: dict[int, Any], *, seed: int):
    """The part to try first (scored, see the module docstring), or None; and every candidate predicted to
    work with margin, scored, best first (for the report).

    ``predictions``: rank index -> Prediction of the ranking's constructions."""
    hopeful = sorted(
        (scored(c, ranking, seed=seed) for c in candidates if _confident(c.prediction)),
        key=lambda c: (c.score, c.part),
    )
    if not hopeful:
        return None, hopeful
    rivals = [i for i, p in predictions.items() if _confident(p)] or [
        i for i, c in enumerate(ranking) if math.isfinite(c.e_const)
    ]
    bar = min((base_score(ranking[i], ranking.weights) for i in rivals), default=math.inf)
    best = hopeful[0]
    return (best if best.score <= bar else None), hopeful


def scored(candidate: WholeCandidate, ranking, *, seed: int) -> WholeCandidate:
    """``candidate`` with its substitution score O_S^eq against the ranking's reference components, its two
    sides fitted without the slice of the part on either side of the cut: the cut is placed to within one of
    :data:`toolmacgyver.planner.substitution.SPLIT_SLICES` slices, so that band may hold the other side's end
    (a handle's stub on a blade), which would make the blade's superquadric as thick as the handle. The score
    is ∞ when the best matching puts the held side on the reference's other component (the attempt holds the
    handle side)."""
    from dataclasses import replace

    from ..planner import rank_substitutes
    from ..planner.substitution import SPLIT_SLICES

    point, axis = candidate.cut
    sides = (candidate.handle, candidate.head)
    along = [(side - point) @ axis for side in sides]
    band = float(np.ptp(np.concatenate(along))) / SPLIT_SLICES
    trimmed = [side[np.abs(a) >= band] for side, a in zip(sides, along, strict=True)]
    if any(len(side) < MIN_SIDE_POINTS for side in trimmed):
        trimmed = list(sides)  # a side no longer than the band: fit it whole
    result = rank_substitutes(
        list(ranking.reference), {candidate.part: trimmed}, weights=ranking.weights, rng=seed
    )[0]
    if tuple(result.components) != HELD_FIRST:
        return replace(candidate, score=math.inf)  # it matches the reference only held by its other side
    return replace(candidate, score=float(result.score))


def run_whole_attempt(
    env, spec, candidate: WholeCandidate, *, seed: int, index: int, on_stage: StageHook | None = None
) -> Attempt:
    """Reset the scene to ``seed``'s initial state, pick ``candidate``'s part by its handle side and test it
    on ``spec.task`` as the tool. The stages are ``"pick"`` and the test's; the attempt's ``attachment``
    records the cut (``{"whole": part, "cut_point", "cut_axis"}`` in the part's frame). When no grasp of the
    handle side is found the attempt is a planning result (``physical`` False, stage ``"plan"``): nothing
    moved."""
    from ..control import Arm, Pose, Status, WholeTool, far_end, pick, plan_grasp

    started = time.perf_counter()
    attempt = Attempt.of(candidate, -1, 0, index)
    attempt.prediction = candidate.prediction.to_dict()
    reset_scene(env, seed)
    arm = Arm(env)
    attempt.seconds["reset"] = round(time.perf_counter() - started, 3)
    part = candidate.part
    position, quat = env.part_pose(part)
    rotation = Pose(position, quat).rotation  # as it lay when seen (the reset's pose, before it settles 2 mm)
    point, axis = candidate.cut
    whole = WholeTool(part, rotation.T @ (point - position), rotation.T @ axis)
    attempt.attachment = {
        "whole": part,
        "cut_point": [round(float(v), 5) for v in whole.point],
        "cut_axis": [round(float(v), 5) for v in whole.normal],
    }
    grip = far_end(env, part, candidate.head.mean(axis=0))  # in from the handle's end, as a handle is held
    grasp = plan_grasp(env, part, near=grip, current=arm.site_pose)
    if not grasp.ok:  # nothing moved: a planning result, not a physical attempt
        attempt.status, attempt.stage, attempt.reason = grasp.status, "plan", f"plan: {grasp.reason}"
        attempt.physical = False
        attempt.seconds["total"] = round(time.perf_counter() - started, 3)
        return attempt
    stage = _Stages(attempt, on_stage)
    clock = time.perf_counter()
    picked = stage("pick", pick(env, part, grasp=grasp, arm=arm))
    attempt.seconds["build"] = round(time.perf_counter() - clock, 3)
    if picked:
        env.whole_tool = whole
        clock = time.perf_counter()
        attempt.success = stage(spec.task, env.tool_task.run_test(env, part, arm=arm))
        attempt.seconds["test"] = round(time.perf_counter() - clock, 3)
        if attempt.success:
            attempt.status, attempt.reason = Status.OK, "ok"
    attempt.seconds["total"] = round(time.perf_counter() - started, 3)
    return attempt
