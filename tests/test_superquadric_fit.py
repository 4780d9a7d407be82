"""Fitting: analytic Jacobian, parameter recovery, rigid-motion equivariance, robustness and bad input."""

import time

import numpy as np
import pytest
from scipy.optimize import least_squares

from toolmacgyver.errors import InputError
from toolmacgyver.superquadric import (
    FitOptions,
    Superquadric,
    _implicit,
    _init,
    _lm,
    _search,
    chamfer_distance,
    compare,
    fit,
    relative_chamfer,
)
from toolmacgyver.superquadric._rotation import matrix_from_quat_wxyz, so3_exp

EXPONENT_TOL = 0.02
"""Largest |e_fit - e_true| on clean samples of identifiable SQs (issue 3)."""
SCALE_RTOL = 0.01
"""Largest |a_fit - a_true| / a_true on clean samples (issue 3)."""
JACOBIAN_RTOL = 1e-6
"""Largest |analytic - central difference| relative to the column's largest entry."""
FAILURE_CD = 0.02
"""A fit with a relative Chamfer distance to the truth above this is a failure (as in the benchmark)."""
EQUIVARIANCE_TOL = 1e-6
"""Radial distance [m], relative to |a|, between fit(T x) and T fit(x) on surface samples."""


def make_sq(scales, exponents, *, taper=(0.0, 0.0), seed=0) -> Superquadric:
    rng = np.random.default_rng(seed)
    return Superquadric.from_params(
        scales, exponents, quat_wxyz=rng.normal(size=4), translation=rng.uniform(-1, 1, 3), taper=taper
    )


# Identifiable truths: distinct scales (no relabelling), exponents away from 1 and from each other, so no
# near-equivalent form describes them as well.
RECOVERY_CASES = [
    ((0.04, 0.07, 0.12), (0.5, 1.4), (0.0, 0.0)),
    ((0.10, 0.05, 0.03), (1.6, 0.3), (0.0, 0.0)),
    ((0.05, 0.08, 0.14), (0.3, 0.7), (0.3, -0.2)),
    ((0.30, 0.20, 0.50), (1.2, 1.7), (-0.4, -0.1)),
]


@pytest.mark.parametrize(("scales", "exponents", "taper"), RECOVERY_CASES)
def test_recovers_parameters_from_clean_samples(scales, exponents, taper):
    truth = make_sq(scales, exponents, taper=taper, seed=1)
    result = fit(truth.sample(1000, rng=np.random.default_rng(2)), rng=3)
    assert result.status == "converged"
    diff = compare(result.superquadric, truth)
    assert diff.shape.max() < EXPONENT_TOL
    assert np.max(diff.scale / truth.canonical().scales) < SCALE_RTOL
    assert float(diff.taper.sum()) < 0.02 and diff.rotation_angle < 0.01
    assert np.linalg.norm(result.superquadric.translation - truth.translation) < 1e-3 * np.linalg.norm(scales)
    assert result.residual_mean < 1e-6 * np.linalg.norm(scales)


def test_fit_moves_with_a_rigid_transform():
    truth = make_sq((0.04, 0.07, 0.12), (0.5, 1.4), taper=(0.2, 0.1), seed=4)
    cloud = truth.sample(800, rng=np.random.default_rng(5))
    base = fit(cloud, rng=6).superquadric
    rng = np.random.default_rng(7)
    for _ in range(3):
        world_from_other = np.eye(4)
        world_from_other[:3, :3] = matrix_from_quat_wxyz(rng.normal(size=4))
        world_from_other[:3, 3] = rng.uniform(-5, 5, 3)
        moved_cloud = cloud @ world_from_other[:3, :3].T + world_from_other[:3, 3]
        moved_fit = fit(moved_cloud, rng=6).superquadric
        expected = base.transformed(world_from_other)
        samples = expected.sample(500, rng=0)
        assert np.abs(moved_fit.radial_distance(samples)).max() < EQUIVARIANCE_TOL * np.linalg.norm(
            truth.scales
        )
        diff = compare(moved_fit, expected)
        assert diff.shape_error < 1e-6 and diff.scale_error < 1e-6 and diff.rotation_angle < 1e-5


def test_fit_is_deterministic_for_a_seed():
    cloud = make_sq((0.04, 0.07, 0.12), (0.5, 1.4)).sample(3000, rng=np.random.default_rng(8))
    a, b = fit(cloud, rng=9).superquadric, fit(cloud, rng=9).superquadric
    assert np.array_equal(a.scales, b.scales) and np.array_equal(a.rotation, b.rotation)
    assert np.array_equal(a.translation, b.translation) and np.array_equal(a.exponents, b.exponents)


