"""Scene segmentation stages on synthetic clouds: voxels, outliers, RANSAC plane, clusters, the pipeline."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from toolmacgyver.errors import InputError
from toolmacgyver.segmentation import (
    LABEL_TABLE,
    Plane,
    PointCloud,
    SceneSegmentationParams,
    euclidean_clusters,
    fit_plane_ransac,
    footprint_neck,
    remove_plane,
    segment_scene,
    statistical_outliers,
    voxel_downsample,
)

#: Recovered plane normals must be within this angle [deg] of the truth (1 mm noise, 30 % outliers).
NORMAL_TOL_DEG = 0.5
#: Recovered plane offsets within this [m].
OFFSET_TOL = 1e-3
#: Part purity and recall on clean synthetic scenes.
PURITY_TOL = 0.98
RECALL_TOL = 0.95
HORIZONTAL = Plane(np.array([0.0, 0.0, 1.0]), 0.8)


def noisy_plane(rng, normal, offset, n, sigma=0.001, half=0.5):
    plane = Plane(np.asarray(normal, float) / np.linalg.norm(normal), offset)
    basis = plane.basis()
    uv = rng.uniform(-half, half, (n, 2))
    return uv @ basis + plane.normal * (offset + rng.normal(0, sigma, n))[:, None], plane


def box_surface(rng, centre, half, n, yaw=0.0):
    """Points on the five faces of a box standing on z = centre_z - half_z (no bottom face)."""
    half = np.asarray(half, float)
    areas = np.array(
        [half[0] * half[1], half[1] * half[2], half[1] * half[2], half[0] * half[2], half[0] * half[2]]
    )
    face = rng.choice(5, size=n, p=areas / areas.sum())
    local = rng.uniform(-1, 1, (n, 3)) * half
    local[face == 0, 2] = half[2]
    local[face == 1, 0], local[face == 2, 0] = half[0], -half[0]
    local[face == 3, 1], local[face == 4, 1] = half[1], -half[1]
    return local @ Rotation.from_euler("z", yaw).as_matrix().T + centre


def tabletop_cloud(rng, objects, *, table_points=20000, below_points=3000):
    """A table at z = 0.8 (0.6 x 0.4 m), a floor below it and boxes; labels -1 table, -2 floor, i box."""
    table = np.column_stack([rng.uniform(-0.3, 0.3, (table_points, 2)), np.full(table_points, 0.8)])
    floor = np.column_stack([rng.uniform(-0.6, 0.6, (below_points, 2)), np.zeros(below_points)])
    clouds, labels = [table, floor], [np.full(table_points, -1), np.full(below_points, -2)]
    for i, (centre_xy, half, yaw) in enumerate(objects):
        points = box_surface(rng, (*centre_xy, 0.8 + half[2]), half, 3000, yaw)
        clouds.append(points)
        labels.append(np.full(len(points), i))
    return np.concatenate(clouds), np.concatenate(labels)


# --- voxel grid ---------------------------------------------------------------------------------------------


@pytest.mark.parametrize("voxel", [0.003, 0.01, 0.05])
def test_voxel_downsample_bounds(voxel):
    rng = np.random.default_rng(7)
    points = rng.uniform(-0.2, 0.3, (5000, 3))
    colors = rng.integers(0, 256, (5000, 3)).astype(np.uint8)
    grid = voxel_downsample(points, voxel, colors=colors)
    cells = np.floor((points - points.min(axis=0)) / voxel).astype(int)
    assert len(grid.points) == len(np.unique(cells, axis=0)) <= len(points)
    assert grid.counts.sum() == len(points)
    assert np.array_equal(np.bincount(grid.inverse), grid.counts)
    # every point lies in its voxel's cell, the centroid too, hence within the cell diagonal
    assert (np.linalg.norm(points - grid.points[grid.inverse], axis=1) <= np.sqrt(3) * voxel + 1e-12).all()
    one = cells[0]
    members = (cells == one).all(axis=1)
    assert np.allclose(grid.points[grid.inverse[0]], points[members].mean(axis=0))
    assert np.all(np.abs(grid.colors[grid.inverse[0]].astype(int) - colors[members].mean(axis=0)) <= 0.5)


def test_voxel_downsample_wide_grid_falls_back_to_row_unique():
    rng = np.random.default_rng(1)
    points = np.concatenate([rng.uniform(0, 1, (500, 3)), [[1e7, 1e7, 1e7]]])
    wide = voxel_downsample(points, 1e-4)  # > 2^62 cells: row-wise unique
    assert len(wide.points) == len(np.unique(np.floor(points / 1e-4), axis=0))
    assert np.allclose(wide.points[wide.inverse[-1]], points[-1])
    assert len(voxel_downsample(np.zeros((0, 3)), 0.1).points) == 0


def test_voxel_downsample_rejects_bad_input():
    with pytest.raises(InputError, match="voxel must be a positive"):
        voxel_downsample(np.zeros((3, 3)), 0.0)
    with pytest.raises(InputError, match="colors must be"):
        voxel_downsample(np.zeros((3, 3)), 0.1, colors=np.zeros((3, 3)))


# --- statistical outliers -----------------------------------------------------------------------------------


def test_statistical_outliers_flags_stray_points_only():
    rng = np.random.default_rng(3)
    dense = rng.normal(0, 0.02, (3000, 3))
    stray = rng.uniform(0.3, 0.6, (15, 3))
    outlier = statistical_outliers(np.concatenate([dense, stray]), neighbours=8, std_ratio=3.0)
    assert outlier[-15:].all()
    assert outlier[:-15].mean() < 0.01
    assert not statistical_outliers(dense[:5], neighbours=8).any()
    with pytest.raises(InputError, match="neighbours must be"):
        statistical_outliers(dense, neighbours=0)
    with pytest.raises(InputError, match="std_ratio must be"):
        statistical_outliers(dense, std_ratio=-1.0)


# --- RANSAC plane -------------------------------------------------------------------------------------------


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_ransac_recovers_a_tilted_plane_among_outliers(seed):
    rng = np.random.default_rng(seed)
    normal = np.array([0.0, 0.0, 1.0]) + rng.uniform(-0.3, 0.3, 3)
    inliers, truth = noisy_plane(rng, normal, 0.7, 7000)
    outliers = rng.uniform(-0.5, 1.5, (3000, 3))
    points = np.concatenate([inliers, outliers])
    fit = fit_plane_ransac(points, threshold=0.004, rng=np.random.default_rng(seed), max_tilt_deg=40)
    assert fit.status == "ok"
    angle = np.degrees(np.arccos(np.clip(fit.plane.normal @ truth.normal, -1, 1)))
    assert angle < NORMAL_TOL_DEG
    assert abs(fit.plane.offset - truth.offset) < OFFSET_TOL
    assert fit.plane.normal[2] > 0  # oriented along up = +z
    assert fit.inliers[:7000].mean() > 0.99
    assert fit.rms < 0.002
    again = fit_plane_ransac(points, threshold=0.004, rng=np.random.default_rng(seed), max_tilt_deg=40)
    assert np.array_equal(again.plane.normal, fit.plane.normal)  # same seed, same plane


def test_ransac_tilt_cone_skips_a_larger_wall():
    rng = np.random.default_rng(4)
    wall, _ = noisy_plane(rng, [1.0, 0.0, 0.0], 0.2, 6000)
    floor, truth = noisy_plane(rng, [0.0, 0.0, 1.0], 0.0, 3000)
    fit = fit_plane_ransac(np.concatenate([wall, floor]), threshold=0.004, rng=rng, max_tilt_deg=20)
    assert fit.plane.normal @ truth.normal > np.cos(np.radians(NORMAL_TOL_DEG))
    only_wall = fit_plane_ransac(wall, threshold=0.004, rng=rng, max_tilt_deg=20, iterations=100)
    assert only_wall.status == "no_plane" and only_wall.plane is None and not only_wall.inliers.any()


def test_ransac_rejects_bad_input():
    points = np.random.default_rng(0).normal(size=(10, 3))
    rng = np.random.default_rng(0)
    cases = [
        (dict(points=points[:2]), "at least 3 points"),
        (dict(threshold=0.0), "threshold must be a positive"),
        (dict(iterations=0), "iterations must be an integer"),
        (dict(confidence=1.0), "confidence must lie in"),
        (dict(rng=0), "rng must be a numpy.random.Generator"),
        (dict(up=(0, 0, 0)), "up must be a finite non-zero"),
        (dict(max_tilt_deg=120), "max_tilt_deg must lie in"),
    ]
    for override, match in cases:
        kwargs = {"points": points, "threshold": 0.01, "rng": rng} | override
        with pytest.raises(InputError, match=match):
            fit_plane_ransac(kwargs.pop("points"), **kwargs)


def test_plane_value_type_validates():
    with pytest.raises(InputError, match="unit length"):
        Plane(np.array([0.0, 0.0, 2.0]), 0.0)
    with pytest.raises(InputError, match="finite 3-vector"):
        Plane(np.array([0.0, 1.0]), 0.0)
    with pytest.raises(InputError, match="offset must be finite"):
        Plane(np.array([0.0, 0.0, 1.0]), np.nan)
    basis = HORIZONTAL.basis()
    assert np.allclose(basis @ basis.T, np.eye(2)) and np.allclose(basis @ HORIZONTAL.normal, 0)
    assert np.allclose(np.cross(basis[0], basis[1]), HORIZONTAL.normal)  # right-handed
    assert HORIZONTAL.flipped().signed_distance([[0, 0, 1.0]])[0] == pytest.approx(-0.2)


def test_remove_plane_keeps_what_stands_on_the_table():
    points = np.array(
        [[0, 0, 0.802], [0, 0, 0.81], [0, 0, 0.7], [0, 0, 0.0], [0, 0, 1.5], [2.0, 0, 0.9], [0.1, 0.1, 0.85]]
    )
    table = np.array([[x, y, 0.8] for x in (-0.5, 0.5) for y in (-0.5, 0.5)])
    keep = remove_plane(points, HORIZONTAL, margin=0.005, max_height=0.5, hull_points=table)
    assert keep.tolist() == [False, True, False, False, False, False, True]
    assert remove_plane(points, HORIZONTAL, margin=0.005).tolist() == [
        False,
        True,
        False,
        False,
        True,
        True,
        True,
    ]
    with pytest.raises(InputError, match="margin must be"):
        remove_plane(points, HORIZONTAL, margin=-1.0)
    with pytest.raises(InputError, match="max_height must be"):
        remove_plane(points, HORIZONTAL, margin=0.01, max_height=0.005)
    with pytest.raises(InputError, match="plane must be a Plane"):
        remove_plane(points, (0, 0, 1), margin=0.01)
    with pytest.raises(InputError, match="span no area"):
        remove_plane(points, HORIZONTAL, margin=0.005, hull_points=table[:2])


# --- clustering ---------------------------------------------------------------------------------------------


def test_euclidean_clusters_radius_sizes_and_order():
    rng = np.random.default_rng(5)
    big = rng.normal((0, 0, 0), 0.01, (400, 3))
    small = rng.normal((0.5, 0, 0), 0.01, (100, 3))
    tiny = rng.normal((0, 0.5, 0), 0.001, (5, 3))
    labels = euclidean_clusters(np.concatenate([small, big, tiny]), radius=0.02, min_points=10)
    assert set(labels[100:500]) == {0} and set(labels[:100]) == {1} and set(labels[500:]) == {-1}
    capped = euclidean_clusters(np.concatenate([small, big]), radius=0.02, max_points=200)
    assert set(capped[:100]) == {0} and set(capped[100:]) == {-1}
    pair = np.array([[0, 0, 0], [0.01, 0, 0.0]])
    assert euclidean_clusters(pair, radius=0.0101).tolist() == [0, 0]
    assert euclidean_clusters(pair, radius=0.0099).tolist() == [0, 1]
    assert len(euclidean_clusters(np.zeros((0, 3)), radius=0.01)) == 0
    with pytest.raises(InputError, match="radius must be"):
        euclidean_clusters(pair, radius=0.0)
    with pytest.raises(InputError, match="min_points must be"):
        euclidean_clusters(pair, radius=0.1, min_points=0)
    with pytest.raises(InputError, match="max_points must be"):
        euclidean_clusters(pair, radius=0.1, min_points=5, max_points=2)


def footprint(rng, shape, n=4000):
    xy = rng.uniform(-0.1, 0.1, (n * 4, 2))
    return np.column_stack([xy[shape(xy)][:n], np.full(min(n, shape(xy).sum()), 0.85)])


@pytest.mark.parametrize(
    "shape",
    [
        lambda p: (np.abs(p[:, 0]) < 0.06) & (np.abs(p[:, 1]) < 0.03),  # box
        lambda p: (p[:, 0] / 0.07) ** 2 + (p[:, 1] / 0.04) ** 2 < 1,  # ellipse
        lambda p: (np.abs(p[:, 0]) < 0.09) & (np.abs(p[:, 1]) < 0.012),  # long bar
    ],
)
def test_single_convex_footprints_have_no_neck(shape):
    points = footprint(np.random.default_rng(2), shape)
    assert footprint_neck(points, HORIZONTAL) is None
    assert footprint_neck(points, HORIZONTAL, cell=0.004) is None


def test_touching_discs_have_a_neck():
    def discs(p):
        return (np.hypot(p[:, 0] + 0.03, p[:, 1]) < 0.03) | (np.hypot(p[:, 0] - 0.035, p[:, 1]) < 0.035)

    ratio = footprint_neck(footprint(np.random.default_rng(2), discs), HORIZONTAL, cell=0.004)
    assert ratio is not None and ratio < 0.8
    with pytest.raises(InputError, match="cell must be"):
        footprint_neck(np.zeros((5, 3)), HORIZONTAL, cell=0.0)
    with pytest.raises(InputError, match="neck_ratio must lie"):
        footprint_neck(np.zeros((5, 3)), HORIZONTAL, cell=0.01, neck_ratio=1.0)


# --- the pipeline on synthetic clouds -----------------------------------------------------------------------

OBJECTS = [
    ((-0.15, -0.1), (0.03, 0.02, 0.04), 0.3),
    ((0.12, 0.08), (0.05, 0.015, 0.01), -0.7),
    ((0.0, 0.1), (0.02, 0.02, 0.06), 0.0),
]


def purity_and_recall(result, truth, findable):
    """Per part: fraction of its points from its main object, and of that object's findable points."""
    purity, recall = [], []
    for k in range(len(result.parts)):
        members = truth[result.labels == k]
        values, counts = np.unique(members, return_counts=True)
        purity.append(counts.max() / len(members))
        obj = values[counts.argmax()]
        recall.append(
            ((result.labels == k) & (truth == obj) & findable).sum() / ((truth == obj) & findable).sum()
        )
    return np.array(purity), np.array(recall)


