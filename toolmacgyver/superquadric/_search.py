"""The search stages of :func:`~.fitting.fit` on a normalised cloud: restarts, switching, rescue, polishing.

All of them run the batched solver :func:`._lm.solve` on the radial residual (:mod:`._implicit`). Costs of the
candidates of one stage are compared under one Cauchy scale; a stage keeps its best candidate only when it ends
clearly below the incumbent (``SWITCH_GAIN``).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from . import _carving, _implicit, _init, _lm
from ._rotation import so3_exp_and_right_jacobian
from .model import EXPONENT_MAX, EXPONENT_MIN, TAPER_MAX

if TYPE_CHECKING:
    from .fitting import FitOptions

RESCUE_MIN_RESIDUAL = 1e-6
"""Median |radial residual| (relative) above which a fit is checked for being a local minimum."""
RESCUE_CORRELATION = 0.1
"""Neighbour correlation of the residuals above which a fit counts as a local minimum (measured: at most 0.05
for good fits of clouds with 1% noise; 0.15-0.63 for local minima on clean single views)."""
SWITCH_GAIN = 0.999
"""A candidate replaces the incumbent when its cost is below this fraction of the incumbent's."""

Bounds = tuple[np.ndarray, np.ndarray]


@dataclass(frozen=True, eq=False)
class Targets:
    """What a fit is fitted to: (n, 3) surface points (in random order) and, for a single view with a known
    viewpoint, the view's carving (:mod:`._carving`): the SQ's own surface must stay where the camera did not
    see free space."""

    surface: np.ndarray
    carving: _carving.ViewCarving | None = None
    weights: np.ndarray | None = None
    """(n,) weights of the surface residuals (None: all 1), e.g. lower for a view's mirrored points."""

    def __len__(self) -> int:
        return len(self.surface)

    def prefix(self, n: int) -> Targets:
        """The first ``n`` surface points (a random subset), for a cheap first screening of the restarts:
        without the carving, which costs more than the few points."""
        return Targets(self.surface[:n], None, None if self.weights is None else self.weights[:n])


def residual(
    theta: np.ndarray, frames: np.ndarray, targets: Targets, *, jacobian: bool
) -> tuple[np.ndarray, np.ndarray | None]:
    """(B, n [+ c]) residuals: radial distances of the surface points, then the carving's (0 where the SQ
    keeps out of the free space), and their Jacobian (B, 13, n [+ c])."""
    r, jac = deferred_residual(theta, frames, targets)
    return r, jac() if jacobian else None


def deferred_residual(
    theta: np.ndarray, frames: np.ndarray, targets: Targets
) -> tuple[np.ndarray, Callable[[], np.ndarray]]:
    """:func:`residual`, with its Jacobian as a callable (evaluated only for a step the solver keeps)."""
    # both terms turn the SQs by the same exp([w]x): with a carving, it is computed once for the two
    rotation = (
        None if targets.carving is None else so3_exp_and_right_jacobian(theta[:, _implicit.SLICE_ROTVEC])
    )
    r, radial_jac = _implicit.deferred_radial_residual(theta, frames, targets.surface.T, rotation=rotation)
    if targets.weights is not None:
        r = r * targets.weights
    if targets.carving is None:
        view_jac = None
    else:
        r_view, view_jac = targets.carving.deferred_residual(theta, frames, rotation=rotation)
        r = np.concatenate([r, r_view], axis=1)

    def jacobian() -> np.ndarray:
        jac = radial_jac()
        if targets.weights is not None:
            jac = jac * targets.weights
        return jac if view_jac is None else np.concatenate([jac, view_jac()], axis=2)

    return r, jacobian


def bounds(options: FitOptions, *, radius: float, partial: bool) -> Bounds:
    """(13,) lower and upper bounds of the normalised parameters, for a cloud of the given (robust) radius.

    The scales and the centre are held near the data: a complete cloud contains its SQ's extent, a single view
    only part of it. Without this, a wrong model (a part that is no SQ) can let the fit drift to a huge SQ whose
    far-away surface passes near the points.
    """
    max_scale = (options.partial_max_scale if partial else options.max_scale) * radius
    max_offset = (options.partial_max_offset if partial else options.max_offset) * radius
    lower = np.empty(_implicit.N_PARAMS)
    upper = np.empty(_implicit.N_PARAMS)
    lower[_implicit.SLICE_LOG_SCALES] = np.log(options.min_scale)
    upper[_implicit.SLICE_LOG_SCALES] = np.log(max(max_scale, 2.0 * options.min_scale))
    lower[_implicit.SLICE_EXPONENTS], upper[_implicit.SLICE_EXPONENTS] = EXPONENT_MIN, EXPONENT_MAX
    lower[_implicit.SLICE_ROTVEC], upper[_implicit.SLICE_ROTVEC] = -np.inf, np.inf
    lower[_implicit.SLICE_TAPER], upper[_implicit.SLICE_TAPER] = -TAPER_MAX, TAPER_MAX
    lower[_implicit.SLICE_TRANSLATION] = -max_offset
    upper[_implicit.SLICE_TRANSLATION] = max_offset
    return lower, upper


