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


_PROBE = 8
"""Points nearest the other cloud's box whose nearest distance bounds the contact searches of :func:`intersect`."""


def _widen(bound: float) -> float:
    return bound * (1.0 + 1e-9) + 1e-12


def _probe(cloud: Cloud, points: np.ndarray, low: np.ndarray) -> float:
    """An upper bound [m] of the least distance from ``points`` to ``cloud``: the least nearest distance of
    the few points whose squared box distance ``low`` is smallest."""
    if len(points) > _PROBE:
        points = points[np.argpartition(low, _PROBE - 1)[:_PROBE]]
    distance, _ = cloud.nearest(points)
    return float(distance.min())


def _nearest_within(cloud: Cloud, points: np.ndarray, low: np.ndarray, bound: float):
    """The points that can lie within ``bound`` [m] of ``cloud`` (by their squared box distance ``low``): their
    indices, ascending, and their nearest distance and neighbour in the cloud. The distances are exact up to
    ``bound``; beyond it, exact (small clouds' dense search) or inf (a k-d tree search, bounded to save time)."""
    candidates = np.flatnonzero(low <= _widen(bound) ** 2)  # the box test, with a margin for its round-off
    if cloud.dense:
        distance, index = cloud.nearest(points[candidates])
    else:
        distance, index = cloud.tree.query(points[candidates], distance_upper_bound=bound)
    return candidates, distance, index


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
    # Only pairs within d_min + band matter: a probe bounds d_min, and the box test leaves out the points that
    # cannot be within the bound of the other cloud (so cannot be among those pairs, nor make d_min).
    low_a = second.box_distance2(a_in_b)
    bound = _widen(_probe(second, a_in_b, low_a) + band)
    cand_a, d_ab, i_ab = _nearest_within(second, a_in_b, low_a, bound)
    d_min = float(d_ab.min())
    cand_b, d_ba, i_ba = _nearest_within(first, b_in_a, first.box_distance2(b_in_a), _widen(d_min + band))
    d_min = min(d_min, float(d_ba.min(initial=np.inf)))
    sel_a = d_ab <= d_min + band
    sel_b = d_ba <= d_min + band
    on_a = first.points[np.concatenate([cand_a[sel_a], i_ba[sel_b]])]  # first's own frame
    on_b = second.points[np.concatenate([i_ab[sel_a], cand_b[sel_b]])]  # second's own frame
    align_a, qa = first_pose
    align_b, qb = second_pose
    on_a, on_b = align_a.apply(qa, on_a), align_b.apply(qb, on_b)
    count = len(on_a)
    return Contact(  # np.add.reduce(x) / count: x.mean() without its overhead; read-only, as plans share them
        point=_readonly(0.5 * (np.add.reduce(on_a + on_b, axis=0) / count)),
        on_first=_readonly(np.add.reduce(on_a, axis=0) / count),
        on_second=_readonly(np.add.reduce(on_b, axis=0) / count),
        gap=d_min,
    )


def _readonly(array: np.ndarray) -> np.ndarray:
    array.setflags(write=False)
    return array


def neighbour_joints(components: Sequence[Cloud], touch_distance: float) -> tuple[tuple[int, int], ...]:
    """Pairs (j, k), j < k, of reference components that are joined: touching ones and a spanning tree."""
    m = len(components)
    gaps = np.zeros((m, m))
    touching = set()
    for j in range(m):
        for k in range(j + 1, m):
            gaps[j, k] = _gap(components[j], components[k])
            if gaps[j, k] <= touch_distance + 2.0 * max(components[j].spacing, components[k].spacing):
                touching.add((j, k))
    # A tool holds together only if its joints connect every component: add the spanning tree of least gaps.
    if m <= 2:  # the tree of one or two components: their only pair
        spanning = {(0, 1)} if m == 2 else set()
    else:
        tree = minimum_spanning_tree(np.triu(gaps, 1) + np.triu(np.full((m, m), 1e-12), 1)).tocoo()
        spanning = {(int(min(a, b)), int(max(a, b))) for a, b in zip(tree.row, tree.col, strict=True)}
    return tuple(sorted(touching | spanning))


def _gap(first: Cloud, second: Cloud) -> float:
    """The least distance [m] between two clouds of one frame (exact; a probe and the box test bound the search)."""
    low = second.box_distance2(first.points)
    bound = _widen(_probe(second, first.points, low))
    _, distance, _ = _nearest_within(second, first.points, low, bound)
    return float(distance.min())
