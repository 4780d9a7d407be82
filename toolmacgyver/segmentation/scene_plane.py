"""The table plane: RANSAC fit with least-squares refinement, and removal of the table and what lies below it.

This is the "plane subtraction" step of the paper (section V.A, done there with PCL's SAC segmentation).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial import ConvexHull, QhullError

from ..errors import InputError
from .rgbd import as_points

#: A unit normal must have norm 1 within this.
NORMAL_TOL = 1e-9
#: Point triples spanning less than this area [m^2] (nearly collinear) give no plane hypothesis.
DEGENERATE_AREA = 1e-12


@dataclass(frozen=True)
class Plane:
    """The plane ``{x : normal . x = offset}``; points with ``normal . x > offset`` are above it.

    Attributes
    ----------
    normal : (3,) float
        Unit normal, pointing to the side called "above".
    offset : float
        Signed distance of the plane from the world origin along ``normal`` [m].
    """

    normal: np.ndarray
    offset: float

    def __post_init__(self) -> None:
        normal = np.asarray(self.normal, dtype=np.float64).reshape(-1)
        if normal.shape != (3,) or not np.isfinite(normal).all():
            raise InputError(f"Plane.normal must be a finite 3-vector, got {self.normal!r}")
        if abs(np.linalg.norm(normal) - 1.0) > NORMAL_TOL:
            raise InputError(f"Plane.normal must have unit length, got norm {np.linalg.norm(normal):.12g}")
        if not np.isfinite(self.offset):
            raise InputError(f"Plane.offset must be finite [m], got {self.offset!r}")
        object.__setattr__(self, "normal", normal)
        object.__setattr__(self, "offset", float(self.offset))

    def signed_distance(self, points: np.ndarray) -> np.ndarray:
        """(n,) float [m]: height of each of the (n, 3) ``points`` above the plane (negative below)."""
        return np.asarray(points, dtype=np.float64) @ self.normal - self.offset

    def flipped(self) -> Plane:
        """The same plane with "above" and "below" swapped."""
        return Plane(-self.normal, -self.offset)

    def basis(self) -> np.ndarray:
        """(2, 3) float: two orthonormal in-plane directions; with ``normal`` a right-handed frame."""
        helper = np.eye(3)[int(np.argmin(np.abs(self.normal)))]
        first = np.cross(self.normal, helper)
        first /= np.linalg.norm(first)
        return np.stack([first, np.cross(self.normal, first)])


@dataclass(frozen=True)
class PlaneFit:
    """The result of :func:`fit_plane_ransac`.

    Attributes
    ----------
    plane : Plane or None
        The refined plane; None when no hypothesis satisfied the constraints (``status != "ok"``).
    inliers : (n,) bool
        Points within ``threshold`` of ``plane``.
    rms : float
        Root-mean-square distance [m] of the inliers to the plane.
    iterations : int
        Hypotheses drawn (RANSAC stops early once the adaptive bound for ``confidence`` is met).
    status : str
        ``"ok"``, or ``"no_plane"`` if every hypothesis was degenerate or outside ``max_tilt_deg``.
    """

    plane: Plane | None
    inliers: np.ndarray
    rms: float
    iterations: int
    status: str


def _plane_through(a: np.ndarray, b: np.ndarray, c: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Unit normals (k, 3), offsets (k,) and a validity mask (k,) of the planes through point triples."""
    normals = np.cross(b - a, c - a)
    norms = np.linalg.norm(normals, axis=1)
    valid = norms > 2.0 * DEGENERATE_AREA
    normals = normals / np.where(valid, norms, 1.0)[:, None]
    return normals, np.einsum("ij,ij->i", normals, a), valid


def _least_squares_plane(points: np.ndarray) -> tuple[np.ndarray, float]:
    """Total-least-squares plane of (n, 3) points: normal = smallest principal axis, through the centroid."""
    centroid = points.mean(axis=0)
    _, _, vt = np.linalg.svd(points - centroid, full_matrices=False)
    normal = vt[2]
    return normal, float(normal @ centroid)


