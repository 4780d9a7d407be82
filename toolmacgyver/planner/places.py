"""Where a magnet may go on a part when its attachment points are not told (paper, section V.B).

Algorithm 2 gives, for each joint of a construction, candidate attachment points P on both parts, in order.
A magnet has to sit flat on a face, so each P is offered at the centre of the face of the part it is on (and
of the neighbouring face too when P is near an edge, :data:`EDGE_FRACTION`), facing out of it, on the part's
own surface (:func:`surface_point`); after every P, the action side's other faces, nearest the first P first.

The faces are those of the part's *upright box* (:func:`upright_box`): parts lie on a table, so their sides are
vertical and the box follows the cloud's footprint; the bottom faces the table and is never offered. A round
footprint (a dish, a disc) has no faces: its sides are offered every :data:`RADIAL_STEP_DEG` around it.

Frames: every point, normal and cloud is in one frame whose +z is up, the table top horizontal (the build's
world frame: the perceived clouds and the planner's ``points_part`` are in it). Lengths in metres.

Pure numpy/scipy: the same call works on a real robot's clouds.
"""

from __future__ import annotations

import itertools
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike

from ..errors import InputError
from .types import Construction

#: A face's place is the outermost cloud point within this distance [m] of the line through the face's
#: centre along its normal (:func:`surface_point`).
SURFACE_RADIUS = 0.008
#: A point P within this fraction of the largest normalised coordinate of the face it is on is also offered
#: at the neighbouring face (P near an edge).
EDGE_FRACTION = 0.75
#: A footprint whose convex hull covers at least this fraction of the disc around it is round (a dish, a disc;
#: a square covers 0.64): it has no faces, so its sides are offered every RADIAL_STEP_DEG [deg] around it,
#: starting at the first P's bearing. A magnet anywhere on the rim then lies within half a step of one of
#: them (22.5 deg at a 3 cm radius: 12 mm, inside a 15 mm capture).
ROUND_FOOTPRINT = 0.85
RADIAL_STEP_DEG = 45.0
#: An upright box's axes are orthonormal, the third +z, within this; a face's normal is a unit vector within it.
UNIT_TOL = 1e-9

Key = tuple[int, int]
"""A face's name on its box: ``(axis, sign)`` of a side (axis 0 or 1) or the top ``(2, 1)``; ``(3, k)`` is the
k-th radial side of a round box."""


class Face(NamedTuple):
    """A face of an :class:`UprightBox`: its ``key``, ``centre`` (3,) [m] and unit outward ``normal`` (3,)."""

    key: Key
    centre: np.ndarray
    normal: np.ndarray


@dataclass(frozen=True)
class UprightBox:
    """A box with vertical sides around a part lying on the table.

    Attributes
    ----------
    centre : (3,) float
        Its centre [m].
    axes : (3, 3) float
        Columns: two horizontal unit vectors, then +z (a right- or left-handed orthonormal frame).
    half : (3,) float
        Half extents [m] along the axes, each > 0.
    round : bool
        The footprint is round (:data:`ROUND_FOOTPRINT`): the sides are radial (:func:`box_faces`), the first
        axis points at the first P, and both horizontal half extents are the footprint's radius.
    """

    centre: np.ndarray
    axes: np.ndarray
    half: np.ndarray
    round: bool = False

    def __post_init__(self) -> None:
        centre = _readonly(np.array(_vector(self.centre, "UprightBox.centre")))
        half = _readonly(np.array(_vector(self.half, "UprightBox.half")))
        axes = _readonly(np.array(self.axes, dtype=float))
        if axes.shape != (3, 3) or not np.all(np.isfinite(axes)):
            raise InputError(f"UprightBox.axes must be a finite (3, 3) array, got shape {axes.shape}")
        if not (np.allclose(axes.T @ axes, np.eye(3), atol=UNIT_TOL) and np.allclose(axes[:, 2], [0, 0, 1])):
            raise InputError(
                f"UprightBox.axes must be orthonormal columns, two horizontal then +z; got {axes.tolist()}"
            )
        if np.any(half <= 0.0):
            raise InputError(f"UprightBox.half must be > 0 [m] along every axis, got {half.tolist()}")
        for name, value in (("centre", centre), ("axes", axes), ("half", half), ("round", bool(self.round))):
            object.__setattr__(self, name, value)


@dataclass(frozen=True, eq=False)
class SurfacePlace:
    """One side of a joint: where a magnet would sit on ``part``, on the face ``key`` (:data:`Key`) of the
    part's :class:`UprightBox`: ``point`` (3,) [m] on the part's surface (:func:`surface_point`) and the face's
    unit outward ``normal`` (3,)."""

    part: str
    key: Key
    point: np.ndarray
    normal: np.ndarray


