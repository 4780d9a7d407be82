"""Depth images to world point clouds: pinhole back-projection and multi-camera fusion.

Conventions (../shared/CONVENTIONS.md, "Cameras, depth, point clouds"):

* ``depth`` is metric **z-depth** along the optical axis (not the range along the ray), row 0 = image top.
* ``K`` is the 3x3 pinhole matrix of the OpenCV model; pixel ``(u, v)`` covers ``[u, u+1) x [v, v+1)``, so the
  ray of a pixel goes through its **centre** ``(u + 0.5, v + 0.5)`` (MuJoCo's and robosuite's ``K`` put the
  principal point at ``(W/2, H/2)``, the centre of the image, which only fits this convention).
* ``world_from_camera`` maps camera coordinates in **OpenCV axes** (x right, y down, z forward) to the world.

This module is numpy only; it runs on real camera data as on simulated images.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ..errors import InputError

#: ``|R^T R - I|`` (max entry) above which a pose's rotation is not orthonormal.
ROTATION_TOL = 1e-6
#: A ``K`` whose lower triangle differs from 0, or ``K[2, 2]`` from 1, by more than this is not pinhole.
INTRINSICS_TOL = 1e-9


@dataclass(frozen=True)
class PointCloud:
    """Points in the world frame, with optional colours and where each point came from.

    Attributes
    ----------
    points : (n, 3) float
        Positions [m], world frame.
    colors : (n, 3) uint8 or None
        RGB colour per point.
    camera_index : (n,) int or None
        Index of the camera (in the fused list of frames) that saw each point.
    pixel_index : (n,) int or None
        Row-major flat pixel index ``v * W + u`` of each point in its camera's image.
    """

    points: np.ndarray
    colors: np.ndarray | None = None
    camera_index: np.ndarray | None = None
    pixel_index: np.ndarray | None = None

    def __post_init__(self) -> None:
        points = as_points(self.points, "PointCloud.points")
        object.__setattr__(self, "points", points)
        n = len(points)
        if self.colors is not None:
            colors = np.asarray(self.colors)
            if colors.shape != (n, 3) or colors.dtype != np.uint8:
                raise InputError(
                    f"PointCloud.colors must be ({n}, 3) uint8 like points, got {colors.shape} {colors.dtype}"
                )
            object.__setattr__(self, "colors", colors)
        for field in ("camera_index", "pixel_index"):
            value = getattr(self, field)
            if value is None:
                continue
            value = np.asarray(value)
            if value.shape != (n,) or not np.issubdtype(value.dtype, np.integer):
                raise InputError(
                    f"PointCloud.{field} must be ({n},) integers, got {value.shape} {value.dtype}"
                )
            object.__setattr__(self, field, value)

    def __len__(self) -> int:
        return len(self.points)

    def select(self, index: np.ndarray) -> PointCloud:
        """The sub-cloud at ``index`` (a boolean mask or integer indices), keeping every per-point field."""

        def pick(a: np.ndarray | None) -> np.ndarray | None:
            return None if a is None else a[index]

        return PointCloud(
            self.points[index], pick(self.colors), pick(self.camera_index), pick(self.pixel_index)
        )


@dataclass(frozen=True)
class RGBDFrame:
    """One depth image (and optional colour image) with the camera that took it.

    Attributes
    ----------
    depth : (H, W) float
        Metric z-depth [m]; 0, NaN or inf marks a pixel without a measurement (negative values are rejected).
    K : (3, 3) float
        Pinhole intrinsics [px], OpenCV model (pixel centres at ``u + 0.5``).
    world_from_camera : (4, 4) float
        Camera pose, OpenCV camera axes (x right, y down, z forward), translation in [m].
    rgb : (H, W, 3) uint8 or None
        Colour image registered to ``depth``.
    camera : str
        Name of the camera, for messages and logs.
    """

    depth: np.ndarray
    K: np.ndarray
    world_from_camera: np.ndarray
    rgb: np.ndarray | None = None
    camera: str = ""

    def __post_init__(self) -> None:
        depth = as_depth(self.depth, "RGBDFrame.depth")
        object.__setattr__(self, "depth", depth)
        object.__setattr__(self, "K", as_intrinsics(self.K, "RGBDFrame.K"))
        object.__setattr__(
            self, "world_from_camera", as_pose(self.world_from_camera, "RGBDFrame.world_from_camera")
        )
        if self.rgb is not None:
            object.__setattr__(self, "rgb", as_rgb(self.rgb, depth.shape, "RGBDFrame.rgb"))

    @property
    def camera_center(self) -> np.ndarray:
        """(3,) float: the optical centre [m], world frame."""
        return self.world_from_camera[:3, 3].copy()


def depth_to_points(
    depth: np.ndarray,
    K: np.ndarray,
    world_from_camera: np.ndarray,
    *,
    rgb: np.ndarray | None = None,
    max_depth: float | None = None,
    stride: int = 1,
    depth_scale: float = 1.0,
    camera_index: int | None = None,
) -> PointCloud:
    """Back-project a z-depth image through the pixel centres into a world point cloud.

    A pixel ``(u, v)`` with depth ``z`` lands at ``world_from_camera @ (z K^-1 (u + 0.5, v + 0.5, 1), 1)``.

    Parameters
    ----------
    depth : (H, W) float or int
        z-depth along the optical axis, in units of ``depth_scale`` metres. Zero, NaN and inf pixels carry no
        measurement and are dropped; negative values are an error (a sign or convention mistake).
    K : (3, 3) float
        Pinhole intrinsics [px] (OpenCV model; skew allowed).
    world_from_camera : (4, 4) float
        Camera pose in OpenCV axes (x right, y down, z forward), translation [m].
    rgb : (H, W, 3) uint8 or float in [0, 1], optional
        Colour image registered to ``depth``.
    max_depth : float, optional
        Pixels farther than this [m] are dropped (e.g. the floor behind a table).
    stride : int
        Keep every ``stride``-th row and column (still through the kept pixels' own centres).
    depth_scale : float
        Metres per depth unit: 1 for float metres, 0.001 for uint16 millimetre images.
    camera_index : int, optional
        Stored as every point's ``camera_index``.

    Returns
    -------
    PointCloud
        Points [m] in the world frame, with ``colors`` if ``rgb`` was given and ``pixel_index`` into the full
        image, in row-major pixel order.
    """
    depth = as_depth(depth, "depth")
    K = as_intrinsics(K, "K")
    pose = as_pose(world_from_camera, "world_from_camera")
    if rgb is not None:
        rgb = as_rgb(rgb, depth.shape, "rgb")
    if not (isinstance(stride, (int, np.integer)) and stride >= 1):
        raise InputError(f"stride must be an integer >= 1, got {stride!r}")
    if not (np.isfinite(depth_scale) and depth_scale > 0):
        raise InputError(f"depth_scale must be a positive number of metres per unit, got {depth_scale!r}")
    if max_depth is not None and not (np.isfinite(max_depth) and max_depth > 0):
        raise InputError(f"max_depth must be a positive distance [m] or None, got {max_depth!r}")

    width = depth.shape[1]
    z = depth if stride == 1 else depth[::stride, ::stride]
    if depth_scale != 1.0:
        z = z * depth_scale
    with np.errstate(invalid="ignore"):
        valid = z > 0  # False for NaN
        valid &= (z < np.inf) if max_depth is None else (z <= max_depth)
    flat = np.flatnonzero(valid)
    z = z.reshape(-1)[flat]
    v, u = np.divmod(flat, valid.shape[1])
    v *= stride
    u *= stride

    # x = z K^-1 (u + .5, v + .5, 1): the upper-triangular K inverts in closed form (skew s = K[0, 1]).
    fx, s, cx = K[0]
    fy, cy = K[1, 1], K[1, 2]
    y_ray = (v + (0.5 - cy)) / fy
    x_ray = (u + (0.5 - cx)) / fx - (s / fx) * y_ray
    rotation, translation = pose[:3, :3], pose[:3, 3]
    points = np.empty((len(z), 3))
    for axis in range(3):  # world = R (z * ray) + t, one coordinate at a time (no (n, 3) temporaries)
        r = rotation[axis]
        points[:, axis] = (r[0] * x_ray + r[1] * y_ray + r[2]) * z + translation[axis]

    colors = rgb[v, u] if rgb is not None else None
    cams = None if camera_index is None else np.full(len(points), camera_index, dtype=np.int32)
    return PointCloud(points, colors, cams, (v * width + u).astype(np.int64))


def frame_to_points(
    frame: RGBDFrame, *, max_depth: float | None = None, stride: int = 1, camera_index: int | None = None
) -> PointCloud:
    """:func:`depth_to_points` for an :class:`RGBDFrame` (colours included when the frame has them)."""
    return depth_to_points(
        frame.depth,
        frame.K,
        frame.world_from_camera,
        rgb=frame.rgb,
        max_depth=max_depth,
        stride=stride,
        camera_index=camera_index,
    )


def fuse_clouds(clouds: Sequence[PointCloud]) -> PointCloud:
    """Concatenate clouds already in one world frame (several cameras) into one.

    Clouds without ``camera_index`` get their position in ``clouds`` as camera index; colours are kept only if
    every cloud has them, pixel indices only if every cloud has them.
    """
    clouds = list(clouds)
    if not clouds:
        raise InputError("fuse_clouds needs at least one PointCloud, got an empty sequence")
    for i, cloud in enumerate(clouds):
        if not isinstance(cloud, PointCloud):
            raise InputError(f"clouds[{i}] must be a PointCloud, got {type(cloud).__name__}")
    points = np.concatenate([c.points for c in clouds])
    colors = None
    if all(c.colors is not None for c in clouds):
        colors = np.concatenate([c.colors for c in clouds])
    cams = np.concatenate(
        [
            c.camera_index if c.camera_index is not None else np.full(len(c), i, dtype=np.int32)
            for i, c in enumerate(clouds)
        ]
    )
    pixels = None
    if all(c.pixel_index is not None for c in clouds):
        pixels = np.concatenate([c.pixel_index for c in clouds])
    return PointCloud(points, colors, cams, pixels)


def frames_to_cloud(
    frames: Sequence[RGBDFrame], *, max_depth: float | None = None, stride: int = 1
) -> PointCloud:
    """Back-project every frame and fuse them; each point's ``camera_index`` is its frame's index."""
    frames = list(frames)
    if not frames:
        raise InputError("frames must hold at least one RGBDFrame, got an empty sequence")
    for i, frame in enumerate(frames):
        if not isinstance(frame, RGBDFrame):
            raise InputError(f"frames[{i}] must be an RGBDFrame, got {type(frame).__name__}")
    return fuse_clouds(
        [frame_to_points(f, max_depth=max_depth, stride=stride, camera_index=i) for i, f in enumerate(frames)]
    )


# --- validation at the boundary ---------------------------------------------------------------------------


def as_points(points: np.ndarray, name: str) -> np.ndarray:
    """``points`` as a finite (n, 3) float64 array, or an InputError naming ``name``."""
    try:
        array = np.asarray(points, dtype=np.float64)
    except (TypeError, ValueError) as error:
        raise InputError(f"{name} must be an (n, 3) array of numbers: {error}") from None
    if array.ndim != 2 or array.shape[1] != 3:
        raise InputError(f"{name} must have shape (n, 3), got {array.shape}")
    if np.isfinite(array).all():
        return array
    bad = ~np.isfinite(array).all(axis=1)
    if bad.any():
        first = int(np.flatnonzero(bad)[0])
        raise InputError(
            f"{name} has {int(bad.sum())} non-finite rows (first at row {first}: {array[first].tolist()})"
        )
    return array


def as_depth(depth: np.ndarray, name: str) -> np.ndarray:
    """``depth`` as an (H, W) float array; NaN/inf/0 allowed (no measurement), negative values rejected."""
    array = np.asarray(depth)
    if array.ndim == 3 and array.shape[2] == 1:
        array = array[:, :, 0]  # robosuite's (H, W, 1) depth observations
    if array.ndim != 2 or min(array.shape) == 0:
        raise InputError(f"{name} must be a non-empty (H, W) image, got shape {array.shape}")
    if not (np.issubdtype(array.dtype, np.floating) or np.issubdtype(array.dtype, np.integer)):
        raise InputError(f"{name} must hold numbers, got dtype {array.dtype}")
    array = array.astype(np.float64, copy=False)
    with np.errstate(invalid="ignore"):
        negative = array < 0
    if negative.any():
        raise InputError(
            f"{name} has {int(negative.sum())} negative pixels (min {np.nanmin(array):.4g}): z-depth must be "
            "positive along the optical axis (OpenCV z forward); use 0 or NaN for missing pixels"
        )
    return array


def as_intrinsics(K: np.ndarray, name: str) -> np.ndarray:
    """``K`` as a validated (3, 3) pinhole matrix: finite, positive focal lengths, bottom row (0, 0, 1)."""
    array = np.asarray(K, dtype=np.float64)
    if array.shape != (3, 3):
        raise InputError(f"{name} must be a (3, 3) intrinsics matrix, got shape {array.shape}")
    if not np.isfinite(array).all():
        raise InputError(f"{name} has non-finite entries: {array.tolist()}")
    lower = np.array([array[1, 0], array[2, 0], array[2, 1], array[2, 2] - 1.0])
    if np.abs(lower).max() > INTRINSICS_TOL:
        raise InputError(
            f"{name} must be upper triangular with K[2] = (0, 0, 1) (pinhole model), got {array.tolist()}"
        )
    if not (array[0, 0] > 0 and array[1, 1] > 0):
        raise InputError(
            f"{name} must have positive focal lengths fx = K[0,0], fy = K[1,1] [px] (OpenCV axes), "
            f"got fx={array[0, 0]:.6g}, fy={array[1, 1]:.6g}"
        )
    return array


def as_pose(pose: np.ndarray, name: str) -> np.ndarray:
    """``pose`` as a validated (4, 4) rigid transform: finite, a proper rotation, last row (0, 0, 0, 1)."""
    array = np.asarray(pose, dtype=np.float64)
    if array.shape != (4, 4):
        raise InputError(f"{name} must be a (4, 4) homogeneous transform, got shape {array.shape}")
    if not np.isfinite(array).all():
        raise InputError(f"{name} has non-finite entries: {array.tolist()}")
    if np.abs(array[3] - (0.0, 0.0, 0.0, 1.0)).max() > ROTATION_TOL:
        raise InputError(f"{name} must have last row (0, 0, 0, 1), got {array[3].tolist()}")
    rotation = array[:3, :3]
    error = np.abs(rotation.T @ rotation - np.eye(3)).max()
    if error > ROTATION_TOL:
        raise InputError(
            f"{name}[:3, :3] must be orthonormal (|R^T R - I| <= {ROTATION_TOL:g}), got deviation {error:.3g}"
        )
    if np.linalg.det(rotation) < 0:
        raise InputError(f"{name}[:3, :3] is a reflection (det < 0); a camera pose must be a rotation")
    return array


def as_rgb(rgb: np.ndarray, shape: tuple[int, int], name: str) -> np.ndarray:
    """``rgb`` as (H, W, 3) uint8 matching ``shape``; floats must lie in [0, 1]."""
    array = np.asarray(rgb)
    if array.shape != (*shape, 3):
        raise InputError(f"{name} must have shape {(*shape, 3)} to match the depth image, got {array.shape}")
    if array.dtype == np.uint8:
        return array
    if np.issubdtype(array.dtype, np.floating):
        if not (np.isfinite(array).all() and array.min() >= 0 and array.max() <= 1):
            raise InputError(f"{name} as floats must lie in [0, 1], got range [{array.min()}, {array.max()}]")
        return np.round(array * 255).astype(np.uint8)
    raise InputError(f"{name} must be uint8 or float in [0, 1], got dtype {array.dtype}")