def fit_plane_ransac(
    points: np.ndarray,
    *,
    threshold: float,
    rng: np.random.Generator,
    iterations: int = 500,
    confidence: float = 0.999,
    up: np.ndarray | None = None,
    max_tilt_deg: float | None = None,
    max_score_points: int = 20000,
    refine_steps: int = 3,
) -> PlaneFit:
    """Fit the plane with most points within ``threshold``, then refine it by least squares on its inliers.

    Parameters
    ----------
    points : (n, 3) float
        Positions [m], n >= 3.
    threshold : float
        Inlier distance [m], > 0.
    rng : numpy.random.Generator
        Draws the point triples.
    iterations : int
        Maximum number of hypotheses; fewer are drawn once ``confidence`` is reached for the best ratio.
    confidence : float
        Probability in (0, 1) of having drawn at least one all-inlier triple, for the adaptive stop.
    up : (3,) float, optional
        Orientation of the result: the normal is flipped to have ``normal . up >= 0``. Default +z.
    max_tilt_deg : float, optional
        Only planes whose normal lies within this angle [deg] of ``up`` (either sign) are hypotheses, so a
        wall or the side of a large box is never taken for the table.
    max_score_points : int
        Hypotheses are scored on a random subset of at most this many points; the final inliers and the
        refinement use every point.
    refine_steps : int
        Rounds of (least-squares fit to inliers, re-select inliers).

    Returns
    -------
    PlaneFit
        Plane, inlier mask over ``points``, inlier rms [m], hypotheses drawn and status.
    """
    points = as_points(points, "points")
    n = len(points)
    if n < 3:
        raise InputError(f"points must hold at least 3 points to fit a plane, got {n}")
    if not (np.isfinite(threshold) and threshold > 0):
        raise InputError(f"threshold must be a positive distance [m], got {threshold!r}")
    if not (isinstance(iterations, (int, np.integer)) and iterations >= 1):
        raise InputError(f"iterations must be an integer >= 1, got {iterations!r}")
    if not 0 < confidence < 1:
        raise InputError(f"confidence must lie in (0, 1), got {confidence!r}")
    if not isinstance(rng, np.random.Generator):
        raise InputError(f"rng must be a numpy.random.Generator, got {type(rng).__name__}")
    up = np.array([0.0, 0.0, 1.0]) if up is None else np.asarray(up, dtype=np.float64).reshape(-1)
    if up.shape != (3,) or not np.isfinite(up).all() or np.linalg.norm(up) == 0:
        raise InputError(f"up must be a finite non-zero 3-vector, got {up!r}")
    up = up / np.linalg.norm(up)
    if max_tilt_deg is not None and not 0 <= max_tilt_deg <= 90:
        raise InputError(f"max_tilt_deg must lie in [0, 90] degrees or be None, got {max_tilt_deg!r}")
    min_cos = None if max_tilt_deg is None else np.cos(np.radians(max_tilt_deg))

    score_points = points
    if n > max_score_points:
        score_points = points[rng.choice(n, size=max_score_points, replace=False)]
    m = len(score_points)

    best_count, best_normal, best_offset = -1, None, 0.0
    drawn, needed, chunk = 0, iterations, 64
    while drawn < min(iterations, needed):
        k = min(chunk, iterations - drawn)
        triples = rng.integers(0, m, size=(k, 3))
        normals, offsets, valid = _plane_through(*(score_points[triples[:, j]] for j in range(3)))
        if min_cos is not None:
            valid &= np.abs(normals @ up) >= min_cos
        drawn += k
        if not valid.any():
            continue
        normals, offsets = normals[valid], offsets[valid]
        counts = (np.abs(score_points @ normals.T - offsets) <= threshold).sum(axis=0)
        best = int(np.argmax(counts))
        if counts[best] > best_count:
            best_count, best_normal, best_offset = int(counts[best]), normals[best], float(offsets[best])
            ratio = best_count / m
            # Adaptive RANSAC bound: hypotheses needed to draw one all-inlier triple with `confidence`.
            miss = 1.0 - ratio**3
            needed = drawn if miss <= 0 else int(np.ceil(np.log(1.0 - confidence) / np.log(miss)))
    if best_normal is None:
        return PlaneFit(None, np.zeros(n, dtype=bool), float("nan"), drawn, "no_plane")

    normal, offset = best_normal, best_offset
    inliers = np.abs(points @ normal - offset) <= threshold
    for _ in range(refine_steps):
        if inliers.sum() < 3:
            break
        refined_normal, refined_offset = _least_squares_plane(points[inliers])
        if min_cos is not None and abs(refined_normal @ up) < min_cos:
            break  # the refinement would leave the allowed cone: keep the RANSAC plane
        refined = np.abs(points @ refined_normal - refined_offset) <= threshold
        if refined.sum() < inliers.sum():
            break
        normal, offset, inliers = refined_normal, refined_offset, refined
    if normal @ up < 0:
        normal, offset = -normal, -offset
    residual = points[inliers] @ normal - offset
    rms = float(np.sqrt(np.mean(residual**2))) if len(residual) else float("nan")
    return PlaneFit(Plane(normal / np.linalg.norm(normal), offset), inliers, rms, drawn, "ok")


def remove_plane(
    points: np.ndarray,
    plane: Plane,
    *,
    margin: float,
    max_height: float | None = None,
    hull_points: np.ndarray | None = None,
) -> np.ndarray:
    """Mask of the points standing on the plane: above it by more than ``margin``, the rest removed.

    Parameters
    ----------
    points : (n, 3) float
        Positions [m].
    plane : Plane
        The table, its normal pointing up (towards the objects).
    margin : float
        Points less than this [m] above the plane (the table itself, its noise) and all points below it (the
        floor, the table's legs) are removed; >= 0.
    max_height : float, optional
        Points higher than this above the plane [m] are removed too (e.g. a robot arm over the table).
    hull_points : (k, 3) float, optional
        The table's own points (e.g. the RANSAC inliers): only points whose projection onto the plane falls
        inside their convex hull are kept, as PCL's polygonal prism, so things beside the table are dropped.

    Returns
    -------
    (n,) bool
        True for the points that are kept.
    """
    points = as_points(points, "points")
    if not isinstance(plane, Plane):
        raise InputError(f"plane must be a Plane, got {type(plane).__name__}")
    if not (np.isfinite(margin) and margin >= 0):
        raise InputError(f"margin must be a distance >= 0 [m], got {margin!r}")
    if max_height is not None and not (np.isfinite(max_height) and max_height > margin):
        raise InputError(f"max_height must be a distance [m] above margin={margin}, got {max_height!r}")
    height = plane.signed_distance(points)
    keep = height > margin
    if max_height is not None:
        keep &= height <= max_height
    if hull_points is not None and keep.any():
        hull_points = as_points(hull_points, "hull_points")
        basis = plane.basis()
        try:
            hull = ConvexHull(hull_points @ basis.T)
        except (QhullError, ValueError) as error:
            raise InputError(
                f"hull_points ({len(hull_points)} points) span no area on the plane: "
                f"{str(error).splitlines()[0]}"
            ) from None
        flat = points[keep] @ basis.T
        # Qhull facet equations: a . x + b <= 0 inside.
        inside = (flat @ hull.equations[:, :2].T + hull.equations[:, 2] <= 1e-12).all(axis=1)
        keep[np.flatnonzero(keep)[~inside]] = False
    return keep
