"""Fitting a 13-parameter superquadric to an (n, 3) point cloud (paper section V.A).

1. Clean: drop non-finite rows; refuse fewer than 13 distinct points (one per parameter).
2. Subsample: the optimisation runs on ``FitOptions.max_points`` distinct random points (``rng``), the
   statistics on up to ``FitOptions.max_eval_points``; a huge cloud costs little more than a small one.
3. Normalise: centre on the centroid and divide by the RMS radius, so tolerances and bounds are unit-free.
4. Restarts (:mod:`._init`): the principal axes of the points and of the estimated normals, each axis in turn
   as the SQ z axis (the taper and e1 act along z); single-view clouds, recognised by their normals, also
   start behind the visible surface and with several exponents.
5. Solve all restarts side by side by bounded Levenberg-Marquardt (:mod:`._lm`) with the analytic Jacobian of
   the radial residual (:mod:`._implicit`), under a Cauchy loss whose scale follows the residuals' MAD (robust
   to outliers); restarts that fall far behind the best are dropped.
6. Switching: re-start the best fit from its near-equivalent forms (other axis as z, the 45-degree form) and
   keep a clearly better one (after Liu et al., CVPR 2022).
7. Polish on the inliers (``|r| <= FitOptions.inlier_sigmas`` robust sigmas) of a fresh subsample by plain
   least squares, which removes the small bias the robust loss leaves.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike
from scipy.spatial import cKDTree

from ..errors import InputError
from . import _implicit, _init, _lm
from ._rotation import so3_exp
from .canonical import canonical
from .model import EXPONENT_MAX, EXPONENT_MIN, TAPER_MAX, Superquadric

FitStatus = Literal["converged", "max_iterations", "degenerate"]
"""``converged``: the optimiser stopped on a small relative cost change; ``max_iterations``: it ran out of
iterations (the SQ is the best found); ``degenerate``: the cloud spans fewer than 3 dimensions (a line or a plane)
and the SQ is a thin fit of it, at least ``FitOptions.min_scale`` thick."""

MIN_POINTS = _implicit.N_PARAMS
RANK_TOL = 1e-6
"""A principal variance below this fraction of the largest marks the cloud as flat or line-like."""
RESCUE_MIN_RESIDUAL = 1e-6
"""Median |radial residual| (relative) above which a fit is checked for being a local minimum."""
RESCUE_CORRELATION = 0.1
"""Neighbour correlation of the residuals above which a fit counts as a local minimum (measured: at most 0.05
for good fits of clouds with 1% noise; 0.15-0.63 for local minima on clean single views)."""
SWITCH_GAIN = 0.999
"""A switched fit replaces the current one when its cost is below this fraction of the current cost."""


@dataclass(frozen=True)
class FitOptions:
    """Settings of :func:`fit`; the defaults meet the benchmark targets (``benchmarks/superquadric_fit.py``).

    Lengths are relative to the cloud's RMS radius about its centroid.
    """

    max_points: int = 300
    """Points in the optimisation subsample."""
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
    give_up_early: tuple[int, float] = (0, np.inf)
    shared_scale: bool = True
    switch_give_up: tuple[int, float] = (6, 2.0)
    """``(give_up_after, give_up_ratio)`` for switching candidates, which may need longer to catch up."""
    rescue_restarts: int = 32
    """Random-frame restarts tried when a fit looks like a local minimum (0: never)."""
    coarse_points: int = 150
    """Restarts take their first ``coarse_iterations`` on this many of the optimisation points, ..."""
    coarse_iterations: int = 6
    """... which is where most of them are dropped (see ``give_up_after``)."""
    inlier_sigmas: float = 3.0
    """Polishing keeps points with ``|r| <= inlier_sigmas * 1.4826 * median |r|``."""
    loss_scale_floor: float = 1e-4
    """Smallest Cauchy scale (relative): residuals below it are treated as plain least squares."""
    loss_scale_ceiling: float = 0.2
    """Largest Cauchy scale (relative): residuals beyond it count as outliers from the start."""
    min_scale: float = 1e-3
    """Lower bound of every SQ scale (relative), the thickness a flat cloud gets."""
    max_scale: float = 10.0
    """Upper bound of every SQ scale (relative)."""
    max_offset: float = 3.0
    """Largest distance of the SQ centre from the centroid (relative)."""

    def __post_init__(self) -> None:
        for name in ("max_points", "polish_points", "max_eval_points", "max_iterations"):
            if getattr(self, name) < (MIN_POINTS if "points" in name else 1):
                raise InputError(f"FitOptions.{name} is too small: {getattr(self, name)}")
        if not 0.0 < self.min_scale < self.max_scale:
            raise InputError(
                f"FitOptions needs 0 < min_scale < max_scale, got {self.min_scale}, {self.max_scale}"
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


def _clean(points: ArrayLike) -> np.ndarray:
    try:
        cloud = np.asarray(points, dtype=np.float64)
    except (TypeError, ValueError) as error:
        raise InputError(f"points must be an (n, 3) array of numbers: {error}") from error
    if cloud.ndim != 2 or cloud.shape[1] != 3:
        raise InputError(f"points must be an (n, 3) array, got shape {cloud.shape}")
    finite = np.isfinite(cloud).all(axis=1)
    if not finite.all():
        cloud = cloud[finite]
    if len(cloud) < MIN_POINTS:
        raise InputError(
            f"a superquadric fit needs at least {MIN_POINTS} finite points (one per parameter), "
            f"got {len(cloud)} of {len(finite)}"
        )
    return cloud


def _subsample(cloud: np.ndarray, k: int, rng: np.random.Generator) -> np.ndarray:
    """At most ``k`` points of ``cloud``, in random order (so that any prefix is a random subset too)."""
    if len(cloud) <= k:
        return cloud[rng.permutation(len(cloud))]
    return cloud[rng.choice(len(cloud), size=k, replace=False)]


def _bounds(options: FitOptions) -> tuple[np.ndarray, np.ndarray]:
    lower = np.empty(_implicit.N_PARAMS)
    upper = np.empty(_implicit.N_PARAMS)
    lower[_implicit.SLICE_LOG_SCALES] = np.log(options.min_scale)
    upper[_implicit.SLICE_LOG_SCALES] = np.log(options.max_scale)
    lower[_implicit.SLICE_EXPONENTS], upper[_implicit.SLICE_EXPONENTS] = EXPONENT_MIN, EXPONENT_MAX
    lower[_implicit.SLICE_ROTVEC], upper[_implicit.SLICE_ROTVEC] = -np.inf, np.inf
    lower[_implicit.SLICE_TAPER], upper[_implicit.SLICE_TAPER] = -TAPER_MAX, TAPER_MAX
    lower[_implicit.SLICE_TRANSLATION], upper[_implicit.SLICE_TRANSLATION] = (
        -options.max_offset,
        options.max_offset,
    )
    return lower, upper


def _solve(
    frames: np.ndarray,
    points: np.ndarray,
    theta: np.ndarray,
    bounds: tuple[np.ndarray, np.ndarray],
    options: FitOptions,
    *,
    max_iterations: int,
    scale_ceiling: float = np.inf,
    robust: bool = True,
    coarse: bool = False,
    give_up: tuple[int, float] | None = None,
) -> tuple[_lm.LMResult, np.ndarray]:
    """Batched LM on ``points``; with ``coarse``, the first ``FitOptions.coarse_iterations`` on a prefix of
    ``FitOptions.coarse_points`` of them (the points are in random order), where most restarts are decided.

    Returns the result for the restarts that reached the full solve, and their indices in ``theta``."""
    give_up_after, give_up_ratio = give_up or (options.give_up_after, options.give_up_ratio)
    settings = dict(
        robust=robust,
        scale_floor=options.loss_scale_floor,
        ftol=options.ftol,
        xtol=options.xtol,
        give_up_ratio=give_up_ratio,
        give_up_early=options.give_up_early,
        shared_scale=options.shared_scale,
    )
    kept = np.arange(len(theta))
    if coarse and len(theta) > 1 and options.coarse_iterations > 0 and len(points) > options.coarse_points:
        first = _lm.solve(
            _residual_fn(frames, points[: options.coarse_points]),
            theta,
            *bounds,
            max_iterations=options.coarse_iterations,
            scale_ceiling=scale_ceiling,
            give_up_after=give_up_after,
            **settings,
        )
        kept = np.flatnonzero(~first.dropped)
        theta, frames = first.theta[kept], frames[kept]
        scale_ceiling = min(scale_ceiling, 2.0 * first.loss_scale) if robust else scale_ceiling
        give_up_after = max(give_up_after - options.coarse_iterations, 0)
        max_iterations = max(max_iterations - options.coarse_iterations, 1)
    return _lm.solve(
        _residual_fn(frames, points),
        theta,
        *bounds,
        max_iterations=max_iterations,
        scale_ceiling=scale_ceiling,
        give_up_after=give_up_after,
        **settings,
    ), kept


def _residual_fn(frames: np.ndarray, points: np.ndarray) -> _lm.ResidualFn:
    points_t = np.ascontiguousarray(points.T)

    def fun(theta: np.ndarray, jacobian: bool) -> tuple[np.ndarray, np.ndarray | None]:
        return _implicit.radial_residual(theta, frames, points_t, jacobian=jacobian)

    return fun


def _distinct(points: np.ndarray) -> np.ndarray:
    """The distinct rows of (n, 3) points, in their original order (so the fit turns with the cloud)."""
    _, first = np.unique(points, axis=0, return_index=True)
    return points[np.sort(first)]


def _optimisation_set(evaluation: np.ndarray, options: FitOptions, rng: np.random.Generator) -> np.ndarray:
    """Distinct points for the optimisation; refuses clouds with fewer than 13 distinct points."""
    chosen = _distinct(_subsample(evaluation, options.max_points, rng))
    if len(chosen) >= MIN_POINTS:
        return chosen
    distinct = _distinct(evaluation)
    if len(distinct) < MIN_POINTS:
        raise InputError(
            f"a superquadric fit needs at least {MIN_POINTS} distinct points, got {len(distinct)} distinct "
            f"among {len(evaluation)}"
        )
    return _subsample(distinct, options.max_points, rng)


def fit(
    points: ArrayLike, *, rng: np.random.Generator | int | None = None, options: FitOptions | None = None
) -> FitResult:
    """Fit a superquadric to a point cloud.

    Parameters
    ----------
    points : (n, 3) float
        Points [m], any frame; rows with NaN or inf are dropped. Partial (single-view) clouds, noise and a share
        of outliers are expected.
    rng : numpy.random.Generator or int or None
        Randomness of the subsampling; the fit is deterministic for a given cloud and seed (default seed 0).
    options : FitOptions or None

    Returns
    -------
    FitResult

    Raises
    ------
    InputError
        Not an (n, 3) array, or fewer than 13 distinct finite points.
    """
    start = time.perf_counter()
    options = options or FitOptions()
    rng = np.random.default_rng(0 if rng is None else rng)
    cloud = _clean(points)
    evaluation = _subsample(cloud, options.max_eval_points, rng)
    optimisation = _optimisation_set(evaluation, options, rng)
    centroid = optimisation.mean(axis=0)
    size = float(np.sqrt(((optimisation - centroid) ** 2).sum(axis=1).mean()))
    if not size > 0.0:  # unreachable with 13 distinct points, kept for float underflow
        raise InputError(f"points are too close together to fit (RMS radius {size:g} m)")
    normalised = (optimisation - centroid) / size
    variances, axes = np.linalg.eigh(normalised.T @ normalised)
    thin_axes = int(np.count_nonzero(variances < RANK_TOL * variances[2]))
    lower, upper = _bounds(options)
    partial = False
    if thin_axes:
        # A plane or a line: fit in its principal frame (largest variance first), see _init.degenerate_guesses.
        basis = axes[:, ::-1] * [1.0, 1.0, np.linalg.det(axes[:, ::-1])]
        normalised = normalised @ basis
        theta0, frames, normalised, (lower, upper) = _init.degenerate_problem(
            normalised, thin_axes=thin_axes, min_scale=options.min_scale, bounds=(lower, upper)
        )
    else:
        basis = np.eye(3)
        theta0, frames, partial = _init.initial_guesses(
            normalised,
            min_scale=options.min_scale,
            max_scale=options.max_scale,
            partial_exponents=options.partial_exponents,
        )
    solved, kept = _solve(
        frames,
        normalised,
        theta0,
        (lower, upper),
        options,
        max_iterations=options.max_iterations,
        scale_ceiling=options.loss_scale_ceiling,
        coarse=partial,
    )
    frames = frames[kept]
    best = int(np.argmin(solved.cost))
    theta, frame, scale = solved.theta[best], frames[best], solved.loss_scale
    iterations, converged = int(solved.iterations[best]), bool(solved.converged[best])

    if not thin_axes:
        theta, frame, scale, its, converged = _switch(theta, frame, scale, normalised, partial, (lower, upper), options)
        iterations += its
        if options.rescue_restarts and _suspicious(theta, frame, normalised):
            rescued = _rescue(theta, frame, scale, normalised, (lower, upper), options, rng)
            if rescued is not None:
                theta, frame, scale = rescued
                theta, frame, scale, its, converged = _switch(
                    theta, frame, scale, normalised, partial, (lower, upper), options
                )
                iterations += its

    # Polish on the inliers of a fresh subsample, by plain least squares.
    eval_t = (((evaluation - centroid) / size) @ basis).T
    r_eval, _ = _implicit.radial_residual(theta[None], frame[None], eval_t, jacobian=False)
    inliers = _inliers(r_eval[0], options)
    polish_set = _subsample(eval_t.T[inliers], options.polish_points, rng)
    if len(polish_set) >= MIN_POINTS and options.polish_iterations > 0 and not thin_axes:
        polished, _ = _solve(
            frame[None],
            polish_set,
            theta[None],
            (lower, upper),
            options,
            max_iterations=options.polish_iterations,
            robust=False,
        )
        theta = polished.theta[0]
        iterations += int(polished.iterations[0])
        converged = bool(polished.converged[0])
        r_eval, _ = _implicit.radial_residual(theta[None], frame[None], eval_t, jacobian=False)
        inliers = _inliers(r_eval[0], options)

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


def _switch(
    theta: np.ndarray,
    frame: np.ndarray,
    scale: float,
    points: np.ndarray,
    partial: bool,
    bounds: tuple[np.ndarray, np.ndarray],
    options: FitOptions,
) -> tuple[np.ndarray, np.ndarray, float, int, bool]:
    """Switching: restart from the near-equivalent forms of the fit, side by side with the fit itself (which
    makes costs comparable and lets candidates that fall behind it be dropped); keep one that ends clearly
    lower, and repeat. Returns theta, frame, loss scale, iterations of the kept candidates, converged."""
    iterations, converged = 0, True
    for _ in range(options.switch_rounds):
        cand_theta, cand_frames = _init.switch_candidates(theta, frame, partial=partial)
        cand_theta, cand_frames = np.vstack([theta[None], cand_theta]), np.vstack([frame[None], cand_frames])
        switched, kept = _solve(
            cand_frames,
            points,
            cand_theta,
            bounds,
            options,
            max_iterations=options.switch_iterations,
            scale_ceiling=scale,
            coarse=partial,
            give_up=options.switch_give_up,
        )
        k = int(np.argmin(switched.cost))
        if kept[k] == 0 or not switched.cost[k] < SWITCH_GAIN * _cost(theta, frame, points, switched.loss_scale):
            break
        theta, frame, scale = switched.theta[k], cand_frames[kept[k]], switched.loss_scale
        iterations += int(switched.iterations[k])
        converged = bool(switched.converged[k])
    return theta, frame, scale, iterations, converged


def _cost(theta: np.ndarray, frame: np.ndarray, points: np.ndarray, scale: float) -> float:
    r, _ = _implicit.radial_residual(theta[None], frame[None], points.T, jacobian=False)
    return float(_lm.cauchy_cost(r, scale)[0])


def _suspicious(theta: np.ndarray, frame: np.ndarray, points: np.ndarray) -> bool:
    """Whether a fit looks like a local minimum: residuals well above rounding that are correlated between
    neighbouring points (a misfit is; noise and outliers are not)."""
    r, _ = _implicit.radial_residual(theta[None], frame[None], points.T, jacobian=False)
    r = r[0]
    if np.median(np.abs(r)) <= RESCUE_MIN_RESIDUAL:
        return False
    _, index = cKDTree(points).query(points, k=min(9, len(points)))
    correlation = float((r[:, None] * r[index[:, 1:]]).mean() / (r * r).mean())
    return correlation > RESCUE_CORRELATION


def _rescue(
    theta: np.ndarray,
    frame: np.ndarray,
    scale: float,
    points: np.ndarray,
    bounds: tuple[np.ndarray, np.ndarray],
    options: FitOptions,
    rng: np.random.Generator,
) -> tuple[np.ndarray, np.ndarray, float] | None:
    """Random-frame restarts beside a suspicious fit; the best of them if it ends clearly lower, else None."""
    extra, extra_frames = _init.rescue_guesses(
        points, options.rescue_restarts, rng=rng, min_scale=options.min_scale, max_scale=options.max_scale
    )
    cand_theta, cand_frames = np.vstack([theta[None], extra]), np.vstack([frame[None], extra_frames])
    solved, kept = _solve(
        cand_frames,
        points,
        cand_theta,
        bounds,
        options,
        max_iterations=options.max_iterations,
        scale_ceiling=options.loss_scale_ceiling,
        coarse=True,
    )
    k = int(np.argmin(solved.cost))
    if kept[k] == 0 or not solved.cost[k] < SWITCH_GAIN * _cost(theta, frame, points, solved.loss_scale):
        return None
    return solved.theta[k], cand_frames[kept[k]], solved.loss_scale


def _inliers(r: np.ndarray, options: FitOptions) -> np.ndarray:
    sigma = max(_lm.MAD_TO_SIGMA * float(np.median(np.abs(r))), options.loss_scale_floor)
    return np.abs(r) <= options.inlier_sigmas * sigma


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