@pytest.mark.parametrize("seed", [0, 1])
def test_analytic_jacobian_matches_finite_differences(seed):
    rng = np.random.default_rng(seed)
    theta = np.concatenate(
        [
            np.log(rng.uniform(0.2, 1.0, 3)),
            rng.uniform(0.2, 1.8, 2),
            rng.normal(scale=0.5, size=3),
            rng.uniform(-0.6, 0.6, 2),
            rng.normal(scale=0.2, size=3),
        ]
    )[None]
    frames = so3_exp(rng.normal(size=(1, 3)))
    points = rng.normal(scale=0.7, size=(3, 400))  # inside, on and outside the surface
    _, jac = _implicit.radial_residual(theta, frames, points)
    h = 1e-6
    for k in range(_implicit.N_PARAMS):
        step = np.zeros_like(theta)
        step[0, k] = h
        plus, _ = _implicit.radial_residual(theta + step, frames, points, jacobian=False)
        minus, _ = _implicit.radial_residual(theta - step, frames, points, jacobian=False)
        numeric = (plus - minus)[0] / (2 * h)
        assert np.abs(jac[0, k] - numeric).max() <= JACOBIAN_RTOL * max(np.abs(numeric).max(), 1.0), k


def test_levenberg_marquardt_reaches_the_same_optimum_as_scipy():
    truth = make_sq((0.5, 0.8, 1.2), (0.7, 1.3), taper=(0.2, -0.1), seed=10)
    rng = np.random.default_rng(11)
    points = truth.sample(300, rng=rng) + rng.normal(scale=0.01, size=(300, 3))
    frames = truth.rotation[None] @ so3_exp(np.array([[0.05, -0.03, 0.02]]))
    theta0 = np.concatenate([np.log(truth.scales * 1.1), [1.0, 1.0], np.zeros(5), truth.translation + 0.02])
    lower = np.r_[np.full(3, -5.0), 0.1, 0.1, np.full(3, -np.inf), -1.0, -1.0, np.full(3, -10.0)]
    upper = np.r_[np.full(3, 3.0), 2.0, 2.0, np.full(3, np.inf), 1.0, 1.0, np.full(3, 10.0)]

    def fun(theta, jacobian):
        return _implicit.radial_residual(theta, frames, points.T, jacobian=jacobian)

    ours = _lm.solve(
        fun, theta0[None], lower, upper, max_iterations=200, robust=False, ftol=1e-12, xtol=1e-12
    )
    ref = least_squares(
        lambda t: fun(t[None], False)[0][0],
        theta0,
        jac=lambda t: fun(t[None], True)[1][0].T,
        bounds=(lower, upper),
        method="trf",
        x_scale="jac",
        ftol=1e-12,
        xtol=1e-12,
        gtol=1e-12,
    )
    assert np.isclose(ours.cost[0], ref.cost, rtol=1e-6)
    assert np.abs(ours.theta[0] - ref.x).max() < 1e-4


@pytest.mark.parametrize("kind", ["noise", "half-view", "outliers"])
def test_fit_is_sound_on_noisy_partial_and_outlier_clouds(kind):
    truth = make_sq((0.04, 0.07, 0.12), (0.5, 1.4), seed=12)
    rng = np.random.default_rng(13)
    if kind == "half-view":
        cloud = half_view(truth, np.array([0.3, -0.5, 0.8]) / np.linalg.norm([0.3, -0.5, 0.8]), 1000, rng)
    else:
        cloud = truth.sample(1000, rng=rng)
        if kind == "noise":
            cloud = cloud + rng.normal(scale=0.01 * np.linalg.norm(truth.scales), size=cloud.shape)
        else:
            lo, hi = cloud.min(axis=0), cloud.max(axis=0)
            cloud[:100] = rng.uniform(1.5 * lo - 0.5 * hi, 1.5 * hi - 0.5 * lo, size=(100, 3))
    result = fit(cloud, rng=14)
    assert relative_chamfer(result.superquadric, truth, n=5000, rng=15) < FAILURE_CD
    if kind == "outliers":
        assert 0.85 < result.inlier_fraction < 0.95


