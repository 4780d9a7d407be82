"""Simulated RGB-D cameras: intrinsics, OpenCV poses, exact metric depth, geom groups, renderer handling."""

import types

import mujoco
import numpy as np
import pytest

from toolmacgyver.errors import InputError
from toolmacgyver.segmentation import frame_to_points
from toolmacgyver.sim.camera import (
    ALL_GEOMGROUPS,
    RgbdCamera,
    camera_intrinsics,
    render_rgbd,
    world_from_camera,
)
from toolmacgyver.sim.tabletop_scene import TABLE_HALF_SIZE, TABLE_TOP, make_object, tabletop_xml

#: Back-projected depth of a known surface must match it within this [m] (MuJoCo's depth is exact).
EXACT_DEPTH_TOL = 1e-3
#: At most this fraction of a robosuite scene's pixels may miss the ray-cast depth (mesh silhouettes).
SILHOUETTE_FRACTION = 1e-3
#: Rotation matrices must be orthonormal / look-at directions match within this.
AXIS_TOL = 1e-6
W, H = 160, 120

SPHERE_XML = """<mujoco>
  <visual><global offwidth="320" offheight="240"/></visual>
  <worldbody>
    <light pos="0 0 3" dir="0 0 -1" directional="true"/>
    <geom name="ball" type="sphere" size="0.1" pos="0.05 -0.03 0.4" group="1"/>
    <geom name="hidden" type="box" size="0.05 0.05 0.05" pos="-0.2 0.15 0.4" group="0"/>
    <camera name="fovy" pos="0 0 1.2" fovy="50"/>
    <geom name="slab" type="box" size="0.5 0.5 0.05" pos="0 0 0.05" group="1"/>
    <camera name="tilted" pos="0.1 -0.5 0.6" xyaxes="1 0 0 0 0.8 0.6" fovy="40"/>
    <camera name="sensor" pos="-0.1 -0.5 0.6" xyaxes="0.96 0.28 0 -0.168 0.576 0.8" sensorsize="0.006 0.0045"
            focal="0.004 0.0042" principal="0.0004 -0.0002" resolution="160 120"/>
    <camera name="sky" pos="0 0 2" xyaxes="1 0 0 0 -1 0"/>
    <camera name="ortho" pos="0 0 2" projection="orthographic" fovy="1"/>
    <body name="slider" pos="0 0 1">
      <joint name="slide" type="slide" axis="1 0 0"/>
      <geom type="sphere" size="0.01" mass="0.1" contype="0" conaffinity="0"/>
      <camera name="riding" pos="0 0 0.5"/>
    </body>
  </worldbody>
</mujoco>"""


@pytest.fixture(scope="module")
def sphere_scene():
    model = mujoco.MjModel.from_xml_string(SPHERE_XML)
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    return model, data


@pytest.fixture(scope="module")
def table_scene():
    objects = [make_object("obj0", "box", (0.03, 0.03, 0.03), 0.05, 0.0, 0.3)]
    model = mujoco.MjModel.from_xml_string(tabletop_xml(objects))
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    return model, data


def test_fovy_intrinsics_formula(sphere_scene):
    model, _ = sphere_scene
    K = camera_intrinsics(model, "fovy", W, H)
    f = 0.5 * H / np.tan(np.radians(50) / 2)
    assert np.allclose(K, [[f, 0, W / 2], [0, f, H / 2], [0, 0, 1]])


@pytest.mark.parametrize("camera", ["overhead", "oblique"])
def test_table_depth_is_exact(table_scene, camera):
    model, data = table_scene
    with RgbdCamera(model, camera, width=W, height=H, geomgroup="all") as rgbd:
        frame = rgbd.render(data)
        geoms = rgbd.render_segmentation(data)
    cloud = frame_to_points(frame)
    table = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, "table")
    top = cloud.points[(geoms.reshape(-1)[cloud.pixel_index] == table)]
    hx, hy, _ = TABLE_HALF_SIZE
    inside = (np.abs(top[:, 0]) < hx - 1e-4) & (np.abs(top[:, 1]) < hy - 1e-4)
    top = top[inside]  # the oblique camera also sees the table's sides, at |x| = hx or |y| = hy
    assert len(top) > 0.2 * W * H
    assert np.abs(top[:, 2] - TABLE_TOP).max() < EXACT_DEPTH_TOL
    assert frame.rgb.shape == (H, W, 3) and frame.rgb.dtype == np.uint8 and frame.camera == camera


