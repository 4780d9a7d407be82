"""The imagined tool: a construction as perception alone tells it, put together as the arm would build it.

Nothing here reads the scenario's parts or the simulation: the parts are their perceived point clouds (world
frame, where they lay when the camera looked), their masses are volume times an assumed density, and with known
attachments the joint is at the told magnets (positions, axes, polarities and ratings, paper section V.B: a
robot looks them up in a library of its parts).

The arm builds a two-part tool by bringing the grasp part (component 0, the handle) to the other part where it
lies: the handle's magnet onto the head's, their outward axes opposed. The imagined tool is put together the
same way: the head stays where it was seen and the handle's cloud is turned by the smallest rotation that
opposes the axes and moved so the magnets meet.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

from .. import rotations
from ..errors import InputError
from ..physics import pull_off_load

#: Density [kg/m^3] assumed for a part whose material is not known: dry softwood (pine 400-600). The camera
#: sees shape, not mass; a robot that knows its parts' materials passes their densities.
DEFAULT_DENSITY = 600.0
#: Side [m] of the grid cells of the imagined solids (:func:`columns`).
COLUMN_CELL = 0.005
#: The arm holds a handle this far [m] in from its free end (the end away from the joint) for a test, as
#: :func:`toolmacgyver.control.primitives.pick_tool` does.
GRIP_INSET = 0.03
#: [m/s^2]
GRAVITY = 9.81


@dataclass(frozen=True)
class ImaginedJoint:
    """Where the imagined parts are joined, after assembly (world frame of the perception).

    ``point`` (3,) [m] where the magnets meet; ``axis`` (3,) the head's outward magnet axis there (the handle's
    is its opposite); ``rating`` [N] the weaker magnet's strength (None: not known); ``like_poles``: the told
    polarities are the same, so the magnets repel and the joint cannot be made (None: not known). ``rigid``:
    no joint at all, the handle and the head are one part used whole (:func:`imagine_whole`), cut at
    ``point`` square to ``axis``, which points from the handle to the head.
    """

    point: np.ndarray
    axis: np.ndarray
    rating: float | None
    like_poles: bool | None
    rigid: bool = False


def columns(points: np.ndarray, cell: float = COLUMN_CELL) -> tuple[np.ndarray, np.ndarray]:
    """The solid a part's cloud (n, 3) [m, world] stands for, as boxes: ``(centres (k, 3), half sizes (k, 3))``.

    A part lies on the table and the cameras see it from above and around, so what is under its highest
    surface is taken to be solid down to its lowest point (a 2.5D completion, as of a heightmap): the points
    are binned into vertical columns of ``cell`` x ``cell``, each from the part's lowest point up to the
    column's highest. A column spans its whole cell towards a neighbouring column and stops at its points on
    a side with none (the outline). A concave outline (an L, a hook) stays concave, unlike a convex hull; a
    cup's inside stays open from above.
    """
    points = np.asarray(points, dtype=float)
    floor = float(points[:, 2].min())
    keys = np.floor(points[:, :2] / cell).astype(np.int64)
    cells, inverse = np.unique(keys, axis=0, return_inverse=True)
    inverse = inverse.ravel()
    count = len(cells)
    lo = np.full((count, 3), np.inf)
    hi = np.full((count, 3), -np.inf)
    np.minimum.at(lo, inverse, points)
    np.maximum.at(hi, inverse, points)
    occupied = {tuple(k) for k in cells.tolist()}
    for axis in (0, 1):
        step = np.eye(2, dtype=np.int64)[axis]
        below = np.array([tuple(k) in occupied for k in (cells - step).tolist()])
        above = np.array([tuple(k) in occupied for k in (cells + step).tolist()])
        lo[below, axis] = cells[below, axis] * cell
        hi[above, axis] = (cells[above, axis] + 1) * cell
    lo[:, 2] = floor
    hi = np.maximum(hi, lo + 1e-4)  # a column of one point still has a width
    return 0.5 * (lo + hi), 0.5 * (hi - lo)


@dataclass(frozen=True)
class ImaginedTool:
    """A two-part tool as perceived, assembled: each part's cloud as seen (``seen[part]`` (n, 3) [m], world
    frame at perception) and where assembly puts it (``placed[part]``: rotation (3, 3) and translation (3,),
    seen -> assembled; the head's is the identity), the handle first.

    Each part's solid is :func:`columns` of its cloud; ``density`` [kg/m^3] gives its mass.
    """

    handle: str
    head: str
    seen: dict[str, np.ndarray]
    placed: dict[str, tuple[np.ndarray, np.ndarray]]
    joint: ImaginedJoint
    density: float = DEFAULT_DENSITY

    @cached_property
    def points(self) -> dict[str, np.ndarray]:
        """Each part's cloud (n, 3) [m] where assembly puts it."""
        return {part: self.seen[part] @ r.T + t for part, (r, t) in self.placed.items()}

    @cached_property
    def solids(self) -> dict[str, tuple[np.ndarray, np.ndarray]]:
        """Each part's :func:`columns` (centres, half sizes), in its seen frame (place them with ``placed``)."""
        return {part: columns(self.seen[part]) for part in self.parts}

    @property
    def parts(self) -> tuple[str, str]:
        return (self.handle, self.head)

    def corners(self, part: str) -> np.ndarray:
        """The corners (2k, 3) [m] of ``part``'s solid where assembly puts it: its :func:`outline_corners`
        at its lowest and highest point (for a block, its 8 corners)."""
        seen = self.seen[part]
        outline = outline_corners(seen)
        low, high = float(seen[:, 2].min()), float(seen[:, 2].max())
        corners = np.vstack([np.column_stack([outline, np.full(len(outline), z)]) for z in (low, high)])
        rotation, translation = self.placed[part]
        return corners @ rotation.T + translation

    def mass(self, part: str) -> float:
        """[kg] ``density`` times the volume of ``part``'s solid."""
        halves = self.solids[part][1]
        return float(self.density * 8.0 * np.prod(halves, axis=1).sum())

    @cached_property
    def handle_axis(self) -> np.ndarray:
        """The handle's long axis (3,), unit, pointing from its free end to the joint."""
        points = self.points[self.handle]
        centre = points.mean(axis=0)
        axis = np.linalg.eigh(np.cov((points - centre).T))[1][:, 2]
        return axis if (self.joint.point - centre) @ axis > 0 else -axis

    @cached_property
    def grip(self) -> np.ndarray:
        """(3,) [m] the point on the handle's axis :data:`GRIP_INSET` in from its free end."""
        points = self.points[self.handle]
        centre = points.mean(axis=0)
        back = float(((points - centre) @ -self.handle_axis).max())
        return centre - max(back - GRIP_INSET, 0.0) * self.handle_axis


def imagine(
    construction,
    clouds: dict[str, np.ndarray],
    attachments: dict[str, list] | None,
    *,
    place=None,
    density: float = DEFAULT_DENSITY,
) -> ImaginedTool:
    """The imagined two-part tool of ``construction`` from the perceived ``clouds`` (part -> (n, 3) [m]).

    Known attachments: ``attachments`` (part -> [:class:`~toolmacgyver.planner.Attachment`], world frame) and
    the magnets the ranking chose. Unknown: ``place`` gives the joint, ``((held point, held axis), (target
    point, target axis))`` [m, world], and rating and polarity are not known.

    Raises
    ------
    InputError
        For a construction that is not of two parts, or a missing cloud or attachment.
    """
    parts = tuple(construction.parts)
    if len(parts) != 2:
        raise InputError(f"imagine: only two-part tools are imagined; got {'+'.join(parts)}")
    for part in parts:
        if part not in clouds:
            raise InputError(f"imagine: no perceived cloud of part {part!r}; clouds of: {', '.join(clouds)}")
    handle, head = parts
    rating = like = None
    if place is None:
        if not attachments:
            raise InputError("imagine: known attachments need the told magnets (attachments=...)")
        joint = construction.plans[0].joints[0]
        indices = dict(zip(joint.components, joint.attachments, strict=True))
        if indices.get(0) is None or indices.get(1) is None:
            raise InputError(f"imagine: {'+'.join(parts)} has a part without magnets (e_att = inf)")
        held, target = attachments[handle][indices[0]], attachments[head][indices[1]]
        (held_point, held_axis), (target_point, target_axis) = (
            (held.position, held.axis),
            (target.position, target.axis),
        )
        rating = float(min(held.strength, target.strength))
        like = held.polarity == target.polarity
    else:
        (held_point, held_axis), (target_point, target_axis) = place
    held_point, target_point = np.asarray(held_point, float), np.asarray(target_point, float)
    held_axis = _unit(held_axis)
    target_axis = _unit(target_axis)
    turn = _rotation_between(held_axis, -target_axis)
    return ImaginedTool(
        handle,
        head,
        {part: np.asarray(clouds[part], float) for part in parts},
        {handle: (turn, target_point - turn @ held_point), head: (np.eye(3), np.zeros(3))},
        ImaginedJoint(target_point, target_axis, rating, like),
        density,
    )


def imagine_whole(
    part: str, cloud: np.ndarray, *, density: float = DEFAULT_DENSITY
) -> tuple[ImaginedTool, ImaginedTool]:
    """A part used whole as the tool (tool substitution), imagined both ways it can be held: its perceived
    ``cloud`` (n, 3) [m] cut where its width changes (:func:`toolmacgyver.planner.cut_at_change`, as a handle
    meets a bowl or a head), held by one side and working with the other, each way round. The two sides are
    named ``"PART:handle"`` and ``"PART:head"``; nothing moves them (``placed`` is the identity) and the
    joint between them is ``rigid``.

    Raises
    ------
    InputError
        For a cloud of fewer than 8 points or not (n, 3) and finite.
    """
    from ..planner import cut_at_change

    points = np.asarray(cloud, dtype=float)
    point, axis = cut_at_change(points)
    ahead = (points - point) @ axis >= 0.0
    tools = []
    for head_side, towards_head in ((ahead, axis), (~ahead, -axis)):
        handle, head = f"{part}:handle", f"{part}:head"
        still = (np.eye(3), np.zeros(3))
        tools.append(
            ImaginedTool(
                handle,
                head,
                {handle: points[~head_side], head: points[head_side]},
                {handle: still, head: still},
                ImaginedJoint(point, towards_head, None, False, rigid=True),
                density,
            )
        )
    return tools[0], tools[1]


def _rotation_between(u: np.ndarray, v: np.ndarray) -> np.ndarray:
    """The smallest rotation (3, 3) taking unit ``u`` to unit ``v`` (a half turn about an axis square to
    ``u`` when they are opposite)."""
    axis, cos = np.cross(u, v), float(np.clip(u @ v, -1.0, 1.0))
    if np.linalg.norm(axis) < 1e-9:
        if cos > 0:
            return np.eye(3)
        axis = np.cross(u, [1.0, 0.0, 0.0])
        if np.linalg.norm(axis) < 1e-6:
            axis = np.cross(u, [0.0, 1.0, 0.0])
    return rotations.matrix_from_axis_angle(axis / np.linalg.norm(axis), float(np.arccos(cos)))


def _unit(vector) -> np.ndarray:
    vector = np.asarray(vector, dtype=float)
    return vector / np.linalg.norm(vector)


def static_joint_load(
    tool: ImaginedTool, payload: float = 0.0, payload_at: np.ndarray | None = None
) -> float:
    """The joint's pull-off-equivalent load [N] (:func:`toolmacgyver.physics.pull_off_load`) while the hand
    holds the assembled tool still as it was built (the head as it lay), carrying ``payload`` [kg] at
    ``payload_at`` (3,) [m] on the head (default: the head's centre): the joint bears the weight of the head
    and its load, and the moment of that weight about the joint."""
    centres, halves = tool.solids[tool.head]
    volumes = 8.0 * np.prod(halves, axis=1)
    head_mass = tool.mass(tool.head)
    head_centre = (centres * volumes[:, None]).sum(axis=0) / volumes.sum()
    at = head_centre if payload_at is None else np.asarray(payload_at, float)
    mass = head_mass + payload
    centre = (head_mass * head_centre + payload * at) / mass
    force = np.array([0.0, 0.0, -GRAVITY * mass])
    return pull_off_load(force, np.cross(centre - tool.joint.point, force))


def outline_corners(points: np.ndarray, cell: float = COLUMN_CELL) -> np.ndarray:
    """The corners (k, 2) [m] of a part's outline seen from above: the boundary of the cells of ``cell``
    its cloud (n, 3) [m] occupies, traced as a polygon and simplified to within one cell (Douglas-Peucker).
    A box gives its 4 corners, an L its 6, a disc a polygon of a few; the corners of the part's mesh, as a
    test aiming by them (:func:`toolmacgyver.tasks.hammer.geometry.strike_face`) would see them."""
    keys = np.floor(np.asarray(points, float)[:, :2] / cell).astype(np.int64)
    occupied = {tuple(k) for k in np.unique(keys, axis=0).tolist()}
    edges: dict[tuple[int, int], list[tuple[int, int]]] = {}
    for i, j in occupied:  # each cell side with no cell beyond it, as a directed edge (counter-clockwise)
        for (di, dj), (a, b) in (
            ((0, -1), ((i, j), (i + 1, j))),
            ((1, 0), ((i + 1, j), (i + 1, j + 1))),
            ((0, 1), ((i + 1, j + 1), (i, j + 1))),
            ((-1, 0), ((i, j + 1), (i, j))),
        ):
            if (i + di, j + dj) not in occupied:
                edges.setdefault(a, []).append(b)
    loops = []
    while edges:
        start = next(iter(edges))
        loop, at = [start], start
        while True:
            nxt = edges[at].pop()
            if not edges[at]:
                del edges[at]
            if nxt == start:
                break
            loop.append(nxt)
            at = nxt
            if at not in edges:
                break
        loops.append(loop)
    outer = max(loops, key=len)
    polygon = np.asarray(outer, dtype=float) * cell
    return _simplify_closed(polygon, cell)


def _simplify_closed(polygon: np.ndarray, tolerance: float) -> np.ndarray:
    """Douglas-Peucker on a closed polygon (k, 2), split at the two vertices farthest apart; then any vertex
    within ``tolerance`` of the line through its neighbours (the split points among them) is dropped."""
    far = int(np.argmax(np.linalg.norm(polygon - polygon[0], axis=1)))
    first = _simplify(polygon[: far + 1], tolerance)
    second = _simplify(np.vstack([polygon[far:], polygon[:1]]), tolerance)
    corners = list(np.vstack([first[:-1], second[:-1]]))
    changed = True
    while changed and len(corners) > 3:
        changed = False
        for k in range(len(corners)):
            a, b, c = corners[k - 1], corners[k], corners[(k + 1) % len(corners)]
            if _distance_to_line(b, a, c) <= tolerance:
                del corners[k]
                changed = True
                break
    return np.asarray(corners)


def _distance_to_line(point: np.ndarray, a: np.ndarray, b: np.ndarray) -> float:
    direction, offset = b - a, point - a
    length = float(np.linalg.norm(direction))
    if length < 1e-12:
        return float(np.linalg.norm(offset))
    return abs(float(offset[0] * direction[1] - offset[1] * direction[0])) / length


def _simplify(line: np.ndarray, tolerance: float) -> np.ndarray:
    if len(line) <= 2:
        return line
    a, b = line[0], line[-1]
    direction = b - a
    length = np.linalg.norm(direction)
    offsets = line - a
    if length < 1e-12:
        distances = np.linalg.norm(offsets, axis=1)
    else:
        distances = np.abs(offsets[:, 0] * direction[1] - offsets[:, 1] * direction[0]) / length
    k = int(np.argmax(distances))
    if distances[k] <= tolerance:
        return np.vstack([a, b])
    return np.vstack([_simplify(line[: k + 1], tolerance)[:-1], _simplify(line[k:], tolerance)])
