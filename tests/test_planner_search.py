"""The planner's fast paths give what the plain computations give: nearest points (dense search and k-d tree),
the box bound, the contacts of small and large clouds, the cloud statistics and the breadth-first plan order."""

import itertools

import numpy as np
import pytest
from scipy.spatial import cKDTree
from scipy.spatial.transform import Rotation

import toolmacgyver.planner.align as align_module
from toolmacgyver.planner import PlannerSettings, Shape, rank
from toolmacgyver.planner.align import DENSE_MAX, _covariance, _median, align, prepare_cloud
from toolmacgyver.planner.attachment import _breadth_first
from toolmacgyver.planner.contact import intersect
from toolmacgyver.superquadric import Superquadric, canonical

SETTINGS = PlannerSettings()
ROUND_OFF = 1e-12
"""[m] or relative: what the same computation done another way may differ by."""
SURFACE_TOL = 1e-9
"""|log F| of surface points of an SQ on its canonical form (the same surface, evaluated another way)."""


def _shape(seed: int) -> Superquadric:
    rng = np.random.default_rng(seed)
    return Superquadric.from_params(
        rng.uniform(0.01, 0.1, 3),
        rng.uniform(0.2, 1.5, 2),
        rotation=Rotation.random(random_state=seed).as_matrix(),
        translation=rng.uniform(-0.5, 0.5, 3),
    )


@pytest.mark.parametrize(("n", "queries"), [(13, 5), (256, 40), (256, 700), (DENSE_MAX + 1, 300)])
def test_nearest_matches_a_kd_tree_exactly(n, queries):
    cloud = prepare_cloud(_shape(n).sample(n, rng=1))
    rng = np.random.default_rng(n)
    points = cloud.points[rng.integers(n, size=queries)] + rng.normal(0.0, 0.05, (queries, 3))
    distance, index = cloud.nearest(points)
    expected, expected_index = cKDTree(cloud.points).query(points)
    np.testing.assert_array_equal(distance, expected)  # the same values, not merely close ones
    np.testing.assert_array_equal(index, expected_index)


def test_box_distance_bounds_the_distance_to_the_cloud_from_below():
    cloud = prepare_cloud(_shape(3).sample(300, rng=2))
    rng = np.random.default_rng(3)
    points = cloud.mean + rng.normal(0.0, 0.1, (500, 3))
    nearest, _ = cKDTree(cloud.points).query(points)
    low = np.sqrt(cloud.box_distance2(points))
    assert np.all(low <= nearest * (1 + ROUND_OFF) + ROUND_OFF)
    # Not a trivial bound: far points are bounded close to their distance.
    far = nearest > 0.2
    assert far.any() and np.all(low[far] > 0.5 * nearest[far])


def test_cloud_statistics_are_numpys():
    rng = np.random.default_rng(4)
    for n in (4, 13, 256, 511):
        points = rng.normal(size=(n, 3)) * rng.uniform(0.001, 1.0, 3) + rng.normal(size=3)
        mean = points.mean(axis=0)
        np.testing.assert_array_equal(_covariance(points - mean), np.cov((points - mean).T))
        values = rng.uniform(size=n)
        assert _median(values) == np.median(values)


def _brute_contact(first, first_pose, second, second_pose, band):
    """ComputeIntersections with all pairwise distances (no bound, no box test)."""
    (align_a, qa), (align_b, qb) = first_pose, second_pose
    on_a_ref, on_b_ref = align_a.apply(qa, first.points), align_b.apply(qb, second.points)
    distances = np.linalg.norm(on_a_ref[:, None] - on_b_ref[None], axis=-1)
    d_min = distances.min()
    near_a = np.flatnonzero(distances.min(axis=1) <= d_min + band)
    near_b = np.flatnonzero(distances.min(axis=0) <= d_min + band)
    on_a = np.concatenate([near_a, distances[:, near_b].argmin(axis=0)])
    on_b = np.concatenate([distances[near_a].argmin(axis=1), near_b])
    return 0.5 * (on_a_ref[on_a] + on_b_ref[on_b]).mean(axis=0), d_min


