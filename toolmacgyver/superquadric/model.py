"""The 13-parameter superquadric value type (paper section V.A; Solina & Bajcsy 1990).

Parameters: scales a1, a2, a3 [m]; exponents (e1, e2), e1 shaping the profile along the SQ z axis and e2 the xy
cross-section; a world_from_sq rotation (3 Euler angles' worth) and translation; linear tapering (Kx, Ky) along
the SQ z axis (Barr 1981)::

    X = x (1 + Kx z / a3),  Y = y (1 + Ky z / a3),  Z = z

applied to the untapered surface ``(|x/a1|^(2/e2) + |y/a2|^(2/e2))^(e2/e1) + |z/a3|^(2/e1) = 1``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike
from scipy.special import beta

from .. import _checks as checks
from ..errors import InputError
from . import _implicit
from ._rotation import (
    euler_zyx_from_matrix,
    matrix_from_euler_zyx,
    matrix_from_quat_wxyz,
    nearest_rotation,
    quat_wxyz_from_matrix,
)

if TYPE_CHECKING:
    import trimesh

EXPONENT_MIN = 0.1
EXPONENT_MAX = 2.0
TAPER_MAX = 1.0
ROTATION_TOL = 1e-6
"""Largest |R^T R - I| entry accepted for a rotation; the stored matrix is the nearest exact rotation."""


def _vector(value: ArrayLike, size: int, name: str) -> np.ndarray:
    try:
        out = np.array(value, dtype=np.float64).reshape(-1)
    except (TypeError, ValueError) as error:
        raise InputError(f"Superquadric.{name} must be {size} numbers, got {value!r}") from error
    if out.shape != (size,):
        raise InputError(f"Superquadric.{name} must have {size} entries, got shape {np.shape(value)}")
    if not np.all(np.isfinite(out)):
        raise InputError(f"Superquadric.{name} must be finite, got {out.tolist()}")
    return out


def _frozen(array: np.ndarray) -> np.ndarray:
    array.setflags(write=False)
    return array


def _shared(array: np.ndarray) -> np.ndarray:
    """A read-only float64 array: ``array`` itself when it is one already, else a frozen copy."""
    if isinstance(array, np.ndarray) and array.dtype == np.float64 and not array.flags.writeable:
        return array
    return _frozen(np.array(array, dtype=np.float64))


@dataclass(frozen=True, eq=False)
class Superquadric:
    """An immutable, validated superquadric.

    Attributes
    ----------
    scales : (3,) float
        a1, a2, a3 [m], each > 0.
    exponents : (2,) float
        (e1, e2) in [0.1, 2.0]; e1 along the SQ z axis, e2 in the xy cross-section.
    rotation : (3, 3) float
        world_from_sq rotation (orthonormal, det +1).
    translation : (3,) float
        SQ centre in the world frame [m].
    taper : (2,) float
        (Kx, Ky), linear tapering along the SQ z axis, |K| <= 1.
    """

    scales: np.ndarray
    exponents: np.ndarray
    rotation: np.ndarray = field(default_factory=lambda: np.eye(3))
    translation: np.ndarray = field(default_factory=lambda: np.zeros(3))
    taper: np.ndarray = field(default_factory=lambda: np.zeros(2))

    def __post_init__(self) -> None:
        scales = _vector(self.scales, 3, "scales")
        if np.any(scales <= 0.0):
            raise InputError(f"Superquadric.scales must be > 0 [m], got {scales.tolist()}")
        exponents = _vector(self.exponents, 2, "exponents")
        if np.any(exponents < EXPONENT_MIN) or np.any(exponents > EXPONENT_MAX):
            raise InputError(
                f"Superquadric.exponents must lie in [{EXPONENT_MIN}, {EXPONENT_MAX}], got {exponents.tolist()}"
            )
        taper = _vector(self.taper, 2, "taper")
        if np.any(np.abs(taper) > TAPER_MAX):
            raise InputError(f"Superquadric.taper must satisfy |K| <= {TAPER_MAX}, got {taper.tolist()}")
        rotation = np.array(self.rotation, dtype=np.float64)
        if rotation.shape != (3, 3) or not np.all(np.isfinite(rotation)):
            raise InputError(
                f"Superquadric.rotation must be a finite (3, 3) matrix, got shape {rotation.shape}"
            )
        off = np.abs(rotation.T @ rotation - np.eye(3)).max()
        if off > ROTATION_TOL or np.linalg.det(rotation) < 0.0:
            raise InputError(
                f"Superquadric.rotation must be orthonormal with det +1 (tolerance {ROTATION_TOL}), "
                f"got |R^T R - I| = {off:.2e}, det = {np.linalg.det(rotation):.6f}"
            )
        set_ = object.__setattr__
        set_(self, "scales", _frozen(scales))
        set_(self, "exponents", _frozen(exponents))
        set_(self, "taper", _frozen(taper))
        set_(self, "rotation", _frozen(nearest_rotation(rotation)))
        set_(self, "translation", _frozen(_vector(self.translation, 3, "translation")))

    # -- construction -------------------------------------------------------------------------------------------
    @classmethod
    def _trusted(
        cls,
        scales: np.ndarray,
        exponents: np.ndarray,
        rotation: np.ndarray,
        translation: np.ndarray,
        taper: np.ndarray,
    ) -> Superquadric:
        """An SQ from parameters already known to be valid, without validating them again (internal use).

        For SQs derived exactly from a validated one (axes relabelled, signs flipped, rotation multiplied by a
        signed permutation): float64 arrays of the right shapes, finite and in range, ``rotation`` a proper
        rotation to round-off. Read-only arrays are shared, writable ones copied; the rotation is stored as
        given (no projection onto SO(3)).
        """
        out = object.__new__(cls)
        set_ = object.__setattr__
        set_(out, "scales", _shared(scales))
        set_(out, "exponents", _shared(exponents))
        set_(out, "rotation", _shared(rotation))
        set_(out, "translation", _shared(translation))
        set_(out, "taper", _shared(taper))
        return out

    @classmethod
    def from_params(
        cls,
        scales: ArrayLike,
        exponents: ArrayLike,
        *,
        quat_wxyz: ArrayLike | None = None,
        rotation: ArrayLike | None = None,
        euler_zyx: ArrayLike | None = None,
        translation: ArrayLike = (0.0, 0.0, 0.0),
        taper: ArrayLike = (0.0, 0.0),
    ) -> Superquadric:
        """Build from scales [m], exponents and at most one of ``quat_wxyz``, ``rotation``, ``euler_zyx``.

        ``euler_zyx`` is (yaw, pitch, roll) [rad] with ``R = Rz(yaw) Ry(pitch) Rx(roll)``.
        """
        given = [
            name
            for name, v in (("quat_wxyz", quat_wxyz), ("rotation", rotation), ("euler_zyx", euler_zyx))
            if v is not None
        ]
        if len(given) > 1:
            raise InputError(f"give at most one of quat_wxyz, rotation, euler_zyx; got {', '.join(given)}")
        if quat_wxyz is not None:
            matrix = matrix_from_quat_wxyz(checks.nonzero(quat_wxyz, "quat_wxyz", 4))
        elif euler_zyx is not None:
            matrix = matrix_from_euler_zyx(_vector(euler_zyx, 3, "euler_zyx"))
        elif rotation is not None:
            matrix = np.asarray(rotation, dtype=np.float64)
        else:
            matrix = np.eye(3)
        return cls(scales=scales, exponents=exponents, rotation=matrix, translation=translation, taper=taper)

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> Superquadric:
        """Inverse of :meth:`to_dict` (keys scales, exponents, taper, quat_wxyz, translation)."""
        missing = {"scales", "exponents", "quat_wxyz", "translation"} - set(data)
        if missing:
            raise InputError(f"superquadric dict lacks {sorted(missing)}; has {sorted(data)}")
        return cls.from_params(
            data["scales"],
            data["exponents"],
            quat_wxyz=data["quat_wxyz"],
            translation=data["translation"],
            taper=data.get("taper", (0.0, 0.0)),
        )

    def to_dict(self) -> dict[str, list[float]]:
        """JSON-ready dict: scales [m], exponents, taper, quat_wxyz (w >= 0), translation [m]."""
        return {
            "scales": self.scales.tolist(),
            "exponents": self.exponents.tolist(),
            "taper": self.taper.tolist(),
            "quat_wxyz": self.quat_wxyz.tolist(),
            "translation": self.translation.tolist(),
        }

    # -- pose -----------------------------------------------------------------------------------------------------
    @property
    def quat_wxyz(self) -> np.ndarray:
        """(4,) world_from_sq rotation as a unit quaternion (w, x, y, z), w >= 0."""
        return quat_wxyz_from_matrix(self.rotation)

    @property
    def euler_zyx(self) -> np.ndarray:
        """(3,) (yaw, pitch, roll) [rad] with ``rotation = Rz(yaw) Ry(pitch) Rx(roll)``."""
        return euler_zyx_from_matrix(self.rotation)

    @property
    def world_from_sq(self) -> np.ndarray:
        """(4, 4) homogeneous world_from_sq transform."""
        out = np.eye(4)
        out[:3, :3] = self.rotation
        out[:3, 3] = self.translation
        return out

    def transformed(self, world_from_other: ArrayLike) -> Superquadric:
        """This SQ, given in frame ``other``, expressed in ``world``; ``world_from_other`` is a (4, 4) rigid map."""
        t = np.asarray(world_from_other, dtype=np.float64)
        if t.shape != (4, 4) or not np.all(np.isfinite(t)):
            raise InputError(f"world_from_other must be a finite (4, 4) matrix, got shape {t.shape}")
        if np.abs(t[:3, :3].T @ t[:3, :3] - np.eye(3)).max() > ROTATION_TOL or np.linalg.det(t[:3, :3]) < 0:
            raise InputError("world_from_other must be rigid: its (3, 3) block a rotation with det +1")
        return Superquadric(
            scales=self.scales,
            exponents=self.exponents,
            rotation=t[:3, :3] @ self.rotation,
            translation=t[:3, :3] @ self.translation + t[:3, 3],
            taper=self.taper,
        )

    # -- geometry -------------------------------------------------------------------------------------------------
    def to_local(self, points: ArrayLike) -> np.ndarray:
        """(n, 3) points [m] in the SQ frame (tapered coordinates), from (n, 3) world points."""
        return (_points(points) - self.translation) @ self.rotation

    def log_inside_outside(self, points: ArrayLike) -> np.ndarray:
        """(n,) log F of (n, 3) world points: < 0 inside, 0 on the surface; stable for any exponent."""
        return _implicit.log_inside_outside(self.to_local(points), self.scales, self.exponents, self.taper)

    def inside_outside(self, points: ArrayLike) -> np.ndarray:
        """(n,) F of (n, 3) world points: F < 1 inside, 1 on the surface, > 1 outside."""
        return np.exp(self.log_inside_outside(points))

    def radial_distance(self, points: ArrayLike) -> np.ndarray:
        """(n,) signed distance [m] along the ray from the centre, positive outside: ``|p| (1 - F^(-e1/2))``.

        Exact for untapered SQs (the distance to where the ray from the centre meets the surface); with taper
        it is a first-order approximation that is still zero exactly on the surface. At the centre itself
        (closer than ``1e-12 min(a)``), where the ray is undefined, it is ``-min(a)``.
        """
        local = self.to_local(points)
        log_f = _implicit.log_inside_outside(local, self.scales, self.exponents, self.taper)
        h = np.maximum(0.5 * self.exponents[0] * log_f, _implicit.H_MIN)
        rho = np.linalg.norm(local, axis=1)
        at_centre = rho < 1e-12 * self.scales.min()
        return np.where(at_centre, -self.scales.min(), rho * -np.expm1(-h))

    @property
    def volume(self) -> float:
        """Enclosed volume [m^3] (closed form; the taper adds the Kx Ky z^2 term of the cross-section area)."""
        a1, a2, a3 = self.scales
        e1, e2 = self.exponents
        kx, ky = self.taper
        section = e2 * beta(e2 / 2.0, e2 / 2.0)  # area of the unit superellipse of exponent 2/e2
        profile = e1 * (beta(e1 / 2.0, e1 + 1.0) + kx * ky * beta(1.5 * e1, e1 + 1.0))
        return float(a1 * a2 * a3 * section * profile)

    def sample(self, n: int, *, rng: np.random.Generator | int | None = None) -> np.ndarray:
        """(n, 3) world points on the surface, near-uniform by area; see :func:`.sampling.sample_surface`."""
        from .sampling import sample_surface

        return sample_surface(self, n, rng=rng)

    def to_mesh(self, resolution: int = 48) -> trimesh.Trimesh:
        """Watertight triangle mesh of the surface, world frame; see :func:`.sampling.mesh`."""
        from .sampling import mesh

        return mesh(self, resolution=resolution)

    def canonical(self) -> Superquadric:
        """The same surface with canonical parameters; see :func:`.canonical.canonical`."""
        from .canonical import canonical

        return canonical(self)

    def __repr__(self) -> str:
        fmt = np.array2string
        return (
            f"Superquadric(scales={fmt(self.scales, precision=4)}, exponents={fmt(self.exponents, precision=3)}, "
            f"taper={fmt(self.taper, precision=3)}, quat_wxyz={fmt(self.quat_wxyz, precision=4)}, "
            f"translation={fmt(self.translation, precision=4)})"
        )


def _points(points: ArrayLike) -> np.ndarray:
    return checks.points(points, finite=False)
