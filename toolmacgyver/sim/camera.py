"""Simulated RGB-D cameras: MuJoCo intrinsics and poses in OpenCV axes, and exact metric depth images.

``mujoco.Renderer`` reads depth with reverse-Z (``mjDEPTH_ZEROFAR``) and returns metric z-depth that matches
ray-plane ground truth to float precision with the pixel-centre convention, row 0 at the top
(../shared/CONVENTIONS.md, "Cameras, depth, point clouds"); robosuite's own depth observations are far less
precise and bottom-up. The frames this module makes feed :func:`toolmacgyver.segmentation.segment_scene` as
real camera frames would.

This module imports MuJoCo only (never robosuite), and works on plain MuJoCo models as on a tool-construction
env's ``env.mj_model`` / ``env.mj_data`` (see :mod:`toolmacgyver.sim.boundary`).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Literal

import mujoco
import numpy as np

from ..errors import EnvironmentProblem, InputError
from ..segmentation.rgbd import RGBDFrame
from .boundary import wrapper_hint

#: Geom groups robosuite renders: group 1 (visual geoms) shown, group 0 (collision geoms) hidden.
ROBOSUITE_GEOMGROUP = (0, 1, 0, 0, 0, 0)
#: Every geom group shown, for plain MuJoCo scenes (whose geoms are in group 0 by default).
ALL_GEOMGROUPS = (1, 1, 1, 1, 1, 1)
#: Depth pixels at least this fraction of the far clipping distance saw nothing (background): depth 0.
BACKGROUND_FRACTION = 0.999

GeomGroups = Sequence[int] | Literal["all"]

# MuJoCo camera to OpenCV camera axes: x stays, y and z flip (MuJoCo looks along -z with y up).
_OPENCV_FROM_MUJOCO = np.diag([1.0, -1.0, -1.0])


def _check_model(model: object) -> mujoco.MjModel:
    if not isinstance(model, mujoco.MjModel):
        raise InputError(
            f"model must be a mujoco.MjModel, got {type(model).__name__}{wrapper_hint(model, 'model')}"
        )
    return model


def _check_data(data: object) -> mujoco.MjData:
    if not isinstance(data, mujoco.MjData):
        raise InputError(
            f"data must be a mujoco.MjData, got {type(data).__name__}{wrapper_hint(data, 'data')}"
        )
    return data


def camera_id(model: mujoco.MjModel, camera: str | int) -> int:
    """The id of a fixed camera given by name or id, or an InputError listing the model's cameras."""
    model = _check_model(model)
    names = [mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_CAMERA, i) or f"#{i}" for i in range(model.ncam)]
    if isinstance(camera, str):
        index = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_CAMERA, camera)
        if index < 0:
            raise InputError(f"camera {camera!r} is not in the model; its cameras are {names}")
        return int(index)
    if isinstance(camera, (int, np.integer)) and 0 <= camera < model.ncam:
        return int(camera)
    raise InputError(f"camera must be a name or an id in [0, {model.ncam}), got {camera!r}; cameras: {names}")


def _check_size(width: int, height: int) -> None:
    for name, value in (("width", width), ("height", height)):
        if not (isinstance(value, (int, np.integer)) and value >= 1):
            raise InputError(f"{name} must be a positive number of pixels, got {value!r}")