def residual_fn(frames: np.ndarray, targets: Targets) -> _lm.ResidualFn:
    """``fun(theta, jacobian)`` of :func:`residual` to SQs in (B, 3, 3) reference frames."""
    targets = Targets(np.ascontiguousarray(targets.surface), targets.carving, targets.weights)

    def fun(theta: np.ndarray, jacobian: bool):
        r, jac = deferred_residual(theta, frames, targets)
        return r, jac if jacobian else None

    return fun


def solve(
    frames: np.ndarray,
    points: Targets,
    theta: np.ndarray,
    box: Bounds,
    options: FitOptions,
    *,
    max_iterations: int,
    scale_ceiling: float = np.inf,
    robust: bool = True,
    coarse: bool = False,
    give_up: tuple[int, float] | None = None,
) -> tuple[_lm.LMResult, np.ndarray]:
    """Batched LM of restarts ``theta`` (B, 13) in ``frames`` on (n, 3) ``points`` (in random order).

    With ``coarse``, the first ``options.coarse_iterations`` run on the first ``options.coarse_points`` points,
    which is where most restarts are dropped. Returns the result for the restarts that reached the full solve
    and their indices in ``theta``.
    """
    give_up_after, give_up_ratio = give_up or (options.give_up_after, options.give_up_ratio)
    settings = dict(
        robust=robust,
        scale_floor=options.loss_scale_floor,
        ftol=options.ftol,
        xtol=options.xtol,
        give_up_ratio=give_up_ratio,
    )
    kept = np.arange(len(theta))
    if coarse and len(theta) > 1 and options.coarse_iterations > 0 and len(points) > options.coarse_points:
        coarse_points = points.prefix(options.coarse_points)
        first = _lm.solve(
            residual_fn(frames, coarse_points),
            theta,
            *box,
            max_iterations=options.coarse_iterations,
            scale_ceiling=scale_ceiling,
            give_up_after=give_up_after,
            scale_columns=len(coarse_points),
            **settings,
        )
        kept = np.flatnonzero(~first.dropped)
        if options.coarse_keep:  # only the best few go on (a cheap screening of the restarts)
            kept = kept[np.argsort(first.cost[kept], kind="stable")[: options.coarse_keep]]
        theta, frames = first.theta[kept], frames[kept]
        if robust:
            scale_ceiling = min(scale_ceiling, 2.0 * first.loss_scale)
        give_up_after = max(give_up_after - options.coarse_iterations, 0)
        max_iterations = max(max_iterations - options.coarse_iterations, 1)
    result = _lm.solve(
        residual_fn(frames, points),
        theta,
        *box,
        max_iterations=max_iterations,
        scale_ceiling=scale_ceiling,
        give_up_after=give_up_after,
        scale_columns=len(points),
        **settings,
    )
    return result, kept


def cost(theta: np.ndarray, frame: np.ndarray, points: Targets, scale: float) -> float:
    """Cauchy cost of one (13,) fit in its (3, 3) frame on the targets."""
    r, _ = residual(theta[None], frame[None], points, jacobian=False)
    return float(_lm.cauchy_cost(r, scale)[0])


def _challenge(
    theta: np.ndarray,
    frame: np.ndarray,
    candidates: tuple[np.ndarray, np.ndarray],
    points: Targets,
    box: Bounds,
    options: FitOptions,
    **solve_args,
) -> tuple[np.ndarray, np.ndarray, float, _lm.LMResult, int] | None:
    """Solve candidates side by side with the incumbent (row 0); the winner if it ends clearly lower."""
    cand_theta = np.vstack([theta[None], candidates[0]])
    cand_frames = np.vstack([frame[None], candidates[1]])
    result, kept = solve(cand_frames, points, cand_theta, box, options, **solve_args)
    k = int(np.argmin(result.cost))
    if kept[k] == 0 or not result.cost[k] < SWITCH_GAIN * cost(theta, frame, points, result.loss_scale):
        return None
    return result.theta[k], cand_frames[kept[k]], result.loss_scale, result, k


