"""The simulated fixture (MJCF and measures); imported when an environment is built."""

from __future__ import annotations

import mujoco
import numpy as np

from ...sim.fixtures import (
    Fixture,
    add_body,
    add_solid,
    array_to_string,
    new_element,
)


class LettuceFixture(Fixture):
    """A light lettuce leaf on the table, resting on its central rib so that its edges stand clear of it.

    Success: lifted at least ``success_height`` [m] above its resting height while it touches a part and
    neither the table nor the gripper (so it rests on the tool, not in the fingers).
    """

    def add_to(self, worldbody, table_top):
        s = self.spec
        half = np.asarray(s.size, dtype=float)
        rib = float(s.rib_radius)
        # The body origin is the leaf's centre; the ribs hang below its +y and -y edges along its x axis.
        self._rest = np.array(
            [table_top[0] + s.position[0], table_top[1] + s.position[1], table_top[2] + 2 * rib + half[2]]
        )
        body = add_body(worldbody, "fixture_lettuce", self._rest)
        body.append(new_element("joint", name="fixture_lettuce_joint", type="free", damping="0.0005"))
        colour = (0.35, 0.75, 0.25, 1)
        leaf_mass = s.mass * (0.85 if rib > 0 else 1.0)
        shapes = [("leaf", "box", half, (0.0, 0.0, 0.0), (1, 0, 0, 0), leaf_mass)]
        if rib > 0:
            quat_x = (np.cos(np.pi / 4), 0.0, np.sin(np.pi / 4), 0.0)  # cylinder axis z -> x
            for k, sign in enumerate((1.0, -1.0)):
                shapes.append(
                    (
                        f"rib{k}",
                        "cylinder",
                        (rib, 0.9 * half[0]),
                        (0.0, sign * (half[1] - rib), -half[2] - rib),
                        quat_x,
                        0.5 * (s.mass - leaf_mass),
                    )
                )
        for name, kind, size, pos, quat, mass in shapes:
            add_solid(
                body,
                f"fixture_lettuce_{name}",
                f"fixture_lettuce_{name}_v",
                kind,
                size,
                colour,
                pos=pos,
                quat=quat,
                mass=f"{mass:.4g}",
                friction=array_to_string(s.friction),
                condim="4",
            )

    def bind(self, model, part_bodies, gripper_geoms):
        super().bind(model, part_bodies, gripper_geoms)
        self._body = self._id(mujoco.mjtObj.mjOBJ_BODY, "fixture_lettuce")
        self._qpos = int(model.jnt_qposadr[self._id(mujoco.mjtObj.mjOBJ_JOINT, "fixture_lettuce_joint")])
        self._table_geoms = {
            g
            for g in range(model.ngeom)
            if (mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_GEOM, g) or "").startswith("table")
        }

    def reset(self, data, rng):
        data.qpos[self._qpos : self._qpos + 7] = [*self._rest, 1, 0, 0, 0]

    def measure(self, data):
        model = self.model
        on_part = on_table = in_gripper = False
        geoms1, geoms2 = data.contact.geom1[: data.ncon].tolist(), data.contact.geom2[: data.ncon].tolist()
        for g1, g2 in zip(geoms1, geoms2, strict=True):
            b1, b2 = int(model.geom_bodyid[g1]), int(model.geom_bodyid[g2])
            if self._body not in (b1, b2):
                continue
            other_geom, other_body = (g2, b2) if b1 == self._body else (g1, b1)
            on_part |= other_body in self._part_bodies
            on_table |= other_geom in self._table_geoms
            in_gripper |= other_geom in self._gripper_geoms
        height = float(data.xpos[self._body, 2] - self._rest[2])
        resting = on_part and not on_table and not in_gripper
        return {"lettuce_height": height, "lettuce_on_part": float(resting)}

    def success(self, data):
        measured = self.measure(data)
        return measured["lettuce_on_part"] > 0 and measured["lettuce_height"] >= self.spec.success_height

    def progress(self, data):
        """The leaf's height over ``success_height`` while it rests on a part, else 0."""
        measured = self.measure(data)
        fraction = measured["lettuce_on_part"] * measured["lettuce_height"] / self.spec.success_height
        return float(np.clip(fraction, 0.0, 1.0))
