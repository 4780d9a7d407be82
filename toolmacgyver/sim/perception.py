"""What the robot sees: RGB-D frames of the scenario's cameras, segmented into one point cloud per part.

The pipeline is the one a real robot runs (:func:`toolmacgyver.segmentation.segment_scene` on metric depth),
plus the robot self-filter real systems apply from their own model: pixels where the camera sees the robot's
links or gripper are dropped before segmentation. Clusters are named after the scenario's parts by their
nearest part body (a one-to-one assignment): the names make logs readable; the ranking only uses the clouds.

The simulated camera's depth is exact (the table's measured noise is about 0.03 mm), so the segmentation runs
with a 1 mm table band and a 2 mm margin (:data:`SIM_SEGMENTATION`) instead of the defaults meant for a camera
with millimetre noise (4 mm and 5 mm), which would take a 4 mm plate (the spatula's blade) for the table.
A noisier camera still widens both, with a warning (``adapt_to_noise``).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import mujoco
import numpy as np
from scipy.optimize import linear_sum_assignment

from .. import rotations
from ..segmentation import (
    RGBDFrame,
    SceneSegmentation,
    SceneSegmentationParams,
    complete_on_support,
    segment_scene,
)

#: A cluster farther than this [m] (in the table plane) from every part's surface centroid is not named
#: after a part.
MAX_NAMING_DISTANCE = 0.06
#: Segmentation thresholds for the simulator's exact depth [m]: parts 2 mm above the table are found.
SIM_SEGMENTATION = SceneSegmentationParams(plane_threshold=0.001, plane_margin=0.002)


@dataclass(frozen=True)
class ScenePerception:
    """Frames, their segmentation, and the part clouds by part id (world frame [m]).

    ``clouds`` are the visible points completed down to the table (the footprint and walls of
    :func:`toolmacgyver.segmentation.complete_on_support`); ``segmentation.parts`` keeps what the camera saw.
    ``missing`` lists the scenario's parts that no cluster was named after (not seen, or merged with
    another part).
    """

    frames: tuple[RGBDFrame, ...]
    segmentation: SceneSegmentation
    clouds: dict[str, np.ndarray]
    cluster_of: dict[str, int]
    unnamed_clusters: tuple[int, ...] = ()
    seconds: dict[str, float] = field(default_factory=dict)
    missing: tuple[str, ...] = ()

    @property
    def ok(self) -> bool:
        """The segmentation found a table and every part has its own cloud."""
        return (
            self.segmentation.ok
            and len(self.clouds) == len(self.cluster_of)
            and bool(self.clouds)
            and not self.missing
        )


def _centre(env, part_id: str) -> np.ndarray:
    """The world position (3,) [m] of ``part_id``'s surface centroid (its mesh's): near the centroid of the
    cloud the cameras see of it, also for a part whose frame's origin is at one end or off its middle (a
    turner's, at its blade: 1.5-1.8 cm off against 4.9 cm for the origin, seeds 0-7)."""
    position, quat = env.part_pose(part_id)
    centre = np.asarray(env.parts[part_id].mesh.centroid, dtype=float)
    return position + rotations.matrix_from_quat(quat, arithmetic="mujoco") @ centre


def robot_geoms(env) -> np.ndarray:
    """Ids of every geom on the robot and its gripper (bodies below the robot's root body)."""
    model = env.mj_model
    root = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, env.robots[0].robot_model.root_body)
    bodies = np.arange(model.nbody)
    below = np.zeros(model.nbody, dtype=bool)
    below[root] = True
    for body in bodies[1:]:  # MuJoCo orders bodies so that parents come first
        below[body] |= below[model.body_parentid[body]]
    return np.flatnonzero(below[model.geom_bodyid])


def capture_frames(env, *, cameras: tuple[str, ...] | None = None, self_filter: bool = True) -> tuple:
    """RGB-D frames of ``cameras`` (default: all the scenario's), robot pixels removed when ``self_filter``."""
    names = cameras or tuple(c.name for c in (env.scenario.camera, *env.scenario.extra_cameras))
    frames = []
    robot = robot_geoms(env) if self_filter else None
    for name in names:
        frame = env.capture_rgbd(name)
        if robot is not None:
            camera = env._cameras[(name, frame.depth.shape[1], frame.depth.shape[0])]
            seen = camera.render_segmentation(env.mj_data)
            depth = np.where(np.isin(seen, robot), 0.0, frame.depth)
            frame = RGBDFrame(depth, frame.K, frame.world_from_camera, frame.rgb, frame.camera)
        frames.append(frame)
    return tuple(frames)


def perceive(
    env,
    *,
    rng: np.random.Generator,
    cameras: tuple[str, ...] | None = None,
    self_filter: bool = True,
    params: SceneSegmentationParams = SIM_SEGMENTATION,
) -> ScenePerception:
    """Capture, segment (with ``params``) and name the part clouds of the current scene."""
    start = time.perf_counter()
    frames = capture_frames(env, cameras=cameras, self_filter=self_filter)
    captured = time.perf_counter()
    segmentation = segment_scene(frames, params=params, rng=rng)
    segmented = time.perf_counter()
    ids = list(env.parts)
    clouds: dict[str, np.ndarray] = {}
    cluster_of: dict[str, int] = {}
    unnamed: list[int] = []
    if segmentation.parts:
        centroids = np.array([p.mean(axis=0) for p in segmentation.parts])
        bodies = np.array([_centre(env, pid) for pid in ids])
        cost = np.linalg.norm(centroids[:, None, :2] - bodies[None, :, :2], axis=2)
        rows, cols = linear_sum_assignment(cost)
        for cluster, part in zip(rows, cols, strict=True):
            if cost[cluster, part] <= MAX_NAMING_DISTANCE:
                clouds[ids[part]] = complete_on_support(segmentation.parts[cluster], segmentation.table)
                cluster_of[ids[part]] = int(cluster)
        unnamed = [c for c in range(len(segmentation.parts)) if c not in cluster_of.values()]
    seconds = {"capture": captured - start, "segment": segmented - captured}
    missing = tuple(pid for pid in ids if pid not in clouds)
    return ScenePerception(frames, segmentation, clouds, cluster_of, tuple(unnamed), seconds, missing)
