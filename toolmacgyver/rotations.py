"""Rotations in MuJoCo's quaternion order: every quaternion in and out of this module is ``quat_wxyz``.

MuJoCo and mink order a quaternion (w, x, y, z); scipy orders it (x, y, z, w); robosuite's observations are
(x, y, z, w). Conversions between quaternions, rotation matrices, rotation vectors, Euler angles and scipy
``Rotation`` objects happen here and nowhere else. Plain numpy and scipy: importable without robosuite or
MuJoCo.

Conventions
-----------
- A quaternion comes back as the cover with ``w >= 0`` (``q`` and ``-q`` are the same rotation); one with
  ``w = 0`` (a half turn) is returned as computed.
- A rotation matrix ``R`` (3, 3) is ``parent_from_child``: its columns are the child frame's axes in the
  parent, ``p_parent = R @ p_child``.
- Euler angles are ``[roll, pitch, yaw]`` [deg] about the fixed x, y, z axes: ``R = Rz(yaw) @ Ry(pitch) @
  Rx(roll)`` (scipy ``"xyz"``, extrinsic), as the scenario specs write them.

Bad input (a wrong shape, NaN or infinity, a zero quaternion or axis, a matrix that is not a rotation) raises
:class:`toolmacgyver.errors.InputError` naming the argument and the value.

Arithmetic
----------
Matrix <-> quaternion conversions round in one of three ways, which agree to 2.2e-16 (:data:`Arithmetic`):
``"scipy"`` (the default: scipy's, also what :class:`toolmacgyver.control.Pose` has always used), ``"mujoco"``
(``mju_mat2Quat`` / ``mju_quat2Mat``, reproduced bit for bit) and ``"shepperd"`` (Shepperd's method, as the
scenario's start poses had it). The cameras, the grasp planner's part meshes and the part start poses keep the
arithmetic they had, because a seeded build amplifies a last-bit change there: with the default in all three
places, the spoon's first e_const goes from 14.27 to 11.52 and the hammer's B0-D0 peak load from 7.10 N to
7.28 N (seed 0, Panda; the perception's RANSAC and fits, and the contacts). Moving them to the default is a
change of results: re-measure the seeded figures with it.
"""

from __future__ import annotations

import math
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike
from scipy.spatial.transform import Rotation

from . import _checks as checks
from .errors import InputError

#: A quaternion or axis shorter than this is zero: it gives no rotation.
ZERO_NORM = checks.ZERO_NORM
#: A matrix whose determinant is farther than this from 1 is not a rotation.
DET_TOL = 1e-3
#: How a matrix <-> quaternion conversion rounds (see the module docstring).
Arithmetic = Literal["scipy", "mujoco", "shepperd"]
#: mjMINVAL: MuJoCo leaves a quaternion within this of unit length as it is.
_MJ_MINVAL = 1e-15

__all__ = [
    "align_vectors",
    "look_at",
    "matrix_from_axis_angle",
    "matrix_from_euler_deg",
    "matrix_from_quat",
    "matrix_from_rotvec",
    "matrix_from_yaw",
    "multiply",
    "quat_from_axis_angle",
    "quat_from_euler_deg",
    "quat_from_matrix",
    "quat_from_rotation",
    "quat_from_rotvec",
    "quat_from_yaw",
    "quat_from_z_axis",
    "rotation_from_quat",
    "rotvec_from_quat",
    "wxyz_from_xyzw",
    "xyzw_from_wxyz",
]


def _canonical(quat_wxyz: np.ndarray) -> np.ndarray:
    return quat_wxyz if quat_wxyz[0] >= 0 else -quat_wxyz


# -- quaternion order --------------------------------------------------------------------------------------


def xyzw_from_wxyz(quat_wxyz: ArrayLike) -> np.ndarray:
    """Quaternions (..., 4) reordered from MuJoCo's (w, x, y, z) to (x, y, z, w) (robosuite's observations,
    rerun, scipy); a plain reorder, for whole arrays of them."""
    q = np.asarray(quat_wxyz, dtype=np.float64)
    if q.shape[-1:] != (4,):
        raise InputError(f"quaternions must have 4 components on the last axis, got shape {q.shape}")
    return q[..., [1, 2, 3, 0]]


def wxyz_from_xyzw(quat_xyzw: ArrayLike) -> np.ndarray:
    """Quaternions (..., 4) reordered from (x, y, z, w) to MuJoCo's (w, x, y, z)."""
    q = np.asarray(quat_xyzw, dtype=np.float64)
    if q.shape[-1:] != (4,):
        raise InputError(f"quaternions must have 4 components on the last axis, got shape {q.shape}")
    return q[..., [3, 0, 1, 2]]


