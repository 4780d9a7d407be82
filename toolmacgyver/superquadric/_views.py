"""Settings of a fit with a viewpoint (one depth view), and the fixed point budget.

A fit with a viewpoint (:func:`~.fitting.fit`) completes the view by its mirror image through the rim's
centre, carves the SQ by the view's silhouette and depth (:mod:`._carving`), and then searches as for a complete
cloud, with the budget of :class:`ViewOptions`: a completed, carved view is well posed, and the long search
and the rescue restarts that a bare view needed gain nothing there (measured on the real-part views of
``benchmarks/real_parts.py``: the same Chamfer distance at a fifth of the iterations).

:func:`voxel_subsample` picks a fixed budget of points spread evenly over the surface: a depth view's density
falls with the square of the range and with the slant of the surface, and random subsampling would give the
near, frontal part most of the budget.
"""

from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np
from numpy.typing import ArrayLike

from .. import _checks as checks
from ..errors import InputError
from . import _carving, _implicit, _search

VOXEL_SEARCH_STEPS = 12
"""Bisection steps on the voxel size that brings the occupied voxels to the budget."""
RELEASE_PROBE_ITERATIONS = 3
"""Iterations of the probe of the polish without the mirrored points (:func:`release`)..."""
RELEASE_PROBE_SLACK = 1.5
"""... after which its observed median |r| must be below this many times the release target to go on. Where
the view shows an exact SQ the drop is quick: on the 85 of 100 perspective views of exact SQs
(``benchmarks/superquadric_fit.py``, half-view+camera) that the whole polish releases, the ratio to the
mirrored fit's median |r| is at most 0.69 after 3 iterations (target 0.5, bar 0.75); on real parts it is slow
and rarely below the bar (of 64 real-part views, 2 released; 2 others pass the bar but not the target).
The probe saves about 7 of the polish's 10 iterations on nearly every real view."""


_VIEW_ONLY = frozenset(
    {
        "mirror",
        "mirror_weight",
        "carving",
        "carving_margin",
        "silhouette_points",
        "polish_rounds",
        "release_ratio",
    }
)


@dataclass(frozen=True)
class ViewOptions:
    """Settings of a fit with a viewpoint. The first group replaces the :class:`~.fitting.FitOptions`
    fields of the same names (the search budget); lengths are relative to the cloud's RMS radius."""

    max_points: int = 200
    max_eval_points: int = 4000
    max_iterations: int = 20
    polish_points: int = 300
    polish_iterations: int = 10
    switch_rounds: int = 0
    coarse_points: int = 64
    coarse_keep: int = 2
    ftol: float = 1e-4
    rescue_restarts: int = 0
    mirror: bool = True
    """Also fit the view's points reflected through the centre of its rim (the hidden side of a centrally
    symmetric shape), where the view does not contradict them."""
    mirror_weight: float = 1.0
    """Weight of a mirrored point's residual (a real point's is 1): the hidden side is a guess."""
    carving: bool = True
    """Keep the SQ's surface inside the silhouette and behind the measured depth (:mod:`._carving`)."""
    carving_margin: float = 0.1
    """Free space starts this far in front of the nearest measured depth of a cell (clear of the noise)."""
    silhouette_points: int = 2000
    """Points (of the evaluation set) that outline the silhouette and the measured depth."""
    polish_rounds: int = 1
    release_ratio: float = 0.5
    """A last polish without the mirrored points is kept if it brings the observed points' median |radial
    residual| below this fraction of the mirrored fit's (0: never tried): the data win where they can tell."""
    """Polishing rounds, each with the hidden side mirrored through the centre the last one fitted."""

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            if not isinstance(value, bool) and value < 0:
                raise InputError(f"ViewOptions.{f.name} must be >= 0, got {value!r}")
        if self.carving_margin <= 0.0:
            raise InputError(f"ViewOptions.carving_margin must be > 0, got {self.carving_margin!r}")
        if self.silhouette_points < 4:
            raise InputError(f"ViewOptions.silhouette_points must be >= 4, got {self.silhouette_points!r}")

    def search(self) -> dict[str, float]:
        """The :class:`~.fitting.FitOptions` fields this replaces (all but its own seven), and their values."""
        return {f.name: getattr(self, f.name) for f in fields(self) if f.name not in _VIEW_ONLY}


