"""Magnets a camera can see on the parts: small unsaturated (nickel-plated) discs on wood, found in RGB-D
frames of the segmented parts (numpy and scipy only, so it runs on a real robot's frames too).

Unknown attachments (paper, section V.B) means the robot is not told where the magnets are. A person looking
at the parts sees them: a neodymium disc magnet is nickel-plated, a grey that stands out from painted or
bare wood. :func:`find_magnets` back-projects every pixel of that appearance (low saturation, not dark),
keeps those on a part (over its footprint, below its top) and clear of the table, groups them into discs,
and returns each disc's centre and outward axis, the part it is on and how many pixels and views saw it.
Nothing about polarity or strength is visible: those are still found by trying.

The axis is the normal of the disc's face: every pixel's surface normal (from its neighbours in the depth
image, turned towards the camera that saw it) is taken, and the direction most of the disc's pixels share
(within MODE_ANGLE_DEG) is its face's, pointing away from the part's centroid (a magnet faces out of its
part; a disc wider than the edge it sits on also shows its inner face). The disc's rim, whose normals are
square to the axis, is what a plain fit to the disc's points gets wrong: seen from 1 m a magnet is a few
hundred pixels, part of them its rim, and on an edge thinner than the disc (a 4 mm blade) much of them.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree

from ..errors import InputError
from .rgbd import RGBDFrame
from .scene_plane import Plane


@dataclass(frozen=True)
class MagnetAppearance:
    """What a magnet looks like in a colour image: its pixels' saturation ``(max - min) / max`` of the RGB
    values is at most ``max_saturation`` and their brightest channel at least ``min_value`` (0-255). Wood,
    painted or bare, is saturated (0.3-0.6); a grey table is not, which is why only pixels on a part count."""

    max_saturation: float = 0.15
    min_value: int = 40

    def __post_init__(self) -> None:
        if not 0.0 < self.max_saturation < 1.0:
            raise InputError(
                f"MagnetAppearance.max_saturation must be in (0, 1), got {self.max_saturation!r}"
            )
        if not 0 <= self.min_value < 255:
            raise InputError(f"MagnetAppearance.min_value must be in [0, 255), got {self.min_value!r}")

    def mask(self, rgb: np.ndarray) -> np.ndarray:
        """(H, W) bool: the pixels of ``rgb`` (H, W, 3) uint8 that look like a magnet."""
        colour = rgb.astype(np.float32)
        brightest, darkest = colour.max(axis=-1), colour.min(axis=-1)
        saturation = (brightest - darkest) / np.maximum(brightest, 1.0)
        return (saturation <= self.max_saturation) & (brightest >= self.min_value)


NICKEL = MagnetAppearance()

#: A pixel's point is on a part when, seen from above the table, it is within ON_PART [m] of the part's
#: footprint, and no higher than the part's top plus ON_PART ... A part's cloud from an overhead camera has
#: its sides completed down to the table from the top's outline, so the outline, not the sparse side, says
#: where the part is; and where something hid the top's edge (a parked Sawyer's hand above the hammer's C)
#: the outline falls short of the side by up to 1.5 cm, besides the disc standing 2 mm proud of it.
ON_PART = 0.02
#: ... and at least ABOVE_TABLE [m] above the table (a grey table meets the parts' bottom edges).
ABOVE_TABLE = 0.003
#: Points of one disc are linked when closer than LINK [m] (a few pixels at the inspection views' range).
LINK = 0.003
#: A disc is at least MIN_PIXELS pixels (over all views; a 12 mm magnet in full view of the simulator's
#: inspection views, 640 x 480 at 25 cm, is about a thousand, while a sliver behind an edge gives a poor centre
#: and axis) and at most MAX_EXTENT [m] across (larger grey patches are something else: a steel part, a
#: glare over a whole face).
MIN_PIXELS = 24
MAX_EXTENT = 0.04


@dataclass(frozen=True)
class SeenMagnet:
    """A magnet seen on ``part``: ``point`` (3,) [m], the centre of its disc where it meets the part's face
    (or of its visible face, where no face around it faces its way), and its outward unit ``axis`` (3,),
    world frame, from ``pixels`` pixels in ``views`` frames."""

    part: str
    point: np.ndarray
    axis: np.ndarray
    pixels: int
    views: int

    def to_dict(self) -> dict:
        return {
            "part": self.part,
            "point": np.round(self.point, 5).tolist(),
            "axis": np.round(self.axis, 4).tolist(),
            "pixels": self.pixels,
            "views": self.views,
        }


def find_magnets(
    frames: Sequence[RGBDFrame],
    clouds: Mapping[str, np.ndarray],
    table: Plane,
    *,
    appearance: MagnetAppearance = NICKEL,
) -> dict[str, list[SeenMagnet]]:
    """The magnets seen on each part in ``frames`` (colour frames, world-frame poses).

    Parameters
    ----------
    frames : sequence of RGBDFrame
        Views of the parts; each must have ``rgb``. Pixels without depth are skipped.
    clouds : mapping part -> (n, 3) float
        The parts' point clouds [m], world frame (as segmented, or completed down to the table).
    table : Plane
        The table the parts lie on (normal up).
    appearance : MagnetAppearance
        What a magnet's pixels look like.

    Returns
    -------
    dict part -> list of SeenMagnet
        Every part of ``clouds``, most pixels first (an empty list for a part with no magnet in view).
    """
    if any(frame.rgb is None for frame in frames):
        raise InputError("find_magnets needs colour frames (RGBDFrame.rgb is None)")
    parts = list(clouds)
    plan = _table_frame(table)
    footprints, tops, centroids = [], [], []
    for part in parts:
        cloud = np.asarray(clouds[part], dtype=float)
        footprints.append(cKDTree(cloud @ plan.T))
        tops.append(float(table.signed_distance(cloud).max()))
        centroids.append(cloud.mean(axis=0))
    points, normals, owners, views = [], [], [], []
    surface, surface_normals = [], []
    eyes = [frame.camera_center for frame in frames]
    for view, frame in enumerate(frames):
        grid, grid_normals = _point_map(frame)
        measured = (frame.depth > 0) & np.isfinite(frame.depth)
        grey = appearance.mask(frame.rgb) & measured
        bare = measured & ~grey & np.isfinite(grid_normals).all(axis=-1)
        surface.append(grid[bare][::SURFACE_STRIDE])
        surface_normals.append(grid_normals[bare][::SURFACE_STRIDE])
        candidates, candidate_normals = grid[grey], grid_normals[grey]
        height = table.signed_distance(candidates)
        above = height >= ABOVE_TABLE
        candidates, candidate_normals, height = candidates[above], candidate_normals[above], height[above]
        if candidates.shape[0] == 0:
            continue
        flat = candidates @ plan.T
        distances = np.stack(
            [
                np.where(
                    height <= top + ON_PART, footprint.query(flat, distance_upper_bound=ON_PART)[0], np.inf
                )
                for footprint, top in zip(footprints, tops, strict=True)
            ]
        )
        nearest = distances.argmin(axis=0)
        on_part = np.isfinite(distances.min(axis=0))
        points.append(candidates[on_part])
        normals.append(candidate_normals[on_part])
        owners.append(nearest[on_part])
        views.append(np.full(int(on_part.sum()), view))
    seen: dict[str, list[SeenMagnet]] = {part: [] for part in parts}
    if not points:
        return seen
    points, normals = np.concatenate(points), np.concatenate(normals)
    owners, views = np.concatenate(owners), np.concatenate(views)
    surface, surface_normals = np.concatenate(surface), np.concatenate(surface_normals)
    around = cKDTree(surface)
    for k, part in enumerate(parts):
        mine = owners == k
        for disc in _discs(points[mine]):
            magnet = _magnet(
                part,
                points[mine][disc],
                normals[mine][disc],
                views[mine][disc],
                eyes,
                centroids[k],
            )
            if magnet is not None:
                seen[part].append(_onto_surface(magnet, around, surface, surface_normals))
        seen[part].sort(key=lambda m: -m.pixels)
    return seen


def _table_frame(table: Plane) -> np.ndarray:
    """(2, 3): two orthonormal directions in the table's plane (a point's footprint coordinates)."""
    normal = table.normal
    helper = np.array([1.0, 0.0, 0.0]) if abs(normal[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    first = np.cross(normal, helper)
    first /= np.linalg.norm(first)
    return np.stack([first, np.cross(normal, first)])


def _discs(points: np.ndarray) -> list[np.ndarray]:
    """Index arrays of the groups of ``points`` linked within LINK of each other."""
    if points.shape[0] == 0:
        return []
    pairs = cKDTree(points).query_pairs(LINK, output_type="ndarray")
    n = points.shape[0]
    graph = coo_matrix((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), shape=(n, n))
    count, labels = connected_components(graph, directed=False)
    return [np.flatnonzero(labels == label) for label in range(count)]


#: A disc's face normal is the direction shared, within MODE_ANGLE_DEG [deg], by the most of its pixels.
MODE_ANGLE_DEG = 15.0


#: Every SURFACE_STRIDE-th bare (not magnet-coloured) pixel is kept to find the surface a disc sits on: the
#: pixels within SURFACE_REACH [m] of its centre, facing its way (within MODE_ANGLE_DEG), are its face.
SURFACE_STRIDE = 2
SURFACE_REACH = 0.015
#: A disc stands at most PROUD_MAX [m] off the face around it (a thicker one is not a magnet on that face).
PROUD_MAX = 0.006


def _onto_surface(
    magnet: SeenMagnet, around: cKDTree, surface: np.ndarray, normals: np.ndarray
) -> SeenMagnet:
    """``magnet`` with its point moved along its axis onto the face around it: a disc stands proud of the
    face it is stuck on, and the magnet's place is where it meets that face. Unchanged when no face around
    it faces its way (a disc on an edge narrower than itself)."""
    near = np.asarray(around.query_ball_point(magnet.point, SURFACE_REACH), dtype=int)
    if near.size == 0:
        return magnet
    offset = (surface[near] - magnet.point) @ magnet.axis
    facing = np.abs(normals[near] @ magnet.axis) >= np.cos(np.radians(MODE_ANGLE_DEG))
    face = facing & (offset <= 0.0) & (offset >= -PROUD_MAX)
    if face.sum() < MIN_PIXELS:
        return magnet
    point = magnet.point + float(np.median(offset[face])) * magnet.axis
    return SeenMagnet(magnet.part, point, magnet.axis, magnet.pixels, magnet.views)


#: A disc's face, seen whole or in part, is about as wide one way as the other in its plane: its narrower
#: spread is at least ROUND of its wider. The top of a disc's rim, all that shows of a magnet mostly hidden
#: behind its part's edge (or a parked arm), is a crescent a sixth as wide as long, its normal square to
#: the magnet's axis.
ROUND = 0.4


def _round(face: np.ndarray, axis: np.ndarray) -> bool:
    """Whether the points ``face`` (n, 3) spread in their plane (square to ``axis``) like a disc's face."""
    offsets = face - face.mean(axis=0)
    unit = axis / np.linalg.norm(axis)
    in_plane = offsets - np.outer(offsets @ unit, unit)
    spread = np.linalg.svd(in_plane, compute_uv=False)
    return bool(spread[0] > 0 and spread[1] >= ROUND * spread[0])


