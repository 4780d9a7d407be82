"""Algorithm 2, line 3 (ComputeIntersections), and which components of R are joined.

For neighbouring components j, k, the closest-point pairs between the two aligned clouds within
``d_min + band`` form the contact; P is the centroid of their midpoints (in a gap, between the parts; in an
overlap, the centre of the overlap).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from scipy.sparse.csgraph import minimum_spanning_tree

from .align import Alignment, Cloud


@dataclass(frozen=True, eq=False)
class Contact:
    """ComputeIntersections for one joint: P and the contact's centroid on each part, reference frame [m]."""

    point: np.ndarray
    on_first: np.ndarray
    on_second: np.ndarray
    gap: float


_PROBE = 32
"""Points whose nearest distance bounds the contact searches of :func:`intersect`."""


def _widen(bound: float) -> float:
    return bound * (1.0 + 1e-9) + 1e-12


def _relative(to: tuple[Alignment, int], of: tuple[Alignment, int]) -> tuple[np.ndarray, np.ndarray]:
    """Rotation and translation of ``to_from_of``: part ``of``'s frame into part ``to``'s, both aligned."""
    (align_to, q_to), (align_of, q_of) = to, of
    rotation = align_to.rotations[q_to].T @ align_of.rotations[q_of]
    translation = align_to.rotations[q_to].T @ (align_of.translations[q_of] - align_to.translations[q_to])
    return rotation, translation


def intersect(
    first: Cloud,
    first_pose: tuple[Alignment, int],
    second: Cloud,
    second_pose: tuple[Alignment, int],
    band: float,
) -> Contact:
    """Alg. 2 line 3: centroid of the closest points of two aligned clouds (pairs within d_min + band [m])."""
    rot_ba, t_ba = _relative(second_pose, first_pose)
    a_in_b = first.points @ rot_ba.T + t_ba
    b_in_a = (second.points - t_ba) @ rot_ba
    # Only pairs within d_min + band matter: bound the searches (misses come back as inf) to save time.
    probe, _ = second.tree.query(a_in_b[:_PROBE])
    d_ab, i_ab = second.tree.query(a_in_b, distance_upper_bound=_widen(float(probe.min()) + band))
    d_min = float(d_ab.min())
    d_ba, i_ba = first.tree.query(b_in_a, distance_upper_bound=_widen(d_min + band))
    d_min = min(d_min, float(d_ba.min()))
    near_a = np.flatnonzero(d_ab <= d_min + band)
    near_b = np.flatnonzero(d_ba <= d_min + band)
    on_a = first.points[np.concatenate([near_a, i_ba[near_b]])]  # first's own frame
    on_b = second.points[np.concatenate([i_ab[near_a], near_b])]  # second's own frame
    align_a, qa = first_pose
    align_b, qb = second_pose
    on_a, on_b = align_a.apply(qa, on_a), align_b.apply(qb, on_b)
    return Contact(
        point=0.5 * (on_a + on_b).mean(axis=0),
        on_first=on_a.mean(axis=0),
        on_second=on_b.mean(axis=0),
        gap=d_min,
    )


def neighbour_joints(components: Sequence[Cloud], touch_distance: float) -> tuple[tuple[int, int], ...]:
    """Pairs (j, k), j < k, of reference components that are joined: touching ones and a spanning tree."""
    m = len(components)
    gaps = np.zeros((m, m))
    touching = set()
    for j in range(m):
        for k in range(j + 1, m):
            distance, _ = components[k].tree.query(components[j].points)
            gaps[j, k] = float(distance.min())
            if gaps[j, k] <= touch_distance + 2.0 * max(components[j].spacing, components[k].spacing):
                touching.add((j, k))
    # A tool holds together only if its joints connect every component: add the spanning tree of least gaps.
    tree = minimum_spanning_tree(np.triu(gaps, 1) + np.triu(np.full((m, m), 1e-12), 1)).tocoo()
    spanning = {(int(min(a, b)), int(max(a, b))) for a, b in zip(tree.row, tree.col, strict=True)}
    return tuple(sorted(touching | spanning))
