"""Algorithm 1 scoring, permutations and exact top-k pruning, on given error tables (no fitting)."""

import itertools
import math

import numpy as np
import pytest

from toolmacgyver.errors import InputError
from toolmacgyver.planner import (
    ErrorTables,
    Weights,
    best_assignments,
    evaluate,
    permutations,
    relative_scale,
)
from toolmacgyver.planner.topk import assignments_within

SCORE_TOL = 1e-9


def _random_tables(rng: np.random.Generator, m: int, n: int) -> tuple[ErrorTables, np.ndarray, np.ndarray]:
    ref_scales = rng.uniform(0.005, 0.2, size=(m, 3))
    part_scales = rng.uniform(0.005, 0.2, size=(n, 3))
    shape = rng.uniform(0.0, 2.0, size=(m, n))
    scale = rng.uniform(0.0, 0.3, size=(m, n))
    return ErrorTables.build(shape, scale, ref_scales, part_scales), ref_scales, part_scales


def _algorithm_1(tables_inputs, weights: Weights, row) -> float:
    """Algorithm 1 lines 3-12 written out literally, as a reference for the vectorised code."""
    shape, scale, ref_scales, part_scales = tables_inputs
    e_shape = e_scale = e_ratio = 0.0
    m = len(row)
    for j in range(m):
        e_shape += shape[j, row[j]]
        e_scale += scale[j, row[j]]
        for k in range(m):
            if k != j:
                rel_r = np.log(np.sort(ref_scales[j])) - np.log(np.sort(ref_scales[k]))
                rel_t = np.log(np.sort(part_scales[row[j]])) - np.log(np.sort(part_scales[row[k]]))
                e_ratio += np.abs(rel_r - rel_t).sum()
    return weights.scale * e_scale + weights.shape * e_shape + weights.ratio * e_ratio


def test_permutations_match_itertools_in_lexicographic_order():
    for n, m in [(4, 2), (5, 3), (6, 1), (3, 3), (4, 0)]:
        expected = np.array(list(itertools.permutations(range(n), m)), dtype=int).reshape(math.perm(n, m), m)
        np.testing.assert_array_equal(permutations(n, m), expected)
    assert len(permutations(30, 3)) == 24_360


def test_permutations_reject_m_greater_than_n():
    with pytest.raises(InputError, match="0 <= m <= n"):
        permutations(2, 3)


def test_relative_scale_is_antisymmetric_and_ignores_axis_order():
    a, b = np.array([0.01, 0.3, 0.02]), np.array([0.05, 0.02, 0.04])
    np.testing.assert_allclose(relative_scale(a, b), -relative_scale(b, a))
    np.testing.assert_allclose(relative_scale(a[[2, 0, 1]], b[[1, 2, 0]]), relative_scale(a, b))
    # A handle 3x longer than the head: log 3 in the largest-extent entry.
    assert relative_scale([0.01, 0.01, 0.15], [0.01, 0.01, 0.05])[2] == pytest.approx(math.log(3.0))


def test_vectorised_scores_equal_the_literal_algorithm():
    rng = np.random.default_rng(7)
    m, n = 3, 6
    ref_scales = rng.uniform(0.005, 0.2, size=(m, 3))
    part_scales = rng.uniform(0.005, 0.2, size=(n, 3))
    shape, scale = rng.uniform(0, 2, size=(m, n)), rng.uniform(0, 0.3, size=(m, n))
    tables = ErrorTables.build(shape, scale, ref_scales, part_scales)
    weights = Weights()
    rows = permutations(n, m)
    base = evaluate(tables, rows).base(weights)
    expected = [_algorithm_1((shape, scale, ref_scales, part_scales), weights, row) for row in rows]
    np.testing.assert_allclose(base, expected, rtol=SCORE_TOL)


