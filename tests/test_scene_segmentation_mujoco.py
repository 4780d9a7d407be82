"""Scene segmentation on rendered MuJoCo table scenes, against MuJoCo's per-pixel segmentation."""

import mujoco
import numpy as np
import pytest

from toolmacgyver.segmentation import (
    RGBDFrame,
    SceneSegmentationParams,
    frames_to_cloud,
    segment_scene,
    voxel_downsample,
)
from toolmacgyver.sim.camera import RgbdCamera
from toolmacgyver.sim.tabletop_scene import (
    TABLE_HALF_SIZE,
    TABLE_TOP,
    make_object,
    random_objects,
    tabletop_xml,
)

#: Issue 4: every object in its own cluster with at least this point purity ...
PURITY_TOL = 0.98
#: ... and the cluster centroid within this [m] of the centroid of the object's visible surface.
CENTROID_TOL = 0.005
#: Fraction of an object's visible points that its cluster holds (the plane margin cuts the bottom rim).
RECALL_TOL = 0.9
#: MuJoCo's depth is exact: table points within this [m] of the table plane.
PLANE_TOL = 1e-3
#: The fitted table plane's normal within this angle [deg] of +z.
NORMAL_TOL_DEG = 0.1
W, H = 320, 240
SEEDS = (0, 1, 2)


def render(objects, cameras=("overhead", "oblique")):
    model = mujoco.MjModel.from_xml_string(tabletop_xml(objects))
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    frames, truths = [], []
    for name in cameras:
        with RgbdCamera(model, name, width=W, height=H, geomgroup="all") as camera:
            frames.append(camera.render(data))
            truths.append(camera.render_segmentation(data))
    geoms = [mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, o.name) for o in objects]
    table = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, "table")
    return frames, truths, geoms, table


def truth_of(cloud, truths):
    """The geom id each point of a fused cloud was rendered from."""
    out = np.empty(len(cloud), dtype=np.int64)
    for i, image in enumerate(truths):
        mine = cloud.camera_index == i
        out[mine] = image.reshape(-1)[cloud.pixel_index[mine]]
    return out


@pytest.fixture(scope="module", params=SEEDS)
def scene(request):
    rng = np.random.default_rng(request.param)
    objects = random_objects(rng, int(rng.integers(4, 7)))
    return render(objects)


@pytest.mark.parametrize("n_cameras", [1, 2])
def test_each_object_gets_its_own_pure_cluster(scene, n_cameras):
    frames, truths, geoms, _ = scene
    frames, truths = frames[:n_cameras], truths[:n_cameras]
    result = segment_scene(frames, rng=np.random.default_rng(0))
    assert result.ok and len(result.parts) == len(geoms)
    truth = truth_of(result.cloud, truths)
    visible = frames_to_cloud(frames)
    visible_truth = truth_of(visible, truths)
    owners = []
    for k, info in enumerate(result.part_info):
        values, counts = np.unique(truth[result.labels == k], return_counts=True)
        owner = values[counts.argmax()]
        owners.append(owner)
        assert counts.max() / counts.sum() >= PURITY_TOL
        seen = visible_truth == owner
        assert ((result.labels == k) & (truth == owner)).sum() / seen.sum() >= RECALL_TOL
        assert np.linalg.norm(info.centroid - visible.points[seen].mean(axis=0)) < CENTROID_TOL
        assert not info.merged
    assert sorted(owners) == sorted(geoms)  # one cluster per object
    assert not result.warnings


def test_table_points_lie_on_the_fitted_plane(scene):
    frames, truths, _, table = scene
    result = segment_scene(frames, rng=np.random.default_rng(0))
    truth = truth_of(result.cloud, truths)
    points = result.cloud.points[truth == table]
    hx, hy, _ = TABLE_HALF_SIZE
    top = points[(np.abs(points[:, 0]) < hx - 1e-4) & (np.abs(points[:, 1]) < hy - 1e-4)]  # not its sides
    assert np.abs(top[:, 2] - TABLE_TOP).max() < PLANE_TOL
    assert np.degrees(np.arccos(result.table.normal[2])) < NORMAL_TOL_DEG
    assert abs(result.table.offset - TABLE_TOP) < PLANE_TOL


def test_two_cameras_cover_more_of_each_object(scene):
    frames, truths, geoms, _ = scene
    one = frames_to_cloud(frames[:1])
    both = frames_to_cloud(frames)
    one_truth, both_truth = truth_of(one, truths[:1]), truth_of(both, truths)
    for geom in geoms:
        # surface covered = occupied 4 mm voxels of the object's points
        covered_one = len(voxel_downsample(one.points[one_truth == geom], 0.004).points)
        covered_both = len(voxel_downsample(both.points[both_truth == geom], 0.004).points)
        assert covered_both > covered_one