def camera_intrinsics(model: mujoco.MjModel, camera: str | int, width: int, height: int) -> np.ndarray:
    """The pinhole matrix of a MuJoCo camera rendered at ``width`` x ``height`` pixels.

    For a camera defined by ``fovy``: ``f = 0.5 H / tan(fovy / 2)`` for both axes (square pixels) and the
    principal point at ``(W/2, H/2)``. For a camera with ``sensorsize`` and ``focal``/``principal`` (MuJoCo
    renders its frustum from those, fovy ignored): ``fx = W focal_x / sensor_w``, ``cx = W (sensor_w/2 -
    principal_x) / sensor_w``, likewise in y.

    Parameters
    ----------
    model : mujoco.MjModel
    camera : str or int
        Camera name or id.
    width, height : int
        Image size [px].

    Returns
    -------
    (3, 3) float
        ``K`` [px] for pixel-centre back-projection (OpenCV model, row 0 at the top).
    """
    model = _check_model(model)
    index = camera_id(model, camera)
    _check_size(width, height)
    if int(model.cam_projection[index]) != int(mujoco.mjtProjection.mjPROJ_PERSPECTIVE):
        raise InputError(f"camera {camera!r} is orthographic; only perspective cameras have a pinhole K")
    sensor_w, sensor_h = model.cam_sensorsize[index]
    if sensor_h > 0:
        focal_x, focal_y, principal_x, principal_y = model.cam_intrinsic[index]
        fx, fy = width * focal_x / sensor_w, height * focal_y / sensor_h
        cx = width * (0.5 * sensor_w - principal_x) / sensor_w
        cy = height * (0.5 * sensor_h - principal_y) / sensor_h
    else:
        fx = fy = 0.5 * height / np.tan(np.radians(model.cam_fovy[index]) / 2)
        cx, cy = width / 2, height / 2
    return np.array([[fx, 0.0, cx], [0.0, fy, cy], [0.0, 0.0, 1.0]])


def world_from_camera(model: mujoco.MjModel, data: mujoco.MjData, camera: str | int) -> np.ndarray:
    """The camera's pose in OpenCV axes (x right, y down, z forward): MuJoCo's ``cam_xmat @ diag(1, -1, -1)``.

    ``data`` must be up to date (after ``mj_forward`` or ``mj_kinematics``).

    Returns
    -------
    (4, 4) float
        ``world_from_camera``, translation [m].
    """
    index = camera_id(model, camera)
    data = _check_data(data)
    pose = np.eye(4)
    pose[:3, :3] = data.cam_xmat[index].reshape(3, 3) @ _OPENCV_FROM_MUJOCO
    pose[:3, 3] = data.cam_xpos[index]
    return pose


def _scene_option(geomgroup: GeomGroups) -> mujoco.MjvOption:
    groups = ALL_GEOMGROUPS if isinstance(geomgroup, str) and geomgroup == "all" else geomgroup
    mask = np.asarray(groups)
    if isinstance(groups, str) or mask.shape != (mujoco.mjNGROUP,) or not np.isin(mask, (0, 1)).all():
        raise InputError(
            f"geomgroup must be 'all' or {mujoco.mjNGROUP} flags of 0/1 (e.g. {ROBOSUITE_GEOMGROUP} for "
            f"robosuite's visual geoms), got {geomgroup!r}"
        )
    option = mujoco.MjvOption()
    option.geomgroup[:] = mask.astype(np.uint8)
    return option


class RgbdCamera:
    """One MuJoCo camera with its own offscreen renderer, for repeated RGB-D renders.

    Creating a renderer (an OpenGL context) is expensive, so keep one object per camera and image size.
    Close it when done (or use it as a context manager): on EGL, renderers left to the garbage collector print
    errors at interpreter exit.

    Parameters
    ----------
    model : mujoco.MjModel
    camera : str or int
        Camera name or id.
    width, height : int
        Image size [px]; at most the model's offscreen buffer (``<visual><global offwidth offheight/>``).
    geomgroup : 'all' or sequence of 6 ints
        Geom groups to render; the default shows robosuite's visual geoms (group 1) only.
    """

    def __init__(
        self,
        model: mujoco.MjModel,
        camera: str | int,
        *,
        width: int,
        height: int,
        geomgroup: GeomGroups = ROBOSUITE_GEOMGROUP,
    ) -> None:
        self.model = _check_model(model)
        self.camera_id = camera_id(model, camera)
        self.name = (
            mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_CAMERA, self.camera_id) or f"#{self.camera_id}"
        )
        self.K = camera_intrinsics(model, self.camera_id, width, height)
        self.width, self.height = int(width), int(height)
        self._option = _scene_option(geomgroup)
        self._renderer = _make_renderer(model, self.width, self.height)

    def __enter__(self) -> RgbdCamera:
        return self

    def __exit__(self, *exc_info: object) -> None:
        self.close()

    def close(self) -> None:
        """Free the OpenGL context; the camera cannot render afterwards."""
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None

    def _live_renderer(self) -> mujoco.Renderer:
        if self._renderer is None:
            raise InputError(f"RgbdCamera {self.name!r} is closed")
        return self._renderer

    def render(self, data: mujoco.MjData) -> RGBDFrame:
        """An RGB image and an exact metric z-depth image of the current state (depth 0 = background)."""
        return _render_frame(self._live_renderer(), data, self.camera_id, self._option, self.K, self.name)

    def render_segmentation(self, data: mujoco.MjData) -> np.ndarray:
        """(H, W) int: the id of the geom seen at each pixel, -1 where none is (background, flex, skin)."""
        data = _check_data(data)
        renderer = self._live_renderer()
        renderer.update_scene(data, camera=self.camera_id, scene_option=self._option)
        renderer.enable_segmentation_rendering()
        try:
            ids = renderer.render()
        finally:
            renderer.disable_segmentation_rendering()
        return np.where(ids[:, :, 1] == int(mujoco.mjtObj.mjOBJ_GEOM), ids[:, :, 0], -1)


