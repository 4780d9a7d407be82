"""Geometry of the part primitives in their part frame: signed distance, outward normal, bounds, volume.

Pure numpy. Used to check that a magnet sits on a part's surface with its axis pointing out, that parts do
not overlap at their start poses, and to derive masses and rest heights. The signed distances are exact for
boxes, cylinders, capsules and outside the scoop's sphere; for an ellipsoid and at the scoop's rim corner they
are first-order approximations, which is all a tolerance check of a few millimetres needs.

Frames and conventions (see ``tasks/README.md``): box, plate, ellipsoid have ``size`` = half extents along
the part's x, y, z; cylinder and capsule have their axis along the part's z, ``size = [radius, half_length]``.
A scoop is a spherical-cap shell opening towards +z with the centre of its rim opening at the origin: the
inner surface passes through the rim circle (``radius``, at z = 0) and its lowest point (z = -depth); the
shell is ``thickness`` thick outwards. Euler angles are ``[roll, pitch, yaw]`` in degrees about the fixed
x, y, z axes, ``R = Rz(yaw) @ Ry(pitch) @ Rx(roll)`` (scipy ``"xyz"``, extrinsic).
"""

from __future__ import annotations

import math

import numpy as np

_TINY = 1e-12


def _unit(v: np.ndarray, fallback: np.ndarray) -> np.ndarray:
    norm = float(np.linalg.norm(v))
    return v / norm if norm > _TINY else fallback


_Z = np.array([0.0, 0.0, 1.0])


def box_sdf(p: np.ndarray, half: np.ndarray) -> tuple[float, np.ndarray]:
    """Signed distance [m] (< 0 inside) and outward unit normal of the nearest face of a centred box."""
    q = np.abs(p) - half
    sign = np.where(p >= 0.0, 1.0, -1.0)
    if np.any(q > 0.0):
        out = np.maximum(q, 0.0)
        return float(np.linalg.norm(out)), _unit(sign * out, _Z)
    axis = int(np.argmax(q))
    normal = np.zeros(3)
    normal[axis] = sign[axis]
    return float(q[axis]), normal


def ellipsoid_sdf(p: np.ndarray, half: np.ndarray) -> tuple[float, np.ndarray]:
    """First-order signed distance and outward normal of a centred ellipsoid with semi-axes ``half``."""
    k0 = float(np.linalg.norm(p / half))
    gradient = p / half**2
    k1 = float(np.linalg.norm(gradient))
    if k1 < _TINY:
        return -float(np.min(half)), _Z.copy()
    return k0 * (k0 - 1.0) / k1, gradient / k1


def cylinder_sdf(p: np.ndarray, radius: float, half_length: float) -> tuple[float, np.ndarray]:
    """Signed distance and outward normal of a cylinder along z."""
    rho = float(np.hypot(p[0], p[1]))
    radial = _unit(np.array([p[0], p[1], 0.0]), np.array([1.0, 0.0, 0.0]))
    axial = np.array([0.0, 0.0, 1.0 if p[2] >= 0.0 else -1.0])
    q_r, q_z = rho - radius, abs(p[2]) - half_length
    if q_r > 0.0 and q_z > 0.0:
        return float(math.hypot(q_r, q_z)), _unit(q_r * radial + q_z * axial, axial)
    # at most one side outside, or inside: the larger excess names the nearest surface
    return (q_r, radial) if q_r >= q_z else (q_z, axial)


def capsule_sdf(p: np.ndarray, radius: float, half_length: float) -> tuple[float, np.ndarray]:
    """Signed distance and outward normal of a capsule whose segment runs along z over ``±half_length``."""
    v = p - np.array([0.0, 0.0, float(np.clip(p[2], -half_length, half_length))])
    return float(np.linalg.norm(v)) - radius, _unit(v, np.array([1.0, 0.0, 0.0]))


def scoop_sphere(radius: float, depth: float) -> tuple[float, float]:
    """Inner sphere radius ``R`` [m] and centre height ``c_z`` [m] of a scoop (rim ``radius``, ``depth``)."""
    big = (radius**2 + depth**2) / (2.0 * depth)
    return big, big - depth


def scoop_rim_radius(radius: float, depth: float, thickness: float) -> float:
    """Outer radius [m] of the scoop's rim (the widest point of the shell, at z = 0)."""
    big, cz = scoop_sphere(radius, depth)
    return math.sqrt((big + thickness) ** 2 - cz**2)


def scoop_sdf(p: np.ndarray, radius: float, depth: float, thickness: float) -> tuple[float, np.ndarray]:
    """Signed distance and outward normal of the scoop shell (inner, outer sphere and the rim plane z = 0)."""
    big, cz = scoop_sphere(radius, depth)
    v = p - np.array([0.0, 0.0, cz])
    rho = float(np.linalg.norm(v))
    out_dir = _unit(v, -_Z)
    inner, outer, top = big - rho, rho - (big + thickness), float(p[2])
    d = max(inner, outer, top)
    if d == top:
        return d, _Z.copy()
    # the material's outward normal points away from the centre on the outer surface, towards it on the inner
    return (d, out_dir) if d == outer else (d, -out_dir)


