"""Validation and preparation of the planner's inputs: reference components R, candidate parts C,
attachments A.

Each item is an (n, 3) point cloud, a :class:`~toolmacgyver.superquadric.Superquadric`, or a :class:`Shape`
with both. A cloud is fitted with :func:`~toolmacgyver.superquadric.fit`; an SQ alone is sampled for
Algorithm 2.
Randomness is drawn per item from ``(seed, role, name)``, so a part's fit and subsample do not depend on where
it stands in the list: the ranking is invariant to the order of the parts.
"""

from __future__ import annotations

import time
import zlib
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from .. import _checks as checks
from ..errors import InputError
from ..superquadric import FitOptions, Superquadric, fit
from .align import Cloud, prepare_cloud
from .types import Attachment, PlannerSettings

#: Fits of parts and reference components keep the Cauchy loss scale at least 10 % of the cloud's RMS
#: radius. With the default floor, exact clouds (a simulated camera's; evenly sampled meshes) whose points
#: nearly all lie on the faces drive the robust scale to ~0, the few points on a thin part's edges become
#: outliers, and a 4 mm plate or a stick fits 2-3 times too long (measured: the spatula's 10 x 8 cm blade
#: as 34 x 36 cm, the hammer's handle B at 0.16-0.27 m half length for 0.11).
PART_FIT = FitOptions(loss_scale_floor=0.1, contain=True)

MIN_POINTS = 13
"""Fewest points of a cloud: one per SQ parameter (the fit's own minimum)."""


@dataclass(frozen=True, eq=False)
class Shape:
    """A part or reference component given by its points, its superquadric, or both (nothing is refitted).

    Attributes
    ----------
    points : (k, 3) float or None
        Surface points [m] in the item's own frame.
    superquadric : Superquadric or None
        Its SQ, same frame.
    viewpoint : (3,) float or None
        For points of a single depth view: the camera centre [m], same frame; the fit then keeps the SQ out
        of the free space the camera saw through (:func:`~toolmacgyver.superquadric.fit`).
    """

    points: np.ndarray | None = None
    superquadric: Superquadric | None = None
    viewpoint: np.ndarray | None = None

    def __post_init__(self) -> None:
        if self.points is None and self.superquadric is None:
            raise InputError("Shape needs points, a superquadric, or both")
        if self.superquadric is not None and not isinstance(self.superquadric, Superquadric):
            raise InputError(
                f"Shape.superquadric must be a Superquadric, got {type(self.superquadric).__name__}"
            )
        if self.viewpoint is not None:
            if self.points is None:
                raise InputError("Shape.viewpoint needs points: it is the camera centre of a depth view")
            object.__setattr__(
                self, "viewpoint", checks.point(self.viewpoint, "Shape.viewpoint", frame="camera centre")
            )


@dataclass(frozen=True, eq=False)
class Prepared:
    """An item ready for Algorithms 1 and 2."""

    name: str
    superquadric: Superquadric
    cloud: Cloud
    fit_status: str
    seconds: float


def check_points(points: ArrayLike, what: str) -> np.ndarray:
    """(k, 3) float64 points, finite, at least :data:`MIN_POINTS`; InputError naming ``what`` otherwise."""
    out = checks.points(points, context=what)
    if len(out) < MIN_POINTS:
        raise InputError(f"{what}: {len(out)} points; at least {MIN_POINTS} are needed to fit a superquadric")
    return out


def seed_of(rng: np.random.Generator | int | None) -> int:
    """One integer seed from the user's ``rng`` (None: 0, so the default ranking is reproducible)."""
    if rng is None:
        return 0
    if isinstance(rng, np.random.Generator):
        return int(rng.integers(2**63))
    if isinstance(rng, (int, np.integer)) and not isinstance(rng, bool) and rng >= 0:
        return int(rng)
    raise InputError(f"rng must be a numpy Generator, a non-negative int or None, got {rng!r}")


def item_rng(seed: int, role: str, name: str) -> np.random.Generator:
    """The generator of one item, from the seed, its role ("part"/"reference") and its name."""
    return np.random.default_rng([seed, zlib.crc32(role.encode()), zlib.crc32(name.encode())])


def _scaled(sq: Superquadric, factor: float) -> Superquadric:
    if factor == 1.0:
        return sq
    return Superquadric(
        scales=sq.scales * factor,
        exponents=sq.exponents,
        rotation=sq.rotation,
        translation=sq.translation * factor,
        taper=sq.taper,
    )


