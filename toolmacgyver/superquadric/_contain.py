"""A complete cloud contains its superquadric: a fit whose surface reaches far beyond the cloud is refitted
inside the cloud's box.

A fused multi-view cloud shows every side of a part but the one on the table, so its extent along any axis is
the part's. The radial residual barely sees where a flat-ended SQ ends: the few points on a rod's end faces
are the robust loss's outliers once the SQ runs past them, and the side points fit as well whatever its
length. Measured on the simulated scenes' fused clouds (seeds 0-39): the hammer's 22 cm handle was fitted
68 cm long at one placement, the spoon's 20 cm handle as a 12 x 19 x 16 cm blob centred 17 cm from its
cloud at another, and the spoon's 7.9 cm scoops as the narrow end of a 15 cm tapered SQ whose centre lay
6 cm off the cloud. Such a fit changes the part's scale and proportion errors, so the ranking changes with
where the part happens to lie.

The check samples the fitted SQ's surface and measures how far it leaves the cloud's box (the extremes of
the cloud along its principal axes, isolated points left out), as a fraction of the box's largest half extent. Within
:data:`SPAN_OVERREACH` the fit stands. Beyond it, the fit is also spanned to its cloud (:func:`span`: its
scales and centre along its own axes made the cloud's extent there, its axes and shape kept); if neither
stays within :data:`OVERREACH`, fits held inside the box (:func:`inside_fits`: axes near the box's, each
of the three as z, scales at most its half extents, centre near its centre) and those spanned join them.
Of those within :data:`OVERREACH` (or all, if none is) the one closest to the cloud both ways
(:func:`closeness`, a two-sided Chamfer distance, which an SQ reaching past the cloud raises and the
radial residual does not) replaces the fit.

A cloud seen from one side only (its normals' mean is long: the fused views of a part on a table see no
bottom, a single scan sees its front) bounds its SQ across the view, as its silhouette does, but not
behind: its box is then taken across the view (along the normals' mean, pointing away, and the principal
axes of the cloud's projection across it), and as deep again on the hidden side as the cloud is deep, as
if it were closed by its mirror image about its deepest points. A box open there let the refit of a rod on
a table become a wedge 34 cm deep; a box along the principal axes of a half view cuts off the hidden half
of a shape seen obliquely (6 of 30 of the fit benchmark's half views failed; across the view, 8 of 100 still
do, pointed shapes whose hidden half reaches beyond the mirror: hence off by default). The refit is untapered: a
tapered one fitted a flat plate as a wedge. A cloud with a known viewpoint is never checked here (see
:mod:`._views` and :mod:`._carving` for what bounds it).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
from scipy.spatial import cKDTree

from . import _implicit, _init, _search
from ._rotation import so3_exp
from .model import EXPONENT_MAX, EXPONENT_MIN
from .sampling import sample_surface

if TYPE_CHECKING:
    from .fitting import FitOptions

#: A point whose farthest of its nearest neighbours lies more than this times the cloud's median of that
#: distance away is isolated (a flying pixel, a stray point of a neighbour) and bounds nothing. The box and
#: the extents are otherwise the points' extremes: trimmed percentiles cut the tips off pointed shapes.
ISOLATED_FACTOR = 4.0
#: A fit reaching no farther than this fraction of the box's largest half extent outside the box is kept
#: as it is (noise on the faces; a rod fitted 10% too long reaches 0.1) ...
SPAN_OVERREACH = 0.05
#: ... and one that reaches farther than this, even spanned to the cloud, is refitted inside the box.
OVERREACH = 0.15
#: A fit within OVERREACH is replaced only by one at most this fraction of its distance from the cloud
#: (:func:`closeness`): the hidden side of a one-sided cloud is not seen, so a candidate only as close
#: may be wrong there (the fit benchmark's half views: 2 of 30 failed without this).
CLEARLY_CLOSER = 0.8
#: Surface points sampled to measure the overreach, from a coarse grid of cells (the default grid's
#: 32,768 cells made the check cost 12 ms a fit; 24 rows, 0.7 ms).
SURFACE_SAMPLES = 512
SURFACE_GRID = 24
#: The refit's scales may exceed the box's half extents by this fraction (noise on the faces) ...
SCALE_SLACK = 0.05
#: ... its centre may leave the box's by this fraction of the box's largest half extent, per coordinate ...
CENTRE_SLACK = 0.1
#: ... and its axes may turn from the box's by this much [rad] about each axis.
TURN_FREEDOM = 0.3
#: Starting exponents (e1, e2) of the refit, in each of the box's three frames: boxes, cylinders (round
#: across z, or along it), ellipsoids.
EXPONENT_STARTS = ((0.1, 0.1), (0.1, 1.0), (1.0, 0.1), (1.0, 1.0))


def not_isolated(cloud: np.ndarray, neighbours: np.ndarray) -> np.ndarray:
    """(n,) bool: the points of the (n, 3) ``cloud`` that are not isolated (:data:`ISOLATED_FACTOR`), from the
    (n, k) indices of each one's nearest neighbours (itself first)."""
    reach = np.linalg.norm(cloud - cloud[neighbours[:, -1]], axis=1)
    return reach <= ISOLATED_FACTOR * np.median(reach)


