"""The shared argument checks (toolmacgyver._checks): what each accepts, what it refuses, and that a refusal is
an InputError naming the argument and what would be valid."""

from __future__ import annotations

import math
from fractions import Fraction

import numpy as np
import pytest

from toolmacgyver import _checks as checks
from toolmacgyver.errors import InputError, ToolMacgyverError

# -- predicates --------------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "value", [0, -3, 2.5, math.inf, math.nan, np.float32(1.5), np.int64(4), Fraction(1, 3)]
)
def test_is_number_accepts_real_numbers(value):
    assert checks.is_number(value)


@pytest.mark.parametrize("value", [True, np.bool_(False), "1", None, 1j, [1.0], np.array([1.0])])
def test_is_number_refuses_bools_strings_and_arrays(value):
    assert not checks.is_number(value)


@pytest.mark.parametrize("value", [0, -7, np.int32(3), np.uint8(200)])
def test_is_integer_accepts_integers(value):
    assert checks.is_integer(value)


@pytest.mark.parametrize("value", [True, np.bool_(True), 1.0, np.float64(2.0), "3", None])
def test_is_integer_refuses_bools_floats_and_strings(value):
    assert not checks.is_integer(value)


@pytest.mark.parametrize(
    ("bounds", "text"),
    [
        ({}, ""),
        ({"gt": 0}, "> 0"),
        ({"ge": 0.5}, ">= 0.5"),
        ({"lt": 1}, "< 1"),
        ({"ge": 0, "le": 2}, ">= 0 and <= 2"),
    ],
)
def test_bounds_text_says_the_bounds(bounds, text):
    assert checks.bounds_text(**bounds) == text


def test_in_bounds_holds_every_bound_given():
    assert checks.in_bounds(1.0) and checks.in_bounds(1.0, gt=0, le=1)
    assert not checks.in_bounds(0.0, gt=0) and not checks.in_bounds(1.0, lt=1)
    assert checks.in_bounds(0.0, ge=0) and not checks.in_bounds(-1e-12, ge=0)


# -- numbers -----------------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("value", "expected"), [(0.05, 0.05), (3, 3.0), ("1e-3", 1e-3), (np.float32(2), 2.0)]
)
def test_positive_accepts_what_float_takes_above_zero(value, expected):
    assert checks.positive(value, "dt") == expected


def test_positive_takes_infinity_unless_finite_is_asked():
    assert checks.positive(math.inf, "speed") == math.inf
    with pytest.raises(InputError, match=r"^speed must be finite and > 0, got inf$"):
        checks.positive(math.inf, "speed", finite=True)


@pytest.mark.parametrize(
    ("value", "kwargs", "message"),
    [
        (0.0, {"unit": "s"}, r"^dt must be > 0 \[s\], got 0\.0$"),
        (-1, {}, r"^dt must be > 0, got -1$"),
        (math.nan, {}, r"^dt must be > 0, got nan$"),
        ("fast", {"unit": "s"}, r"^dt must be a number > 0 \[s\], got 'fast'$"),
        (None, {}, r"^dt must be a number > 0, got None$"),
        (-1.0, {"finite": True}, r"^dt must be finite and > 0, got -1\.0$"),
    ],
)
def test_positive_refuses_zero_negatives_nan_and_non_numbers(value, kwargs, message):
    with pytest.raises(InputError, match=message):
        checks.positive(value, "dt", **kwargs)


def test_non_negative_accepts_zero_and_refuses_negatives():
    assert checks.non_negative(0, "damping") == 0.0 and checks.non_negative("2", "damping") == 2.0
    with pytest.raises(InputError, match=r"^damping must be >= 0, got -0\.1$"):
        checks.non_negative(-0.1, "damping")
    with pytest.raises(InputError, match=r"^damping must be a number >= 0, got \[1\]$"):
        checks.non_negative([1], "damping")
    with pytest.raises(InputError, match=r"^Weights\.shape must be finite and >= 0, got inf$"):
        checks.non_negative(math.inf, "Weights.shape", finite=True)


def test_at_least_takes_what_int_takes():
    assert checks.at_least(3, "iterations", 1) == 3
    assert checks.at_least(2.7, "iterations", 1) == 2  # int() truncates
    assert checks.at_least("0", "iterations", 0) == 0
    with pytest.raises(InputError, match=r"^iterations must be >= 1, got 0$"):
        checks.at_least(0, "iterations", 1)
    with pytest.raises(InputError, match=r"^iterations must be an integer >= 1, got 'many'$"):
        checks.at_least("many", "iterations", 1)
    with pytest.raises(InputError, match=r"must be an integer >= 1, got inf"):
        checks.at_least(math.inf, "iterations", 1)


def test_integer_is_strict_and_may_be_optional():
    assert checks.integer(4, "top", ge=1) == 4 and isinstance(checks.integer(np.int64(4), "top"), int)
    assert checks.integer(None, "top", ge=1, optional=True) is None
    with pytest.raises(InputError, match=r"^top must be an integer >= 1 or None, got 0$"):
        checks.integer(0, "top", ge=1, optional=True)
    with pytest.raises(InputError, match=r"^top must be an integer >= 1, got 2\.0$"):
        checks.integer(2.0, "top", ge=1)
    with pytest.raises(InputError, match=r"^top must be an integer, got True$"):
        checks.integer(True, "top")
    with pytest.raises(InputError, match=r"^k must be an integer >= 0 and <= 3, got 4$"):
        checks.integer(4, "k", ge=0, le=3)
    with pytest.raises(InputError, match=r"^top must be an integer, got None$"):
        checks.integer(None, "top")


