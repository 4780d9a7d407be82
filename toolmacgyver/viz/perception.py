"""What the robot saw: camera images with their pinhole, the segmented cloud, one cloud per part.

Entity paths::

    world/cameras/<cam>                 Transform3D world_from_camera + Pinhole (OpenCV axes: RDF)
    world/cameras/<cam>/rgb             Image
    world/cameras/<cam>/depth           DepthImage [m]
    world/cameras/<cam>/segmentation    SegmentationImage (class ids of world/cameras' AnnotationContext)
    world/segmentation/table            the points the segmentation called table (subsampled)
    world/segmentation/unnamed/<k>      clusters not named after a part
    world/parts/<P>/seen                what the camera saw of part P
    world/parts/<P>/cloud               P's cloud as the planner got it (completed with its support face)

Everything here is logged static: it is what the robot saw once, before it moved anything.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np
import rerun as rr

from ..segmentation import LABEL_TABLE, RGBDFrame, SceneSegmentation
from .colors import TABLE_COLOR, UNNAMED_COLOR, part_colors

#: At most this many table points are logged (they only show where the table is).
MAX_TABLE_POINTS = 20_000
#: Radius of the logged points [m].
POINT_RADIUS = 0.0015
#: Segmentation image class ids: 0 background, 1 table, parts from 2 in sorted-name order, then unnamed.
CLASS_BACKGROUND, CLASS_TABLE, CLASS_FIRST_PART = 0, 1, 2


def camera_path(frame: RGBDFrame, index: int) -> str:
    return f"world/cameras/{rr.escape_entity_path_part(frame.camera or f'camera{index}')}"


def log_frames(stream: rr.RecordingStream, frames: Sequence[RGBDFrame], *, static: bool = True) -> list[str]:
    """Log each frame's camera pose, pinhole, RGB and depth images; returns the camera entity paths."""
    paths = []
    for index, frame in enumerate(frames):
        path = camera_path(frame, index)
        height, width = frame.depth.shape
        pose = frame.world_from_camera
        stream.log(
            path,
            rr.Transform3D(translation=pose[:3, 3], mat3x3=pose[:3, :3]),
            rr.Pinhole(
                image_from_camera=frame.K,
                resolution=[width, height],
                camera_xyz=rr.ViewCoordinates.RDF,
                image_plane_distance=0.1,
            ),
            static=static,
        )
        if frame.rgb is not None:
            stream.log(f"{path}/rgb", rr.Image(frame.rgb), static=static)
        stream.log(f"{path}/depth", rr.DepthImage(frame.depth.astype(np.float32), meter=1.0), static=static)
        paths.append(path)
    return paths


def segmentation_classes(
    parts: Sequence[str], unnamed: int = 0, colors: Mapping[str, np.ndarray] | None = None
) -> rr.AnnotationContext:
    """The class ids of :func:`segmentation_image` with their part names and colours."""
    colors = colors if colors is not None else part_colors(parts)
    infos = [
        rr.AnnotationInfo(id=CLASS_BACKGROUND, label="background", color=(0, 0, 0, 0)),
        rr.AnnotationInfo(id=CLASS_TABLE, label="table", color=tuple(int(c) for c in TABLE_COLOR)),
    ]
    ordered = sorted(parts)
    for k, name in enumerate(ordered):
        infos.append(
            rr.AnnotationInfo(
                id=CLASS_FIRST_PART + k, label=f"part {name}", color=tuple(int(c) for c in colors[name])
            )
        )
    for k in range(unnamed):
        infos.append(
            rr.AnnotationInfo(
                id=CLASS_FIRST_PART + len(ordered) + k,
                label=f"unnamed cluster {k}",
                color=tuple(int(c) for c in UNNAMED_COLOR),
            )
        )
    return rr.AnnotationContext(infos)


def segmentation_image(
    segmentation: SceneSegmentation,
    frames: Sequence[RGBDFrame],
    names: Mapping[int, str],
    camera: int,
) -> np.ndarray | None:
    """(H, W) uint16 class ids of camera ``camera``'s pixels, or None when the cloud lacks pixel indices.

    ``names`` maps a segmentation cluster index to its part name; other clusters count as unnamed, in
    cluster order (see :data:`CLASS_FIRST_PART`).
    """
    cloud = segmentation.cloud
    if cloud.pixel_index is None or cloud.camera_index is None:
        return None
    height, width = frames[camera].depth.shape
    ordered = sorted(names.values())
    unnamed = [k for k in range(len(segmentation.parts)) if k not in names]
    lookup = {k: CLASS_FIRST_PART + ordered.index(name) for k, name in names.items()}
    lookup.update({k: CLASS_FIRST_PART + len(ordered) + i for i, k in enumerate(unnamed)})
    labels = np.asarray(segmentation.labels)
    classes = np.full(labels.shape, CLASS_BACKGROUND, dtype=np.uint16)
    classes[labels == LABEL_TABLE] = CLASS_TABLE
    for cluster, value in lookup.items():
        classes[labels == cluster] = value
    mine = cloud.camera_index == camera
    image = np.zeros(height * width, dtype=np.uint16)
    image[cloud.pixel_index[mine]] = classes[mine]
    return image.reshape(height, width)


