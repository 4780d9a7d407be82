"""The tapered inside-outside function F in log space, the radial residual and its analytic Jacobian.

Model (Solina & Bajcsy 1990; Barr 1981), in the SQ frame ``p = R^T (x - t)``, with the linear taper along z
undone first::

    x' = p_x / f_x,  f_x = 1 + Kx p_z / a3      (likewise y'; z' = p_z)
    F  = (|x'/a1|^(2/e2) + |y'/a2|^(2/e2))^(e2/e1) + |z'/a3|^(2/e1)

evaluated as ``log F`` with ``logaddexp`` on ``l = 0.5 log(u^2 + delta^2)`` (u = x'/a1 ...), so that negative
bases, zeros and small exponents give neither NaN nor overflow. The radial residual is the signed distance
along the ray from the SQ centre through the point (exact without taper)::

    r = |p| (1 - F^(-e1/2)) = |p| (1 - exp(-H)),   H = (e1/2) log F

The parameter vector of the fitter, ``theta`` (13,), is::

    [log a1, log a2, log a3, e1, e2, w1, w2, w3, Kx, Ky, tx, ty, tz]

with ``R = R0 @ exp([w]x)`` around a fixed reference rotation ``R0`` (no gimbal lock inside the optimiser).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from ._rotation import so3_exp, so3_exp_and_right_jacobian

N_PARAMS = 13
SLICE_LOG_SCALES = slice(0, 3)
SLICE_EXPONENTS = slice(3, 5)
SLICE_ROTVEC = slice(5, 8)
SLICE_TAPER = slice(8, 10)
SLICE_TRANSLATION = slice(10, 13)

LOG_DELTA_SQ = 1e-24
"""delta^2 in ``l = 0.5 log(u^2 + delta^2)``: keeps points on the SQ's coordinate planes finite."""
TAPER_FLOOR = 0.05
"""The taper factor ``1 + K p_z / a3`` is held at or above this, so far points never divide by ~0."""
H_MIN = -30.0
"""``H = (e1/2) log F`` is held at or above this (points within ~1e-13 of the centre)."""
LOG_F_MAX = 700.0
"""``log F`` is capped here so ``exp`` stays finite."""