def test_result_reports_its_work():
    cloud = make_sq((0.04, 0.07, 0.12), (0.5, 1.4)).sample(2000, rng=np.random.default_rng(16))
    result = fit(cloud, rng=0, options=FitOptions(max_points=200))
    assert result.status == "converged" and result.iterations > 0 and result.seconds > 0
    assert result.n_points == 2000 and result.n_points_used == 200
    assert result.residual_p90 >= 0 and result.inlier_fraction > 0.99


# -- bad input ------------------------------------------------------------------------------------------------


def test_too_few_points_are_refused():
    with pytest.raises(InputError, match="at least 13 finite points"):
        fit(np.random.default_rng(0).normal(size=(12, 3)))


def test_wrong_shapes_and_types_are_refused():
    with pytest.raises(InputError, match=r"\(n, 3\) array"):
        fit(np.zeros((100, 2)))
    with pytest.raises(InputError, match=r"\(n, 3\) array of numbers"):
        fit([["a", "b", "c"]] * 20)


def test_non_finite_rows_are_dropped():
    truth = make_sq((0.04, 0.07, 0.12), (0.5, 1.4), seed=17)
    cloud = truth.sample(600, rng=np.random.default_rng(18))
    dirty = cloud.copy()
    dirty[::10, 0] = np.nan
    dirty[5::10, 2] = np.inf
    result = fit(dirty, rng=0)
    assert result.n_points == 480
    assert relative_chamfer(result.superquadric, truth, n=5000, rng=0) < FAILURE_CD
    with pytest.raises(InputError, match="at least 13 finite points"):
        fit(np.vstack([cloud[:10], np.full((50, 3), np.nan)]))


def test_duplicated_points_fit_like_the_distinct_ones_and_one_point_is_refused():
    truth = make_sq((0.04, 0.07, 0.12), (0.5, 1.4), seed=19)
    cloud = truth.sample(300, rng=np.random.default_rng(20))
    result = fit(np.repeat(cloud, 4, axis=0), rng=0)
    assert relative_chamfer(result.superquadric, truth, n=5000, rng=0) < FAILURE_CD
    with pytest.raises(InputError, match="distinct points"):
        fit(np.tile(cloud[:5], (40, 1)))


def test_planar_cloud_gives_a_thin_plate_over_it():
    rng = np.random.default_rng(21)
    xy = rng.uniform(-1.0, 1.0, size=(600, 2)) * [0.05, 0.03]
    rotation = matrix_from_quat_wxyz(rng.normal(size=4))
    plane = np.column_stack([xy, np.zeros(600)]) @ rotation.T + 0.3
    result = fit(plane, rng=0)
    assert result.status == "degenerate"
    sq = result.superquadric
    thin = int(np.argmin(sq.scales))
    assert sq.scales[thin] < 1e-3 * sq.scales.max()
    assert abs(sq.rotation[:, thin] @ rotation[:, 2]) > 1 - 1e-9  # thin along the normal
    assert np.allclose(np.sort(sq.scales)[1:], [0.03, 0.05], rtol=0.05)  # spans the patch
    assert sq.exponents[1 if thin == 2 else 0] < 0.5  # box-like outline
    assert result.residual_p90 < 1e-3 * 0.05


def test_line_cloud_gives_a_needle_along_it():
    t = np.linspace(-0.1, 0.1, 200)[:, None]
    direction = np.array([[0.6, 0.0, 0.8]])
    result = fit(t * direction + np.array([1.0, 2.0, 3.0]), rng=0)
    assert result.status == "degenerate"
    sq = result.superquadric
    assert np.isclose(sq.scales.max(), 0.1) and np.sort(sq.scales)[1] < 1e-3 * 0.1
    assert abs(sq.rotation[:, int(np.argmax(sq.scales))] @ direction[0]) > 1 - 1e-12
    assert np.allclose(sq.translation, [1.0, 2.0, 3.0])


def test_huge_cloud_is_subsampled_quickly():
    truth = make_sq((0.04, 0.07, 0.12), (0.5, 1.4), seed=22)
    base = truth.sample(20_000, rng=np.random.default_rng(23))
    huge = np.repeat(base, 100, axis=0)  # 2 million points
    start = time.perf_counter()
    result = fit(huge, rng=0)
    assert time.perf_counter() - start < 5.0
    assert result.n_points == 2_000_000
    assert 0.9 * FitOptions().max_points <= result.n_points_used <= FitOptions().max_points  # distinct ones
    assert relative_chamfer(result.superquadric, truth, n=5000, rng=0) < FAILURE_CD


