"""Tool substitution O_S^eq (paper section IV, after Abelha et al. 2016): rank whole candidate tools.

Each candidate tool is segmented into components (grasp part first, like the reference). Its score is the best
injective matching of its components to the reference components R under Algorithm 1's per-component shape and
scale terms and pairwise proportion term, ``λ1 e_scale + λ2 e_shape + λ3 e_ratio``: a whole tool needs no
attachments, so e_att does not enter. A tool with fewer components than R cannot be matched and scores ∞.
"""

from __future__ import annotations

import math
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ..errors import InputError
from ..superquadric import Superquadric, compare_matrix, proportion_scales
from .inputs import check_scale, item_rng, prepare, seed_of
from .scoring import ErrorTables, evaluate
from .topk import best_assignments
from .types import PlannerSettings, Weights


@dataclass(frozen=True, eq=False)
class Substitute:
    """One candidate tool and how well it stands in for the reference.

    Attributes
    ----------
    name : str
    components : tuple of int
        For each reference component r_j, the index of the candidate's component matched to it (empty when the
        tool has fewer components than R).
    e_shape, e_scale, e_ratio : float
        Alg. 1 lines 4, 5 and 8 for that matching (∞ when unmatched).
    score : float
        ``λ1 e_scale + λ2 e_shape + λ3 e_ratio`` (∞ when unmatched); lower is better.
    superquadrics : tuple of Superquadric
        The SQ of each of the tool's components, in its given order.
    """

    name: str
    components: tuple[int, ...]
    e_shape: float
    e_scale: float
    e_ratio: float
    score: float
    superquadrics: tuple[Superquadric, ...]

    def to_dict(self, *, rank: int | None = None) -> dict[str, Any]:
        out: dict[str, Any] = {} if rank is None else {"rank": rank}
        finite = math.isfinite(self.score)
        out.update(
            name=self.name,
            components=list(self.components),
            score=self.score if finite else "inf",
            e_shape=self.e_shape if finite else "inf",
            e_scale=self.e_scale if finite else "inf",
            e_ratio=self.e_ratio if finite else "inf",
        )
        return out


@dataclass(frozen=True, eq=False)
class SubstitutionRanking:
    """Candidate tools sorted by score (ties by name), with the weights and reference SQs used."""

    substitutes: tuple[Substitute, ...]
    weights: Weights
    reference: tuple[Superquadric, ...]
    seconds: float

    def __len__(self) -> int:
        return len(self.substitutes)

    def __getitem__(self, index: int) -> Substitute:
        return self.substitutes[index]

    def to_dict(self) -> dict[str, Any]:
        return {
            "substitutes": [s.to_dict(rank=i + 1) for i, s in enumerate(self.substitutes)],
            "weights": self.weights.to_dict(),
            "reference": [sq.to_dict() for sq in self.reference],
            "seconds": self.seconds,
        }


def rank_substitutes(
    reference: Sequence[object],
    candidates: Mapping[str, Sequence[object]],
    *,
    weights: Weights | None = None,
    rng: np.random.Generator | int | None = None,
    reference_scale: float = 1.0,
    settings: PlannerSettings | None = None,
) -> SubstitutionRanking:
    """Rank whole candidate tools by the component-wise SQ similarity of their best matching to R.

    Parameters
    ----------
    reference : sequence of m items
        Reference components (point clouds [m], Superquadrics or Shapes), grasp part first.
    candidates : mapping name -> sequence of items
        Each candidate tool's components.
    weights : Weights, optional
        Λ (the attachment weight is unused).
    rng, reference_scale, settings :
        As for :func:`~toolmacgyver.planner.rank`.

    Raises
    ------
    InputError
        No reference component, no candidate, a tool without components, or a bad cloud.
    """
    start = time.perf_counter()
    weights = Weights() if weights is None else weights
    settings = PlannerSettings() if settings is None else settings
    scale = check_scale(reference_scale)
    if not isinstance(candidates, Mapping) or not candidates:
        raise InputError("candidates must be a non-empty mapping tool name -> list of components")
    if len(reference) < 1:
        raise InputError("reference has no components; need at least one")
    seed = seed_of(rng)
    refs = [
        prepare(
            str(j),
            item,
            what=f"reference component {j}",
            rng=item_rng(seed, "reference", str(j)),
            settings=settings,
            scale=scale,
        ).superquadric
        for j, item in enumerate(reference)
    ]
    m = len(refs)
    out = []
    for name, components in candidates.items():
        if isinstance(components, (str, bytes, np.ndarray)) or not components:
            raise InputError(f"candidate tool {name!r} must be a non-empty list of components")
        sqs = tuple(
            prepare(
                f"{name}/{i}",
                item,
                what=f"component {i} of candidate tool {name!r}",
                rng=item_rng(seed, "candidate", f"{name}/{i}"),
                settings=settings,
            ).superquadric
            for i, item in enumerate(components)
        )
        if len(sqs) < m:
            out.append(Substitute(name, (), math.inf, math.inf, math.inf, math.inf, sqs))
            continue
        shape, scale_err = compare_matrix(refs, list(sqs))
        tables = ErrorTables.build(
            shape, scale_err, [proportion_scales(r) for r in refs], [proportion_scales(s) for s in sqs]
        )
        best = best_assignments(tables, weights, 1, name_rank=np.arange(len(sqs)))
        terms = evaluate(tables, best)
        out.append(
            Substitute(
                name=name,
                components=tuple(int(i) for i in best[0]),
                e_shape=float(terms.e_shape[0]),
                e_scale=float(terms.e_scale[0]),
                e_ratio=float(terms.e_ratio[0]),
                score=float(terms.base(weights)[0]),
                superquadrics=sqs,
            )
        )
    out.sort(key=lambda s: (s.score, s.name))
    return SubstitutionRanking(
        substitutes=tuple(out), weights=weights, reference=tuple(refs), seconds=time.perf_counter() - start
    )


