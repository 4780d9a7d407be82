"""Algorithm 2, line 2 (Align): PCA orientation of a part's cloud to its reference component.

The part's principal axes are mapped onto the component's and the part's SQ centre onto the component's SQ
centre. PCA leaves the axes' signs and, for near-equal variances, their order undetermined, so every sign
choice (and every order of near-equal axes) is tried and ranked by the Chamfer distance of the aligned part to
the component. Those within a tolerance of the best are *equivalent*: equally consistent with R (the part's
symmetries relative to r_j). They form the set of alignments T_i' of line 5: an attachment may use whichever
brings it closest to P, and with unknown attachments each one maps P to another place on the part, which is
what the robot tries next.
"""

from __future__ import annotations

import functools
import itertools
import math
from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree

from ..errors import InputError
from .types import PlannerSettings


def _proper_signed_permutations() -> np.ndarray:
    """(24, 3, 3): the rotations that map coordinate axes to signed coordinate axes (the cube's rotations)."""
    out = []
    for order in itertools.permutations(range(3)):
        for signs in itertools.product((1.0, -1.0), repeat=3):
            matrix = np.zeros((3, 3))
            matrix[np.arange(3), order] = signs
            if np.linalg.det(matrix) > 0:
                out.append(matrix)
    return np.array(out)


AXIS_CANDIDATES = _proper_signed_permutations()
_AXIS_TARGET = np.abs(AXIS_CANDIDATES).argmax(axis=1)
"""(24, 3): under candidate c, the part's principal axis i goes to the component's axis _AXIS_TARGET[c, i]."""


DENSE_MAX = 1024
"""Clouds of up to this many points answer nearest-point queries with dense products (a few queries per
point, as Align and the contacts ask, are faster so than with a k-d tree); larger ones use a k-d tree."""
_BLOCK = 1 << 17
"""Entries of one block of the (queries x points) matrix of the dense search."""


