"""Substitute or construct: a part imagined used whole as the tool (toolmacgyver.predict.predict_whole) and the
build's choice between it and the constructions (toolmacgyver.build.substitute)."""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest
from test_predict import _box_cloud, _dish_cloud, _on_table

from toolmacgyver.build.report import format_predictions
from toolmacgyver.build.substitute import WholeCandidate, base_score, choose
from toolmacgyver.planner import Weights, cut_at_change, split_at_change
from toolmacgyver.predict import Prediction, imagine_whole, predict_whole
from toolmacgyver.tasks import get_task
from toolmacgyver.tasks.hammer import NailSpec
from toolmacgyver.tasks.spatula import LettuceSpec
from toolmacgyver.tasks.spatula.predict import blade_thickness
from toolmacgyver.tasks.spoon import BowlSpec
from toolmacgyver.tasks.spoon.predict import grip_height

CUT_TOL = 0.01  # m: where the cut falls against the true junction (40 slices of the part's length)
AXIS_TOL = 0.01  # the principal axis of an asymmetric turner leans a little off its length
THICKNESS_TOL = 0.0015  # m: a blade's imagined thickness against its true one (the points' spacing)

LETTUCE = LettuceSpec(position=(0.0, 0.3))
BOWL = BowlSpec(position=(0.0, 0.3))


def _turner(blade_thickness=0.004):
    """A one-piece turner lying on the table: a blade 10 x 8 cm from x = 0 to 0.1 and a handle 18 x 2.4 x
    1.6 cm behind it (x < 0)."""
    blade = _box_cloud(*_on_table(0.05, 0.0, (0.05, 0.04, blade_thickness / 2)))
    handle = _box_cloud(*_on_table(-0.09, 0.0, (0.09, 0.012, 0.008)))
    return np.vstack([blade, handle])


def test_a_turner_is_cut_where_its_blade_meets_its_handle():
    point, axis = cut_at_change(_turner())
    assert abs(point[0]) < CUT_TOL and abs(abs(axis[0]) - 1.0) < AXIS_TOL
    first, second = split_at_change(_turner())
    assert {round(float(np.sign((p[:, 0] - point[0]).mean()))) for p in (first, second)} == {-1, 1}


def test_a_part_is_imagined_held_by_either_side_with_a_rigid_joint():
    cloud = _turner()
    tools = imagine_whole("E", cloud, density=600.0)
    assert len(tools) == 2
    for tool in tools:
        assert tool.joint.rigid and tool.joint.rating is None
        assert tool.parts == ("E:handle", "E:head")
        assert len(tool.seen["E:handle"]) + len(tool.seen["E:head"]) == len(cloud)
        # the joint's axis points from the handle to the head
        towards = tool.seen["E:head"].mean(axis=0) - tool.seen["E:handle"].mean(axis=0)
        assert towards @ tool.joint.axis > 0
    heads = [tool.seen["E:head"][:, 0].mean() for tool in tools]
    assert min(heads) < 0 < max(heads)  # one held by the handle, one by the blade


def test_a_one_piece_turner_is_predicted_to_lift_the_leaf_held_by_its_handle():
    prediction, tool = predict_whole(get_task("lift"), LETTUCE, "E", _turner())
    assert prediction.works is True and prediction.priority == 0, prediction.reason
    assert tool.seen[tool.head][:, 0].mean() > 0  # the blade is the head
    assert prediction.margin["ratio"] == 0.0 and "no joint" in prediction.reason


def test_the_blade_thickness_is_the_blade_s_not_a_handle_stub_s():
    """The cut falls within a slice of the junction, so the head can hold a few points of the handle's end;
    the blade's thickness is still its own (the median of its columns), not the stub's."""
    _, tool = predict_whole(get_task("lift"), LETTUCE, "E", _turner(0.004))
    stub = _box_cloud(*_on_table(-0.004, 0.0, (0.004, 0.012, 0.008)))
    tool = SimpleNamespace(**{**tool.__dict__})
    head = np.vstack([tool.seen[tool.head], stub])
    from toolmacgyver.predict.tool import columns

    tool.solids = {tool.head: columns(head)}
    assert blade_thickness(tool) == pytest.approx(0.004, abs=THICKNESS_TOL)
    assert float(np.ptp(head[:, 2])) > 0.015  # what the whole cloud's height would have said


