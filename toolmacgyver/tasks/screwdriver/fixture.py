"""The simulated fixture (MJCF and measures); imported when an environment is built."""

from __future__ import annotations

import mujoco
import numpy as np

from ... import rotations
from ...sim.fixtures import Fixture, add_body, add_solid, array_to_string, new_element
from . import JAW_HALF_LENGTH

#: The post leaves this gap [m] under the head, so the head turns without rubbing on it.
POST_GAP = 0.001
#: The post's radius, as a fraction of the head's.
POST_RADIUS = 0.8
#: Viscous damping of the screw's hinge [N m s/rad] and its rotor inertia [kg m^2]: small, so the friction
#: torque is what resists; they only keep the hinge from ringing.
DAMPING = 0.002
ARMATURE = 0.0005
#: Solver parameters of the hinge's friction: stiff, so that a torque below ``turn_torque`` does not creep it
#: round (as the nail's, see the hammer's fixture).
SOLREF_FRICTION = "0.004 1"
SOLIMP_FRICTION = "0.99 0.999 0.001"
HEAD_COLOUR = (0.72, 0.72, 0.76, 1)


class ScrewFixture(Fixture):
    """A slotted screw head on a post, turning about the vertical against a friction torque.

    The head's body frame has its origin at the middle of the slot's floor, its x axis along the slot; the
    hinge's ``frictionloss`` is the spec's ``turn_torque`` [N m]. Measure: ``screw_angle_deg``, the angle
    turned since the reset (signed, [deg]). Success: ``|angle| >= success_angle_deg``.
    """

    def add_to(self, worldbody, table_top):
        s = self.spec
        radius, depth, width = float(s.head_radius), float(s.slot_depth), float(s.slot_width)
        floor = np.array(
            [table_top[0] + s.position[0], table_top[1] + s.position[1], table_top[2] + s.head_height]
        )
        self.floor = floor
        post_half = 0.5 * (s.head_height - depth - POST_GAP)
        post = add_body(worldbody, "fixture_screw_post", (floor[0], floor[1], table_top[2] + post_half))
        add_solid(
            post,
            "fixture_screw_post_g",
            "fixture_screw_post_v",
            "cylinder",
            (POST_RADIUS * radius, post_half),
            (0.45, 0.3, 0.2, 1),
        )
        head = add_body(worldbody, "fixture_screw", floor)
        head.set("quat", array_to_string(rotations.quat_from_yaw(np.radians(s.slot_yaw_deg))))
        head.append(
            new_element(
                "joint",
                name="fixture_screw_hinge",
                type="hinge",
                axis="0 0 1",
                frictionloss=f"{s.turn_torque:.6g}",
                damping=f"{DAMPING:g}",
                armature=f"{ARMATURE:g}",
                solreffriction=SOLREF_FRICTION,
                solimpfriction=SOLIMP_FRICTION,
            )
        )
        jaw = (JAW_HALF_LENGTH * radius, 0.5 * s.jaw_width, 0.5 * depth)
        shapes = [("disc", "cylinder", (radius, 0.5 * depth), (0.0, 0.0, -0.5 * depth))]
        for k, sign in enumerate((1.0, -1.0)):
            shapes.append((f"jaw{k}", "box", jaw, (0.0, sign * (0.5 * width + jaw[1]), 0.5 * depth)))
        for name, kind, size, pos in shapes:
            add_solid(
                head,
                f"fixture_screw_{name}",
                f"fixture_screw_{name}_v",
                kind,
                size,
                HEAD_COLOUR,
                pos=pos,
                friction=array_to_string(s.friction),
                mass="0.01",
            )

    def bind(self, model, part_bodies, gripper_geoms):
        super().bind(model, part_bodies, gripper_geoms)
        joint = self._id(mujoco.mjtObj.mjOBJ_JOINT, "fixture_screw_hinge")
        self._qpos = int(model.jnt_qposadr[joint])
        self._dof = int(model.jnt_dofadr[joint])

    def reset(self, data, rng):
        data.qpos[self._qpos] = 0.0
        data.qvel[self._dof] = 0.0

    def measure(self, data):
        return {"screw_angle_deg": float(np.degrees(data.qpos[self._qpos]))}

    def success(self, data):
        return abs(self.measure(data)["screw_angle_deg"]) >= self.spec.success_angle_deg

    def progress(self, data):
        """The angle turned (either way) over ``success_angle_deg``, in [0, 1]."""
        turned = abs(self.measure(data)["screw_angle_deg"])
        return float(np.clip(turned / self.spec.success_angle_deg, 0.0, 1.0))
