"""Algorithm 2 (Attachment Fit) over many assignments: ClosestAttachments, e_att, and the attachment plans.

An alignment (line 2, :mod:`.align`) depends only on the pair (part, component) and a contact P (line 3,
:mod:`.contact`) only on (joint, part at j, part at k), so both are computed once and cached. With known
attachments (lines 4–9) every attachment choice of every assignment is a configuration, scored in one
vectorised pass: e_att = Σ ||P − a|| over the sides of each joint, a the chosen attachment moved by the
equivalent alignment that brings it closest to P (∞ when a part has too few attachments). Without attachments
(line 11) P is returned as ordered places to try. The plans themselves (transforms, places on each part) are
built only for the constructions a caller looks at.
"""

from __future__ import annotations

import functools
import itertools
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from .align import Alignment, Cloud, align
from .contact import Contact, intersect
from .types import AttachmentPlan, JointFit, PlannerSettings


@dataclass(frozen=True, eq=False)
class KnownConfigurations:
    """The configurations of a batch of assignments with known attachments (Alg. 2 lines 4–9).

    Attributes
    ----------
    row : (M,) int
        Index of each configuration's assignment in the batch.
    e_att : (M,) float
        Σ ||P − a|| [m]; ∞ when a part has fewer attachments than joints.
    choice : (M, 2 E) int
        Attachment index per joint side, in (joint, side) order; −1 where the part has none.
    poses : (M, m) int
        The equivalent alignment used for each part.
    """

    row: np.ndarray
    e_att: np.ndarray
    choice: np.ndarray
    poses: np.ndarray


