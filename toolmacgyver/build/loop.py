"""The build-and-test loop: perceive and rank once, then try the constructions in rank order, each at its
places in order, until one works or the attempt budget is spent.

Planning is not an attempt: a place the planner finds it cannot build from where the parts lie is logged
(``physical: false``) and does not count against the budget. A construction whose grasp part cannot be held,
or picked up, is left after that place: the pick is the same whatever the place.

Unknown attachments: an attempt whose magnets engaged (or repelled, like poles) has found a magnet on each
part where it joined them. Later constructions with that part try it there first, with every face of the
other part (:func:`~toolmacgyver.build.places.places_to_try`), and a construction
whose joint was made and whose tool then failed its test is left: another place of the same parts would need
another magnet on each. Unless ``options.see_magnets`` is off, the robot first looks at the parts for their
magnets (:func:`~toolmacgyver.build.scene.look_for_magnets`): constructions whose parts all show one go
first, and where both parts show magnets only the pairs of those are tried.

With the prediction, a part on the table that is predicted to do the job as it is, and is the better tool, is
tried before any construction (tool substitution, :mod:`~toolmacgyver.build.substitute`).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from .attempt import Candidate, StageHook, plan_attempt, run_attempt
from .options import BuildOptions, check_robot_supported
from .outputs import AttemptLog, write_summary
from .places import by_prediction, by_seen_magnets, found_magnets, known_order, places_to_try, seen_magnets
from .records import Attempt, BuildReport
from .scene import initial_scene, look, look_for_magnets, make_build_env, rank_seen
from .substitute import choose, run_whole_attempt, whole_candidates


def run_build(
    scenario,
    options: BuildOptions = BuildOptions(),  # noqa: B008 (frozen: an immutable default)
    *,
    on_ranking: Callable[[Any], None] | None = None,
    on_attempt: Callable[[Attempt], None] | None = None,
    on_perception: Callable[[Any, Any], None] | None = None,
    on_attempt_start: Callable[[int, Any], None] | None = None,
    on_planning: Callable[[Attempt], None] | None = None,
    on_stage: StageHook | None = None,
    on_fit: Callable[[int, int, str], None] | None = None,
    on_prediction: Callable[[list], None] | None = None,
    on_magnets: Callable[[dict], None] | None = None,
    env=None,
) -> BuildReport:
    """Perceive, rank, then build and test constructions in rank order until one succeeds.

    Parameters
    ----------
    scenario : str, Path or Scenario
        A scenario name in ``tasks/``, a spec path, or a loaded spec.
    options : BuildOptions
    on_perception : callable, optional
        Called as ``on_perception(env, perception)`` once the parts are seen (env: the live environment).
    on_ranking, on_attempt : callable, optional
        Called with the ranking once it is known, and with each attempt as it ends (after it is logged).
    on_attempt_start : callable, optional
        Called as ``on_attempt_start(index, construction)`` before an attempt resets the scene.
    on_planning : callable, optional
        Called with each construction (place) the planner found it cannot build from where the parts lie
        (an :class:`Attempt` with ``physical=False``; it does not count against the budget).
    on_stage : callable, optional
        Called as ``on_stage(name, seconds, outcome)`` as each stage ends: ``"setup"``, ``"render"``,
        ``"segment"``, ``"fit"``, ``"rank"``, then ``"attempt K: pick"``, ``"attempt K: attach"`` and the
        test's name per attempt, with its wall time [s] and ``"ok"`` or the reason it failed.
    on_fit : callable, optional
        Called as ``on_fit(done, total, what)`` as each superquadric is fitted (:func:`toolmacgyver.planner.rank`).
    on_prediction : callable, optional
        With ``options.predict``: called once with ``[(rank index, construction, Prediction)]`` before the
        first attempt.
    on_magnets : callable, optional
        Called once with the magnets seen (part -> [SeenMagnet]) when the build looks for them (unknown ones).
    env : ToolConstructionEnv, optional
        An environment made with the MINK_ARM_IK controller for ``options.robot`` (made here when None).

    Raises
    ------
    NotSupportedError
        A construction of more than two parts (:func:`toolmacgyver.build.attempt.check_buildable`), before
        the arm moves for it; a robot the scenario's task does not work with (its ``unsupported_robots``).
    """
    from ..scenario import Scenario, load_scenario

    spec = scenario if isinstance(scenario, Scenario) else load_scenario(scenario)
    from ..control.workspace import check_reach

    check_reach(spec, options.robot)  # a part beyond the arm: say so before minutes of setup
    check_robot_supported(spec, options.robot)
    hooks = _Hooks(
        on_ranking,
        on_attempt,
        on_perception,
        on_attempt_start,
        on_planning,
        on_stage,
        on_fit,
        on_prediction,
        on_magnets,
    )
    run = _Run(spec, options, hooks)
    owns_env = env is None
    env = env if env is not None else make_build_env(spec, options)
    try:
        return run.perceive_rank_and_build(env)
    except KeyboardInterrupt:  # Ctrl-C, or SIGTERM through the CLI: keep what finished, then stop
        run.report(interrupted=True)
        raise
    finally:
        if owns_env:
            env.close()


@dataclass(frozen=True)
class _Hooks:
    """The callbacks of :func:`run_build`."""

    on_ranking: Callable[[Any], None] | None = None
    on_attempt: Callable[[Attempt], None] | None = None
    on_perception: Callable[[Any, Any], None] | None = None
    on_attempt_start: Callable[[int, Any], None] | None = None
    on_planning: Callable[[Attempt], None] | None = None
    on_stage: StageHook | None = None
    on_fit: Callable[[int, int, str], None] | None = None
    on_prediction: Callable[[list], None] | None = None
    on_magnets: Callable[[dict], None] | None = None


class _Run:
    """One run of the loop: its stage timings, what it saw and ranked, its attempts and planning refusals so
    far, and its log."""

    def __init__(self, spec, options: BuildOptions, hooks: _Hooks):
        self.spec, self.options, self.hooks = spec, options, hooks
        self.timings: dict[str, float] = {}
        self.start = self.clock = time.perf_counter()
        self.log = AttemptLog(options.out_dir)
        self.ranking = self.seen = None
        self.attempts: list[Attempt] = []
        self.planning: list[Attempt] = []
        #: Unknown attachments: part -> [(point, axis)] of the magnets found (engaged or repelled) so far.
        self.found: dict[str, list[tuple[np.ndarray, np.ndarray]]] = {}
        #: Unknown attachments with ``options.see_magnets``: part -> [SeenMagnet] the cameras saw, and the same
        #: as part -> [(point, axis)] with the axes snapped to the parts' faces (None: the build did not look).
        self.seen_magnets: dict[str, list] | None = None
        self.magnets: dict[str, list[tuple[np.ndarray, np.ndarray]]] | None = None
        #: With ``options.predict``: rank index -> the construction's Prediction, before anything is built,
        #: and the rank indices in the order the build tries them.
        self.predictions: dict[int, Any] = {}
        self.predicted_order: list[int] = []
        #: With ``options.predict``: every part imagined used whole (those predicted to work with margin, and
        #: scored, first), and the one tried before the constructions (``"order"`` only; None when none is).
        self.wholes: list = []
        self.substitute = None
        #: The part the choice puts first (also with ``"log"``, which does not try it), or None.
        self.first_whole: str | None = None

    def lap(self, stage: str, *, parts: tuple[tuple[str, float], ...] = ()) -> None:
        """Time ``stage`` since the last lap, and report it (but the whole loop's) as its ``parts``, each
        (name, seconds), and the rest under the stage's own name when ``parts`` are given."""
        now = time.perf_counter()
        self.timings[stage] = round(now - self.clock, 3)
        self.clock = now
        if self.hooks.on_stage is None or stage == "build_and_test":
            return
        if not parts:
            self.hooks.on_stage(stage, self.timings[stage], "ok")
            return
        named = sum(seconds for _, seconds in parts)
        for name, seconds in parts[:-1]:
            self.hooks.on_stage(name, seconds, "ok")
        last, seconds = parts[-1]
        self.hooks.on_stage(last, seconds + max(self.timings[stage] - named, 0.0), "ok")

    def report(self, *, interrupted: bool = False) -> BuildReport:
        """The report of what has finished, written to ``summary.json``."""
        self.timings["total"] = round(time.perf_counter() - self.start, 3)
        done = BuildReport(
            self.spec.name,
            self.options.robot,
            self.options.attachments,
            self.options.seed,
            self.ranking,
            self.seen,
            self.attempts,
            self.log.path,
            self.log.summary_path,
            self.timings,
            self.planning,
            interrupted,
            self.prediction_rows(),
            [{**c.to_dict(), "first": c.part == self.first_whole} for c in self.wholes],
            None
            if self.seen_magnets is None
            else {part: [m.to_dict() for m in seen] for part, seen in self.seen_magnets.items()},
        )
        write_summary(done)
        return done

    def perceive_rank_and_build(self, env) -> BuildReport:
        options, hooks = self.options, self.hooks
        initial_scene(env, options.seed)
        self.lap("setup")
        rng = np.random.default_rng(options.seed)
        self.seen = look(env, rng=rng)
        # the cameras' pictures, then segmenting and naming the parts (the rest of the stage)
        self.lap("perceive", parts=(("render", self.seen.seconds["capture"]), ("segment", 0.0)))
        if hooks.on_perception is not None:
            hooks.on_perception(env, self.seen)
        self.ranking = rank_seen(self.spec, env, self.seen, options.attachments, rng=rng, on_fit=hooks.on_fit)
        # reference_components' sampling and the SQ fits, then Algorithms 1 and 2
        fits = getattr(self.ranking, "timings", {}).get("prepare", 0.0)
        self.lap("rank", parts=(("fit", fits), ("rank", 0.0)))
        if hooks.on_ranking is not None:
            hooks.on_ranking(self.ranking)
        if options.attachments == "unknown" and options.see_magnets:
            self.seen_magnets = look_for_magnets(env, self.seen)
            self.magnets = seen_magnets(self.seen.clouds, self.seen_magnets)
            self.lap("inspect")
            if hooks.on_magnets is not None:
                hooks.on_magnets(self.seen_magnets)
        limit = options.attempt_budget(self.spec.build.max_attempts)
        with self.log:
            ordered = self.order(env)
            if self.substitute is not None:
                self.try_whole(env, self.substitute)
                if self.attempts and self.attempts[-1].success:
                    ordered = []
            for rank_index, construction in ordered:
                if len(self.attempts) >= limit:
                    break
                if not math.isfinite(construction.e_const):
                    continue  # a part without magnets (e_att = inf): nothing to attach
                self.try_places(env, rank_index, construction, limit=limit)
                if self.attempts and self.attempts[-1].success:
                    break
        self.lap("build_and_test")
        return self.report()

    def order(self, env) -> list:
        """``(rank index, construction)`` in the order to try them: the ranking's; with known attachments,
        configurations of one construction that tie are tried the least turn of the handle first
        (:func:`~toolmacgyver.build.places.break_ties`). With ``options.predict == "order"``, those predicted
        to work come first (with margin), then the rest, and last those whose magnets repel (like poles), each
        in that order (:attr:`toolmacgyver.predict.Prediction.priority`); with ``"log"`` they are predicted
        and the order kept."""
        if self.options.attachments != "known":
            ordered = list(enumerate(self.ranking))
            return ordered if self.magnets is None else by_seen_magnets(ordered, self.magnets)
        if self.options.predict != "off":
            self.predict()
        ordered = known_order(env, self.seen, self.ranking)
        if self.options.predict == "order":
            ordered = by_prediction(ordered, self.predictions)
        if self.options.predict != "off":
            self.predicted_order = [i for i, c in ordered if i in self.predictions]
            if self.hooks.on_prediction is not None:
                first = (
                    [] if self.substitute is None else [(None, self.substitute, self.substitute.prediction)]
                )
                self.hooks.on_prediction(
                    first + [(i, self.ranking[i], self.predictions[i]) for i in self.predicted_order]
                )
        return ordered

    def predict(self) -> None:
        """Predict every construction with magnets on both parts from what was perceived and the magnets
        the ranking was told (:func:`toolmacgyver.predict.predict`)."""
        from ..predict import predict
        from ..tasks import get_task

        task, told = get_task(self.spec.task), self.ranking.attachments
        for index, construction in enumerate(self.ranking):
            if math.isfinite(construction.e_const):
                self.predictions[index] = predict(
                    task,
                    self.spec.fixture,
                    construction,
                    self.seen.clouds,
                    told,
                    density=self.options.density,
                )
        # substitute or construct: every part imagined used whole
        wholes = whole_candidates(task, self.spec.fixture, self.seen.clouds, density=self.options.density)
        best, scored = choose(wholes, self.ranking, self.predictions, seed=self.options.seed)
        self.wholes = scored + [c for c in wholes if c.part not in {s.part for s in scored}]
        self.first_whole = None if best is None else best.part
        if self.options.predict == "order":
            self.substitute = best
        self.lap("predict")

    def prediction_rows(self) -> list[dict[str, Any]]:
        """The predictions as records, in the order the build tries them: ``rank`` (1-based; None for a part
        used whole, marked ``substitute``), ``parts``, ``magnets`` and the prediction."""
        rows = []
        if self.substitute is not None:
            rows.append(
                {"rank": None, "parts": [self.substitute.part], "magnets": [], "substitute": True}
                | self.substitute.to_dict()
            )
        for index in self.predicted_order:
            construction, prediction = self.ranking[index], self.predictions[index]
            rows.append(
                {
                    "rank": index + 1,
                    "parts": list(construction.parts),
                    "magnets": [list(j.attachments) for j in construction.plans[0].joints],
                    **prediction.to_dict(),
                }
            )
        return rows

    def try_whole(self, env, candidate) -> None:
        """Try ``candidate`` (a :class:`~toolmacgyver.build.substitute.WholeCandidate`): the part used whole."""
        hooks = self.hooks
        if hooks.on_attempt_start is not None:
            hooks.on_attempt_start(len(self.attempts), candidate)
        attempt = run_whole_attempt(
            env,
            self.spec,
            candidate,
            seed=self.options.seed,
            index=len(self.attempts),
            on_stage=hooks.on_stage,
        )
        self.log.append(attempt)
        if not attempt.physical:  # no grasp of its handle side: a planning result, the budget untouched
            self.planning.append(attempt)
            if hooks.on_planning is not None:
                hooks.on_planning(attempt)
            return
        self.attempts.append(attempt)
        if hooks.on_attempt is not None:
            hooks.on_attempt(attempt)

    def _both_seen(self, construction) -> bool:
        """Whether every part of ``construction`` shows a magnet (unknown attachments, looked for)."""
        return self.magnets is not None and all(self.magnets.get(part) for part in construction.parts)

    def try_places(self, env, rank_index: int, construction, *, limit: int) -> None:
        """Try ``construction`` at its places in order: plan each, build what can be built, until one works,
        its pick fails, its grasp part cannot be held, or the budget is spent."""
        from ..control.motions import Status

        hooks, seed = self.hooks, self.options.seed
        to_try = places_to_try(self.seen, construction, self.options.attachments, self.found, self.magnets)
        for plan_index, place in enumerate(to_try):
            if len(self.attempts) >= limit:
                break
            candidate = Candidate(construction, rank_index, plan_index, place)
            grasp, refusal = plan_attempt(env, candidate, seed=seed, index=len(self.attempts))
            predicted = self.predictions.get(rank_index)
            if refusal is not None:
                refusal.prediction = None if predicted is None else predicted.to_dict()
                self.planning.append(refusal)
                self.log.append(refusal)
                if hooks.on_planning is not None:
                    hooks.on_planning(refusal)
                if refusal.status is Status.GRASP_FAILED:
                    break  # the part cannot be held: no place of this construction can be built
                continue
            if hooks.on_attempt_start is not None:
                hooks.on_attempt_start(len(self.attempts), construction)
            attempt = run_attempt(
                env,
                self.spec,
                candidate,
                seed=seed,
                index=len(self.attempts),
                grasp=grasp,
                on_stage=hooks.on_stage,
            )
            attempt.prediction = None if predicted is None else predicted.to_dict()
            self.log.append(attempt)
            self.attempts.append(attempt)
            if hooks.on_attempt is not None:
                hooks.on_attempt(attempt)
            if attempt.success or attempt.stage == "pick":
                break  # a pick does not depend on the place: the other places would fail the same way
            joined = attempt.stage not in ("attach", "plan")  # the magnets engaged; the tool failed its test
            if joined or attempt.status is Status.REFUSED:
                for part, point, axis in found_magnets(place):
                    self.found.setdefault(part, []).append((point, axis))
            if joined and self.options.attachments == "unknown" and not self._both_seen(construction):
                # The joint these parts' magnets make was built and failed the task for the tool's own
                # reason; another place of the same parts would need another magnet on each of them. (Where
                # both show magnets, the places are the pairs of those: each is another joint to try.)
                break