def _point_map(frame: RGBDFrame) -> tuple[np.ndarray, np.ndarray]:
    """(H, W, 3) world points of ``frame``'s pixels (NaN without depth) and (H, W, 3) unit surface normals
    from the neighbouring pixels (central differences; NaN at the image's border and beside missing depth)."""
    height, width = frame.depth.shape
    v, u = np.mgrid[0:height, 0:width]
    K = frame.K
    z = np.where(frame.depth > 0, frame.depth, np.nan)
    y = (v + 0.5 - K[1, 2]) / K[1, 1]
    x = (u + 0.5 - K[0, 2]) / K[0, 0] - (K[0, 1] / K[0, 0]) * y
    camera = np.stack([x * z, y * z, z], axis=-1)
    world = camera @ frame.world_from_camera[:3, :3].T + frame.world_from_camera[:3, 3]
    du = np.full_like(world, np.nan)
    dv = np.full_like(world, np.nan)
    du[:, 1:-1] = world[:, 2:] - world[:, :-2]
    dv[1:-1] = world[2:] - world[:-2]
    normal = np.cross(du, dv)
    with np.errstate(invalid="ignore", divide="ignore"):
        normal /= np.linalg.norm(normal, axis=-1, keepdims=True)
    return world, normal


def _magnet(
    part: str,
    points: np.ndarray,
    normals: np.ndarray,
    views: np.ndarray,
    eyes: list[np.ndarray],
    inside: np.ndarray,
) -> SeenMagnet | None:
    """The disc of ``points`` (with their pixels' ``normals``) as a SeenMagnet, or None when it is too small
    or too large to be a magnet. ``inside`` (3,) [m] is a point inside the part (its cloud's centroid): the
    axis points away from it."""
    if points.shape[0] < MIN_PIXELS:
        return None
    centre = points.mean(axis=0)
    extent = np.ptp(points, axis=0).max()
    if extent > MAX_EXTENT:
        return None
    seen_by = np.unique(views)
    towards = np.mean([eyes[v] for v in seen_by], axis=0) - centre
    good = np.isfinite(normals).all(axis=1)
    if good.sum() < 3:
        axis = towards
    else:
        to_eye = np.array([eyes[v] for v in views[good]]) - points[good]
        unit = normals[good] * np.sign(np.sum(normals[good] * to_eye, axis=1))[:, None]  # facing its camera
        close = unit @ unit.T >= np.cos(np.radians(MODE_ANGLE_DEG))
        mode = close[np.argmax(close.sum(axis=1))]
        axis = unit[mode].sum(axis=0)
        face = points[good][mode]
        if mode.sum() >= MIN_PIXELS // 2:
            centre = face.mean(axis=0)  # the disc's face, not its rim
        if not _round(face, axis):
            return None
    if axis @ (centre - inside) < 0:  # a disc half inside a part thinner than it shows its inner face too
        axis = -axis
    return SeenMagnet(part, centre, axis / np.linalg.norm(axis), int(points.shape[0]), int(seen_by.size))
