"""Thresholds of the scene segmentation (:func:`~toolmacgyver.segmentation.segment_scene`), in metres."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import InputError


@dataclass(frozen=True)
class SceneSegmentationParams:
    """Thresholds of :func:`segment_scene`; distances in metres.

    The defaults suit a table seen from 0.5-1.5 m by a camera with millimetre noise; objects must be at least
    ``cluster_radius`` apart and stand higher than ``plane_margin`` above the table to be found.

    Attributes
    ----------
    voxel_size : float
        Voxel edge [m] of the downsampling grid.
    max_depth : float or None
        Depth pixels farther than this [m] are ignored (depth frames only).
    stride : int
        Keep every ``stride``-th pixel row and column of the depth images (depth frames only).
    plane_threshold : float
        RANSAC inlier distance [m] of the table.
    plane_iterations : int
        Maximum RANSAC hypotheses (adaptive stop at ``plane_confidence``).
    plane_confidence : float
        Probability of having drawn one all-inlier triple, in (0, 1).
    up : (3,) float
        World direction the table's normal points to (towards the objects).
    max_tilt_deg : float
        Largest angle [deg] between the table normal and ``up``.
    min_table_fraction : float
        The table must hold at least this fraction of the voxels, or the status is ``"no_table"``.
    table_candidates : int
        Planes peeled off by sequential RANSAC; the highest along ``up`` of those holding
        ``min_table_fraction`` of the voxels and ``min_table_ratio`` of the largest plane's inliers is the
        table (an oblique view can hold more floor than table; an object's top is much smaller).
    min_table_ratio : float
        See ``table_candidates``; in (0, 1].
    plane_margin : float
        Points less than this [m] above the table are the table (its noise and its contact ring).
    adapt_to_noise : bool
        When the table's measured noise (robust sigma) times ``noise_sigmas`` exceeds ``plane_threshold``,
        use that as the inlier threshold and (if larger) the margin, with a warning: the defaults assume
        about 1 mm of depth noise, a real camera at 1 m can have 2-5 mm.
    noise_sigmas : float
        Multiple of the table's noise sigma that the threshold and margin must reach.
    max_height : float or None
        Points higher than this [m] above the table are removed (e.g. a robot arm), if given.
    crop_to_table : bool
        Keep only points whose projection falls inside the convex hull of the table's points.
    outlier_neighbours : int
        k of the statistical outlier removal.
    outlier_std_ratio : float
        Outliers have a mean k-NN distance above mean + ratio * std; 0 disables the step.
    cluster_radius : float
        Points closer than this [m] are in one cluster; must exceed ``voxel_size``.
    cluster_height_scale : float
        Heights above the table are multiplied by this before clustering: 1 is plain 3-D Euclidean
        clustering; 0 clusters the plan view, so the sparse rows of a side face seen at a grazing angle (rows
        more than ``cluster_radius`` apart in height) stay with their object. Objects stacked or overhanging
        one another merge in the plan view.
    min_cluster_points, max_cluster_points : int, int or None
        Clusters of fewer / more voxels are noise.
    neck_ratio : float
        Waist ratio below which a cluster's footprint counts as touching objects (:func:`footprint_neck`).
    min_lobe_radius : float
        Footprint lobes with an inner radius below this [m] are not objects.
    """

    voxel_size: float = 0.004
    max_depth: float | None = None
    stride: int = 1
    plane_threshold: float = 0.004
    plane_iterations: int = 500
    plane_confidence: float = 0.999
    up: tuple[float, float, float] = (0.0, 0.0, 1.0)
    max_tilt_deg: float = 30.0
    min_table_fraction: float = 0.1
    table_candidates: int = 3
    min_table_ratio: float = 0.2
    plane_margin: float = 0.005
    adapt_to_noise: bool = True
    noise_sigmas: float = 3.0
    max_height: float | None = None
    crop_to_table: bool = True
    outlier_neighbours: int = 8
    outlier_std_ratio: float = 3.0
    cluster_radius: float = 0.01
    cluster_height_scale: float = 0.0
    min_cluster_points: int = 20
    max_cluster_points: int | None = None
    neck_ratio: float = 0.8
    min_lobe_radius: float = 0.008

    def __post_init__(self) -> None:
        def check(name: str, ok: bool, requirement: str) -> None:
            if not ok:
                value = getattr(self, name)
                raise InputError(f"SceneSegmentationParams.{name} must {requirement}, got {value!r}")

        def number(value) -> bool:
            return isinstance(value, (int, float, np.integer, np.floating)) and bool(np.isfinite(value))

        def count(value) -> bool:
            return isinstance(value, (int, np.integer)) and value >= 1

        for name in ("voxel_size", "plane_threshold", "cluster_radius", "min_lobe_radius"):
            value = getattr(self, name)
            check(name, number(value) and value > 0, "be a positive distance [m]")
        for name in ("max_depth", "max_height"):
            value = getattr(self, name)
            check(name, value is None or (number(value) and value > 0), "be a positive distance [m] or None")
        check("plane_margin", number(self.plane_margin) and self.plane_margin >= 0, "be a distance >= 0 [m]")
        check(
            "max_height",
            self.max_height is None or self.max_height > self.plane_margin,
            f"exceed plane_margin={self.plane_margin}",
        )
        check(
            "cluster_radius",
            self.cluster_radius > self.voxel_size,
            f"exceed voxel_size={self.voxel_size}, or neighbouring voxels of one object fall apart",
        )
        for name in (
            "stride",
            "plane_iterations",
            "table_candidates",
            "outlier_neighbours",
            "min_cluster_points",
        ):
            check(name, count(getattr(self, name)), "be an integer >= 1")
        check(
            "max_cluster_points",
            self.max_cluster_points is None
            or (count(self.max_cluster_points) and self.max_cluster_points >= self.min_cluster_points),
            f"be an integer >= min_cluster_points={self.min_cluster_points} or None",
        )
        check(
            "plane_confidence",
            number(self.plane_confidence) and 0 < self.plane_confidence < 1,
            "lie in (0, 1)",
        )
        check(
            "max_tilt_deg", number(self.max_tilt_deg) and 0 <= self.max_tilt_deg <= 90, "lie in [0, 90] [deg]"
        )
        check(
            "min_table_fraction",
            number(self.min_table_fraction) and 0 < self.min_table_fraction <= 1,
            "lie in (0, 1]",
        )
        check(
            "min_table_ratio",
            number(self.min_table_ratio) and 0 < self.min_table_ratio <= 1,
            "lie in (0, 1]",
        )
        check(
            "outlier_std_ratio",
            number(self.outlier_std_ratio) and self.outlier_std_ratio >= 0,
            "be >= 0 (0 disables the step)",
        )
        check(
            "cluster_height_scale",
            number(self.cluster_height_scale) and 0 <= self.cluster_height_scale <= 1,
            "lie in [0, 1]",
        )
        check("noise_sigmas", number(self.noise_sigmas) and self.noise_sigmas > 0, "be a positive number")
        check("neck_ratio", number(self.neck_ratio) and 0 < self.neck_ratio < 1, "lie in (0, 1)")
        up = np.asarray(self.up, dtype=np.float64)
        check(
            "up",
            up.shape == (3,) and bool(np.isfinite(up).all()) and bool(np.linalg.norm(up) > 0),
            "be a non-zero 3-vector",
        )