def principal_box(
    cloud: np.ndarray, hidden: np.ndarray | None = None
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The (n, 3) cloud's box: axes (3, 3) (columns, det +1), and ``lo`` (3,) and ``hi`` (3,), the extremes of
    the points' coordinates along them. The axes are the cloud's principal axes or, with ``hidden`` (3,)
    (towards the side not seen), that direction as the third and the principal axes of the cloud's projection
    across it as the first two: a view's silhouette bounds the part across the view, not along it. The box
    then reaches as far again beyond the cloud's deepest points along ``hidden`` as the cloud is deep."""
    centred = cloud - cloud.mean(axis=0)
    if hidden is None:
        axes = _init.principal_axes(centred)
    else:
        back = hidden / np.linalg.norm(hidden)
        across = centred - np.outer(centred @ back, back)
        first = np.linalg.eigh(across.T @ across)[1][:, 2]
        first -= (first @ back) * back
        first /= np.linalg.norm(first)
        axes = np.column_stack([first, np.cross(back, first), back])
    local = cloud @ axes
    lo, hi = local.min(axis=0), local.max(axis=0)
    if hidden is not None:
        hi[2] += hi[2] - lo[2]
    return axes, lo, hi


def closeness(surface: np.ndarray, cloud: np.ndarray, tree, hidden: np.ndarray | None) -> float:
    """How close an SQ's (m, 3) ``surface`` samples and the (n, 3) ``cloud`` (its ``cKDTree`` ``tree``) are:
    the mean distance from each point to the nearest sample plus the mean distance from each sample to the
    nearest point (a two-sided Chamfer distance). The radial residual sees only the first, which an SQ
    reaching past the cloud (a rod too long, a blob around it) does not raise. With ``hidden`` (3,) the
    samples deeper than the cloud's deepest point that way are left out: nothing was seen there."""
    if hidden is not None:
        back = hidden / np.linalg.norm(hidden)
        seen = surface @ back <= (cloud @ back).max()
        if seen.sum() >= MIN_SEEN_SAMPLES:
            surface = surface[seen]
    to_surface = cKDTree(surface).query(cloud)[0].mean()
    to_cloud = tree.query(surface)[0].mean()
    return float(to_surface + to_cloud)


def overreach(surface: np.ndarray, axes: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> float:
    """How far the (m, 3) ``surface`` points reach outside the box ``lo``..``hi`` along ``axes``, at most,
    as a fraction of the box's largest half extent."""
    local = surface @ axes
    outside = np.maximum(lo - local, 0.0) + np.maximum(local - hi, 0.0)
    return float(outside.max() / (0.5 * (hi - lo).max()))


def inside_fits(
    targets: _search.Targets,
    axes: np.ndarray,
    lo: np.ndarray,
    hi: np.ndarray,
    options: FitOptions,
    *,
    max_iterations: int,
    one_sided: bool = False,
) -> list[tuple[np.ndarray, np.ndarray, float, tuple[np.ndarray, np.ndarray]]]:
    """Fits held inside the box, one per choice of z among its axes: ``(theta (13,), frame (3, 3), loss
    scale, (lower, upper) bounds)`` each, by the robust solve of :func:`._search.solve` from :data:`EXPONENT_STARTS`."""
    out = []
    largest = 0.5 * float((hi - lo).max())
    for frame in _init._z_choices(axes):
        # the box's half extents and centre in this frame's axis order (a column of ``frame`` is +- one of axes)
        order = np.abs(frame.T @ axes).argmax(axis=1)
        half = 0.5 * (hi - lo)[order]
        # a one-sided cloud's box is twice as deep as what was seen; each fit starts from what was seen
        seen_lo, seen_hi = lo.copy(), hi.copy()
        if one_sided:
            seen_hi[2] = lo[2] + 0.5 * (hi[2] - lo[2])
        start_half = 0.5 * (seen_hi - seen_lo)[order]
        start_centre = axes @ (0.5 * (seen_lo + seen_hi))
        centre = axes @ (0.5 * (lo + hi))
        lower = np.empty(_implicit.N_PARAMS)
        upper = np.empty(_implicit.N_PARAMS)
        lower[_implicit.SLICE_LOG_SCALES] = np.log(np.maximum(options.min_scale, 0.05 * half))
        upper[_implicit.SLICE_LOG_SCALES] = np.log(
            np.maximum(half * (1.0 + SCALE_SLACK), 2 * options.min_scale)
        )
        lower[_implicit.SLICE_EXPONENTS], upper[_implicit.SLICE_EXPONENTS] = EXPONENT_MIN, EXPONENT_MAX
        lower[_implicit.SLICE_ROTVEC], upper[_implicit.SLICE_ROTVEC] = -TURN_FREEDOM, TURN_FREEDOM
        lower[_implicit.SLICE_TAPER] = upper[_implicit.SLICE_TAPER] = 0.0  # a tapered refit became a wedge
        lower[_implicit.SLICE_TRANSLATION] = centre - CENTRE_SLACK * largest
        upper[_implicit.SLICE_TRANSLATION] = centre + CENTRE_SLACK * largest
        theta0 = np.zeros((len(EXPONENT_STARTS), _implicit.N_PARAMS))
        theta0[:, _implicit.SLICE_LOG_SCALES] = np.clip(
            np.log(np.maximum(start_half, options.min_scale)),
            lower[_implicit.SLICE_LOG_SCALES],
            upper[_implicit.SLICE_LOG_SCALES],
        )
        theta0[:, _implicit.SLICE_EXPONENTS] = EXPONENT_STARTS
        theta0[:, _implicit.SLICE_TRANSLATION] = np.clip(
            start_centre, lower[_implicit.SLICE_TRANSLATION], upper[_implicit.SLICE_TRANSLATION]
        )
        frames = np.broadcast_to(frame, (len(theta0), 3, 3)).copy()
        solved, _ = _search.solve(
            frames, targets, theta0, (lower, upper), options, max_iterations=max_iterations, coarse=True
        )
        best = int(np.argmin(solved.cost))
        out.append((solved.theta[best], frame, float(solved.loss_scale), (lower, upper)))
    return out


#: An SQ axis within this angle [rad] of the hidden direction of a one-sided cloud is not spanned: the cloud
#: does not show how far the part goes that way.
HIDDEN_ANGLE = np.radians(45.0)
#: Fewest surface samples within the cloud's depth for those alone to give the SQ's extent across it.
MIN_SEEN_SAMPLES = 32


def span(
    theta: np.ndarray, rotation: np.ndarray, surface: np.ndarray, cloud: np.ndarray, hidden: np.ndarray | None
) -> np.ndarray:
    """``theta`` (13,) with its extent along each of its own axes (``rotation`` (3, 3), columns) made the
    cloud's there, and its centre moved to the middle of the cloud's extent: the radial residual barely sees
    where a flat-ended SQ ends (module notes), the cloud's extent does. Extents are the
    extremes of the (n, 3) ``cloud`` (isolated points left out) and of the SQ's (m, 3) ``surface`` samples
    along each axis (an SQ's surface is symmetric about its centre along each of its
    axes, taper included, and scaling one of its scales scales its extent along that axis). With ``hidden``
    (3,) (a one-sided cloud), an axis within :data:`HIDDEN_ANGLE` of it is left as fitted, and the other
    axes compare the SQ where the cloud is along it."""
    theta = theta.copy()
    centre = theta[_implicit.SLICE_TRANSLATION]
    local = (cloud - centre) @ rotation
    sq_local = (surface - centre) @ rotation
    lo, hi = local.min(axis=0), local.max(axis=0)
    skip = None
    if hidden is not None:
        alignment = np.abs(rotation.T @ hidden) / np.linalg.norm(hidden)
        if alignment.max() > np.cos(HIDDEN_ANGLE):
            skip = int(alignment.argmax())
            seen = (sq_local[:, skip] >= lo[skip]) & (sq_local[:, skip] <= hi[skip])
            if seen.sum() >= MIN_SEEN_SAMPLES:
                sq_local = sq_local[seen]
    scales = np.exp(theta[_implicit.SLICE_LOG_SCALES])
    sq_half = np.abs(sq_local).max(axis=0)
    for axis in range(3):
        if axis == skip or sq_half[axis] <= 0.0:
            continue
        scales[axis] *= 0.5 * (hi[axis] - lo[axis]) / sq_half[axis]
        centre = centre + rotation[:, axis] * 0.5 * (hi[axis] + lo[axis])
    theta[_implicit.SLICE_LOG_SCALES] = np.log(np.maximum(scales, 1e-9))
    theta[_implicit.SLICE_TRANSLATION] = centre
    return theta


def contained(theta, frame, normalised, neighbours, hidden, targets, options: FitOptions, *, sq_of):
    """``(theta, frame)``: the fit if it stays within :data:`SPAN_OVERREACH` of its cloud's box;
    else, of the fit and the fit spanned to its cloud's extent (:func:`span`), and, if neither
    stays within :data:`OVERREACH` of the box, fits held inside the box
    (:func:`inside_fits`) and those spanned, the one closest to the cloud
    (:func:`closeness`) among those within the box (among all if none is); the fit itself, if it
    is within the box and none is closer by :data:`CLEARLY_CLOSER`. The box and the
    extents leave out isolated points (``neighbours``: (n, k) indices of each point's nearest); a cloud seen
    from one side only (``hidden`` (3,): away from the side seen) has its box across that direction and
    deeper on its hidden side."""
    kept = normalised[not_isolated(normalised, neighbours)]
    axes, lo, hi = principal_box(kept, hidden)

    def surface(t, f):  # own random stream: the fit's is unchanged
        sq = sq_of(t, f)
        return sample_surface(sq, SURFACE_SAMPLES, rng=np.random.default_rng(0), grid=SURFACE_GRID)

    def spanned(t, f):
        return span(t, f @ so3_exp(t[_implicit.SLICE_ROTVEC]), surface(t, f), kept, hidden)

    def within(c):
        return overreach(surface(*c), axes, lo, hi) <= OVERREACH

    if overreach(surface(theta, frame), axes, lo, hi) <= SPAN_OVERREACH:
        return theta, frame
    candidates = [(theta, frame), (spanned(theta, frame), frame)]
    if not any(within(c) for c in candidates):
        for t, f, _, _ in inside_fits(
            targets,
            axes,
            lo,
            hi,
            options,
            max_iterations=options.max_iterations,
            one_sided=hidden is not None,
        ):
            candidates += [(t, f), (spanned(t, f), f)]
    pool = [c for c in candidates if within(c)] or candidates
    tree = cKDTree(normalised)
    distances = [closeness(surface(*c), normalised, tree, hidden) for c in pool]
    best = int(np.argmin(distances))
    if pool[0] is candidates[0] and distances[best] > CLEARLY_CLOSER * distances[0]:
        return theta, frame  # within the box, and nothing is clearly closer to the cloud
    return pool[best]
