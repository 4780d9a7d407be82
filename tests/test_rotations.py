"""toolmacgyver.rotations: round trips, agreement with MuJoCo's own conversions, the w >= 0 cover, and the
errors for input that is no rotation."""

import subprocess
import sys

import mujoco
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from toolmacgyver import rotations
from toolmacgyver.errors import InputError

#: Round trips and agreements hold to rounding.
ROUND_TRIP_TOL = 1e-12
#: Random rotations compared with MuJoCo's conversions.
N_RANDOM = 200
SEED = 19


def _random_quats(n=N_RANDOM, seed=SEED) -> np.ndarray:
    """(n, 4) unit quaternions (w, x, y, z), uniform over the rotations, both signs of w."""
    q = np.random.default_rng(seed).normal(size=(n, 4))
    return q / np.linalg.norm(q, axis=1, keepdims=True)


def _same_rotation(a, b, tol=ROUND_TRIP_TOL) -> bool:
    """Two quaternions (w, x, y, z) of one rotation (q and -q are)."""
    return min(np.abs(a - b).max(), np.abs(a + b).max()) < tol


@pytest.mark.parametrize("k", range(N_RANDOM))
def test_matrix_conversions_match_mujoco(k):
    """The default arithmetic agrees with MuJoCo's to rounding; ``arithmetic="mujoco"`` is MuJoCo's, bit for bit
    (up to the w >= 0 cover); Shepperd's agrees too."""
    q = _random_quats()[k]
    theirs = np.zeros(9)
    mujoco.mju_quat2Mat(theirs, q)
    np.testing.assert_allclose(rotations.matrix_from_quat(q), theirs.reshape(3, 3), atol=ROUND_TRIP_TOL)
    np.testing.assert_array_equal(rotations.matrix_from_quat(q, arithmetic="mujoco"), theirs.reshape(3, 3))
    mj = np.zeros(4)
    mujoco.mju_mat2Quat(mj, theirs)
    for arithmetic in ("scipy", "mujoco", "shepperd"):
        back = rotations.quat_from_matrix(theirs.reshape(3, 3), arithmetic=arithmetic)
        assert _same_rotation(back, mj) and back[0] >= 0, arithmetic
    np.testing.assert_array_equal(
        rotations.quat_from_matrix(theirs.reshape(3, 3), arithmetic="mujoco"), mj if mj[0] >= 0 else -mj
    )


def test_round_trips_return_the_canonical_cover():
    for q in _random_quats():
        canonical = q if q[0] >= 0 else -q
        for back in (
            rotations.quat_from_matrix(rotations.matrix_from_quat(q)),
            rotations.quat_from_rotvec(rotations.rotvec_from_quat(q)),
            rotations.quat_from_rotation(rotations.rotation_from_quat(q)),
            rotations.quat_from_rotation(rotations.rotation_from_quat(-q)),
            rotations.multiply(q, [1.0, 0.0, 0.0, 0.0]),
        ):
            np.testing.assert_allclose(back, canonical, atol=ROUND_TRIP_TOL)
            assert back[0] >= 0


def test_the_quaternion_order_is_mujocos_at_the_interface():
    half_turn_about_x = rotations.quat_from_axis_angle([1.0, 0.0, 0.0], np.pi)
    np.testing.assert_allclose(half_turn_about_x, [0.0, 1.0, 0.0, 0.0], atol=ROUND_TRIP_TOL)
    quarter_about_z = rotations.quat_from_yaw(np.pi / 2)
    np.testing.assert_allclose(quarter_about_z, [np.sqrt(0.5), 0.0, 0.0, np.sqrt(0.5)], atol=ROUND_TRIP_TOL)
    assert rotations.rotation_from_quat(quarter_about_z).apply([1.0, 0.0, 0.0]) == pytest.approx([0, 1, 0])
    q = _random_quats(5)
    np.testing.assert_array_equal(rotations.wxyz_from_xyzw(rotations.xyzw_from_wxyz(q)), q)
    np.testing.assert_array_equal(rotations.xyzw_from_wxyz(q)[:, 3], q[:, 0])


