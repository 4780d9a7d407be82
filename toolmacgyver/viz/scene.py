"""The simulated scene in rerun: MuJoCo's visual geoms once, then body poses over the ``sim_time`` timeline.

rerun cannot import MJCF (``log_file_from_path`` only warns), so the geoms are logged here
(../shared/CONVENTIONS.md, section 4): every visual geom (robosuite's group 1) under
``<root>/<body>/<geom>`` with its static ``body_from_geom`` transform and its shape (a ``Mesh3D`` from the
model's mesh arrays, or a primitive), and one ``world_from_body`` transform per body and frame on
``<root>/<body>``, a flat hierarchy of world-frame poses. Bodies welded to the world get theirs once, static.

Poses are buffered and sent as columns (one ``send_columns`` per body per flush) rather than one ``log`` call
per body and frame: that keeps the logging overhead of a build small.
"""

from __future__ import annotations

import hashlib
from collections.abc import Iterable, Sequence

import mujoco
import numpy as np
import rerun as rr

from ..errors import InputError
from ..rotations import xyzw_from_wxyz

#: robosuite's visual geoms.
VISUAL_GROUP = 1
#: Geoms whose name contains one of these are left out (the arena's walls hide the table from outside).
SKIP_GEOMS = ("wall",)
#: Half-thickness of a plane geom drawn as a flat box [m].
PLANE_HALF_THICKNESS = 0.0005
#: Frames kept in memory before the buffered poses are sent (each send costs about 0.3 ms per body, whatever
#: its length; 100 frames are 5 s of sim time at 20 Hz).
FLUSH_FRAMES = 100

_GEOM = mujoco.mjtGeom


def entity_name(name: str) -> str:
    """A MuJoCo name as one entity-path part (``/`` and spaces are not allowed in a part)."""
    return rr.escape_entity_path_part(name) if name else "unnamed"


def body_name(model: mujoco.MjModel, body: int) -> str:
    return mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_BODY, body) or f"body{body}"


def geom_name(model: mujoco.MjModel, geom: int) -> str:
    return mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_GEOM, geom) or f"geom{geom}"


def visual_geoms(model: mujoco.MjModel, *, group: int = VISUAL_GROUP, skip: Sequence[str] = SKIP_GEOMS):
    """(k,) int: ids of the geoms in ``group`` whose names contain none of ``skip``."""
    geoms = np.flatnonzero(model.geom_group == group)
    return np.array(
        [g for g in geoms if not any(word in geom_name(model, int(g)) for word in skip)], dtype=int
    )


def _rgba(model: mujoco.MjModel, geom: int) -> np.ndarray:
    material = int(model.geom_matid[geom])
    rgba = model.mat_rgba[material] if material >= 0 else model.geom_rgba[geom]
    return np.clip(np.round(255 * np.asarray(rgba)), 0, 255).astype(np.uint8)


