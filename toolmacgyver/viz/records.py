"""One-call recordings of single pipeline steps, for ``--record PATH.rrd`` of the fit, segment and rank commands.

Each opens a recording at ``path``, sends the default layout, logs the result and closes the file.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np

from .blueprint import build_blueprint
from .colors import part_colors, reference_color
from .geometry import log_fit, log_mesh_segmentation, log_points
from .perception import log_segmentation
from .ranking import log_ranking
from .stream import close_recording, open_recording


def _open(path: str | Path):
    stream = open_recording(path, recording_id=Path(path).stem)
    stream.send_blueprint(build_blueprint())
    return stream


def record_fit(path: str | Path, points: np.ndarray, result) -> Path:
    """A superquadric fit over its cloud (``world/fit/cloud``, ``world/fit/sq``)."""
    stream = _open(path)
    try:
        log_fit(stream, np.asarray(points), result)
    finally:
        close_recording(stream)
    return Path(path)


def record_scene_segmentation(path: str | Path, segmentation) -> Path:
    """A table-scene segmentation of a cloud: table points and one cloud per cluster (``world/parts/c<k>``)."""
    stream = _open(path)
    try:
        log_segmentation(stream, segmentation)
    finally:
        close_recording(stream)
    return Path(path)


def record_mesh_segmentation(
    path: str | Path,
    mesh,
    segmentation,
    *,
    names: Sequence[str] = (),
    superquadrics: Sequence = (),
    clouds: Sequence[np.ndarray] = (),
) -> Path:
    """A tool mesh split into components (``reference/components/<j>/mesh``), optionally their clouds and SQs."""
    stream = _open(path)
    try:
        log_mesh_segmentation(stream, mesh, segmentation, names=names, superquadrics=superquadrics)
        for j, cloud in enumerate(clouds):
            log_points(stream, f"reference/components/{j}/cloud", cloud, color=reference_color(j))
    finally:
        close_recording(stream)
    return Path(path)


def record_ranking(
    path: str | Path,
    ranking,
    *,
    clouds: Mapping[str, np.ndarray] | None = None,
    reference: Sequence[np.ndarray] = (),
) -> Path:
    """A ranking with its SQs, optionally the part clouds (each in its own frame) and the reference clouds."""
    stream = _open(path)
    try:
        colors = part_colors(ranking.part_names)
        for name, points in (clouds or {}).items():
            log_points(stream, f"world/parts/{name}/cloud", points, color=colors[name])
        for j, points in enumerate(reference):
            log_points(stream, f"reference/components/{j}/cloud", points, color=reference_color(j))
        log_ranking(stream, ranking, colors=colors)
    finally:
        close_recording(stream)
    return Path(path)
