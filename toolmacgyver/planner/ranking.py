"""The result of :func:`~toolmacgyver.planner.rank`: the ranked constructions and everything that made them.

The constructions are stored as columns (one array per error term) and a record is built when it is looked at,
so a full ranking of tens of thousands of configurations costs no more than its arrays.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, overload

import numpy as np

from .types import Attachment, AttachmentPlan, Construction, Weights

if TYPE_CHECKING:
    from collections.abc import Callable

    from ..superquadric import Superquadric


class Constructions(Sequence[Construction]):
    """Ranked constructions as columns; ``[i]`` builds (and keeps) the i-th :class:`Construction`.

    Parameters
    ----------
    names : sequence of str
        Part names; ``rows`` index them.
    rows : (M, m) int
        Part index per component of each construction, in rank order.
    e_shape, e_scale, e_ratio, e_att, e_const : (M,) float
        The error terms (Alg. 1 lines 4, 5, 8, 11, 12).
    choice : (M, 2 E) int
        Attachment index per joint side (−1: none); zero columns when attachments are unknown.
    make_plans : callable
        ``make_plans(i)`` returns a zero-argument callable that builds the plans of construction i.
    """

    def __init__(
        self,
        names: Sequence[str],
        rows: np.ndarray,
        *,
        e_shape: np.ndarray,
        e_scale: np.ndarray,
        e_ratio: np.ndarray,
        e_att: np.ndarray,
        e_const: np.ndarray,
        choice: np.ndarray,
        make_plans: Callable[[int], Callable[[], tuple[AttachmentPlan, ...]]],
    ) -> None:
        self._names = tuple(names)
        self.rows = _readonly(rows)
        self.e_shape, self.e_scale, self.e_ratio = _readonly(e_shape), _readonly(e_scale), _readonly(e_ratio)
        self.e_att, self.e_const = _readonly(e_att), _readonly(e_const)
        self.choice = _readonly(choice)
        self._make_plans = make_plans
        self._built: dict[int, Construction] = {}

    def __len__(self) -> int:
        return len(self.rows)

    @overload
    def __getitem__(self, index: int) -> Construction: ...
    @overload
    def __getitem__(self, index: slice) -> tuple[Construction, ...]: ...
    def __getitem__(self, index):
        if isinstance(index, slice):
            return tuple(self[i] for i in range(*index.indices(len(self))))
        i = range(len(self))[index]  # IndexError and negative indices as for a tuple
        if i not in self._built:
            row = tuple(int(p) for p in self.rows[i])
            self._built[i] = Construction(
                parts=tuple(self._names[p] for p in row),
                part_indices=row,
                e_shape=float(self.e_shape[i]),
                e_scale=float(self.e_scale[i]),
                e_ratio=float(self.e_ratio[i]),
                e_att=float(self.e_att[i]),
                e_const=float(self.e_const[i]),
                attachment_choice=tuple(int(c) for c in self.choice[i]),
                make_plans=self._make_plans(i),
            )
        return self._built[i]

    def __repr__(self) -> str:
        return f"Constructions({len(self)} ranked)"


def _readonly(array: np.ndarray) -> np.ndarray:
    out = np.asarray(array)
    out.setflags(write=False)
    return out


@dataclass(frozen=True, eq=False)
class Ranking:
    """The output of :func:`~toolmacgyver.planner.rank`: constructions sorted by e_const (Alg. 1 line 16).

    Attributes
    ----------
    constructions : Constructions
        A sequence of :class:`Construction`, best first; ties broken by part names, then attachment indices, so
        the order does not depend on the order the parts were listed in.
    part_names : tuple of str
        Names of the n candidate parts C, in the order given.
    weights : Weights
        Λ used.
    reference : tuple of Superquadric
        SQ of each reference component r_j, scaled by ``reference_scale``.
    parts : tuple of Superquadric
        SQ of each candidate part, in the order of ``part_names``.
    joints : tuple of (int, int)
        Neighbouring component pairs of R (where P is computed).
    attachments : Mapping[str, tuple of Attachment] or None
        The known attachments of every part (what :attr:`JointFit.attachments` indexes), None when unknown.
    attachments_known : bool
        Whether e_att was computed from known attachments (else P is returned as places to try).
    n_assignments : int
        nPm, the number of ordered part assignments.
    n_configurations : int
        Assignments times attachment choices, counted as the paper does (a part with two magnets doubles
        its assignments; a part without any counts once): nPm when attachments are unknown.
    n_evaluated : int
        Known attachments: assignments whose e_att was computed (the rest were pruned by their lower bound).
        Unknown attachments: 0 (P is computed when a construction's plans are first looked at).
    reference_scale : float
        Factor applied to the reference components (real-world size).
    timings : Mapping[str, float]
        Seconds per phase: "prepare" (fits), "compare", "score", "attach", "total".
    fit_status : Mapping[str, str]
        Status of each SQ fit, keyed "part:NAME" / "reference:J" ("given" when an SQ was passed in).
    """

    constructions: Constructions
    part_names: tuple[str, ...]
    weights: Weights
    reference: tuple[Superquadric, ...]
    parts: tuple[Superquadric, ...]
    joints: tuple[tuple[int, int], ...]
    attachments: Mapping[str, tuple[Attachment, ...]] | None
    attachments_known: bool
    n_assignments: int
    n_configurations: int
    n_evaluated: int
    reference_scale: float
    timings: Mapping[str, float]
    fit_status: Mapping[str, str]

    def __len__(self) -> int:
        return len(self.constructions)

    def __getitem__(self, index: int) -> Construction:
        return self.constructions[index]

    @property
    def best(self) -> Construction:
        return self.constructions[0]

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict; ``constructions`` in rank order, infinite values as the string "inf"."""
        return {
            "constructions": [c.to_dict(rank=i + 1) for i, c in enumerate(self.constructions)],
            "part_names": list(self.part_names),
            "weights": self.weights.to_dict(),
            "reference": [sq.to_dict() for sq in self.reference],
            "parts": {name: sq.to_dict() for name, sq in zip(self.part_names, self.parts, strict=True)},
            "joints": [list(j) for j in self.joints],
            "attachments": None
            if self.attachments is None
            else {name: [a.to_dict() for a in entries] for name, entries in self.attachments.items()},
            "attachments_known": self.attachments_known,
            "n_assignments": self.n_assignments,
            "n_configurations": self.n_configurations,
            "n_evaluated": self.n_evaluated,
            "reference_scale": self.reference_scale,
            "timings": dict(self.timings),
            "fit_status": dict(self.fit_status),
        }