@pytest.mark.parametrize("points", [256, DENSE_MAX + 200])
@pytest.mark.parametrize("seed", [5, 6])
def test_intersect_matches_all_pairwise_distances(points, seed):
    handle = Superquadric.from_params([0.012, 0.014, 0.115], [0.3, 1.0])
    head = Superquadric.from_params([0.05, 0.015, 0.02], [0.2, 0.2], translation=[0, 0, 0.135])
    refs = [prepare_cloud(sq.sample(points, rng=seed), centre=sq.translation) for sq in (handle, head)]
    sqs = [_shape(seed), _shape(seed + 10)]
    parts = [prepare_cloud(sq.sample(points, rng=seed + 1), centre=sq.translation) for sq in sqs]
    poses = [(align(parts[0], refs[0], SETTINGS), 0), (align(parts[1], refs[1], SETTINGS), 0)]
    band = SETTINGS.contact_band * max(parts[0].spacing, parts[1].spacing)
    contact = intersect(parts[0], poses[0], parts[1], poses[1], band)
    point, gap = _brute_contact(parts[0], poses[0], parts[1], poses[1], band)
    np.testing.assert_allclose(contact.point, point, atol=ROUND_OFF)
    assert contact.gap == pytest.approx(gap, abs=ROUND_OFF)


@pytest.mark.parametrize("lengths", [(1,), (3,), (2, 5), (4, 4), (1, 3, 2), (8, 8, 8)])
@pytest.mark.parametrize("cap", [1, 3, 8, 600])
def test_breadth_first_is_the_sorted_product(lengths, cap):
    rng = np.random.default_rng(len(lengths) * 10 + cap)
    errors = [rng.choice([0.1, 0.2, 0.3], size=n).tolist() for n in lengths]  # with ties
    expected = sorted(
        itertools.product(*(range(n) for n in lengths)),
        key=lambda c: (max(c), sum(errors[j][i] for j, i in enumerate(c))),
    )[:cap]
    assert _breadth_first(list(lengths), errors, cap) == expected


def test_large_clouds_rank_as_the_dense_search_does(monkeypatch):
    # align_points above DENSE_MAX sends every search to the k-d tree; the ranking, scores and plans are the
    # ones the dense search gives for the same points.
    rng = np.random.default_rng(7)
    n = DENSE_MAX + 50
    sqs = {f"p{i}": _shape(20 + i) for i in range(3)}
    parts = {k: Shape(points=sq.sample(n, rng=rng), superquadric=sq) for k, sq in sqs.items()}
    handle = Superquadric.from_params([0.012, 0.014, 0.115], [0.3, 1.0])
    head = Superquadric.from_params([0.05, 0.015, 0.02], [0.2, 0.2], translation=[0, 0, 0.135])
    reference = [Shape(points=sq.sample(n, rng=rng), superquadric=sq) for sq in (handle, head)]
    settings = PlannerSettings(align_points=n)
    rankings = [rank(reference, parts, settings=settings)]
    monkeypatch.setattr(align_module, "DENSE_MAX", 10 * DENSE_MAX)  # the same clouds, searched densely
    rankings.append(rank(reference, parts, settings=settings))
    tree, dense = rankings
    assert [c.parts for c in tree] == [c.parts for c in dense]
    np.testing.assert_allclose([c.e_const for c in tree], [c.e_const for c in dense], rtol=ROUND_OFF)
    for a, b in zip(tree, dense, strict=True):
        assert len(a.plans) == len(b.plans)
        for plan_a, plan_b in zip(a.plans, b.plans, strict=True):
            np.testing.assert_allclose(plan_a.alignment_error, plan_b.alignment_error, rtol=ROUND_OFF)
            for joint_a, joint_b in zip(plan_a.joints, plan_b.joints, strict=True):
                np.testing.assert_allclose(joint_a.point_reference, joint_b.point_reference, atol=ROUND_OFF)


@pytest.mark.parametrize("seed", range(6))
def test_canonical_forms_built_without_validation_are_valid(seed):
    # canonical() (what compare_matrix ranks by) builds its SQs with Superquadric._trusted: they must pass the
    # public validation unchanged, and be as immutable as validated ones.
    rng = np.random.default_rng(seed)
    exponents = rng.uniform(0.1, 2.0, 2)
    if seed % 2:
        exponents[1] = exponents[0]  # fully symmetric when untapered: axes relabelled
    taper = rng.uniform(-1.0, 1.0, 2) if seed % 3 == 0 else np.zeros(2)
    sq = Superquadric(
        rng.uniform(0.01, 0.1, 3),
        exponents,
        Rotation.random(random_state=seed).as_matrix(),
        rng.normal(size=3),
        taper,
    )
    form = canonical(sq)
    checked = Superquadric(form.scales, form.exponents, form.rotation, form.translation, form.taper)
    for name in ("scales", "exponents", "translation", "taper"):
        np.testing.assert_array_equal(getattr(checked, name), getattr(form, name))
        assert not getattr(form, name).flags.writeable
    np.testing.assert_allclose(checked.rotation, form.rotation, atol=ROUND_OFF)
    assert not form.rotation.flags.writeable
    # The same surface: every point of the SQ is on its canonical form.
    points = sq.sample(50, rng=seed)
    np.testing.assert_allclose(form.log_inside_outside(points), 0.0, atol=SURFACE_TOL)
