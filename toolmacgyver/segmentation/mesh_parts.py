"""From pieces to ordered parts: contact graph, convexity-driven merging and grasp-part-first ordering.

Pieces (``atoms``: the bodies of a multi-body mesh, or the patches of an SDF graph cut) are merged into m
parts by minimising the total *concavity* of the parts over partitions into contiguous groups:

    concavity(G) = integral over the convex hull of G of  distance(x, surface of G) dA(x)     [m^3]

A handle and a head are each nearly convex: their hulls hug them. Grouping a head with half of the handle
spans a wedge whose hull faces stand far off the surface. This is the hull-to-shape half of the Hausdorff
distance that approximate convex decomposition (coacd) uses as concavity, integrated instead of maximised;
it needs only surface samples, so it works on open, non-watertight pieces too.

Ordering (the paper's R = (r1..rm), grasp part first). The handle is attached to the rest at one of its ends;
a head is attached in its middle (hammer, mallet, rake, squeegee: a T joint). When both parts meet end to
end (spoon, spatula, screwdriver, file) the handle is the thicker part (larger median shape diameter): a
blade, a scoop's shell or a shaft is thinner than the grip that holds it.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass

import numpy as np
import trimesh
from scipy.spatial import ConvexHull, QhullError, cKDTree

from ..tools.library import sample_faces

EXHAUSTIVE_LIMIT = 130
"""Largest number of partitions searched exhaustively; beyond it, greedy pair merges come first."""

CONCAVITY_POINTS = 2000
"""Surface samples per concavity evaluation."""

END_JOINT_MARGIN = 0.35
"""A part is taken for the handle by the T-joint rule when its joint end-ness exceeds the other's by this."""

JOINT_QUANTILE = 0.05
"""The joint of part i with part j is the centroid of the closest 5% of i's samples to j."""


@dataclass(frozen=True)
class Samples:
    """Area-weighted surface samples of the pieces.

    ``points`` (n, 3) [m], ``weights`` (n,) [m^2], ``owner`` (n,) piece of each sample, ``hidden_in`` (n,)
    the piece a sample lies inside (-1 when on the outside: see :func:`hidden_in_pieces`), ``spacing`` [m]
    the mean distance between neighbouring samples.
    """

    points: np.ndarray
    weights: np.ndarray
    owner: np.ndarray
    hidden_in: np.ndarray
    spacing: float

    def regrouped(self, group: np.ndarray) -> Samples:
        """The same samples owned by ``group[piece]`` instead of the piece."""
        hidden = np.where(self.hidden_in >= 0, group[np.maximum(self.hidden_in, 0)], -1)
        return Samples(self.points, self.weights, group[self.owner], hidden, self.spacing)


def sample_atoms(
    mesh: trimesh.Trimesh,
    atom_of_face: np.ndarray,
    count: int,
    rng: np.random.Generator,
    *,
    caster=None,
    minimum: int = 40,
) -> Samples:
    """About ``count`` samples spread by area, at least ``minimum`` on every piece.

    With a ``caster`` (a :class:`~._sdf_raycast.RayCaster` of ``mesh.triangles``) each sample also learns
    whether it lies inside another piece (a handle's end inside a head's eye).
    """
    areas = mesh.area_faces
    k = int(atom_of_face.max()) + 1
    atom_area = np.bincount(atom_of_face, weights=areas, minlength=k)
    total = atom_area.sum()
    points, weights, faces_of = [], [], []
    for atom in range(k):
        faces = np.flatnonzero(atom_of_face == atom)
        if atom_area[atom] <= 0:  # degenerate faces only: use their centroids
            points.append(mesh.triangles_center[faces])
            weights.append(np.zeros(len(faces)))
            faces_of.append(faces)
            continue
        n = max(minimum, round(count * atom_area[atom] / total))
        p, f = sample_faces(mesh, faces, n, rng, return_faces=True)
        points.append(p)
        weights.append(np.full(n, atom_area[atom] / n))
        faces_of.append(f)
    points, faces = np.vstack(points), np.concatenate(faces_of)
    owner = atom_of_face[faces]
    hidden = (
        hidden_in_pieces(mesh, points, faces, atom_of_face, caster) if caster else np.full(len(owner), -1)
    )
    spacing = float(np.sqrt(total / max(count, 1)))
    return Samples(points, np.concatenate(weights), owner, hidden, spacing)


