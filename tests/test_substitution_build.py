"""Substitute or construct in the build (end-to-end, the real simulator): in the substitution scenario the
one-piece turner is used at the first attempt; the test holds it by its handle and works with its blade."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from toolmacgyver._json import jsonable
from toolmacgyver.build import BuildOptions, run_build
from toolmacgyver.build.substitute import base_score

pytestmark = pytest.mark.slow

SCENARIO = Path(__file__).resolve().parents[1] / "examples" / "scenarios" / "spatula_substitute.toml"
#: [m] the head's vertices may lie this far on the handle's side of the cut (the slice's rounding)
CUT_TOL = 1e-6


def test_the_one_piece_turner_is_used_at_the_first_attempt(tmp_path):
    report = run_build(SCENARIO, BuildOptions(seed=0, predict=True, out_dir=tmp_path))
    first = report.attempts[0]
    assert first.construction == ("E",) and first.rank == -1, first
    assert first.success and len(report.attempts) == 1
    assert first.attachment["whole"] == "E" and first.prediction["works"] is True
    # it matches the reference better than the construction the prediction would have built
    working = [i for i, c in enumerate(report.ranking) if c.parts == ("C", "D")]
    bar = min(base_score(report.ranking[i], report.ranking.weights) for i in working)
    wholes = {w["part"]: w for w in report.wholes}
    assert wholes["E"]["score"] < bar
    # the plate D alone is predicted to slide under the leaf, but it is no turner (it matches the reference
    # at all only held by its other side): not tried
    assert wholes["D"]["works"] is True and wholes["D"]["score"] > bar and not wholes["D"]["first"]
    assert wholes["E"]["first"]
    assert report.predictions[0]["substitute"] and report.predictions[0]["parts"] == ["E"]
    summary = json.loads(report.summary_path.read_text())
    assert summary["attempts"][0]["construction"] == ["E"] and summary["wholes"] == jsonable(report.wholes)


@pytest.mark.long  # a perception and a ranking: make test-long
def test_without_the_prediction_the_paper_s_construction_is_built():
    """The ranking alone knows nothing of substitutes: the build tries constructions (B + D first)."""
    from toolmacgyver.build import loop
    from toolmacgyver.build.records import Attempt

    tried = []

    def attempt(env, spec, candidate, *, seed, index, grasp, on_stage=None):
        tried.append(candidate.construction.parts)
        return Attempt.of(candidate.construction, candidate.rank, candidate.plan, index, success=True)

    import tempfile

    with tempfile.TemporaryDirectory() as out, pytest.MonkeyPatch.context() as patch:
        patch.setattr(loop, "run_attempt", attempt)
        patch.setattr(loop, "plan_attempt", lambda *args, **kwargs: (None, None))
        report = run_build(SCENARIO, BuildOptions(seed=0, out_dir=Path(out)))
    assert tried == [("B", "D")] and report.wholes == []


def test_the_held_part_s_head_is_its_side_of_the_cut():
    from toolmacgyver.build.scene import make_build_env, reset_scene
    from toolmacgyver.control import Pose, WholeTool
    from toolmacgyver.control._tool import head_vertices
    from toolmacgyver.scenario import load_scenario

    spec = load_scenario(SCENARIO)
    env = make_build_env(spec, BuildOptions(seed=0))
    try:
        reset_scene(env, 0)
        env.whole_tool = WholeTool("E", np.array([-0.05, 0.0, 0.0]), np.array([1.0, 0.0, 0.0]))
        pose = Pose(*env.part_pose("E"))
        local = (head_vertices(env, "E") - pose.position) @ pose.rotation
        assert local[:, 0].min() >= -0.05 - CUT_TOL
        assert local[:, 0].max() == pytest.approx(0.05)  # the blade's nose
        assert np.ptp(local[:, 2]) == pytest.approx(0.004)  # the blade alone: 4 mm thick
        env.reset()
        assert env.whole_tool is None  # every reset clears it
    finally:
        env.close()


def _stand_ins(monkeypatch, whole_outcome):
    """The attempts stood in for (the real ones are the sweeps'): a part used whole ends as ``whole_outcome``
    says ("fails", or "plan": no grasp of its handle side); every construction works."""
    from toolmacgyver.build import loop
    from toolmacgyver.build.records import Attempt

    def construction(env, spec, candidate, *, seed, index, grasp, on_stage=None):
        return Attempt.of(
            candidate.construction, candidate.rank, candidate.plan, index, success=True, reason="ok"
        )

    def whole(env, spec, candidate, *, seed, index, on_stage=None):
        planned = whole_outcome == "plan"
        return Attempt.of(
            candidate, -1, 0, index, reason="-", stage="plan" if planned else "lift", physical=not planned
        )

    monkeypatch.setattr(loop, "run_attempt", construction)
    monkeypatch.setattr(loop, "plan_attempt", lambda *args, **kwargs: (None, None))
    monkeypatch.setattr(loop, "run_whole_attempt", whole)


@pytest.mark.long  # two perceptions and rankings (20 s each): make test-long
@pytest.mark.parametrize("whole_outcome", ["fails", "plan"])
def test_after_a_substitute_that_fails_the_constructions_follow_and_logging_never_tries_it(
    tmp_path, monkeypatch, whole_outcome
):
    """A substitute that fails is a physical attempt and the predicted order follows (C + D); one the arm
    cannot take is a planning result that costs no attempt; with ``predict="log"`` it is never tried, only
    marked as the one the choice puts first."""
    from toolmacgyver.build.scene import make_build_env
    from toolmacgyver.scenario import load_scenario

    _stand_ins(monkeypatch, whole_outcome)
    spec = load_scenario(SCENARIO)
    env = make_build_env(spec, BuildOptions(seed=0))
    try:
        ordered = run_build(spec, BuildOptions(seed=0, predict=True, out_dir=tmp_path / "order"), env=env)
        logged = run_build(spec, BuildOptions(seed=0, predict="log", out_dir=tmp_path / "log"), env=env)
    finally:
        env.close()
    built = [a.construction for a in ordered.attempts]
    if whole_outcome == "fails":
        assert built == [("E",), ("C", "D")]
    else:
        assert built == [("C", "D")] and [p.construction for p in ordered.planning] == [("E",)]
    assert [a.construction for a in logged.attempts] == [("B", "D")]  # the ranking's order
    assert next(w for w in logged.wholes if w["part"] == "E")["first"]
