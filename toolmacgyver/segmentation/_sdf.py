"""The shape diameter function (SDF) of mesh faces (Shapira, Shamir, Cohen-Or 2008; CGAL's ``sdf_values``).

For a face, rays leave its centroid into the solid, inside a cone around the inward normal; the SDF is the
robust mean length of the rays that reach the opposite side of the surface: the local thickness of the
shape. Rays that escape (holes in a non-watertight scan) or hit a surface from its outside (another body
overlapping this one) are ignored; a face with too few valid rays gets NaN, filled later from neighbours.
"""

from __future__ import annotations

import numpy as np
import trimesh

from ._sdf_raycast import RayCaster

CONE_ANGLE = 2.0 * np.pi / 3.0
"""Full opening angle of the ray cone [rad] (CGAL's default, 120 degrees)."""

MIN_VALID_RAYS = 3


def cone_directions(count: int, cone_angle: float) -> np.ndarray:
    """``count`` unit directions (count, 3) spread evenly (Fibonacci spiral) over a cap around +z."""
    k = np.arange(count) + 0.5
    cos_max = np.cos(0.5 * cone_angle)
    z = 1.0 - (1.0 - cos_max) * k / count
    phi = np.pi * (3.0 - np.sqrt(5.0)) * k
    r = np.sqrt(np.clip(1.0 - z * z, 0.0, None))
    return np.column_stack([r * np.cos(phi), r * np.sin(phi), z])


def _frames(normals: np.ndarray, twist: np.ndarray) -> np.ndarray:
    """Rotations (n, 3, 3) taking +z to each of ``normals`` (n, 3), twisted by ``twist`` (n,) [rad] about it."""
    helper = np.where(np.abs(normals[:, [0]]) < 0.9, [[1.0, 0.0, 0.0]], [[0.0, 1.0, 0.0]])
    x = np.cross(helper, normals)
    x /= np.linalg.norm(x, axis=1, keepdims=True)
    y = np.cross(normals, x)
    c, s = np.cos(twist)[:, None], np.sin(twist)[:, None]
    x, y = c * x + s * y, -s * x + c * y
    return np.stack([x, y, normals], axis=-1)


def shape_diameter(
    mesh: trimesh.Trimesh,
    faces: np.ndarray,
    *,
    rays: int = 24,
    cone_angle: float = CONE_ANGLE,
    rng: np.random.Generator,
    caster: RayCaster | None = None,
) -> np.ndarray:
    """SDF [m] of the faces ``faces`` (k,) int of ``mesh``.

    Parameters
    ----------
    mesh : trimesh.Trimesh
        Any triangle mesh [m]; need not be watertight or connected.
    faces : (k,) int
        Faces to evaluate.
    rays : int
        Rays per face.
    cone_angle : float
        Full opening angle of the cone [rad].
    rng : numpy.random.Generator
        Twists each face's ray pattern about its normal (avoids aliasing with the tessellation).
    caster : RayCaster, optional
        A prebuilt caster of ``mesh.triangles``.

    Returns
    -------
    sdf : (k,) float
        Robust mean ray length [m]: the mean of the valid lengths within one standard deviation of their
        median (CGAL's outlier rule); NaN where fewer than 3 rays were valid.
    """
    caster = caster or RayCaster.from_triangles(mesh.triangles)
    normals = mesh.face_normals[faces]
    frames = _frames(-normals, rng.uniform(0.0, 2.0 * np.pi, len(faces)))
    pattern = cone_directions(rays, cone_angle)
    directions = np.einsum("fij,rj->fri", frames, pattern).reshape(-1, 3)
    scale = float(mesh.scale) if len(mesh.vertices) else 1.0
    eps = 1e-7 * scale
    origins = np.repeat(mesh.triangles_center[faces] - eps * normals, rays, axis=0)
    t, hit = caster.first_hit(origins, directions, t_min=eps)
    # Valid: the ray reached the far side from inside (the face hit points along the ray).
    valid = hit >= 0
    facing = np.zeros(len(t))
    facing[valid] = np.einsum("ij,ij->i", mesh.face_normals[hit[valid]], directions[valid])
    valid &= facing > 0.0
    lengths = np.where(valid, t, np.nan).reshape(len(faces), rays)
    count = valid.reshape(len(faces), rays).sum(axis=1)
    sdf = np.full(len(faces), np.nan)
    ok = count >= MIN_VALID_RAYS
    if ok.any():
        sub = lengths[ok]
        median = np.nanmedian(sub, axis=1, keepdims=True)
        spread = np.nanstd(sub, axis=1, keepdims=True)
        keep = np.abs(sub - median) <= spread + 1e-12
        sdf[ok] = np.nansum(np.where(keep, sub, 0.0), axis=1) / np.maximum(keep.sum(axis=1), 1)
    return sdf