# -- arrays ------------------------------------------------------------------------------------------------


def test_array_returns_a_new_float_array_of_the_shape():
    given = np.eye(3)
    out = checks.array(given, "rotation matrix", (3, 3))
    assert out.dtype == np.float64 and out.shape == (3, 3) and out is not given
    assert checks.array([[1, 2, 3]], "target", (3,)).shape == (3,)  # 1-d: any array of 3 entries


@pytest.mark.parametrize(
    ("value", "shape", "message"),
    [
        ("abc", (3,), r"^target must be a finite array of shape \(3,\), got 'abc'$"),
        ([1.0, 2.0], (3,), r"^target must have shape \(3,\), got shape \(2,\)$"),
        (np.ones(9), (3, 3), r"^target must have shape \(3, 3\), got shape \(9,\)$"),
        ([1.0, math.nan, 0.0], (3,), r"^target must be finite, got \[1\.0, nan, 0\.0\]$"),
    ],
)
def test_array_refuses_other_shapes_and_non_finite_values(value, shape, message):
    with pytest.raises(InputError, match=message):
        checks.array(value, "target", shape)


def test_nonzero_refuses_a_vector_shorter_than_zero_norm():
    np.testing.assert_array_equal(checks.nonzero([0, 0, 2], "axis", 3), [0.0, 0.0, 2.0])
    with pytest.raises(InputError, match=r"^axis must be non-zero, got \[0\.0, 0\.0, 0\.0\]$"):
        checks.nonzero([0, 0, 0], "axis", 3)
    with pytest.raises(InputError, match=r"^quat_wxyz must have shape \(4,\)"):
        checks.nonzero([1, 0, 0], "quat_wxyz", 4)


def test_vector_flattens_and_copies():
    given = np.array([[1.0, 2.0, 3.0]])
    out = checks.vector(given, "Pose.position", 3)
    np.testing.assert_array_equal(out, [1.0, 2.0, 3.0])
    out[0] = 9.0
    assert given[0, 0] == 1.0


@pytest.mark.parametrize(
    ("value", "message"),
    [
        ([0, 0], r"^Pose\.position must be 3 finite numbers, got \[0, 0\]$"),
        ([0, math.inf, 0], r"^Pose\.position must be 3 finite numbers, got \[0, inf, 0\]$"),
        ("xyz", r"^Pose\.position must be 3 numbers, got 'xyz'$"),
    ],
)
def test_vector_refuses_other_sizes_and_non_finite_values(value, message):
    with pytest.raises(InputError, match=message):
        checks.vector(value, "Pose.position", 3)


def test_vector_names_its_entries():
    with pytest.raises(InputError, match=r"^q must be 7 finite joint positions \[rad\], got"):
        checks.vector(np.zeros(3), "q", 7, what="joint positions [rad]")


def test_point_is_a_finite_three_vector_in_metres():
    np.testing.assert_array_equal(checks.point((0.1, 0, 1), "near"), [0.1, 0.0, 1.0])
    with pytest.raises(InputError, match=r"^near must be a world point \(3,\) \[m\] of finite numbers, got"):
        checks.point([0, 0], "near", frame="world")
    with pytest.raises(InputError, match=r"^held_point must be a point \(3,\) \[m\] of finite numbers, got"):
        checks.point([0, math.nan, 0], "held_point")
    with pytest.raises(InputError, match=r"^held_point must be a point"):
        checks.point(object(), "held_point")


def test_direction_is_normalised():
    np.testing.assert_allclose(checks.direction([0, 0, -2], "target_axis"), [0.0, 0.0, -1.0])
    for value in ([0, 0, 0], [1, 0], [1, math.nan, 0], "up"):
        with pytest.raises(InputError, match=r"^target_axis must be a non-zero finite 3-vector, got"):
            checks.direction(value, "target_axis")


def test_points_returns_a_float_cloud_uncopied():
    cloud = np.zeros((5, 3))
    assert checks.points(cloud) is cloud
    assert checks.points([[0, 0, 0]] * 2).dtype == np.float64


@pytest.mark.parametrize(
    ("value", "kwargs", "message"),
    [
        (np.zeros((4, 2)), {}, r"^points must be an \(n, 3\) array, got shape \(4, 2\)$"),
        ([], {"context": "part 'bad'"}, r"^part 'bad': points must be an \(n, 3\) array, got shape \(0,\)$"),
        (
            np.zeros((0, 3)),
            {"name": "a_points", "min_count": 1},
            r"^a_points must be a non-empty \(n, 3\) array, got shape \(0, 3\)$",
        ),
        (
            np.zeros((2, 3)),
            {"min_count": 3},
            r"^points must be an \(n, 3\) array with n >= 3, got shape \(2, 3\)$",
        ),
        ([[1j, 0, 0]], {}, r"^points must be an \(n, 3\) array of numbers: "),
    ],
)
def test_points_refuses_other_shapes(value, kwargs, message):
    with pytest.raises(InputError, match=message):
        checks.points(value, **kwargs)


def test_points_names_the_first_non_finite_row_unless_told_not_to_check():
    cloud = np.zeros((10, 3))
    cloud[[3, 7], 1] = np.nan
    with pytest.raises(
        InputError, match=r"^part 'B': 2 of 10 points are not finite \(NaN or inf\), first at row 3$"
    ):
        checks.points(cloud, context="part 'B'")
    assert checks.points(cloud, finite=False) is cloud


def test_every_refusal_is_an_input_error_and_a_value_error():
    with pytest.raises(InputError) as info:
        checks.vector("nope", "x", 3)
    assert isinstance(info.value, ToolMacgyverError) and isinstance(info.value, ValueError)