JointPlaces = tuple[SurfacePlace, SurfacePlace]
"""Both sides of one joint (j, k): on the part at component j, then on the part at k."""


def upright_box(cloud: ArrayLike, *, toward: ArrayLike | None = None) -> UprightBox:
    """The smallest-footprint box with vertical sides around a part's cloud lying on the table.

    The footprint's minimum-area rectangle (over the directions of its convex hull's edges), the height from
    the cloud's lowest to its highest point. A round footprint (:data:`ROUND_FOOTPRINT`) has no meaningful
    rectangle: its box is square, centred on the footprint, with its first axis towards ``toward``.

    Parameters
    ----------
    cloud : (n, 3) float
        The part's points [m], n >= 3, their footprint not on one line, their heights not all equal.
    toward : (3,) float, optional
        A point [m] (the first P): a round box's first axis points at its bearing; +x when None.

    Returns
    -------
    UprightBox
        Moves with the cloud when it is translated or turned about +z.
    """
    from scipy.spatial import ConvexHull, QhullError

    cloud = _cloud(cloud, "cloud")
    toward = None if toward is None else _vector(toward, "toward")
    xy = cloud[:, :2]
    try:
        footprint = ConvexHull(xy)
    except QhullError:
        raise InputError(
            "the cloud's footprint has no area (its points lie on one line or one point seen from above)"
        ) from None
    hull = xy[footprint.vertices]
    edges = np.diff(np.vstack([hull, hull[:1]]), axis=0)
    best = None
    for angle in np.unique(np.round(np.arctan2(edges[:, 1], edges[:, 0]) % (np.pi / 2), 9)):
        u = np.array([np.cos(angle), np.sin(angle)])
        v = np.array([-u[1], u[0]])
        lo, hi = np.array([hull @ u, hull @ v]).min(axis=1), np.array([hull @ u, hull @ v]).max(axis=1)
        area = float(np.prod(hi - lo))
        if best is None or area < best[0]:
            best = (area, u, v, lo, hi)
    _, u, v, lo, hi = best
    mid = (lo + hi) / 2
    z_lo, z_hi = float(cloud[:, 2].min()), float(cloud[:, 2].max())
    if z_hi <= z_lo:
        raise InputError(f"the cloud has no height: every point at z = {z_lo} m")
    middle = mid[0] * u + mid[1] * v
    footprint_half = (hi - lo) / 2
    reach = float(np.linalg.norm(hull - middle, axis=1).max())
    is_round = footprint.volume >= ROUND_FOOTPRINT * np.pi * reach**2  # ConvexHull.volume: the area in 2-D
    if is_round:
        bearing = toward[:2] - middle if toward is not None else np.zeros(2)
        u = bearing / np.linalg.norm(bearing) if np.linalg.norm(bearing) > 1e-9 else np.array([1.0, 0.0])
        v = np.array([-u[1], u[0]])
        footprint_half = np.full(2, footprint_half.max())
    axes = np.column_stack([[*u, 0.0], [*v, 0.0], [0.0, 0.0, 1.0]])
    centre = np.array([*middle, (z_lo + z_hi) / 2])
    return UprightBox(centre, axes, np.array([*footprint_half, (z_hi - z_lo) / 2]), round=is_round)


def box_faces(box: UprightBox) -> list[Face]:
    """Every face of ``box`` but the bottom: the four sides, ``(0, 1), (0, -1), (1, 1), (1, -1)``, or a round
    box's 360 / :data:`RADIAL_STEP_DEG` radial sides from its first axis counter-clockwise; then the top."""
    _check_box(box)
    if box.round:
        sides = [_radial_face(box, k) for k in range(round(360.0 / RADIAL_STEP_DEG))]
    else:
        sides = [
            Face(
                (axis, sign), box.centre + sign * box.axes[:, axis] * box.half[axis], sign * box.axes[:, axis]
            )
            for axis, sign in ((0, 1), (0, -1), (1, 1), (1, -1))
        ]
    return [*sides, _top_face(box)]