def _taper_factor(pz: np.ndarray, k: np.ndarray, a3: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    f = 1.0 + k * pz / a3
    active = f > TAPER_FLOOR
    return np.where(active, f, TAPER_FLOOR), active


def log_inside_outside(
    local: np.ndarray, scales: np.ndarray, exponents: np.ndarray, taper: np.ndarray
) -> np.ndarray:
    """log F of points in the SQ frame.

    Parameters
    ----------
    local : (n, 3) float
        Points in the SQ frame [m] (before undoing the taper).
    scales : (3,) float
        a1, a2, a3 [m].
    exponents : (2,) float
        e1, e2.
    taper : (2,) float
        Kx, Ky.

    Returns
    -------
    (n,) float
        log F, at most ``LOG_F_MAX``; 0 on the surface, negative inside.
    """
    a1, a2, a3 = scales
    e1, e2 = exponents
    fx, _ = _taper_factor(local[:, 2], taper[0], a3)
    fy, _ = _taper_factor(local[:, 2], taper[1], a3)
    lx = 0.5 * np.log((local[:, 0] / (fx * a1)) ** 2 + LOG_DELTA_SQ)
    ly = 0.5 * np.log((local[:, 1] / (fy * a2)) ** 2 + LOG_DELTA_SQ)
    lz = 0.5 * np.log((local[:, 2] / a3) ** 2 + LOG_DELTA_SQ)
    g = np.logaddexp((2.0 / e2) * lx, (2.0 / e2) * ly)
    return np.minimum(np.logaddexp((e2 / e1) * g, (2.0 / e1) * lz), LOG_F_MAX)


def rotations(theta: np.ndarray, r0: np.ndarray) -> np.ndarray:
    """(B, 3, 3) world_from_sq rotations ``R0 @ exp([w]x)`` of (B, 13) parameters and (B, 3, 3) ``R0``."""
    return r0 @ so3_exp(theta[:, SLICE_ROTVEC])


def radial_residual(
    theta: np.ndarray,
    r0: np.ndarray,
    points_t: np.ndarray,
    *,
    jacobian: bool = True,
    rotation: tuple[np.ndarray, np.ndarray] | None = None,
) -> tuple[np.ndarray, np.ndarray | None]:
    """Radial residuals of points to B superquadrics, and their Jacobian w.r.t. ``theta``: see
    :func:`deferred_radial_residual`, whose Jacobian this evaluates at once (if ``jacobian``)."""
    r, jac = deferred_radial_residual(theta, r0, points_t, rotation=rotation)
    return r, jac() if jacobian else None


def deferred_radial_residual(
    theta: np.ndarray,
    r0: np.ndarray,
    points_t: np.ndarray,
    *,
    rotation: tuple[np.ndarray, np.ndarray] | None = None,
) -> tuple[np.ndarray, Callable[[], np.ndarray]]:
    """Radial residuals of points to B superquadrics, and their Jacobian w.r.t. ``theta``.

    Arrays are component-major (a row per coordinate or parameter), so that every operation below runs on
    contiguous (B, n) rows.

    Parameters
    ----------
    theta : (B, 13) float
        Parameter vectors (see the module docstring).
    r0 : (B, 3, 3) float
        Reference rotations; the SQ rotation is ``r0 @ exp([w]x)``.
    points_t : (3, n) float
        Points [m], world frame, transposed.
    rotation : ((B, 3, 3), (B, 3, 3)) float or None
        ``so3_exp_and_right_jacobian`` of the rotation vectors, if already computed (shared with another
        term of the same SQs); computed here if None.

    Returns
    -------
    r : (B, n) float
        Signed radial distance [m], positive outside.
    jac : callable
        ``jac()`` is the (B, 13, n) float ``d r / d theta``, parameter-major, from the residuals' intermediate
        results: a solver that rejects the step never pays for it.
    """
    batch = len(theta)
    a = np.exp(theta[:, SLICE_LOG_SCALES, None])  # (B, 3, 1)
    e1, e2 = theta[:, 3, None], theta[:, 4, None]
    k = np.zeros((batch, 3, 1))  # (Kx, Ky, 0): the taper acts on x and y only
    k[:, :2, 0] = theta[:, SLICE_TAPER]
    exp_w, jr = so3_exp_and_right_jacobian(theta[:, SLICE_ROTVEC]) if rotation is None else rotation
    rot = r0 @ exp_w
    d = points_t[None, :, :] - theta[:, SLICE_TRANSLATION, None]  # (B, 3, n)
    p = np.swapaxes(rot, 1, 2) @ d  # R^T d
    pz = p[:, 2:3]  # (B, 1, n)
    zeta = pz / a[:, 2:3]
    f_raw = 1.0 + k * zeta  # (B, 3, n), 1 for z
    f = np.maximum(f_raw, TAPER_FLOOR)
    u = p / (f * a)  # x'/a1, y'/a2, z'/a3
    q = u * u + LOG_DELTA_SQ
    inv_e = np.empty((batch, 3, 1))
    inv_e[:, :2, 0], inv_e[:, 2, 0] = 1.0 / theta[:, 4, None], 1.0 / theta[:, 3]
    big_l = np.log(q) * inv_e  # (2/e) * 0.5 log(u^2 + delta^2)
    g = np.logaddexp(big_l[:, 0], big_l[:, 1])
    big_a = (e2 / e1) * g
    log_f = np.logaddexp(big_a, big_l[:, 2])
    h_raw = 0.5 * e1 * log_f
    e = np.exp(-np.maximum(h_raw, H_MIN))
    rho = np.sqrt(np.einsum("bin,bin->bn", d, d))
    r = rho * (1.0 - e)
    return r, lambda: _jacobian(
        batch, a, k, jr, rot, d, p, pz, f_raw, f, u, q, big_l, g, big_a, log_f, h_raw, e, rho
    )


def _jacobian(batch, a, k, jr, rot, d, p, pz, f_raw, f, u, q, big_l, g, big_a, log_f, h_raw, e, rho):
    """(B, 13, n) Jacobian of :func:`deferred_radial_residual` from its intermediate results."""
    # W = d H / d l (l = 0.5 log q) = (va wx, va wy, vz): products of the weights of the two log-sum-exps,
    # w = d G / d (Lx, Ly) and v = d log F / d (A, Lz); kept as logs for the exponent derivatives.
    log_va = big_a - log_f
    offset = np.empty_like(big_l)
    offset[:, :2] = (g - log_va)[:, None]
    offset[:, 2] = log_f
    log_w = big_l - offset
    w = np.exp(log_w)
    c = np.where(h_raw > H_MIN, rho * e, 0.0)  # d r / d H
    cw_q = (c[:, None] * w) / q
    ch = cw_q * (u * u)  # c u dH/du = c dH/d log u
    # 1 / (a3 f) where the taper is active (0 where f is held at the floor), and kf = K / (a3 f), so that
    # -(d f / d log a3) / f = kf p_z, (d f / d p_z) / f = kf and -(d f / d K) / f = -p_z / (a3 f).
    inv_a3f = np.where(f_raw[:, :2] > TAPER_FLOOR, 1.0 / (a[:, 2:3] * f[:, :2]), 0.0)
    kf = k[:, :2] * inv_a3f
    ch_kf = np.einsum("bin,bin->bn", ch[:, :2], kf)

    jac = np.empty((batch, N_PARAMS, rho.shape[1]))
    # log scales: d log u_i / d log a_i = -1; via the taper, d log u_x / d log a3 = kf_x p_z.
    np.negative(ch, out=jac[:, SLICE_LOG_SCALES])
    jac[:, 2] += ch_kf * pz[:, 0]
    # exponents: d H / d e1 = -(va log va + vz log vz) / 2 and d H / d e2 = -va (wx log wx + wy log wy) / 2,
    # entropies of the log-sum-exp weights (>= 0), written with W = (va wx, va wy, vz).
    w_log_w = w * log_w
    va_log_va = (w[:, 0] + w[:, 1]) * log_va
    jac[:, 3] = -0.5 * c * (va_log_va + w_log_w[:, 2])
    jac[:, 4] = -0.5 * c * (w_log_w[:, 0] + w_log_w[:, 1] - va_log_va)
    # taper: d log u_x / d Kx = -p_z / (a3 f_x) where the taper is active.
    jac[:, SLICE_TAPER] = -ch[:, :2] * (inv_a3f * pz)
    # c d H / d p in the SQ frame: c (dH/du) / (f a), and the taper's dependence on p_z.
    grad = (cw_q * u) / (f * a)
    grad[:, 2] -= ch_kf
    # rotation: p(w + d) ~= p + [p]x Jr(w) d, so d H / d w = (grad_p x p)^T Jr(w).
    cross = np.empty_like(grad)
    for i, j, k in ((0, 1, 2), (1, 2, 0), (2, 0, 1)):
        np.subtract(grad[:, j] * p[:, k], grad[:, k] * p[:, j], out=cross[:, i])
    jac[:, SLICE_ROTVEC] = np.swapaxes(jr, 1, 2) @ cross
    # translation: d p / d t = -R^T and d rho / d t = -d / rho.
    scale_d = (1.0 - e) / np.maximum(rho, 1e-300)
    jac[:, SLICE_TRANSLATION] = -(scale_d[:, None, :] * d) - rot @ grad
    return jac
