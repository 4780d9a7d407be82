"""Surface points of a superquadric: area-uniform random samples and a watertight triangle mesh.

Both use the *radial* parametrisation of the untapered unit-scale SQ: a direction ``u`` on the unit sphere maps
to ``u F1(u)^(-e1/2)`` (``F1`` the inside-outside function with a = 1, K = 0), which is scaled by (a1, a2, a3)
and then tapered forward. Unlike the usual (eta, omega) parametrisation with signed powers, whose samples crowd
at edges and corners and which leaves the faces of box-like SQs (small e) nearly empty, directions spread over
the whole surface for every exponent. Sampling then weights a fine grid of cells by their true area on the SQ.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from ..errors import InputError
from ._implicit import log_inside_outside

if TYPE_CHECKING:
    import trimesh

    from .model import Superquadric

SAMPLING_GRID = 128
"""Latitude rows of the cell grid used for sampling (twice as many longitude columns)."""
MAX_SAMPLES = 10_000_000


def _local_surface(sq: Superquadric, directions: np.ndarray) -> np.ndarray:
    """(..., 3) points on the SQ surface in its frame, along (..., 3) unit directions of the unit-scale SQ."""
    flat = directions.reshape(-1, 3)
    log_f = log_inside_outside(flat, np.ones(3), sq.exponents, np.zeros(2))
    unit = flat * np.exp(-0.5 * sq.exponents[0] * log_f)[:, None]
    local = unit * sq.scales
    local[:, 0] *= 1.0 + sq.taper[0] * unit[:, 2]
    local[:, 1] *= 1.0 + sq.taper[1] * unit[:, 2]
    return local.reshape(directions.shape)


def _directions(z: np.ndarray, omega: np.ndarray) -> np.ndarray:
    """Unit vectors with height ``z = sin(eta)`` and longitude ``omega`` [rad] (broadcast together)."""
    z, omega = np.broadcast_arrays(z, omega)
    c = np.sqrt(np.clip(1.0 - z * z, 0.0, None))
    return np.stack([c * np.cos(omega), c * np.sin(omega), z], axis=-1)


def _to_world(sq: Superquadric, local: np.ndarray) -> np.ndarray:
    return local @ sq.rotation.T + sq.translation


def sample_surface(
    sq: Superquadric, n: int, *, rng: np.random.Generator | int | None = None, grid: int = SAMPLING_GRID
) -> np.ndarray:
    """Random points on the surface, near-uniform by area.

    Cells of a (grid x 2 grid) latitude-longitude grid of directions are drawn with probability proportional to
    the area of their image on the SQ; inside a cell the direction is uniform on the sphere patch and mapped
    exactly onto the surface, so every sample satisfies F = 1 to rounding.

    Parameters
    ----------
    sq : Superquadric
    n : int
        Number of samples, >= 0.
    rng : numpy.random.Generator or int or None
        Source of randomness (a seed is wrapped in ``default_rng``).
    grid : int
        Latitude rows of the cell grid (>= 4).

    Returns
    -------
    (n, 3) float
        Points [m], world frame.
    """
    if not 0 <= int(n) <= MAX_SAMPLES or int(n) != n:
        raise InputError(f"number of samples must be an integer in [0, {MAX_SAMPLES}], got {n!r}")
    if grid < 4:
        raise InputError(f"sampling grid must have at least 4 rows, got {grid}")
    rng = np.random.default_rng(rng)
    n = int(n)
    eta_edges = np.linspace(-np.pi / 2, np.pi / 2, grid + 1)
    omega_edges = np.linspace(-np.pi, np.pi, 2 * grid + 1)
    z_edges = np.sin(eta_edges)
    corners = _local_surface(sq, _directions(z_edges[:, None], omega_edges[None, :]))
    d1 = corners[1:, 1:] - corners[:-1, :-1]
    d2 = corners[:-1, 1:] - corners[1:, :-1]
    area = 0.5 * np.linalg.norm(np.cross(d1, d2), axis=-1).ravel()
    cdf = np.cumsum(area)
    cells = np.minimum(np.searchsorted(cdf, rng.random(n) * cdf[-1], side="right"), area.size - 1)
    row, col = np.divmod(cells, 2 * grid)
    s, t = rng.random(n), rng.random(n)
    # Uniform in z = sin(eta) is uniform by area on the sphere patch.
    z = z_edges[row] + s * (z_edges[row + 1] - z_edges[row])
    omega = omega_edges[col] + t * (omega_edges[col + 1] - omega_edges[col])
    return _to_world(sq, _local_surface(sq, _directions(z, omega)))


def mesh(sq: Superquadric, *, resolution: int = 48) -> trimesh.Trimesh:
    """Watertight, outward-wound triangle mesh of the surface.

    Parameters
    ----------
    sq : Superquadric
    resolution : int
        Latitude bands (>= 4); there are ``2 * resolution`` longitude bands, and
        ``(resolution - 1) * 2 * resolution + 2`` vertices.

    Returns
    -------
    trimesh.Trimesh
        Vertices [m] in the world frame.
    """
    import trimesh

    if resolution < 4:
        raise InputError(f"mesh resolution must be at least 4, got {resolution}")
    n_lat, n_lon = int(resolution), 2 * int(resolution)
    eta = np.linspace(-np.pi / 2, np.pi / 2, n_lat + 1)[1:-1]
    omega = np.linspace(-np.pi, np.pi, n_lon, endpoint=False)
    ring = _directions(np.sin(eta)[:, None], omega[None, :]).reshape(-1, 3)
    directions = np.vstack([[0.0, 0.0, -1.0], ring, [0.0, 0.0, 1.0]])
    vertices = _to_world(sq, _local_surface(sq, directions))

    rows = n_lat - 1
    index = 1 + np.arange(rows * n_lon).reshape(rows, n_lon)
    nxt = np.roll(index, -1, axis=1)
    quads_lo, quads_hi = index[:-1], index[1:]
    quads_lo_n, quads_hi_n = nxt[:-1], nxt[1:]
    # Longitude grows counter-clockwise seen from +z, latitude upwards: (lo, lo_n, hi_n) faces outwards.
    tri_a = np.stack([quads_lo, quads_lo_n, quads_hi_n], axis=-1).reshape(-1, 3)
    tri_b = np.stack([quads_lo, quads_hi_n, quads_hi], axis=-1).reshape(-1, 3)
    south = np.stack([np.zeros(n_lon, dtype=int), nxt[0], index[0]], axis=-1)
    north_id = rows * n_lon + 1
    north = np.stack([index[-1], nxt[-1], np.full(n_lon, north_id)], axis=-1)
    faces = np.vstack([south, tri_a, tri_b, north])
    return trimesh.Trimesh(vertices=vertices, faces=faces, process=False)
