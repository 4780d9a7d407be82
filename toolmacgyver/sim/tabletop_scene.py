"""A plain MuJoCo table scene with objects of varied shape, for testing and benchmarking scene perception.

A table (box) over a floor, 4-6 objects resting on it at seeded random places (box, upright or lying cylinder,
lying capsule, ellipsoid, thin flat plate, rotated long bar), an overhead and an oblique camera. Every object
is one geom named ``obj<i>``, so MuJoCo's segmentation rendering gives per-pixel ground truth. No robosuite:
the same XML loads with ``mujoco.MjModel.from_xml_string``.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Literal

import numpy as np
from scipy.spatial.transform import Rotation

from .. import rotations
from ..errors import InputError

ObjectKind = Literal["box", "cylinder", "lying_cylinder", "capsule", "ellipsoid", "plate", "bar"]
OBJECT_KINDS: tuple[ObjectKind, ...] = (
    "box",
    "cylinder",
    "lying_cylinder",
    "capsule",
    "ellipsoid",
    "plate",
    "bar",
)

#: Table half sizes [m] and height of its top above the floor [m] (robosuite's table is 0.8 m high).
TABLE_HALF_SIZE = (0.4, 0.3, 0.02)
TABLE_TOP = 0.8
#: Half-thickness of the thin flat plate [m].
PLATE_HALF_THICKNESS = 0.005

_COLORS = (
    (0.85, 0.2, 0.2),
    (0.2, 0.6, 0.9),
    (0.95, 0.75, 0.1),
    (0.3, 0.75, 0.3),
    (0.7, 0.3, 0.8),
    (0.9, 0.5, 0.2),
)


@dataclass(frozen=True)
class TabletopObject:
    """One object resting on the table.

    Attributes
    ----------
    name : str
        Geom name.
    kind : str
        One of :data:`OBJECT_KINDS`.
    geom_type : str
        MuJoCo geom type (``box``, ``cylinder``, ``capsule``, ``ellipsoid``).
    size : (3,) float
        MuJoCo geom ``size`` [m] (half sizes; unused entries 0).
    pos : (3,) float
        Geom centre [m], world frame.
    quat_wxyz : (4,) float
        Geom orientation.
    footprint_radius : float
        Radius [m] of a vertical cylinder around ``pos`` that contains the object.
    """

    name: str
    kind: str
    geom_type: str
    size: tuple[float, float, float]
    pos: tuple[float, float, float]
    quat_wxyz: tuple[float, float, float, float]
    footprint_radius: float

    def geom_xml(self, rgba: Sequence[float]) -> str:
        size = " ".join(f"{s:.6g}" for s in self.size if s > 0)
        pos = " ".join(f"{p:.6g}" for p in self.pos)
        quat = " ".join(f"{q:.9g}" for q in self.quat_wxyz)
        color = " ".join(f"{c:.3g}" for c in rgba)
        return (
            f'<geom name="{self.name}" type="{self.geom_type}" size="{size}" pos="{pos}" quat="{quat}" '
            f'rgba="{color}"/>'
        )


def make_object(
    name: str, kind: str, size: Sequence[float], x: float, y: float, yaw: float
) -> TabletopObject:
    """An object of ``kind`` with shape parameters ``size`` [m], resting on the table at (x, y), yawed.

    ``size`` is (hx, hy, hz) for box, plate (hz ignored) and bar; (radius, half-length) for cylinders and
    capsules (the capsule lies on its side, the half-length is the straight part's); (a, b, c) for ellipsoids.
    """
    if kind not in OBJECT_KINDS:
        raise InputError(f"kind must be one of {OBJECT_KINDS}, got {kind!r}")
    turn = Rotation.from_euler("z", yaw)
    lie = Rotation.from_euler("y", np.pi / 2)  # long axis from z to x
    s = [float(v) for v in size]
    if kind in ("box", "bar"):
        geom, dims, z, rotation, radius = "box", (s[0], s[1], s[2]), s[2], turn, float(np.hypot(s[0], s[1]))
    elif kind == "plate":
        geom, dims, z, rotation = "box", (s[0], s[1], PLATE_HALF_THICKNESS), PLATE_HALF_THICKNESS, turn
        radius = float(np.hypot(s[0], s[1]))
    elif kind == "cylinder":
        geom, dims, z, rotation, radius = "cylinder", (s[0], s[1], 0.0), s[1], turn, s[0]
    elif kind == "lying_cylinder":
        geom, dims, z, rotation, radius = (
            "cylinder",
            (s[0], s[1], 0.0),
            s[0],
            turn * lie,
            float(np.hypot(*s[:2])),
        )
    elif kind == "capsule":
        geom, dims, z, rotation, radius = "capsule", (s[0], s[1], 0.0), s[0], turn * lie, s[0] + s[1]
    else:
        geom, dims, z, rotation, radius = "ellipsoid", (s[0], s[1], s[2]), s[2], turn, max(s[0], s[1])
    return TabletopObject(
        name,
        kind,
        geom,
        dims,
        (x, y, TABLE_TOP + z),
        tuple(float(q) for q in rotations.quat_from_rotation(rotation)),
        radius,
    )


def _random_size(kind: str, rng: np.random.Generator) -> tuple[float, float, float]:
    u = rng.uniform
    if kind == "box":
        return (u(0.015, 0.05), u(0.015, 0.05), u(0.015, 0.05))
    if kind in ("cylinder", "lying_cylinder"):
        return (u(0.015, 0.04), u(0.02, 0.06), 0.0)
    if kind == "capsule":
        return (u(0.012, 0.03), u(0.03, 0.07), 0.0)
    if kind == "ellipsoid":
        return (u(0.02, 0.05), u(0.02, 0.05), u(0.015, 0.04))
    if kind == "plate":
        return (u(0.03, 0.07), u(0.03, 0.06), PLATE_HALF_THICKNESS)
    return (u(0.08, 0.13), u(0.01, 0.02), u(0.01, 0.02))  # bar


def random_objects(
    rng: np.random.Generator,
    n: int = 5,
    *,
    kinds: Sequence[str] | None = None,
    min_gap: float = 0.03,
    edge_margin: float = 0.02,
    max_tries: int = 2000,
) -> list[TabletopObject]:
    """``n`` objects of distinct kinds at random non-overlapping places on the table.

    Parameters
    ----------
    rng : numpy.random.Generator
    n : int
        Number of objects, at most ``len(kinds)``.
    kinds : sequence of str, optional
        Kinds to draw from without replacement (default :data:`OBJECT_KINDS`).
    min_gap : float
        Smallest distance [m] between the footprint circles of two objects.
    edge_margin : float
        Smallest distance [m] between a footprint circle and the table's edge.
    """
    kinds = tuple(OBJECT_KINDS if kinds is None else kinds)
    if not 1 <= n <= len(kinds):
        raise InputError(f"n must lie in [1, {len(kinds)}] (one object per kind), got {n}")
    chosen = [str(k) for k in rng.choice(np.array(kinds), size=n, replace=False)]
    objects: list[TabletopObject] = []
    for i, kind in enumerate(chosen):
        size = _random_size(kind, rng)
        for _ in range(max_tries):
            yaw = rng.uniform(-np.pi, np.pi)
            probe = make_object(f"obj{i}", kind, size, 0.0, 0.0, yaw)
            reach = np.array(TABLE_HALF_SIZE[:2]) - probe.footprint_radius - edge_margin
            x, y = rng.uniform(-reach, reach)
            if all(
                np.hypot(x - o.pos[0], y - o.pos[1]) >= probe.footprint_radius + o.footprint_radius + min_gap
                for o in objects
            ):
                objects.append(make_object(f"obj{i}", kind, size, float(x), float(y), float(yaw)))
                break
        else:
            raise InputError(
                f"could not place {n} objects {min_gap} m apart on the table in {max_tries} tries"
            )
    return objects


def _look_at_xyaxes(eye: np.ndarray, target: np.ndarray) -> str:
    """MuJoCo ``xyaxes`` of a camera at ``eye`` looking at ``target`` (its -z axis), image up towards +z."""
    forward = (target - eye) / np.linalg.norm(target - eye)
    right = np.cross(forward, (0.0, 0.0, 1.0))
    right /= np.linalg.norm(right)
    up = np.cross(right, forward)
    return " ".join(f"{v:.9g}" for v in (*right, *up))


def tabletop_xml(
    objects: Sequence[TabletopObject],
    *,
    overhead_height: float = 0.8,
    oblique_eye: Sequence[float] = (0.55, -0.35, 0.55),
    fovy: float = 45.0,
    offscreen: tuple[int, int] = (640, 480),
) -> str:
    """MJCF of the table, the floor, ``objects`` and two cameras, ``overhead`` and ``oblique``.

    Parameters
    ----------
    overhead_height : float
        Height [m] of the overhead camera above the table top, looking straight down.
    oblique_eye : (3,) float
        Position [m] of the oblique camera relative to the table-top centre; it looks at that centre.
    fovy : float
        Vertical field of view [deg] of both cameras.
    offscreen : (int, int)
        Offscreen buffer width and height [px] (the largest renderable image).
    """
    centre = np.array([0.0, 0.0, TABLE_TOP])
    eye = centre + np.asarray(oblique_eye, dtype=np.float64)
    hx, hy, hz = TABLE_HALF_SIZE
    geoms = "\n    ".join(o.geom_xml((*_COLORS[i % len(_COLORS)], 1.0)) for i, o in enumerate(objects))
    return f"""<mujoco model="tabletop">
  <visual><global offwidth="{offscreen[0]}" offheight="{offscreen[1]}"/></visual>
  <worldbody>
    <light pos="0 0 3" dir="0 0 -1" directional="true"/>
    <geom name="floor" type="plane" size="3 3 0.1" rgba="0.5 0.5 0.5 1"/>
    <geom name="table" type="box" size="{hx} {hy} {hz}" pos="0 0 {TABLE_TOP - hz}" rgba="0.8 0.7 0.55 1"/>
    {geoms}
    <camera name="overhead" pos="0 0 {TABLE_TOP + overhead_height}" fovy="{fovy}"/>
    <camera name="oblique" pos="{eye[0]:.6g} {eye[1]:.6g} {eye[2]:.6g}"
            xyaxes="{_look_at_xyaxes(eye, centre)}" fovy="{fovy}"/>
  </worldbody>
</mujoco>
"""
