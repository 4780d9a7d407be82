"""Where the arm joins the parts of a construction: a :data:`Place` per way to try it, a :class:`JointPlace`
per joint, an :class:`AttachPoint` per side, in the frames the motion primitives take them in.

Known attachments: the magnets the ranking chose (one place). Unknown attachments (paper, section V.B): the
faces around the candidate attachment points P of every alignment, in the planner's order
(:func:`toolmacgyver.planner.places.construction_places`).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np

from ..planner.places import box_faces, construction_places, surface_point, upright_box


@dataclass(frozen=True)
class AttachPoint:
    """Where one side of a joint attaches: a magnet index (known) or a point and outward axis (unknown).

    Attributes
    ----------
    part : str
        The part it is on.
    point : int or (3,) float
        A magnet index of the part, or a point [m] (world frame, or the part's body frame after
        :meth:`in_body_frame`).
    axis : (3,) float or None
        The outward unit axis at ``point``, same frame; None for a magnet index.
    role : str
        ``"held"`` (the side the arm brings) or ``"target"`` (the side lying on the table): names the record.
    """

    part: str
    point: Any
    axis: np.ndarray | None
    role: str

    def in_body_frame(self, env) -> AttachPoint:
        """A world point and axis (unknown attachments) in the body frame of ``self.part`` at its pose now;
        a magnet index (known attachments) as it is."""
        if isinstance(self.point, int | np.integer):
            return self
        from ..control import Pose

        position, quat_wxyz = env.part_pose(self.part)
        rotation = Pose(position, quat_wxyz).rotation
        axis = None if self.axis is None else rotation.T @ self.axis
        return AttachPoint(self.part, rotation.T @ (np.asarray(self.point) - position), axis, self.role)

    def in_world(self, env) -> AttachPoint:
        """A magnet index (known attachments) as its world point and outward axis in the scene now; a world
        point (unknown attachments) as it is."""
        if not isinstance(self.point, int | np.integer):
            return self
        data = env.mj_data
        site = env.mj_model.site(env.parts[self.part].magnet_sites[int(self.point)]).id
        return AttachPoint(
            self.part, data.site_xpos[site].copy(), data.site_xmat[site].reshape(3, 3)[:, 2].copy(), self.role
        )

    def describe(self) -> dict[str, Any]:
        """``{role}_magnet``, or ``{role}_point`` and ``{role}_axis``: the keys of an attempt's record."""
        if isinstance(self.point, int | np.integer):
            return {f"{self.role}_magnet": int(self.point)}
        return {
            f"{self.role}_point": np.asarray(self.point).tolist(),
            f"{self.role}_axis": None if self.axis is None else np.asarray(self.axis).tolist(),
        }


class JointPlace(NamedTuple):
    """One joint (j, k) of a construction: the side on the part at component j (``held``, brought by the arm)
    and the side on the part at k (``target``)."""

    held: AttachPoint
    target: AttachPoint


#: A side of a place is at a magnet found by an earlier attempt when its point is within FOUND_RADIUS [m] of
#: where that magnet was and its axis within FOUND_ANGLE_DEG [deg] of the magnet's (the same face of the part:
#: two faces of a part's box are at least its smallest half width apart, and square to each other).
FOUND_RADIUS = 0.01
FOUND_ANGLE_DEG = 30.0

Place = tuple[JointPlace, ...]
"""One way to build a construction: a :class:`JointPlace` per joint, in the order of the plans' joints (the
first joins the grasp part, component 0)."""