def faces_near(box: UprightBox, point: ArrayLike) -> list[Face]:
    """The faces of ``box`` at ``point`` (3,) [m]: one or two, never the bottom.

    The face whose normalised coordinate ``|local| / half`` is largest, then the next one when it reaches
    :data:`EDGE_FRACTION` of it (P near an edge). A point below the box's middle is offered at its nearest
    side. On a round box: the top where P is over it, else the radial side nearest P's bearing, and the other
    of the two when within :data:`EDGE_FRACTION`.
    """
    _check_box(box)
    point = _vector(point, "point")
    local = box.axes.T @ (point - box.centre) / box.half
    if box.round:  # the top where P is over it, else the radial side nearest P's bearing (and the top)
        lateral = float(np.hypot(local[0], local[1]))
        step = round(np.degrees(np.arctan2(local[1], local[0])) / RADIAL_STEP_DEG)
        side = _radial_face(box, step % round(360.0 / RADIAL_STEP_DEG))
        if local[2] > lateral:
            return [_top_face(box), side] if lateral >= EDGE_FRACTION * local[2] else [_top_face(box)]
        return [side, _top_face(box)] if local[2] >= EDGE_FRACTION * lateral else [side]
    order = [k for k in np.argsort(-np.abs(local)) if not (k == 2 and local[k] < 0)]
    faces = []
    for rank, axis in enumerate(order[:2]):
        if rank == 1 and abs(local[axis]) < EDGE_FRACTION * abs(local[order[0]]):
            break
        sign = 1.0 if local[axis] >= 0 else -1.0
        normal = sign * box.axes[:, axis]
        faces.append(Face((int(axis), int(sign)), box.centre + normal * box.half[axis], normal))
    return faces


def surface_point(
    cloud: ArrayLike, centre: ArrayLike, normal: ArrayLike, *, radius: float = SURFACE_RADIUS
) -> np.ndarray:
    """The part's own surface on the line through a face's ``centre`` (3,) [m] along its unit ``normal`` (3,).

    The outermost point of ``cloud`` (n, 3) [m] within ``radius`` [m] of the line, moved onto it; ``centre``
    itself when no point is that close. A face recessed inside its box (the corner of an L) is found where it
    is, not at the box. Returns a new (3,) array.
    """
    cloud = _cloud(cloud, "cloud", fewest=1)
    centre, normal = _vector(centre, "centre"), _vector(normal, "normal")
    if abs(float(np.linalg.norm(normal)) - 1.0) > UNIT_TOL:
        raise InputError(
            f"normal must be a unit vector, got {normal.tolist()} (length {np.linalg.norm(normal)})"
        )
    if not (np.isfinite(radius) and radius > 0):
        raise InputError(f"radius must be finite and > 0 [m], got {radius!r}")
    offsets = cloud - centre
    along = offsets @ normal
    lateral = np.linalg.norm(offsets - np.outer(along, normal), axis=1)
    near = lateral < radius
    return centre + float(along[near].max()) * normal if near.any() else centre.copy()


def joint_places(
    clouds: tuple[ArrayLike, ArrayLike],
    points: Sequence[tuple[ArrayLike, ArrayLike]],
    *,
    parts: tuple[str, str] = ("held", "target"),
) -> list[JointPlaces]:
    """The places to try for one joint (j, k), in order, each pair of faces once.

    Parameters
    ----------
    clouds : ((n, 3) float, (k, 3) float)
        The clouds [m] of the parts at j (held: the side that is brought) and at k (the target).
    points : sequence of ((3,) float, (3,) float)
        P on each of the two parts [m], one pair per plan of Algorithm 2, best first (at least one).
    parts : (str, str)
        The two parts' names, for the places.

    Returns
    -------
    list of (SurfacePlace, SurfacePlace)
        For each P in order: every pair of its faces (:func:`faces_near`) on both parts; then the first P's
        faces on the held part with every face of the target part (:func:`box_faces`), nearest the first P
        first. A pair of face keys is offered once: at most ``4 len(points) + 2 len(box_faces(target))``.
        The boxes are fitted once, a round one's first axis towards the first P.
    """
    if len(clouds) != 2 or len(parts) != 2:
        raise InputError(f"a joint has two sides: got {len(clouds)} clouds and {len(parts)} part names")
    if len(points) < 1 or any(len(pair) != 2 for pair in points):
        raise InputError("points must be one or more pairs (P on the held part, P on the target part)")
    clouds = tuple(_cloud(c, f"clouds[{side}]") for side, c in enumerate(clouds))
    points = [tuple(_vector(p, f"points[{i}]") for p in pair) for i, pair in enumerate(points)]
    first = points[0]
    boxes = [upright_box(clouds[side], toward=first[side]) for side in (0, 1)]
    places, tried = [], set()
    for pair in [*points, None]:
        sides = []
        for side in (0, 1):
            if pair is not None:
                faces = faces_near(boxes[side], pair[side])
            elif side == 0:
                faces = faces_near(boxes[side], first[side])
            else:  # then every other face of the target part, nearest the first P first
                faces = sorted(box_faces(boxes[side]), key=lambda f: np.linalg.norm(f.centre - first[side]))
            sides.append(
                [
                    SurfacePlace(parts[side], key, surface_point(clouds[side], centre, normal), normal)
                    for key, centre, normal in faces
                ]
            )
        for held in sides[0]:
            for target in sides[1]:
                if (held.key, target.key) not in tried:
                    tried.add((held.key, target.key))
                    places.append((held, target))
    return places


