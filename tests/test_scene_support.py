"""Support-plane completion of single-view part clouds: footprint on the table, walls along its outline."""

import numpy as np
import pytest

from toolmacgyver.errors import InputError
from toolmacgyver.segmentation import Plane, complete_on_support

#: Added points lie on or above the plane within this distance [m].
ON_PLANE_TOL = 1e-9
SPACING = 0.005


def _box_top(rng):
    """The visible top (z = 0.83) of a 10 x 4 cm box resting on the table z = 0.8."""
    return np.column_stack(
        [rng.uniform(-0.05, 0.05, 2000), rng.uniform(-0.02, 0.02, 2000), np.full(2000, 0.83)]
    )


def test_footprint_and_walls_close_the_part_down_to_the_table():
    rng = np.random.default_rng(4)
    top = _box_top(rng)
    plane = Plane(np.array([0.0, 0.0, 1.0]), 0.8)
    completed = complete_on_support(top, plane, spacing=SPACING)
    added = completed[len(top) :]
    assert np.allclose(completed[: len(top)], top)
    heights = plane.signed_distance(added)
    assert heights.min() > -ON_PLANE_TOL and heights.max() < 0.03 + ON_PLANE_TOL  # between table and top
    footprint = added[np.abs(heights) < ON_PLANE_TOL]
    walls = added[heights > ON_PLANE_TOL]
    assert len(footprint) > 100 and len(walls) > 100
    lo, hi = top[:, :2].min(axis=0), top[:, :2].max(axis=0)
    assert np.all(added[:, :2] >= lo - ON_PLANE_TOL) and np.all(added[:, :2] <= hi + ON_PLANE_TOL)
    # walls stand on the outline: none in the footprint's interior
    interior = np.all((walls[:, :2] > lo + 2 * SPACING) & (walls[:, :2] < hi - 2 * SPACING), axis=1)
    assert not interior.any()


def test_tilted_plane_builds_along_its_normal():
    normal = np.array([0.0, np.sin(0.2), np.cos(0.2)])
    plane = Plane(normal, 0.5)
    rng = np.random.default_rng(5)
    points = rng.uniform(-0.03, 0.03, (500, 3)) + 0.6 * normal  # a blob about 0.1 m above the plane
    added = complete_on_support(points, plane, spacing=SPACING)[len(points) :]
    heights = plane.signed_distance(added)
    assert heights.min() > -ON_PLANE_TOL
    assert heights.max() <= plane.signed_distance(points).max() + ON_PLANE_TOL


@pytest.mark.parametrize(
    ("points", "spacing", "match"),
    [
        (np.zeros((0, 3)), 0.005, "non-empty"),
        (np.full((3, 3), np.nan), 0.005, "NaN"),
        (np.zeros((3, 2)), 0.005, r"\(n, 3\)"),
        (np.zeros((3, 3)), -1.0, "spacing"),
    ],
)
def test_bad_input_is_a_clear_error(points, spacing, match):
    with pytest.raises(InputError, match=match):
        complete_on_support(points, Plane(np.array([0.0, 0.0, 1.0]), 0.0), spacing=spacing)
