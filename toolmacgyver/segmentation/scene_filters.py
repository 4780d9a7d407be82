"""Point-cloud filters of the scene pipeline: voxel-grid downsampling and statistical outlier removal.

Both are the PCL filters the paper's pipeline used (``VoxelGrid``, ``StatisticalOutlierRemoval``),
vectorised with numpy and scipy's k-d tree.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree

from ..errors import InputError
from .rgbd import as_points

#: Integer voxel keys are packed into one int64 when the grid spans fewer cells than this per axis cubed.
_PACKED_KEY_LIMIT = 2**62


@dataclass(frozen=True)
class VoxelGrid:
    """The result of :func:`voxel_downsample`.

    Attributes
    ----------
    points : (m, 3) float
        Mean position [m] of the input points in each occupied voxel, in increasing voxel-key order.
    inverse : (n,) int
        Voxel index of every input point: ``points[inverse]`` is each input point's voxel centroid.
    counts : (m,) int
        Number of input points per voxel.
    colors : (m, 3) uint8 or None
        Mean colour per voxel, if colours were given.
    """

    points: np.ndarray
    inverse: np.ndarray
    counts: np.ndarray
    colors: np.ndarray | None = None


def voxel_downsample(
    points: np.ndarray, voxel: float, *, colors: np.ndarray | None = None, origin: np.ndarray | None = None
) -> VoxelGrid:
    """Replace the points in each cubic voxel of side ``voxel`` by their mean.

    Parameters
    ----------
    points : (n, 3) float
        Positions [m].
    voxel : float
        Edge length of a voxel [m], > 0.
    colors : (n, 3) uint8, optional
        Colours, averaged per voxel.
    origin : (3,) float, optional
        A corner of the grid [m]; default: the minimum of ``points`` (so results do not depend on where the
        world origin is).

    Returns
    -------
    VoxelGrid
        ``m <= n`` voxel centroids, each inside its voxel (at most ``sqrt(3) * voxel`` from its points).
    """
    points = as_points(points, "points")
    if not (np.isfinite(voxel) and voxel > 0):
        raise InputError(f"voxel must be a positive edge length [m], got {voxel!r}")
    if colors is not None:
        colors = np.asarray(colors)
        if colors.shape != points.shape or colors.dtype != np.uint8:
            raise InputError(
                f"colors must be {points.shape} uint8 like points, got {colors.shape} {colors.dtype}"
            )
    n = len(points)
    if n == 0:
        empty = np.zeros(0, dtype=np.int64)
        return VoxelGrid(
            np.zeros((0, 3)), empty, empty, None if colors is None else np.zeros((0, 3), np.uint8)
        )
    columns = np.ascontiguousarray(points.T)  # contiguous columns: reductions beat strided (n, 3) ones
    if origin is None:
        corner = np.array([c.min() for c in columns])
    else:
        corner = np.asarray(origin, dtype=np.float64).reshape(3)
    cells = [np.floor((c - c0) / voxel).astype(np.int64) for c, c0 in zip(columns, corner, strict=True)]
    if origin is not None:
        cells = [c - c.min() for c in cells]
    span = [int(c.max()) + 1 for c in cells]
    if float(span[0]) * float(span[1]) * float(span[2]) < _PACKED_KEY_LIMIT:
        # One int64 key per voxel: sorting it is much faster than np.unique(axis=0) on rows.
        keys = (cells[0] * span[1] + cells[1]) * span[2] + cells[2]
        order = np.argsort(keys)
        sorted_keys = keys[order]
        starts = np.empty(n, dtype=bool)
        starts[0] = True
        np.not_equal(sorted_keys[1:], sorted_keys[:-1], out=starts[1:])
        inverse = np.empty(n, dtype=np.int64)
        inverse[order] = np.cumsum(starts) - 1
        counts = np.diff(np.append(np.flatnonzero(starts), n))
    else:
        _, inverse, counts = np.unique(
            np.stack(cells, axis=1), axis=0, return_inverse=True, return_counts=True
        )
        inverse = inverse.reshape(-1)
    m = len(counts)
    centroids = np.empty((m, 3))
    for axis in range(3):
        centroids[:, axis] = np.bincount(inverse, weights=columns[axis], minlength=m) / counts
    mean_colors = None
    if colors is not None:
        mean_colors = np.empty((m, 3), dtype=np.uint8)
        for channel in range(3):
            total = np.bincount(inverse, weights=colors[:, channel].astype(np.float64), minlength=m)
            mean_colors[:, channel] = np.round(total / counts).astype(np.uint8)
    return VoxelGrid(centroids, inverse, counts, mean_colors)


def statistical_outliers(points: np.ndarray, *, neighbours: int = 8, std_ratio: float = 2.5) -> np.ndarray:
    """Mask of the points whose mean distance to their k nearest neighbours is unusually large.

    A point is an outlier when its mean k-NN distance exceeds ``mean + std_ratio * std`` of that statistic
    over the whole cloud (PCL's ``StatisticalOutlierRemoval``).

    Parameters
    ----------
    points : (n, 3) float
        Positions [m].
    neighbours : int
        k, the number of neighbours (not counting the point itself), >= 1.
    std_ratio : float
        Multiple of the standard deviation above the mean that marks an outlier, > 0.

    Returns
    -------
    (n,) bool
        True for outliers. A cloud of at most ``neighbours`` points has none.
    """
    points = as_points(points, "points")
    if not (isinstance(neighbours, (int, np.integer)) and neighbours >= 1):
        raise InputError(f"neighbours must be an integer >= 1, got {neighbours!r}")
    if not (np.isfinite(std_ratio) and std_ratio > 0):
        raise InputError(f"std_ratio must be a positive number, got {std_ratio!r}")
    n = len(points)
    if n <= neighbours:
        return np.zeros(n, dtype=bool)
    distances, _ = cKDTree(points).query(points, k=neighbours + 1)
    mean_distance = distances[:, 1:].mean(axis=1)  # column 0 is the point itself
    limit = mean_distance.mean() + std_ratio * mean_distance.std()
    return mean_distance > limit
