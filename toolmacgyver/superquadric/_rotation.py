"""Rotation helpers: quaternions (w, x, y, z order), Z-Y-X Euler angles, SO(3) exponential map.

Conventions used throughout :mod:`toolmacgyver.superquadric`:

- ``quat_wxyz`` is a unit quaternion (w, x, y, z) with w >= 0 (the sign is fixed so outputs are unique).
- ``euler_zyx`` is (yaw, pitch, roll) [rad] with ``R = Rz(yaw) @ Ry(pitch) @ Rx(roll)``: intrinsic z-y'-x''
  rotations, equal to extrinsic x, then y, then z.
- Rotations are ``parent_from_child`` matrices: ``p_parent = R @ p_child``.
"""

from __future__ import annotations

import numpy as np

_SMALL_ANGLE = 1e-8


def matrix_from_quat_wxyz(quat_wxyz: np.ndarray) -> np.ndarray:
    """(3, 3) rotation matrix of a quaternion (w, x, y, z); normalises the quaternion first."""
    w, x, y, z = np.asarray(quat_wxyz, dtype=np.float64) / np.linalg.norm(quat_wxyz)
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )


def quat_wxyz_from_matrix(rotation: np.ndarray) -> np.ndarray:
    """(4,) unit quaternion (w, x, y, z), w >= 0, of a (3, 3) rotation matrix (Shepperd's method)."""
    m = np.asarray(rotation, dtype=np.float64)
    trace = np.trace(m)
    diag = np.diag(m)
    k = int(np.argmax([trace, *diag]))
    if k == 0:
        s = 2.0 * np.sqrt(1.0 + trace)
        q = np.array([0.25 * s, (m[2, 1] - m[1, 2]) / s, (m[0, 2] - m[2, 0]) / s, (m[1, 0] - m[0, 1]) / s])
    elif k == 1:
        s = 2.0 * np.sqrt(1.0 + m[0, 0] - m[1, 1] - m[2, 2])
        q = np.array([(m[2, 1] - m[1, 2]) / s, 0.25 * s, (m[0, 1] + m[1, 0]) / s, (m[0, 2] + m[2, 0]) / s])
    elif k == 2:
        s = 2.0 * np.sqrt(1.0 + m[1, 1] - m[0, 0] - m[2, 2])
        q = np.array([(m[0, 2] - m[2, 0]) / s, (m[0, 1] + m[1, 0]) / s, 0.25 * s, (m[1, 2] + m[2, 1]) / s])
    else:
        s = 2.0 * np.sqrt(1.0 + m[2, 2] - m[0, 0] - m[1, 1])
        q = np.array([(m[1, 0] - m[0, 1]) / s, (m[0, 2] + m[2, 0]) / s, (m[1, 2] + m[2, 1]) / s, 0.25 * s])
    q /= np.linalg.norm(q)
    return -q if q[0] < 0 else q


def matrix_from_euler_zyx(euler_zyx: np.ndarray) -> np.ndarray:
    """(3, 3) rotation ``Rz(yaw) @ Ry(pitch) @ Rx(roll)`` of ``euler_zyx = (yaw, pitch, roll)`` [rad]."""
    yaw, pitch, roll = np.asarray(euler_zyx, dtype=np.float64)
    cz, sz, cy, sy, cx, sx = (
        np.cos(yaw),
        np.sin(yaw),
        np.cos(pitch),
        np.sin(pitch),
        np.cos(roll),
        np.sin(roll),
    )
    rz = np.array([[cz, -sz, 0.0], [sz, cz, 0.0], [0.0, 0.0, 1.0]])
    ry = np.array([[cy, 0.0, sy], [0.0, 1.0, 0.0], [-sy, 0.0, cy]])
    rx = np.array([[1.0, 0.0, 0.0], [0.0, cx, -sx], [0.0, sx, cx]])
    return rz @ ry @ rx


def euler_zyx_from_matrix(rotation: np.ndarray) -> np.ndarray:
    """(3,) ``(yaw, pitch, roll)`` [rad] with ``R = Rz(yaw) Ry(pitch) Rx(roll)``; pitch in [-pi/2, pi/2].

    At gimbal lock (|pitch| = pi/2) roll is set to 0 and the whole rotation about z goes into yaw.
    """
    m = np.asarray(rotation, dtype=np.float64)
    pitch = np.arcsin(np.clip(-m[2, 0], -1.0, 1.0))
    if np.hypot(m[0, 0], m[1, 0]) < 1e-9:
        return np.array([np.arctan2(-m[0, 1], m[1, 1]), pitch, 0.0])
    return np.array([np.arctan2(m[1, 0], m[0, 0]), pitch, np.arctan2(m[2, 1], m[2, 2])])


