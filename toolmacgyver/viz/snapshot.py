"""Still pictures of geometry (meshes, superquadrics, point clouds) rendered with MuJoCo, for docs and reports.

The rerun viewer needs a display (or a GPU for its headless mode); these pictures only need MuJoCo's offscreen
renderer, which runs on software OpenGL. The geometry becomes a throw-away MuJoCo model: each mesh a mesh geom,
each point a small sphere, lit by a headlight and seen by a free camera that frames everything.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import mujoco
import numpy as np

from ..errors import InputError
from .video import ViewPoint

#: Most points drawn per cloud (a random subset beyond; spheres are geoms and the scene holds a limited number).
MAX_POINTS = 2500
#: The camera's distance as a multiple of the geometry's bounding radius.
FRAMING = 2.6


@dataclass(frozen=True)
class MeshItem:
    """A triangle mesh to draw: (n, 3) vertices [m], (k, 3) faces, RGBA in [0, 1]."""

    vertices: np.ndarray
    faces: np.ndarray
    rgba: tuple[float, float, float, float]


@dataclass(frozen=True)
class PointsItem:
    """Points to draw as spheres: (n, 3) [m], RGBA in [0, 1], radius [m]."""

    points: np.ndarray
    rgba: tuple[float, float, float, float]
    radius: float = 0.002


def rgba01(color) -> tuple[float, float, float, float]:
    """A uint8 RGB(A) colour as floats in [0, 1] (alpha 1 when not given)."""
    values = np.asarray(color, dtype=float).reshape(-1)
    values = values / 255.0 if values.max() > 1.0 else values
    return tuple(float(v) for v in (values if values.size == 4 else np.append(values[:3], 1.0)))


def _numbers(array: np.ndarray, fmt: str) -> str:
    return " ".join(fmt % v for v in np.asarray(array).reshape(-1))


def scene_xml(
    meshes: Sequence[MeshItem], points: Sequence[PointsItem], *, width: int, height: int, seed: int
) -> str:
    """The MJCF of the picture's throw-away model."""
    rng = np.random.default_rng(seed)
    assets, geoms = [], []
    for k, item in enumerate(meshes):
        assets.append(
            f'<mesh name="m{k}" inertia="shell" vertex="{_numbers(item.vertices, "%.5g")}" '
            f'face="{_numbers(item.faces, "%d")}"/>'
        )
        geoms.append(f'<geom type="mesh" mesh="m{k}" rgba="{_numbers(item.rgba, "%.3f")}"/>')
    for item in points:
        cloud = np.asarray(item.points, dtype=float).reshape(-1, 3)
        if len(cloud) > MAX_POINTS:
            cloud = cloud[rng.choice(len(cloud), MAX_POINTS, replace=False)]
        rgba = _numbers(item.rgba, "%.3f")
        geoms += [
            f'<geom type="sphere" size="{item.radius:g}" pos="{_numbers(p, "%.5g")}" rgba="{rgba}"/>'
            for p in cloud
        ]
    return (
        f'<mujoco><visual><global offwidth="{width}" offheight="{height}"/>'
        '<headlight ambient="0.45 0.45 0.45" diffuse="0.55 0.55 0.55" specular="0.1 0.1 0.1"/>'
        '<quality shadowsize="0"/></visual>'
        f"<asset>{''.join(assets)}</asset><worldbody>{''.join(geoms)}</worldbody></mujoco>"
    )


def render_snapshot(
    meshes: Sequence[MeshItem] = (),
    points: Sequence[PointsItem] = (),
    *,
    width: int = 480,
    height: int = 360,
    azimuth: float = 135.0,
    elevation: float = -25.0,
    background: tuple[int, int, int] = (255, 255, 255),
    seed: int = 0,
) -> np.ndarray:
    """(height, width, 3) uint8: the meshes and points, framed by a free camera at ``azimuth``/``elevation`` [deg]."""
    if not meshes and not points:
        raise InputError("a snapshot needs at least one mesh or point cloud")
    everything = np.vstack(
        [np.asarray(m.vertices, float).reshape(-1, 3) for m in meshes]
        + [np.asarray(p.points, float).reshape(-1, 3) for p in points]
    )
    low, high = everything.min(axis=0), everything.max(axis=0)
    radius = max(0.5 * float(np.linalg.norm(high - low)), 1e-3)
    model = mujoco.MjModel.from_xml_string(scene_xml(meshes, points, width=width, height=height, seed=seed))
    model.vis.map.znear = 0.01
    model.stat.extent = 2 * radius
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    view = ViewPoint(tuple(0.5 * (low + high)), azimuth, elevation, FRAMING * radius)
    renderer = mujoco.Renderer(model, height=height, width=width)
    try:
        option = mujoco.MjvOption()
        renderer.update_scene(data, camera=view.camera(), scene_option=option)
        image = renderer.render().copy()
        renderer.enable_segmentation_rendering()
        empty = renderer.render()[:, :, 0] < 0  # no geom at the pixel
    finally:
        renderer.close()
    image[empty] = background
    return image