def test_segment_scene_finds_each_box_on_a_cloud():
    rng = np.random.default_rng(8)
    points, truth = tabletop_cloud(rng, OBJECTS)
    result = segment_scene(PointCloud(points), rng=np.random.default_rng(0))
    assert result.ok and len(result.parts) == len(OBJECTS)
    # Points within the plane margin (plus a voxel, since voxels average) belong to the table by design.
    params = SceneSegmentationParams()
    findable = points[:, 2] > 0.8 + params.plane_margin + params.voxel_size
    purity, recall = purity_and_recall(result, truth, findable)
    assert purity.min() >= PURITY_TOL and recall.min() >= RECALL_TOL
    centroids = np.array([info.centroid for info in result.part_info])
    assert np.all(np.diff(centroids[:, 0]) > 0)  # sorted by x
    assert np.abs(result.table.normal @ [0, 0, 1] - 1) < 1e-4 and abs(result.table.offset - 0.8) < OFFSET_TOL
    assert (result.labels[truth == -1] == LABEL_TABLE).mean() > 0.99
    assert (result.labels[truth == -2] < 0).all()  # the floor is no part
    assert not any(info.merged for info in result.part_info) and not result.warnings
    assert set(result.timings) >= {"backproject", "voxel", "ransac", "outliers", "clustering", "total"}
    assert np.array_equal(result.part_cloud(0).points, result.parts[0])
    same = segment_scene(points, rng=np.random.default_rng(0))
    assert all(np.array_equal(a, b) for a, b in zip(same.parts, result.parts, strict=True))