# -- quaternions and scipy ---------------------------------------------------------------------------------


def rotation_from_quat(quat_wxyz: ArrayLike) -> Rotation:
    """The scipy ``Rotation`` of a quaternion (4,) (w, x, y, z), any non-zero norm (scipy normalises it)."""
    w, x, y, z = checks.nonzero(quat_wxyz, "quat_wxyz", 4)
    return Rotation.from_quat([x, y, z, w])


def quat_from_rotation(rotation: Rotation) -> np.ndarray:
    """The unit quaternion (4,) (w, x, y, z), w >= 0, of a single scipy ``Rotation``."""
    if not isinstance(rotation, Rotation) or not rotation.single:
        raise InputError(f"rotation must be a single scipy Rotation, got {rotation!r}")
    x, y, z, w = rotation.as_quat()
    return _canonical(np.array([w, x, y, z]))


def multiply(a_wxyz: ArrayLike, b_wxyz: ArrayLike) -> np.ndarray:
    """The quaternion (4,) of rotation ``a`` after ``b`` (``R_a @ R_b``: ``b`` given in ``a``'s frame)."""
    return quat_from_rotation(rotation_from_quat(a_wxyz) * rotation_from_quat(b_wxyz))


# -- matrices ----------------------------------------------------------------------------------------------


def _check_arithmetic(arithmetic: str, allowed: tuple[str, ...]) -> None:
    if arithmetic not in allowed:
        raise InputError(f"arithmetic must be one of {', '.join(map(repr, allowed))}, got {arithmetic!r}")


def matrix_from_quat(quat_wxyz: ArrayLike, *, arithmetic: Arithmetic = "scipy") -> np.ndarray:
    """The rotation matrix (3, 3) of a quaternion (4,) (w, x, y, z): normalised first (``"scipy"``), or taken
    as it is, as MuJoCo's ``mju_quat2Mat`` does (``"mujoco"``, for a unit quaternion MuJoCo gave)."""
    _check_arithmetic(arithmetic, ("scipy", "mujoco"))
    if arithmetic == "scipy":
        return rotation_from_quat(quat_wxyz).as_matrix()
    w, x, y, z = (float(v) for v in checks.nonzero(quat_wxyz, "quat_wxyz", 4))
    if (w, x, y, z) == (1.0, 0.0, 0.0, 0.0):
        return np.eye(3)
    ww, wx, wy, wz = w * w, w * x, w * y, w * z
    xx, xy, xz, yy, yz, zz = x * x, x * y, x * z, y * y, y * z, z * z
    return np.array(
        [
            [ww + xx - yy - zz, 2 * (xy - wz), 2 * (xz + wy)],
            [2 * (xy + wz), ww - xx + yy - zz, 2 * (yz - wx)],
            [2 * (xz - wy), 2 * (yz + wx), ww - xx - yy + zz],
        ]
    )


def quat_from_matrix(matrix: ArrayLike, *, arithmetic: Arithmetic = "scipy") -> np.ndarray:
    """The unit quaternion (4,) (w, x, y, z), w >= 0, of a rotation matrix (3, 3) (det 1 within
    :data:`DET_TOL`; with ``"scipy"`` a slightly non-orthogonal one is taken to its nearest rotation)."""
    _check_arithmetic(arithmetic, ("scipy", "mujoco", "shepperd"))
    m = checks.array(matrix, "rotation matrix", (3, 3))
    det = float(np.linalg.det(m))
    if abs(det - 1.0) > DET_TOL:
        raise InputError(f"rotation must be a proper rotation (det 1), got det {det:.4f}")
    if arithmetic == "mujoco":
        return _canonical(_quat_from_matrix_mujoco(m))
    if arithmetic == "shepperd":
        return _canonical(_quat_from_matrix_shepperd(m))
    return quat_from_rotation(Rotation.from_matrix(m))


