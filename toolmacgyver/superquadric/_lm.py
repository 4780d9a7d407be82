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

ResidualFn = Callable[[np.ndarray, bool], tuple[np.ndarray, np.ndarray | None]]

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


def cauchy_cost(r: np.ndarray, scale: float | np.ndarray) -> np.ndarray:
    """(B,) sum of ``c^2/2 log(1 + r^2 / c^2)`` over the last axis of (B, n) residuals, for one scale or one
    per row; ``r^2 / 2`` where c = inf."""
    c2 = np.broadcast_to(np.asarray(scale, dtype=float) ** 2, (r.shape[0],))
    finite = np.isfinite(c2)
    out = 0.5 * (r * r).sum(axis=1)
    if finite.any():
        c2f = c2[finite][:, None]
        out[finite] = 0.5 * (c2f * np.log1p(r[finite] ** 2 / c2f)).sum(axis=1)
    return out


def robust_scale(r: np.ndarray) -> np.ndarray:
    """(B,) Cauchy scale ``CAUCHY_TUNING * 1.4826 * median |r|`` of (B, n) residuals."""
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
    give_up_early: tuple[int, float] = (0, np.inf),
    shared_scale: bool = True,
) -> LMResult:
    """Minimise the (Cauchy) cost of ``fun(theta)`` from B starting points at once.

    Parameters
    ----------
    fun : callable
        ``fun(theta (B, p), jacobian: bool) -> (r (B, n), J (B, p, n) or None)``; J is parameter-major.
    theta0 : (B, p) float
        Starting points (clipped into the bounds).
    lower, upper : (p,) float
        Bounds.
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
    give_up_early : (int, float)
        An earlier, looser threshold: from iteration ``give_up_early[0]`` on, restarts above ``give_up_early[1]``
        times the best are dropped.
    shared_scale : bool
        One Cauchy scale for all restarts (True), or each its own (its loss then follows its own residuals);
        the costs used to compare and drop restarts are always taken under the smallest scale.
    """
    theta = np.clip(theta0, lower, upper)
    batch, n_params = theta.shape
    if not np.any(lower < upper):  # nothing is free
        r, _ = fun(theta, False)
        return LMResult(
            theta=theta,
            cost=cauchy_cost(r, np.inf),
            loss_scale=np.inf,
            iterations=np.zeros(batch, dtype=int),
            converged=np.ones(batch, dtype=bool),
            dropped=np.zeros(batch, dtype=bool),
        )
    r, jac = fun(theta, True)
    scale = np.clip(robust_scale(r), scale_floor, scale_ceiling) if robust else np.full(batch, np.inf)
    if shared_scale:
        scale = np.full(batch, scale.min())
    cost = cauchy_cost(r, scale)
    lam = np.full(batch, LAMBDA_INITIAL)
    active = np.ones(batch, dtype=bool)
    converged = np.zeros(batch, dtype=bool)
    dropped = np.zeros(batch, dtype=bool)
    iterations = np.zeros(batch, dtype=int)
    eye = np.eye(n_params)
    for iteration in range(max_iterations):
        weights = 1.0 / (1.0 + (r / scale[:, None]) ** 2) if robust else np.ones_like(r)
        jw = jac * weights[:, None, :]
        hess = jw @ np.swapaxes(jac, 1, 2)
        grad = (jw @ r[..., None])[..., 0]
        # Active set: a parameter at a bound whose descent direction leaves the box is frozen for this step.
        keep = ~(((theta <= lower) & (grad > 0)) | ((theta >= upper) & (grad < 0)))
        diag = np.einsum("bpp->bp", hess)
        damped = hess + (lam[:, None] * np.maximum(diag, 1e-12))[:, :, None] * eye
        damped = damped * (keep[:, :, None] & keep[:, None, :]) + (~keep)[:, :, None] * eye
        step = -np.linalg.solve(damped, (grad * keep)[..., None])[..., 0]
        candidate = np.where(active[:, None], np.clip(theta + step, lower, upper), theta)
        r_new, jac_new = fun(candidate, True)
        cost_new = cauchy_cost(r_new, scale)
        accept = active & np.isfinite(cost_new) & (cost_new < cost)
        moved = np.abs(candidate - theta).max(axis=1)
        small = accept & ((cost - cost_new <= ftol * cost) | (moved <= xtol))
        stalled = active & ~accept & (lam >= LAMBDA_MAX)
        iterations += active
        if accept.all():
            theta, r, jac, cost = candidate, r_new, jac_new, cost_new
        elif accept.any():
            theta[accept], r[accept], jac[accept], cost[accept] = (
                candidate[accept],
                r_new[accept],
                jac_new[accept],
                cost_new[accept],
            )
        lam = np.where(
            accept, np.maximum(lam * LAMBDA_DOWN, LAMBDA_MIN), np.minimum(lam * LAMBDA_UP, LAMBDA_MAX)
        )
        converged |= small | stalled
        active &= ~(small | stalled)
        if robust:
            # The loss follows the residuals (and never widens); costs are re-evaluated under the new scale.
            new_scale = np.clip(robust_scale(r), scale_floor, scale)
            if shared_scale:
                new_scale = np.full(batch, new_scale.min())
            new_scale = np.where(active, new_scale, scale)
            if np.any(new_scale < scale):
                scale = new_scale
                cost = cauchy_cost(r, scale)
        ratio = give_up_ratio if iteration + 1 >= give_up_after else np.inf
        if iteration + 1 >= give_up_early[0]:
            ratio = min(ratio, give_up_early[1])
        if batch > 1 and np.isfinite(ratio):
            common = cost if shared_scale else cauchy_cost(r, scale.min())
            behind = active & (common > ratio * common.min())
            dropped |= behind
            active &= ~behind
        if not active.any():
            break
    return LMResult(
        theta=theta,
        cost=cauchy_cost(r, scale.min()),
        loss_scale=float(scale.min()),
        iterations=iterations,
        converged=converged,
        dropped=dropped,
    )