#: :func:`split_at_change` keeps at least this fraction of the part's length on each side of the cut (a hammer's
#: head is a tenth of its length), and
#: reads the part's width in this many slices along its length.
SPLIT_MARGIN = 0.05
SPLIT_SLICES = 40


def split_at_change(points: ArrayLike) -> list[np.ndarray]:
    """A part's cloud (n, 3) [m] as two components, to score it as a whole tool (:func:`rank_substitutes`):
    cut across its long axis where its width changes (:func:`cut_at_change`), as a handle meets a head, a
    bowl or a blade. The first component is the one behind the cut's ``axis``.

    Raises
    ------
    InputError
        For fewer than 8 points or a cloud that is not (n, 3) and finite.
    """
    points = np.asarray(points, dtype=float)
    point, axis = cut_at_change(points)
    ahead = (points - point) @ axis >= 0.0
    return [points[~ahead], points[ahead]]


def cut_at_change(points: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
    """Where :func:`split_at_change` cuts a part's cloud (n, 3) [m]: a point (3,) [m] on its long axis and
    the unit axis (3,), the plane's normal, so the cut is the plane through the point square to the axis.

    The width of each of :data:`SPLIT_SLICES` slices along the long (first principal) axis is the 95th
    percentile of the points' distance from that axis; the cut is where a width profile of two constant
    levels fits best (least squares), with at least :data:`SPLIT_MARGIN` of the length on either side. A
    part of even width (a bar, a block) is cut where its noise says, and scores as two similar pieces.

    Raises
    ------
    InputError
        For fewer than 8 points or a cloud that is not (n, 3) and finite.
    """
    points = np.asarray(points, dtype=float)
    if points.ndim != 2 or points.shape[1] != 3 or len(points) < 8 or not np.isfinite(points).all():
        raise InputError(f"cutting a part needs (n >= 8, 3) finite points, got shape {points.shape}")
    centre = points.mean(axis=0)
    axis = np.linalg.eigh(np.cov((points - centre).T))[1][:, 2]
    along = (points - centre) @ axis
    radial = np.linalg.norm((points - centre) - np.outer(along, axis), axis=1)
    edges = np.linspace(along.min(), along.max(), SPLIT_SLICES + 1)
    slices = np.clip(np.searchsorted(edges, along, side="right") - 1, 0, SPLIT_SLICES - 1)
    width = np.array(
        [
            np.percentile(radial[slices == k], 95) if np.any(slices == k) else np.nan
            for k in range(SPLIT_SLICES)
        ]
    )
    filled = ~np.isnan(width)
    width = np.interp(np.arange(SPLIT_SLICES), np.flatnonzero(filled), width[filled])
    lo = max(1, int(np.ceil(SPLIT_MARGIN * SPLIT_SLICES)))
    costs = [
        float(((width[:k] - width[:k].mean()) ** 2).sum() + ((width[k:] - width[k:].mean()) ** 2).sum())
        for k in range(lo, SPLIT_SLICES - lo + 1)
    ]
    cut = edges[lo + int(np.argmin(costs))]
    return centre + cut * axis, axis