def test_the_table_is_the_highest_large_plane():
    rng = np.random.default_rng(12)
    points, _ = tabletop_cloud(rng, OBJECTS, table_points=12000, below_points=30000)  # 3x more floor
    result = segment_scene(points, rng=np.random.default_rng(0))
    assert abs(result.table.offset - 0.8) < OFFSET_TOL and len(result.parts) == len(OBJECTS)
    only_floor = segment_scene(points, params=SceneSegmentationParams(table_candidates=1), rng=rng)
    assert abs(only_floor.table.offset) < OFFSET_TOL  # the largest plane alone would be the floor


def test_segment_scene_says_when_touching_objects_merge():
    rng = np.random.default_rng(9)
    # a box's corner 2 mm from another box's face: closer than cluster_radius, so one cluster with a waist
    corner = 0.025 * np.sqrt(2)
    touching = [
        ((0.0, 0.0), (0.03, 0.03, 0.03), 0.0),
        ((0.03 + corner + 0.002, 0.0), (0.025, 0.025, 0.02), np.pi / 4),
    ]
    points, _ = tabletop_cloud(rng, touching)
    result = segment_scene(points, rng=np.random.default_rng(0))
    assert len(result.parts) == 1 and result.part_info[0].merged
    assert any("touching objects" in w for w in result.warnings)


