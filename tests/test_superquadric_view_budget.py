"""The work a fit with a viewpoint skips must change nothing it keeps: the deferred Jacobian is the eager one,
the solver's results do not depend on when it is evaluated, the silhouette's morphology on its box is that of
the whole grid, and the release's probe stops a polish that cannot pass its test."""

import numpy as np
import pytest
from scipy import ndimage

from toolmacgyver.superquadric import Superquadric, _carving, _implicit, _lm, _search, _views, fit
from toolmacgyver.superquadric._rotation import so3_exp

EXACT = 0.0
"""The skipped work must leave every number as it was: differences are compared against zero."""


def carving_problem(seed: int):
    """A view's carving and targets (surface points with weights), and a few SQs near them, in one frame."""
    rng = np.random.default_rng(seed)
    truth = np.concatenate([np.log([0.6, 0.6, 1.0]), [1.0, 1.0], np.zeros(8)])[None]
    surface = _carving.surface_samples(truth, np.eye(3)[None])[0]
    camera = np.array([0.3, -0.2, -6.0])
    carving = _carving.view_carving(surface[surface[:, 2] < 0], camera, margin=0.05)
    points = rng.normal(size=(200, 3))
    targets = _search.Targets(points, carving, rng.uniform(0.5, 1.0, len(points)))
    theta = np.concatenate(
        [
            np.log(rng.uniform(0.4, 1.2, (3, 3))),
            rng.uniform(0.4, 1.6, (3, 2)),
            0.3 * rng.normal(size=(3, 3)),
            rng.uniform(-0.3, 0.3, (3, 2)),
            0.1 * rng.normal(size=(3, 3)),
        ],
        axis=1,
    )
    frames = np.stack([so3_exp(rng.normal(size=3)) for _ in range(3)])
    return theta, frames, targets


@pytest.mark.parametrize("seed", [60, 61])
def test_the_deferred_jacobian_is_the_eager_one(seed):
    theta, frames, targets = carving_problem(seed)
    r, jac = _search.residual(theta, frames, targets, jacobian=True)
    r_deferred, later = _search.deferred_residual(theta, frames, targets)
    assert np.abs(r_deferred - r).max() <= EXACT
    assert np.abs(later() - jac).max() <= EXACT
    r_radial, jac_radial = _implicit.radial_residual(theta, frames, targets.surface.T)
    r_lazy, radial_later = _implicit.deferred_radial_residual(theta, frames, targets.surface.T)
    assert np.abs(r_lazy - r_radial).max() <= EXACT
    assert np.abs(radial_later() - jac_radial).max() <= EXACT


def test_the_solver_does_not_depend_on_when_the_jacobian_is_evaluated():
    theta, frames, targets = carving_problem(62)
    box = (np.full(_implicit.N_PARAMS, -np.inf), np.full(_implicit.N_PARAMS, np.inf))

    def eager(t, jacobian):
        return _search.residual(t, frames, targets, jacobian=jacobian)

    results = [
        _lm.solve(fun, theta, *box, max_iterations=15, give_up_after=3, give_up_ratio=2.0)
        for fun in (eager, _search.residual_fn(frames, targets))
    ]
    for name in ("theta", "cost", "iterations", "converged", "dropped"):
        assert (
            np.abs(getattr(results[0], name).astype(float) - getattr(results[1], name).astype(float)).max()
            <= EXACT
        )
    assert results[0].loss_scale == results[1].loss_scale


def test_the_silhouette_morphology_on_its_box_is_that_of_the_whole_grid():
    rng = np.random.default_rng(63)
    for _ in range(3):
        outline = rng.normal(size=(1500, 3)) * rng.uniform(0.2, 1.0, 3)
        camera = np.array([0.0, 0.0, -5.0]) + 0.5 * rng.normal(size=3)
        image = _carving._image(outline, camera)
        occupied = np.zeros(image.occupied.shape, dtype=bool)
        occupied[image.index[:, 0], image.index[:, 1]] = True
        whole = ndimage.binary_fill_holes(ndimage.binary_closing(occupied, iterations=1))
        assert np.array_equal(image.occupied, whole)
        carving = _carving.view_carving(outline, camera, margin=0.1)
        gap = ndimage.binary_dilation(whole, iterations=_carving.GAP_CELLS)
        outside = ndimage.distance_transform_edt(~gap) * image.cell
        assert np.abs(carving.outside - outside).max() <= EXACT


def test_the_release_probe_stops_a_polish_that_cannot_pass(monkeypatch):
    # A view of a part that is no SQ (two boxes) is never released: its polish without the mirror stops
    # after the probe, whatever ViewOptions.polish_iterations allows.
    rng = np.random.default_rng(64)
    head = rng.uniform([-0.1, -0.02, 0.1], [0.1, 0.02, 0.14], size=(1500, 3))
    handle = rng.uniform([-0.015, -0.015, -0.15], [0.015, 0.015, 0.1], size=(1500, 3))
    cloud = np.vstack([head, handle])
    camera = np.array([0.05, -0.6, 0.3])
    seen = cloud[np.argsort(np.linalg.norm(cloud - camera, axis=1))[:1500]]
    asked = []
    solve = _search.solve

    def recording(*args, max_iterations, **kwargs):
        asked.append(max_iterations)
        return solve(*args, max_iterations=max_iterations, **kwargs)

    monkeypatch.setattr(_views._search, "solve", recording)
    original = _views.release

    def release(*args):
        asked.clear()
        out = original(*args)
        release.asked = list(asked)
        return out

    monkeypatch.setattr("toolmacgyver.superquadric.fitting._views.release", release)
    result = fit(seen, rng=0, viewpoint=camera)
    assert isinstance(result.superquadric, Superquadric)
    assert release.asked == [_views.RELEASE_PROBE_ITERATIONS]
