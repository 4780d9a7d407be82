"""Exact top-k selection of assignments by ``base = λ1 e_scale + λ2 e_shape + λ3 e_ratio``, without
enumerating all nPm.

Up to ``enumerate_limit`` permutations are simply enumerated and scored (:func:`.scoring.evaluate`). Beyond, a
branch and bound assigns components one at a time, level by level and vectorised over all open prefixes; a
prefix is dropped as soon as its lower bound exceeds the threshold. The bound adds to the exact cost of the
assigned positions the per-position minima of what is left: ``min_i`` of each open component's unary cost, and
the smallest ratio term each open pair can still take. A beam search first finds k complete assignments, whose
worst cost is a valid threshold; everything within it is kept, so the result is exact (ties included).

Orders are made independent of the order the parts were listed in by breaking ties on ``name_rank``, the rank
of each part's name in sorted order.
"""

from __future__ import annotations

import numpy as np

from ..errors import InputError
from .scoring import ErrorTables, count_assignments, evaluate, permutations
from .types import Weights

_CHUNK = 1 << 22
"""Largest (prefixes × parts) block expanded at once."""
_SLACK = 1e-9
"""Relative slack on thresholds, for the different summation order of the incremental bound."""


def sort_order(rows: np.ndarray, primary: np.ndarray, name_rank: np.ndarray) -> np.ndarray:
    """Indices that sort ``rows`` by ``primary``, then by the name ranks of their parts in component order."""
    keys = [name_rank[rows[:, j]] for j in range(rows.shape[1] - 1, -1, -1)]
    return np.lexsort([*keys, primary])