@dataclass(frozen=True, eq=False)
class Cloud:
    """A point cloud prepared for Algorithm 2, in its own frame.

    Attributes
    ----------
    points : (k, 3) float
        Points [m].
    centre : (3,) float
        Where the cloud is anchored when aligned [m]: its SQ centre (robust to one-sided views).
    axes : (3, 3) float
        Principal axes as columns, by decreasing variance, right-handed.
    spreads : (3,) float
        Standard deviation [m] along each principal axis, decreasing.
    spacing : float
        Median nearest-neighbour distance [m].
    lifted : (4, k) float
        Rows ``-2 (p - mean)`` and ``|p - mean|^2`` of the points p: ``[q - mean, 1] @ lifted`` is
        ``|q - p|^2 - |q - mean|^2``, which ranks the points by their distance to q (the dense search).
    mean : (3,) float
        Mean of the points [m].
    box : (2, 3) float
        Middle and half-widths [m] of the box that holds the points, in coordinates ``points @ axes`` along the
        principal axes: a point's distance to it bounds the point's distance to the cloud from below.
    """

    points: np.ndarray
    centre: np.ndarray
    axes: np.ndarray
    spreads: np.ndarray
    spacing: float
    lifted: np.ndarray
    mean: np.ndarray
    box: np.ndarray

    @property
    def dense(self) -> bool:
        """Whether nearest-point queries use the dense search (up to :data:`DENSE_MAX` points) or the tree."""
        return len(self.points) <= DENSE_MAX

    @functools.cached_property
    def tree(self) -> cKDTree:
        """k-d tree over ``points`` (built on first use: only clouds larger than :data:`DENSE_MAX` need it)."""
        return cKDTree(self.points)

    def nearest(self, queries: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The nearest point of the cloud to each of (n, 3) query points (this cloud's frame).

        Small clouds rank their points for a block of queries with one matrix product (:attr:`lifted`) and
        compute the distance to the best one as scipy's k-d tree does: the same values. (Only points tied to
        ~1e-17 m^2 may be picked otherwise than by the tree, at the same distance to round-off.)

        Returns
        -------
        distance : (n,) float
            Euclidean distance [m].
        index : (n,) int
            Row of the nearest point in ``points``.
        """
        queries = np.asarray(queries, dtype=np.float64).reshape(-1, 3)
        if not self.dense:
            return self.tree.query(queries)
        rows = max(1, _BLOCK // len(self.points))
        if len(queries) <= rows:
            index = (_lift(queries, self.mean) @ self.lifted).argmin(axis=1)
        else:
            index = np.concatenate(
                [
                    (_lift(queries[start : start + rows], self.mean) @ self.lifted).argmin(axis=1)
                    for start in range(0, len(queries), rows)
                ]
            )
        return _distance(queries, self.points[index]), index

    def box_distance2(self, points: np.ndarray) -> np.ndarray:
        """(n,) squared distance [m^2] of (n, 3) points (this cloud's frame) to :attr:`box`: at most their
        squared distance to the nearest point of the cloud (up to round-off, ~1e-15 relative)."""
        middle, half = self.box
        excess = points @ self.axes
        excess -= middle
        np.abs(excess, out=excess)
        excess -= half
        np.maximum(excess, 0.0, out=excess)
        return np.einsum("ij,ij->i", excess, excess)


def _lift(queries: np.ndarray, mean: np.ndarray) -> np.ndarray:
    """(n, 4) rows ``[q - mean, 1]``: their product with :attr:`Cloud.lifted` ranks the cloud's points."""
    out = np.empty((len(queries), 4))
    np.subtract(queries, mean, out=out[:, :3])
    out[:, 3] = 1.0
    return out


def _distance(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(n,) Euclidean distances of paired (n, 3) rows, summed in scipy's k-d tree's order (identical values)."""
    d = a - b
    np.multiply(d, d, out=d)
    out = d[:, 0] + d[:, 1]
    out += d[:, 2]
    return np.sqrt(out, out=out)


_SPACING_SAMPLE = 64
"""Points whose nearest-neighbour distances estimate a cloud's spacing."""


def _covariance(centred: np.ndarray) -> np.ndarray:
    """(3, 3) sample covariance of (k, 3) points: ``np.cov(centred.T)``'s arithmetic without its overhead."""
    x = centred.T  # a fresh array (the caller's temporary): centred in place, as np.cov does
    x -= (np.add.reduce(x, axis=1) / x.shape[1])[:, None]
    out = np.dot(x, x.T)  # the same product np.cov takes (X with its transposed view)
    out *= 1.0 / (x.shape[1] - 1)
    return out


def _triple_product(axes: np.ndarray) -> float:
    """det of a (3, 3) matrix of column vectors, as the triple product a0 . (a1 x a2)."""
    (a, b, c), (d, e, f), (g, h, i) = axes.tolist()
    return a * (e * i - f * h) - b * (d * i - f * g) + c * (d * h - e * g)


def _median(values: np.ndarray) -> float:
    """``np.median`` of a 1-d float array (same result: the middle value, or the mean of the middle two)."""
    n = len(values)
    half = n // 2
    if n % 2:
        return float(np.partition(values, half)[half])
    ordered = np.partition(values, (half - 1, half))
    return (float(ordered[half - 1]) + float(ordered[half])) / 2.0


def prepare_cloud(points: np.ndarray, centre: np.ndarray | None = None) -> Cloud:
    """A :class:`Cloud` from (k, 3) finite points [m] in random order, anchored at ``centre`` (default: mean).

    Random order matters: the spacing and Align's Chamfer scores use a prefix of the points as a random subset.
    """
    points = np.asarray(points, dtype=np.float64)
    if points.ndim != 2 or points.shape[1] != 3 or len(points) < 4:
        raise InputError(f"Algorithm 2 needs an (k >= 4, 3) point cloud, got shape {points.shape}")
    mean = np.add.reduce(points, axis=0) / len(points)  # points.mean(axis=0), without its overhead
    values, vectors = np.linalg.eigh(_covariance(points - mean))
    axes = vectors[:, ::-1].copy()  # decreasing variance
    if _triple_product(axes) < 0:
        axes[:, 2] *= -1.0
    centred = points - mean
    lifted = np.empty((4, len(points)))
    np.multiply(centred.T, -2.0, out=lifted[:3])
    lifted[3] = np.einsum("ij,ij->i", centred, centred)
    centre = mean if centre is None else np.asarray(centre, dtype=np.float64)
    local = axes.T @ points.T  # (3, k): coordinates along the axes
    low, high = local.min(axis=1), local.max(axis=1)
    cloud = Cloud(
        points=points,
        centre=centre,
        axes=axes,
        spreads=np.sqrt(np.maximum(values[::-1], 0.0)),
        spacing=math.nan,
        lifted=lifted,
        mean=mean,
        box=np.array([0.5 * (low + high), 0.5 * (high - low)]),
    )
    # The spacing needs the cloud's search; set once, before the cloud is handed out.
    object.__setattr__(cloud, "spacing", _spacing(cloud, len(points[:_SPACING_SAMPLE])))
    return cloud


def _spacing(cloud: Cloud, count: int) -> float:
    """Median distance [m] from the first ``count`` points (a random subset) to their nearest other point."""
    sample = cloud.points[:count]
    if not cloud.dense:
        distance, _ = cloud.tree.query(sample, k=2)
        return _median(distance[:, 1])
    scores = _lift(sample, cloud.mean) @ cloud.lifted
    scores[np.arange(count), np.arange(count)] = np.inf  # not the point itself
    return _median(_distance(sample, cloud.points[scores.argmin(axis=1)]))


@dataclass(frozen=True, eq=False)
class Alignment:
    """Candidate poses of one part at one component (Align), best first.

    Attributes
    ----------
    rotations : (q, 3, 3) float
        reference_from_part rotations.
    translations : (q, 3) float
        reference_from_part translations [m].
    chamfer : (q,) float
        Chamfer distance [m] of the aligned part to the component, ascending.
    n_equivalent : int
        The first ``n_equivalent`` candidates are equivalent (within tolerance of the best).
    """

    rotations: np.ndarray
    translations: np.ndarray
    chamfer: np.ndarray
    n_equivalent: int

    def transform(self, q: int) -> np.ndarray:
        """(4, 4) reference_from_part of candidate q (a fresh array)."""
        out = np.zeros((4, 4))
        out[:3, :3] = self.rotations[q]
        out[:3, 3] = self.translations[q]
        out[3, 3] = 1.0
        return out

    def inverse_all(self, points: np.ndarray) -> np.ndarray:
        """(q, k, 3) reference-frame points mapped into the part frame by every candidate."""
        return np.einsum("qkj,qji->qki", points[None] - self.translations[:, None, :], self.rotations)

    def apply(self, q: int, points: np.ndarray) -> np.ndarray:
        """(k, 3) part-frame points moved to the reference frame by candidate q."""
        return points @ self.rotations[q].T + self.translations[q]

    def inverse(self, q: int, points: np.ndarray) -> np.ndarray:
        """(k, 3) reference-frame points mapped back into the part frame by candidate q."""
        return (points - self.translations[q]) @ self.rotations[q]


def _near_equal_groups(part: Cloud, component: Cloud, tolerance: float) -> list[int]:
    """Group label per principal axis; neighbouring axes whose spreads differ by less than ``tolerance``
    (relative) in the part or in the component share a group: PCA cannot tell their order."""
    labels = [0, 0, 0]
    for i in range(2):
        near = any(s[i] <= (1.0 + tolerance) * s[i + 1] for s in (part.spreads, component.spreads))
        labels[i + 1] = labels[i] if near else labels[i] + 1
    return labels


def axis_candidates(part: Cloud, component: Cloud, tolerance: float) -> np.ndarray:
    """(q, 3, 3) signed axis maps PCA allows: every sign choice, and orders only within near-equal groups."""
    labels = np.array(_near_equal_groups(part, component, tolerance))
    return AXIS_CANDIDATES[(labels[_AXIS_TARGET] == labels[None, :]).all(axis=1)]


def align(part: Cloud, component: Cloud, settings: PlannerSettings) -> Alignment:
    """Alg. 2 line 2 for one part and one reference component: PCA orientation, signs and order by Chamfer."""
    candidates = axis_candidates(part, component, settings.axis_order_tolerance)
    rotations = component.axes[None] @ candidates @ part.axes.T[None]  # (q, 3, 3)
    translations = component.centre[None] - np.einsum("qij,j->qi", rotations, part.centre)
    # Chamfer distance from a random subset of each cloud to the whole of the other, all candidates at once.
    k = settings.chamfer_points
    moved = np.einsum("qij,kj->qki", rotations, part.points[:k]) + translations[:, None, :]
    forward, _ = component.nearest(moved.reshape(-1, 3))
    back = np.einsum("qji,qkj->qki", rotations, component.points[None, :k] - translations[:, None, :])
    backward, _ = part.nearest(back.reshape(-1, 3))
    q = len(rotations)
    chamfer = 0.5 * (forward.reshape(q, -1).mean(axis=1) + backward.reshape(q, -1).mean(axis=1))
    order = np.argsort(chamfer, kind="stable")
    chamfer = chamfer[order]
    spacing = max(part.spacing, component.spacing)
    limit = chamfer[0] * (1.0 + settings.equivalent_alignment) + settings.spacing_slack * spacing
    return Alignment(
        rotations=rotations[order],
        translations=translations[order],
        chamfer=chamfer,
        n_equivalent=int(np.count_nonzero(chamfer <= limit)),
    )