def places(seen, construction, attachments: str) -> list[Place]:
    """The places to build ``construction`` at, in the order to try them.

    Parameters
    ----------
    seen : Perception
        The perceived parts (``seen.clouds``: part -> (n, 3) [m], world frame).
    construction : Construction
        A ranked construction of those parts.
    attachments : "known" or "unknown"
        Known: one place, the magnets the ranking chose at each joint. Unknown: the faces of the parts around
        each candidate attachment point P, on the parts' surfaces (world frame), as
        :func:`toolmacgyver.planner.places.construction_places` orders them; each pair of faces once.
    """
    if attachments == "known":
        parts = construction.parts
        return [
            tuple(
                JointPlace(
                    AttachPoint(parts[joint.components[0]], int(joint.attachments[0]), None, "held"),
                    AttachPoint(parts[joint.components[1]], int(joint.attachments[1]), None, "target"),
                )
                for joint in construction.plans[0].joints
            )
        ]
    return [
        tuple(
            JointPlace(
                AttachPoint(held.part, held.point, held.normal, "held"),
                AttachPoint(target.part, target.point, target.normal, "target"),
            )
            for held, target in place
        )
        for place in construction_places(construction, seen.clouds)
    ]


def found_magnets(place: Place) -> list[tuple[str, np.ndarray, np.ndarray]]:
    """``(part, point, axis)`` of every side of ``place`` (world frame, unknown attachments): where an attempt
    whose magnets engaged (or repelled, like poles) found a magnet on each part."""
    return [
        (side.part, np.asarray(side.point, dtype=float), np.asarray(side.axis, dtype=float))
        for joint in place
        for side in joint
        if side.axis is not None
    ]


def prefer_found(
    places_to_try: Sequence[Place], found: Mapping[str, Sequence[tuple[np.ndarray, np.ndarray]]]
) -> list[Place]:
    """``places_to_try`` with those whose sides lie at magnets already found first (see :func:`found_magnets`).

    A magnet that engaged or repelled at a face of a part when the part was tried in one construction is
    still there when the same part is tried in another: the places with more sides at a found magnet come
    first, otherwise in the planner's order (a stable sort). ``found``: part -> [(point (3,), axis (3,))]
    [m, world frame]. Known attachments (magnet indices) are left as they are.
    """
    cos_angle = np.cos(np.radians(FOUND_ANGLE_DEG))

    def at_found(side: AttachPoint) -> bool:
        if side.axis is None:
            return False
        point, axis = np.asarray(side.point, dtype=float), np.asarray(side.axis, dtype=float)
        return any(
            np.linalg.norm(point - where) <= FOUND_RADIUS and float(axis @ facing) >= cos_angle
            for where, facing in found.get(side.part, ())
        )

    return sorted(places_to_try, key=lambda place: -sum(at_found(s) for joint in place for s in joint))


#: A seen magnet's axis is taken as the normal of its part's box face when within SNAP_ANGLE_DEG [deg] of it
#: (a flat face's normal is better known from the whole face than from a disc of a few hundred pixels).
SNAP_ANGLE_DEG = 20.0


def seen_magnets(clouds: Mapping[str, np.ndarray], magnets: Mapping[str, Sequence]) -> dict[str, list]:
    """``part -> [(point (3,), axis (3,))]`` [m, world frame] of the magnets seen on each part
    (:class:`toolmacgyver.segmentation.magnets.SeenMagnet`), each axis snapped to its part's box face
    (:data:`SNAP_ANGLE_DEG`, :func:`toolmacgyver.planner.places.box_faces`; a round part's is kept). Parts
    without a seen magnet are left out."""
    cos_snap = np.cos(np.radians(SNAP_ANGLE_DEG))
    out: dict[str, list] = {}
    for part, seen in magnets.items():
        if not seen:
            continue
        box = upright_box(np.asarray(clouds[part], dtype=float))
        normals = [] if box.round else [face.normal for face in box_faces(box)]
        listed = []
        for magnet in seen:
            axis = np.asarray(magnet.axis, dtype=float)
            best = max(normals, key=lambda n: float(n @ axis), default=None)
            if best is not None and float(best @ axis) >= cos_snap:
                axis = np.asarray(best, dtype=float)
            listed.append((np.asarray(magnet.point, dtype=float), axis))
        out[part] = listed
    return out


def by_seen_magnets(ordered: list[tuple[int, Any]], magnets: Mapping[str, Sequence]) -> list[tuple[int, Any]]:
    """``ordered`` (rank index, construction) with the constructions whose parts all show a magnet first, then
    those with one part without, and so on, each in the ranking's order (a stable sort): a part that shows no
    magnet from any side has none where it can be joined, or one out of view."""
    return sorted(ordered, key=lambda item: sum(not magnets.get(part) for part in item[1].parts))


