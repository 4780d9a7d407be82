"""A private MuJoCo model of an imagined tool: its parts as solids completed from their perceived clouds, joined
by a weld at the told magnets, held by a hand that follows a commanded path, beside a task's fixture.

It shares nothing with the main simulation: its own model and data, built from an :class:`ImaginedTool`
and the fixture's spec only.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from ..physics import SEATING_SOLREF, WELD_SOLREF, glue_weld, pull_off_load
from .tool import ImaginedTool

#: Physics timestep [s] of the imagined scene (robosuite's default, the main simulation's).
TIMESTEP = 0.002
#: The imagined magnets seat on the main simulation's soft weld (:data:`toolmacgyver.physics.SEATING_SOLREF`)
#: for this long [s], then hold on its seated one (``WELD_SOLREF``). The imagined parts touch each other, so
#: a head that reaches round the handle (a lip, a hook) bears on it as the real one does (the hammer scene's
#: D: up to 26 N of contact at its lip's tip in the real blow).
SEATING_TIME = 0.3
#: The hand: the arm's apparent mass at the hand [kg] and the stiffness [N/m] of the drive that holds it to
#: its path (critically damped). An arm is neither rigid nor limp: a hand that follows its path rigidly
#: loaded every imagined joint with 100-200 N at the nail, as the parts could not give.
HAND_MASS = 2.0
HAND_STIFFNESS = 2000.0
#: MuJoCo friction (sliding, torsional, rolling) of the imagined parts: the scenario parts' default.
PART_FRICTION = (1.0, 0.005, 0.0001)


def _floats(values) -> str:
    return " ".join(f"{float(v):.6g}" for v in np.ravel(values))


@dataclass
class ImaginedScene:
    """The compiled model and its data, with the ids a test needs.

    ``hand``: the body holding the handle at the grip, on three slide joints whose motion the test
    prescribes (:meth:`move_hand`); ``bodies[part]``: each part's body;
    ``joint``: the magnet weld's equality id.
    """

    model: mujoco.MjModel
    data: mujoco.MjData
    bodies: dict[str, int]
    hand: int
    joint: int

    def joint_load(self) -> float:
        """The magnet weld's pull-off-equivalent load [N] now (0 when it is off)."""
        data = self.data
        if not data.eq_active[self.joint] or data.nefc == 0:
            return 0.0
        rows = np.flatnonzero(
            (data.efc_type[: data.nefc] == mujoco.mjtConstraint.mjCNSTR_EQUALITY)
            & (data.efc_id[: data.nefc] == self.joint)
        )
        if rows.size < 6:
            return 0.0
        return pull_off_load(data.efc_force[rows[:3]], data.efc_force[rows[3:6]])

    def move_hand(self, offset: np.ndarray, velocity: np.ndarray) -> None:
        """Command the hand to ``offset`` (3,) [m] from where it started, moving at ``velocity`` (3,) [m/s]:
        its drive's set point leads the path by the lag a steady motion has on it, so the hand keeps to the
        path until something resists it (:data:`HAND_MASS`, :data:`HAND_STIFFNESS`)."""
        self.data.ctrl[:3] = np.asarray(offset) + np.asarray(velocity) * _hand_damping() / HAND_STIFFNESS