def test_options_are_validated():
    with pytest.raises(InputError, match="max_points"):
        FitOptions(max_points=5)
    with pytest.raises(InputError, match="min_scale < max_scale"):
        FitOptions(min_scale=1.0, max_scale=0.5)


# -- search internals -----------------------------------------------------------------------------------------


def half_view(truth: Superquadric, view: np.ndarray, n: int, rng: np.random.Generator) -> np.ndarray:
    """Surface samples whose outward normal (gradient of log F, by central differences) faces ``view``."""
    dense = truth.sample(4 * n, rng=rng)
    h = 1e-7
    grad = np.stack(
        [
            truth.log_inside_outside(dense + h * e) - truth.log_inside_outside(dense - h * e)
            for e in np.eye(3)
        ],
        1,
    )
    return dense[grad @ view > 0][:n]


def test_single_views_are_recognised_by_their_normals():
    truth = make_sq((0.04, 0.07, 0.12), (0.5, 1.4), seed=24)
    rng = np.random.default_rng(25)
    full = truth.sample(300, rng=rng)
    view = half_view(truth, np.array([0.2, 0.9, -0.4]) / np.linalg.norm([0.2, 0.9, -0.4]), 300, rng)
    for cloud, expected in ((full, False), (view, True)):
        normalised = (cloud - cloud.mean(axis=0)) / np.sqrt(((cloud - cloud.mean(axis=0)) ** 2).sum(1).mean())
        theta, frames, partial, neighbours, _ = _init.initial_guesses(
            normalised, min_scale=1e-3, max_scale=10.0
        )
        assert partial is expected
        assert theta.shape == (len(frames), 13) and neighbours.shape[0] == 300
        assert np.allclose(frames @ np.swapaxes(frames, 1, 2), np.eye(3), atol=1e-12)


def test_local_minima_are_told_from_noise():
    truth = make_sq((0.4, 0.7, 1.2), (0.5, 1.4), seed=26)
    rng = np.random.default_rng(27)
    clean = truth.sample(300, rng=rng)
    noisy = clean + rng.normal(scale=0.01 * np.linalg.norm(truth.scales), size=clean.shape)
    theta = np.concatenate([np.log(truth.scales), truth.exponents, np.zeros(5), truth.translation])
    frame = truth.rotation
    wrong = theta.copy()
    wrong[3] += 0.3  # a misfit: residuals coherent over the surface
    for cloud, fit_theta, expected in ((clean, theta, False), (noisy, theta, False), (clean, wrong, True)):
        _, neighbours = _init.oriented_normals(cloud - cloud.mean(axis=0))
        assert _search.suspicious(fit_theta, frame, cloud, neighbours) is expected


#: A fit with the rescue search may end this much farther (symmetric Chamfer) from the cloud than the same fit
#: without it: the polish after the rescue's choice moves either a little.
RESCUE_NO_WORSE = 1.15


def _sleeved_rod(seed: int) -> np.ndarray:
    """A 30 cm rod of radius 1.5 cm sampled from a mesh with an inner shaft along half its length (a grip
    over a shaft, as in the STARS hammer's handle), denser on one half: a cloud with surface inside it."""
    import trimesh

    rng = np.random.default_rng(seed)
    outer, _ = trimesh.sample.sample_surface(
        trimesh.creation.cylinder(radius=0.015, height=0.30, sections=32), 1500, seed=seed
    )
    outer = outer[(outer[:, 2] > 0) | (rng.random(len(outer)) < 0.35)]
    shaft = trimesh.creation.cylinder(radius=0.006, height=0.15, sections=16)
    shaft.apply_translation([0.0, 0.0, 0.07])
    inner, _ = trimesh.sample.sample_surface(shaft, 500, seed=seed + 1)
    return np.vstack([outer, inner])


@pytest.mark.parametrize("seed", range(6))
def test_the_rescue_never_trades_a_fit_for_one_farther_from_the_cloud(seed):
    # Its search compares robust costs, under which a blob through part of the cloud can win; before the
    # Chamfer check the sleeved rod came out 7-8 cm from its cloud with the rescue and 0.5-4 cm without.
    from dataclasses import replace

    from toolmacgyver.planner.inputs import PART_FIT

    cloud = _sleeved_rod(seed)

    def distance(options):
        sq = fit(cloud, rng=0, options=options).superquadric
        return chamfer_distance(sq.sample(4000, rng=0), cloud)

    assert distance(PART_FIT) <= RESCUE_NO_WORSE * distance(replace(PART_FIT, rescue_restarts=0))