def test_a_thick_part_is_not_predicted_to_slide_under_the_leaf():
    bar = _box_cloud(*_on_table(0.0, 0.0, (0.09, 0.012, 0.008)))
    prediction, _ = predict_whole(get_task("lift"), LETTUCE, "B", bar)
    assert prediction.works is False and "thick" in prediction.reason


def test_a_cup_without_a_handle_is_not_a_spoon():
    """A dish alone, held by one side of it: the other side is no cup (it is open where it was cut), and the
    hand would be at the bowl's rim as it dips, either way round."""
    dish = _dish_cloud(0.03, 0.02, 0.004)
    prediction, _ = predict_whole(get_task("scoop"), BOWL, "D", dish)
    assert prediction.works is False, prediction.reason
    assert prediction.margin["grip_above_rim"] < 0.0
    for tool in imagine_whole("D", dish):
        assert grip_height(tool) < BOWL.depth


def test_a_spoon_in_one_piece_holds_the_beans_but_is_not_said_to_work():
    """Its cup holds the beans and its grip stays above the rim, but the scoop test fills a cup that gives on
    its joint, not a rigid one (measured: at most 2 beans of 3), so nothing is said of it."""
    dish = _dish_cloud(0.03, 0.02, 0.004) + np.array([0.06, 0.0, 0.0])
    handle = _box_cloud(*_on_table(-0.07, 0.0, (0.1, 0.008, 0.006)))
    prediction, tool = predict_whole(get_task("scoop"), BOWL, "E", np.vstack([dish, handle]))
    assert prediction.works is None and "rigid" in prediction.reason, prediction.reason
    assert grip_height(tool) >= BOWL.depth and prediction.margin["beans"] >= BOWL.success_beans


def test_the_strike_does_not_imagine_a_part_used_whole():
    prediction, _ = predict_whole(get_task("strike"), NailSpec(position=(0.0, 0.25)), "E", _turner())
    assert prediction.works is None and "whole" in prediction.reason


# -- the build's choice ---------------------------------------------------------------------------------------

WEIGHTS = Weights()


def _candidate(part, works=True, ratio=0.0, score=math.nan):
    prediction = Prediction(works, {"load": 0.0, "ratio": ratio, "rigid": True}, "")
    return WholeCandidate(
        part, prediction, np.zeros((8, 3)), np.ones((8, 3)), (np.zeros(3), np.ones(3)), score
    )


class _Ranking(list):
    weights = WEIGHTS
    reference = ()


def _scores(monkeypatch, scores):
    from toolmacgyver.build import substitute

    monkeypatch.setattr(
        substitute,
        "scored",
        lambda c, ranking, seed: WholeCandidate(**{**c.__dict__, "score": scores[c.part]}),
    )


def _constructions(*bases):
    return _Ranking(
        SimpleNamespace(parts=("B", f"D{i}"), e_scale=0.0, e_shape=b, e_ratio=0.0, e_const=b + 1.0)
        for i, b in enumerate(bases)
    )


def _works(ratio=0.2):
    return Prediction(True, {"ratio": ratio}, "")


def test_a_substitute_that_matches_the_reference_better_than_every_working_construction_goes_first(
    monkeypatch,
):
    _scores(monkeypatch, {"E": 6.8, "D": 43.2})
    ranking = _constructions(12.6, 8.0)  # the second (8.0) is predicted to fail: it is not a rival
    predictions = {0: _works(), 1: Prediction(False, {"like_poles": True}, "")}
    best, scored = choose([_candidate("D"), _candidate("E")], ranking, predictions, seed=0)
    assert best is not None and best.part == "E" and best.score == 6.8
    assert {c.part for c in scored} == {"D", "E"}


def test_a_substitute_worse_than_a_working_construction_is_not_tried_first(monkeypatch):
    _scores(monkeypatch, {"D": 43.2})
    best, scored = choose([_candidate("D")], _constructions(12.6), {0: _works()}, seed=0)
    assert best is None and scored[0].score == 43.2