def hat(w: np.ndarray) -> np.ndarray:
    """(..., 3, 3) skew matrices ``[w]x`` of (..., 3) vectors, so that ``hat(w) @ v == cross(w, v)``."""
    w = np.asarray(w, dtype=np.float64)
    out = np.zeros((*w.shape[:-1], 3, 3))
    out[..., 0, 1], out[..., 0, 2] = -w[..., 2], w[..., 1]
    out[..., 1, 0], out[..., 1, 2] = w[..., 2], -w[..., 0]
    out[..., 2, 0], out[..., 2, 1] = -w[..., 1], w[..., 0]
    return out


def so3_exp(w: np.ndarray) -> np.ndarray:
    """(..., 3, 3) rotation ``exp([w]x)`` of (..., 3) rotation vectors [rad] (Rodrigues)."""
    w = np.asarray(w, dtype=np.float64)
    theta = np.linalg.norm(w, axis=-1)[..., None, None]
    k = hat(w)
    small = theta < _SMALL_ANGLE
    safe = np.where(small, 1.0, theta)
    a = np.where(small, 1.0 - theta**2 / 6.0, np.sin(safe) / safe)
    b = np.where(small, 0.5 - theta**2 / 24.0, (1.0 - np.cos(safe)) / safe**2)
    return np.eye(3) + a * k + b * (k @ k)


def so3_exp_and_right_jacobian(w: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``so3_exp(w)`` and ``so3_right_jacobian(w)`` of (B, 3) rotation vectors, sharing the work (hot path)."""
    theta2 = np.einsum("bi,bi->b", w, w)[:, None, None]
    theta = np.sqrt(theta2)
    k = hat(w)
    kk = w[:, :, None] * w[:, None, :] - theta2 * _EYE  # [w]x^2 = w w^T - |w|^2 I
    small = theta < 1e-4
    safe = np.where(small, 1.0, theta)
    sin, cos = np.sin(safe), np.cos(safe)
    a = np.where(small, 1.0 - theta2 / 6.0, sin / safe)
    b = np.where(small, 0.5 - theta2 / 24.0, (1.0 - cos) / (safe * safe))
    c = np.where(small, 1.0 / 6.0 - theta2 / 120.0, (safe - sin) / (safe * safe * safe))
    return _EYE + a * k + b * kk, _EYE - b * k + c * kk


_EYE = np.eye(3)


def so3_right_jacobian(w: np.ndarray) -> np.ndarray:
    """(..., 3, 3) right Jacobian ``Jr(w)``: ``exp([w + d]x) ~= exp([w]x) exp([Jr(w) d]x)`` for small d."""
    w = np.asarray(w, dtype=np.float64)
    theta = np.linalg.norm(w, axis=-1)[..., None, None]
    k = hat(w)
    small = theta < 1e-4
    safe = np.where(small, 1.0, theta)
    b = np.where(small, 0.5 - theta**2 / 24.0, (1.0 - np.cos(safe)) / safe**2)
    c = np.where(small, 1.0 / 6.0 - theta**2 / 120.0, (safe - np.sin(safe)) / safe**3)
    return np.eye(3) - b * k + c * (k @ k)


def so3_log(rotation: np.ndarray) -> np.ndarray:
    """(3,) rotation vector [rad] of a (3, 3) rotation, via its quaternion (stable near 0 and pi)."""
    w, *xyz = quat_wxyz_from_matrix(rotation)
    v = np.asarray(xyz)
    s = np.linalg.norm(v)
    if s < _SMALL_ANGLE:
        return 2.0 * v / max(w, _SMALL_ANGLE)
    return 2.0 * np.arctan2(s, w) * v / s


def geodesic_angle(rotation_a: np.ndarray, rotation_b: np.ndarray) -> np.ndarray:
    """Angle [rad] in [0, pi] of ``Ra^T Rb``; broadcasts over leading axes of (..., 3, 3) inputs."""
    rel = np.swapaxes(np.asarray(rotation_a), -1, -2) @ np.asarray(rotation_b)
    cos = (np.trace(rel, axis1=-2, axis2=-1) - 1.0) / 2.0
    # arccos loses precision near 0; the sine from the skew part keeps it.
    sin = 0.5 * np.linalg.norm(
        np.stack(
            [
                rel[..., 2, 1] - rel[..., 1, 2],
                rel[..., 0, 2] - rel[..., 2, 0],
                rel[..., 1, 0] - rel[..., 0, 1],
            ]
        ),
        axis=0,
    )
    return np.arctan2(sin, np.clip(cos, -1.0, 1.0))


def nearest_rotation(matrix: np.ndarray) -> np.ndarray:
    """(3, 3) proper rotation closest (Frobenius) to a (3, 3) matrix, via SVD."""
    u, _, vt = np.linalg.svd(matrix)
    d = np.sign(np.linalg.det(u @ vt))
    return u @ np.diag([1.0, 1.0, d]) @ vt