def voxel_subsample(points: np.ndarray, budget: int, rng: np.random.Generator) -> np.ndarray:
    """At most ``budget`` rows of (n, 3) ``points``, one random point per occupied voxel of a grid whose
    cell is chosen (by bisection) so that about ``budget`` voxels are occupied; in random order."""
    if len(points) <= budget:
        return points[rng.permutation(len(points))]
    lo = points.min(axis=0)
    offsets = points - lo
    span = float(offsets.max(axis=0).max())
    small, large = span * 1e-4, span
    for _ in range(VOXEL_SEARCH_STEPS):
        cell = np.sqrt(small * large)
        keys = np.sort(_voxel_keys(offsets, span, cell))
        if 1 + np.count_nonzero(keys[1:] != keys[:-1]) > budget:  # occupied voxels
            small = cell
        else:
            large = cell
    order = rng.permutation(len(points))  # a random representative per voxel
    _, first = np.unique(_voxel_keys(offsets[order], span, large), return_index=True)
    picked = order[first]
    return points[picked[rng.permutation(len(picked))][:budget]]


def _voxel_keys(offsets: np.ndarray, span: float, cell: float) -> np.ndarray:
    """(n,) int64 voxel index of each of the (n, 3) points' offsets from the box corner (one number: 1-D
    sorting is far faster than of rows)."""
    side = int(span / cell) + 2
    ijk = (offsets / cell).astype(np.int64)
    return (ijk[:, 0] * side + ijk[:, 1]) * side + ijk[:, 2]


def checked_viewpoint(viewpoint: ArrayLike, cloud: np.ndarray) -> np.ndarray:
    """The checked (3,) viewpoint: finite, and outside the cloud's bounding box (a camera sees the cloud from
    outside; a point inside is most likely in another frame or unit)."""
    view = checks.point(viewpoint, "viewpoint", frame="camera centre in the cloud's frame,")
    lo, hi = cloud.min(axis=0), cloud.max(axis=0)
    if np.all((view >= lo) & (view <= hi)):
        raise InputError(
            f"viewpoint {view.tolist()} lies inside the cloud's bounding box {lo.tolist()} - {hi.tolist()}: "
            "it must be the camera centre, in the cloud's frame and units, outside the cloud"
        )
    return view


def with_mirror(
    points: np.ndarray, centre: np.ndarray, carving, weight: float
) -> tuple[np.ndarray, np.ndarray]:
    """(m, 3) points and their mirror image through ``centre`` (where the view allows it), with (m,) weights:
    1 for the points, ``weight`` for their images (a prior that the data outweigh)."""
    hidden = _carving.mirrored(points, centre, carving)
    weights = np.concatenate([np.ones(len(points)), np.full(len(hidden), weight)])
    return np.vstack([points, hidden]), weights


def release(theta, frame, r_eval, polish_set, eval_t, targets, box, options):
    """The mirror is a guess about the hidden side; where the data can tell, they win: a polish without the
    mirrored points (the carving kept) is kept if it brings the observed points' median |r| below
    ``ViewOptions.release_ratio`` times the mirrored fit's (an SQ the view shows exactly, not a real part
    whose visible side several shapes fit about as well).

    A probe of :data:`RELEASE_PROBE_ITERATIONS` comes first: a polish that is not on its way by then (its
    median |r| not below :data:`RELEASE_PROBE_SLACK` times the target) is not made; one that is, is made in
    full from the start, so that the fit is the one the whole polish gives."""
    target = options.view.release_ratio * np.median(np.abs(r_eval))
    probe = min(RELEASE_PROBE_ITERATIONS, options.polish_iterations)
    its = 0
    for iterations, bar in ((probe, RELEASE_PROBE_SLACK * target), (options.polish_iterations, target)):
        solved, _ = _search.solve(
            frame[None],
            _search.Targets(polish_set, targets.carving),
            theta[None],
            box,
            options,
            max_iterations=iterations,
            robust=False,
        )
        its += int(solved.iterations[0])
        r_new, _ = _implicit.radial_residual(solved.theta, frame[None], eval_t, jacobian=False)
        if not np.median(np.abs(r_new[0])) <= bar:
            return theta, r_eval[None], _search.inliers(r_eval, options), its
        if solved.converged[0] and bar == target:  # the probe was already the whole polish
            break
    return solved.theta[0], r_new, _search.inliers(r_new[0], options), its
