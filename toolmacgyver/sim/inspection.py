"""Looking at the parts from around the table, for the magnets on their sides.

The overhead camera sees the parts' tops; a magnet on the end of a handle or the side of a block faces
sideways. Before building with unknown attachments the robot looks at each part from ``views`` bearings
around it, from above at ``elevation_deg`` (free MuJoCo cameras aimed at the part, near enough that a
magnet is a few hundred pixels and that a view from the robot's side stands in front of the robot, not
behind it), and :func:`toolmacgyver.segmentation.magnets.find_magnets` finds the magnets in
those frames. In these views every magnet is drawn alike, nickel-plated (:data:`NICKEL_RGBA`): a camera does
not see a magnet's pole; the colours by pole are for the viewer only. The robot's own pixels are removed
(the self-filter of :mod:`toolmacgyver.sim.perception`).
"""

from __future__ import annotations

from contextlib import contextmanager

import mujoco
import numpy as np

from ..segmentation import RGBDFrame
from .camera import BACKGROUND_FRACTION, PERCEPTION_RENDER_OFF, _make_renderer, _render_both
from .parts import MAGNET_SITE_GROUP

#: How a nickel-plated magnet is drawn in the inspection views (RGBA).
NICKEL_RGBA = (0.78, 0.79, 0.81, 1.0)
#: Bearings around the parts and the height of the views above them [deg]: every side of a part faces
#: some view within 30 degrees of bearing.
VIEWS = 6
ELEVATION_DEG = 35.0
#: Image size [px] of each view.
WIDTH, HEIGHT = 640, 480
#: The views stand back so that the part fills at most this fraction of the image's height, and at least
#: MIN_DISTANCE [m] from the part's centre.
FILL = 0.6
MIN_DISTANCE = 0.25


@contextmanager
def _magnets_drawn(model: mujoco.MjModel, sites: np.ndarray):
    """Magnet ``sites`` drawn nickel-plated inside the block, in their own colours again after it."""
    rgba = model.site_rgba[sites].copy()
    model.site_rgba[sites] = NICKEL_RGBA
    try:
        yield
    finally:
        model.site_rgba[sites] = rgba


def magnet_sites(env) -> np.ndarray:
    """Site ids of every part's magnets in ``env``'s model."""
    model = env.mj_model
    names = [name for part in env.parts.values() for name in part.magnet_sites]
    return np.array([model.site(name).id for name in names], dtype=int)


def inspection_frames(
    env,
    targets,
    *,
    views: int = VIEWS,
    elevation_deg: float = ELEVATION_DEG,
    robot: np.ndarray | None = None,
) -> tuple[RGBDFrame, ...]:
    """RGB-D frames of the scene from ``views`` bearings around each of ``targets`` ((centre (3,) [m],
    radius [m]) of each part), magnets drawn nickel-plated; pixels of ``robot`` geoms (ids) carry no
    depth."""
    model, data = env.mj_model, env.mj_data
    model.vis.global_.offwidth = max(model.vis.global_.offwidth, WIDTH)
    model.vis.global_.offheight = max(model.vis.global_.offheight, HEIGHT)
    renderer = _make_renderer(model, WIDTH, HEIGHT)
    option = mujoco.MjvOption()
    option.geomgroup[:] = 0
    option.geomgroup[1] = 1  # robosuite's visual geoms, as the perception cameras see them
    option.sitegroup[:] = 0
    option.sitegroup[MAGNET_SITE_GROUP] = 1
    half_fovy = np.radians(model.vis.global_.fovy) / 2
    frames = []
    try:
        with _magnets_drawn(model, magnet_sites(env)):
            for (centre, radius), k in ((target, k) for target in targets for k in range(views)):
                camera = mujoco.MjvCamera()
                camera.type = mujoco.mjtCamera.mjCAMERA_FREE
                camera.lookat[:] = centre
                camera.distance = max(MIN_DISTANCE, radius / (FILL * np.tan(half_fovy)) + radius)
                camera.azimuth = 360.0 * k / views
                camera.elevation = -elevation_deg
                renderer.update_scene(data, camera=camera, scene_option=option)
                for flag in PERCEPTION_RENDER_OFF:
                    renderer.scene.flags[flag] = 0
                K, pose = _free_camera(renderer.scene, WIDTH, HEIGHT)
                rgb, depth = _render_both(renderer)
                far = model.vis.map.zfar * model.stat.extent
                depth[depth >= BACKGROUND_FRACTION * far] = 0.0  # no surface before the far plane
                if robot is not None and robot.size:
                    renderer.enable_segmentation_rendering()
                    try:
                        ids = renderer.render()
                    finally:
                        renderer.disable_segmentation_rendering()
                    geom = np.where(ids[:, :, 1] == int(mujoco.mjtObj.mjOBJ_GEOM), ids[:, :, 0], -1)
                    depth[np.isin(geom, robot)] = 0.0
                frames.append(RGBDFrame(depth, K, pose, rgb, f"inspect{len(frames)}"))
    finally:
        renderer.close()
    return tuple(frames)


def _free_camera(scene: mujoco.MjvScene, width: int, height: int) -> tuple[np.ndarray, np.ndarray]:
    """The pinhole ``K`` and OpenCV ``world_from_camera`` of the scene's OpenGL camera: a mono render is
    from the average of the two eyes (each half the inter-pupillary distance to the side)."""
    gl = mujoco.mjv_averageCamera(scene.camera[0], scene.camera[1])
    forward, up = np.array(gl.forward, dtype=float), np.array(gl.up, dtype=float)
    right = np.cross(forward, up)
    f = 0.5 * height * gl.frustum_near / gl.frustum_top
    K = np.array([[f, 0.0, width / 2], [0.0, f, height / 2], [0.0, 0.0, 1.0]])
    pose = np.eye(4)
    pose[:3, 0], pose[:3, 1], pose[:3, 2] = right, -up, forward
    pose[:3, 3] = gl.pos
    return K, pose
