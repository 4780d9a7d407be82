"""Fitting a 13-parameter superquadric to an (n, 3) point cloud (paper section V.A).

1. Clean: drop non-finite rows; refuse fewer than 13 distinct points (one per parameter).
2. Subsample: the optimisation runs on a fixed budget of ``FitOptions.max_points`` distinct points (random,
   or one per voxel of an adaptive grid for a depth view, see ``FitOptions.subsampling``), the statistics
   on up to ``FitOptions.max_eval_points``; a huge cloud costs little more than a small one.
3. Normalise: centre on the centroid and divide by the RMS radius, so tolerances and bounds are unit-free.
4. Restarts (:mod:`._init`): the principal axes of the points and of the estimated normals, each axis in turn
   as the SQ z axis (the taper and e1 act along z); single-view clouds, recognised by their normals, also
   start behind the visible surface and with several exponents. A flat or line-like cloud gets a thin SQ.
5. Solve all restarts side by side by bounded Levenberg-Marquardt (:mod:`._lm`) with the analytic Jacobian of
   the radial residual (:mod:`._implicit`), under a Cauchy loss whose scale follows the residuals' MAD (robust
   to outliers); restarts that fall far behind the best are dropped (:mod:`._search`).
6. Switching: re-start the best fit from its near-equivalent forms (other axis as z, the 45-degree form; for a
   single view, untapered forms) and keep a clearly better one (after Liu et al., CVPR 2022).
7. Rescue: a fit whose residuals are well above rounding and correlated between neighbours (a local minimum,
   not noise), and whose minimum only one restart reached (``FitOptions.rescue_agreement``), is challenged
   by random-frame restarts. Real objects are no exact SQs: their residuals are always correlated, and the
   agreement of the starts is what tells a well-explored minimum from an isolated one. The rescue's fit is
   taken only if its surface is also closer to the cloud both ways (symmetric Chamfer, :func:`._search.closer`).

With a ``viewpoint`` (the camera centre of a single depth view), the view is completed by its mirror image
through its rim's centre and the SQ's own surface is kept inside the silhouette and behind the measured depth
(:mod:`._carving`); the completed view is then searched as a complete cloud, with the budget of
:class:`~._views.ViewOptions`, and a last polish without the mirrored points wins where the data can tell.
Without one, nothing of this runs.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field, replace
from typing import Literal, get_args

import numpy as np
from numpy.typing import ArrayLike

from ..errors import InputError
from . import _carving, _contain, _implicit, _init, _points, _search, _views
from ._rotation import so3_exp
from ._views import ViewOptions
from .canonical import canonical
from .model import EXPONENT_MAX, EXPONENT_MIN, TAPER_MAX, Superquadric

Subsampling = Literal["auto", "random", "voxel"]
"""How the optimisation budget is picked: ``random`` points, one point per ``voxel`` of an adaptive grid
(even over the surface, whatever the sensor's density), or ``auto``: voxel for a fit with a viewpoint (a depth
view, whose density falls with range and slant), random otherwise."""

FitStatus = Literal["converged", "max_iterations", "degenerate"]
"""``converged``: the optimiser stopped on a small relative cost change; ``max_iterations``: it ran out of
iterations (the SQ is the best found); ``degenerate``: the cloud spans fewer than 3 dimensions (a line or a plane)
and the SQ is a thin plate or needle over it, ``FitOptions.min_scale`` thick."""

MIN_POINTS = _implicit.N_PARAMS
RANK_TOL = 1e-6
"""A principal variance below this fraction of the largest marks the cloud as flat or line-like."""
RADIUS_PERCENTILE = 99.0
"""The cloud's radius, to which the bounds of the scales and the centre are relative, is this percentile of
the points' distances from the centroid (so a few outliers do not widen it)."""


