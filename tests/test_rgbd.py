"""Back-projection of depth images and fusion of cameras (numpy only, no rendering)."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from toolmacgyver.errors import InputError
from toolmacgyver.segmentation import (
    PointCloud,
    RGBDFrame,
    depth_to_points,
    frame_to_points,
    frames_to_cloud,
    fuse_clouds,
)

#: Back-projected points of an analytic depth image must match their ground truth to this [m].
EXACT_TOL = 1e-9
H, W = 48, 64
K = np.array([[50.0, 0.0, W / 2], [0.0, 55.0, H / 2], [0.0, 0.0, 1.0]])


def random_pose(rng: np.random.Generator) -> np.ndarray:
    pose = np.eye(4)
    pose[:3, :3] = Rotation.random(random_state=rng).as_matrix()
    pose[:3, 3] = rng.uniform(-1, 1, 3)
    return pose


def plane_depth(K: np.ndarray, normal_cam: np.ndarray, offset: float) -> np.ndarray:
    """Exact z-depth of the plane {x : n . x = offset} (camera frame) through every pixel centre."""
    v, u = np.meshgrid(np.arange(H) + 0.5, np.arange(W) + 0.5, indexing="ij")
    rays = np.stack([u, v, np.ones_like(u)], -1) @ np.linalg.inv(K).T  # z component 1: z-depth = scale
    return offset / (rays @ normal_cam)


def test_plane_points_lie_on_the_plane_in_the_world():
    rng = np.random.default_rng(7)
    pose = random_pose(rng)
    normal_cam = np.array([0.1, -0.2, 1.0]) / np.linalg.norm([0.1, -0.2, 1.0])
    depth = plane_depth(K, normal_cam, 0.9)
    cloud = depth_to_points(depth, K, pose)
    assert len(cloud) == H * W
    normal_world = pose[:3, :3] @ normal_cam
    offset_world = 0.9 + normal_world @ pose[:3, 3]
    assert np.abs(cloud.points @ normal_world - offset_world).max() < EXACT_TOL


def test_pixel_centre_convention_and_row_order():
    depth = np.full((H, W), 2.0)
    cloud = depth_to_points(depth, K, np.eye(4))
    points = cloud.points.reshape(H, W, 3)
    # The principal point (W/2, H/2) is the corner shared by the four central pixels: they straddle the axis.
    centre = points[H // 2 - 1 : H // 2 + 1, W // 2 - 1 : W // 2 + 1]
    assert np.allclose(centre[..., :2].mean(axis=(0, 1)), 0.0, atol=EXACT_TOL)
    assert points[0, 0, 0] == pytest.approx((0.5 - W / 2) * 2.0 / K[0, 0], abs=EXACT_TOL)
    assert points[0, 0, 1] < 0 < points[-1, 0, 1]  # row 0 is the top: y (down) negative
    assert np.array_equal(cloud.pixel_index, np.arange(H * W))


def test_rigid_transform_moves_the_cloud_rigidly():
    rng = np.random.default_rng(11)
    depth = rng.uniform(0.5, 2.0, (H, W))
    pose = random_pose(rng)
    local = depth_to_points(depth, K, np.eye(4)).points
    world = depth_to_points(depth, K, pose).points
    assert np.abs(world - (local @ pose[:3, :3].T + pose[:3, 3])).max() < EXACT_TOL


def test_skewed_intrinsics_invert_the_projection():
    rng = np.random.default_rng(3)
    skewed = K.copy()
    skewed[0, 1] = 4.0
    depth = rng.uniform(0.5, 2.0, (H, W))
    points = depth_to_points(depth, skewed, np.eye(4)).points
    projected = points @ skewed.T
    uv = projected[:, :2] / projected[:, 2:]
    v, u = np.divmod(np.arange(H * W), W)
    assert np.abs(uv - np.stack([u + 0.5, v + 0.5], 1)).max() < 1e-9


def test_invalid_pixels_are_dropped_and_max_depth_applies():
    depth = np.full((H, W), 1.0)
    depth[0, :5] = 0.0
    depth[1, :3] = np.nan
    depth[2, :2] = np.inf
    depth[3, :4] = 5.0
    cloud = depth_to_points(depth, K, np.eye(4), max_depth=3.0)
    assert len(cloud) == H * W - 5 - 3 - 2 - 4
    assert np.isfinite(cloud.points).all()
    assert cloud.points[:, 2].max() <= 3.0


def test_stride_depth_scale_and_colours():
    rng = np.random.default_rng(5)
    depth_mm = rng.integers(500, 2000, (H, W)).astype(np.uint16)
    rgb = rng.integers(0, 256, (H, W, 3)).astype(np.uint8)
    full = depth_to_points(depth_mm, K, np.eye(4), rgb=rgb, depth_scale=0.001)
    assert np.allclose(full.points[:, 2], depth_mm.reshape(-1) / 1000)
    assert np.array_equal(full.colors, rgb.reshape(-1, 3))
    strided = depth_to_points(depth_mm, K, np.eye(4), rgb=rgb, depth_scale=0.001, stride=3)
    v, u = np.divmod(strided.pixel_index, W)
    assert len(strided) == len(range(0, H, 3)) * len(range(0, W, 3))
    assert (v % 3 == 0).all() and (u % 3 == 0).all()
    assert np.abs(strided.points - full.points[strided.pixel_index]).max() < EXACT_TOL
    assert np.array_equal(strided.colors, rgb[v, u])
    as_float = depth_to_points(depth_mm, K, np.eye(4), rgb=rgb.astype(np.float64) / 255, depth_scale=0.001)
    assert np.array_equal(as_float.colors, rgb.reshape(-1, 3))


def test_fusion_concatenates_and_labels_cameras():
    rng = np.random.default_rng(2)
    frames = [RGBDFrame(rng.uniform(0.5, 1.5, (H, W)), K, random_pose(rng), camera=f"c{i}") for i in range(3)]
    frames[1].depth[:10] = 0.0
    fused = frames_to_cloud(frames)
    singles = [frame_to_points(f) for f in frames]
    assert len(fused) == sum(len(c) for c in singles)
    assert np.array_equal(np.bincount(fused.camera_index), [len(c) for c in singles])
    assert np.array_equal(fused.points, np.concatenate([c.points for c in singles]))
    assert fused.colors is None
    mixed = fuse_clouds([singles[0], PointCloud(np.zeros((2, 3)))])
    assert mixed.pixel_index is None and list(mixed.camera_index[-2:]) == [1, 1]
    sub = fused.select(fused.camera_index == 2)
    assert len(sub) == len(singles[2]) and np.array_equal(sub.pixel_index, singles[2].pixel_index)


def test_frame_camera_centre_and_robosuite_depth_shape():
    pose = random_pose(np.random.default_rng(1))
    frame = RGBDFrame(np.ones((H, W, 1)), K, pose)
    assert frame.depth.shape == (H, W)
    assert np.array_equal(frame.camera_center, pose[:3, 3])


GOOD_DEPTH = np.ones((H, W))


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"depth": np.ones(5)}, "depth must be a non-empty"),
        ({"depth": np.ones((0, 4))}, "depth must be a non-empty"),
        ({"depth": np.array([["a"]])}, "depth must hold numbers"),
        ({"depth": -GOOD_DEPTH}, "negative pixels"),
        ({"K": np.eye(2)}, r"K must be a \(3, 3\)"),
        ({"K": np.full((3, 3), np.nan)}, "K has non-finite"),
        ({"K": np.array([[1.0, 0, 0], [0.1, 1, 0], [0, 0, 1]])}, "upper triangular"),
        ({"K": np.diag([-1.0, 1.0, 1.0])}, "positive focal lengths"),
        ({"world_from_camera": np.eye(3)}, r"world_from_camera must be a \(4, 4\)"),
        ({"world_from_camera": np.full((4, 4), np.inf)}, "world_from_camera has non-finite"),
        ({"world_from_camera": np.ones((4, 4))}, "last row"),
        ({"world_from_camera": np.diag([1.0, 2.0, 1.0, 1.0])}, "orthonormal"),
        ({"world_from_camera": np.diag([1.0, 1.0, -1.0, 1.0])}, "reflection"),
        ({"rgb": np.zeros((H, W), np.uint8)}, "rgb must have shape"),
        ({"rgb": np.full((H, W, 3), 2.0)}, r"rgb as floats must lie in \[0, 1\]"),
        ({"rgb": np.zeros((H, W, 3), np.int32)}, "rgb must be uint8 or float"),
        ({"stride": 0}, "stride must be an integer >= 1"),
        ({"stride": 1.5}, "stride must be an integer >= 1"),
        ({"depth_scale": 0.0}, "depth_scale must be a positive"),
        ({"max_depth": -1.0}, "max_depth must be a positive"),
    ],
)
def test_depth_to_points_rejects_bad_input(kwargs, match):
    args = {"depth": GOOD_DEPTH, "K": K, "world_from_camera": np.eye(4)} | kwargs
    with pytest.raises(InputError, match=match):
        depth_to_points(args.pop("depth"), args.pop("K"), args.pop("world_from_camera"), **args)


def test_point_cloud_and_fusion_reject_bad_input():
    with pytest.raises(InputError, match=r"PointCloud.points must have shape \(n, 3\)"):
        PointCloud(np.zeros((4, 2)))
    with pytest.raises(InputError, match="non-finite rows"):
        PointCloud(np.array([[0.0, 0.0, np.nan]]))
    with pytest.raises(InputError, match="array of numbers"):
        PointCloud([["a", "b", "c"]])
    with pytest.raises(InputError, match=r"PointCloud\.colors"):
        PointCloud(np.zeros((4, 3)), colors=np.zeros((4, 3)))
    with pytest.raises(InputError, match=r"PointCloud\.camera_index"):
        PointCloud(np.zeros((4, 3)), camera_index=np.zeros(3, dtype=int))
    with pytest.raises(InputError, match=r"PointCloud\.pixel_index"):
        PointCloud(np.zeros((4, 3)), pixel_index=np.zeros(4))
    with pytest.raises(InputError, match="at least one PointCloud"):
        fuse_clouds([])
    with pytest.raises(InputError, match=r"clouds\[1\] must be a PointCloud"):
        fuse_clouds([PointCloud(np.zeros((1, 3))), np.zeros((1, 3))])
    with pytest.raises(InputError, match="at least one RGBDFrame"):
        frames_to_cloud([])
    with pytest.raises(InputError, match=r"frames\[0\] must be an RGBDFrame"):
        frames_to_cloud([GOOD_DEPTH])
    with pytest.raises(InputError, match=r"RGBDFrame\.world_from_camera"):
        RGBDFrame(GOOD_DEPTH, K, np.zeros((4, 4)))
    with pytest.raises(InputError, match=r"RGBDFrame\.rgb must have shape"):
        RGBDFrame(GOOD_DEPTH, K, np.eye(4), rgb=np.zeros((2, 2, 3), np.uint8))