def places_to_try(seen, construction, attachments: str, found, magnets=None) -> list[Place]:
    """:func:`places` of ``construction`` with what earlier attempts found (unknown attachments, one joint).

    When both parts of the joint show magnets (``magnets``: part -> [(point, axis)], :func:`seen_magnets`),
    only the pairs of those are tried, the least turn of the held part first, then nearest the planner's
    first place (the paper's P): the cameras saw every side of both parts, so their other faces have no
    magnet to try (measured: where a pair of seen magnets did not engage, the hammer's C + D facing the
    same way, 40 blind places after it never engaged either). A magnet seen on one part only is offered with
    every face of the other, as a found one is.

    A magnet found on a part (``found``: part -> [(point (3,), axis (3,))], world frame, see
    :func:`found_magnets`) is still there: besides the planner's places, it is offered with every face of the
    other part of the joint (:func:`toolmacgyver.planner.places.box_faces`, on that part's surface) and with
    the magnets found on it. Places with more sides at found magnets come first (:func:`prefer_found`), then
    the planner's places before these; a place that repeats one already listed is left out.
    """
    planned = places(seen, construction, attachments)
    if attachments == "known":
        return planned
    if magnets and planned and len(planned[0]) == 1:
        at_seen = _at_seen_magnets(planned[0][0], magnets)
        if at_seen:
            return prefer_found(at_seen, found)
        found = {part: [*found.get(part, ()), *magnets.get(part, ())] for part in {*found, *magnets}}
    return _blind_places(seen, planned, found)


def _blind_places(seen, planned: list[Place], found) -> list[Place]:
    """The planner's places with the magnets found (or seen on one part) offered with every face of the other."""
    if not found or not planned or len(planned[0]) != 1:
        return prefer_found(planned, found)
    first = planned[0][0]
    sides = {"held": first.held.part, "target": first.target.part}
    offered: dict[str, list[AttachPoint]] = {}
    for role, part in sides.items():
        cloud = np.asarray(seen.clouds[part], dtype=float)
        at_magnets = [AttachPoint(part, point, axis, role) for point, axis in found.get(part, ())]
        faces = [
            AttachPoint(part, surface_point(cloud, face.centre, face.normal), face.normal, role)
            for face in box_faces(upright_box(cloud))
        ]
        offered[role] = [at_magnets, faces]
    extra = []
    for held in offered["held"][0]:
        extra += [(JointPlace(held, target),) for target in offered["target"][0] + offered["target"][1]]
    for target in offered["target"][0]:
        extra += [(JointPlace(held, target),) for held in offered["held"][1]]
    listed = list(planned)
    for place in extra:
        if not any(_same_place(place, other) for other in listed):
            listed.append(place)
    return prefer_found(listed, found)


def _at_seen_magnets(first: JointPlace, magnets: Mapping[str, Sequence]) -> list[Place]:
    """Every pair of a magnet seen on the held part and one on the target part; empty unless both parts show
    one. Those the arm can join turning the held part least come first (:func:`held_turn`, as for tied
    configurations with known attachments: the spoon's B + D with D1, no turn, carried the beans in all 40
    tries, with D0, a half turn, in none of 17), then those nearest ``first`` (the planner's first place)."""
    held, target = first.held.part, first.target.part
    if not magnets.get(held) or not magnets.get(target):
        return []
    pairs = [
        (JointPlace(AttachPoint(held, hp, ha, "held"), AttachPoint(target, tp, ta, "target")),)
        for hp, ha in magnets[held]
        for tp, ta in magnets[target]
    ]

    def key(place: Place) -> tuple[float, float]:
        joint = place[0]
        distance = np.linalg.norm(joint.held.point - np.asarray(first.held.point)) + np.linalg.norm(
            joint.target.point - np.asarray(first.target.point)
        )
        return round(held_turn(None, place), 2), float(distance)

    return sorted(pairs, key=key)


