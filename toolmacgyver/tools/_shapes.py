"""Closed (watertight, outward-wound) primitive meshes that the reference tools are built from.

Every builder returns one closed body, tessellated so that no edge is much longer than ``max_edge`` [m] and
triangles stay near-even (as in scanned or CAD meshes): rods with elliptic or rectangular cross-sections
that may vary along the rod (tapers, a screwdriver's flattened tip), boxes, and thin ellipsoidal shell caps
(the bowl of a spoon or ladle: an outer and an inner half-ellipsoid joined at the rim by a ring of faces, so
the thin shell is a closed solid without booleans). Points are in the tool frame [m].
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
import trimesh


def frame(axis, across) -> np.ndarray:
    """Rotation (3, 3) with columns (x, y, z): z along ``axis``, x along ``across`` made orthogonal to it
    (or along the world axis most orthogonal to ``axis`` when ``across`` is parallel to it)."""
    z = np.asarray(axis, float) / np.linalg.norm(axis)
    across = np.asarray(across, float) / np.linalg.norm(across)
    if abs(np.dot(across, z)) > 0.999:  # any direction across will do
        across = np.eye(3)[np.argmin(np.abs(z))]
    x = across - np.dot(across, z) * z
    x /= np.linalg.norm(x)
    return np.column_stack([x, np.cross(z, x), z])


def _closed(vertices: np.ndarray, faces: np.ndarray) -> trimesh.Trimesh:
    mesh = trimesh.Trimesh(vertices, faces, process=True)
    if mesh.volume < 0:  # wound inward: flip every face
        mesh.invert()
    return mesh


def _strip(a0: int, b0: int, n: int) -> np.ndarray:
    """Triangles joining closed ring a (indices a0..a0+n-1) to ring b."""
    i = np.arange(n)
    j = (i + 1) % n
    return np.concatenate(
        [np.column_stack([a0 + i, a0 + j, b0 + j]), np.column_stack([a0 + i, b0 + j, b0 + i])]
    )


def _profile(sections: int, rectangular: tuple[int, int] | None) -> np.ndarray:
    """Unit cross-section (k, 2) of extents 1 x 1: an ellipse of ``sections`` points, or a rectangle walked
    with ``rectangular = (n_width, n_thickness)`` even steps along its width and thickness sides."""
    if rectangular is None:
        t = np.linspace(0.0, 2 * np.pi, sections, endpoint=False)
        return 0.5 * np.column_stack([np.cos(t), np.sin(t)])
    n_w, n_t = rectangular
    corners = np.array([[0.5, -0.5], [0.5, 0.5], [-0.5, 0.5], [-0.5, -0.5], [0.5, -0.5]])
    sides = []
    for k, steps in enumerate((n_t, n_w, n_t, n_w)):
        f = np.arange(steps)[:, None] / steps
        sides.append(corners[k] + f * (corners[k + 1] - corners[k]))
    return np.vstack(sides)


def rod(
    start,
    end,
    stations: Sequence[tuple[float, float, float]],
    *,
    max_edge: float,
    across=(1.0, 0.0, 0.0),
    rectangular: bool = False,
) -> trimesh.Trimesh:
    """A straight rod from ``start`` to ``end`` whose cross-section varies linearly between stations.

    Parameters
    ----------
    start, end : (3,) float
        Centres of the two end caps [m].
    stations : sequence of (s, width, thickness)
        ``s`` in [0, 1] along the rod (first 0, last 1, increasing); cross-section extents [m] there, the
        width along ``across`` and the thickness across both.
    max_edge : float
        Target edge length [m].
    across : (3,) float
        Direction of the width (made orthogonal to the rod axis).
    rectangular : bool
        A rectangular cross-section instead of an ellipse.
    """
    start, end = np.asarray(start, float), np.asarray(end, float)
    length = float(np.linalg.norm(end - start))
    rotation = frame(end - start, across)
    s_st, w_st, t_st = (np.asarray(v, float) for v in zip(*stations, strict=True))
    biggest = max(w_st.max(), t_st.max())
    sections = max(12, 4 * math.ceil(math.pi * biggest / max_edge / 4))
    steps = (math.ceil(w_st.max() / max_edge), math.ceil(t_st.max() / max_edge)) if rectangular else None
    unit = _profile(sections, steps)
    sections = len(unit)
    s = np.unique(np.concatenate([np.linspace(0, 1, max(2, math.ceil(length / max_edge) + 1)), s_st]))
    w, t = np.interp(s, s_st, w_st), np.interp(s, s_st, t_st)
    if rectangular:
        rings = [_place(start, rotation, unit, a, b, c * length) for c, a, b in zip(s, w, t, strict=True)]
        vertices = np.vstack(rings)
        faces = [_strip(r * len(unit), (r + 1) * len(unit), len(unit)) for r in range(len(rings) - 1)]
        for index, sign in ((0, -1.0), (len(rings) - 1, 1.0)):
            grid, tri = _grid_cap(*steps, index * len(unit), len(vertices), sign)
            local = np.column_stack(
                [grid[:, 0] * w[index], grid[:, 1] * t[index], np.full(len(grid), s[index] * length)]
            )
            vertices = np.vstack([vertices, start + local @ rotation.T])
            faces.append(tri)
        return _closed(vertices, np.vstack(faces))
    # Caps: concentric rings shrinking to the centre, so cap triangles are not long slivers.
    cap_rings = max(1, math.ceil(0.5 * max(w_st.max(), t_st.max()) / max_edge))
    scale = np.linspace(1.0, 0.0, cap_rings + 1)[1:-1]
    layers = [(0.0, w[0] * k, t[0] * k) for k in scale[::-1]]
    layers += list(zip(s, w, t, strict=True))
    layers += [(1.0, w[-1] * k, t[-1] * k) for k in scale]
    rings = [_place(start, rotation, unit, lw, lt, ls * length) for ls, lw, lt in layers]
    n, k = sections, len(rings)
    vertices = np.vstack([*rings, start, end])
    faces = [_strip(r * n, (r + 1) * n, n) for r in range(k - 1)]
    i = np.arange(n)
    j = (i + 1) % n
    faces.append(np.column_stack([np.full(n, k * n), j, i]))
    faces.append(np.column_stack([np.full(n, k * n + 1), (k - 1) * n + i, (k - 1) * n + j]))
    return _closed(vertices, np.vstack(faces))


def _place(start, rotation, unit, width, thickness, along) -> np.ndarray:
    local = np.column_stack([unit[:, 0] * width, unit[:, 1] * thickness, np.full(len(unit), along)])
    return start + local @ rotation.T


def _grid_cap(n_w: int, n_t: int, ring0: int, new0: int, sign: float):
    """A rectangular cap as an (n_w + 1) x (n_t + 1) grid whose border is the ring at ``ring0``.

    Returns the unit (u, t) coordinates of the interior grid nodes (to be appended at index ``new0``) and
    the cap's triangles, wound so that their normal points along ``sign`` times the rod axis.
    """
    u = np.linspace(0.5, -0.5, n_w + 1)
    v = np.linspace(-0.5, 0.5, n_t + 1)
    index = np.full((n_w + 1, n_t + 1), -1)
    # The ring walks (0.5,-0.5) -> (0.5,0.5) -> (-0.5,0.5) -> (-0.5,-0.5) -> back, as _profile does.
    border = [(0, b) for b in range(n_t)] + [(a, n_t) for a in range(n_w)]
    border += [(n_w, n_t - b) for b in range(n_t)] + [(n_w - a, 0) for a in range(n_w)]
    for offset, (a, b) in enumerate(border):
        index[a, b] = ring0 + offset
    interior = np.argwhere(index < 0)
    index[interior[:, 0], interior[:, 1]] = new0 + np.arange(len(interior))
    grid = np.column_stack([u[interior[:, 0]], v[interior[:, 1]]])
    a, b, c, d = (
        index[:-1, :-1].ravel(),
        index[1:, :-1].ravel(),
        index[1:, 1:].ravel(),
        index[:-1, 1:].ravel(),
    )
    tri = np.vstack([np.column_stack([a, b, c]), np.column_stack([a, c, d])])
    # u decreases along the first grid axis and v increases along the second: (a, b, c) turns clockwise
    # seen from +axis, so it faces -axis.
    return grid, tri if sign < 0 else tri[:, ::-1]


def round_rod(
    start, end, radius: float, *, max_edge: float, end_radius: float | None = None
) -> trimesh.Trimesh:
    """A round rod (cylinder, or a cone frustum when ``end_radius`` is given) from ``start`` to ``end``."""
    r1 = radius if end_radius is None else end_radius
    return rod(start, end, [(0.0, 2 * radius, 2 * radius), (1.0, 2 * r1, 2 * r1)], max_edge=max_edge)


def cylinder(centre, axis, *, radius: float, length: float, max_edge: float) -> trimesh.Trimesh:
    """A circular cylinder of ``length`` [m] along ``axis``, centred at ``centre``."""
    centre, axis = np.asarray(centre, float), np.asarray(axis, float) / np.linalg.norm(axis)
    return round_rod(centre - 0.5 * length * axis, centre + 0.5 * length * axis, radius, max_edge=max_edge)


def box(centre, extents, *, max_edge: float) -> trimesh.Trimesh:
    """An axis-aligned box of ``extents`` [m] centred at ``centre``, each side an even grid of triangles."""
    extents = np.asarray(extents, float)
    counts = [max(1, math.ceil(e / max_edge)) for e in extents]
    grids = [np.linspace(-0.5 * e, 0.5 * e, c + 1) for e, c in zip(extents, counts, strict=True)]
    vertices, faces = [], []
    offset = 0
    for axis in range(3):
        u_axis, v_axis = (axis + 1) % 3, (axis + 2) % 3
        u, v = np.meshgrid(grids[u_axis], grids[v_axis], indexing="ij")
        nu, nv = u.shape
        idx = np.arange(nu * nv).reshape(nu, nv)
        a, b, c, d = idx[:-1, :-1].ravel(), idx[1:, :-1].ravel(), idx[1:, 1:].ravel(), idx[:-1, 1:].ravel()
        for sign in (-1.0, 1.0):
            grid = np.zeros((nu * nv, 3))
            grid[:, axis] = sign * 0.5 * extents[axis]
            grid[:, u_axis], grid[:, v_axis] = u.ravel(), v.ravel()
            quads = [np.column_stack([a, b, c]), np.column_stack([a, c, d])]
            tri = np.vstack(quads) if sign > 0 else np.vstack(quads)[:, ::-1]
            vertices.append(grid)
            faces.append(tri + offset)
            offset += len(grid)
    return _closed(np.vstack(vertices) + np.asarray(centre, float), np.vstack(faces))


def shell_cap(
    rim_centre,
    *,
    semi_axes: tuple[float, float, float],
    thickness: float,
    max_edge: float,
    rotation=None,
) -> trimesh.Trimesh:
    """A thin half-ellipsoid shell (a bowl), closed as a solid: outer surface, inner surface and rim band.

    In the local frame the rim lies in the plane y = 0 and the bowl hangs towards -y: the outer surface is the
    half ellipsoid with semi-axes ``(a, b, c)`` along (x, y, z) and ``y <= 0``, the inner one has semi-axes
    reduced by ``thickness``.

    Parameters
    ----------
    rim_centre : (3,) float
        Centre of the rim ellipse [m] in the tool frame.
    semi_axes : (3,) float
        ``(a, depth, c)`` [m]: half-width along x, depth along -y, half-length along z.
    thickness : float
        Wall thickness [m]; less than every semi-axis.
    max_edge : float
        Target edge length [m].
    rotation : (3, 3) float, optional
        tool_from_local rotation.
    """
    a, b, c = semi_axes
    rings = max(4, math.ceil(0.5 * math.pi * max(a, b, c) / max_edge))
    sections = max(16, 4 * math.ceil(2 * math.pi * max(a, c) / max_edge / 4))
    theta = np.linspace(0.0, 0.5 * np.pi, rings + 1)[1:]  # polar angle from the bottom pole to the rim
    phi = np.linspace(0.0, 2.0 * np.pi, sections, endpoint=False)
    st, ct = np.sin(theta)[:, None], np.cos(theta)[:, None]

    def surface(sa, sb, sc):
        return np.stack(
            [sa * st * np.cos(phi), -sb * ct * np.ones_like(phi), sc * st * np.sin(phi)], axis=-1
        ).reshape(-1, 3)

    outer = surface(a, b, c)
    inner = surface(a - thickness, b - thickness, c - thickness)
    n, k = sections, rings
    vertices = np.vstack([outer, inner, [[0.0, -b, 0.0]], [[0.0, -(b - thickness), 0.0]]])
    pole_out, pole_in = 2 * n * k, 2 * n * k + 1
    i = np.arange(n)
    j = (i + 1) % n
    faces = [np.column_stack([np.full(n, pole_out), j, i])]
    faces.append(np.column_stack([np.full(n, pole_in), n * k + i, n * k + j]))
    for r in range(k - 1):
        faces.append(_strip(r * n, (r + 1) * n, n))
        faces.append(_strip(n * k + (r + 1) * n, n * k + r * n, n))
    faces.append(_strip((k - 1) * n, n * k + (k - 1) * n, n))  # rim band, outer -> inner
    rotation = np.eye(3) if rotation is None else np.asarray(rotation, float)
    return _closed(vertices @ rotation.T + np.asarray(rim_centre, float), np.vstack(faces))


def transformed(mesh: trimesh.Trimesh, rotation, pivot) -> trimesh.Trimesh:
    """``mesh`` rotated by ``rotation`` (3, 3) about the point ``pivot`` (3,) [m]."""
    pivot = np.asarray(pivot, float)
    rotated = (mesh.vertices - pivot) @ np.asarray(rotation, float).T + pivot
    return trimesh.Trimesh(rotated, mesh.faces, process=False)