class AttachmentFit:
    """Algorithm 2 with its caches, for one set of parts, reference components and joints.

    Parameters
    ----------
    parts, components : sequence of Cloud
        The n parts (own frames) and m reference components (reference frame).
    joints : tuple of (int, int)
        Neighbouring component pairs.
    attachments : sequence of (K_i, 3) float, or None
        Attachment positions per part, own frame [m]; None when attachments are unknown.
    settings : PlannerSettings
    """

    def __init__(
        self,
        parts: Sequence[Cloud],
        components: Sequence[Cloud],
        joints: tuple[tuple[int, int], ...],
        attachments: Sequence[np.ndarray] | None,
        settings: PlannerSettings,
    ) -> None:
        self.parts, self.components, self.joints = list(parts), list(components), joints
        self.attachments = (
            None if attachments is None else [np.asarray(a).reshape(-1, 3) for a in attachments]
        )
        self.settings = settings
        self._alignments: dict[tuple[int, int], Alignment] = {}
        self._contacts: dict[tuple[int, int, int], Contact] = {}
        self._moved: dict[tuple[int, int], np.ndarray] = {}
        self._pose_cache: dict[tuple[int, int], tuple[tuple[np.ndarray, float], ...]] = {}
        self._place_cache: dict[tuple[int, int, int, int], tuple[np.ndarray, ...]] = {}
        # sides[j]: the (joint, side) pairs at which component j is joined.
        self.sides = [
            [(e, s) for e, joint in enumerate(joints) for s in (0, 1) if joint[s] == j]
            for j in range(len(components))
        ]

    # -- cached pieces ---------------------------------------------------------------------------------------
    def alignment(self, part: int, component: int) -> Alignment:
        """Align (line 2) of ``part`` to ``component``, cached."""
        key = (part, component)
        if key not in self._alignments:
            self._alignments[key] = align(self.parts[part], self.components[component], self.settings)
        return self._alignments[key]

    def contact(self, edge: int, first: int, second: int) -> Contact:
        """ComputeIntersections (line 3) at joint ``edge`` with part ``first`` at j and ``second`` at k, cached."""
        key = (edge, first, second)
        if key not in self._contacts:
            j, k = self.joints[edge]
            band = self.settings.contact_band * max(self.parts[first].spacing, self.parts[second].spacing)
            self._contacts[key] = intersect(
                self.parts[first],
                (self.alignment(first, j), 0),
                self.parts[second],
                (self.alignment(second, k), 0),
                band,
            )
        return self._contacts[key]

    def points(self, edge: int, first: np.ndarray, second: np.ndarray) -> np.ndarray:
        """(N, 3) P of joint ``edge`` for N pairs of parts (at j, at k)."""
        n = len(self.parts)
        keys, inverse = np.unique(first.astype(np.int64) * n + second, return_inverse=True)
        table = np.array([self.contact(edge, int(key // n), int(key % n)).point for key in keys]).reshape(
            -1, 3
        )
        return table[inverse.reshape(-1)]

    def moved_attachments(self, part: int, component: int) -> np.ndarray:
        """(q, K, 3) the part's attachments in the reference frame under each equivalent alignment."""
        key = (part, component)
        if key not in self._moved:
            alignment = self.alignment(part, component)
            q = alignment.n_equivalent
            spots = self.attachments[part]
            moved = (
                np.einsum("qij,kj->qki", alignment.rotations[:q], spots) + alignment.translations[:q, None, :]
            )
            self._moved[key] = moved
        return self._moved[key]

    # -- known attachments -------------------------------------------------------------------------------------
    def _position(self, rows: np.ndarray, j: int, targets: np.ndarray):
        """Per row, every attachment choice of the part at component j: cost, pose and chosen indices."""
        n_rows, degree = len(rows), len(self.sides[j])
        parts = rows[:, j]
        counts = np.ones(n_rows, dtype=np.int64)
        options = {p: len(self.attachments[p]) for p in np.unique(parts).tolist()}
        width = max(max(1, math.perm(k, degree)) if k >= degree else 1 for k in options.values())
        cost = np.full((n_rows, width), np.inf)
        pose = np.zeros((n_rows, width), dtype=np.int64)
        chosen = np.full((n_rows, width, degree), -1, dtype=np.int64)
        for part, count in options.items():
            if count < degree:
                continue  # too few attachments: one configuration, e_att = ∞
            index = np.flatnonzero(parts == part)
            tuples = _picks(count, degree)
            moved = self.moved_attachments(part, j)  # (q, K, 3)
            # gaps[r, s, q, a] = ||P_side − a moved by alignment q||  (ClosestAttachments, line 6), as
            # np.linalg.norm(axis=-1) computes it
            gaps = targets[index][:, :, None, None, :] - moved[None, None]
            gaps *= gaps
            gaps = np.sqrt(np.add.reduce(gaps, axis=-1))
            total = np.zeros((len(index), moved.shape[0], len(tuples)))
            for s in range(degree):
                total += gaps[:, s][:, :, tuples[:, s]]
            best = total.argmin(axis=1)  # one pose of the part serves all its joints
            cost[index, : len(tuples)] = total.min(axis=1)  # the cost at ``best``
            pose[index, : len(tuples)] = best
            chosen[index, : len(tuples)] = tuples[None]
            counts[index] = len(tuples)
        return counts, cost, pose, chosen

    def known(self, rows: np.ndarray) -> KnownConfigurations:
        """Every configuration (attachment choice) of every assignment in ``rows`` (N, m), vectorised."""
        rows = np.asarray(rows, dtype=np.int64).reshape(len(rows), len(self.components))
        n_rows, m = rows.shape
        joint_points = [self.points(e, rows[:, j], rows[:, k]) for e, (j, k) in enumerate(self.joints)]
        per_position = []
        for j in range(m):
            targets = np.zeros((n_rows, 0, 3))
            if self.sides[j]:
                targets = np.stack([joint_points[e] for e, _ in self.sides[j]], axis=1)
            per_position.append(self._position(rows, j, targets))
        per_row = np.prod(np.stack([p[0] for p in per_position]), axis=0) if m else np.ones(n_rows, np.int64)
        row = np.repeat(np.arange(n_rows), per_row)
        rest = np.arange(len(row)) - np.repeat(np.cumsum(per_row) - per_row, per_row)
        e_att = np.zeros(len(row))
        poses = np.zeros((len(row), m), dtype=np.int64)
        choice = np.full((len(row), 2 * len(self.joints)), -1, dtype=np.int64)
        for j in range(m - 1, -1, -1):  # mixed-radix digits, the first component most significant
            counts, cost, pose, chosen = per_position[j]
            digit = rest % counts[row]
            rest = rest // counts[row]
            e_att += cost[row, digit]
            poses[:, j] = pose[row, digit]
            for slot, (e, s) in enumerate(self.sides[j]):
                choice[:, 2 * e + s] = chosen[row, digit, slot]
        return KnownConfigurations(row=row, e_att=e_att, choice=choice, poses=poses)

    # -- plans ---------------------------------------------------------------------------------------------------
    def plans(
        self, assignment: Sequence[int], poses: Sequence[int], choice: Sequence[int]
    ) -> tuple[AttachmentPlan]:
        """The one plan of a known-attachment configuration, as a 1-tuple (see :meth:`plan`)."""
        return (self.plan(assignment, poses, choice),)

    def plan(
        self, assignment: Sequence[int], poses: Sequence[int], choice: Sequence[int] | None
    ) -> AttachmentPlan:
        """The plan of one configuration: transforms, and per joint P, the places and chosen attachments."""
        joints = []
        for e, (j, k) in enumerate(self.joints):
            first, second = assignment[j], assignment[k]
            contact = self.contact(e, first, second)
            places, picks, distances = [], [], []
            for s, c in enumerate((j, k)):
                places.append(self._places(e, first, second, s)[poses[c]])
                pick = None if choice is None or choice[2 * e + s] < 0 else int(choice[2 * e + s])
                picks.append(pick)
                if choice is None:
                    distances.append(math.nan)
                elif pick is None:
                    distances.append(math.inf)
                else:
                    moved = self.alignment(assignment[c], c).apply(
                        poses[c], self.attachments[assignment[c]][pick][None]
                    )[0]
                    gap = moved - contact.point
                    distances.append(math.sqrt(gap.dot(gap)))  # np.linalg.norm's arithmetic
            joints.append(
                JointFit(
                    components=(j, k),
                    point_reference=contact.point,
                    points_part=(places[0], places[1]),
                    attachments=(picks[0], picks[1]),
                    distances=(distances[0], distances[1]),
                )
            )
        chosen = [self._poses(part, j)[q] for j, (part, q) in enumerate(zip(assignment, poses, strict=True))]
        return AttachmentPlan(
            reference_from_part=tuple(transform for transform, _ in chosen),
            alignment_error=tuple(error for _, error in chosen),
            joints=tuple(joints),
        )

    def _poses(self, part: int, component: int) -> tuple[tuple[np.ndarray, float], ...]:
        """Per Align candidate q of the part: its (4, 4) reference_from_part (read-only) and Chamfer distance
        [m], cached."""
        key = (part, component)
        out = self._pose_cache.get(key)
        if out is None:
            alignment = self.alignment(part, component)
            transforms = np.zeros((len(alignment.rotations), 4, 4))  # Alignment.transform(q) for every q
            transforms[:, :3, :3] = alignment.rotations
            transforms[:, :3, 3] = alignment.translations
            transforms[:, 3, 3] = 1.0
            chamfer = alignment.chamfer.tolist()
            out = self._pose_cache[key] = tuple(zip(_readonly(transforms), chamfer, strict=True))
        return out

    def _places(self, edge: int, first: int, second: int, side: int) -> tuple[np.ndarray, ...]:
        """Per Align candidate q of the part at ``side`` of joint ``edge``: where the joint's contact lies on
        that part, in its own frame [m] (read-only (3,)), cached; ``first``/``second``: the parts at the joint."""
        key = (edge, first, second, side)
        out = self._place_cache.get(key)
        if out is None:
            contact = self.contact(edge, first, second)
            alignment = self.alignment((first, second)[side], self.joints[edge][side])
            on = (contact.on_first, contact.on_second)[side]
            # Alignment.inverse(q, on[None]) for every q: the same (1, 3) @ (3, 3) products, stacked
            places = np.matmul(on[None, None, :] - alignment.translations[:, None, :], alignment.rotations)
            out = self._place_cache[key] = tuple(_readonly(places[:, 0]))
        return out

    def unknown(self, assignment: Sequence[int]) -> tuple[AttachmentPlan, ...]:
        """Alg. 2 with unknown attachments: P, as the ordered places to try (line 11).

        Each equivalent alignment of a part maps the joint's contact to a place on the part; alignments that
        put every joint of the part within ``place_merge`` of a better one's are dropped. The combinations of
        the remaining ones are the plans, at most ``max_plans``: breadth first (each part's i-th place before
        any part's (i+1)-th), then by total Chamfer distance.
        """
        merge, cap = self.settings.place_merge, self.settings.max_plans
        aligns = [self.alignment(part, j) for j, part in enumerate(assignment)]
        options = []
        for j, alignment in enumerate(aligns):
            on = []
            for e, s in self.sides[j]:
                contact = self.contact(e, assignment[self.joints[e][0]], assignment[self.joints[e][1]])
                on.append((contact.on_first, contact.on_second)[s])
            places = alignment.inverse_all(np.array(on).reshape(-1, 3))[: alignment.n_equivalent]  # (q, d, 3)
            # apart[q1][q2]: the largest distance between the places the two alignments give one joint.
            gaps = places[:, None] - places[None]
            gaps *= gaps
            # np.linalg.norm(axis=-1)'s arithmetic, without its overhead
            apart = np.sqrt(np.add.reduce(gaps, axis=-1)).max(axis=-1, initial=0.0).tolist()
            kept = [0]
            for q in range(1, len(places)):
                if len(kept) == cap:
                    break
                if all(apart[q][other] > merge for other in kept):  # a new place for some joint of the part
                    kept.append(q)
            options.append(kept)
        errors = [aligns[j].chamfer[kept].tolist() for j, kept in enumerate(options)]
        return tuple(
            self.plan(assignment, [options[j][i] for j, i in enumerate(combo)], None)
            for combo in _breadth_first([len(o) for o in options], errors, cap)
        )


@functools.cache
def _picks(count: int, degree: int) -> np.ndarray:
    """(P, degree) int: the ordered choices of ``degree`` of ``count`` attachments (read-only, shared)."""
    picks = list(itertools.permutations(range(count), degree))
    return _readonly(np.array(picks, dtype=np.int64).reshape(len(picks), degree))


def _breadth_first(
    lengths: Sequence[int], errors: Sequence[Sequence[float]], cap: int
) -> list[tuple[int, ...]]:
    """The first ``cap`` combinations of one option per part (option i < lengths[j] for part j), ordered by
    their largest option index, then by total error (``errors[j][i]``), then lexicographically.

    Built level by level (largest index 0, 1, ...) and stopped once ``cap`` are found: the same order as
    sorting the whole product, without enumerating it.
    """
    out: list[tuple[int, ...]] = []
    for level in range(max(lengths, default=1)):
        batch = [
            c
            for c in itertools.product(*(range(min(level + 1, n)) for n in lengths))
            if max(c, default=0) == level
        ]
        # sort is stable: ties stay in lexicographic order
        batch.sort(key=lambda c: sum(errors[j][i] for j, i in enumerate(c)))
        out += batch
        if len(out) >= cap:
            break
    return out[:cap]


def _readonly(array: np.ndarray) -> np.ndarray:
    array.setflags(write=False)
    return array
