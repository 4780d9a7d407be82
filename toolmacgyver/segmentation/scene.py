"""RGB-D scene segmentation: depth images (or a point cloud) of a table -> one point cloud per object.

The candidate parts C = {c1..cn} of the paper (section V.A: plane subtraction and sample-consensus
segmentation with PCL) come out of this pipeline:

1. back-project every depth image through the pixel centres and fuse the cameras (:mod:`.rgbd`);
2. voxel-grid downsampling (:func:`.voxel_downsample`);
3. the table plane by RANSAC within a cone around "up", refined by least squares (:func:`.fit_plane_ransac`);
4. keep what stands on the table: above it by a margin, inside the table's outline (:func:`.remove_plane`);
5. statistical outlier removal (:func:`.statistical_outliers`);
6. Euclidean clustering (:func:`.euclidean_clusters`) in the table frame, by default of the plan view
   (``cluster_height_scale``), and a check for clusters that are touching objects (:func:`.footprint_neck`).

Every threshold lives in :class:`SceneSegmentationParams` (metres). Input points keep their labels, so each
part is returned at full resolution, not as voxel centroids.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Literal

import numpy as np

from ..errors import InputError
from .rgbd import PointCloud, RGBDFrame, as_points, frames_to_cloud
from .scene_clusters import NOISE, euclidean_clusters, footprint_neck
from .scene_filters import statistical_outliers, voxel_downsample
from .scene_params import SceneSegmentationParams
from .scene_plane import Plane, PlaneFit, fit_plane_ransac, remove_plane

#: Labels of input points that are in no part.
LABEL_TABLE = -1  # a RANSAC inlier of the table plane
LABEL_REMOVED = -2  # below the table, within the margin above it, outside its outline or above max_height
LABEL_OUTLIER = -3  # statistical outlier
LABEL_NOISE = -4  # in a cluster smaller than min_cluster_points or larger than max_cluster_points

SceneStatus = Literal["ok", "no_parts", "no_table", "no_points"]


@dataclass(frozen=True)
class PartInfo:
    """What :func:`segment_scene` knows about one part.

    Attributes
    ----------
    centroid : (3,) float
        Mean of the part's points [m], world frame.
    height : float
        Highest point above the table [m].
    n_points : int
        Input points in the part.
    neck_ratio : float or None
        Waist ratio of the footprint if it looks like touching objects (:func:`.footprint_neck`), else None.
    """

    centroid: np.ndarray
    height: float
    n_points: int
    neck_ratio: float | None

    @property
    def merged(self) -> bool:
        """True when the part is probably several touching objects."""
        return self.neck_ratio is not None


@dataclass(frozen=True)
class SceneSegmentation:
    """The result of :func:`segment_scene`.

    Attributes
    ----------
    status : str
        ``"ok"``; ``"no_parts"`` (a table with nothing on it); ``"no_table"`` (no plane within
        ``max_tilt_deg`` of ``up`` holding ``min_table_fraction`` of the points); ``"no_points"`` (no valid
        depth pixel).
    parts : tuple of (n_i, 3) float
        One cloud per object [m], world frame, at input resolution, sorted by centroid x, then y.
    part_info : tuple of PartInfo
        Centroid, height, size and merge check of each part, in the order of ``parts``.
    table : Plane or None
        The table plane, normal pointing up.
    cloud : PointCloud
        The fused input cloud the labels refer to.
    labels : (n,) int
        Per input point: the index of its part, or one of ``LABEL_TABLE``, ``LABEL_REMOVED``,
        ``LABEL_OUTLIER``, ``LABEL_NOISE``.
    timings : dict of str to float
        Seconds per stage: ``backproject``, ``voxel``, ``ransac``, ``crop``, ``outliers``, ``clustering``,
        ``parts`` (full-resolution parts and their merge check), ``total``.
    warnings : tuple of str
        What a user should know (merged clusters, widened thresholds, a camera below the table...).
    table_noise : float
        Robust standard deviation [m] of the table's points about the plane (NaN without a table).
    """

    status: SceneStatus
    parts: tuple[np.ndarray, ...]
    part_info: tuple[PartInfo, ...]
    table: Plane | None
    cloud: PointCloud
    labels: np.ndarray
    timings: dict[str, float]
    warnings: tuple[str, ...] = ()
    table_noise: float = float("nan")

    @property
    def ok(self) -> bool:
        return self.status == "ok"

    def part_cloud(self, index: int) -> PointCloud:
        """Part ``index`` as a :class:`PointCloud`, with the colours and pixel indices of its points."""
        return self.cloud.select(self.labels == index)


SceneInput = RGBDFrame | Sequence[RGBDFrame] | PointCloud | np.ndarray


def _as_cloud(scene: SceneInput, params: SceneSegmentationParams) -> tuple[PointCloud, np.ndarray | None]:
    """The fused cloud and the camera centres (None for a bare cloud)."""
    if isinstance(scene, RGBDFrame):
        scene = [scene]
    if isinstance(scene, PointCloud):
        return scene, None
    if isinstance(scene, np.ndarray) and scene.ndim == 2:
        return PointCloud(as_points(scene, "scene")), None
    if isinstance(scene, Sequence) and not isinstance(scene, (str, bytes)):
        cloud = frames_to_cloud(scene, max_depth=params.max_depth, stride=params.stride)
        return cloud, np.stack([f.camera_center for f in scene])
    raise InputError(
        "scene must be an RGBDFrame, a sequence of RGBDFrame, a PointCloud or an (n, 3) array, "
        f"got {type(scene).__name__}"
    )


def _find_table(
    voxels: np.ndarray, params: SceneSegmentationParams, rng: np.random.Generator
) -> tuple[PlaneFit | None, float]:
    """The highest large plane in the tilt cone (``min_table_fraction``, ``min_table_ratio``), or None.

    The largest plane is not always the table: an oblique camera can see more floor than table. So planes
    are peeled off one after the other (sequential RANSAC, at most ``table_candidates``) and the one highest
    along ``up`` wins. Returns the fit over all voxels (or None) and the largest plane's inlier fraction.
    """
    n = len(voxels)
    up = np.asarray(params.up, dtype=np.float64) / np.linalg.norm(params.up)
    remaining = np.arange(n)
    best: PlaneFit | None = None
    best_height, largest = -np.inf, 0.0
    for _ in range(params.table_candidates):
        if len(remaining) < max(3, params.min_table_fraction * n):
            break
        fit = fit_plane_ransac(
            voxels[remaining],
            threshold=params.plane_threshold,
            rng=rng,
            iterations=params.plane_iterations,
            confidence=params.plane_confidence,
            up=up,
            max_tilt_deg=params.max_tilt_deg,
        )
        if fit.plane is None:
            break
        fraction = fit.inliers.sum() / n
        largest = max(largest, fraction)  # the first plane found is the largest
        if fraction < max(params.min_table_fraction, params.min_table_ratio * largest):
            break  # RANSAC found the largest remaining plane: smaller ones follow
        # Height of the plane along `up` (the normal is oriented along up): its offset over cos(tilt).
        height = fit.plane.offset / (fit.plane.normal @ up)
        if height > best_height:
            inliers = np.zeros(n, dtype=bool)
            inliers[remaining[fit.inliers]] = True
            best = PlaneFit(fit.plane, inliers, fit.rms, fit.iterations, fit.status)
            best_height = height
        remaining = remaining[~fit.inliers]
    return best, largest


def _table_noise(voxels: np.ndarray, table: Plane, threshold: float) -> float:
    """Robust standard deviation [m] of the table's points about the plane (1.4826 x median deviation).

    Taken over the points within ``3 * threshold`` of the plane, so a noise larger than the RANSAC
    threshold (which truncates the inliers) is still measured, and the objects standing on the table, far
    above, do not count.
    """
    residual = table.signed_distance(voxels)
    near = residual[np.abs(residual) <= 3 * threshold]
    if len(near) < 3:
        return 0.0
    return float(1.4826 * np.median(np.abs(near - np.median(near))))


def segment_scene(
    scene: SceneInput, *, params: SceneSegmentationParams | None = None, rng: np.random.Generator
) -> SceneSegmentation:
    """Split a table scene into one point cloud per object standing on the table.

    Parameters
    ----------
    scene : RGBDFrame, sequence of RGBDFrame, PointCloud or (n, 3) float
        Depth frames (back-projected and fused here) or an already fused world cloud [m].
    params : SceneSegmentationParams, optional
        Thresholds; the defaults otherwise.
    rng : numpy.random.Generator
        Drives RANSAC (same seed, same result).

    Returns
    -------
    SceneSegmentation
        Parts sorted by centroid (x, then y), per-point labels, the table plane, timings and a status; a
        merged cluster is reported in ``warnings`` and ``part_info[i].merged``, never silently.
    """
    params = SceneSegmentationParams() if params is None else params
    if not isinstance(params, SceneSegmentationParams):
        raise InputError(f"params must be a SceneSegmentationParams, got {type(params).__name__}")
    if not isinstance(rng, np.random.Generator):
        raise InputError(f"rng must be a numpy.random.Generator, got {type(rng).__name__}")
    timings: dict[str, float] = {}
    start = clock = time.perf_counter()

    def lap(stage: str) -> None:
        nonlocal clock
        now = time.perf_counter()
        timings[stage] = now - clock
        clock = now

    cloud, centres = _as_cloud(scene, params)
    lap("backproject")
    n = len(cloud)
    labels = np.full(n, LABEL_REMOVED, dtype=np.int64)

    def result(status: SceneStatus, parts=(), info=(), table=None, warnings=(), noise=np.nan):
        timings["total"] = time.perf_counter() - start
        return SceneSegmentation(
            status, tuple(parts), tuple(info), table, cloud, labels, timings, tuple(warnings), float(noise)
        )

    if n < 3:
        return result("no_points", warnings=[f"the scene has {n} valid points; a table needs at least 3"])

    grid = voxel_downsample(cloud.points, params.voxel_size)
    voxels = grid.points
    lap("voxel")

    up = np.asarray(params.up, dtype=np.float64)
    fit, largest = _find_table(voxels, params, rng)
    lap("ransac")
    if fit is None:
        return result(
            "no_table",
            warnings=[
                f"no plane within {params.max_tilt_deg} deg of up=({', '.join(f'{c:g}' for c in up)}) holds "
                f"{params.min_table_fraction:.0%} of the {len(voxels)} voxels (largest: {largest:.1%})"
            ],
        )
    table = fit.plane
    warnings: list[str] = []
    if centres is not None and np.any(table.signed_distance(centres) < 0):
        warnings.append(
            f"a camera is below the table plane (normal {np.round(table.normal, 3).tolist()}): "
            f"check params.up={params.up}"
        )
    inliers, margin = fit.inliers, params.plane_margin
    noise = _table_noise(voxels, table, params.plane_threshold)
    if params.adapt_to_noise and params.noise_sigmas * noise > params.plane_threshold:
        # A noisier camera than the thresholds assume: widen them, or the table's noise becomes parts.
        threshold = params.noise_sigmas * noise
        margin = max(margin, threshold)
        inliers = np.abs(table.signed_distance(voxels)) <= threshold
        warnings.append(
            f"table depth noise sigma ~ {1000 * noise:.1f} mm: plane threshold widened to "
            f"{1000 * threshold:.1f} mm and margin to {1000 * margin:.1f} mm; parts thinner than that are lost"
        )
    voxel_label = np.full(len(voxels), LABEL_REMOVED, dtype=np.int64)
    voxel_label[inliers] = LABEL_TABLE
    above = remove_plane(
        voxels,
        table,
        margin=margin,
        max_height=params.max_height,
        hull_points=voxels[inliers] if params.crop_to_table else None,
    )
    voxel_label[above] = LABEL_NOISE
    candidates = np.flatnonzero(above)
    lap("crop")

    if params.outlier_std_ratio > 0 and len(candidates):
        outlier = statistical_outliers(
            voxels[candidates], neighbours=params.outlier_neighbours, std_ratio=params.outlier_std_ratio
        )
        voxel_label[candidates[outlier]] = LABEL_OUTLIER
        candidates = candidates[~outlier]
    lap("outliers")

    # Cluster in the table frame with heights scaled: at 0 the plan view, so the sparse rows of a side face
    # seen at a grazing angle stay with the top they hang from (objects on a table stand apart horizontally).
    table_frame = np.column_stack(
        [
            voxels[candidates] @ table.basis().T,
            params.cluster_height_scale * table.signed_distance(voxels[candidates]),
        ]
    )
    cluster = euclidean_clusters(
        table_frame,
        radius=params.cluster_radius,
        min_points=params.min_cluster_points,
        max_points=params.max_cluster_points,
    )
    clustered = cluster != NOISE
    n_parts = int(cluster.max()) + 1 if clustered.any() else 0
    centroids = np.array([voxels[candidates[cluster == k]].mean(axis=0) for k in range(n_parts)]).reshape(
        -1, 3
    )
    order = np.lexsort((centroids[:, 1], centroids[:, 0]))  # x, then y: deterministic part order
    rank = np.empty(n_parts, dtype=np.int64)
    rank[order] = np.arange(n_parts)
    voxel_label[candidates[clustered]] = rank[cluster[clustered]]
    labels = voxel_label[grid.inverse]
    lap("clustering")

    parts, info = [], []
    for k in range(n_parts):
        points = cloud.points[labels == k]
        neck = footprint_neck(
            points, table, neck_ratio=params.neck_ratio, min_lobe_radius=params.min_lobe_radius
        )
        centroid = points.mean(axis=0)
        parts.append(points)
        info.append(PartInfo(centroid, float(table.signed_distance(points).max()), len(points), neck))
        if neck is not None:
            warnings.append(
                f"part {k} (centroid {np.round(centroid, 3).tolist()} m, {len(points)} points) looks like "
                f"touching objects: its footprint has a waist {neck:.2f} times the smaller lobe's width; "
                f"objects closer than cluster_radius={params.cluster_radius} m merge"
            )
    lap("parts")
    if n_parts == 0:
        warnings.append("nothing stands on the table (no cluster above the plane margin)")
    return result("ok" if n_parts else "no_parts", parts, info, table, warnings, noise)