def test_axis_angle_yaw_and_euler_agree():
    rng = np.random.default_rng(SEED)
    for _ in range(50):
        axis, angle = rng.normal(size=3), rng.uniform(-np.pi, np.pi)
        matrix = rotations.matrix_from_axis_angle(axis, angle)
        np.testing.assert_allclose(
            matrix,
            rotations.matrix_from_quat(rotations.quat_from_axis_angle(axis, angle)),
            atol=ROUND_TRIP_TOL,
        )
        np.testing.assert_allclose(matrix @ axis, axis, atol=ROUND_TRIP_TOL)  # the axis stays put
        yaw = rng.uniform(-np.pi, np.pi)
        np.testing.assert_allclose(
            rotations.matrix_from_yaw(yaw),
            rotations.matrix_from_euler_deg([0.0, 0.0, np.degrees(yaw)]),
            atol=ROUND_TRIP_TOL,
        )
        euler = rng.uniform(-180.0, 180.0, 3)
        np.testing.assert_allclose(
            rotations.matrix_from_quat(rotations.quat_from_euler_deg(euler)),
            rotations.matrix_from_euler_deg(euler),
            atol=ROUND_TRIP_TOL,
        )
        roll, pitch, yaw_deg = euler
        expected = (
            rotations.matrix_from_axis_angle([0, 0, 1], np.radians(yaw_deg))
            @ rotations.matrix_from_axis_angle([0, 1, 0], np.radians(pitch))
            @ rotations.matrix_from_axis_angle([1, 0, 0], np.radians(roll))
        )
        np.testing.assert_allclose(rotations.matrix_from_euler_deg(euler), expected, atol=ROUND_TRIP_TOL)


def test_multiply_is_the_matrix_product():
    a, b = _random_quats(2)
    np.testing.assert_allclose(
        rotations.matrix_from_quat(rotations.multiply(a, b)),
        rotations.matrix_from_quat(a) @ rotations.matrix_from_quat(b),
        atol=ROUND_TRIP_TOL,
    )


def test_the_z_axis_is_turned_onto_the_axis_by_the_shortest_arc():
    rng = np.random.default_rng(SEED)
    for axis in [*rng.normal(size=(50, 3)), [0.0, 0.0, 1.0], [0.0, 0.0, -1.0], [1e-3, 0.0, -1.0]]:
        q = rotations.quat_from_z_axis(axis)
        unit = np.asarray(axis) / np.linalg.norm(axis)
        np.testing.assert_allclose(rotations.matrix_from_quat(q)[:, 2], unit, atol=ROUND_TRIP_TOL)
        turn = 2 * np.arccos(np.clip(q[0], -1, 1))
        assert turn == pytest.approx(np.arccos(np.clip(unit[2], -1, 1)), abs=1e-6)  # no more than needed
    np.testing.assert_array_equal(rotations.quat_from_z_axis([0, 0, -2.0]), [0.0, 1.0, 0.0, 0.0])  # about x


def test_align_vectors_recovers_a_rotation_and_weights_the_first_pair():
    rng = np.random.default_rng(SEED)
    truth = Rotation.random(random_state=SEED).as_matrix()
    sources = rng.normal(size=(2, 3))
    np.testing.assert_allclose(
        rotations.align_vectors(sources @ truth.T, sources), truth, atol=ROUND_TRIP_TOL
    )
    targets = np.array([[0.0, 0.0, -1.0], [0.0, 1.0, 0.3]])  # not at the sources' angle
    sources = np.array([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])
    heavy = rotations.align_vectors(targets, sources, weights=[10.0, 1.0])
    light = rotations.align_vectors(targets, sources, weights=[1.0, 10.0])
    first = lambda m: np.arccos(np.clip(m @ sources[0] @ targets[0], -1, 1))  # noqa: E731
    assert first(heavy) < first(light)