class _Bounds:
    """Costs and lower bounds of partial assignments (prefixes over components 0..l−1)."""

    def __init__(self, tables: ErrorTables, weights: Weights) -> None:
        m, n = tables.m, tables.n
        self.m, self.n = m, n
        self.unary = tables.unary(weights)  # (m, n)
        # pair[j, k, a, b], j < k: the two line-8 terms of the pair, ordering (j, k) and (k, j).
        self.pair = weights.ratio * (tables.ratio + tables.ratio.transpose(1, 0, 3, 2))
        off = ~np.eye(n, dtype=bool)
        big = np.where(off, 0.0, np.inf)
        self.unary_min = self.unary.min(axis=1)
        self.row_min = np.zeros((m, m, n))  # min over b != a of pair[j, k, a, b]
        self.pair_min = np.zeros((m, m))
        for j in range(m):
            for k in range(j + 1, m):
                masked = self.pair[j, k] + big if n > 1 else self.pair[j, k]
                self.row_min[j, k] = masked.min(axis=1)
                self.pair_min[j, k] = masked.min()

    def future(self, level: int) -> float:
        """Bound on what positions level..m−1 still cost among themselves."""
        m = self.m
        return float(
            self.unary_min[level:].sum()
            + sum(self.pair_min[j, k] for j in range(level, m) for k in range(j + 1, m))
        )

    def cross(self, rows: np.ndarray, level: int) -> np.ndarray:
        """(p,) bound on the pair terms between assigned positions < level and open ones >= level."""
        out = np.zeros(len(rows))
        for j in range(min(level, rows.shape[1])):
            for k in range(level, self.m):
                out += self.row_min[j, k, rows[:, j]]
        return out

    def expand(self, rows: np.ndarray, cost: np.ndarray, threshold: float) -> tuple[np.ndarray, np.ndarray]:
        """Extend each prefix (p, l) by one part; keep the extensions whose lower bound is <= threshold."""
        level = rows.shape[1]
        out_rows, out_cost = [], []
        future = self.future(level + 1)
        step = max(1, _CHUNK // self.n)
        for start in range(0, len(rows), step):
            block, block_cost = rows[start : start + step], cost[start : start + step]
            new = block_cost[:, None] + self.unary[level][None, :]
            for j in range(level):
                new = new + self.pair[j, level][block[:, j], :]
            bound = new + future + self.cross(block, level + 1)[:, None]
            for k in range(level + 1, self.m):
                bound = bound + self.row_min[level, k][None, :]
            if level:
                bound[np.arange(len(block))[:, None], block] = (
                    np.nan
                )  # a part is used once; NaN <= x is False
            keep_p, keep_c = np.nonzero(bound <= threshold)
            out_rows.append(np.column_stack([block[keep_p], keep_c.astype(np.int32)]))
            out_cost.append(new[keep_p, keep_c])
        return np.concatenate(out_rows).astype(np.int32), np.concatenate(out_cost)

    def beam(self, k: int) -> np.ndarray:
        """k distinct complete assignments found greedily (the best k prefixes by bound at every level)."""
        rows = np.zeros((1, 0), dtype=np.int32)
        cost = np.zeros(1)
        for _ in range(self.m):
            rows, cost = self.expand(rows, cost, np.inf)
            bound = cost + self.future(rows.shape[1]) + self.cross(rows, rows.shape[1])
            if len(rows) > k:
                keep = np.argpartition(bound, k - 1)[:k]
                rows, cost = rows[keep], cost[keep]
        return rows

    def within(self, threshold: float) -> np.ndarray:
        """All complete assignments whose cost is <= threshold (with a little slack)."""
        limit = threshold + _SLACK * max(1.0, abs(threshold))
        rows = np.zeros((1, 0), dtype=np.int32)
        cost = np.zeros(1)
        for _ in range(self.m):
            rows, cost = self.expand(rows, cost, limit)
        return rows


def _check(tables: ErrorTables, name_rank: np.ndarray) -> None:
    if name_rank.shape != (tables.n,):
        raise InputError(f"name_rank must be ({tables.n},), got {name_rank.shape}")


def best_assignments(
    tables: ErrorTables,
    weights: Weights,
    k: int | None,
    *,
    name_rank: np.ndarray,
    enumerate_limit: int = 2_000_000,
) -> np.ndarray:
    """The k assignments with the smallest base cost, sorted (all of them when ``k`` is None).

    Parameters
    ----------
    tables : ErrorTables
    weights : Weights
    k : int or None
        How many; None or k >= nPm gives every assignment.
    name_rank : (n,) int
        Tie-breaking rank of each part.
    enumerate_limit : int
        Enumerate when nPm is at most this; else branch and bound (needs k).

    Returns
    -------
    (K, m) int32
        K = min(k, nPm) rows, best first.
    """
    _check(tables, name_rank)
    total = count_assignments(tables.n, tables.m)
    if k is not None and k < 1:
        raise InputError(f"k must be >= 1, got {k}")
    if k is None or k >= total or total <= enumerate_limit:
        rows = permutations(tables.n, tables.m)
        base = evaluate(tables, rows).base(weights)
        if k is not None and k < total:
            kth = np.partition(base, k - 1)[k - 1]
            rows, base = rows[base <= kth], base[base <= kth]
        return rows[sort_order(rows, base, name_rank)][:k]
    bounds = _Bounds(tables, weights)
    seed = bounds.beam(k)
    threshold = float(evaluate(tables, seed).base(weights).max())
    rows = bounds.within(threshold)
    base = evaluate(tables, rows).base(weights)
    return rows[sort_order(rows, base, name_rank)][:k]


def assignments_within(
    tables: ErrorTables, weights: Weights, threshold: float, *, enumerate_limit: int = 2_000_000
) -> np.ndarray:
    """Every assignment whose base cost is <= ``threshold`` (unsorted), by enumeration or branch and bound."""
    total = count_assignments(tables.n, tables.m)
    if total <= enumerate_limit or not np.isfinite(threshold):
        rows = permutations(tables.n, tables.m)
        return rows[evaluate(tables, rows).base(weights) <= threshold]
    rows = _Bounds(tables, weights).within(threshold)
    return rows[evaluate(tables, rows).base(weights) <= threshold]