def test_segment_scene_statuses():
    rng = np.random.default_rng(10)
    empty, _ = tabletop_cloud(rng, [])
    result = segment_scene(empty, rng=rng)
    assert result.status == "no_parts" and result.parts == () and result.table is not None
    wall, _ = noisy_plane(rng, [1.0, 0.0, 0.0], 0.2, 3000)
    assert segment_scene(wall, rng=rng).status == "no_table"
    assert segment_scene(np.zeros((2, 3)), rng=rng).status == "no_points"


def test_segment_scene_rejects_bad_input():
    with pytest.raises(InputError, match="rng must be"):
        segment_scene(np.zeros((5, 3)), rng=0)
    with pytest.raises(InputError, match="params must be"):
        segment_scene(np.zeros((5, 3)), params={}, rng=np.random.default_rng(0))
    with pytest.raises(InputError, match="scene must be"):
        segment_scene("cloud.ply", rng=np.random.default_rng(0))


@pytest.mark.parametrize(
    ("field", "value", "match"),
    [
        ("voxel_size", 0.0, "voxel_size must be a positive distance"),
        ("plane_threshold", np.nan, "plane_threshold must be a positive distance"),
        ("max_depth", -1.0, "max_depth must be a positive distance"),
        ("plane_margin", -0.01, "plane_margin must be a distance >= 0"),
        ("max_height", 0.001, "max_height must exceed plane_margin"),
        ("cluster_radius", 0.002, "cluster_radius must exceed voxel_size"),
        ("stride", 0, "stride must be an integer >= 1"),
        ("table_candidates", 1.5, "table_candidates must be an integer >= 1"),
        ("max_cluster_points", 3, "max_cluster_points must be an integer >= min_cluster_points"),
        ("plane_confidence", 1.0, "plane_confidence must lie in"),
        ("max_tilt_deg", 95.0, "max_tilt_deg must lie in"),
        ("min_table_fraction", 0.0, "min_table_fraction must lie in"),
        ("min_table_ratio", 0.0, "min_table_ratio must lie in"),
        ("outlier_std_ratio", -1.0, "outlier_std_ratio must be >= 0"),
        ("cluster_height_scale", 2.0, "cluster_height_scale must lie in"),
        ("noise_sigmas", 0.0, "noise_sigmas must be a positive number"),
        ("neck_ratio", 1.5, "neck_ratio must lie in"),
        ("up", (0.0, 0.0, 0.0), "up must be a non-zero 3-vector"),
    ],
)
def test_params_reject_bad_values(field, value, match):
    with pytest.raises(InputError, match=f"SceneSegmentationParams.{field}"):
        SceneSegmentationParams(**{field: value})
    with pytest.raises(InputError, match=match):
        SceneSegmentationParams(**{field: value})


def test_support_completion_gives_a_low_part_walls():
    """A 4 mm plate, lower than the 5 mm wall spacing, still gets wall points between the table and its top:
    without them its top and footprint fit a flat superquadric of any extent."""
    from toolmacgyver.segmentation import complete_on_support
    from toolmacgyver.segmentation.scene_support import MIN_WALL_LEVELS, SUPPORT_SPACING

    rng = np.random.default_rng(3)
    top = np.column_stack(
        [rng.uniform(-0.05, 0.05, 3000), rng.uniform(-0.04, 0.04, 3000), np.full(3000, 0.804)]
    )
    added = complete_on_support(top, HORIZONTAL)[len(top) :]
    heights = HORIZONTAL.signed_distance(added)
    walls = added[heights > 1e-9]
    assert heights.min() > -1e-9 and heights.max() < 0.004
    outline = len(np.unique(np.floor(walls[:, :2] / SUPPORT_SPACING), axis=0))
    assert outline > 0 and len(walls) >= MIN_WALL_LEVELS * outline
    # walls stand on the outline only
    assert not np.any((np.abs(walls[:, 0]) < 0.04) & (np.abs(walls[:, 1]) < 0.03))