def composite_sdf(p: np.ndarray, boxes) -> tuple[float, np.ndarray]:
    """Signed distance and normal of the union of ``boxes`` (each with ``half_size``, ``position``,
    ``rotation()``): the nearest box surface, so faces where two boxes touch count as surface too."""
    best: tuple[float, np.ndarray] | None = None
    for box in boxes:
        rotation = box.rotation()
        d, n = box_sdf(rotation.T @ (p - np.asarray(box.position)), np.asarray(box.half_size))
        if best is None or d < best[0]:
            best = (d, rotation @ n)
    assert best is not None
    return best


def composite_bounds(boxes) -> tuple[np.ndarray, np.ndarray]:
    """``(lo, hi)`` corners [m] of the axis-aligned box around the union of ``boxes``."""
    corners = []
    signs = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)], dtype=float)
    for box in boxes:
        local = signs * np.asarray(box.half_size)
        corners.append(local @ box.rotation().T + np.asarray(box.position))
    stacked = np.vstack(corners)
    return stacked.min(axis=0), stacked.max(axis=0)


def cap_volume(sphere_radius: float, height: float) -> float:
    """Volume [m^3] of a spherical cap of the given height."""
    return math.pi * height**2 * (3.0 * sphere_radius - height) / 3.0


def scoop_volume(radius: float, depth: float, thickness: float) -> float:
    """Volume [m^3] of the scoop's material (outer cap minus the hollow)."""
    big, _ = scoop_sphere(radius, depth)
    return cap_volume(big + thickness, depth + thickness) - cap_volume(big, depth)


def rotated_bounds(lo: np.ndarray, hi: np.ndarray, rotation: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Axis-aligned bounds of the box ``[lo, hi]`` after a rotation (conservative for curved parts)."""
    corners = np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])])
    moved = corners @ np.asarray(rotation).T
    return moved.min(axis=0), moved.max(axis=0)


def scoop_mesh_arrays(
    radius: float, depth: float, thickness: float, *, segments: int = 32, rings: int = 8
) -> tuple[np.ndarray, np.ndarray]:
    """A closed triangle mesh of the scoop shell: ``vertices (v, 3)`` [m, part frame], ``faces (f, 3)`` int,
    wound counter-clockwise seen from outside the material (inner cap, outer cap, flat rim at z = 0)."""
    big, cz = scoop_sphere(radius, depth)
    centre = np.array([0.0, 0.0, cz])
    theta = np.linspace(0.0, 2.0 * math.pi, segments, endpoint=False)

    def cap(sphere_radius: float) -> np.ndarray:
        # polar angle from the bottom pole (-z) up to the rim plane z = 0
        phi = np.linspace(0.0, math.acos(cz / sphere_radius), rings + 1)[1:]
        ring = np.stack(
            [
                np.outer(np.sin(phi), np.cos(theta)),
                np.outer(np.sin(phi), np.sin(theta)),
                np.outer(-np.cos(phi), np.ones_like(theta)),
            ],
            axis=-1,
        )
        pole = centre + sphere_radius * np.array([0.0, 0.0, -1.0])
        points = centre + sphere_radius * ring.reshape(-1, 3)
        points[-segments:, 2] = 0.0  # the last ring lies exactly in the rim plane
        return np.vstack([pole, points])

    inner, outer = cap(big), cap(big + thickness)
    n = len(inner)  # vertices per cap: pole + rings * segments

    def index(start: int, ring: int, seg: int) -> int:
        return start + 1 + ring * segments + seg % segments

    faces = []
    for start, outward_down in ((n, True), (0, False)):  # outer cap faces away from the centre, inner towards
        for s in range(segments):
            tri = [start, index(start, 0, s + 1), index(start, 0, s)]
            faces.append(tri if outward_down else tri[::-1])
        for r in range(rings - 1):
            for s in range(segments):
                a, b = index(start, r, s), index(start, r, s + 1)
                c, d = index(start, r + 1, s), index(start, r + 1, s + 1)
                quad = [[a, b, d], [a, d, c]]
                faces.extend(quad if outward_down else [t[::-1] for t in quad])
    for s in range(segments):  # the rim annulus, facing +z
        a, b = index(0, rings - 1, s), index(0, rings - 1, s + 1)
        c, d = index(n, rings - 1, s), index(n, rings - 1, s + 1)
        faces.extend([[a, c, d], [a, d, b]])
    return np.vstack([inner, outer]), np.asarray(faces, dtype=np.int64)