def build_scene(
    tool: ImaginedTool,
    rotation: np.ndarray,
    translation: np.ndarray,
    fixture_xml: str = "",
) -> ImaginedScene:
    """The imagined ``tool`` moved by ``rotation`` (3, 3) and ``translation`` (3,) [m] (a point ``x`` of the
    assembled tool goes to ``rotation @ x + translation``), held at its grip by the hand (the handle is part
    of the hand's body, which a stiff drive moves: :meth:`ImaginedScene.move_hand`), beside
    ``fixture_xml`` (MJCF bodies for the worldbody; the table's top is z = 0).

    Each part is its :func:`~toolmacgyver.predict.tool.columns` boxes at the tool's density, and the weld is
    glued where the head comes to rest (:func:`seat`), as the main simulation's magnets are. The two parts
    touch (see :data:`SEATING_TIME`), so contact between them carries load beside the joint.
    """
    rotation, translation = np.asarray(rotation, float), np.asarray(translation, float)
    grip = rotation @ tool.grip + translation
    origins = {
        tool.handle: grip
    }  # the handle's body frame is the hand's (at the grip), the head's its centre
    geoms = {}
    for part in tool.parts:
        placed_rotation, placed_translation = tool.placed[part]
        quat = np.zeros(4)
        mujoco.mju_mat2Quat(quat, (rotation @ placed_rotation).ravel())  # the part's seen axes, in the scene
        centres, halves = tool.solids[part]
        centres = (centres @ placed_rotation.T + placed_translation) @ rotation.T + translation
        origin = origins.setdefault(part, centres.mean(axis=0))
        geoms[part] = "".join(
            f'<geom type="box" pos="{_floats(c - origin)}" quat="{_floats(quat)}" size="{_floats(h)}" '
            f'density="{tool.density:.6g}" friction="{_floats(PART_FRICTION)}" condim="4"/>'
            for c, h in zip(centres, halves, strict=True)
        )
    joint_point = rotation @ tool.joint.point + translation
    xml = f"""
<mujoco model="imagined_tool">
  <option timestep="{TIMESTEP}" integrator="implicitfast"/>
  <worldbody>
    <geom name="table" type="plane" size="1 1 0.01" pos="0 0 0"/>
    {fixture_xml}
    <body name="hand" pos="{_floats(grip)}" gravcomp="1">
      <inertial pos="0 0 0" mass="{HAND_MASS:.6g}" diaginertia="1e-3 1e-3 1e-3"/>
      <joint name="hand_x" type="slide" axis="1 0 0"/><joint name="hand_y" type="slide" axis="0 1 0"/>
      <joint name="hand_z" type="slide" axis="0 0 1"/>
      <body name="{tool.handle}" gravcomp="1">{geoms[tool.handle]}</body>
    </body>
    <body name="{tool.head}" pos="{_floats(origins[tool.head])}"><freejoint/>{geoms[tool.head]}</body>
  </worldbody>
  <actuator>
    {"".join(f'<position joint="hand_{a}" kp="{HAND_STIFFNESS:.6g}" kv="{_hand_damping():.6g}"/>' for a in "xyz")}
  </actuator>
  <equality>
    <weld name="joint" body1="{tool.handle}" body2="{tool.head}" anchor="{_floats(joint_point - origins[tool.head])}"
          solref="{_floats(SEATING_SOLREF)}"/>
  </equality>
</mujoco>"""
    model = mujoco.MjModel.from_xml_string(xml)
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    body = {part: model.body(part).id for part in tool.parts}
    scene = ImaginedScene(model, data, body, model.body("hand").id, model.equality("joint").id)
    seat(scene)
    return scene


def _hand_damping() -> float:
    """[N s/m] critical damping of the hand's drive."""
    return 2.0 * float(np.sqrt(HAND_STIFFNESS * HAND_MASS))


def seat(scene: ImaginedScene) -> None:
    """Let the head settle against the handle on a soft weld for :data:`SEATING_TIME`, then glue the weld
    where it rests and make it stiff (:data:`toolmacgyver.physics.WELD_SOLREF`): the magnets hold where the
    parts' surfaces let them sit, as :meth:`toolmacgyver.sim.magnets.MagnetSystem` seats them. The hand holds
    still meanwhile."""
    model, data = scene.model, scene.data
    gravity = model.opt.gravity.copy()
    model.opt.gravity[:] = 0.0  # seating is the magnets' pull, not the parts falling
    for _ in range(int(np.ceil(SEATING_TIME / model.opt.timestep))):
        mujoco.mj_step(model, data)
    model.opt.gravity[:] = gravity
    handle, head = (int(model.eq_obj1id[scene.joint]), int(model.eq_obj2id[scene.joint]))
    glue_weld(model, data, scene.joint, handle, head, anchor_b=model.eq_data[scene.joint, 0:3].copy())
    model.eq_solref[scene.joint] = WELD_SOLREF
    dof = int(model.body_dofadr[head])
    data.qvel[dof : dof + 6] = 0.0
    mujoco.mj_forward(model, data)
