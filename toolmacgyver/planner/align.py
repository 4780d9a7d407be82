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

import itertools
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
    tree : cKDTree
        Over ``points``.
    """

    points: np.ndarray
    centre: np.ndarray
    axes: np.ndarray
    spreads: np.ndarray
    spacing: float
    tree: cKDTree


_SPACING_SAMPLE = 64
"""Points whose nearest-neighbour distances estimate a cloud's spacing."""


def prepare_cloud(points: np.ndarray, centre: np.ndarray | None = None) -> Cloud:
    """A :class:`Cloud` from (k, 3) finite points [m] in random order, anchored at ``centre`` (default: mean).

    Random order matters: the spacing and Align's Chamfer scores use a prefix of the points as a random subset.
    """
    points = np.asarray(points, dtype=np.float64)
    if points.ndim != 2 or points.shape[1] != 3 or len(points) < 4:
        raise InputError(f"Algorithm 2 needs an (k >= 4, 3) point cloud, got shape {points.shape}")
    mean = points.mean(axis=0)
    values, vectors = np.linalg.eigh(np.cov((points - mean).T))
    axes = vectors[:, ::-1].copy()  # decreasing variance
    if np.linalg.det(axes) < 0:
        axes[:, 2] *= -1.0
    tree = cKDTree(points)
    distance, _ = tree.query(points[:_SPACING_SAMPLE], k=2)  # points come in random order
    spacing = float(np.median(distance[:, 1]))
    return Cloud(
        points=points,
        centre=mean if centre is None else np.asarray(centre, dtype=np.float64),
        axes=axes,
        spreads=np.sqrt(np.maximum(values[::-1], 0.0)),
        spacing=spacing,
        tree=tree,
    )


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
    forward, _ = component.tree.query(moved.reshape(-1, 3))
    back = np.einsum("qji,qkj->qki", rotations, component.points[None, :k] - translations[:, None, :])
    backward, _ = part.tree.query(back.reshape(-1, 3))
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
