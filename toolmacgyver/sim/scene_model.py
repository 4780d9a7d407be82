"""The pieces of a tool-construction scene's model that ``ToolConstructionEnv._load_model`` assembles: the
table arena with the scenario's cameras, the magnet system of the scenario's parts, the inactive weld
equalities that the magnets and the grasp assist switch on, and still air."""

from __future__ import annotations

from robosuite.models.arenas import TableArena
from robosuite.utils.mjcf_utils import new_element

from .. import rotations
from .magnets import WELD_SOLREF as WELD_SOLREF_VALUES
from .magnets import Magnet, MagnetPair, MagnetSystem

#: Solver parameters of the welds (magnets seat softer first, see toolmacgyver.sim.magnets).
WELD_SOLREF = " ".join(f"{v:g}" for v in WELD_SOLREF_VALUES)
WELD_SOLIMP = "0.9 0.95 0.001"


def magnet_system(scenario) -> MagnetSystem:
    """Every magnet of the scenario's parts, and a pair (with its weld's name) for every two on different
    parts, captured within the scenario's build distance and angle."""
    magnets = [
        Magnet(part.id, k, f"part_{part.id}_magnet{k}", f"part_{part.id}_root", m.polarity, m.strength)
        for part in scenario.parts
        for k, m in enumerate(part.magnets)
    ]
    pairs = [
        MagnetPair(a, b, weld=f"magnet_weld_{a.part}{a.index}_{b.part}{b.index}")
        for i, a in enumerate(magnets)
        for b in magnets[i + 1 :]
        if a.part != b.part
    ]
    build = scenario.build
    return MagnetSystem(pairs, build.capture_distance, build.capture_angle_deg)


def table_arena(scenario, *, table_full_size, table_friction, table_offset) -> TableArena:
    """robosuite's table arena at the origin, with the scenario's cameras looking where its specs say."""
    arena = TableArena(
        table_full_size=table_full_size,
        table_friction=table_friction,
        table_offset=table_offset,
    )
    arena.set_origin([0, 0, 0])
    for camera in (scenario.camera, *scenario.extra_cameras):
        arena.set_camera(
            camera_name=camera.name,
            pos=list(camera.position),
            quat=list(rotations.look_at(camera.position, camera.look_at)),  # image up: +x when vertical
            camera_attribs={"fovy": f"{camera.fovy_deg:g}"},
        )
    return arena


def weld(name: str, body1: str, body2: str):
    """An inactive weld equality between two bodies (a magnet pair's or a grasp's, switched on at run time)."""
    return new_element(
        "weld",
        name=name,
        body1=body1,
        body2=body2,
        active="false",
        solref=WELD_SOLREF,
        solimp=WELD_SOLIMP,
    )


def still_air(root) -> None:
    """Switch off MuJoCo's fluid model in the MJCF ``root``.

    robosuite's arena turns it on (air: density 1.2, viscosity 2e-5), which sizes each body's drag from its
    equivalent inertia box. The Rethink gripper's finger tips carry a placeholder inertia (0.01 kg m^2 on
    10 g: a 2.4 m box), so air held the Sawyer's wrist back with ~9 N m at 1 rad/s, its actuator's whole range:
    its carries stalled 11-14 deg short and its strikes were slowed. Air drag on these parts and beans at under
    1 m/s is negligible.
    """
    option = root.find("option")
    option.set("density", "0")
    option.set("viscosity", "0")
