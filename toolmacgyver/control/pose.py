"""Rigid poses in the world frame: a position and an orientation (quaternion w, x, y, z).

MuJoCo and mink order quaternions (w, x, y, z); scipy orders them (x, y, z, w). The conversions between the
two live in :mod:`toolmacgyver.rotations`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike
from scipy.spatial.transform import Rotation, Slerp

from .. import _checks as checks
from .. import rotations
from ..errors import InputError


@dataclass(frozen=True)
class Pose:
    """A frame in the world: ``position`` (3,) [m] and ``quat_wxyz`` (4,) unit quaternion (normalised here).

    ``world_from_frame``: maps a point given in the frame to world coordinates (:meth:`apply`).
    """

    position: np.ndarray
    quat_wxyz: np.ndarray

    def __post_init__(self) -> None:
        position = checks.vector(self.position, "Pose.position", 3)
        quat = checks.vector(self.quat_wxyz, "Pose.quat_wxyz", 4)
        norm = np.linalg.norm(quat)
        if norm < 1e-9:
            raise InputError(
                f"Pose.quat_wxyz must be a non-zero quaternion (w, x, y, z), got {quat.tolist()}"
            )
        quat = quat / norm
        if quat[0] < 0:
            quat = -quat
        for array in (position, quat):
            array.setflags(write=False)
        object.__setattr__(self, "position", position)
        object.__setattr__(self, "quat_wxyz", quat)

    # -- construction ------------------------------------------------------------------------------------

    @classmethod
    def from_matrix(cls, position: ArrayLike, rotation: ArrayLike) -> Pose:
        """From a position (3,) [m] and a rotation matrix (3, 3) whose columns are the frame's axes."""
        return cls(position, rotations.quat_from_matrix(rotation))

    @classmethod
    def from_axis_angle(cls, position: ArrayLike, axis_angle: ArrayLike) -> Pose:
        """From a position (3,) [m] and a rotation vector (3,) [rad] (axis times angle)."""
        return cls(position, rotations.quat_from_rotvec(checks.vector(axis_angle, "axis_angle", 3)))

    # -- views -------------------------------------------------------------------------------------------

    @property
    def rotation(self) -> np.ndarray:
        """(3, 3) rotation matrix; its columns are the frame's x, y, z axes in the world."""
        return rotations.matrix_from_quat(self.quat_wxyz)

    @property
    def _scipy(self) -> Rotation:
        return rotations.rotation_from_quat(self.quat_wxyz)

    @property
    def axis_angle(self) -> np.ndarray:
        """(3,) rotation vector [rad]: what robosuite's pose actions take."""
        return rotations.rotvec_from_quat(self.quat_wxyz)

    def apply(self, points: ArrayLike) -> np.ndarray:
        """World coordinates of ``points`` (3,) or (n, 3) given in this frame."""
        return np.asarray(points, dtype=float) @ self.rotation.T + self.position

    def compose(self, other: Pose) -> Pose:
        """``self * other``: the pose of a frame given as ``other`` in this frame."""
        return Pose(self.apply(other.position), rotations.multiply(self.quat_wxyz, other.quat_wxyz))

    def inverse(self) -> Pose:
        rotation = self._scipy.inv()
        return Pose(-rotation.apply(np.array(self.position)), rotations.quat_from_rotation(rotation))

    def translated(self, offset: ArrayLike) -> Pose:
        """The same orientation, moved by ``offset`` (3,) [m] in the world frame."""
        return Pose(self.position + checks.vector(offset, "offset", 3), self.quat_wxyz)

    def distance(self, other: Pose) -> tuple[float, float]:
        """(position distance [m], rotation angle [rad]) between two poses."""
        relative = self._scipy.inv() * other._scipy
        return float(np.linalg.norm(self.position - other.position)), float(relative.magnitude())

    def interpolate(self, other: Pose, fractions: ArrayLike) -> list[Pose]:
        """Poses at ``fractions`` (k,) in [0, 1] of the way to ``other``: linear in position, slerp in rotation."""
        s = np.atleast_1d(np.asarray(fractions, dtype=float))
        ends = Rotation.concatenate([self._scipy, other._scipy])
        slerp = Slerp([0.0, 1.0], ends)(np.clip(s, 0.0, 1.0))
        positions = self.position + np.outer(s, other.position - self.position)
        return [Pose(p, rotations.quat_from_rotation(r)) for p, r in zip(positions, slerp, strict=True)]


def frame_from_axes(z_axis: ArrayLike, x_hint: ArrayLike) -> np.ndarray:
    """A rotation matrix (3, 3) whose z column is ``z_axis`` and whose x column is ``x_hint`` made orthogonal.

    Raises :class:`InputError` when the two are (nearly) parallel, since the frame is then undefined.
    """
    z = checks.vector(z_axis, "z_axis", 3)
    x = checks.vector(x_hint, "x_hint", 3)
    z = z / np.linalg.norm(z)
    x = x - (x @ z) * z
    if np.linalg.norm(x) < 1e-6:
        raise InputError(f"x_hint {x_hint!r} is parallel to z_axis {z_axis!r}; the frame is undefined")
    x /= np.linalg.norm(x)
    return np.column_stack([x, np.cross(z, x), z])