@dataclass(frozen=True)
class FitOptions:
    """Settings of :func:`fit`; the defaults meet the benchmark targets (``benchmarks/superquadric_fit.py``).

    Lengths are relative to the cloud's RMS radius about its centroid.
    """

    max_points: int = 300
    """Points in the optimisation subsample: the fixed point budget of every fit, whatever the cloud's size."""
    subsampling: Subsampling = "auto"
    """How the budget is picked (see :data:`Subsampling`)."""
    partial_exponents: tuple[tuple[float, float], ...] = ((1.0, 1.0), (0.5, 0.5), (1.5, 1.5))
    """Starting exponents for single-view clouds (complete clouds start at (1, 1) only)."""
    polish_points: int = 500
    """Inlier points in the final polishing subsample."""
    max_eval_points: int = 20_000
    """Points on which the residual statistics are computed (all if fewer)."""
    max_iterations: int = 100
    """Iterations of the main solve (all restarts; most are dropped early, see ``give_up_after``)."""
    switch_rounds: int = 3
    """Rounds of switching to near-equivalent forms (a round that brings no gain ends it)."""
    switch_iterations: int = 12
    polish_iterations: int = 50
    ftol: float = 1e-5
    """A restart converges when a step lowers its cost by less than this fraction..."""
    xtol: float = 1e-6
    """... or changes no (normalised) parameter by more than this."""
    give_up_after: int = 6
    """From this iteration on, restarts whose cost exceeds ``give_up_ratio`` times the best are dropped."""
    give_up_ratio: float = 2.0
    switch_give_up: tuple[int, float] = (6, 2.0)
    """``(give_up_after, give_up_ratio)`` for switching candidates, which may need longer to catch up."""
    contain: bool = False
    """Hold the fit of a cloud without a viewpoint within the cloud's box (see :mod:`._contain`): for the
    parts of tools, whose fused or single views the radial residual lets a flat-ended SQ overrun (the planner
    fits parts and references so). Off by default: on random SQs (the fit benchmark) it costs about 3 ms a
    fit and fails a few oblique half views of pointed shapes."""
    rescue_restarts: int = 48
    """Random-frame restarts tried, with the first restarts again, when a fit looks like a local minimum
    (0: never)."""
    rescue_give_up: tuple[int, float] = (10, 3.0)
    """``(give_up_after, give_up_ratio)`` of the rescue search, more patient than the first."""
    rescue_agreement: int = 2
    """No rescue when at least this many restarts of the main solve ended within ``agreement_ratio`` of the
    best cost (the minimum is reached from several starts)."""
    agreement_ratio: float = 1.05
    view: ViewOptions = field(default_factory=ViewOptions)
    """Settings of a fit with a viewpoint (its search budget replaces the fields above of the same names)."""
    coarse_points: int = 150
    """Restarts take their first ``coarse_iterations`` on this many of the optimisation points, ..."""
    coarse_iterations: int = 6
    """... which is where most of them are dropped (see ``give_up_after``)."""
    coarse_keep: int = 0
    """At most this many restarts (the lowest costs) go on after the first iterations (0: every one that was
    not dropped)."""
    inlier_sigmas: float = 3.0
    """Polishing keeps points with ``|r| <= inlier_sigmas * 1.4826 * median |r|``."""
    loss_scale_floor: float = 1e-4
    """Smallest Cauchy scale (relative): residuals below it are treated as plain least squares."""
    loss_scale_ceiling: float = 0.2
    """Largest Cauchy scale (relative): residuals beyond it count as outliers from the start."""
    min_scale: float = 1e-3
    """Lower bound of every SQ scale (relative to the RMS radius), the thickness a flat cloud gets."""
    max_scale: float = 1.5
    """Upper bound of every SQ scale of a complete cloud, relative to the cloud's radius (99th percentile of
    the distances from the centroid), which contains the SQ's extent..."""
    partial_max_scale: float = 3.0
    """... and of a single view, which shows only part of it."""
    max_offset: float = 0.5
    """Largest offset of the SQ centre from the centroid (per coordinate, relative to the cloud's radius) for a
    complete cloud..."""
    partial_max_offset: float = 1.5
    """... and for a single view, whose centroid lies towards the camera."""

    def __post_init__(self) -> None:
        for name in ("max_points", "polish_points", "max_eval_points", "max_iterations"):
            if getattr(self, name) < (MIN_POINTS if "points" in name else 1):
                raise InputError(f"FitOptions.{name} is too small: {getattr(self, name)}")
        if self.subsampling not in get_args(Subsampling):
            raise InputError(
                f"FitOptions.subsampling must be one of {', '.join(get_args(Subsampling))}, got "
                f"{self.subsampling!r}"
            )
        if not isinstance(self.view, ViewOptions):
            raise InputError(f"FitOptions.view must be a ViewOptions, got {type(self.view).__name__}")
        if not 0.0 < self.min_scale < min(self.max_scale, self.partial_max_scale):
            raise InputError(
                f"FitOptions needs 0 < min_scale < max_scale, partial_max_scale, got {self.min_scale}, "
                f"{self.max_scale}, {self.partial_max_scale}"
            )


