"""Euclidean clustering of the points above the table, and a check for clusters that are two touching objects.

Clusters are the connected components of the graph linking points closer than a radius (PCL's
``EuclideanClusterExtraction``, the candidate parts C = {c1..cn} of the paper, section V.A). Objects closer
than that radius come out as one cluster; :func:`footprint_neck` looks for the narrow waist such a merged
cluster has when seen from above, so the pipeline can say so instead of pretending it is one part.
"""

from __future__ import annotations

import numpy as np
from scipy import ndimage
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree

from ..errors import InputError
from .rgbd import as_points
from .scene_plane import Plane

#: Label of the points that belong to no cluster (too small or too large).
NOISE = -1


def euclidean_clusters(
    points: np.ndarray, *, radius: float, min_points: int = 1, max_points: int | None = None
) -> np.ndarray:
    """Label the connected components of the graph joining points closer than ``radius``.

    Parameters
    ----------
    points : (n, 3) float
        Positions [m].
    radius : float
        Two points at most this far apart [m] are in the same cluster; > 0.
    min_points, max_points : int
        Components with fewer than ``min_points`` or more than ``max_points`` points are labelled
        :data:`NOISE`.

    Returns
    -------
    (n,) int
        Cluster index per point, 0 for the largest cluster, then by decreasing size (ties: the cluster holding
        the lowest point index first); :data:`NOISE` for points in no kept cluster.
    """
    points = as_points(points, "points")
    if not (np.isfinite(radius) and radius > 0):
        raise InputError(f"radius must be a positive distance [m], got {radius!r}")
    if not (isinstance(min_points, (int, np.integer)) and min_points >= 1):
        raise InputError(f"min_points must be an integer >= 1, got {min_points!r}")
    if max_points is not None and not (
        isinstance(max_points, (int, np.integer)) and max_points >= min_points
    ):
        raise InputError(
            f"max_points must be an integer >= min_points={min_points} or None, got {max_points!r}"
        )
    n = len(points)
    if n == 0:
        return np.zeros(0, dtype=np.int64)
    pairs = cKDTree(points).query_pairs(radius, output_type="ndarray")
    graph = coo_matrix((np.ones(len(pairs), dtype=np.int8), (pairs[:, 0], pairs[:, 1])), shape=(n, n))
    _, component = connected_components(graph, directed=False)
    sizes = np.bincount(component)
    first_point = np.full(len(sizes), n, dtype=np.int64)
    np.minimum.at(first_point, component, np.arange(n))
    keep = sizes >= min_points
    if max_points is not None:
        keep &= sizes <= max_points
    order = np.lexsort((first_point, -sizes))  # by size (descending), then by first point
    order = order[keep[order]]
    new_label = np.full(len(sizes), NOISE, dtype=np.int64)
    new_label[order] = np.arange(len(order))
    return new_label[component]


def point_spacing(flat: np.ndarray, *, rng_seed: int = 0, samples: int = 500) -> float:
    """Typical spacing [m] of (n, 2) points: the median distance to the 4th nearest neighbour.

    On a square pixel lattice that is the lattice step; on a lattice stretched by an oblique view, the
    longer step (two neighbours at the short step, two at the long one), so a raster that fine has no holes.
    """
    if len(flat) < 5:
        return 0.0
    queries = flat
    if len(flat) > samples:
        queries = flat[np.random.default_rng(rng_seed).choice(len(flat), samples, replace=False)]
    distances, _ = cKDTree(flat).query(queries, k=5)
    return float(np.median(distances[:, 4]))


def footprint_neck(
    points: np.ndarray,
    plane: Plane,
    *,
    cell: float | None = None,
    neck_ratio: float = 0.7,
    min_lobe_radius: float = 0.008,
    cell_range: tuple[float, float] = (0.001, 0.004),
) -> float | None:
    """Whether a cluster's footprint on the table has a waist, as two touching objects seen from above have.

    The points are projected onto the plane and rasterised into square cells; one-cell gaps are closed and
    holes filled. With ``r(x)`` the distance of a footprint cell to the footprint's border, the footprint has
    a neck when, for some level ``t``, the region ``r > t`` falls apart into two lobes whose peaks ``r_max``
    are both at least ``max(t / neck_ratio, min_lobe_radius)``: the waist is at most ``neck_ratio`` times
    as wide as the narrower lobe. A single convex object (box, cylinder, capsule, ellipsoid, plate, bar) has
    no neck (rasterisation noise gives ratios near 1); two touching convex ones have one (two touching
    discs: about 0.4 at 2 mm cells) unless they touch along a whole face. The raster blunts a contact's
    cusp by about ``sqrt(r * cell)``, so the finer the points, the clearer the neck.

    Parameters
    ----------
    points : (n, 3) float
        The cluster [m], at full resolution.
    plane : Plane
        The table.
    cell : float, optional
        Raster cell [m]; default 1.2 times the points' spacing (:func:`point_spacing`), clipped to
        ``cell_range``.
    neck_ratio : float
        Waist half-width over the smaller lobe's inner radius below which the footprint counts as two lobes.
    min_lobe_radius : float
        Lobes with an inner radius below this [m] are noise, not objects.
    cell_range : (float, float)
        Smallest and largest automatic cell [m].

    Returns
    -------
    float or None
        The waist ratio ``t / min(r_max)`` (in [0, ``neck_ratio``]) of the most pronounced neck, or None.
    """
    points = as_points(points, "points")
    if cell is not None and not (np.isfinite(cell) and cell > 0):
        raise InputError(f"cell must be a positive length [m] or None, got {cell!r}")
    if not 0 < neck_ratio < 1:
        raise InputError(f"neck_ratio must lie in (0, 1), got {neck_ratio!r}")
    if len(points) < 5:
        return None
    flat = points @ plane.basis().T
    if cell is None:
        cell = float(np.clip(1.2 * point_spacing(flat), *cell_range))
    index = np.floor((flat - flat.min(axis=0)) / cell).astype(np.int64) + 3  # a border of empty cells
    shape = tuple(index.max(axis=0) + 4)
    footprint = np.zeros(shape, dtype=bool)
    footprint[index[:, 0], index[:, 1]] = True
    footprint = ndimage.binary_closing(footprint, structure=np.ones((3, 3), dtype=bool), iterations=1)
    footprint = ndimage.binary_fill_holes(footprint)
    inner = ndimage.distance_transform_edt(footprint) * cell
    best: float | None = None
    four_connected = ndimage.generate_binary_structure(2, 1)
    for level in np.arange(0.0, inner.max(), cell):
        lobes, count = ndimage.label(inner > level, structure=four_connected)
        if count < 2:
            continue
        peaks = np.asarray(ndimage.maximum(inner, lobes, index=np.arange(1, count + 1)))
        # A lobe must rise above the waist by the ratio and by two cells (rasterisation noise on a ridge).
        needed = max(level / neck_ratio, level + 2 * cell, min_lobe_radius)
        big = np.sort(peaks[peaks >= needed])
        if len(big) >= 2:
            ratio = float(level / big[-2])  # against the smaller of the two largest lobes
            best = ratio if best is None else min(best, ratio)
            break  # higher levels only give larger ratios for this pair of lobes
    return best
