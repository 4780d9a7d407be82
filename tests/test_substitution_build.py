"""Substitute or construct in the build (end-to-end, the real simulator): in the substitution scenario the
one-piece turner is used at the first attempt; the test holds it by its handle and works with its blade."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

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
    # the plate D alone is predicted to slide under the leaf, but it is no turner: not tried
    assert wholes["D"]["works"] is True and wholes["D"]["score"] > bar
    assert report.predictions[0]["substitute"] and report.predictions[0]["parts"] == ["E"]
    summary = json.loads(report.summary_path.read_text())
    assert summary["attempts"][0]["construction"] == ["E"] and summary["wholes"] == report.wholes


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
