"""Superquadrics, attachments and point clouds as rerun entities.

A superquadric at ``<path>`` is its pose (``Transform3D`` world_from_sq) on ``<path>`` and its surface, meshed
in its own frame, on ``<path>/mesh``: the viewer shows the SQ's axes where its frame is, and the parameters
are in ``<path>/params`` (a text document).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import rerun as rr

from ..superquadric import Superquadric
from .colors import NORTH_COLOR, PALETTE, SOUTH_COLOR, reference_color, with_alpha

#: Latitude bands of a logged SQ mesh (``2 * resolution`` longitude bands).
SQ_RESOLUTION = 24
#: Opacity of SQ meshes (0-255): see-through, so the cloud inside stays visible.
SQ_ALPHA = 150
#: Length of a magnet's axis arrow [m] and radius of its dot [m].
MAGNET_ARROW = 0.03
MAGNET_RADIUS = 0.004
#: Radius of a candidate attachment point P [m].
ATTACHMENT_RADIUS = 0.005


def superquadric_text(sq: Superquadric, *, title: str = "") -> str:
    """Markdown of the 13 parameters: scales [mm], exponents, taper, pose."""
    scales = ", ".join(f"{1000 * v:.1f}" for v in sq.scales)
    lines = [f"### {title}" if title else "", f"- scales a1, a2, a3: ({scales}) mm"]
    lines.append(f"- exponents e1, e2: ({sq.exponents[0]:.3f}, {sq.exponents[1]:.3f})")
    lines.append(f"- taper Kx, Ky: ({sq.taper[0]:.3f}, {sq.taper[1]:.3f})")
    lines.append(f"- centre: ({', '.join(f'{1000 * v:.1f}' for v in sq.translation)}) mm")
    lines.append(f"- quat_wxyz: ({', '.join(f'{v:.4f}' for v in sq.quat_wxyz)})")
    return "\n".join(line for line in lines if line)


def log_superquadric(
    stream: rr.RecordingStream,
    path: str,
    sq: Superquadric,
    *,
    color: np.ndarray,
    resolution: int = SQ_RESOLUTION,
    title: str = "",
    static: bool = True,
) -> None:
    """Log ``sq`` (world frame) at ``path``: pose on ``path``, mesh on ``path/mesh``, parameters on ``path/params``."""
    local = Superquadric(scales=sq.scales, exponents=sq.exponents, taper=sq.taper)
    mesh = local.to_mesh(resolution=resolution)
    stream.log(path, rr.Transform3D(translation=sq.translation, mat3x3=sq.rotation), static=static)
    stream.log(
        f"{path}/mesh",
        rr.Mesh3D(
            vertex_positions=np.asarray(mesh.vertices, dtype=np.float32),
            triangle_indices=np.asarray(mesh.faces, dtype=np.uint32),
            vertex_normals=np.asarray(mesh.vertex_normals, dtype=np.float32),
            albedo_factor=with_alpha(color, SQ_ALPHA),
        ),
        static=static,
    )
    stream.log(
        f"{path}/params",
        rr.TextDocument(superquadric_text(sq, title=title), media_type="text/markdown"),
        static=static,
    )


def log_points(
    stream: rr.RecordingStream,
    path: str,
    points: np.ndarray,
    *,
    color: np.ndarray,
    radius: float = 0.0015,
    static: bool = True,
) -> None:
    """(n, 3) points [m] in one colour."""
    stream.log(
        path, rr.Points3D(np.asarray(points, dtype=np.float32), colors=color, radii=radius), static=static
    )


def log_attachments(
    stream: rr.RecordingStream, path: str, attachments: Sequence, *, static: bool = True
) -> None:
    """Known attachments A (magnets) of one part: dots coloured by polarity, labelled, with outward arrows.

    ``attachments`` are :class:`toolmacgyver.planner.Attachment` (position and axis in the part's frame, which
    is the frame ``path`` is drawn in).
    """
    if not attachments:
        return
    positions = np.array([a.position for a in attachments])
    axes = np.array([a.axis for a in attachments])
    colors = [NORTH_COLOR if a.polarity > 0 else SOUTH_COLOR for a in attachments]
    labels = [
        f"{a.name or a.part}{' N' if a.polarity > 0 else ' S'}"
        + (f" {a.strength:g} N" if a.strength is not None else "")
        for a in attachments
    ]
    stream.log(
        path,
        rr.Points3D(positions, colors=colors, radii=MAGNET_RADIUS, labels=labels, show_labels=False),
        rr.Arrows3D(vectors=MAGNET_ARROW * axes, origins=positions, colors=colors),
        static=static,
    )


def log_fit(
    stream: rr.RecordingStream,
    points: np.ndarray,
    result,
    *,
    root: str = "world/fit",
    color: np.ndarray | None = None,
) -> None:
    """A superquadric fit (:class:`toolmacgyver.superquadric.FitResult`) over its input cloud.

    ``<root>/cloud`` the points, ``<root>/sq`` the fitted SQ, and a ``log/run`` line with the fit's status,
    residuals and time.
    """
    log_points(stream, f"{root}/cloud", points, color=np.array((200, 200, 200, 255), dtype=np.uint8))
    sq = result.superquadric
    color = PALETTE[0] if color is None else color
    log_superquadric(stream, f"{root}/sq", sq, color=color, title="fitted superquadric")
    summary = (
        f"fit {result.status}: residual mean {1000 * result.residual_mean:.2f} mm, p90 "
        f"{1000 * result.residual_p90:.2f} mm, inliers {100 * result.inlier_fraction:.1f}%, "
        f"{result.iterations} iterations, {1000 * result.seconds:.0f} ms, {result.n_points} points"
    )
    stream.log("log/run", rr.TextLog(summary, level=rr.TextLogLevel.INFO))


def log_mesh_segmentation(
    stream: rr.RecordingStream,
    mesh,
    segmentation,
    *,
    root: str = "reference",
    names: Sequence[str] = (),
    superquadrics: Sequence[Superquadric] = (),
) -> None:
    """A reference tool mesh split into components (:class:`toolmacgyver.segmentation.MeshSegmentation`).

    Each component's faces go to ``<root>/components/<j>/mesh``, its fitted SQ (when given) to
    ``<root>/components/<j>/sq``.
    """
    labels = np.asarray(segmentation.face_labels)
    vertices = np.asarray(mesh.vertices, dtype=np.float32)
    for j in range(int(labels.max()) + 1 if labels.size else 0):
        faces = np.asarray(mesh.faces)[labels == j]
        label = names[j] if j < len(names) else f"component {j}"
        stream.log(
            f"{root}/components/{j}/mesh",
            rr.Mesh3D(
                vertex_positions=vertices,
                triangle_indices=faces.astype(np.uint32),
                albedo_factor=reference_color(j),
            ),
            static=True,
        )
        if j < len(superquadrics):
            log_superquadric(
                stream,
                f"{root}/components/{j}/sq",
                superquadrics[j],
                color=reference_color(j),
                title=f"{label} (r{j + 1})",
            )