def vertex_normals(vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """(n, 3) unit normals: the area-weighted sum of the adjacent faces' normals (zero-area faces ignored)."""
    cross = np.cross(
        vertices[faces[:, 1]] - vertices[faces[:, 0]], vertices[faces[:, 2]] - vertices[faces[:, 0]]
    )
    corners = np.asarray(faces, dtype=np.intp).reshape(-1)
    normals = np.column_stack(
        [np.bincount(corners, weights=np.repeat(cross[:, k], 3), minlength=len(vertices)) for k in range(3)]
    )
    length = np.linalg.norm(normals, axis=1, keepdims=True)
    return np.divide(normals, length, out=np.zeros_like(normals), where=length > 0)


def geom_archetype(model: mujoco.MjModel, geom: int):
    """The rerun archetype drawing ``geom`` in its own frame, or None for a type it cannot draw (hfield...)."""
    kind, size, color = int(model.geom_type[geom]), model.geom_size[geom], _rgba(model, geom)
    solid = rr.components.FillMode.Solid
    if kind == int(_GEOM.mjGEOM_MESH):
        mesh = int(model.geom_dataid[geom])
        v0, nv = int(model.mesh_vertadr[mesh]), int(model.mesh_vertnum[mesh])
        f0, nf = int(model.mesh_faceadr[mesh]), int(model.mesh_facenum[mesh])
        vertices = np.asarray(model.mesh_vert[v0 : v0 + nv], dtype=np.float32)
        faces = np.asarray(model.mesh_face[f0 : f0 + nf], dtype=np.uint32)
        return rr.Mesh3D(
            vertex_positions=vertices,
            triangle_indices=faces,
            vertex_normals=vertex_normals(vertices.astype(np.float64), faces).astype(np.float32),
            albedo_factor=color,
        )
    if kind == int(_GEOM.mjGEOM_BOX):
        return rr.Boxes3D(half_sizes=[size], colors=[color], fill_mode=solid)
    if kind == int(_GEOM.mjGEOM_PLANE):
        if size[0] <= 0 or size[1] <= 0:
            return None  # an infinite plane
        return rr.Boxes3D(
            half_sizes=[[size[0], size[1], PLANE_HALF_THICKNESS]],
            centers=[[0.0, 0.0, -PLANE_HALF_THICKNESS]],
            colors=[color],
            fill_mode=solid,
        )
    if kind == int(_GEOM.mjGEOM_SPHERE):
        return rr.Ellipsoids3D(half_sizes=[[size[0]] * 3], colors=[color], fill_mode=solid)
    if kind == int(_GEOM.mjGEOM_ELLIPSOID):
        return rr.Ellipsoids3D(half_sizes=[size], colors=[color], fill_mode=solid)
    if kind == int(_GEOM.mjGEOM_CYLINDER):
        return rr.Cylinders3D(lengths=[2 * size[1]], radii=[size[0]], colors=[color], fill_mode=solid)
    if kind == int(_GEOM.mjGEOM_CAPSULE):  # rerun's capsule runs from 0 to +z * length
        return rr.Capsules3D(
            lengths=[2 * size[1]],
            radii=[size[0]],
            translations=[[0.0, 0.0, -size[1]]],
            colors=[color],
            fill_mode=solid,
        )
    return None


def geometry_key(model: mujoco.MjModel, geoms: np.ndarray) -> bytes:
    """What :meth:`SceneStream.log_geometry` draws of ``geoms``, as bytes: equal keys, the same static logs.

    A hard reset rebuilds the model; when its visual geoms are the same there is nothing new to log.
    """
    geoms = np.asarray(geoms, dtype=int)
    meshes = model.geom_dataid[geoms]
    parts = [
        bytes(model.names),
        geoms.tobytes(),
        model.geom_bodyid[geoms].tobytes(),
        model.geom_type[geoms].tobytes(),
        model.geom_size[geoms].tobytes(),
        model.geom_pos[geoms].tobytes(),
        model.geom_quat[geoms].tobytes(),
        model.geom_rgba[geoms].tobytes(),
        model.geom_matid[geoms].tobytes(),
        model.mat_rgba.tobytes(),
        meshes.tobytes(),
        model.mesh_vert.tobytes(),
        model.mesh_face.tobytes(),
        model.body_weldid.tobytes(),
        model.body_pos.tobytes(),  # the fixed bodies' static poses
        model.body_quat.tobytes(),
    ]
    return hashlib.sha256(b"".join(parts)).digest()


def moving_bodies(model: mujoco.MjModel, bodies: Iterable[int]) -> list[int]:
    """The bodies among ``bodies`` that are not welded to the world (they have a joint up their chain)."""
    return [b for b in bodies if int(model.body_weldid[b]) != 0]


class SceneStream:
    """Logs a MuJoCo model's visual geoms once and its body poses frame by frame.

    Parameters
    ----------
    stream : rerun.RecordingStream
    model : mujoco.MjModel
    root : str
        Entity path of the scene, e.g. ``"world/scene"``.
    skip : sequence of str
        Geom name fragments to leave out (default :data:`SKIP_GEOMS`).
    flush_frames : int
        Frames buffered before the poses are sent (they are also sent by :meth:`flush`).
    """

    def __init__(
        self,
        stream: rr.RecordingStream,
        model: mujoco.MjModel,
        *,
        root: str = "world/scene",
        skip: Sequence[str] = SKIP_GEOMS,
        flush_frames: int = FLUSH_FRAMES,
    ) -> None:
        if not isinstance(model, mujoco.MjModel):
            from ..sim.boundary import wrapper_hint

            raise InputError(
                f"model must be a mujoco.MjModel, got {type(model).__name__}{wrapper_hint(model, 'model')}"
            )
        if not isinstance(flush_frames, int) or flush_frames < 1:
            raise InputError(f"flush_frames must be a positive integer, got {flush_frames!r}")
        self.stream, self.model, self.root = stream, model, root.rstrip("/")
        self.flush_frames = flush_frames
        self.geoms = visual_geoms(model, skip=skip)
        bodies = sorted({int(model.geom_bodyid[g]) for g in self.geoms})
        self.bodies = np.array(moving_bodies(model, bodies), dtype=int)
        self._fixed = [b for b in bodies if b not in set(self.bodies.tolist())]
        self._paths = {b: f"{self.root}/{entity_name(body_name(model, b))}" for b in bodies}
        self._timelines: list[str] | None = None
        self._times: dict[str, list[float | int]] = {}
        self._positions: list[np.ndarray] = []
        self._quats: list[np.ndarray] = []
        self.frames_logged = 0

    def body_path(self, body: int) -> str:
        """Entity path of a body that has visual geoms."""
        return self._paths[int(body)]

    def log_geometry(self, data: mujoco.MjData) -> int:
        """Log every visual geom (static) and the poses of the fixed bodies; returns the number of geoms."""
        model, stream = self.model, self.stream
        logged = 0
        for geom in self.geoms:
            shape = geom_archetype(model, int(geom))
            if shape is None:
                continue
            path = f"{self._paths[int(model.geom_bodyid[geom])]}/{entity_name(geom_name(model, int(geom)))}"
            stream.log(
                path,
                rr.Transform3D(
                    translation=model.geom_pos[geom],
                    quaternion=rr.Quaternion(xyzw=xyzw_from_wxyz(model.geom_quat[geom])),
                ),
                shape,
                static=True,
            )
            logged += 1
        for body in self._fixed:
            stream.log(self._paths[body], self._transform(data, body), static=True)
        return logged

    @staticmethod
    def _transform(data: mujoco.MjData, body: int) -> rr.Transform3D:
        return rr.Transform3D(
            translation=data.xpos[body], quaternion=rr.Quaternion(xyzw=xyzw_from_wxyz(data.xquat[body]))
        )

    def record(self, data: mujoco.MjData, times: dict[str, float | int]) -> None:
        """Buffer the poses of the moving bodies at ``times`` (timeline -> value; ``sim_time`` in seconds).

        Every call must name the same timelines. The buffer is sent every ``flush_frames`` frames.
        """
        if self._timelines is None:
            self._timelines = sorted(times)
        elif sorted(times) != self._timelines:
            raise InputError(f"record() timelines changed from {self._timelines} to {sorted(times)}")
        for name, value in times.items():
            self._times.setdefault(name, []).append(value)
        self._positions.append(data.xpos[self.bodies])  # fancy indexing copies
        self._quats.append(xyzw_from_wxyz(data.xquat[self.bodies]))  # rerun is xyzw
        if len(self._positions) >= self.flush_frames:
            self.flush()

    def flush(self) -> None:
        """Send the buffered poses (one column batch per body)."""
        if not self._positions:
            return
        indexes = [
            rr.TimeColumn(name, duration=values)
            if name == "sim_time"
            else rr.TimeColumn(name, sequence=values)
            for name, values in self._times.items()
        ]
        positions, quats = (
            np.stack(self._positions, axis=1),
            np.stack(self._quats, axis=1),
        )  # (bodies, frames, .)
        for k, body in enumerate(self.bodies):
            self.stream.send_columns(
                self._paths[int(body)],
                indexes=indexes,
                columns=rr.Transform3D.columns(translation=positions[k], quaternion=quats[k]),
            )
        self.frames_logged += len(self._positions)
        self._times, self._positions, self._quats = {}, [], []