@pytest.mark.parametrize("samples", [0, 4], ids=["model-no-msaa", "model-msaa"])
def test_depth_matches_ray_casts_everywhere_including_silhouettes(samples):
    """Every pixel's depth equals the z-depth of a ray cast through its centre, along the boxes' silhouettes
    too (a multisampled pass resolves depth there to a blend of surfaces), whatever offscreen multisampling
    the model asks for. Boxes only: MuJoCo renders spheres and cylinders tessellated but ray-casts them
    exactly, so their silhouettes differ by design."""
    objects = [
        make_object("near", "box", (0.03, 0.02, 0.05), 0.05, -0.05, 0.3),
        make_object("far", "box", (0.04, 0.04, 0.02), 0.05, 0.08, 0.6),
    ]
    model = mujoco.MjModel.from_xml_string(tabletop_xml(objects))
    model.vis.quality.offsamples = samples
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    with RgbdCamera(model, "oblique", width=W, height=H, geomgroup="all") as rgbd:
        frame = rgbd.render(data)
    assert model.vis.quality.offsamples == samples  # the model is left as it was
    pose = world_from_camera(model, data, "oblique")
    groups = np.ones(mujoco.mjNGROUP, dtype=np.uint8)
    rays = np.linalg.inv(frame.K) @ np.stack(
        [*(np.meshgrid(np.arange(W) + 0.5, np.arange(H) + 0.5)), np.ones((H, W))]
    ).reshape(3, -1)
    truth = np.zeros(H * W)
    for k, ray in enumerate(rays.T):
        direction = pose[:3, :3] @ ray
        geom = np.array([-1], dtype=np.int32)
        distance = mujoco.mj_ray(
            model, data, pose[:3, 3], direction / np.linalg.norm(direction), groups, 1, -1, geom
        )
        truth[k] = distance / np.linalg.norm(ray) if distance >= 0 else 0.0
    assert (truth > 0).mean() > 0.5
    assert np.abs(frame.depth.reshape(-1) - truth).max() < EXACT_DEPTH_TOL


@pytest.mark.parametrize("camera", ["tilted", "sensor"])
def test_tilted_plane_points_lie_on_the_plane(sphere_scene, camera):
    """Checks K and the pose of a fovy camera and of a sensor-size camera with an off-centre principal point.

    Both look obliquely at the top face of a slab, so every back-projected z depends on K and the pose.
    """
    model, data = sphere_scene
    with RgbdCamera(model, camera, width=W, height=H) as rgbd:
        cloud = frame_to_points(rgbd.render(data))
        geoms = rgbd.render_segmentation(data).reshape(-1)[cloud.pixel_index]
    slab = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, "slab")
    inside = (np.abs(cloud.points[:, 0]) < 0.5 - 1e-4) & (np.abs(cloud.points[:, 1]) < 0.5 - 1e-4)
    on_top = (geoms == slab) & inside  # not the slab's sides
    assert on_top.sum() > 0.3 * W * H
    assert np.abs(cloud.points[on_top, 2] - 0.1).max() < EXACT_DEPTH_TOL


def test_world_from_camera_uses_opencv_axes(table_scene):
    model, data = table_scene
    overhead = world_from_camera(model, data, "overhead")
    assert np.allclose(overhead[:3, :3], np.diag([1.0, -1.0, -1.0]), atol=AXIS_TOL)
    oblique = world_from_camera(model, data, "oblique")
    rotation = oblique[:3, :3]
    assert np.allclose(rotation.T @ rotation, np.eye(3), atol=AXIS_TOL) and np.linalg.det(rotation) > 0
    to_centre = np.array([0.0, 0.0, TABLE_TOP]) - oblique[:3, 3]
    assert np.allclose(rotation[:, 2], to_centre / np.linalg.norm(to_centre), atol=AXIS_TOL)  # z forward
    assert rotation[2, 1] < 0  # y (image down) points down in the world


def test_camera_follows_the_state():
    model = mujoco.MjModel.from_xml_string(SPHERE_XML)
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    before = world_from_camera(model, data, "riding")
    data.qpos[0] = 0.25
    mujoco.mj_forward(model, data)
    after = world_from_camera(model, data, "riding")
    assert np.allclose(after[:3, 3] - before[:3, 3], [0.25, 0, 0])


def test_geom_groups_and_background(sphere_scene):
    model, data = sphere_scene
    ball, hidden = (mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, n) for n in ("ball", "hidden"))
    with RgbdCamera(model, "fovy", width=W, height=H) as robosuite_view:  # group 1 only
        geoms = robosuite_view.render_segmentation(data)
        frame = robosuite_view.render(data)
        second = robosuite_view.render(data)  # one renderer, repeated renders
    assert ball in set(np.unique(geoms)) and hidden not in set(np.unique(geoms))
    assert np.array_equal(frame.depth, second.depth)
    assert np.array_equal(frame.depth == 0, geoms == -1)  # background pixels, and only they, carry no depth
    with RgbdCamera(model, "fovy", width=W, height=H, geomgroup=ALL_GEOMGROUPS) as everything:
        assert {ball, hidden} <= set(np.unique(everything.render_segmentation(data)))
    sky = render_rgbd(model, data, "sky", width=32, height=24)
    assert not sky.depth.any()


