"""A batched, bounded Levenberg-Marquardt solver with an adaptive Cauchy loss (IRLS).

Several restarts are solved side by side as one (B, n) problem, so numpy's per-call overhead is paid once per
iteration rather than once per restart. Bounds are handled by an active set (a parameter at a bound whose
gradient points outwards is frozen for the step) plus clipping of the step. All restarts share one Cauchy scale,
so their costs can be compared at any time, and restarts that fall far behind the best are dropped.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

ResidualFn = Callable[[np.ndarray, bool], tuple[np.ndarray, "np.ndarray | Callable[[], np.ndarray] | None"]]
"""``fun(theta, jacobian) -> (r, J)``; J may be deferred (a callable that returns it), so that a rejected
step costs only the residuals."""

MAD_TO_SIGMA = 1.4826
CAUCHY_TUNING = 2.385
"""Cauchy scale in units of the robust residual sigma (95% efficiency under Gaussian noise)."""
LAMBDA_INITIAL = 1e-3
LAMBDA_MIN = 1e-9
LAMBDA_MAX = 1e8
LAMBDA_DOWN = 0.2
LAMBDA_UP = 5.0


@dataclass(frozen=True)
class LMResult:
    theta: np.ndarray
    """(B, p) solutions."""
    cost: np.ndarray
    """(B,) cost at the solution under the final loss (comparable across restarts)."""
    loss_scale: float
    """Final Cauchy scale [residual units] (inf for plain least squares)."""
    iterations: np.ndarray
    """(B,) iterations each restart ran."""
    converged: np.ndarray
    """(B,) bool: stopped on a small cost change or step."""
    dropped: np.ndarray
    """(B,) bool: abandoned because its cost fell far behind the best."""


def cauchy_cost(r: np.ndarray, scale: float) -> np.ndarray:
    """(B,) sum of ``c^2/2 log(1 + r^2 / c^2)`` over the last axis of (B, n) residuals; ``r^2 / 2`` if c = inf."""
    if not np.isfinite(scale):
        return 0.5 * (r * r).sum(axis=1)
    c2 = scale * scale
    return 0.5 * c2 * np.log1p(r * r / c2).sum(axis=1)


def robust_scale(r: np.ndarray, columns: int | None = None) -> np.ndarray:
    """(B,) Cauchy scale ``CAUCHY_TUNING * 1.4826 * median |r|`` of (B, n) residuals (of their first
    ``columns`` only, if given: the carving residuals of a single view are mostly 0 and would shrink it)."""
    if columns is not None:
        r = r[:, :columns]
    k = r.shape[1] // 2  # the upper median; np.median's wrappers cost more than the partition itself
    return CAUCHY_TUNING * MAD_TO_SIGMA * np.partition(np.abs(r), k, axis=1)[:, k]


def solve(
    fun: ResidualFn,
    theta0: np.ndarray,
    lower: np.ndarray,
    upper: np.ndarray,
    *,
    max_iterations: int,
    robust: bool = True,
    scale_floor: float = 0.0,
    scale_ceiling: float = np.inf,
    ftol: float = 1e-7,
    xtol: float = 1e-6,
    give_up_after: int = 0,
    give_up_ratio: float = np.inf,
    scale_columns: int | None = None,
) -> LMResult:
    """Minimise the (Cauchy) cost of ``fun(theta)`` from B starting points at once.

    Parameters
    ----------
    fun : callable
        ``fun(theta (B, p), jacobian: bool) -> (r (B, n), J (B, p, n) or None)``; J is parameter-major, and
        may be given as a callable that returns it (evaluated only for an accepted step).
    theta0 : (B, p) float
        Starting points (clipped into the bounds).
    lower, upper : (p,) float
        Bounds; a parameter with equal bounds is held.
    max_iterations : int
    robust : bool
        Cauchy loss (True) or plain least squares.
    scale_floor, scale_ceiling : float
        Range of the shared Cauchy scale. The scale follows the smallest robust residual scale of the restarts
        and never grows, so a restart that drifts away cannot widen the loss until it fits everything loosely.
    ftol, xtol : float
        A restart converges when an accepted step lowers its cost by less than ``ftol`` times the cost, or
        changes no parameter by more than ``xtol``.
    give_up_after, give_up_ratio : int, float
        From iteration ``give_up_after`` on, a restart whose cost exceeds ``give_up_ratio`` times the best one
        is dropped.
    scale_columns : int or None
        The Cauchy scale follows the first ``scale_columns`` residuals only (all if None).
    """
    theta = np.clip(theta0, lower, upper)
    batch, n_params = theta.shape
    if not np.any(lower < upper):  # nothing is free
        r, _ = fun(theta, False)
        none = np.zeros(batch, dtype=bool)
        return LMResult(theta, cauchy_cost(r, np.inf), np.inf, np.zeros(batch, dtype=int), ~none, none)
    r, jac = fun(theta, True)
    jac = _evaluated(jac)
    scale = (
        float(np.clip(robust_scale(r, scale_columns).min(), scale_floor, scale_ceiling)) if robust else np.inf
    )
    cost = cauchy_cost(r, scale)
    lam = np.full(batch, LAMBDA_INITIAL)
    active = np.ones(batch, dtype=bool)
    converged = np.zeros(batch, dtype=bool)
    dropped = np.zeros(batch, dtype=bool)
    iterations = np.zeros(batch, dtype=int)
    eye = np.eye(n_params)
    stale = True  # the normal equations must be formed again (the fits or the loss scale changed)
    for iteration in range(max_iterations):
        if stale:
            weights = 1.0 / (1.0 + (r / scale) ** 2) if robust else np.ones_like(r)
            jw = jac * weights[:, None, :]
            hess = jw @ np.swapaxes(jac, 1, 2)
            grad = (jw @ r[..., None])[..., 0]
            # Active set: a parameter at a bound whose descent direction leaves the box is frozen for the step.
            keep = ~(((theta <= lower) & (grad > 0)) | ((theta >= upper) & (grad < 0)))
            diag = np.maximum(np.einsum("bpp->bp", hess), 1e-12)
            pair, frozen, rhs = keep[:, :, None] & keep[:, None, :], (~keep)[:, :, None] * eye, grad * keep
        damped = hess + (lam[:, None] * diag)[:, :, None] * eye
        damped = damped * pair + frozen
        step = -np.linalg.solve(damped, rhs[..., None])[..., 0]
        candidate = np.where(active[:, None], np.minimum(np.maximum(theta + step, lower), upper), theta)
        r_new, jac_new = fun(candidate, True)
        cost_new = cauchy_cost(r_new, scale)
        accept = active & np.isfinite(cost_new) & (cost_new < cost)
        moved = np.abs(candidate - theta).max(axis=1)
        small = accept & ((cost - cost_new <= ftol * cost) | (moved <= xtol))
        stalled = active & ~accept & (lam >= LAMBDA_MAX)
        iterations += active
        stale = bool(accept.any())  # after a rejected step, only the damping changes
        if accept.all():
            theta, r, jac, cost = candidate, r_new, _evaluated(jac_new), cost_new
        elif accept.any():
            jac_new = _evaluated(jac_new)
            theta[accept], r[accept], jac[accept] = candidate[accept], r_new[accept], jac_new[accept]
            cost[accept] = cost_new[accept]
        lam = np.where(
            accept, np.maximum(lam * LAMBDA_DOWN, LAMBDA_MIN), np.minimum(lam * LAMBDA_UP, LAMBDA_MAX)
        )
        converged |= small | stalled
        active &= ~(small | stalled)
        if robust:
            # The loss follows the best residuals; re-evaluate every cost under the new shared scale.
            new_scale = float(np.clip(robust_scale(r, scale_columns).min(), scale_floor, scale))
            if new_scale < scale:
                scale, stale = new_scale, True
                cost = cauchy_cost(r, scale)
        if batch > 1 and iteration + 1 >= give_up_after:
            behind = active & (cost > give_up_ratio * cost.min())
            dropped |= behind
            active &= ~behind
        if not active.any():
            break
    return LMResult(theta, cost, scale, iterations, converged, dropped)


def _evaluated(jac):
    """The Jacobian of a :data:`ResidualFn`, evaluated if it was deferred."""
    return jac() if callable(jac) else jac
