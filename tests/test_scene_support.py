"""Support-plane completion of single-view part clouds."""

import numpy as np
import pytest

from toolmacgyver.errors import InputError
from toolmacgyver.segmentation import Plane, complete_on_support

#: Underside points lie on the plane within this distance [m].
ON_PLANE_TOL = 1e-9


def test_underside_lies_on_the_plane_within_the_footprint():
    rng = np.random.default_rng(4)
    top = np.column_stack([rng.uniform(-0.05, 0.05, 500), rng.uniform(-0.02, 0.02, 500), np.full(500, 0.83)])
    plane = Plane(np.array([0.0, 0.0, 1.0]), 0.8)
    completed = complete_on_support(top, plane)
    added = completed[len(top) :]
    assert np.allclose(completed[: len(top)], top)
    assert len(added) > 0 and np.all(np.abs(plane.signed_distance(added)) < ON_PLANE_TOL)
    assert np.all(added[:, :2].min(axis=0) >= top[:, :2].min(axis=0) - ON_PLANE_TOL)
    assert np.all(added[:, :2].max(axis=0) <= top[:, :2].max(axis=0) + ON_PLANE_TOL)


def test_tilted_plane_projects_along_its_normal():
    normal = np.array([0.0, np.sin(0.2), np.cos(0.2)])
    plane = Plane(normal, 0.5)
    points = np.array([[0.0, 0.0, 1.0], [0.1, 0.0, 1.2]])
    added = complete_on_support(points, plane, spacing=1e-4)[2:]
    assert np.all(np.abs(plane.signed_distance(added)) < ON_PLANE_TOL)
    # each projection differs from its point only along the normal
    offsets = points - added
    assert np.allclose(np.cross(offsets, normal), 0.0, atol=1e-12)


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