def _quat_from_matrix_mujoco(m: np.ndarray) -> np.ndarray:
    """``mju_mat2Quat``, operation for operation: from the largest component, then ``mju_normalize4``."""
    r = [float(v) for v in m.reshape(9)]
    q = [0.0, 0.0, 0.0, 0.0]
    if r[0] + r[4] + r[8] > 0:
        q[0] = 0.5 * math.sqrt(1 + r[0] + r[4] + r[8])
        q[1], q[2], q[3] = (
            0.25 * (r[7] - r[5]) / q[0],
            0.25 * (r[2] - r[6]) / q[0],
            0.25 * (r[3] - r[1]) / q[0],
        )
    elif r[0] > r[4] and r[0] > r[8]:
        q[1] = 0.5 * math.sqrt(1 + r[0] - r[4] - r[8])
        q[0], q[2], q[3] = (
            0.25 * (r[7] - r[5]) / q[1],
            0.25 * (r[1] + r[3]) / q[1],
            0.25 * (r[2] + r[6]) / q[1],
        )
    elif r[4] > r[8]:
        q[2] = 0.5 * math.sqrt(1 - r[0] + r[4] - r[8])
        q[0], q[1], q[3] = (
            0.25 * (r[2] - r[6]) / q[2],
            0.25 * (r[1] + r[3]) / q[2],
            0.25 * (r[5] + r[7]) / q[2],
        )
    else:
        q[3] = 0.5 * math.sqrt(1 - r[0] - r[4] + r[8])
        q[0], q[1], q[2] = (
            0.25 * (r[3] - r[1]) / q[3],
            0.25 * (r[2] + r[6]) / q[3],
            0.25 * (r[5] + r[7]) / q[3],
        )
    norm = math.sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3])
    if abs(norm - 1) > _MJ_MINVAL:
        q = [v / norm for v in q]
    return np.array(q)


def _quat_from_matrix_shepperd(m: np.ndarray) -> np.ndarray:
    """Shepperd's method: from the trace when it is positive, else from the largest diagonal entry."""
    trace = np.trace(m)
    if trace > 0.0:
        s = 2.0 * math.sqrt(trace + 1.0)
        q = [0.25 * s, (m[2, 1] - m[1, 2]) / s, (m[0, 2] - m[2, 0]) / s, (m[1, 0] - m[0, 1]) / s]
    else:
        i = int(np.argmax(np.diag(m)))
        j, k = (i + 1) % 3, (i + 2) % 3
        s = 2.0 * math.sqrt(max(1.0 + m[i, i] - m[j, j] - m[k, k], 1e-12))
        q = [0.0, 0.0, 0.0, 0.0]
        q[0] = (m[k, j] - m[j, k]) / s
        q[1 + i] = 0.25 * s
        q[1 + j] = (m[j, i] + m[i, j]) / s
        q[1 + k] = (m[k, i] + m[i, k]) / s
    quat = np.asarray(q)
    return quat / np.linalg.norm(quat)


# -- axis and angle ----------------------------------------------------------------------------------------


def quat_from_rotvec(rotvec: ArrayLike) -> np.ndarray:
    """The quaternion (4,) of a rotation vector (3,) [rad] (axis times angle; zero is the identity)."""
    return quat_from_rotation(Rotation.from_rotvec(checks.array(rotvec, "rotation vector", (3,))))


def matrix_from_rotvec(rotvec: ArrayLike) -> np.ndarray:
    """The rotation matrix (3, 3) of a rotation vector (3,) [rad]."""
    return Rotation.from_rotvec(checks.array(rotvec, "rotation vector", (3,))).as_matrix()


def rotvec_from_quat(quat_wxyz: ArrayLike) -> np.ndarray:
    """The rotation vector (3,) [rad] of a quaternion (4,), angle in [0, pi]."""
    return rotation_from_quat(quat_wxyz).as_rotvec()


def _rotvec(axis: ArrayLike, angle: float) -> np.ndarray:
    axis = checks.nonzero(axis, "axis", 3)
    if not np.isfinite(angle):
        raise InputError(f"angle must be finite [rad], got {angle!r}")
    return axis / np.linalg.norm(axis) * angle


def quat_from_axis_angle(axis: ArrayLike, angle: float) -> np.ndarray:
    """The quaternion (4,) of a turn by ``angle`` [rad] about ``axis`` (3,) (any non-zero length)."""
    return quat_from_rotation(Rotation.from_rotvec(_rotvec(axis, angle)))


def matrix_from_axis_angle(axis: ArrayLike, angle: float) -> np.ndarray:
    """The rotation matrix (3, 3) of a turn by ``angle`` [rad] about ``axis`` (3,) (any non-zero length)."""
    return Rotation.from_rotvec(_rotvec(axis, angle)).as_matrix()


def matrix_from_yaw(yaw: float) -> np.ndarray:
    """The rotation matrix (3, 3) of a turn by ``yaw`` [rad] about the z axis."""
    return matrix_from_rotvec((0.0, 0.0, yaw))


def quat_from_yaw(yaw: float) -> np.ndarray:
    """The quaternion (4,) of a turn by ``yaw`` [rad] about the z axis."""
    return quat_from_rotvec((0.0, 0.0, yaw))


# -- Euler angles ------------------------------------------------------------------------------------------


