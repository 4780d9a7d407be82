"""The simulated fixture (MJCF and measures); imported when an environment is built."""

from __future__ import annotations

import mujoco
import numpy as np

from ...sim.fixtures import (
    LIFT_MARGIN,
    Fixture,
    add_body,
    add_solid,
    array_to_string,
    enable_sleeping,
    new_element,
)

#: Beans start in a heap in the middle of the bowl: hexagonal layers of beans BEAN_GAP [m] apart (surface to
#: surface), each layer's disc HEAP_STEP bean diameters narrower than the one below it and offset into its
#: hollows. Bean friction (sliding, torsional, rolling; condim 6) keeps the heap standing instead of spreading
#: into a single layer over the floor, which a scoop only pushes about.
BEAN_GAP = 0.0005
HEAP_STEP = 0.5
BEAN_FRICTION = "0.8 0.005 0.0002"
#: The beans are given at most this long [s] of simulated time to come to rest in the bowl.
SETTLE_LIMIT = 3.0


class BowlFixture(Fixture):
    """A bowl fixed to the table with beans (small free spheres) in it.

    Success: at least ``success_beans`` beans higher than the rim that rest on a part or on such a bean.
    Resting is read from the contacts, and MuJoCo reports none for sleeping bodies: a scoop held by the arm
    stays awake with everything on it (the robot never sleeps), a scoop left resting somewhere does not.
    """

    WALL_SEGMENTS = 16
    sleeping = True  # forty beans awake cost 2.7 ms of physics per env.step spread out, ~20 ms in a heap

    def add_to(self, worldbody, table_top):
        s = self.spec
        base = np.array([table_top[0] + s.position[0], table_top[1] + s.position[1], table_top[2]])
        bowl = add_body(worldbody, "fixture_bowl", base)
        self._add_bowl(bowl)
        self._bean_starts = self._settled(base, self._bean_layout(base))
        self._add_beans(worldbody, self._bean_starts, sleep="init")
        self._rim_z = base[2] + s.depth

    def _add_bowl(self, bowl):
        s = self.spec
        colour = (0.85, 0.85, 0.8, 1)
        t = s.wall_thickness
        geoms = [("bottom", "cylinder", (s.radius, t / 2), (0, 0, t / 2), (1, 0, 0, 0))]
        arc = 2 * np.pi * s.radius / self.WALL_SEGMENTS
        for k in range(self.WALL_SEGMENTS):
            angle = 2 * np.pi * k / self.WALL_SEGMENTS
            pos = (s.radius * np.cos(angle), s.radius * np.sin(angle), s.depth / 2)
            quat = (np.cos(angle / 2), 0, 0, np.sin(angle / 2))
            geoms.append((f"wall{k}", "box", (t / 2, 0.55 * arc, s.depth / 2), pos, quat))
        for name, kind, size, pos, quat in geoms:
            add_solid(
                bowl, f"fixture_bowl_{name}", f"fixture_bowl_{name}_v", kind, size, colour, pos=pos, quat=quat
            )

    def _add_beans(self, worldbody, starts, *, sleep):
        s = self.spec
        for k, start in enumerate(starts):
            bean = add_body(worldbody, f"fixture_bean{k}", start[:3])
            if len(start) > 3:
                bean.set("quat", array_to_string(start[3:]))
            bean.set("sleep", sleep)
            bean.append(new_element("joint", name=f"fixture_bean{k}_joint", type="free", damping="0.0001"))
            add_solid(
                bean,
                f"fixture_bean{k}_g",
                f"fixture_bean{k}_v",
                "sphere",
                (s.bean_radius,),
                (0.55, 0.3, 0.15, 1),
                mass=f"{s.bean_mass:.4g}",
                friction=BEAN_FRICTION,
                condim="6",
            )

    def _settled(self, base, lattice):
        """Where the beans come to rest when dropped from ``lattice`` into the bowl (poses (n, 7)).

        They settle once, in a scene of the bowl and the beans alone with the task's physics options, so
        that every reset puts them back at rest and asleep (MuJoCo's sleep policy ``init``): a resting heap
        costs nothing to simulate until the spoon touches it, and nothing settles again after a reset.
        """
        from robosuite.models.world import MujocoWorldBase

        world = MujocoWorldBase()
        enable_sleeping(world.root)
        bowl = add_body(world.worldbody, "fixture_bowl", base)
        self._add_bowl(bowl)
        self._add_beans(world.worldbody, lattice, sleep="allowed")
        model = world.get_model(mode="mujoco")
        data = mujoco.MjData(model)
        mujoco.mj_forward(model, data)
        for _ in range(int(SETTLE_LIMIT / model.opt.timestep)):
            mujoco.mj_step(model, data)
            if data.ntree_awake == 0:
                break
        return [data.qpos[7 * k : 7 * k + 7].copy() for k in range(len(lattice))]

    def _bean_layout(self, base):
        """Start positions of the beans: a heap of hexagonal layers in the middle of the floor (see
        :data:`HEAP_STEP`), its base as narrow as holds them all, each layer in the hollows of the one below."""
        s = self.spec
        pitch = 2 * s.bean_radius + BEAN_GAP
        usable = s.radius - s.wall_thickness - s.bean_radius - BEAN_GAP
        rows = np.arange(-int(usable / pitch) - 1, int(usable / pitch) + 2)
        lattice = np.array([(i + 0.5 * j, j * np.sqrt(3) / 2) for i in rows for j in rows]) * pitch

        def layers(base_reach):
            """The heap's layers (each an (n, 2) array of sites, middle first) on a base of this radius."""
            out, layer = [], 0
            while (reach := base_reach - layer * HEAP_STEP * 2 * s.bean_radius) >= 0:
                sites = lattice + (layer % 3) * pitch * np.array([0.5, np.sqrt(3) / 6])
                sites = sites[np.hypot(*sites.T) <= reach + 1e-9]
                out.append(sites[np.argsort(np.hypot(*sites.T), kind="stable")])
                layer += 1
            return out

        base_reach = next(
            (r for r in np.arange(pitch, usable + 1e-9, pitch / 4) if sum(map(len, layers(r))) >= s.beans),
            None,
        )
        heap = layers(base_reach if base_reach is not None else usable)
        starts = []
        for layer, sites in enumerate(heap):
            z = s.wall_thickness + s.bean_radius + BEAN_GAP + layer * pitch * np.sqrt(2.0 / 3.0)
            starts += [base + np.array([x, y, z]) for x, y in sites[: s.beans - len(starts)]]
        while len(starts) < s.beans:  # more beans than the widest heap holds: stack the rest over the middle
            z = starts[-1][2] + pitch
            starts += [base + np.array([x, y, z]) for x, y in heap[0][: s.beans - len(starts)]]
        return starts

    def bind(self, model, part_bodies, gripper_geoms):
        super().bind(model, part_bodies, gripper_geoms)
        self._bean_bodies = [
            self._id(mujoco.mjtObj.mjOBJ_BODY, f"fixture_bean{k}") for k in range(self.spec.beans)
        ]
        self._bean_qpos = [
            int(model.jnt_qposadr[self._id(mujoco.mjtObj.mjOBJ_JOINT, f"fixture_bean{k}_joint")])
            for k in range(self.spec.beans)
        ]
        self._bean_dofs = [int(model.body_dofadr[b]) for b in self._bean_bodies]

    def reset(self, data, rng):
        for start, adr in zip(self._bean_starts, self._bean_qpos, strict=True):
            data.qpos[adr : adr + 7] = start
        for dof in self._bean_dofs:
            data.qvel[dof : dof + 6] = 0.0

    def measure(self, data):
        model = self.model
        above = {b for b in self._bean_bodies if data.xpos[b, 2] > self._rim_z + LIFT_MARGIN}
        touching: dict[int, set[int]] = {b: set() for b in above}
        bodies1 = model.geom_bodyid[data.contact.geom1[: data.ncon]]
        bodies2 = model.geom_bodyid[data.contact.geom2[: data.ncon]]
        for b1, b2 in zip(bodies1.tolist(), bodies2.tolist(), strict=True):
            if b1 in touching:
                touching[b1].add(b2)
            if b2 in touching:
                touching[b2].add(b1)
        carried = {b for b, others in touching.items() if others & self._part_bodies}
        grew = True
        while grew:  # beans resting on carried beans are carried too
            more = {b for b, others in touching.items() if b not in carried and others & carried}
            carried |= more
            grew = bool(more)
        return {"beans_carried": float(len(carried)), "beans_above_rim": float(len(above))}

    def success(self, data):
        return self.measure(data)["beans_carried"] >= self.spec.success_beans

    def progress(self, data):
        return float(np.clip(self.measure(data)["beans_carried"] / self.spec.success_beans, 0.0, 1.0))
