"""Canonical form and comparison: independent of axis labels, taper sign and near-equivalent exponents."""

import numpy as np
import pytest

from toolmacgyver.superquadric import (
    SQDifference,
    Superquadric,
    canonical,
    compare,
    compare_matrix,
    proportion_scales,
    relative_chamfer,
)
from toolmacgyver.superquadric._rotation import matrix_from_euler_zyx
from toolmacgyver.superquadric.canonical import _AXIS_MAPS, _forms

SURFACE_TOL = 1e-9
"""Radial distance [m] of one form's surface samples to the other's: the same surface up to rounding."""
EXACT_TOL = 1e-9
"""Comparison of an SQ with an exact relabelling of itself (rounding only)."""
NEAR_EQUIVALENT_CD = 0.03
"""Relative Chamfer distance of the 45-degree near-equivalent form (Liu et al.) at a1/a2 = 0.9, with 5,000
samples (sampling floor about 0.013): close, not identical."""


def make_sq(scales=(0.03, 0.05, 0.08), exponents=(0.6, 1.3), taper=(0.3, -0.1)) -> Superquadric:
    return Superquadric.from_params(
        scales, exponents, euler_zyx=(0.3, -0.4, 1.1), translation=(0.1, -0.2, 0.3), taper=taper
    )


def relabelled(sq: Superquadric, sq_from_new: np.ndarray) -> Superquadric:
    """The same SQ in a frame whose axes are signed old axes; valid when the map is a symmetry of the shape."""
    perm = np.abs(sq_from_new).argmax(axis=0)
    taper = sq.taper.copy()
    if perm[2] == 2:
        taper = taper[perm[:2]] * sq_from_new[2, 2]  # z -> -z negates the taper
    return Superquadric(sq.scales[perm], sq.exponents, sq.rotation @ sq_from_new, sq.translation, taper)


def exact_relabellings(sq: Superquadric) -> list[Superquadric]:
    """Every relabelling that is an exact symmetry: x/y swaps and z flips, all 24 if e1 == e2 and K == 0."""
    fully_symmetric = sq.exponents[0] == sq.exponents[1] and not np.any(sq.taper)
    return [relabelled(sq, d) for d in _AXIS_MAPS if fully_symmetric or np.abs(d).argmax(axis=0)[2] == 2]


def assert_same_surface(a: Superquadric, b: Superquadric) -> None:
    assert np.abs(a.radial_distance(b.sample(500, rng=0))).max() < SURFACE_TOL
    assert np.abs(b.radial_distance(a.sample(500, rng=1))).max() < SURFACE_TOL


@pytest.mark.parametrize(
    "sq",
    [
        make_sq(),
        make_sq(taper=(0.0, 0.0)),
        make_sq(exponents=(0.8, 0.8), taper=(0.0, 0.0)),
        make_sq(taper=(-0.4, 0.4)),
    ],
)
def test_relabelled_copies_compare_as_identical(sq):
    copies = exact_relabellings(sq)
    assert len(copies) in (8, 24)
    for copy in copies:
        assert_same_surface(sq, copy)
        diff = compare(sq, copy)
        assert diff.shape_error < EXACT_TOL and diff.scale_error < EXACT_TOL
        assert float(diff.taper.sum()) < EXACT_TOL and diff.rotation_angle < 1e-6
        c1, c2 = canonical(sq), canonical(copy)
        assert np.allclose(c1.scales, c2.scales) and np.allclose(c1.taper, c2.taper)
        assert np.allclose(c1.rotation, c2.rotation, atol=1e-9)


def test_canonical_form_is_the_same_surface_and_idempotent():
    sq = make_sq(scales=(0.08, 0.05, 0.03), taper=(0.3, 0.2))
    c = sq.canonical()
    assert_same_surface(sq, c)
    assert c.scales[0] <= c.scales[1]
    assert c.taper.sum() <= 0.0
    again = c.canonical()
    assert np.array_equal(again.scales, c.scales) and np.allclose(again.rotation, c.rotation)
    fully = canonical(make_sq(scales=(0.08, 0.05, 0.03), exponents=(0.7, 0.7), taper=(0, 0)))
    assert np.all(np.diff(fully.scales) >= 0)


def test_comparison_terms_are_the_l1_differences_and_symmetric():
    a = make_sq(scales=(0.02, 0.05, 0.09), exponents=(0.4, 1.2), taper=(0, 0))
    b = make_sq(scales=(0.03, 0.06, 0.12), exponents=(0.5, 1.0), taper=(0, 0))
    diff = compare(a, b)
    assert isinstance(diff, SQDifference)
    assert np.allclose(diff.shape, [0.1, 0.2]) and np.isclose(diff.shape_error, 0.3)
    assert np.allclose(diff.scale, [0.01, 0.01, 0.03]) and np.isclose(diff.scale_error, 0.05)
    back = compare(b, a)
    assert np.isclose(back.shape_error, diff.shape_error) and np.isclose(back.scale_error, diff.scale_error)