@dataclass(frozen=True, eq=False)
class FitResult:
    """Outcome of :func:`fit`.

    Attributes
    ----------
    superquadric : Superquadric
        The fitted SQ, world frame, in canonical form (:func:`~.canonical.canonical`).
    status : FitStatus
    residual_mean, residual_p90 : float
        Mean and 90th percentile of |radial distance| [m] of the evaluation points (all finite input points, or
        ``FitOptions.max_eval_points`` of them) to the fitted surface (for a ``degenerate`` fit, of the
        outward radial distance only: points inside the flat patch lie on the thin SQ's faces).
    inlier_fraction : float
        Share of evaluation points within ``FitOptions.inlier_sigmas`` robust sigmas of the surface.
    iterations : int
        Levenberg-Marquardt iterations of the winning restart, polishing included.
    seconds : float
        Wall time of the whole fit [s].
    n_points : int
        Finite input points.
    n_points_used : int
        Points in the optimisation subsample.
    """

    superquadric: Superquadric
    status: FitStatus
    residual_mean: float
    residual_p90: float
    inlier_fraction: float
    iterations: int
    seconds: float
    n_points: int
    n_points_used: int


def fit(
    points: ArrayLike,
    *,
    rng: np.random.Generator | int | None = None,
    options: FitOptions | None = None,
    viewpoint: ArrayLike | None = None,
) -> FitResult:
    """Fit a superquadric to a point cloud.

    Parameters
    ----------
    points : (n, 3) float
        Points [m], any frame; rows with NaN or inf are dropped. Partial (single-view) clouds, noise and a share
        of outliers are expected.
    rng : numpy.random.Generator or int or None
        Randomness of the subsampling and of the rescue restarts; the fit is deterministic for a given cloud and
        seed (default seed 0), and moves with any rigid motion of the cloud.
    options : FitOptions or None
    viewpoint : (3,) float or None
        Camera centre [m] of a single depth view, in the frame of ``points`` (for a raw depth scan in the
        camera frame, the origin). The hidden side is then closed by symmetry and the SQ kept out of the
        free space the camera saw through (see the module notes and :class:`~._views.ViewOptions`).

    Returns
    -------
    FitResult

    Raises
    ------
    InputError
        Not an (n, 3) array, or fewer than 13 distinct finite points; a viewpoint that is not 3 finite
        numbers or lies inside the cloud's bounding box.
    """
    start = time.perf_counter()
    options = options or FitOptions()
    rng = np.random.default_rng(0 if rng is None else rng)
    cloud = _points.clean(points)
    view = None if viewpoint is None else _views.checked_viewpoint(viewpoint, cloud)
    if view is not None:
        options = replace(options, **options.view.search())
    evaluation = _points.subsample(cloud, options.max_eval_points, rng)
    voxel = options.subsampling == "voxel" or (options.subsampling == "auto" and view is not None)
    optimisation = _points.optimisation_set(evaluation, options.max_points, rng, voxel=voxel)
    centroid = optimisation.mean(axis=0)
    size = float(np.sqrt(((optimisation - centroid) ** 2).sum(axis=1).mean()))
    normalised = (optimisation - centroid) / size
    variances, axes = np.linalg.eigh(normalised.T @ normalised)
    thin_axes = int(np.count_nonzero(variances < RANK_TOL * variances[2]))
    radius = float(np.percentile(np.linalg.norm(normalised, axis=1), RADIUS_PERCENTILE))
    partial, neighbours, toward_camera, rim, carving, mean_normal = False, None, None, None, None, None
    start_cloud = normalised
    targets = _search.Targets(normalised)
    if thin_axes:
        # A plane or a line: fit in its principal frame (largest variance first); see _init.degenerate_problem.
        basis = axes[:, ::-1] * [1.0, 1.0, np.linalg.det(axes[:, ::-1])]
        theta0, frames, normalised, box = _init.degenerate_problem(
            normalised @ basis,
            thin_axes=thin_axes,
            min_scale=options.min_scale,
            bounds=_search.bounds(options, radius=radius, partial=False),
        )
        targets = _search.Targets(normalised)
    else:
        basis = np.eye(3)
        if view is not None:
            camera = (view - centroid) / size
            toward_camera = camera / np.linalg.norm(camera)
            outline = (_points.subsample(evaluation, options.view.silhouette_points, rng) - centroid) / size
            carving = _carving.view_carving(outline, camera, margin=options.view.carving_margin)
            surface = normalised
            rim = _carving.rim_centre(outline, camera) if options.view.mirror else None
            weights = None
            if rim is not None:
                surface, weights = _views.with_mirror(normalised, rim, carving, options.view.mirror_weight)
                order = rng.permutation(len(surface))
                surface, weights = surface[order], weights[order]
            targets = _search.Targets(surface, carving if options.view.carving else None, weights)
        # A view completed by its mirror image is fitted as a complete cloud would be (its starts and bounds).
        start_cloud = targets.surface if rim is not None else normalised
        if rim is not None:
            radius = float(np.percentile(np.linalg.norm(start_cloud, axis=1), RADIUS_PERCENTILE))
        theta0, frames, partial, neighbours, mean_normal = _init.initial_guesses(
            start_cloud,
            min_scale=options.min_scale,
            max_scale=options.partial_max_scale * radius,
            partial_exponents=options.partial_exponents,
            toward_camera=None if rim is not None else toward_camera,
        )
        box = _search.bounds(options, radius=radius, partial=partial)
    solved, kept = _search.solve(
        frames,
        targets,
        theta0,
        box,
        options,
        max_iterations=options.max_iterations,
        scale_ceiling=options.loss_scale_ceiling,
        coarse=partial or view is not None,
    )
    best = int(np.argmin(solved.cost))
    theta, frame, scale = solved.theta[best], frames[kept[best]], solved.loss_scale
    iterations, converged = int(solved.iterations[best]), bool(solved.converged[best])

    if not thin_axes:
        theta, frame, scale, its, switched = _search.switch(
            theta, frame, scale, targets, box, options, partial=partial
        )
        iterations, converged = iterations + its, converged if switched is None else switched
        if (
            options.rescue_restarts
            # with a viewpoint, restarts that agree are trusted (rescue 85% of real single views' fit time and
            # did not improve them); without one, every suspicious fit is challenged as before, so the
            # simulated scenes' fused clouds fit as they did
            and (
                view is None or _search.agreement(solved, options.agreement_ratio) < options.rescue_agreement
            )
            and _search.suspicious(theta, frame, start_cloud, neighbours)
        ):
            rescued = _search.rescue(
                theta, frame, (theta0, frames), targets, box, options, rng, toward_camera=toward_camera
            )
            if rescued is not None:
                challenger = _search.switch(*rescued, targets, box, options, partial=partial)
                iterations += challenger[3]
                # robust costs let a blob through part of the cloud win: it must also be closer, both ways
                sq_of = lambda t, f: _to_superquadric(t, basis @ f, centroid, size, basis)  # noqa: E731
                if _search.closer(challenger[:2], (theta, frame), evaluation, sq_of):
                    theta, frame, scale = challenger[:3]

    # Polish on the inliers of a fresh subsample, by plain least squares.
    eval_t = (((evaluation - centroid) / size) @ basis).T
    r_eval, _ = _implicit.radial_residual(theta[None], frame[None], eval_t, jacobian=False)
    inliers = _search.inliers(r_eval[0], options)
    polish_set = _points.subsample(eval_t.T[inliers], options.polish_points, rng)
    rounds = options.view.polish_rounds if rim is not None else 1
    if len(polish_set) >= MIN_POINTS and options.polish_iterations > 0 and not thin_axes:
        for _ in range(rounds):
            surface, weights = polish_set, None
            if rim is not None:
                # The hidden side again, now mirrored through the fitted centre: the rim only estimates it.
                centre = theta[_implicit.SLICE_TRANSLATION]
                surface, weights = _views.with_mirror(polish_set, centre, carving, options.view.mirror_weight)
            polished, _ = _search.solve(
                frame[None],
                _search.Targets(surface, targets.carving, weights),
                theta[None],
                box,
                options,
                max_iterations=options.polish_iterations,
                robust=False,
            )
            theta = polished.theta[0]
            iterations += int(polished.iterations[0])
            converged = bool(polished.converged[0])
        r_eval, _ = _implicit.radial_residual(theta[None], frame[None], eval_t, jacobian=False)
        inliers = _search.inliers(r_eval[0], options)
        if rim is not None and options.view.release_ratio > 0.0:
            theta, r_eval, inliers, its = _views.release(
                theta, frame, r_eval[0], polish_set, eval_t, targets, box, options
            )
            iterations += its

    if options.contain and view is None and not thin_axes:
        hidden = -mean_normal if partial else None
        theta, frame = _contain.contained(
            theta,
            frame,
            normalised,
            neighbours,
            hidden,
            targets,
            options,
            sq_of=lambda t, f: _to_superquadric(t, f, np.zeros(3), 1.0, basis),
        )
        r_eval, _ = _implicit.radial_residual(theta[None], frame[None], eval_t, jacobian=False)
        inliers = _search.inliers(r_eval[0], options)

    # Points inside a flat patch or on a line are within a1..a3 ~ 0 of the thin SQ's faces, not at their
    # (in-plane) radial distance from its rim.
    distances = (np.maximum(r_eval[0], 0.0) if thin_axes else np.abs(r_eval[0])) * size
    status: FitStatus = "degenerate" if thin_axes else ("converged" if converged else "max_iterations")
    return FitResult(
        superquadric=_to_superquadric(theta, basis @ frame, centroid, size, basis),
        status=status,
        residual_mean=float(distances.mean()),
        residual_p90=float(np.percentile(distances, 90.0)),
        inlier_fraction=float(inliers.mean()),
        iterations=iterations,
        seconds=time.perf_counter() - start,
        n_points=len(cloud),
        n_points_used=len(optimisation),
    )


def _to_superquadric(
    theta: np.ndarray, frame: np.ndarray, centroid: np.ndarray, size: float, basis: np.ndarray
) -> Superquadric:
    """The SQ of normalised parameters (translation in the ``basis`` frame), in world units, canonical form."""
    return canonical(
        Superquadric(
            scales=np.exp(theta[_implicit.SLICE_LOG_SCALES]) * size,
            exponents=np.clip(theta[_implicit.SLICE_EXPONENTS], EXPONENT_MIN, EXPONENT_MAX),
            rotation=frame @ so3_exp(theta[_implicit.SLICE_ROTVEC]),
            translation=centroid + size * (basis @ theta[_implicit.SLICE_TRANSLATION]),
            taper=np.clip(theta[_implicit.SLICE_TAPER], -TAPER_MAX, TAPER_MAX),
        )
    )
