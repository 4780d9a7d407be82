"""Starting points of the fit: candidate frames, centres and scales from a normalised cloud, and switching.

Frames come from two sources, each with every principal axis taken in turn as the SQ z axis (the taper and e1
act along z):

- the principal axes of the points (good for complete clouds);
- the principal axes of the estimated surface normals (good for partial views, where the point PCA is pulled
  towards the viewing direction, while the normals of box-like and ellipsoidal surfaces still cluster around
  the SQ's own axes).

A single-view cloud is recognised by its oriented normals: on a complete closed surface they cancel out, on the
visible part they point, on average, towards the camera. The SQ centre then lies behind the visible surface
rather than at its mid-range, so those restarts start at the back of the cloud along the mean normal.

Switching (after Liu et al., CVPR 2022): a converged fit is re-started from the near-equivalent parameter sets
of the canonical comparison (another axis as z with swapped exponents; the 45-degree turn with e2' = 2 - e2),
which lets the optimiser leave the local minima that these near-equivalences create; a markedly tapered fit of
a single view is also re-started untapered. A fit that still looks like a local minimum is challenged by random
frames (:func:`rescue_guesses`). Flat and line-like clouds get a problem of their own
(:func:`degenerate_problem`).
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

from . import _implicit
from ._rotation import geodesic_angle, so3_exp
from .canonical import _TURN_45, _equivalence_factor

NORMAL_NEIGHBOURS = 8
"""Neighbours per point for the normal estimate."""
PARTIAL_VIEW_MEAN_NORMAL = 0.2
"""A cloud counts as a single view when its oriented normals average to at least this length (measured: <= 0.17
for complete clouds, clean or noisy or with 10% outliers; >= 0.24 for half views)."""
EXTENT_PERCENTILE = 5.0
"""Initial extents are taken between this percentile and its complement, which ignores a share of outliers."""
DUPLICATE_FRAME_ANGLE = np.radians(5.0)
"""A candidate frame within this angle of an earlier one is not started again."""


def principal_axes(cloud: np.ndarray) -> np.ndarray:
    """(3, 3) principal axes (columns, descending variance) of a centred (n, 3) cloud; signs by the third
    moment, det +1, so the axes turn with the cloud."""
    _, axes = np.linalg.eigh(cloud.T @ cloud)
    axes = axes[:, ::-1]
    skew = ((cloud @ axes) ** 3).sum(axis=0)
    axes = axes * np.where(skew < 0, -1.0, 1.0)
    axes[:, 2] = np.cross(axes[:, 0], axes[:, 1])
    return axes


def oriented_normals(cloud: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(n, 3) unit normals of a centred (n, 3) cloud by local PCA, oriented away from the centroid, and the
    (n, k) indices of the neighbourhoods used (each point first)."""
    k = min(NORMAL_NEIGHBOURS, len(cloud))
    _, index = cKDTree(cloud).query(cloud, k=k)
    hood = cloud[index]
    hood = hood - hood.mean(axis=1, keepdims=True)
    _, vectors = np.linalg.eigh(np.einsum("nki,nkj->nij", hood, hood))
    normals = vectors[:, :, 0]
    return normals * np.where(np.einsum("ni,ni->n", normals, cloud) < 0.0, -1.0, 1.0)[:, None], index


def _z_choices(axes: np.ndarray) -> list[np.ndarray]:
    """The three frames with column k of ``axes`` as z (proper rotations)."""
    frames = []
    for k in range(3):
        frame = axes[:, [i for i in range(3) if i != k] + [k]].copy()
        if np.linalg.det(frame) < 0:
            frame[:, 0] *= -1.0
        frames.append(frame)
    return frames


