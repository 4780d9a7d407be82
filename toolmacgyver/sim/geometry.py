"""Collision and visual geometry of scenario parts, as plain data (no robosuite).

A part becomes a list of :class:`Geom` in its own frame: MuJoCo primitives where the spec names one, and convex
pieces from coacd (Wei et al., SIGGRAPH 2022) where the part is concave (a scoop, a user's mesh), with the original
mesh kept for the visual. Decompositions are cached on disk, keyed by the mesh's content, since coacd takes
seconds and the same parts are built at every hard reset.
"""

from __future__ import annotations

import hashlib
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import trimesh

from .. import rotations
from ..errors import InputError

#: coacd settings: concavity threshold 0.05 and at most 16 pieces keep a 3 mm scoop wall hollow (measured: the
#: cavity stays empty, hull volume 1.27x the shell's) in about 3 s instead of 6.5 s with coacd's defaults.
COACD_OPTIONS = {
    "threshold": 0.05,
    "max_convex_hull": 16,
    "preprocess_mode": "off",  # our meshes are already manifold
    "resolution": 1000,
    "mcts_iterations": 40,
    "mcts_max_depth": 2,
    "seed": 0,
}


@dataclass(frozen=True)
class Geom:
    """One geom of a part, in the part frame.

    ``kind`` is a MuJoCo geom type (``box``, ``cylinder``, ``capsule``, ``ellipsoid``, ``sphere``) or ``mesh``;
    ``size`` follows MuJoCo (half extents; radius and half length). Mesh geoms carry ``vertices`` (k, 3) [m] and
    ``faces`` (f, 3). ``collision`` geoms collide and carry mass; the others are visual only.
    """

    kind: str
    size: tuple[float, ...] = ()
    position: tuple[float, float, float] = (0.0, 0.0, 0.0)
    quat_wxyz: tuple[float, float, float, float] = (1.0, 0.0, 0.0, 0.0)
    vertices: np.ndarray | None = None
    faces: np.ndarray | None = None
    collision: bool = True


def convex_pieces(mesh: trimesh.Trimesh, *, cache_dir: Path | None = None) -> list[trimesh.Trimesh]:
    """Convex decomposition of ``mesh`` by coacd, cached on disk by the mesh's vertices and faces.

    Parameters
    ----------
    mesh : trimesh.Trimesh
        The part's surface in its own frame [m].
    cache_dir : Path, optional
        Where decompositions are kept; default ``$TOOLMACGYVER_CACHE`` or ``~/.cache/toolmacgyver``.
    """
    if mesh.is_convex:
        return [mesh]
    vertices = np.ascontiguousarray(mesh.vertices, dtype=np.float64)
    faces = np.ascontiguousarray(mesh.faces, dtype=np.int64)
    key = vertices.tobytes() + faces.tobytes() + repr(sorted(COACD_OPTIONS.items())).encode()
    digest = hashlib.sha1(key).hexdigest()[:20]
    cache_dir = cache_dir or Path(
        os.environ.get("TOOLMACGYVER_CACHE", Path.home() / ".cache" / "toolmacgyver")
    )
    path = cache_dir / "coacd" / f"{digest}.npz"
    if path.exists():
        with np.load(path) as stored:
            counts = stored["counts"]
            vertex_chunks = np.split(stored["vertices"], np.cumsum(counts[:, 0])[:-1])
            face_chunks = np.split(stored["faces"], np.cumsum(counts[:, 1])[:-1])
        return [trimesh.Trimesh(v, f, process=False) for v, f in zip(vertex_chunks, face_chunks, strict=True)]

    import coacd

    coacd.set_log_level("error")
    parts = coacd.run_coacd(coacd.Mesh(vertices, faces), **COACD_OPTIONS)
    pieces = [trimesh.Trimesh(np.asarray(v), np.asarray(f), process=True) for v, f in parts]
    path.parent.mkdir(parents=True, exist_ok=True)
    np.savez(
        path,
        vertices=np.vstack([p.vertices for p in pieces]),
        faces=np.vstack([p.faces for p in pieces]),
        counts=np.array([[len(p.vertices), len(p.faces)] for p in pieces]),
    )
    return pieces


def mesh_geoms(mesh: trimesh.Trimesh, *, cache_dir: Path | None = None) -> list[Geom]:
    """The visual mesh plus its convex collision pieces."""
    geoms = [Geom("mesh", vertices=np.asarray(mesh.vertices), faces=np.asarray(mesh.faces), collision=False)]
    for piece in convex_pieces(mesh, cache_dir=cache_dir):
        geoms.append(Geom("mesh", vertices=np.asarray(piece.vertices), faces=np.asarray(piece.faces)))
    return geoms