def test_a_camera_looks_at_its_target_with_its_minus_z_axis():
    rng = np.random.default_rng(SEED)
    for _ in range(50):
        position, target = rng.normal(size=3), rng.normal(size=3)
        camera = rotations.matrix_from_quat(rotations.look_at(position, target))
        view = (target - position) / np.linalg.norm(target - position)
        np.testing.assert_allclose(-camera[:, 2], view, atol=ROUND_TRIP_TOL)
        if abs(view[2]) <= 0.99:  # the image's up is on the world's up side (else +x: below)
            assert camera[:, 1] @ [0.0, 0.0, 1.0] >= -ROUND_TRIP_TOL
    overhead = rotations.matrix_from_quat(rotations.look_at([0.0, 0.0, 1.0], [0.0, 0.0, 0.0]))
    np.testing.assert_allclose(overhead[:, 1], [1.0, 0.0, 0.0], atol=ROUND_TRIP_TOL)  # vertical: up is +x


@pytest.mark.parametrize(
    ("call", "match"),
    [
        (lambda: rotations.matrix_from_quat([0.0, 0.0, 0.0, 0.0]), "quat_wxyz must be non-zero"),
        (lambda: rotations.matrix_from_quat([1.0, np.nan, 0.0, 0.0]), "quat_wxyz must be finite"),
        (lambda: rotations.matrix_from_quat([1.0, 0.0, 0.0]), r"quat_wxyz must have shape \(4,\)"),
        (lambda: rotations.rotation_from_quat("wxyz"), "quat_wxyz must"),
        (lambda: rotations.quat_from_matrix(np.diag([np.inf, 1.0, 1.0])), "rotation matrix must be finite"),
        (lambda: rotations.quat_from_matrix(np.eye(4)), r"shape \(3, 3\)"),
        (lambda: rotations.quat_from_matrix(np.diag([1.0, 1.0, -1.0])), "proper rotation"),
        (lambda: rotations.quat_from_rotvec([0.0, np.inf, 0.0]), "rotation vector must be finite"),
        (lambda: rotations.matrix_from_axis_angle([0.0, 0.0, 0.0], 1.0), "axis must be non-zero"),
        (lambda: rotations.quat_from_axis_angle([0.0, 0.0, 1.0], np.nan), "angle must be finite"),
        (lambda: rotations.quat_from_z_axis([0.0, 0.0, 0.0]), "axis must be non-zero"),
        (lambda: rotations.matrix_from_euler_deg([0.0, np.nan, 0.0]), "euler_deg must be finite"),
        (lambda: rotations.quat_from_euler_deg([0.0, 0.0]), "euler_deg must have shape"),
        (lambda: rotations.align_vectors(np.ones((2, 3)), np.ones((3, 3))), "one shape"),
        (lambda: rotations.align_vectors(np.zeros((2, 3)), np.ones((2, 3))), "non-zero"),
        (lambda: rotations.look_at([1.0, 2.0, 3.0], [1.0, 2.0, 3.0]), "its own position"),
        (lambda: rotations.xyzw_from_wxyz(np.zeros((2, 3))), "4 components"),
        (lambda: rotations.quat_from_rotation(np.eye(3)), "single scipy Rotation"),
        (lambda: rotations.quat_from_matrix(np.eye(3), arithmetic="numpy"), "arithmetic must be one of"),
        (
            lambda: rotations.matrix_from_quat([1, 0, 0, 0], arithmetic="shepperd"),
            "arithmetic must be one of",
        ),
        (lambda: rotations.quat_from_rotation(Rotation.random(3, random_state=0)), "single scipy Rotation"),
    ],
)
def test_input_that_is_no_rotation_is_an_input_error(call, match):
    with pytest.raises(InputError, match=match):
        call()


def test_importable_without_robosuite_or_mujoco():
    code = "import sys, toolmacgyver.rotations; print('robosuite' in sys.modules or 'mujoco' in sys.modules)"
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert result.stdout.strip() == "False"
