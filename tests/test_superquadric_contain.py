"""A complete (or one-sided, as on a table) cloud contains its superquadric: toolmacgyver.superquadric._contain."""

from __future__ import annotations

import numpy as np
import pytest

from toolmacgyver.planner.inputs import PART_FIT
from toolmacgyver.superquadric import Superquadric, _contain, _implicit, fit

BOX_TOL = 0.015
"""The box of a clean cloud of a box matches the box's faces within this fraction of its largest extent (the
principal axes of 4,000 samples are a degree or so off the box's, and the percentiles trim a few points)."""
SPAN_RTOL = 0.02
"""A spanned SQ's extent along an axis matches the cloud's within this fraction."""
LENGTH_RTOL = 0.06
"""A rod seen on a table (sides and top, ends sparse), fitted as the planner fits parts, is fitted this close
to its length (measured within 4% at seeds 0-5; without the containment one was 17% too long)."""
ROD_HALF = np.array([0.11, 0.012, 0.012])
"""The rod: the hammer scene's handle, 22 x 2.4 x 2.4 cm."""


def _faces(
    half: np.ndarray, n: int, rng: np.random.Generator, *, end_share: float, bottom: bool
) -> np.ndarray:
    """(n, 3) points on the faces of an axis-aligned box of half extents ``half``, uniform by area, the two
    faces across x at ``end_share`` of their area's share, the face at -z only with ``bottom``."""
    faces = []
    for axis in range(3):
        for sign in (-1.0, 1.0):
            if axis == 2 and sign < 0 and not bottom:
                continue
            others = [i for i in range(3) if i != axis]
            area = 4.0 * half[others[0]] * half[others[1]] * (end_share if axis == 0 else 1.0)
            faces.append((axis, sign, others, area))
    areas = np.array([f[3] for f in faces])
    counts = rng.multinomial(n, areas / areas.sum())
    points = []
    for (axis, sign, others, _), m in zip(faces, counts, strict=True):
        p = np.zeros((m, 3))
        p[:, axis] = sign * half[axis]
        for o in others:
            p[:, o] = rng.uniform(-half[o], half[o], m)
        points.append(p)
    return np.vstack(points)


def test_the_overreach_is_how_far_a_surface_leaves_the_box_over_its_largest_half_extent():
    axes, lo, hi = np.eye(3), np.array([-2.0, -1.0, -0.5]), np.array([2.0, 1.0, 0.5])
    inside = np.random.default_rng(0).uniform(lo, hi, (100, 3))
    assert _contain.overreach(inside, axes, lo, hi) == 0.0
    beyond = np.vstack([inside, [[0.0, 1.6, 0.0]]])  # 0.6 past the face at y = 1, the largest half extent 2
    assert _contain.overreach(beyond, axes, lo, hi) == pytest.approx(0.3)


@pytest.mark.parametrize("seed", [0, 1])
def test_the_box_of_a_cloud_is_its_extent_and_as_deep_again_on_a_hidden_side(seed):
    from scipy.spatial.transform import Rotation

    rng = np.random.default_rng(seed)
    half = np.array([0.1, 0.03, 0.01])
    rotation = Rotation.random(random_state=seed).as_matrix()
    cloud = _faces(half, 4000, rng, end_share=1.0, bottom=True) @ rotation.T
    axes, lo, hi = _contain.principal_box(cloud)
    assert np.abs(axes.T @ rotation).max(axis=1) == pytest.approx(np.ones(3), abs=1e-3)
    tol = BOX_TOL * 2.0 * half.max()
    assert hi - lo == pytest.approx(2.0 * half, abs=tol)
    # seen from the side of the thin axis' +z face: the box reaches as far again beyond the -z face
    hidden = -rotation[:, 2]
    _, lo_h, hi_h = _contain.principal_box(cloud, hidden)
    assert sorted(hi_h - lo_h) == pytest.approx(sorted(2.0 * half * [1.0, 1.0, 2.0]), abs=2 * tol)