def hidden_in_pieces(
    mesh, points: np.ndarray, faces: np.ndarray, piece_of_face: np.ndarray, caster
) -> np.ndarray:
    """The piece (n,) each surface point lies inside, or -1.

    A ray leaves the point along its face's outward normal; when the first surface it meets belongs to
    another piece and is crossed from inside (that face's normal points along the ray), the point is inside
    that piece: a hidden surface of overlapping bodies, which is no part of the tool's outer shape.
    """
    normals = mesh.face_normals[faces]
    eps = 1e-7 * float(mesh.scale)
    _, hit = caster.first_hit(points + eps * normals, normals, t_min=eps)
    inside = np.full(len(points), -1)
    ok = hit >= 0
    exiting = np.zeros(len(points), dtype=bool)
    exiting[ok] = np.einsum("ij,ij->i", mesh.face_normals[hit[ok]], normals[ok]) > 0
    other = ok & exiting
    other[ok] &= piece_of_face[hit[ok]] != piece_of_face[faces[ok]]
    inside[other] = piece_of_face[hit[other]]
    return inside


HULL_SAMPLES = 1500
"""Quadrature points on a group's convex hull for its concavity."""

_GOLDEN = (0.7548776662466927, 0.5698402909980532)  # the plastic number's R2 sequence: even 2-D points


def hull_gap(points: np.ndarray, floor: float) -> float:
    """Integral over the convex hull of ``points`` (n, 3) of the distance from the hull to the nearest point,
    less ``floor`` [m] (the sampling's own spacing) and clipped at 0; in m^3. 0 for flat or tiny sets.

    The hull is integrated with :data:`HULL_SAMPLES` stratified points (facets by cumulative area, points in
    a facet from an R2 low-discrepancy sequence), so the value is deterministic.
    """
    if len(points) < 5:
        return 0.0
    try:
        hull = ConvexHull(points)
    except QhullError:  # coplanar or collinear: the points are their own (flat) hull
        return 0.0
    tri = points[hull.simplices]
    area = 0.5 * np.linalg.norm(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]), axis=1)
    cdf = np.cumsum(area)
    k = np.arange(HULL_SAMPLES)
    facet = np.searchsorted(cdf, (k + 0.5) / HULL_SAMPLES * cdf[-1]).clip(0, len(tri) - 1)
    u, v = (k * _GOLDEN[0]) % 1.0, (k * _GOLDEN[1]) % 1.0
    flip = u + v > 1.0
    u[flip], v[flip] = 1.0 - u[flip], 1.0 - v[flip]
    t = tri[facet]
    skin = t[:, 0] + u[:, None] * (t[:, 1] - t[:, 0]) + v[:, None] * (t[:, 2] - t[:, 0])
    gap = cKDTree(points).query(skin)[0]
    return float(np.clip(gap - floor, 0.0, None).sum() * cdf[-1] / HULL_SAMPLES)