def test_render_rgbd_reuses_a_given_renderer(sphere_scene):
    model, data = sphere_scene
    with RgbdCamera(model, "fovy", width=W, height=H) as rgbd:
        reference = rgbd.render(data)
    model.vis.quality.offsamples = 0  # as RgbdCamera's own renderer (see the ray-cast test above)
    try:
        renderer = mujoco.Renderer(model, height=H, width=W)
    finally:
        model.vis.quality.offsamples = 4
    try:
        frame = render_rgbd(model, data, "fovy", width=W, height=H, renderer=renderer)
        again = render_rgbd(model, data, "fovy", width=W, height=H, renderer=renderer)
        with pytest.raises(InputError, match="renderer is 160x120 px, but 80x60"):
            render_rgbd(model, data, "fovy", width=80, height=60, renderer=renderer)
        other = mujoco.MjModel.from_xml_string(SPHERE_XML)
        with pytest.raises(InputError, match=r"renderer must be a mujoco\.Renderer created for this model"):
            render_rgbd(other, data, "fovy", width=W, height=H, renderer=renderer)
    finally:
        renderer.close()
    assert np.array_equal(frame.depth, reference.depth) and np.array_equal(again.rgb, reference.rgb)


def test_camera_input_errors(sphere_scene):
    model, data = sphere_scene
    with pytest.raises(InputError, match=r"camera 'nope' is not in the model; its cameras are \['fovy'"):
        camera_intrinsics(model, "nope", W, H)
    with pytest.raises(InputError, match=r"id in \[0, 6\)"):
        camera_intrinsics(model, 7, W, H)
    with pytest.raises(InputError, match="orthographic"):
        camera_intrinsics(model, "ortho", W, H)
    with pytest.raises(InputError, match="width must be a positive"):
        camera_intrinsics(model, "fovy", 0, H)
    wrapper = types.SimpleNamespace(_model=model)
    with pytest.raises(InputError, match=r"env\.mj_model"):
        camera_intrinsics(wrapper, "fovy", W, H)
    with pytest.raises(InputError, match=r"env\.mj_data"):
        world_from_camera(model, types.SimpleNamespace(_data=data), "fovy")
    with pytest.raises(InputError, match="exceeds the model's offscreen buffer 320x240"):
        RgbdCamera(model, "fovy", width=640, height=480)
    with pytest.raises(InputError, match="geomgroup must be 'all' or 6 flags"):
        RgbdCamera(model, "fovy", width=W, height=H, geomgroup=(1, 1))
    with pytest.raises(InputError, match="geomgroup must be"):
        RgbdCamera(model, "fovy", width=W, height=H, geomgroup="visual")
    camera = RgbdCamera(model, "fovy", width=32, height=24)
    camera.close()
    camera.close()  # idempotent
    with pytest.raises(InputError, match="RgbdCamera 'fovy' is closed"):
        camera.render(data)


def test_robosuite_scene_depth_matches_ray_casts():
    """The hammer scene's overhead frame (robot meshes, parts, fixture): the depth is the ray-cast z-depth
    at all but a handful of pixels whose centres graze a robot mesh's silhouette (7 of 76,800 at 320x240;
    MuJoCo's own two-pass depth is more than 1 mm off at ~0.4 % of the pixels)."""
    from toolmacgyver.control import make_env

    env = make_env("ToolConstructionHammer", "Panda", seed=0)
    try:
        env.reset()
        model, data = env.sim.model._model, env.sim.data._data
        with RgbdCamera(model, "overhead", width=320, height=240) as rgbd:
            frame = rgbd.render(data)
        pose = world_from_camera(model, data, "overhead")
        groups = np.array([0, 1, 0, 0, 0, 0], dtype=np.uint8)  # robosuite's visual geoms, as rendered
        rng = np.random.default_rng(11)
        errors = []
        for row, col in zip(rng.integers(0, 240, 3000), rng.integers(0, 320, 3000), strict=True):
            ray = np.linalg.inv(frame.K) @ [col + 0.5, row + 0.5, 1.0]
            direction = pose[:3, :3] @ ray
            geom = np.array([-1], dtype=np.int32)
            distance = mujoco.mj_ray(
                model, data, pose[:3, 3], direction / np.linalg.norm(direction), groups, 1, -1, geom
            )
            truth = distance / np.linalg.norm(ray) if distance >= 0 else 0.0
            errors.append(abs(frame.depth[row, col] - truth))
        assert np.mean(np.asarray(errors) > EXACT_DEPTH_TOL) < SILHOUETTE_FRACTION
    finally:
        env.close()
