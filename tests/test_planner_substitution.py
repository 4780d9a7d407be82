"""Tool substitution O_S^eq: whole candidate tools ranked by component-wise SQ similarity."""

import math

import numpy as np
import pytest

from toolmacgyver.errors import InputError
from toolmacgyver.planner import Weights, rank_substitutes
from toolmacgyver.superquadric import Superquadric

BOX = (0.2, 0.2)


def _sq(scales, exponents=BOX, translation=(0.0, 0.0, 0.0)):
    return Superquadric.from_params(scales, exponents, translation=translation)


HAMMER = [_sq([0.012, 0.014, 0.115]), _sq([0.05, 0.015, 0.02], translation=(0, 0, 0.135))]


def test_the_closest_tool_ranks_first_and_a_tool_with_too_few_components_last():
    candidates = {
        "mallet": [_sq([0.015, 0.015, 0.12]), _sq([0.04, 0.04, 0.06], (1.0, 1.0))],
        # Listed head first: the matching finds the handle anyway.
        "hammer2": [_sq([0.05, 0.016, 0.02]), _sq([0.012, 0.014, 0.11])],
        "stick": [_sq([0.01, 0.01, 0.2])],
    }
    ranking = rank_substitutes(HAMMER, candidates)
    assert [s.name for s in ranking] == ["hammer2", "mallet", "stick"]
    assert ranking[0].components == (1, 0)
    assert ranking[0].score < ranking[1].score
    assert ranking[-1].score == math.inf and ranking[-1].components == ()
    data = ranking.to_dict()
    assert data["substitutes"][-1]["score"] == "inf" and data["substitutes"][0]["rank"] == 1


def test_substitution_score_is_the_weighted_sum_of_the_terms():
    ranking = rank_substitutes(
        HAMMER,
        {"t": [_sq([0.02, 0.02, 0.1]), _sq([0.03, 0.02, 0.02])]},
        weights=Weights(shape=2.0, scale=3.0, ratio=0.5),
    )
    s = ranking[0]
    assert s.score == pytest.approx(2.0 * s.e_shape + 3.0 * s.e_scale + 0.5 * s.e_ratio)


def test_substitution_bad_input():
    with pytest.raises(InputError, match="non-empty mapping"):
        rank_substitutes(HAMMER, {})
    with pytest.raises(InputError, match="candidate tool 'x' must be a non-empty list"):
        rank_substitutes(HAMMER, {"x": []})
    with pytest.raises(InputError, match="reference has no components"):
        rank_substitutes([], {"x": [HAMMER[0]]})


HEAD_PURITY = 0.95  # of the head's points on its own side of the cut
HANDLE_PURITY = 0.85  # of the handle's: the library hammer's handle runs into the head (7% of it)


def test_a_whole_hammer_is_cut_where_its_handle_meets_its_head():
    from toolmacgyver.planner import split_at_change
    from toolmacgyver.tools import make_tool

    tool = make_tool("hammer")
    rng = np.random.default_rng(3)
    handle, head = (tool.component_points(i, 1500, rng) for i in range(2))
    first, _ = split_at_change(np.vstack([handle, head]))
    in_first = {tuple(p) for p in np.round(first, 9)}
    handle_side = np.mean([tuple(p) in in_first for p in np.round(handle, 9)])
    head_side = np.mean([tuple(p) in in_first for p in np.round(head, 9)])
    assert max(handle_side, 1 - handle_side) >= HANDLE_PURITY
    assert max(head_side, 1 - head_side) >= HEAD_PURITY and (handle_side > 0.5) != (head_side > 0.5)


def test_a_bar_of_even_width_is_cut_no_nearer_an_end_than_the_margin():
    from toolmacgyver.planner import split_at_change
    from toolmacgyver.planner.substitution import SPLIT_MARGIN, SPLIT_SLICES

    rng = np.random.default_rng(0)
    bar = rng.uniform(-1.0, 1.0, (3000, 3)) * [0.1, 0.01, 0.01]
    first, second = split_at_change(bar)
    assert len(first) + len(second) == len(bar)
    # never closer to an end than the margin allows (less a slice's worth of sampling noise)
    assert min(len(first), len(second)) >= (SPLIT_MARGIN - 1.0 / SPLIT_SLICES) * len(bar)
    assert max(len(first), len(second)) < len(bar)


def test_split_refuses_too_few_points():
    from toolmacgyver.planner import split_at_change

    with pytest.raises(InputError, match="n >= 8"):
        split_at_change(np.zeros((5, 3)))