def test_only_parts_predicted_to_work_with_margin_are_scored(monkeypatch):
    _scores(monkeypatch, {})  # scoring any would fail
    candidates = [_candidate("A", works=False), _candidate("B", works=None), _candidate("C", ratio=0.9)]
    assert choose(candidates, _constructions(12.6), {0: _works()}, seed=0) == (None, [])


def test_with_no_construction_predicted_to_work_the_substitute_is_measured_against_all(monkeypatch):
    _scores(monkeypatch, {"E": 10.0})
    failing = {0: Prediction(False, {}, ""), 1: Prediction(False, {}, "")}
    best, _ = choose([_candidate("E")], _constructions(12.6, 9.0), failing, seed=0)
    assert best is None  # 10.0 is worse than the second construction's 9.0
    best, _ = choose([_candidate("E")], _constructions(12.6, 11.0), failing, seed=0)
    assert best is not None


def _capture(monkeypatch, components=(0, 1), score=7.0):
    """Stand in for rank_substitutes: record the sides it is given, answer with ``components`` matched."""
    from toolmacgyver.planner import substitution

    given = []

    def rank_substitutes(reference, candidates, *, weights, rng):
        given.extend(candidates.values())
        return [SimpleNamespace(score=score, components=components)]

    monkeypatch.setattr(substitution, "rank_substitutes", rank_substitutes)
    import toolmacgyver.planner as planner

    monkeypatch.setattr(planner, "rank_substitutes", rank_substitutes)
    return given


def _turner_candidate():
    _, tool = predict_whole(get_task("lift"), LETTUCE, "E", _turner())
    joint = tool.joint
    return WholeCandidate(
        "E", Prediction(True, {}), tool.seen[tool.handle], tool.seen[tool.head], (joint.point, joint.axis)
    )


def test_the_sides_are_scored_without_the_slice_either_side_of_the_cut(monkeypatch):
    from toolmacgyver.build.substitute import scored
    from toolmacgyver.planner.substitution import SPLIT_SLICES

    given = _capture(monkeypatch)
    candidate = _turner_candidate()
    result = scored(candidate, _Ranking(), seed=0)
    assert result.score == 7.0
    (handle, head), (point, axis) = given[0], candidate.cut
    length = float(np.ptp(np.vstack([candidate.handle, candidate.head]) @ axis))
    band = length / SPLIT_SLICES
    for side in (handle, head):
        assert np.abs((side - point) @ axis).min() >= band
    assert len(handle) + len(head) < len(candidate.handle) + len(candidate.head)


def test_a_part_that_matches_the_reference_only_held_by_its_other_side_is_no_substitute(monkeypatch):
    from toolmacgyver.build.substitute import scored

    _capture(monkeypatch, components=(1, 0))
    assert scored(_turner_candidate(), _Ranking(), seed=0).score == math.inf


def test_a_side_the_band_would_empty_is_fitted_whole(monkeypatch):
    from toolmacgyver.build.substitute import MIN_SIDE_POINTS, scored

    given = _capture(monkeypatch)
    candidate = _turner_candidate()
    point, axis = candidate.cut
    stub = candidate.head[np.argsort((candidate.head - point) @ axis)[: MIN_SIDE_POINTS // 2]]
    scored(WholeCandidate(**{**candidate.__dict__, "head": stub}), _Ranking(), seed=0)
    assert len(given[0][1]) == len(stub)


def test_the_base_score_is_e_const_without_its_attachment_term():
    c = SimpleNamespace(e_scale=0.1, e_shape=0.5, e_ratio=2.0)
    assert base_score(c, WEIGHTS) == pytest.approx(0.1 + 0.5 + 5 * 2.0)


def test_the_predictions_table_shows_a_part_used_whole():
    whole = _candidate("E", score=6.842)
    text = format_predictions([(None, whole, whole.prediction)])
    row = text.splitlines()[1].split()
    assert row[:5] == ["1", "whole", "E", "-", "6.8420"] and "no joint" in text