@pytest.mark.parametrize(("m", "n", "k"), [(2, 9, 5), (3, 8, 7), (4, 7, 10), (3, 9, 1)])
def test_branch_and_bound_top_k_equals_brute_force(m, n, k):
    rng = np.random.default_rng(11 + m * n)
    tables, _, _ = _random_tables(rng, m, n)
    weights = Weights(shape=1.0, scale=2.0, ratio=5.0)
    name_rank = rng.permutation(n)
    everything = best_assignments(tables, weights, None, name_rank=name_rank)
    pruned = best_assignments(tables, weights, k, name_rank=name_rank, enumerate_limit=1)
    np.testing.assert_array_equal(pruned, everything[:k])


def test_top_k_keeps_ties_in_name_order():
    # Two identical parts (1 and 2): their assignments tie; the one with the smaller name rank comes first.
    shape = np.array([[0.5, 0.1, 0.1, 0.9], [0.3, 0.2, 0.2, 0.0]])
    scale = np.zeros((2, 4))
    scales = np.array([[0.01, 0.02, 0.1], [0.02, 0.02, 0.03], [0.02, 0.02, 0.03], [0.05, 0.05, 0.05]])
    tables = ErrorTables.build(shape, scale, scales[:2], scales)
    for name_rank in (np.array([0, 1, 2, 3]), np.array([0, 2, 1, 3])):
        rows = best_assignments(tables, Weights(), 12, name_rank=name_rank, enumerate_limit=1)
        ties = [tuple(r) for r in rows if r[0] in (1, 2) and r[1] == 3]
        first = 1 if name_rank[1] < name_rank[2] else 2
        assert ties[0] == (first, 3)


def test_assignments_within_threshold_is_exact():
    rng = np.random.default_rng(3)
    tables, _, _ = _random_tables(rng, 3, 8)
    weights = Weights()
    rows = permutations(8, 3)
    base = evaluate(tables, rows).base(weights)
    threshold = float(np.quantile(base, 0.05))
    found = assignments_within(tables, weights, threshold, enumerate_limit=1)
    expected = {tuple(r) for r in rows[base <= threshold]}
    assert {tuple(r) for r in found} == expected


def test_error_tables_validate_shapes_and_values():
    with pytest.raises(InputError, match="must both be"):
        ErrorTables(shape=np.zeros((2, 3)), scale=np.zeros((3, 2)), ratio=np.zeros((2, 2, 3, 3)))
    with pytest.raises(InputError, match="ratio table"):
        ErrorTables(shape=np.zeros((2, 3)), scale=np.zeros((2, 3)), ratio=np.zeros((2, 2, 2, 2)))
    with pytest.raises(InputError, match="finite"):
        ErrorTables(shape=np.full((2, 3), np.nan), scale=np.zeros((2, 3)), ratio=np.zeros((2, 2, 3, 3)))
    with pytest.raises(InputError, match="> 0"):
        ErrorTables.build(np.zeros((1, 1)), np.zeros((1, 1)), [[0.0, 1.0, 1.0]], [[1.0, 1.0, 1.0]])
    tables, _, _ = _random_tables(np.random.default_rng(0), 2, 3)
    with pytest.raises(InputError, match=r"assignments must be \(N, 2\)"):
        evaluate(tables, np.zeros((4, 3), dtype=int))
    with pytest.raises(InputError, match="k must be >= 1"):
        best_assignments(tables, Weights(), 0, name_rank=np.arange(3))


@pytest.mark.parametrize(
    ("field", "value"), [("shape", -1.0), ("scale", math.inf), ("ratio", math.nan), ("attachment", "x")]
)
def test_weights_reject_negative_and_non_finite_values(field, value):
    with pytest.raises(InputError, match=f"Weights.{field}"):
        Weights(**{field: value})


def test_weights_default_to_the_paper_and_drop_infinite_e_att_when_zero():
    assert Weights().to_dict() == {"shape": 1.0, "scale": 1.0, "ratio": 5.0, "attachment": 5.0}
    assert Weights().e_const(1.0, 2.0, 3.0, math.inf) == math.inf
    assert Weights(attachment=0.0).e_const(1.0, 2.0, 3.0, math.inf) == pytest.approx(1.0 + 2.0 + 15.0)
