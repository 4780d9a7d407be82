"""The Superquadric value type: validation, stable inside-outside function, sampling, meshing, volume, poses."""

import json

import numpy as np
import pytest

from toolmacgyver.errors import InputError
from toolmacgyver.superquadric import Superquadric, chamfer_distance, sample_surface, volume_iou
from toolmacgyver.superquadric._rotation import (
    euler_zyx_from_matrix,
    matrix_from_euler_zyx,
    matrix_from_quat_wxyz,
    quat_wxyz_from_matrix,
    so3_exp,
    so3_exp_and_right_jacobian,
    so3_log,
)

SURFACE_TOL = 1e-9
"""|F - 1| and |radial distance| [m] of exact surface samples (rounding only)."""
VOLUME_RTOL = 0.01
"""Relative volume error allowed for a fine mesh or a Monte Carlo estimate."""
AREA_SHARE_TOL = 0.01
"""Absolute error allowed for the share of samples on a face of a box-like SQ (200,000 samples)."""
ROTATION_TOL = 1e-12


def make_sq(**overrides) -> Superquadric:
    params = dict(
        scales=(0.03, 0.05, 0.08),
        exponents=(0.6, 1.3),
        euler_zyx=(0.3, -0.4, 1.1),
        translation=(0.1, -0.2, 0.3),
        taper=(0.3, -0.2),
    )
    params.update(overrides)
    return Superquadric.from_params(params.pop("scales"), params.pop("exponents"), **params)


@pytest.mark.parametrize(
    ("field", "value", "match"),
    [
        ("scales", (0.1, -0.1, 0.1), "scales must be > 0"),
        ("scales", (0.1, 0.1), "scales must have 3 entries"),
        ("scales", (0.1, np.nan, 0.1), "scales must be finite"),
        ("exponents", (0.05, 1.0), r"exponents must lie in \[0.1, 2.0\]"),
        ("exponents", (1.0, 2.5), r"exponents must lie in \[0.1, 2.0\]"),
        ("taper", (1.5, 0.0), r"taper must satisfy \|K\| <= 1"),
        ("translation", (0.0, 0.0, np.inf), "translation must be finite"),
        ("rotation", np.diag([1.0, 1.0, -1.0]), "det \\+1"),
        ("rotation", 2.0 * np.eye(3), "orthonormal"),
        ("rotation", np.eye(2), r"\(3, 3\) matrix"),
        ("scales", "abc", "scales must be 3 numbers"),
    ],
)
def test_invalid_fields_are_refused(field, value, match):
    fields = dict(scales=(0.1, 0.2, 0.3), exponents=(1.0, 1.0), rotation=np.eye(3), translation=np.zeros(3))
    fields[field] = value
    with pytest.raises(InputError, match=match):
        Superquadric(**fields)


def test_from_params_refuses_two_rotations_and_a_zero_quaternion():
    with pytest.raises(InputError, match="at most one of"):
        Superquadric.from_params((1, 1, 1), (1, 1), quat_wxyz=(1, 0, 0, 0), euler_zyx=(0, 0, 0))
    with pytest.raises(InputError, match="non-zero"):
        Superquadric.from_params((1, 1, 1), (1, 1), quat_wxyz=(0, 0, 0, 0))


def test_fields_are_read_only():
    sq = make_sq()
    with pytest.raises(ValueError, match="read-only"):
        sq.scales[0] = 1.0
    with pytest.raises(AttributeError):
        sq.scales = np.ones(3)


def test_rotation_conventions_round_trip():
    rng = np.random.default_rng(3)
    for _ in range(20):
        rotation = matrix_from_quat_wxyz(rng.normal(size=4))
        q = quat_wxyz_from_matrix(rotation)
        assert q[0] >= 0.0
        assert np.allclose(matrix_from_quat_wxyz(q), rotation, atol=ROTATION_TOL)
        assert np.allclose(matrix_from_euler_zyx(euler_zyx_from_matrix(rotation)), rotation, atol=1e-10)
        assert np.allclose(so3_exp(so3_log(rotation)), rotation, atol=1e-10)
    yaw = 0.7  # Rz(yaw) Ry(0) Rx(0) turns x towards y
    assert np.allclose(matrix_from_euler_zyx((yaw, 0.0, 0.0)) @ [1, 0, 0], [np.cos(yaw), np.sin(yaw), 0])


def test_right_jacobian_matches_finite_differences():
    rng = np.random.default_rng(4)
    w = rng.normal(size=(1, 3))
    exp_w, jr = so3_exp_and_right_jacobian(w)
    h = 1e-7
    for k in range(3):
        step = np.zeros((1, 3))
        step[0, k] = h
        # exp(w + h e_k) ~= exp(w) exp([Jr h e_k]x)
        rel = exp_w[0].T @ so3_exp(w + step)[0]
        assert np.allclose(so3_log(rel) / h, jr[0][:, k], atol=1e-6)


def test_samples_lie_on_the_surface():
    sq = make_sq()
    points = sq.sample(5000, rng=np.random.default_rng(1))
    assert points.shape == (5000, 3)
    assert np.abs(sq.inside_outside(points) - 1.0).max() < SURFACE_TOL
    assert np.abs(sq.radial_distance(points)).max() < SURFACE_TOL


def test_sampling_is_uniform_by_area():
    # A sphere: by Archimedes, z of area-uniform samples is uniform on [-1, 1].
    sphere = Superquadric.from_params((1, 1, 1), (1, 1))
    z = sphere.sample(100_000, rng=np.random.default_rng(2))[:, 2]
    counts, _ = np.histogram(z, bins=10, range=(-1, 1))
    assert np.abs(counts / 10_000 - 1.0).max() < 0.05
    # A near-box: the share of samples per pair of faces follows the face areas.
    box = Superquadric.from_params((0.3, 0.5, 0.8), (0.1, 0.1))
    p = box.sample(200_000, rng=np.random.default_rng(3))
    face = np.argmax(np.abs(p) / box.scales, axis=1)
    areas = np.array([0.5 * 0.8, 0.3 * 0.8, 0.3 * 0.5])
    assert np.abs(np.bincount(face) / len(p) - areas / areas.sum()).max() < AREA_SHARE_TOL