def initial_guesses(
    cloud: np.ndarray,
    *,
    min_scale: float,
    max_scale: float,
    partial_exponents: tuple[tuple[float, float], ...] = ((1.0, 1.0),),
    toward_camera: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray, bool, np.ndarray, np.ndarray]:
    """Starting parameters for a centred, normalised (n, 3) cloud.

    A complete cloud starts from every candidate frame (points' and normals' principal axes, each axis as z)
    at the mid-range centre with e = (1, 1). A single view starts from the normals' frames behind the visible
    surface, once with each of ``partial_exponents`` (a view constrains the fit less and its basin is
    narrower), and from the points' frames at the mid-range with e = (1, 1). A cloud with a known camera
    (``toward_camera``: unit (3,) from the cloud towards it) is a single view, and its back is away from it.

    Returns
    -------
    theta : (B, 13) float
        Starting parameters: w = 0, K = 0; centre, scales and exponents as above.
    frames : (B, 3, 3) float
        Reference rotation of each start.
    partial : bool
        Whether the cloud looks like a single view.
    neighbours : (n, k) int
        Indices of each point's nearest neighbours (itself first).
    mean_normal : (3,) float
        The mean of the points' outward normals (towards the camera, if known): long for a single view.
    """
    normals, mean_normal, partial, neighbours = _view(cloud, toward_camera)
    point_frames = np.array(_z_choices(principal_axes(cloud)))
    normal_frames = np.array(_z_choices(principal_axes(normals)))
    if partial:
        back = _back_centre(cloud, mean_normal)
        theta = np.vstack(
            [
                _starts(cloud, normal_frames, back, exponents, min_scale, max_scale)
                for exponents in partial_exponents
            ]
            + [_starts(cloud, point_frames, None, (1.0, 1.0), min_scale, max_scale)]
        )
        frames = np.vstack([normal_frames] * len(partial_exponents) + [point_frames])
    else:
        frames = _distinct_frames(np.vstack([point_frames, normal_frames]))
        theta = _starts(cloud, frames, None, (1.0, 1.0), min_scale, max_scale)
    return theta, frames, partial, neighbours, mean_normal


def rescue_guesses(
    cloud: np.ndarray,
    count: int,
    *,
    rng: np.random.Generator,
    min_scale: float,
    max_scale: float,
    toward_camera: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """``count`` random frames (relative to the principal axes, so the fit still turns with the cloud), each
    started at the mid-range and, for a single view, also behind the visible surface; e = (1, 1)."""
    _, mean_normal, partial, _ = _view(cloud, toward_camera)
    quats = rng.normal(size=(count, 4))
    quats /= np.linalg.norm(quats, axis=1, keepdims=True)
    w, x, y, z = quats.T
    turns = np.stack(
        [
            np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], axis=-1),
            np.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], axis=-1),
            np.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], axis=-1),
        ],
        axis=1,
    )
    frames = principal_axes(cloud) @ turns
    theta = [_starts(cloud, frames, None, (1.0, 1.0), min_scale, max_scale)]
    if partial:
        theta.append(
            _starts(cloud, frames, _back_centre(cloud, mean_normal), (1.0, 1.0), min_scale, max_scale)
        )
    return np.vstack(theta), np.vstack([frames] * len(theta))


def _view(
    cloud: np.ndarray, toward_camera: np.ndarray | None = None
) -> tuple[np.ndarray, np.ndarray, bool, np.ndarray]:
    """Oriented normals, their mean, whether the cloud looks like a single view, and the neighbourhoods; with
    a known camera direction the cloud is a single view whose visible side faces it."""
    normals, neighbours = oriented_normals(cloud)
    if toward_camera is not None:
        return normals, toward_camera, True, neighbours
    mean_normal = normals.mean(axis=0)
    return normals, mean_normal, bool(np.linalg.norm(mean_normal) >= PARTIAL_VIEW_MEAN_NORMAL), neighbours


def _back_centre(cloud: np.ndarray, mean_normal: np.ndarray) -> np.ndarray:
    """Behind the visible surface: the mid-range, moved to the far end of the cloud along the mean normal."""
    view = mean_normal / np.linalg.norm(mean_normal)
    mid = 0.5 * np.sum(np.percentile(cloud, [EXTENT_PERCENTILE, 100.0 - EXTENT_PERCENTILE], axis=0), axis=0)
    return mid + view * (np.percentile(cloud @ view, EXTENT_PERCENTILE) - mid @ view)


