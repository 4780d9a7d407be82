"""Value types of the planner: weights Λ, attachments A, settings, and the ranked construction records.

A :class:`Construction` is an ordered part assignment T_i (paper, Alg. 1) together with an attachment choice
(Alg. 2): with known attachments a part with two magnets yields two constructions, as the paper counts them.
Every record carries each error term, the candidate attachment points P in the reference frame and in each
part's own frame, and the alignment transforms, so a reader can see why it ranks where it does.

Frames: a part's *own frame* is the frame its points (or superquadric) were given in; attachment positions are
given in that frame too. The *reference frame* is the frame of the reference tool's components, where
Algorithm 2 places the aligned parts; ``reference_from_part`` maps the first to the second.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from .. import _checks as checks
from .. import _json
from ..errors import InputError


def _finite_vector(value: ArrayLike, size: int, what: str) -> np.ndarray:
    out = checks.vector(value, what, size)
    out.setflags(write=False)
    return out


@dataclass(frozen=True)
class Weights:
    """Importance weights Λ of Algorithm 1 line 12 (dimensionless), each finite and >= 0.

    ``e_const = λ1 e_scale + λ2 e_shape + λ3 e_ratio + λ4 e_att`` (Alg. 1 line 12) with the paper's
    Λ = {1, 1, 5, 5} for (e_shape, e_scale, e_ratio, e_att) (section VI). A zero ``attachment`` weight drops
    e_att from e_const even where it is infinite (a part without attachments).
    """

    shape: float = 1.0
    scale: float = 1.0
    ratio: float = 5.0
    attachment: float = 5.0

    def __post_init__(self) -> None:
        for name in ("shape", "scale", "ratio", "attachment"):
            number = checks.non_negative(getattr(self, name), f"Weights.{name}", finite=True)
            object.__setattr__(self, name, number)
        if not any((self.shape, self.scale, self.ratio, self.attachment)):
            raise InputError(
                "Weights are all 0: every e_const would be 0 and the ranking arbitrary; give at least one "
                "weight > 0 (the paper's are shape 1, scale 1, ratio 5, attachment 5)"
            )

    def e_const(
        self, e_shape: ArrayLike, e_scale: ArrayLike, e_ratio: ArrayLike, e_att: ArrayLike
    ) -> np.ndarray:
        """Alg. 1 line 12: ``λ1 e_scale + λ2 e_shape + λ3 e_ratio + λ4 e_att``, elementwise over arrays."""
        base = (
            self.scale * np.asarray(e_scale)
            + self.shape * np.asarray(e_shape)
            + self.ratio * np.asarray(e_ratio)
        )
        if self.attachment == 0.0:
            return np.asarray(base, dtype=np.float64)
        return base + self.attachment * np.asarray(e_att, dtype=np.float64)

    def to_dict(self) -> dict[str, float]:
        return {"shape": self.shape, "scale": self.scale, "ratio": self.ratio, "attachment": self.attachment}


POLARITIES = {"N": 1, "S": -1, "+": 1, "-": -1, 1: 1, -1: -1}
"""Accepted spellings of a magnet's polarity and the sign each stands for."""


@dataclass(frozen=True, eq=False)
class Attachment:
    """A known attachment point A of one part (a magnet): paper section V.B.

    Attributes
    ----------
    part : str
        Name of the part it sits on.
    position : (3,) float
        Position [m] in the part's own frame (the frame its points were given in).
    axis : (3,) float
        Outward direction in the part's own frame; stored normalised.
    polarity : int
        +1 (north out) or -1 (south out); "N"/"S" are accepted. Algorithm 2 ignores it (the paper's spatula
        fails on like poles), the build step needs it.
    strength : float or None
        Rated holding force [N], > 0, or None when unknown.
    name : str
        Optional label (e.g. "m1") shown in tables.
    """

    part: str
    position: np.ndarray
    axis: np.ndarray = field(default_factory=lambda: np.array([0.0, 0.0, 1.0]))
    polarity: int = 1
    strength: float | None = None
    name: str = ""

    def __post_init__(self) -> None:
        if not isinstance(self.part, str) or not self.part:
            raise InputError(f"Attachment.part must be a non-empty part name, got {self.part!r}")
        where = f"attachment of part {self.part!r}"
        position = _finite_vector(self.position, 3, f"{where}: position")
        axis = np.array(_finite_vector(self.axis, 3, f"{where}: axis"))
        norm = float(np.linalg.norm(axis))
        if norm < 1e-9:
            raise InputError(f"{where}: axis must be non-zero, got {axis.tolist()}")
        axis = axis / norm
        axis.setflags(write=False)
        key = self.polarity.upper() if isinstance(self.polarity, str) else self.polarity
        if isinstance(key, bool) or key not in POLARITIES:
            raise InputError(f"{where}: polarity must be one of 'N', 'S', 1, -1; got {self.polarity!r}")
        strength = self.strength
        if strength is not None:
            strength = checks.positive(strength, f"{where}: strength", unit="N", finite=True)
        if not isinstance(self.name, str):
            raise InputError(f"{where}: name must be a string, got {self.name!r}")
        object.__setattr__(self, "position", position)
        object.__setattr__(self, "axis", axis)
        object.__setattr__(self, "polarity", POLARITIES[key])
        object.__setattr__(self, "strength", strength)

    def to_dict(self) -> dict[str, Any]:
        return {
            "part": self.part,
            "name": self.name,
            "position": self.position.tolist(),
            "axis": self.axis.tolist(),
            "polarity": "N" if self.polarity > 0 else "S",
            "strength": self.strength,
        }


