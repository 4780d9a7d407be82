"""Metrics of fit quality: Chamfer distance, the sampling floor, radial residuals, Monte Carlo volume IoU."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike
from scipy.spatial import cKDTree

from .. import _checks as checks
from .model import Superquadric

CHAMFER_SAMPLES = 20_000
"""Surface samples per SQ for :func:`relative_chamfer`; two independent samples of one SQ then differ by a
relative Chamfer distance of about 0.007 (the sampling floor)."""


def _cloud(points: ArrayLike, name: str) -> np.ndarray:
    return checks.points(points, name, finite=False, min_count=1)


def chamfer_distance(a_points: ArrayLike, b_points: ArrayLike) -> float:
    """Symmetric Chamfer distance [m]: ``(mean_i min_j |a_i - b_j| + mean_j min_i |b_j - a_i|) / 2``.

    Parameters
    ----------
    a_points : (n, 3) float
    b_points : (m, 3) float
    """
    a, b = _cloud(a_points, "a_points"), _cloud(b_points, "b_points")
    return 0.5 * float(cKDTree(b).query(a)[0].mean() + cKDTree(a).query(b)[0].mean())


def relative_chamfer(
    fitted: Superquadric,
    truth: Superquadric,
    *,
    n: int = CHAMFER_SAMPLES,
    rng: np.random.Generator | int | None = None,
) -> float:
    """Chamfer distance between ``n`` surface samples of each SQ, divided by ``|scales(truth)|``."""
    rng = np.random.default_rng(rng)
    return chamfer_distance(fitted.sample(n, rng=rng), truth.sample(n, rng=rng)) / float(
        np.linalg.norm(truth.scales)
    )


def sampling_floor(
    sq: Superquadric, *, n: int = CHAMFER_SAMPLES, rng: np.random.Generator | int | None = None
) -> float:
    """Relative Chamfer distance between two independent ``n``-point samples of the same SQ.

    A fit whose :func:`relative_chamfer` to the truth equals this is as good as sampling can tell.
    """
    rng = np.random.default_rng(rng)
    return chamfer_distance(sq.sample(n, rng=rng), sq.sample(n, rng=rng)) / float(np.linalg.norm(sq.scales))


def radial_residuals(sq: Superquadric, points: ArrayLike) -> tuple[float, float]:
    """Mean and 90th percentile of |radial distance| [m] of (n, 3) points to the SQ surface."""
    d = np.abs(sq.radial_distance(_cloud(points, "points")))
    return float(d.mean()), float(np.percentile(d, 90.0))


def volume_iou(
    a: Superquadric, b: Superquadric, *, n: int = 200_000, rng: np.random.Generator | int | None = None
) -> float:
    """Intersection over union of the two solids, by Monte Carlo over their joint bounding box."""
    rng = np.random.default_rng(rng)
    corners = np.vstack([a.to_mesh(16).vertices, b.to_mesh(16).vertices])
    lo, hi = corners.min(axis=0), corners.max(axis=0)
    pad = 0.05 * (hi - lo)
    samples = rng.uniform(lo - pad, hi + pad, size=(n, 3))
    in_a = a.log_inside_outside(samples) < 0.0
    in_b = b.log_inside_outside(samples) < 0.0
    union = np.count_nonzero(in_a | in_b)
    return float(np.count_nonzero(in_a & in_b) / union) if union else 0.0