def matrix_from_euler_deg(euler_deg: ArrayLike) -> np.ndarray:
    """``Rz(yaw) @ Ry(pitch) @ Rx(roll)`` (3, 3) of ``euler_deg = [roll, pitch, yaw]`` [deg]."""
    roll, pitch, yaw = np.radians(checks.array(euler_deg, "euler_deg", (3,)))
    cr, sr, cp, sp, cy, sy = (
        np.cos(roll),
        np.sin(roll),
        np.cos(pitch),
        np.sin(pitch),
        np.cos(yaw),
        np.sin(yaw),
    )
    rx = np.array([[1.0, 0.0, 0.0], [0.0, cr, -sr], [0.0, sr, cr]])
    ry = np.array([[cp, 0.0, sp], [0.0, 1.0, 0.0], [-sp, 0.0, cp]])
    rz = np.array([[cy, -sy, 0.0], [sy, cy, 0.0], [0.0, 0.0, 1.0]])
    return rz @ ry @ rx


def quat_from_euler_deg(euler_deg: ArrayLike) -> np.ndarray:
    """The quaternion (4,) of ``euler_deg = [roll, pitch, yaw]`` [deg] (the rotation of
    :func:`matrix_from_euler_deg`)."""
    return quat_from_rotation(
        Rotation.from_euler("xyz", np.radians(checks.array(euler_deg, "euler_deg", (3,))))
    )


# -- from directions ---------------------------------------------------------------------------------------


def quat_from_z_axis(axis: ArrayLike) -> np.ndarray:
    """The quaternion (4,) of the shortest turn taking +z onto ``axis`` (3,) (any non-zero length); the half
    turn about x when ``axis`` points along -z."""
    axis = checks.nonzero(axis, "axis", 3)
    axis = axis / np.linalg.norm(axis)
    z = np.array([0.0, 0.0, 1.0])
    cross, dot = np.cross(z, axis), float(z @ axis)
    if dot < -1 + 1e-9:
        return np.array([0.0, 1.0, 0.0, 0.0])
    quat = np.array([1.0 + dot, *cross])
    return quat / np.linalg.norm(quat)


def align_vectors(targets: ArrayLike, sources: ArrayLike, *, weights: ArrayLike | None = None) -> np.ndarray:
    """The rotation matrix (3, 3) that best takes each of ``sources`` (n, 3) onto ``targets`` (n, 3), in
    weighted least squares (Wahba's problem; scipy's ``Rotation.align_vectors``): ``R @ sources[i] ~
    targets[i]``. With two pairs and a much larger first weight the first pair is matched exactly and the
    second as closely as it allows."""
    a = np.atleast_2d(np.asarray(targets, dtype=float))
    b = np.atleast_2d(np.asarray(sources, dtype=float))
    if (
        a.shape != b.shape
        or a.ndim != 2
        or a.shape[1] != 3
        or not (np.all(np.isfinite(a)) and np.all(np.isfinite(b)))
    ):
        raise InputError(
            f"targets and sources must be finite (n, 3) arrays of one shape, got {a.shape} and {b.shape}"
        )
    if np.any(np.linalg.norm(a, axis=1) < ZERO_NORM) or np.any(np.linalg.norm(b, axis=1) < ZERO_NORM):
        raise InputError("targets and sources must be non-zero vectors")
    rotation, _ = Rotation.align_vectors(a, b, weights=weights)
    return rotation.as_matrix()


def look_at(position: ArrayLike, target: ArrayLike, up_hint: ArrayLike = (0.0, 0.0, 1.0)) -> np.ndarray:
    """The quaternion (4,) of a MuJoCo camera at ``position`` (3,) [m] looking at ``target`` (3,) [m].

    MuJoCo cameras look along their -z axis with +y up in the image, which is as close to ``up_hint`` (3,) as
    the view allows; when the view is (nearly) along ``up_hint`` the image's up is the world +x axis.
    """
    forward = checks.array(target, "target", (3,)) - checks.array(position, "position", (3,))
    if np.linalg.norm(forward) < ZERO_NORM:
        raise InputError(f"a camera cannot look at its own position {np.asarray(position).tolist()}")
    forward /= np.linalg.norm(forward)
    up = checks.nonzero(up_hint, "up_hint", 3)
    if abs(forward @ up) > 0.99:
        up = np.array([1.0, 0.0, 0.0])
    right = np.cross(forward, up)
    right /= np.linalg.norm(right)
    true_up = np.cross(right, forward)
    # MuJoCo's arithmetic, as the scenes' cameras have always had it (see the module docstring)
    return quat_from_matrix(np.column_stack([right, true_up, -forward]), arithmetic="mujoco")