@dataclass(frozen=True)
class PlannerSettings:
    """Tolerances and sizes of the planner, in one place.

    Attributes
    ----------
    align_points : int
        Points per part and per reference component used by Algorithm 2 (a seeded random subsample).
    chamfer_points : int
        Align: how many of those score each candidate orientation (Chamfer distance to the other whole cloud).
    equivalent_alignment : float
        Align: candidate orientations whose Chamfer distance to the reference component is within
        ``(1 + equivalent_alignment) * best + spacing_slack * spacing`` are equally consistent with R (the
        part's symmetries relative to r_j); attachments may use any of them.
    axis_order_tolerance : float
        Align: principal axes whose spreads differ by less than this (relative) may swap order; others keep
        the PCA order and only their signs are tried.
    spacing_slack : float
        See ``equivalent_alignment``; ``spacing`` [m] is the larger median nearest-neighbour distance of the
        two clouds.
    contact_band : float
        ComputeIntersections: closest-point pairs within ``d_min + contact_band * spacing`` form the contact.
    touch_distance : float
        [m] reference components whose clouds come this close (plus their sampling spacing) are neighbours,
        i.e. joined by a joint; a minimum spanning tree over the gaps joins the rest.
    max_plans : int
        Unknown attachments: at most this many places to try per construction (Alg. 2 returns P, ordered).
    place_merge : float
        [m] places to try on a part closer than this are one place.
    enumerate_limit : int
        Up to this many permutations nPm are scored by full enumeration; beyond, by branch and bound.
    """

    align_points: int = 256
    chamfer_points: int = 48
    equivalent_alignment: float = 0.1
    axis_order_tolerance: float = 0.1
    spacing_slack: float = 0.5
    contact_band: float = 1.5
    touch_distance: float = 0.002
    max_plans: int = 8
    place_merge: float = 0.005
    enumerate_limit: int = 2_000_000

    def __post_init__(self) -> None:
        for name in ("align_points", "chamfer_points", "max_plans", "enumerate_limit"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 1:
                raise InputError(f"PlannerSettings.{name} must be an integer >= 1, got {value!r}")
        if self.align_points < 16:
            raise InputError(f"PlannerSettings.align_points must be >= 16, got {self.align_points}")
        for name in (
            "equivalent_alignment",
            "axis_order_tolerance",
            "spacing_slack",
            "contact_band",
            "touch_distance",
            "place_merge",
        ):
            value = getattr(self, name)
            if not isinstance(value, (int, float)) or not math.isfinite(value) or value < 0:
                raise InputError(f"PlannerSettings.{name} must be finite and >= 0, got {value!r}")


@dataclass(frozen=True, eq=False)
class JointFit:
    """One joint between neighbouring components j < k of R (Alg. 2 ComputeIntersections, ClosestAttachments).

    Attributes
    ----------
    components : (int, int)
        The component indices (j, k) it joins.
    point_reference : (3,) float
        P [m]: centroid of the closest points of the two aligned parts, in the reference frame.
    points_part : ((3,) float, (3,) float)
        Where the joint lies on the part at j and on the part at k [m], each in that part's own frame (the
        centroid of that part's contact points, mapped back through its alignment).
    attachments : (int or None, int or None)
        With known attachments: the index of the chosen attachment in each part's list (None: the part has
        none, e_att = ∞). Unknown attachments: (None, None).
    distances : (float, float)
        ||P − a|| [m] for each side's chosen attachment (∞ when it has none, NaN when attachments are
        unknown).

    The arrays are read-only: plans that share a joint or a pose share them.
    """

    components: tuple[int, int]
    point_reference: np.ndarray
    points_part: tuple[np.ndarray, np.ndarray]
    attachments: tuple[int | None, int | None] = (None, None)
    distances: tuple[float, float] = (math.nan, math.nan)

    def to_dict(self) -> dict[str, Any]:
        return {
            "components": list(self.components),
            "point_reference": self.point_reference.tolist(),
            "points_part": [p.tolist() for p in self.points_part],
            "attachments": list(self.attachments),
            "distances": [json_float(d) for d in self.distances],
        }


@dataclass(frozen=True, eq=False)
class AttachmentPlan:
    """One way to put a construction together: a pose of every part in the reference frame and its joints.

    Attributes
    ----------
    reference_from_part : tuple of (4, 4) float
        Alg. 2 Align, per part in component order: the rigid map from the part's own frame to the reference.
    alignment_error : tuple of float
        Chamfer distance [m] of each aligned part to its reference component (why this alignment).
    joints : tuple of JointFit
        One per neighbouring component pair of R.

    The arrays are read-only: plans that share a pose share them.
    """

    reference_from_part: tuple[np.ndarray, ...]
    alignment_error: tuple[float, ...]
    joints: tuple[JointFit, ...]

    def to_dict(self) -> dict[str, Any]:
        return {
            "reference_from_part": [t.tolist() for t in self.reference_from_part],
            "alignment_error": [float(e) for e in self.alignment_error],
            "joints": [j.to_dict() for j in self.joints],
        }


@dataclass(frozen=True, eq=False)
class Construction:
    """One ranked entry: an ordered assignment T_i of parts to the components of R, and how to attach them.

    Attributes
    ----------
    parts : tuple of str
        Part names in component order (grasp part first), T_i1 .. T_im.
    part_indices : tuple of int
        Their indices in :attr:`Ranking.part_names`.
    e_shape, e_scale, e_ratio, e_att, e_const : float
        Alg. 1 lines 4, 5, 8, 11 and 12. e_scale [m], e_att [m] (∞ when a part has no attachment, 0 when
        attachments are unknown), the others dimensionless.
    attachment_choice : tuple of int
        Known attachments: the attachment index used at each joint side, in (joint, side) order, −1 for a part
        that has none. Unknown attachments: ().
    make_plans : callable, optional
        Builds :attr:`plans` on first access (Algorithm 2 keeps what they need cached).
    """

    parts: tuple[str, ...]
    part_indices: tuple[int, ...]
    e_shape: float
    e_scale: float
    e_ratio: float
    e_att: float
    e_const: float
    attachment_choice: tuple[int, ...] = ()
    make_plans: Callable[[], tuple[AttachmentPlan, ...]] | None = field(default=None, repr=False)

    @functools.cached_property
    def plans(self) -> tuple[AttachmentPlan, ...]:
        """Known attachments: the one plan of this attachment choice. Unknown: the places to try, in order."""
        return () if self.make_plans is None else tuple(self.make_plans())

    @property
    def plan(self) -> AttachmentPlan:
        """The first (for known attachments, the only) plan."""
        return self.plans[0]

    @property
    def attachment_points(self) -> np.ndarray:
        """(j, 3) float: P [m] of the first plan's joints, reference frame."""
        if not self.plans:
            return np.zeros((0, 3))
        return np.array([joint.point_reference for joint in self.plan.joints]).reshape(-1, 3)

    def to_dict(self, *, rank: int | None = None) -> dict[str, Any]:
        out: dict[str, Any] = {} if rank is None else {"rank": rank}
        out.update(
            parts=list(self.parts),
            e_const=json_float(self.e_const),
            e_shape=float(self.e_shape),
            e_scale=float(self.e_scale),
            e_ratio=float(self.e_ratio),
            e_att=json_float(self.e_att),
            attachment_choice=list(self.attachment_choice),
            attachment_points=self.attachment_points.tolist(),
            plans=[p.to_dict() for p in self.plans],
        )
        return out


def json_float(value: float) -> float | str | None:
    """JSON has no infinity: write "inf" (and NaN as None) so the output parses everywhere."""
    return _json.json_float(value, nan=None)