def _same_place(a: Place, b: Place) -> bool:
    """Both places put each side of their one joint on the same face (within FOUND_RADIUS and
    FOUND_ANGLE_DEG)."""
    cos_angle = np.cos(np.radians(FOUND_ANGLE_DEG))
    for one, other in ((a[0].held, b[0].held), (a[0].target, b[0].target)):
        if one.part != other.part or one.axis is None or other.axis is None:
            return False
        if np.linalg.norm(np.asarray(one.point) - np.asarray(other.point)) > FOUND_RADIUS:
            return False
        if float(np.asarray(one.axis) @ np.asarray(other.axis)) < cos_angle:
            return False
    return True


#: Configurations of one construction (the same parts, other magnets) whose e_const differ by at most this
#: are a tie: the spoon's D has a magnet on each side of its cup and its two configurations differ by 0.01 or
#: less, which of them ranks first being the fits' noise, while distinct constructions differ by 1 or more.
TIE_E_CONST = 0.05


def held_turn(env, place: Place) -> float:
    """How far [rad] the arm must turn the held part about the vertical, from how it lies, to present the held
    side of ``place``'s first joint against the target side (their outward axes opposed, in the horizontal
    plane; known attachments: magnet indices, read where they are in ``env`` now; points, as seen, need no
    ``env``)."""
    joint = place[0]
    held, target = joint.held.in_world(env).axis, joint.target.in_world(env).axis
    if held is None or target is None:
        return 0.0
    a, b = np.asarray(held)[:2], -np.asarray(target)[:2]
    if np.linalg.norm(a) < 1e-9 or np.linalg.norm(b) < 1e-9:
        return 0.0
    return float(np.arccos(np.clip(a @ b / (np.linalg.norm(a) * np.linalg.norm(b)), -1.0, 1.0)))


def break_ties(ranking, turn) -> list[tuple[int, Any]]:
    """``(rank index, construction)`` in the order to try them: the ranking's, except that within a run of
    consecutive configurations of the same parts whose e_const are within :data:`TIE_E_CONST` of the run's
    first, the one whose held part must turn least (``turn(construction)`` [rad], :func:`held_turn`) comes
    first. The arm then joins the parts without turning the handle round, and holds the tool as it picked
    the handle up. The spoon, known attachments, seeds 0-19, both robots, before this order: B+D with D1,
    which needs no turn, carried the beans in all 40 tries, with D0, a half turn, in none of 17 (no beans,
    the scoop came off, or the magnets never engaged)."""
    ranked = list(enumerate(ranking))
    out: list[tuple[int, Any]] = []
    i = 0
    while i < len(ranked):
        first = ranked[i][1]
        j = i + 1
        while (
            j < len(ranked)
            and ranked[j][1].parts == first.parts
            and abs(float(ranked[j][1].e_const) - float(first.e_const)) <= TIE_E_CONST
        ):
            j += 1
        run = ranked[i:j]
        if len(run) > 1:
            run = sorted(run, key=lambda item: turn(item[1]))  # stable: the ranking's order among equal turns
        out += run
        i = j
    return out


def known_order(env, seen, ranking) -> list[tuple[int, Any]]:
    """The order the build tries a known-attachment ``ranking`` in: :func:`break_ties` with each
    configuration's :func:`held_turn` at its one place, read in ``env`` from the ``seen`` parts."""
    return break_ties(ranking, lambda c: held_turn(env, places(seen, c, "known")[0]))


def by_prediction(ordered: list[tuple[int, Any]], predictions: dict[int, Any]) -> list[tuple[int, Any]]:
    """``ordered`` ((rank index, construction)) sorted by their predictions' priority
    (:attr:`toolmacgyver.predict.Prediction.priority`; 1 for one not predicted), stably, with every
    construction of finite e_const before those of infinite (the loop stops at the first of those: a part
    without magnets has nothing to attach)."""

    def key(item: tuple[int, Any]) -> tuple[bool, int]:
        prediction = predictions.get(item[0])
        return (not math.isfinite(item[1].e_const), 1 if prediction is None else prediction.priority)

    return sorted(ordered, key=key)
