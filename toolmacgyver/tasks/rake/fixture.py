"""The rake's fixture in the simulation: a free box puck on the table and a painted goal region."""

from __future__ import annotations

import mujoco
import numpy as np

from ...sim.fixtures import Fixture, add_body, add_goal_region, add_solid, array_to_string, new_element


class PuckFixture(Fixture):
    """A puck (a free box) to pull into a goal region painted on the table.

    ``measure``: the puck's ``puck_x``, ``puck_y`` [m] (world), its distance ``to_goal`` [m] from the goal's
    centre, ``pulled`` [m] (how much nearer the goal's centre it is than at the start) and ``in_goal`` (1 or 0).
    """

    def add_to(self, worldbody, table_top):
        s = self.spec
        half = np.asarray(s.size, dtype=float)
        self._start = np.array(
            [table_top[0] + s.position[0], table_top[1] + s.position[1], table_top[2] + half[2]]
        )
        self._goal = np.array([table_top[0] + s.goal_position[0], table_top[1] + s.goal_position[1]])
        puck = add_body(worldbody, "fixture_puck", self._start)
        puck.append(new_element("joint", name="fixture_puck_joint", type="free", damping="0.0005"))
        add_solid(
            puck,
            "fixture_puck_g",
            "fixture_puck_v",
            "box",
            half,
            (0.85, 0.25, 0.2, 1),
            mass=f"{s.mass:.4g}",
            friction=array_to_string(s.friction),
        )
        add_goal_region(worldbody, self._goal, s.goal_size, table_top[2])

    def bind(self, model, part_bodies, gripper_geoms):
        super().bind(model, part_bodies, gripper_geoms)
        self._body = self._id(mujoco.mjtObj.mjOBJ_BODY, "fixture_puck")
        self._qpos = int(model.jnt_qposadr[self._id(mujoco.mjtObj.mjOBJ_JOINT, "fixture_puck_joint")])
        self._dof = int(model.jnt_dofadr[self._id(mujoco.mjtObj.mjOBJ_JOINT, "fixture_puck_joint")])

    def reset(self, data, rng):
        data.qpos[self._qpos : self._qpos + 7] = [*self._start, 1, 0, 0, 0]
        data.qvel[self._dof : self._dof + 6] = 0.0

    @property
    def goal_xy(self) -> np.ndarray:
        """The goal's centre (2,) [m] in the world."""
        return self._goal.copy()

    def half_along(self, direction: np.ndarray) -> float:
        """The puck's half extent [m] along a horizontal unit ``direction`` (3,) (as it lies at the start)."""
        return float(np.abs(np.asarray(self.spec.size[:2]) @ np.abs(direction[:2])))

    def puck_position(self, data) -> np.ndarray:
        """The puck's centre (3,) [m] in the world."""
        return data.xpos[self._body].copy()

    def measure(self, data):
        xy = data.xpos[self._body, :2]
        to_goal = float(np.linalg.norm(xy - self._goal))
        inside = bool(np.all(np.abs(xy - self._goal) <= np.asarray(self.spec.goal_size)))
        return {
            "puck_x": float(xy[0]),
            "puck_y": float(xy[1]),
            "to_goal": to_goal,
            "pulled": float(np.linalg.norm(self._start[:2] - self._goal)) - to_goal,
            "in_goal": float(inside),
        }

    def success(self, data):
        return self.measure(data)["in_goal"] > 0

    def progress(self, data):
        """1 with the puck in the goal, else the share of its start's distance to the goal's centre that it has
        come nearer (0 where it is no nearer)."""
        measured = self.measure(data)
        if measured["in_goal"]:
            return 1.0
        start = float(np.linalg.norm(self._start[:2] - self._goal))
        return float(np.clip(measured["pulled"] / start, 0.0, 1.0))
