"""The simulated fixture (MJCF and measures); imported when an environment is built."""

from __future__ import annotations

import mujoco
import numpy as np

from ...sim.fixtures import (
    Fixture,
    add_body,
    add_solid,
    new_element,
    new_geom,
)


class NailFixture(Fixture):
    """A block on the table with a nail standing in it, held by friction.

    The nail is a body on a vertical slide joint whose ``frictionloss`` is the spec's holding force [N]: a blow
    whose force exceeds it drives the nail in. Success: driven at least ``success_depth`` [m].
    """

    def add_to(self, worldbody, table_top):
        s = self.spec
        half = np.asarray(s.block_size, dtype=float)
        centre = np.array(
            [table_top[0] + s.position[0], table_top[1] + s.position[1], table_top[2] + half[2]]
        )
        block = add_body(worldbody, "fixture_block", centre)
        add_solid(block, "fixture_block_g", "fixture_block_v", "box", half, (0.45, 0.3, 0.2, 1))
        standing = s.nail_exposed  # how far the nail sticks out of the block before the strike
        nail = add_body(block, "fixture_nail", (0, 0, half[2] + standing - s.nail_length / 2))
        # The wood holds the nail: its weight is compensated (a soft friction constraint would let it creep
        # down under gravity), and the friction constraint is made stiff, so only a blow moves it.
        nail.set("gravcomp", "1")
        nail.append(
            new_element(
                "joint",
                name="fixture_nail_slide",
                type="slide",
                axis="0 0 1",
                range=f"{-standing:.4f} 0",
                limited="true",
                frictionloss=f"{s.nail_friction:.4g}",
                damping="0.5",
                armature="0.001",
                solreffriction="0.004 1",
                solimpfriction="0.99 0.999 0.001",
            )
        )
        shank = (s.nail_radius, s.nail_length / 2)
        head = (2.5 * s.nail_radius, 0.002)
        for group in (0, 1):
            extra = {} if group == 0 else {"contype": "0", "conaffinity": "0"}
            # The shank passes through the block without touching it: only the head collides.
            nail.append(
                new_geom(
                    name=f"fixture_nail_shank{group}",
                    type="cylinder",
                    size=shank,
                    group=group,
                    contype="0",
                    conaffinity="0",
                    rgba=(0.6, 0.6, 0.65, 1),
                    mass="0.01",
                )
            )
            nail.append(
                new_geom(
                    name=f"fixture_nail_head{group}",
                    type="cylinder",
                    size=head,
                    pos=(0, 0, s.nail_length / 2 + head[1]),
                    group=group,
                    rgba=(0.7, 0.7, 0.75, 1),
                    mass="0.005",
                    **extra,
                )
            )

    def bind(self, model, part_bodies, gripper_geoms):
        super().bind(model, part_bodies, gripper_geoms)
        joint = self._id(mujoco.mjtObj.mjOBJ_JOINT, "fixture_nail_slide")
        self._qpos = int(model.jnt_qposadr[joint])
        self._dof = int(model.jnt_dofadr[joint])

    def reset(self, data, rng):
        data.qpos[self._qpos] = 0.0
        data.qvel[self._dof] = 0.0

    def measure(self, data):
        return {"nail_depth": float(-data.qpos[self._qpos])}

    def success(self, data):
        return self.measure(data)["nail_depth"] >= self.spec.success_depth

    def progress(self, data):
        return float(np.clip(self.measure(data)["nail_depth"] / self.spec.success_depth, 0.0, 1.0))