def test_sampling_is_seeded_and_validates_its_count():
    sq = make_sq()
    assert np.array_equal(sq.sample(100, rng=7), sq.sample(100, rng=7))
    assert sample_surface(sq, 0, rng=0).shape == (0, 3)
    with pytest.raises(InputError, match="number of samples"):
        sq.sample(-1, rng=0)
    with pytest.raises(InputError, match="number of samples"):
        sq.sample(2.5, rng=0)


@pytest.mark.parametrize(
    ("exponents", "taper"), [((1.0, 1.0), (0.0, 0.0)), ((0.1, 0.1), (0.0, 0.0)), ((1.8, 0.4), (0.5, -0.5))]
)
def test_mesh_is_watertight_and_encloses_the_closed_form_volume(exponents, taper):
    sq = make_sq(exponents=exponents, taper=taper)
    mesh = sq.to_mesh(resolution=64)
    assert mesh.is_watertight and mesh.is_winding_consistent
    assert mesh.volume > 0  # outward winding
    assert abs(mesh.volume / sq.volume - 1.0) < VOLUME_RTOL
    assert np.abs(sq.radial_distance(mesh.vertices)).max() < SURFACE_TOL
    with pytest.raises(InputError, match="resolution"):
        sq.to_mesh(resolution=2)


def test_closed_form_volume_matches_monte_carlo_with_taper():
    sq = make_sq(exponents=(0.7, 1.4), taper=(0.6, 0.8), euler_zyx=(0, 0, 0), translation=(0, 0, 0))
    rng = np.random.default_rng(5)
    half = sq.scales * np.array([1.0 + abs(sq.taper[0]), 1.0 + abs(sq.taper[1]), 1.0])
    samples = rng.uniform(-half, half, size=(400_000, 3))
    inside = np.mean(sq.log_inside_outside(samples) < 0.0)
    assert abs(inside * np.prod(2 * half) / sq.volume - 1.0) < VOLUME_RTOL
    assert volume_iou(sq, sq, rng=0) == 1.0


def test_inside_outside_is_stable_for_extreme_inputs():
    sq = make_sq(exponents=(0.1, 0.1), taper=(1.0, -1.0))
    centre, far = sq.translation, sq.translation + 1e4
    points = np.array([centre, far, centre + sq.rotation[:, 0] * 1e-300, centre + sq.rotation[:, 2] * 0.08])
    log_f = sq.log_inside_outside(points)
    assert np.all(np.isfinite(log_f)) and np.all(np.isfinite(sq.radial_distance(points)))
    assert log_f[0] < -50 and log_f[1] > 50  # far inside at the centre, far outside far away
    assert np.isfinite(sq.inside_outside(points)).all()
    assert sq.radial_distance(points[:1])[0] == -0.03  # the centre: -min(a)
    assert -0.08 < sq.radial_distance(points[2:3])[0] < 0.0  # next to the centre: inside


def test_radial_distance_is_the_ray_distance_without_taper():
    sq = make_sq(taper=(0.0, 0.0))
    rng = np.random.default_rng(6)
    surface = sq.sample(200, rng=rng)
    stretch = rng.uniform(0.3, 3.0, size=(200, 1))
    points = sq.translation + stretch * (surface - sq.translation)
    expected = (stretch[:, 0] - 1.0) * np.linalg.norm(surface - sq.translation, axis=1)
    assert np.allclose(sq.radial_distance(points), expected, atol=1e-12)


def test_transformed_moves_the_surface():
    sq = make_sq()
    rotation = matrix_from_euler_zyx((1.0, 0.2, -0.3))
    world_from_other = np.eye(4)
    world_from_other[:3, :3], world_from_other[:3, 3] = rotation, (1.0, 2.0, 3.0)
    moved = sq.transformed(world_from_other)
    points = sq.sample(500, rng=0) @ rotation.T + world_from_other[:3, 3]
    assert np.abs(moved.radial_distance(points)).max() < SURFACE_TOL
    assert np.allclose(moved.world_from_sq, world_from_other @ sq.world_from_sq)
    with pytest.raises(InputError, match="rigid"):
        sq.transformed(np.diag([2.0, 1.0, 1.0, 1.0]))
    with pytest.raises(InputError, match=r"\(4, 4\)"):
        sq.transformed(np.eye(3))


def test_dict_round_trip_is_json_ready():
    sq = make_sq()
    data = json.loads(json.dumps(sq.to_dict()))
    assert set(data) == {"scales", "exponents", "taper", "quat_wxyz", "translation"}
    back = Superquadric.from_dict(data)
    assert np.allclose(back.rotation, sq.rotation, atol=ROTATION_TOL)
    for name in ("scales", "exponents", "taper", "translation"):
        assert np.array_equal(getattr(back, name), getattr(sq, name))
    with pytest.raises(InputError, match="lacks"):
        Superquadric.from_dict({"scales": [1, 1, 1]})


def test_chamfer_distance_of_a_cloud_to_itself_is_zero():
    p = make_sq().sample(300, rng=0)
    assert chamfer_distance(p, p) == 0.0
    assert chamfer_distance(p, p + np.array([0.01, 0.0, 0.0])) > 0.0
    with pytest.raises(InputError, match="non-empty"):
        chamfer_distance(p, np.zeros((0, 3)))