def log_segmentation(
    stream: rr.RecordingStream,
    segmentation: SceneSegmentation,
    *,
    frames: Sequence[RGBDFrame] = (),
    names: Mapping[int, str] | None = None,
    clouds: Mapping[str, np.ndarray] | None = None,
    colors: Mapping[str, np.ndarray] | None = None,
    rng: np.random.Generator | None = None,
) -> None:
    """Log a scene segmentation: table points, one cloud per part, unnamed clusters, per-camera label images.

    Parameters
    ----------
    segmentation : SceneSegmentation
    frames : sequence of RGBDFrame
        The frames it was computed from (for the label images; none without them).
    names : mapping cluster index -> part name, optional
        Which cluster is which part (:attr:`ScenePerception.cluster_of`, inverted); clusters are named
        ``c<k>`` when None.
    clouds : mapping part name -> (n, 3) float, optional
        The clouds the planner received (world frame [m]), logged as ``world/parts/<P>/cloud``.
    colors : mapping part name -> (4,) uint8, optional
        Defaults to :func:`part_colors` of the names.
    rng : numpy Generator, optional
        Picks the logged table points (default seed 0).
    """
    names = dict(names) if names is not None else {k: f"c{k}" for k in range(len(segmentation.parts))}
    colors = dict(colors) if colors is not None else part_colors(names.values())
    rng = rng if rng is not None else np.random.default_rng(0)
    table = segmentation.cloud.points[np.asarray(segmentation.labels) == LABEL_TABLE]
    if len(table) > MAX_TABLE_POINTS:
        table = table[rng.choice(len(table), MAX_TABLE_POINTS, replace=False)]
    stream.log(
        "world/segmentation/table",
        rr.Points3D(table, colors=TABLE_COLOR, radii=POINT_RADIUS),
        static=True,
    )
    unnamed = 0
    for k, points in enumerate(segmentation.parts):
        if k in names:
            stream.log(
                f"world/parts/{names[k]}/seen",
                rr.Points3D(points, colors=colors[names[k]], radii=POINT_RADIUS),
                static=True,
            )
        else:
            stream.log(
                f"world/segmentation/unnamed/{k}",
                rr.Points3D(points, colors=UNNAMED_COLOR, radii=POINT_RADIUS),
                static=True,
            )
            unnamed += 1
    for name, points in (clouds or {}).items():
        stream.log(
            f"world/parts/{name}/cloud",
            rr.Points3D(np.asarray(points), colors=colors[name], radii=POINT_RADIUS),
            static=True,
        )
    if frames:
        stream.log("world/cameras", segmentation_classes(list(names.values()), unnamed, colors), static=True)
        for index, frame in enumerate(frames):
            image = segmentation_image(segmentation, frames, names, index)
            if image is not None:
                stream.log(
                    f"{camera_path(frame, index)}/segmentation",
                    rr.SegmentationImage(image, opacity=0.6),
                    static=True,
                )
    stream.log(
        "log/run",
        rr.TextLog(
            f"segmentation {segmentation.status}: {len(segmentation.parts)} cluster(s), "
            f"{len(clouds or {})} named part cloud(s)"
            + ("".join(f"; warning: {w}" for w in segmentation.warnings)),
            level=rr.TextLogLevel.INFO if segmentation.ok else rr.TextLogLevel.WARN,
        ),
    )


def log_perception(
    stream: rr.RecordingStream, perception, *, colors: Mapping[str, np.ndarray] | None = None
) -> list[str]:
    """Log a :class:`toolmacgyver.sim.perception.ScenePerception`: frames, segmentation, part clouds.

    Returns the camera entity paths.
    """
    names = {cluster: part for part, cluster in perception.cluster_of.items()}
    colors = dict(colors) if colors is not None else part_colors(perception.clouds)
    paths = log_frames(stream, perception.frames)
    log_segmentation(
        stream,
        perception.segmentation,
        frames=perception.frames,
        names=names,
        clouds=perception.clouds,
        colors=colors,
    )
    return paths


#: How seen magnets are drawn: nickel (the camera sees no pole), an arrow along the axis [m].
SEEN_MAGNET_COLOR = (200, 202, 206)
SEEN_MAGNET_ARROW = 0.03


def log_seen_magnets(stream: rr.RecordingStream, seen: dict) -> None:
    """The magnets the robot saw on each part (unknown attachments: part -> [SeenMagnet], world frame) at
    ``world/parts/<part>/seen_magnets``: a point at each disc's centre and an arrow along its axis, labelled
    with the pixels and views that saw it."""
    for part, magnets in seen.items():
        if not magnets:
            continue
        points = np.array([m.point for m in magnets])
        axes = np.array([m.axis for m in magnets])
        labels = [f"{part}: magnet seen, {m.pixels} px in {m.views} views" for m in magnets]
        stream.log(
            f"world/parts/{part}/seen_magnets",
            rr.Points3D(points, colors=SEEN_MAGNET_COLOR, radii=0.006, labels=labels, show_labels=False),
            rr.Arrows3D(vectors=SEEN_MAGNET_ARROW * axes, origins=points, colors=SEEN_MAGNET_COLOR),
            static=True,
        )