def test_touching_objects_are_reported_as_merged():
    objects = [
        make_object("obj0", "cylinder", (0.03, 0.03), -0.05, 0.0, 0.0),
        make_object("obj1", "cylinder", (0.035, 0.02), -0.05 + 0.03 + 0.035 + 0.001, 0.0, 0.0),  # 1 mm apart
        make_object("obj2", "box", (0.03, 0.02, 0.02), 0.2, 0.15, 0.4),
    ]
    frames, _, _, _ = render(objects, cameras=("overhead",))
    result = segment_scene(frames, rng=np.random.default_rng(0))
    assert len(result.parts) == 2
    merged = [info.merged for info in result.part_info]
    assert merged == [True, False]  # parts sorted by x: the pair first
    assert len(result.warnings) == 1 and "touching objects" in result.warnings[0]


def test_empty_table_and_missing_depth_pixels():
    frames, _, _, _ = render([], cameras=("overhead",))
    empty = segment_scene(frames, rng=np.random.default_rng(0))
    assert empty.status == "no_parts" and abs(empty.table.offset - TABLE_TOP) < PLANE_TOL

    rng = np.random.default_rng(4)
    objects = random_objects(rng, 5)
    frames, _, geoms, _ = render(objects, cameras=("overhead",))
    depth = frames[0].depth.copy()
    holes = rng.random(depth.shape)
    depth[holes < 0.05] = np.nan  # a real camera's dropouts
    depth[holes > 0.95] = 0.0
    holed = RGBDFrame(depth, frames[0].K, frames[0].world_from_camera, frames[0].rgb, "overhead")
    result = segment_scene([holed], rng=np.random.default_rng(0))
    assert len(result.parts) == len(geoms)
    assert len(result.cloud) == np.isfinite(depth).sum() - (depth == 0).sum()


#: Gaussian depth noise [m] of a real RGB-D camera at ~1 m, three times what the default thresholds assume.
CAMERA_NOISE = 0.003
#: Relative accuracy of the measured table noise (voxels group points by their noisy height, so their
#: means do not average the noise down much).
NOISE_ESTIMATE_TOL = 0.3


def test_thresholds_adapt_to_a_noisy_camera(scene):
    frames, truths, geoms, _ = scene
    rng = np.random.default_rng(6)
    depth = frames[0].depth.copy()
    depth[depth > 0] += rng.normal(0, CAMERA_NOISE, int((depth > 0).sum()))
    noisy = RGBDFrame(depth, frames[0].K, frames[0].world_from_camera, frames[0].rgb, "overhead")
    result = segment_scene([noisy], rng=np.random.default_rng(0))
    assert len(result.parts) == len(geoms)
    truth = truth_of(result.cloud, truths[:1])
    for k in range(len(result.parts)):
        _, counts = np.unique(truth[result.labels == k], return_counts=True)
        assert counts.max() / counts.sum() >= PURITY_TOL
    assert any("widened" in w for w in result.warnings)
    assert abs(result.table_noise / CAMERA_NOISE - 1) < NOISE_ESTIMATE_TOL
    fixed = segment_scene([noisy], params=SceneSegmentationParams(adapt_to_noise=False), rng=rng)
    assert len(fixed.parts) > len(geoms)  # without adapting, the table's noise turns into parts
    clean = segment_scene(frames[:1], rng=np.random.default_rng(0))
    assert clean.table_noise < 1e-4 and not clean.warnings


def test_a_4mm_plate_is_found_with_the_simulator_thresholds():
    """The spatula's blade: the defaults (for millimetre noise) take a 4 mm plate for the table; with the
    exact-depth thresholds perception uses, it is its own pure cluster and the table stays flat."""
    from toolmacgyver.sim.perception import SIM_SEGMENTATION

    objects = [
        make_object("blade", "box", (0.05, 0.04, 0.002), 0.05, 0.0, 0.1),
        make_object("block", "box", (0.03, 0.02, 0.02), -0.15, 0.1, 0.3),
    ]
    frames, truths, geoms, _ = render(objects)
    default = segment_scene(frames, rng=np.random.default_rng(0))
    assert len(default.parts) == 1  # the block only: the plate is lost in the default margin
    result = segment_scene(frames, params=SIM_SEGMENTATION, rng=np.random.default_rng(0))
    assert result.ok and len(result.parts) == 2 and not result.warnings
    truth = truth_of(result.cloud, truths)
    owners = set()
    for k in range(2):
        values, counts = np.unique(truth[result.labels == k], return_counts=True)
        assert counts.max() / counts.sum() >= PURITY_TOL
        owners.add(int(values[counts.argmax()]))
    assert owners == set(geoms)
    assert np.degrees(np.arccos(result.table.normal[2])) < NORMAL_TOL_DEG