#: A perception camera renders no reflections, shadows or skybox: they do not change the depth, and on the
#: software renderer they took half the time of a 640x480 colour frame (92 ms -> 44 ms, measured).
PERCEPTION_RENDER_OFF = (
    mujoco.mjtRndFlag.mjRND_REFLECTION,
    mujoco.mjtRndFlag.mjRND_SHADOW,
    mujoco.mjtRndFlag.mjRND_SKYBOX,
)


def _make_renderer(model: mujoco.MjModel, width: int, height: int) -> mujoco.Renderer:
    _check_size(width, height)
    buffer = (int(model.vis.global_.offwidth), int(model.vis.global_.offheight))
    if width > buffer[0] or height > buffer[1]:
        raise InputError(
            f"image {width}x{height} exceeds the model's offscreen buffer {buffer[0]}x{buffer[1]}; "
            f'enlarge it with <visual><global offwidth="{width}" offheight="{height}"/></visual> '
            "(or set model.vis.global_.offwidth/offheight before creating the camera)"
        )
    samples = int(model.vis.quality.offsamples)
    model.vis.quality.offsamples = 0  # exact depth at silhouettes, and one render pass (see _render_both)
    try:
        return mujoco.Renderer(model, height=height, width=width)
    except mujoco.FatalError as error:
        raise EnvironmentProblem(
            f"cannot create a MuJoCo offscreen renderer ({error}); set MUJOCO_GL=egl (or osmesa) "
            "before MuJoCo is imported, or run `toolmacgyver doctor`"
        ) from None
    finally:
        model.vis.quality.offsamples = samples


def _render_frame(
    renderer: mujoco.Renderer,
    data: mujoco.MjData,
    index: int,
    option: mujoco.MjvOption,
    K: np.ndarray,
    name: str,
) -> RGBDFrame:
    data = _check_data(data)
    model = renderer.model
    renderer.update_scene(data, camera=index, scene_option=option)
    for flag in PERCEPTION_RENDER_OFF:  # after update_scene, which resets the scene's flags
        renderer.scene.flags[flag] = 0
    rgb, depth = _render_both(renderer)
    far = model.vis.map.zfar * model.stat.extent
    depth[depth >= BACKGROUND_FRACTION * far] = 0.0  # no surface before the far plane
    return RGBDFrame(depth, K, world_from_camera(model, data, index), rgb, name)


