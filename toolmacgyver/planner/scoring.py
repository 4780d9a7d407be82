"""Algorithm 1 (Parts Score Computation), vectorised over all ordered assignments T = permute(C, m).

The per-component terms of lines 4–5 depend only on the pair (component j, part i), and the pairwise term of
line 8 only on (j, k, part at j, part at k). So they are tabulated once (:class:`ErrorTables`) and the score
of every assignment is a sum of table look-ups over a ``(N, m)`` index array, one row per T_i.

rel(r_j, r_k) (line 8) is defined here as the log-ratio of the sorted scales::

    rel(r_j, r_k) = log(sort(scale(r_j))) − log(sort(scale(r_k)))        (3,)

Sorting makes it independent of each SQ's arbitrary axis labels (largest extent is compared with largest), so
"the handle is 3× longer than the head" reads as log 3 in the last entry. The log makes the proportion error
symmetric and scale-free: 3× too long and 3× too short weigh the same, rel(r_k, r_j) = −rel(r_j, r_k) so the
two orderings j ≠ k of line 7 contribute equal terms, and a thin part's thickness cannot blow a plain ratio up
to hundreds. |·| is the L1 norm over the three entries, as for shape and scale.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from ..errors import InputError
from .types import Weights


def permutations(n: int, m: int) -> np.ndarray:
    """All ordered selections T = permute(C, m) of m of n parts, in lexicographic order.

    Parameters
    ----------
    n, m : int
        Number of parts and of components, 0 <= m <= n.

    Returns
    -------
    (nPm, m) int32
        Row i is T_i: the part index assigned to each component.
    """
    if m < 0 or n < m:
        raise InputError(f"permutations need 0 <= m <= n, got n = {n}, m = {m}")
    rows = np.zeros((1, 0), dtype=np.int32)
    parts = np.arange(n, dtype=np.int32)
    for _ in range(m):
        # Extend each prefix by every part it does not use yet; row-major order keeps the lexicographic order.
        used = np.zeros((len(rows), n), dtype=bool)
        used[np.arange(len(rows))[:, None], rows] = True
        prefix, extension = np.nonzero(~used)
        rows = np.column_stack([rows[prefix], parts[extension]])
    return rows


def relative_scale(scales_j: ArrayLike, scales_k: ArrayLike) -> np.ndarray:
    """rel(r_j, r_k) of Alg. 1 line 8: ``log(sort(a_j)) − log(sort(a_k))``; broadcasts over leading axes.

    Parameters
    ----------
    scales_j, scales_k : (..., 3) float
        SQ scales [m], > 0.
    """
    return np.log(np.sort(np.asarray(scales_j, dtype=np.float64), axis=-1)) - np.log(
        np.sort(np.asarray(scales_k, dtype=np.float64), axis=-1)
    )


@dataclass(frozen=True, eq=False)
class ErrorTables:
    """The per-position terms of Algorithm 1 for m components and n parts.

    Attributes
    ----------
    shape : (m, n) float
        ``shape[j, i] = |shape(r_j) − shape(c_i)|`` (line 4), L1 over (ε1, ε2), canonical comparison.
    scale : (m, n) float
        ``scale[j, i] = |scale(r_j) − scale(c_i)|`` [m] (line 5), L1 over (a1, a2, a3).
    ratio : (m, m, n, n) float
        ``ratio[j, k, a, b] = |rel(r_j, r_k) − rel(c_a, c_b)|`` (line 8); zero where j == k.
    """

    shape: np.ndarray
    scale: np.ndarray
    ratio: np.ndarray

    def __post_init__(self) -> None:
        shape = np.asarray(self.shape, dtype=np.float64)
        scale = np.asarray(self.scale, dtype=np.float64)
        ratio = np.asarray(self.ratio, dtype=np.float64)
        if shape.ndim != 2 or scale.shape != shape.shape:
            raise InputError(
                f"shape and scale tables must both be (m, n), got {shape.shape} and {scale.shape}"
            )
        m, n = shape.shape
        if ratio.shape != (m, m, n, n):
            raise InputError(f"ratio table must be (m, m, n, n) = {(m, m, n, n)}, got {ratio.shape}")
        for name, table in (("shape", shape), ("scale", scale), ("ratio", ratio)):
            if not np.all(np.isfinite(table)) or np.any(table < 0):
                raise InputError(f"the {name} error table must be finite and >= 0")
        object.__setattr__(self, "shape", shape)
        object.__setattr__(self, "scale", scale)
        object.__setattr__(self, "ratio", ratio)

    @property
    def m(self) -> int:
        return self.shape.shape[0]

    @property
    def n(self) -> int:
        return self.shape.shape[1]

    @classmethod
    def build(
        cls, shape: ArrayLike, scale: ArrayLike, reference_scales: ArrayLike, part_scales: ArrayLike
    ) -> ErrorTables:
        """Tables from the (m, n) shape and scale errors and the scales [m] of R, (m, 3), and of C, (n, 3)."""
        ref = np.asarray(reference_scales, dtype=np.float64)
        parts = np.asarray(part_scales, dtype=np.float64)
        if ref.ndim != 2 or ref.shape[1] != 3 or parts.ndim != 2 or parts.shape[1] != 3:
            raise InputError(f"scales must be (m, 3) and (n, 3), got {ref.shape} and {parts.shape}")
        if np.any(ref <= 0) or np.any(parts <= 0):
            raise InputError("scales must be > 0 [m]")
        rel_ref = relative_scale(ref[:, None, :], ref[None, :, :])  # (m, m, 3) rel(r_j, r_k)
        rel_parts = relative_scale(parts[:, None, :], parts[None, :, :])  # (n, n, 3) rel(c_a, c_b)
        ratio = np.abs(rel_ref[:, :, None, None, :] - rel_parts[None, None, :, :, :]).sum(axis=-1)
        ratio[np.arange(len(ref)), np.arange(len(ref))] = 0.0  # line 7: only k != j
        return cls(shape=shape, scale=scale, ratio=ratio)

    def unary(self, weights: Weights) -> np.ndarray:
        """(m, n) weighted per-component cost ``λ1 scale + λ2 shape``."""
        return weights.scale * self.scale + weights.shape * self.shape


@dataclass(frozen=True, eq=False)
class Terms:
    """Error terms of a batch of N assignments (Alg. 1 lines 4, 5, 8), each (N,) float."""

    e_shape: np.ndarray
    e_scale: np.ndarray
    e_ratio: np.ndarray

    def base(self, weights: Weights) -> np.ndarray:
        """(N,) ``λ1 e_scale + λ2 e_shape + λ3 e_ratio``: e_const without e_att, a lower bound of it."""
        return weights.scale * self.e_scale + weights.shape * self.e_shape + weights.ratio * self.e_ratio


def evaluate(tables: ErrorTables, assignments: ArrayLike) -> Terms:
    """Alg. 1 lines 2–10 for every row of ``assignments``.

    Parameters
    ----------
    tables : ErrorTables
    assignments : (N, m) int
        Row i is T_i, the part index per component (distinct within a row).
    """
    rows = np.asarray(assignments)
    if rows.ndim != 2 or rows.shape[1] != tables.m:
        raise InputError(f"assignments must be (N, {tables.m}), got shape {rows.shape}")
    m = tables.m
    positions = np.arange(m)
    e_shape = tables.shape[positions, rows].sum(axis=1)  # line 4
    e_scale = tables.scale[positions, rows].sum(axis=1)  # line 5
    e_ratio = np.zeros(len(rows))
    for j in range(m):
        for k in range(m):
            if k != j:  # lines 6–8
                e_ratio += tables.ratio[j, k, rows[:, j], rows[:, k]]
    return Terms(e_shape=e_shape, e_scale=e_scale, e_ratio=e_ratio)


def count_assignments(n: int, m: int) -> int:
    """nPm = n! / (n − m)!."""
    return math.perm(n, m)
