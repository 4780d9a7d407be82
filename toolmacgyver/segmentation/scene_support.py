"""Completing a single-view part cloud with the underside it rests on and the walls down to it.

A camera above the table sees a part's top and some of its sides, never its underside. A superquadric fitted
to such a cloud is unconstrained where the cloud is open: with the visible top alone it may sink through the
table, and with the top and a projected bottom alone a flat superquadric far larger than the part fits both
faces perfectly. Parts rest on the table, so the hidden part of their surface is bounded by their footprint on
it: the completion adds the footprint itself (the underside, on the table plane) and vertical walls along the
footprint's outline up to the height seen there. This is the 2.5-D (visual hull) completion used for
single-view shape fitting of objects on a support plane; it needs nothing but the plane the segmentation found.
"""

from __future__ import annotations

import numpy as np

from ..errors import InputError
from .scene_plane import Plane

#: Grid spacing [m] of the added points (5 mm keeps them about as dense as a 640x480 view at 1 m).
SUPPORT_SPACING = 0.005
#: Wall points per outline cell at least, below its top: a part lower than the spacing (a 4 mm plate) still
#: gets walls, without which its footprint and top fit a flat superquadric of any extent.
MIN_WALL_LEVELS = 2


def _plane_basis(normal: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    helper = np.array([1.0, 0.0, 0.0]) if abs(normal[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    u = np.cross(normal, helper)
    u /= np.linalg.norm(u)
    return u, np.cross(normal, u)


def complete_on_support(points: np.ndarray, plane: Plane, *, spacing: float = SUPPORT_SPACING) -> np.ndarray:
    """The part's points plus its footprint on the supporting ``plane`` and the walls along its outline.

    Parameters
    ----------
    points : (n, 3) float
        One part's visible points [m], world frame, above ``plane``.
    plane : Plane
        The table, normal pointing up (as :func:`segment_scene` returns it).
    spacing : float
        Grid size [m] of the footprint cells and of the wall points.

    Returns
    -------
    (n + k, 3) float
        The visible points followed by k added points: one per footprint cell on the plane, and columns of
        points every ``spacing`` (closer for a low cell: at least :data:`MIN_WALL_LEVELS` of them) from the
        plane up to below the highest point seen in each outline cell.
    """
    points = np.asarray(points, dtype=np.float64)
    if points.ndim != 2 or points.shape[1] != 3 or len(points) == 0:
        raise InputError(f"points must be a non-empty (n, 3) array, got shape {points.shape}")
    if not np.isfinite(points).all():
        raise InputError("points contain NaN or inf")
    if not (np.isfinite(spacing) and spacing > 0):
        raise InputError(f"spacing must be a positive length [m], got {spacing!r}")
    normal = plane.normal
    u, v = _plane_basis(normal)
    heights = np.maximum(plane.signed_distance(points), 0.0)
    foot = points - plane.signed_distance(points)[:, None] * normal  # projections onto the plane
    cells = np.floor(np.column_stack([foot @ u, foot @ v]) / spacing).astype(np.int64)
    keys, inverse = np.unique(cells, axis=0, return_inverse=True)
    inverse = inverse.reshape(-1)
    top = np.zeros(len(keys))
    np.maximum.at(top, inverse, heights)
    centres = np.zeros((len(keys), 3))
    np.add.at(centres, inverse, foot)
    centres /= np.bincount(inverse, minlength=len(keys))[:, None]
    # Outline cells: occupied cells with an empty 4-neighbour.
    occupied = {tuple(k) for k in keys.tolist()}
    outline = np.array(
        [
            any((a + da, b + db) not in occupied for da, db in ((1, 0), (-1, 0), (0, 1), (0, -1)))
            for a, b in keys.tolist()
        ]
    )
    walls = []
    for centre, height in zip(centres[outline], top[outline], strict=True):
        step = min(spacing, height / (MIN_WALL_LEVELS + 1))
        levels = np.arange(1, int(np.ceil(height / step - 1e-9))) * step if step > 0 else np.zeros(0)
        if len(levels):
            walls.append(centre[None, :] + levels[:, None] * normal[None, :])
    return np.vstack([points, centres, *walls])