def part_geoms(part, *, source_dir: Path | None = None, cache_dir: Path | None = None) -> list[Geom]:
    """The geoms of a scenario part (a :class:`toolmacgyver.scenario.PartSpec`) in its own frame."""
    kind = part.geometry
    size = tuple(float(s) for s in (part.size or ()))
    if kind in ("box", "plate"):
        return [Geom("box", size)]
    if kind in ("cylinder", "capsule", "ellipsoid"):
        return [Geom(kind, size)]
    if kind == "composite":
        return [
            Geom(
                "box",
                tuple(box.half_size),
                tuple(box.position),
                tuple(float(q) for q in rotations.quat_from_euler_deg(box.euler_deg)),
            )
            for box in part.boxes
        ]
    if kind == "scoop":
        return mesh_geoms(part_mesh(part, source_dir=source_dir), cache_dir=cache_dir)
    if kind == "mesh":
        return mesh_geoms(part_mesh(part, source_dir=source_dir), cache_dir=cache_dir)
    raise InputError(f"part {part.id!r}: unknown geometry {kind!r}")


def part_mesh(part, *, source_dir: Path | None = None) -> trimesh.Trimesh:
    """The surface of a scenario part as one mesh in its own frame [m] (used for mass properties and visuals)."""
    kind = part.geometry
    if kind == "scoop":
        return part.scoop.to_mesh()
    if kind == "mesh":
        from ..tools import load_mesh

        path = Path(part.mesh)
        if not path.is_absolute() and source_dir is not None:
            path = source_dir / path
        mesh = load_mesh(path)
        mesh.apply_scale(part.mesh_scale)
        return mesh
    meshes = [_primitive_mesh(g) for g in part_geoms(part)]
    return trimesh.util.concatenate(meshes) if len(meshes) > 1 else meshes[0]


def _primitive_mesh(geom: Geom) -> trimesh.Trimesh:
    if geom.kind == "box":
        mesh = trimesh.creation.box(extents=2 * np.asarray(geom.size))
    elif geom.kind == "cylinder":
        mesh = trimesh.creation.cylinder(radius=geom.size[0], height=2 * geom.size[1], sections=32)
    elif geom.kind == "capsule":
        mesh = trimesh.creation.capsule(radius=geom.size[0], height=2 * geom.size[1], count=[16, 16])
    elif geom.kind == "ellipsoid":
        mesh = trimesh.creation.icosphere(subdivisions=3)
        mesh.apply_scale(np.asarray(geom.size))
    elif geom.kind == "sphere":
        mesh = trimesh.creation.icosphere(subdivisions=3, radius=geom.size[0])
    else:
        raise InputError(f"no primitive mesh for geom kind {geom.kind!r}")
    transform = trimesh.transformations.quaternion_matrix(geom.quat_wxyz)
    transform[:3, 3] = geom.position
    mesh.apply_transform(transform)
    return mesh


@dataclass(frozen=True)
class MassProperties:
    """Mass [kg], centre of mass (3,) [m] and inertia tensor (3, 3) [kg m^2] about it, in the part frame."""

    mass: float
    center_of_mass: np.ndarray
    inertia: np.ndarray


def mass_properties(part, *, source_dir: Path | None = None) -> MassProperties:
    """Mass properties from the part's surface and its density (or its given mass, spread uniformly).

    Composite parts sum their boxes, so overlapping boxes count twice: keep composite boxes disjoint.
    """
    mesh = part_mesh(part, source_dir=source_dir)
    pieces = mesh.split(only_watertight=False) if part.geometry == "composite" else [mesh]
    volume = float(sum(abs(p.volume) for p in pieces))
    if volume <= 0:
        raise InputError(f"part {part.id!r}: its surface encloses no volume")
    density = part.density if part.density is not None else part.mass / volume
    mass = density * volume
    com = sum(abs(p.volume) * p.center_mass for p in pieces) / volume
    inertia = np.zeros((3, 3))
    for p in pieces:
        p.density = density
        offset = p.center_mass - com
        # parallel-axis theorem: move each piece's inertia from its own centre of mass to the part's
        inertia += p.moment_inertia + p.mass * (offset @ offset * np.eye(3) - np.outer(offset, offset))
    return MassProperties(float(mass), np.asarray(com), inertia)