def switch(
    theta: np.ndarray,
    frame: np.ndarray,
    scale: float,
    points: Targets,
    box: Bounds,
    options: FitOptions,
    *,
    partial: bool,
) -> tuple[np.ndarray, np.ndarray, float, int, bool | None]:
    """Switching (after Liu et al., CVPR 2022): re-start the fit from its near-equivalent forms
    (:func:`._init.switch_candidates`), keep one that ends clearly lower, and repeat.

    Returns theta, frame, loss scale, iterations of the kept candidates, and whether the last kept candidate
    converged (None if none was kept).
    """
    iterations, converged = 0, None
    for _ in range(options.switch_rounds):
        won = _challenge(
            theta,
            frame,
            _init.switch_candidates(theta, frame, partial=partial),
            points,
            box,
            options,
            max_iterations=options.switch_iterations,
            scale_ceiling=scale,
            coarse=partial,
            give_up=options.switch_give_up,
        )
        if won is None:
            break
        theta, frame, scale, result, k = won
        iterations += int(result.iterations[k])
        converged = bool(result.converged[k])
    return theta, frame, scale, iterations, converged


def suspicious(theta: np.ndarray, frame: np.ndarray, points: np.ndarray, neighbours: np.ndarray) -> bool:
    """Whether a fit looks like a local minimum: residuals well above rounding that are correlated between
    neighbouring points ((n, k) indices, each point first); a misfit's are, noise's and outliers' are not."""
    r, _ = _implicit.radial_residual(theta[None], frame[None], points.T, jacobian=False)
    r = r[0]
    if np.median(np.abs(r)) <= RESCUE_MIN_RESIDUAL:
        return False
    return float((r[:, None] * r[neighbours[:, 1:]]).mean() / (r * r).mean()) > RESCUE_CORRELATION


def rescue(
    theta: np.ndarray,
    frame: np.ndarray,
    starts: tuple[np.ndarray, np.ndarray],
    points: Targets,
    box: Bounds,
    options: FitOptions,
    rng: np.random.Generator,
    toward_camera: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray, float] | None:
    """A second, more patient search beside a suspicious fit: the first restarts ``starts`` again and random
    frames (:func:`._init.rescue_guesses`), dropped only after ``options.rescue_give_up``. The best of them if
    it ends clearly lower, else None."""
    extra = _init.rescue_guesses(
        points.surface,
        options.rescue_restarts,
        rng=rng,
        min_scale=options.min_scale,
        max_scale=float(np.exp(box[1][_implicit.SLICE_LOG_SCALES].min())),
        toward_camera=toward_camera,
    )
    won = _challenge(
        theta,
        frame,
        (np.vstack([starts[0], extra[0]]), np.vstack([starts[1], extra[1]])),
        points,
        box,
        options,
        max_iterations=options.max_iterations,
        scale_ceiling=options.loss_scale_ceiling,
        coarse=True,
        give_up=options.rescue_give_up,
    )
    return None if won is None else won[:3]


def agreement(result: _lm.LMResult, ratio: float) -> int:
    """How many restarts that were not dropped ended within ``ratio`` times the best cost: a minimum that
    several starts reach is not the isolated local minimum the rescue search is for."""
    kept = ~result.dropped
    return int(np.count_nonzero(kept & (result.cost <= ratio * result.cost[kept].min())))


def inliers(r: np.ndarray, options: FitOptions) -> np.ndarray:
    """(n,) bool: residuals within ``options.inlier_sigmas`` robust sigmas (at least the loss floor)."""
    sigma = max(_lm.MAD_TO_SIGMA * float(np.median(np.abs(r))), options.loss_scale_floor)
    return np.abs(r) <= options.inlier_sigmas * sigma


#: Points of the cloud and of each SQ's surface on which :func:`closer` compares two fits.
CHALLENGE_POINTS = 1000


def closer(challenger, incumbent, cloud: np.ndarray, sq_of) -> bool:
    """Whether the fit ``challenger`` ``(theta, frame)`` (normalised, as the search keeps it) lies closer to
    ``cloud`` (n, 3) [m] than ``incumbent``, by the symmetric Chamfer distance between the cloud and each SQ's
    surface (``sq_of(theta, frame)``: the fit's Superquadric in the cloud's frame): points far from the SQ and
    surface far from the points both count. Its samples have their own seed, so the fit's random stream (and
    every later draw of it) is the same whichever fit wins."""
    from . import _points
    from .metrics import chamfer_distance

    points = _points.subsample(cloud, CHALLENGE_POINTS, np.random.default_rng(0))
    distance = [
        chamfer_distance(sq_of(t, f).sample(CHALLENGE_POINTS, rng=0), points)
        for t, f in (challenger, incumbent)
    ]
    return distance[0] < distance[1]
