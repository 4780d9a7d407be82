"""One construction's prediction: imagine it, then run its task's predictor (or say there is none)."""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Any

from .tool import DEFAULT_DENSITY, ImaginedTool, imagine, imagine_whole

#: A prediction of success is trusted to reorder the ranking only with this much margin (peak joint load at
#: most this fraction of the rating), the margin asked of a holding joint: the imagined blow's peak loads
#: differ from the real ones by a half and more (the hammer scene: B + C 14.5-20.6 N imagined where the real
#: joint lets go at 13.5 N, B + D 9.6-14.5 N where the real one holds at 6 N).
CONFIDENT_RATIO = 0.7


@dataclass(frozen=True)
class Prediction:
    """What the imagined test says of one construction.

    Attributes
    ----------
    works : bool or None
        Predicted to pass its task's test; None when nothing can be said (the task has no predictor, or what
        it needs is not known, e.g. a magnet's rating with unknown attachments).
    margin : dict
        The figures behind it, named by the predictor: ``load`` [N], ``rating`` [N] and ``ratio`` (peak joint
        load / rating), ``beans`` held, ...
    reason : str
        One line for people: ``"joint holds: 6.1 N of 10 N"``, ``"like poles repel"``.
    seconds : float
        Wall time of the prediction [s].
    """

    works: bool | None
    margin: dict[str, Any] = field(default_factory=dict)
    reason: str = ""
    seconds: float = 0.0

    @property
    def priority(self) -> int:
        """Where the build tries it: 0, before the ranking's order (predicted to work, with the margin of
        :data:`CONFIDENT_RATIO`); 2, after everything else (like poles: the joint cannot be made); else 1, in
        the ranking's order (an imagined failure is not trusted to veto: the imagined model may be wrong)."""
        if self.works and self.margin.get("ratio", 0.0) <= CONFIDENT_RATIO:
            return 0
        return 2 if self.margin.get("like_poles") else 1

    @property
    def label(self) -> str:
        """``"works"``, ``"fails"`` or ``"?"``."""
        return "?" if self.works is None else ("works" if self.works else "fails")

    def to_dict(self) -> dict[str, Any]:
        return {
            "works": self.works,
            "margin": dict(self.margin),
            "reason": self.reason,
            "seconds": self.seconds,
        }


def predict(
    task,
    fixture,
    construction,
    clouds,
    attachments=None,
    *,
    place=None,
    density: float = DEFAULT_DENSITY,
) -> Prediction:
    """Predict whether ``construction`` will pass ``task``'s test (a :class:`toolmacgyver.tasks.ToolTask`)
    on ``fixture`` (its ``[fixture]`` spec), from the perceived ``clouds`` (part -> (n, 3) [m], world frame)
    and the told ``attachments`` (known) or the joint's ``place`` (unknown; see :func:`imagine`).

    Like poles refuse to join whatever the task; a task without a predictor (``task.predict`` None) gives
    ``works=None``.
    """
    start = time.perf_counter()
    if len(construction.parts) != 2:
        return Prediction(None, reason="only two-part tools are imagined")
    tool = imagine(construction, clouds, attachments, place=place, density=density)
    if tool.joint.like_poles:
        result = Prediction(False, {"like_poles": True}, "like poles repel: the joint cannot be made")
    elif task.predict is None:
        result = Prediction(None, reason=f"task {task.name!r} has no predictor")
    else:
        result = task.load_predict()(tool, fixture)
    return Prediction(result.works, result.margin, result.reason, round(time.perf_counter() - start, 3))


def predict_whole(
    task, fixture, part: str, cloud, *, density: float = DEFAULT_DENSITY
) -> tuple[Prediction, ImaginedTool]:
    """Predict whether ``part``, used whole as the tool (tool substitution), passes ``task``'s test on
    ``fixture``: imagined held by either side of where its perceived ``cloud`` (n, 3) [m] changes width
    (:func:`~toolmacgyver.predict.tool.imagine_whole`); the better way round (predicted to work, with
    margin first, then unknown, then to fail) and its imagined tool. A task without a predictor, or whose
    predictor imagines joined tools only, gives ``works=None``."""
    start = time.perf_counter()
    if task.predict is None:
        tool = imagine_whole(part, cloud, density=density)[0]
        result = Prediction(None, reason=f"task {task.name!r} has no predictor")
    else:
        predictor = task.load_predict()
        tried = [(predictor(tool, fixture), tool) for tool in imagine_whole(part, cloud, density=density)]
        result, tool = max(tried, key=lambda pair: _preference(pair[0]))
    seconds = round(time.perf_counter() - start, 3)
    return Prediction(result.works, result.margin, result.reason, seconds), tool


def _preference(prediction: Prediction) -> tuple[int, int]:
    """Predicted to work with margin, without, unknown, to fail (:attr:`Prediction.priority` among those)."""
    rank = {True: 2, None: 1, False: 0}[prediction.works]
    return rank, -prediction.priority