def _starts(
    cloud: np.ndarray,
    frames: np.ndarray,
    centre: np.ndarray | None,
    exponents: tuple[float, float],
    min_scale: float,
    max_scale: float,
) -> np.ndarray:
    """(F, 13) starting parameters in (F, 3, 3) frames: at ``centre`` with the robust extents around it, or
    (``centre`` None) at the mid-range between robust percentiles (which ignores a share of outliers)."""
    local = cloud @ frames  # (F, n, 3)
    if centre is None:
        lo, hi = np.percentile(local, [EXTENT_PERCENTILE, 100.0 - EXTENT_PERCENTILE], axis=1)
        centres, half = np.einsum("fij,fj->fi", frames, 0.5 * (lo + hi)), 0.5 * (hi - lo)
    else:
        centres = np.broadcast_to(centre, (len(frames), 3))
        half = np.percentile(np.abs(local - (centre @ frames)[:, None, :]), 100.0 - EXTENT_PERCENTILE, axis=1)
    theta = np.zeros((len(frames), _implicit.N_PARAMS))
    theta[:, _implicit.SLICE_LOG_SCALES] = np.log(np.clip(half, 2.0 * min_scale, max_scale))
    theta[:, _implicit.SLICE_EXPONENTS] = exponents
    theta[:, _implicit.SLICE_TRANSLATION] = centres
    return theta


def _distinct_frames(frames: np.ndarray) -> np.ndarray:
    """The frames of a (F, 3, 3) stack that are not within ``DUPLICATE_FRAME_ANGLE`` of an earlier one."""
    kept = [frames[0]]
    for frame in frames[1:]:
        if geodesic_angle(np.array(kept), frame[None]).min() >= DUPLICATE_FRAME_ANGLE:
            kept.append(frame)
    return np.array(kept)


FLAT_RIM_POINTS = 256
"""Points sampled along the convex hull of a flat cloud, to which the rim of the thin SQ is fitted."""


def degenerate_problem(
    cloud: np.ndarray, *, thin_axes: int, min_scale: float, bounds: tuple[np.ndarray, np.ndarray]
) -> tuple[np.ndarray, np.ndarray, np.ndarray, tuple[np.ndarray, np.ndarray]]:
    """The fit of a flat (``thin_axes`` = 1) or line-like (2) cloud, given in its principal frame.

    Such a cloud does not pin an SQ down under the radial distance: points on the faces of a thin SQ lie on
    its surface for any tilt, and once tilted the faces can grow without bound, while points inside a flat
    patch are far from the rim along their rays. So the SQ is made thin along the cloud's normal(s), with its
    centre in the cloud's plane (or on its line): a line gets a needle spanning it; a flat cloud gets a
    plate whose rim (scales a1, a2, exponent e2, turn about the normal) is fitted to its convex hull.

    Returns
    -------
    theta : (1, 13) float
        Starting parameters, SQ z along the thin axis (flat) or the line.
    frames : (1, 3, 3) float
    points : (m, 3) float
        Points to fit: the hull outline of a flat cloud; the cloud itself for a line (nothing is left free).
    bounds : (lower, upper)
        Bounds that hold everything but the free parameters.
    """
    from scipy.spatial import ConvexHull, QhullError

    lower, upper = bounds[0].copy(), bounds[1].copy()
    theta = np.zeros(_implicit.N_PARAMS)
    theta[_implicit.SLICE_EXPONENTS] = 1.0
    if thin_axes == 2:  # a line along the first principal axis: z along it
        frame = np.array([[0.0, 0.0, 1.0], [0.0, 1.0, 0.0], [-1.0, 0.0, 0.0]])
        lo, hi = cloud[:, 0].min(), cloud[:, 0].max()
        theta[_implicit.SLICE_LOG_SCALES] = np.log([min_scale, min_scale, max(0.5 * (hi - lo), min_scale)])
        theta[_implicit.SLICE_TRANSLATION] = (0.5 * (lo + hi), 0.0, 0.0)
        lower[:], upper[:] = theta, theta
        return theta[None], frame[None], cloud, (lower, upper)
    frame = np.eye(3)  # flat: the normal is the third principal axis
    try:
        outline = cloud[ConvexHull(cloud[:, :2]).vertices, :2]
    except QhullError:  # all points on a line within the plane after all
        outline = cloud[:, :2]
    edges = np.roll(outline, -1, axis=0) - outline
    t = np.linspace(0.0, 1.0, FLAT_RIM_POINTS, endpoint=False)
    position = t * np.linalg.norm(edges, axis=1).sum()
    cumulative = np.concatenate([[0.0], np.cumsum(np.linalg.norm(edges, axis=1))])
    edge = np.clip(np.searchsorted(cumulative, position, side="right") - 1, 0, len(edges) - 1)
    frac = (position - cumulative[edge]) / np.maximum(np.linalg.norm(edges[edge], axis=1), 1e-300)
    rim = np.column_stack([outline[edge] + frac[:, None] * edges[edge], np.zeros(FLAT_RIM_POINTS)])
    lo, hi = rim.min(axis=0), rim.max(axis=0)
    theta[_implicit.SLICE_LOG_SCALES] = np.log(np.maximum([*(0.5 * (hi - lo))[:2], min_scale], min_scale))
    theta[_implicit.SLICE_TRANSLATION] = (*(0.5 * (lo + hi))[:2], 0.0)
    held = [2, 3, 5, 6, 8, 9, 12]  # a3, e1, turns about x and y, taper, centre along the normal
    lower[held], upper[held] = theta[held], theta[held]
    return theta[None], frame[None], rim, (lower, upper)