def test_rotation_angle_is_geodesic_and_ignores_symmetries():
    a = make_sq(scales=(0.02, 0.05, 0.09), taper=(0, 0))
    turn = np.eye(4)
    turn[:3, :3] = matrix_from_euler_zyx((0.2, 0.0, 0.0))
    turned = a.transformed(turn)
    # Turning about the world z axis by 0.2 rad changes the frame by a 0.2 rad geodesic angle.
    assert np.isclose(
        compare(a, Superquadric(a.scales, a.exponents, turned.rotation, a.translation)).rotation_angle, 0.2
    )
    # A round cross-section (a1 = a2, e2 = 1) is symmetric about z: only the z axes count.
    round_ = make_sq(scales=(0.04, 0.04, 0.09), exponents=(0.5, 1.0), taper=(0, 0))
    spun = Superquadric(
        round_.scales,
        round_.exponents,
        round_.rotation @ matrix_from_euler_zyx((0.7, 0, 0)),
        round_.translation,
    )
    assert compare(round_, spun).rotation_angle < 1e-9


def test_near_equivalent_45_degree_form_is_matched():
    a = Superquadric.from_params((0.05, 0.055, 0.08), (0.6, 0.2))
    form = _forms(a)[-1]
    b = Superquadric(form.scales, form.exponents, form.rotation, a.translation, form.taper)
    # the two shapes are close but not the same surface...
    assert relative_chamfer(a, b, n=5000, rng=0) < NEAR_EQUIVALENT_CD
    # ... and the comparison takes the matching form, not the raw exponents (|1.8 - 0.2| = 1.6).
    diff = compare(a, b)
    assert diff.shape_error < 1e-9 and diff.scale[2] < 1e-12


def test_compare_matrix_equals_pairwise_comparison():
    refs = [make_sq(), make_sq(scales=(0.05, 0.05, 0.2), exponents=(0.3, 1.0), taper=(0, 0))]
    parts = [make_sq(scales=(0.04, 0.03, 0.1)), make_sq(exponents=(1.0, 1.0), taper=(0, 0)), refs[1]]
    shape, scale = compare_matrix(refs, parts)
    assert shape.shape == scale.shape == (2, 3)
    for i, r in enumerate(refs):
        for j, p in enumerate(parts):
            d = compare(r, p)
            assert np.isclose(shape[i, j], d.shape_error) and np.isclose(scale[i, j], d.scale_error)
    assert shape[1, 2] == 0.0 and scale[1, 2] == 0.0


PROPORTION_RTOL = 0.05
"""Relative difference of the proportion scales of a shape and its 45-degree near-equivalent form: the
factor c(e2) c(2 - e2) of the forward and backward maps is 1 at e2 = 0 and 1 and at most 1.03 between."""


@pytest.mark.parametrize("e2", [0.1, 0.4, 0.8])
def test_a_prism_and_its_45_degree_diamond_have_the_same_proportions(e2):
    square = make_sq(scales=(0.02, 0.021, 0.05), exponents=(0.1, e2), taper=(0.0, 0.0))
    form = _forms(square)[-1]  # the same prism turned 45 degrees about its axis: e2' = 2 - e2 > 1
    diamond = Superquadric(form.scales, form.exponents, form.rotation, square.translation, form.taper)
    assert diamond.exponents[1] > 1.0
    assert relative_chamfer(square, diamond, n=5000, rng=0) < NEAR_EQUIVALENT_CD  # the same shape ...
    expected = np.sort(canonical(square).scales)
    # ... so the same proportions, although its raw scales are up to sqrt 2 larger across
    np.testing.assert_allclose(np.sort(proportion_scales(diamond)), expected, rtol=PROPORTION_RTOL)
    np.testing.assert_allclose(proportion_scales(square), canonical(square).scales, rtol=EXACT_TOL)


def test_proportions_of_an_oblong_section_are_its_own_scales():
    oblong = make_sq(scales=(0.01, 0.04, 0.05), exponents=(0.3, 1.6), taper=(0.0, 0.0))  # a1/a2 < 0.6
    np.testing.assert_allclose(proportion_scales(oblong), canonical(oblong).scales, rtol=EXACT_TOL)


#: Proportion scales either side of e2 = 1 differ by at most this (relative): they are continuous there.
CONTINUITY_RTOL = 0.01


@pytest.mark.parametrize("ratio", [0.7, 0.8, 0.95])
def test_proportions_are_continuous_across_e2_equal_1(ratio):
    """A rod fitted at e2 = 0.999 or 1.001 is the same rod; a jump here made the handle's proportions (and
    the ranking) depend on the fit's random start."""
    below, above = (
        make_sq(scales=(0.01 * ratio, 0.01, 0.17), exponents=(0.1, e2), taper=(0.0, 0.0))
        for e2 in (0.999, 1.001)
    )
    np.testing.assert_allclose(
        np.sort(proportion_scales(below)), np.sort(proportion_scales(above)), rtol=CONTINUITY_RTOL
    )
