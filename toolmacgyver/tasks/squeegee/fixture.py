"""The squeegee's fixture in the simulation: beads (free spheres) in rows across a lane, and a painted goal."""

from __future__ import annotations

import mujoco
import numpy as np

from ...sim.fixtures import Fixture, add_body, add_goal_region, add_solid, new_element

#: Bead friction (sliding, torsional, rolling; condim 6): rolling friction stops a swept bead soon after the
#: blade does, instead of letting it roll on. MuJoCo takes the larger of two geoms' frictions, so against a
#: table or a blade of higher friction theirs decides the sliding.
BEAD_FRICTION = "0.3 0.005 0.001"
#: Each bead starts within this [m] of its place in the rows (drawn at every reset).
JITTER = 0.003


class BeadsFixture(Fixture):
    """Beads to sweep into a goal region painted on the table.

    ``measure``: ``beads_in_goal`` (bead centres inside the goal), ``beads_moved`` (beads more than a radius
    from where they started) and ``mean_to_goal`` [m] (the beads' mean distance from the goal's centre).
    """

    def add_to(self, worldbody, table_top):
        s = self.spec
        self._top = float(table_top[2])
        self._places = self._layout(np.asarray(table_top, dtype=float))
        self._goal = np.array([table_top[0] + s.goal_position[0], table_top[1] + s.goal_position[1]])
        for k, place in enumerate(self._places):
            bead = add_body(worldbody, f"fixture_bead{k}", place)
            bead.append(new_element("joint", name=f"fixture_bead{k}_joint", type="free", damping="0.0001"))
            add_solid(
                bead,
                f"fixture_bead{k}_g",
                f"fixture_bead{k}_v",
                "sphere",
                (s.bead_radius,),
                (0.25, 0.45, 0.85, 1),
                mass=f"{s.bead_mass:.4g}",
                friction=BEAD_FRICTION,
                condim="6",
            )
        add_goal_region(worldbody, self._goal, s.goal_size, table_top[2])

    def _layout(self, table_top: np.ndarray) -> np.ndarray:
        """The beads' start centres (n, 3): ``rows`` evenly spaced rows along the lane's x, beads evenly across
        its y, resting on the table."""
        s = self.spec
        per_row = -(-s.beads // s.rows)
        xs = np.linspace(-1.0, 1.0, s.rows) * (s.lane_size[0] - s.bead_radius) if s.rows > 1 else np.zeros(1)
        ys = (
            np.linspace(-1.0, 1.0, per_row) * (s.lane_size[1] - s.bead_radius) if per_row > 1 else np.zeros(1)
        )
        places = [(x, y) for x in xs for y in ys][: s.beads]
        centre = table_top[:2] + np.asarray(s.position)
        return np.array([[centre[0] + x, centre[1] + y, table_top[2] + s.bead_radius] for x, y in places])

    def bind(self, model, part_bodies, gripper_geoms):
        super().bind(model, part_bodies, gripper_geoms)
        kind = mujoco.mjtObj
        self._bodies = [self._id(kind.mjOBJ_BODY, f"fixture_bead{k}") for k in range(self.spec.beads)]
        joints = [self._id(kind.mjOBJ_JOINT, f"fixture_bead{k}_joint") for k in range(self.spec.beads)]
        self._qpos = [int(model.jnt_qposadr[j]) for j in joints]
        self._dofs = [int(model.jnt_dofadr[j]) for j in joints]

    def reset(self, data, rng):
        self._starts = self._places.copy()
        self._starts[:, :2] += rng.uniform(-JITTER, JITTER, size=(len(self._places), 2))
        for start, adr, dof in zip(self._starts, self._qpos, self._dofs, strict=True):
            data.qpos[adr : adr + 7] = [*start, 1, 0, 0, 0]
            data.qvel[dof : dof + 6] = 0.0

    @property
    def goal_xy(self) -> np.ndarray:
        """The goal's centre (2,) [m] in the world."""
        return self._goal.copy()

    def bead_positions(self, data) -> np.ndarray:
        """The beads' centres (n, 3) [m] in the world."""
        return data.xpos[self._bodies].copy()

    def lane_half_along(self, direction: np.ndarray) -> float:
        """The lane's half extent [m] along a horizontal unit ``direction`` (3,)."""
        return float(np.abs(np.asarray(self.spec.lane_size) @ np.abs(direction[:2])))

    def measure(self, data):
        xy = data.xpos[self._bodies, :2]
        inside = np.all(np.abs(xy - self._goal) <= np.asarray(self.spec.goal_size), axis=1)
        starts = getattr(self, "_starts", self._places)
        moved = np.linalg.norm(xy - starts[:, :2], axis=1) > self.spec.bead_radius
        return {
            "beads_in_goal": float(inside.sum()),
            "beads_moved": float(moved.sum()),
            "mean_to_goal": float(np.linalg.norm(xy - self._goal, axis=1).mean()),
        }

    def success(self, data):
        return self.measure(data)["beads_in_goal"] >= self.spec.success_beads

    def progress(self, data):
        return float(np.clip(self.measure(data)["beads_in_goal"] / self.spec.success_beads, 0.0, 1.0))
