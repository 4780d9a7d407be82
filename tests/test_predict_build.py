"""The prediction in the build: it reorders only with confidence, logs beside the outcome, and never reads
what the camera cannot see (end-to-end, the real simulator)."""

from __future__ import annotations

import json

import numpy as np
import pytest

from toolmacgyver.build import BuildOptions, run_build
from toolmacgyver.scenario import load_scenario

pytestmark = pytest.mark.slow


def test_logged_predictions_keep_the_ranking_order_and_stand_beside_each_outcome(tmp_path, monkeypatch):
    """``predict="log"``: the spatula is tried in the ranking's order (B + D at both of D's magnets, then
    C + D), and each attempt carries what was predicted of it: like poles for B + D. The perception, ranking
    and predictions are real; the attempts are stood in for (the real ones are the sweeps'), each failing
    but C + D's."""
    from toolmacgyver.build import loop
    from toolmacgyver.build.records import Attempt

    def attempt(env, spec, candidate, *, seed, index, grasp, on_stage=None):
        c = candidate.construction
        won = tuple(c.parts) == ("C", "D")
        return Attempt.of(c, candidate.rank, candidate.plan, index, success=won, reason="ok" if won else "-")

    monkeypatch.setattr(loop, "run_attempt", attempt)
    monkeypatch.setattr(loop, "plan_attempt", lambda *args, **kwargs: (None, None))
    report = run_build("spatula", BuildOptions(seed=0, predict="log", out_dir=tmp_path))
    # the ranking's order (its two tied B + D configurations the least turn of the handle first)
    assert sorted(a.rank for a in report.attempts[:2]) == [0, 1] and report.attempts[2].rank > 1
    assert [a.construction for a in report.attempts] == [("B", "D"), ("B", "D"), ("C", "D")]
    assert [a.prediction["works"] for a in report.attempts] == [False, False, True]
    assert all("like poles" in a.prediction["reason"] for a in report.attempts[:2])


def test_the_spatula_with_prediction_builds_c_d_first_and_logs_why(tmp_path):
    """The ranking puts B + D first (its magnets' like poles refuse); told the polarities, the prediction
    moves C + D, predicted to lift the leaf with margin, ahead: one physical attempt."""
    from toolmacgyver.viz import Recorder
    from toolmacgyver.viz.readback import read_recording

    with Recorder(tmp_path / "run.rrd", contact_sheet=False) as recorder:
        report = run_build(
            "spatula", BuildOptions(seed=0, predict=True, out_dir=tmp_path), **recorder.callbacks()
        )
    assert report.ranking[0].parts == ("B", "D")  # the paper's ranking is unchanged
    assert report.attempts[0].construction == ("C", "D") and report.attempts[0].success
    # the plate D alone is predicted to slide under the leaf but is no turner (substitution): not tried
    from toolmacgyver.build.substitute import base_score

    plate = next(w for w in report.wholes if w["part"] == "D")
    bar = min(base_score(c, report.ranking.weights) for c in report.ranking if c.parts == ("C", "D"))
    assert plate["works"] is True and plate["score"] > bar and not plate["first"]
    assert len(report.attempts) == 1
    assert report.attempts[0].prediction["works"] is True
    assert report.attempts[0].prediction["margin"]["ratio"] < 1.0
    refused = [p for p in report.predictions if p["parts"] == ["B", "D"]]
    assert refused and all(p["margin"] == {"like_poles": True} for p in refused)
    logged = [json.loads(line) for line in report.log_path.read_text().splitlines()]
    assert logged[0]["prediction"] == report.attempts[0].prediction
    assert json.loads(report.summary_path.read_text())["predictions"] == report.predictions
    contents = read_recording(tmp_path / "run.rrd")
    table = contents.texts["/ranking/predicted"][0]
    assert "like poles" in table and "C + D" in table
    assert any("predicted: works" in text for text in contents.texts["/attempts/detail"])


def test_the_prediction_does_not_change_with_what_the_camera_cannot_see():
    """Change head C's true mass and its distribution (3x heavier, centre of mass 1 cm off) in the main
    simulation: the cameras see the same scene and the prediction of B + C is the same to the last digit.
    """
    from toolmacgyver.build.scene import initial_scene, known_attachments, look, make_build_env, rank_seen
    from toolmacgyver.predict import predict
    from toolmacgyver.tasks import get_task

    spec = load_scenario("hammer")
    env = make_build_env(spec, BuildOptions())
    try:
        initial_scene(env, 0)
        seen = look(env, rng=np.random.default_rng(0))
        ranking = rank_seen(spec, env, seen, "known", rng=np.random.default_rng(0))
        b_c = next(c for c in ranking if c.parts == ("B", "C"))
        told = known_attachments(env)
        task = get_task(spec.task)
        before = predict(task, spec.fixture, b_c, seen.clouds, told)

        body = env.mj_model.body(env.part_body_ids["C"])
        mass, centre = float(body.mass[0]), body.ipos.copy()
        env.mj_model.body_mass[body.id] = 3.0 * mass
        env.mj_model.body_ipos[body.id] = centre + np.array([0.01, 0.0, 0.0])
        again = look(env, rng=np.random.default_rng(0))
        after = predict(task, spec.fixture, b_c, again.clouds, known_attachments(env))
        assert env.mj_model.body_mass[body.id] == pytest.approx(3.0 * mass)  # the truth did change
    finally:
        env.close()
    assert all(np.array_equal(seen.clouds[p], again.clouds[p]) for p in seen.clouds)
    assert after.works == before.works and after.margin == before.margin