def _render_both(renderer: mujoco.Renderer) -> tuple[np.ndarray, np.ndarray]:
    """Colour (H, W, 3) uint8 and metric z-depth (H, W) float64 [m] of the renderer's current scene.

    ``mujoco.Renderer`` renders the scene twice for the two: a colour pass, then a flat-colour pass whose
    depth it reads. A renderer without multisampling (made by :func:`_make_renderer`) needs one
    ``mjr_render`` whose colour and depth buffers are read together, un-projected from the reverse-Z buffer
    as ``mujoco.Renderer`` does (MuJoCo 3.9) but in float64. Checked against ``mj_ray`` on 3,000 random
    pixels of the hammer scene: max error 3e-7 m, where the two-pass depth was off by more than 1 mm at
    0.4 % of the pixels (up to 13 cm, along silhouettes); and a 640x480 frame of the hammer scene takes
    24 ms instead of 54 ms (benchmarks/sim.py). A multisampled
    renderer (whose resolved depth is not exact at silhouettes) or one whose internals are not MuJoCo
    3.9's falls back to the two passes.
    """
    internals = ("_rect", "_scene", "_mjr_context", "_gl_context", "_model", "_width", "_height")
    single = all(hasattr(renderer, name) for name in internals) and renderer._mjr_context is not None
    if not single or renderer._mjr_context.offSamples != 0:
        rgb = renderer.render()
        renderer.enable_depth_rendering()
        try:
            return rgb, renderer.render().astype(np.float64)
        finally:
            renderer.disable_depth_rendering()
    if renderer._gl_context:
        renderer._gl_context.make_current()
    rgb = np.empty((renderer._height, renderer._width, 3), dtype=np.uint8)
    buffer = np.empty((renderer._height, renderer._width), dtype=np.float32)
    mujoco.mjr_render(renderer._rect, renderer._scene, renderer._mjr_context)
    mujoco.mjr_readPixels(rgb, buffer, renderer._rect, renderer._mjr_context)
    model = renderer.model
    near = np.float32(model.vis.map.znear * model.stat.extent)
    far = np.float32(model.vis.map.zfar * model.stat.extent)
    c_coef = np.float32(-0.5) * (-(far + near) / (far - near)) - np.float32(0.5)
    d_coef = np.float32(-0.5) * (-(np.float32(2) * far * near) / (far - near))
    depth = (d_coef / (buffer.astype(np.float64) + c_coef)).astype(np.float32).astype(np.float64)
    if renderer._gl_context:  # EGL/OSMesa/GLFW images come bottom-up
        rgb, depth = np.flipud(rgb).copy(), np.flipud(depth).copy()
    return rgb, depth


def render_rgbd(
    model: mujoco.MjModel,
    data: mujoco.MjData,
    camera: str | int,
    *,
    width: int,
    height: int,
    renderer: mujoco.Renderer | None = None,
    geomgroup: GeomGroups = ROBOSUITE_GEOMGROUP,
) -> RGBDFrame:
    """Render one RGB-D frame of ``camera`` (use :class:`RgbdCamera` to render the same camera repeatedly).

    Parameters
    ----------
    model, data : mujoco.MjModel, mujoco.MjData
        The scene, ``data`` up to date (after ``mj_forward``).
    camera : str or int
        Camera name or id.
    width, height : int
        Image size [px].
    renderer : mujoco.Renderer, optional
        An open renderer of ``model`` of this size to use (and leave open); otherwise one is made and closed.
    geomgroup : 'all' or sequence of 6 ints
        Geom groups to render; the default is robosuite's (visual group 1 only).

    Returns
    -------
    RGBDFrame
        ``rgb`` (H, W, 3) uint8, ``depth`` (H, W) float z-depth [m] (0 = background), ``K``,
        ``world_from_camera`` (OpenCV axes) and the camera name.
    """
    if renderer is None:
        with RgbdCamera(model, camera, width=width, height=height, geomgroup=geomgroup) as rgbd:
            return rgbd.render(data)
    model = _check_model(model)
    if not isinstance(renderer, mujoco.Renderer) or renderer.model is not model:
        raise InputError("renderer must be a mujoco.Renderer created for this model")
    if (renderer.width, renderer.height) != (width, height):
        raise InputError(f"renderer is {renderer.width}x{renderer.height} px, but {width}x{height} was asked")
    index = camera_id(model, camera)
    name = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_CAMERA, index) or f"#{index}"
    K = camera_intrinsics(model, index, width, height)
    return _render_frame(renderer, data, index, _scene_option(geomgroup), K, name)