def construction_places(
    construction: Construction, clouds: Mapping[str, ArrayLike]
) -> list[tuple[JointPlaces, ...]]:
    """The places to try for a construction with unknown attachments: one entry per place, a pair per joint.

    Parameters
    ----------
    construction : Construction
        From :func:`toolmacgyver.planner.rank` without attachments: its plans hold P for every joint.
    clouds : mapping part name -> (n, 3) float
        The parts' clouds [m], in the frame of the ranking's (every part of the construction).

    Returns
    -------
    list of tuples of (SurfacePlace, SurfacePlace)
        Joints in the order of the plans' joints. One joint (m = 2): :func:`joint_places`, in its order. More:
        every combination of each joint's places, the combinations whose places are earliest in their lists
        (least sum of indices) first, ties in lexicographic order.
    """
    if not isinstance(construction, Construction):
        raise InputError(f"construction must be a planner Construction, got {type(construction).__name__}")
    plans = construction.plans
    if not plans or not plans[0].joints:
        raise InputError(f"construction {'+'.join(construction.parts)} has no joints to place")
    missing = [p for p in construction.parts if p not in clouds]
    if missing:
        raise InputError(f"no cloud for part(s) {', '.join(missing)}; clouds are given for {sorted(clouds)}")
    per_joint = []
    for number, joint in enumerate(plans[0].joints):
        j, k = joint.components
        if any(len(plan.joints) <= number or plan.joints[number].components != (j, k) for plan in plans):
            raise InputError(
                f"the plans of {'+'.join(construction.parts)} do not share joint {number} {(j, k)}"
            )
        points = [tuple(np.asarray(p) for p in plan.joints[number].points_part) for plan in plans]
        parts = (construction.parts[j], construction.parts[k])
        per_joint.append(joint_places((clouds[parts[0]], clouds[parts[1]]), points, parts=parts))
    order = sorted(
        itertools.product(*(range(len(places)) for places in per_joint)), key=lambda i: (sum(i), i)
    )
    return [tuple(places[i] for places, i in zip(per_joint, index, strict=True)) for index in order]


# -- helpers -----------------------------------------------------------------------------------------------


def _top_face(box: UprightBox) -> Face:
    return Face((2, 1), box.centre + box.axes[:, 2] * box.half[2], box.axes[:, 2].copy())


def _radial_face(box: UprightBox, k: int) -> Face:
    """The ``k``-th side of a round box: outward along the box's first axis turned by k RADIAL_STEP_DEG about
    +z, at the footprint's radius (the box's half width)."""
    angle = np.radians(k * RADIAL_STEP_DEG)
    u, v = box.axes[:, 0], box.axes[:, 1]
    normal = np.cos(angle) * u + np.sin(angle) * v
    return Face((3, k), box.centre + normal * box.half[0], normal)


def _check_box(box: UprightBox) -> None:
    if not isinstance(box, UprightBox):
        raise InputError(f"box must be an UprightBox (see upright_box), got {type(box).__name__}")


def _readonly(array: np.ndarray) -> np.ndarray:
    array.setflags(write=False)
    return array


def _vector(value: ArrayLike, what: str) -> np.ndarray:
    """``value`` as a finite (3,) float array (a float64 array given is not copied)."""
    try:
        out = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise InputError(f"{what} must be 3 numbers, got {value!r}") from None
    if out.shape != (3,) or not np.all(np.isfinite(out)):
        raise InputError(f"{what} must be 3 finite numbers, got shape {out.shape}: {out.tolist()}")
    return out


def _cloud(value: ArrayLike, what: str, *, fewest: int = 3) -> np.ndarray:
    """``value`` as a finite (n, 3) float array with n >= ``fewest`` (a float array given is not copied)."""
    try:
        out = np.asarray(value)
        if not np.issubdtype(out.dtype, np.floating):
            out = out.astype(float)
    except (TypeError, ValueError):
        raise InputError(f"{what} must be an (n, 3) array of numbers") from None
    if out.ndim != 2 or out.shape[1] != 3 or len(out) < fewest:
        raise InputError(f"{what} must be an (n, 3) array with n >= {fewest}, got shape {out.shape}")
    if not np.all(np.isfinite(out)):
        raise InputError(f"{what} has {int(np.sum(~np.isfinite(out)))} non-finite coordinate(s)")
    return out