def _theta(scales, centre, exponents=(0.1, 0.1), taper=(0.0, 0.0)) -> np.ndarray:
    theta = np.zeros(_implicit.N_PARAMS)
    theta[_implicit.SLICE_LOG_SCALES] = np.log(scales)
    theta[_implicit.SLICE_EXPONENTS] = exponents
    theta[_implicit.SLICE_TAPER] = taper
    theta[_implicit.SLICE_TRANSLATION] = centre
    return theta


@pytest.mark.parametrize("taper", [(0.0, 0.0), (0.4, -0.2)])
def test_an_sq_spanned_to_its_cloud_has_the_cloud_s_extent_and_centre(taper):
    rng = np.random.default_rng(3)
    cloud = _faces(ROD_HALF, 3000, rng, end_share=1.0, bottom=True) + np.array([0.01, 0.0, 0.0])
    # three times too long, off centre along its length; tapered along its z (the rod's y)
    rotation = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, -1.0, 0.0]])  # SQ x, y, z = rod x, -z, y
    theta = _theta([3 * ROD_HALF[0], ROD_HALF[2], ROD_HALF[1]], [0.05, 0.0, 0.0], taper=taper)
    sq = Superquadric(
        scales=np.exp(theta[_implicit.SLICE_LOG_SCALES]),
        exponents=np.asarray(theta[_implicit.SLICE_EXPONENTS]),
        rotation=rotation,
        translation=theta[_implicit.SLICE_TRANSLATION],
        taper=np.asarray(taper),
    )
    spanned = _contain.span(theta, rotation, sq.sample(2048, rng=0), cloud, hidden=None)
    out = Superquadric(
        scales=np.exp(spanned[_implicit.SLICE_LOG_SCALES]),
        exponents=sq.exponents,
        rotation=rotation,
        translation=spanned[_implicit.SLICE_TRANSLATION],
        taper=sq.taper,
    )
    extent = np.ptp(out.sample(4096, rng=1), axis=0)
    assert extent == pytest.approx(2.0 * ROD_HALF, rel=SPAN_RTOL)
    assert out.translation == pytest.approx([0.01, 0.0, 0.0], abs=SPAN_RTOL * ROD_HALF[0])
    # seen from above (the hidden side down, along the SQ's y): that axis is left as it was fitted
    kept = _contain.span(theta, rotation, sq.sample(2048, rng=0), cloud, hidden=np.array([0.0, 0.0, -1.0]))
    assert kept[1] == theta[1]
    assert np.exp(kept[0]) == pytest.approx(np.exp(spanned[0]), rel=SPAN_RTOL)


@pytest.mark.parametrize("seed", range(6))
def test_a_rod_seen_on_a_table_is_fitted_its_own_length(seed):
    # the failure the radial residual allows: the few points on the end faces are the robust loss's outliers
    # once the SQ runs past them, and the sides fit as well whatever its length
    rng = np.random.default_rng(seed)
    cloud = _faces(ROD_HALF, 2000, rng, end_share=0.02, bottom=False)
    cloud += rng.normal(scale=0.0005, size=cloud.shape)
    sq = fit(cloud, rng=0, options=PART_FIT).superquadric
    local = sq.sample(4096, rng=0) @ np.eye(3)
    assert np.ptp(local[:, 0]) == pytest.approx(2.0 * ROD_HALF[0], rel=LENGTH_RTOL)


def test_a_flying_pixel_is_isolated_and_bounds_nothing():
    from scipy.spatial import cKDTree

    rng = np.random.default_rng(4)
    cloud = np.vstack([_faces(ROD_HALF, 1000, rng, end_share=1.0, bottom=True), [[0.0, 0.0, 0.2]]])
    _, neighbours = cKDTree(cloud).query(cloud, k=8)
    kept = _contain.not_isolated(cloud, neighbours)
    assert not kept[-1] and kept[:-1].mean() > 0.99
    _, lo, hi = _contain.principal_box(cloud[kept])
    assert (hi - lo).max() == pytest.approx(2.0 * ROD_HALF.max(), rel=BOX_TOL)