def concavity(samples: Samples, atoms: frozenset[int] | tuple[int, ...]) -> float:
    """How far a group's convex hull stands off its outer surface [m^3] (see :func:`hull_gap`).

    Samples hidden inside another member of the group are left out: they are inside its solid. At most
    :data:`CONCAVITY_POINTS` samples (an even stride through them) are used.
    """
    members = list(atoms)
    idx = np.flatnonzero(np.isin(samples.owner, members) & ~np.isin(samples.hidden_in, members))
    stride = max(1, len(idx) // CONCAVITY_POINTS)
    return hull_gap(samples.points[idx[::stride]], samples.spacing * np.sqrt(stride))


def contact_graph(samples: Samples, k: int, radius: float) -> np.ndarray:
    """(k, k) bool: atoms with samples closer than ``radius`` [m] (overlapping or touching pieces)."""
    tree = cKDTree(samples.points)
    pairs = tree.query_pairs(radius, output_type="ndarray")
    adjacency = np.zeros((k, k), dtype=bool)
    if len(pairs):
        a, b = samples.owner[pairs[:, 0]], samples.owner[pairs[:, 1]]
        adjacency[a, b] = adjacency[b, a] = True
    np.fill_diagonal(adjacency, False)
    return adjacency


def _connected(block: list[int], adjacency: np.ndarray) -> bool:
    seen, frontier = {block[0]}, [block[0]]
    members = set(block)
    while frontier:
        node = frontier.pop()
        for other in np.flatnonzero(adjacency[node]):
            if other in members and other not in seen:
                seen.add(int(other))
                frontier.append(int(other))
    return len(seen) == len(members)


def _partitions(k: int, m: int):
    """All assignments (k,) of k items to exactly m unlabelled blocks (restricted growth strings)."""

    def grow(prefix: list[int], used: int):
        if len(prefix) == k:
            if used == m:
                yield tuple(prefix)
            return
        if m - used > k - len(prefix):
            return
        for b in range(min(used + 1, m)):
            yield from grow([*prefix, b], max(used, b + 1))

    yield from grow([0], 1)


def _stirling2(k: int, m: int) -> int:
    """Number of partitions of k items into m non-empty blocks."""
    return sum((-1) ** i * math.comb(m, i) * (m - i) ** k for i in range(m + 1)) // math.factorial(m)


def merge_atoms(samples: Samples, adjacency: np.ndarray, m: int) -> np.ndarray:
    """Group k >= m atoms into m parts of least total concavity; returns the group (k,) of each atom.

    Groups must be connected in ``adjacency`` when some partition allows it. Above :data:`EXHAUSTIVE_LIMIT`
    partitions, adjacent pairs are merged greedily (least concavity increase first) until the rest can be
    searched exhaustively.
    """
    k = len(adjacency)
    cache: dict[frozenset, float] = {}

    def cost(block) -> float:
        key = frozenset(block)
        if key not in cache:
            cache[key] = concavity(samples, key)
        return cache[key]

    clusters = [[a] for a in range(k)]
    adj = adjacency.copy()
    while len(clusters) > m and _stirling2(len(clusters), m) > EXHAUSTIVE_LIMIT:
        best, pair = np.inf, None
        for i, j in itertools.combinations(range(len(clusters)), 2):
            if adj[i, j] or not adj.any():
                delta = cost(clusters[i] + clusters[j]) - cost(clusters[i]) - cost(clusters[j])
                if delta < best:
                    best, pair = delta, (i, j)
        if pair is None:  # no adjacent pair: merge the two closest clusters by centroid
            centres = np.array([samples.points[np.isin(samples.owner, c)].mean(axis=0) for c in clusters])
            d = np.linalg.norm(centres[:, None] - centres[None], axis=-1) + np.diag(
                np.full(len(clusters), np.inf)
            )
            pair = tuple(int(v) for v in np.unravel_index(np.argmin(d), d.shape))
        i, j = sorted(pair)
        clusters[i] = clusters[i] + clusters.pop(j)
        adj[i] |= adj[j]
        adj[:, i] |= adj[:, j]
        adj = np.delete(np.delete(adj, j, axis=0), j, axis=1)
        adj[i, i] = False
    best_cost, best_assign, any_connected = np.inf, None, False
    for assign in _partitions(len(clusters), m):
        blocks = [[c for c, b in enumerate(assign) if b == g] for g in range(m)]
        connected = all(_connected(block, adj) for block in blocks)
        if any_connected and not connected:
            continue
        total = sum(cost([a for c in block for a in clusters[c]]) for block in blocks)
        if connected and not any_connected:  # the first contiguous partition beats every earlier one
            any_connected, best_cost = True, np.inf
        if total < best_cost:
            best_cost, best_assign = total, assign
    group = np.empty(k, dtype=np.int64)
    for c, b in enumerate(best_assign):
        group[clusters[c]] = b
    return group


@dataclass(frozen=True)
class GraspOrder:
    """Which part is the grasp part and why: ``order`` (m,) puts the grasp part first."""

    order: np.ndarray
    rule: str  # "end-joint", "thicker" or "single"
    end_ness: np.ndarray  # (2,) where along its axis each side meets the other (1 = at an end, 0 = middle)


def _axis(points: np.ndarray, weights: np.ndarray) -> tuple[np.ndarray, np.ndarray, float]:
    """Centre of the extent along the principal axis, the axis, and the half extent [m]."""
    centre = np.average(points, axis=0, weights=weights)
    cov = np.cov((points - centre).T, aweights=weights)
    axis = np.linalg.eigh(cov)[1][:, -1]
    along = (points - centre) @ axis
    mid = 0.5 * (along.max() + along.min())
    return centre + mid * axis, axis, max(0.5 * (along.max() - along.min()), 1e-12)


def _end_ness(mine: np.ndarray, weights: np.ndarray, other: np.ndarray) -> float:
    """Where ``mine`` meets ``other``: |offset of the joint along my axis| / my half length, in [0, 1]."""
    distance = cKDTree(other).query(mine)[0]
    close = distance <= np.quantile(distance, JOINT_QUANTILE)
    centre, axis, half = _axis(mine, weights + 1e-30)
    return min(abs(float((mine[close].mean(axis=0) - centre) @ axis)) / half, 1.0)


def _grasp_of_two(points: np.ndarray, weights: np.ndarray, side: np.ndarray, thickness: np.ndarray):
    """The grasp side (0 or 1) of a two-way split, the rule that decided, and both end-nesses."""
    a, b = points[side == 0], points[side == 1]
    end = np.array([_end_ness(a, weights[side == 0], b), _end_ness(b, weights[side == 1], a)])
    if abs(end[0] - end[1]) > END_JOINT_MARGIN:  # a T joint: the handle meets the head at its own end
        return int(np.argmax(end)), "end-joint", end
    return int(np.argmax(thickness)), "thicker", end


def grasp_first(samples: Samples, thickness: np.ndarray, adjacency: np.ndarray) -> GraspOrder:
    """Order m parts grasp part first (the module notes give the rules).

    For m > 2 the parts are first split two ways (least concavity, as in :func:`merge_atoms`); the grasp
    side is chosen as for two parts, and within it the part farthest from the other side is the grasp part
    (the grip of a handle that holds a shaft). The other parts follow by distance from the grasp part.

    Parameters
    ----------
    samples : Samples
        Surface samples whose ``owner`` is a part index (0..m-1).
    thickness : (m,) float
        Median shape diameter of each part [m].
    adjacency : (m, m) bool
        Contact between parts.
    """
    m = len(thickness)
    if m == 1:
        return GraspOrder(np.zeros(1, np.int64), "single", np.ones(1))
    owner, points, weights = samples.owner, samples.points, samples.weights
    area = np.bincount(owner, weights=weights, minlength=m)
    side_of_part = merge_atoms(samples, adjacency, 2) if m > 2 else np.arange(2)
    side = side_of_part[owner]
    side_thickness = np.array(
        [np.average(thickness[side_of_part == k], weights=area[side_of_part == k] + 1e-30) for k in (0, 1)]
    )
    grasp_side, rule, end = _grasp_of_two(points, weights, side, side_thickness)
    members = np.flatnonzero(side_of_part == grasp_side)
    centres = np.array(
        [np.average(points[owner == i], axis=0, weights=weights[owner == i] + 1e-30) for i in range(m)]
    )
    if len(members) > 1:
        away = cKDTree(points[side != grasp_side])
        grasp = int(members[np.argmax([away.query(centres[i])[0] for i in members])])
    else:
        grasp = int(members[0])
    rest = sorted(
        (i for i in range(m) if i != grasp), key=lambda i: np.linalg.norm(centres[i] - centres[grasp])
    )
    return GraspOrder(np.asarray([grasp, *rest], np.int64), rule, end)