def prepare(
    name: str,
    item: ArrayLike | Superquadric | Shape,
    *,
    what: str,
    rng: np.random.Generator,
    settings: PlannerSettings,
    scale: float = 1.0,
) -> Prepared:
    """Fit (or take) the SQ of one item and subsample its cloud for Algorithm 2; lengths times ``scale``."""
    start = time.perf_counter()
    if isinstance(item, Superquadric):
        item = Shape(superquadric=item)
    elif not isinstance(item, Shape):
        item = Shape(points=item)
    sq = item.superquadric
    status = "given"
    if item.points is not None:
        points = check_points(item.points, what)
        if scale != 1.0:
            points = points * scale
    else:
        points = None
    if sq is None:
        viewpoint = None if item.viewpoint is None else item.viewpoint * scale
        result = fit(points, rng=rng, options=PART_FIT, viewpoint=viewpoint)
        sq, status = result.superquadric, str(result.status)
    else:
        sq = _scaled(sq, scale)
    if points is None:
        points = sq.sample(settings.align_points, rng=rng)
    else:
        # Random order, so any prefix is a random subset (Align scores orientations on a prefix).
        points = points[rng.permutation(len(points))[: settings.align_points]]
    cloud = prepare_cloud(points, centre=sq.translation)
    return Prepared(
        name=name, superquadric=sq, cloud=cloud, fit_status=status, seconds=time.perf_counter() - start
    )


def part_items(parts: Mapping[str, object] | Sequence[object]) -> tuple[tuple[str, ...], list[object]]:
    """Names and items of the candidate parts C.

    ``parts`` is a mapping name -> item, a sequence of (name, item) pairs, or a sequence of items (named c1,
    c2, ...).
    """
    if isinstance(parts, Mapping):
        pairs = list(parts.items())
    elif isinstance(parts, (str, bytes, np.ndarray)) or not isinstance(parts, Sequence):
        raise InputError(
            "parts must be a mapping name -> cloud/SQ, a sequence of (name, cloud/SQ) pairs or a sequence of "
            f"clouds/SQs, got {type(parts).__name__}"
        )
    elif parts and all(isinstance(p, tuple) and len(p) == 2 and isinstance(p[0], str) for p in parts):
        pairs = list(parts)
    else:
        pairs = [(f"c{i + 1}", item) for i, item in enumerate(parts)]
    for name, _ in pairs:
        if not isinstance(name, str) or not name:
            raise InputError(f"part names must be non-empty strings, got {name!r}")
    return tuple(name for name, _ in pairs), [item for _, item in pairs]


def attachment_lists(
    attachments: Mapping[str, Sequence[object]] | Sequence[Attachment] | None, names: Sequence[str]
) -> dict[str, tuple[Attachment, ...]] | None:
    """Known attachments A per part name (parts not mentioned have none); None when attachments are unknown.

    ``attachments`` is a mapping part name -> sequence of :class:`Attachment` (or (3,) positions in the part's
    own frame [m]), or a flat sequence of :class:`Attachment`, grouped by their ``part``.
    """
    if attachments is None:
        return None
    valid = set(names)

    def unknown(name: object) -> InputError:
        return InputError(f"attachments name unknown part {name!r}; valid parts: {', '.join(sorted(valid))}")

    out: dict[str, list[Attachment]] = {name: [] for name in names}
    if isinstance(attachments, Mapping):
        for name, entries in attachments.items():
            if name not in valid:
                raise unknown(name)
            if isinstance(entries, (str, bytes)) or not isinstance(entries, (Sequence, np.ndarray)):
                raise InputError(f"attachments of part {name!r} must be a list, got {type(entries).__name__}")
            for entry in entries:
                if isinstance(entry, Attachment):
                    if entry.part != name:
                        raise InputError(f"attachment listed under part {name!r} names part {entry.part!r}")
                    out[name].append(entry)
                else:
                    out[name].append(Attachment(part=name, position=entry))
    else:
        for entry in attachments:
            if not isinstance(entry, Attachment):
                raise InputError(
                    f"a flat attachments list must hold Attachment objects, got {type(entry).__name__}"
                )
            if entry.part not in valid:
                raise unknown(entry.part)
            out[entry.part].append(entry)
    return {name: tuple(entries) for name, entries in out.items()}


def check_top(top: object) -> int | None:
    return checks.integer(top, "top", ge=1, optional=True)


def check_scale(value: object) -> float:
    return checks.positive(value, "reference_scale", finite=True)