_CYCLES = (np.eye(3)[:, [1, 2, 0]], np.eye(3)[:, [2, 0, 1]])


UNTAPER_MIN = 0.15
"""Mean |K| of a fit to a single view from which the un-tapered candidates are tried."""
UNTAPER_STARTS = ((0.45, 1.4, 1.6), (0.35, 1.3, 1.2), (0.5, 0.5, None))
"""(centre shift towards the wide end, in a3; factor on a3; e1 or None to keep it) of the un-tapered candidates."""


def switch_candidates(
    theta: np.ndarray, frame: np.ndarray, *, partial: bool = False
) -> tuple[np.ndarray, np.ndarray]:
    """(C, 13) parameters and (C, 3, 3) frames of the near-equivalent forms of a fit ``theta`` in ``frame``.

    Two relabellings (old x or old y becomes z, exponents swapped, taper reset) and the 45-degree turn about z
    with ``e2' = 2 - e2`` and ``a1' = a2' = c(e2) min(a1, a2)``. For a single view whose fit is markedly
    tapered, also untapered forms: a taper can bend a wrong SQ onto the visible half of an untapered one, whose
    centre then lies towards the wide end and whose a3 and e1 differ (measured: centre 0.3-0.65 a3 away, a3
    either ~1.4 times larger with e1 ~1.6, or about half).
    """
    rotation = frame @ so3_exp(theta[_implicit.SLICE_ROTVEC])
    scales = np.exp(theta[_implicit.SLICE_LOG_SCALES])
    e1, e2 = theta[_implicit.SLICE_EXPONENTS]
    thetas, frames = [], []
    for cycle in _CYCLES:
        t = theta.copy()
        t[_implicit.SLICE_LOG_SCALES] = np.log(scales[np.abs(cycle).argmax(axis=0)])
        t[_implicit.SLICE_EXPONENTS] = (e2, e1)
        t[_implicit.SLICE_ROTVEC] = 0.0
        t[_implicit.SLICE_TAPER] = 0.0
        thetas.append(t)
        frames.append(rotation @ cycle)
    t = theta.copy()
    side = _equivalence_factor(float(e2)) * scales[:2].min()
    t[0:2] = np.log(side)
    t[4] = 2.0 - e2
    t[_implicit.SLICE_ROTVEC] = 0.0
    t[_implicit.SLICE_TAPER] = theta[_implicit.SLICE_TAPER].mean()
    thetas.append(t)
    frames.append(rotation @ _TURN_45)
    mean_taper = float(theta[_implicit.SLICE_TAPER].mean())
    if partial and abs(mean_taper) >= UNTAPER_MIN:
        wide_end = np.sign(mean_taper) * rotation[:, 2]  # 1 + K z / a3 grows towards sign(K) z
        for shift, stretch, new_e1 in UNTAPER_STARTS:
            t = theta.copy()
            t[_implicit.SLICE_TAPER] = 0.0
            t[_implicit.SLICE_TRANSLATION] += shift * scales[2] * wide_end
            t[2] += np.log(stretch)
            if new_e1 is not None:
                t[3] = max(e1, new_e1)
            thetas.append(t)
            frames.append(frame)
    return np.array(thetas), np.array(frames)
