"""Completing a single-view part cloud with the underside it rests on.

A camera above the table sees a part's top and some of its sides, never its underside. A superquadric fitted
to such a cloud is unconstrained below: it may sink through the table or flatten to the visible face. Parts
rest on the table, so their hidden underside lies on the table plane, within their footprint: projecting the
visible points onto the plane gives that underside. This is the support-plane completion used for
single-view shape fitting on real robots; it needs nothing but the plane the segmentation already found.
"""

from __future__ import annotations

import numpy as np

from ..errors import InputError
from .scene_filters import voxel_downsample
from .scene_plane import Plane

#: Spacing [m] of the added underside points (a 5 mm grid keeps them about as dense as a 640x480 view).
SUPPORT_SPACING = 0.005


def complete_on_support(points: np.ndarray, plane: Plane, *, spacing: float = SUPPORT_SPACING) -> np.ndarray:
    """The part's points plus their projection onto the supporting ``plane``, thinned to ``spacing``.

    Parameters
    ----------
    points : (n, 3) float
        One part's visible points [m], world frame, above ``plane``.
    plane : Plane
        The table, normal pointing up (as :func:`segment_scene` returns it).
    spacing : float
        Voxel size [m] of the added underside points.

    Returns
    -------
    (n + k, 3) float
        The visible points followed by k underside points.
    """
    points = np.asarray(points, dtype=np.float64)
    if points.ndim != 2 or points.shape[1] != 3 or len(points) == 0:
        raise InputError(f"points must be a non-empty (n, 3) array, got shape {points.shape}")
    if not np.isfinite(points).all():
        raise InputError("points contain NaN or inf")
    if not (np.isfinite(spacing) and spacing > 0):
        raise InputError(f"spacing must be a positive length [m], got {spacing!r}")
    heights = plane.signed_distance(points)
    underside = points - heights[:, None] * plane.normal[None, :]
    return np.vstack([points, voxel_downsample(underside, spacing).points])
