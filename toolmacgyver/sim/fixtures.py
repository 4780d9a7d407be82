"""Task fixtures (a nail to drive, a bowl of beans, a piece of lettuce) and their success measures.

Each fixture adds its bodies to the task's MJCF and, once the simulation exists, measures its own outcome from
the physics: how far the nail went in, how many beans ride in a part above the bowl's rim, how high the lettuce
rests on a part. Nothing here knows which construction is being tested.
"""

from __future__ import annotations

import mujoco
import numpy as np
from robosuite.utils.mjcf_utils import array_to_string, new_body, new_element, new_geom

#: A bean or the lettuce counts as lifted only this far [m] above where it must clear (rim, rest height).
LIFT_MARGIN = 0.005
#: Beans start in a heap in the middle of the bowl: hexagonal layers of beans BEAN_GAP [m] apart (surface to
#: surface), each layer's disc HEAP_STEP bean diameters narrower than the one below it and offset into its
#: hollows. Bean friction (sliding, torsional, rolling; condim 6) keeps the heap standing instead of spreading
#: into a single layer over the floor, which a scoop only pushes about.
BEAN_GAP = 0.0005
HEAP_STEP = 0.5
BEAN_FRICTION = "0.8 0.005 0.0002"
#: Scenes with loose small bodies (beans) let MuJoCo put trees to sleep whose speeds stay below this [m/s,
#: rad/s]: a settled heap of beans keeps creeping at ~1e-4 and would never sleep at MuJoCo's default.
SLEEP_TOLERANCE = 0.002
#: The beans are given at most this long [s] of simulated time to come to rest in the bowl.
SETTLE_LIMIT = 3.0


def enable_sleeping(root) -> None:
    """Turn on MuJoCo's sleeping in the MJCF ``root``'s ``<option>`` with :data:`SLEEP_TOLERANCE`."""
    option = root.find("option")
    option.set("sleep_tolerance", f"{SLEEP_TOLERANCE:g}")
    flag = option.find("flag")
    if flag is None:
        flag = new_element("flag", name=None)
        option.append(flag)
    flag.set("sleep", "enable")


def _add_solid(body, name, visual_name, kind, size, colour, *, pos=(0, 0, 0), quat=(1, 0, 0, 0), **physics):
    """A colliding geom (group 0, with ``physics`` attributes) and its visual twin (group 1) on ``body``."""
    shape = {"type": kind, "size": size, "pos": pos, "quat": array_to_string(quat), "rgba": colour}
    body.append(new_geom(name=name, group=0, **shape, **physics))
    body.append(new_geom(name=visual_name, group=1, contype="0", conaffinity="0", **shape))


def _body(parent, name, pos):
    body = new_body(name=name, pos=array_to_string(pos))
    parent.append(body)
    return body


class Fixture:
    """Base class: ``add_to(worldbody, table_top)``, ``bind(model)``, ``reset(data, rng)``, ``measure(data)``."""

    spec = None
    #: Whether the scene turns on MuJoCo's sleeping (bodies at rest are not simulated until something touches
    #: them, an equality binds them or their state is set), for fixtures made of many small loose bodies.
    sleeping = False

    def add_to(self, worldbody, table_top: np.ndarray) -> None:
        raise NotImplementedError

    def bind(self, model: mujoco.MjModel, part_bodies: set[int], gripper_geoms: set[int]) -> None:
        self._model = model
        self._part_bodies = part_bodies
        self._gripper_geoms = gripper_geoms

    def reset(self, data: mujoco.MjData, rng: np.random.Generator) -> None:
        pass

    def measure(self, data: mujoco.MjData) -> dict[str, float]:
        raise NotImplementedError

    def success(self, data: mujoco.MjData) -> bool:
        raise NotImplementedError

    def _id(self, kind, name) -> int:
        return mujoco.mj_name2id(self._model, kind, name)


class NailFixture(Fixture):
    """A block on the table with a nail standing in it, held by friction.

    The nail is a body on a vertical slide joint whose ``frictionloss`` is the spec's holding force [N]: a blow
    whose force exceeds it drives the nail in. Success: driven at least ``success_depth`` [m].
    """

    def __init__(self, spec):
        self.spec = spec

    def add_to(self, worldbody, table_top):
        s = self.spec
        half = np.asarray(s.block_size, dtype=float)
        centre = np.array(
            [table_top[0] + s.position[0], table_top[1] + s.position[1], table_top[2] + half[2]]
        )
        block = _body(worldbody, "fixture_block", centre)
        _add_solid(block, "fixture_block_g", "fixture_block_v", "box", half, (0.45, 0.3, 0.2, 1))
        standing = s.nail_exposed  # how far the nail sticks out of the block before the strike
        nail = _body(block, "fixture_nail", (0, 0, half[2] + standing - s.nail_length / 2))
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


class BowlFixture(Fixture):
    """A bowl fixed to the table with beans (small free spheres) in it.

    Success: at least ``success_beans`` beans higher than the rim that rest on a part or on such a bean.
    Resting is read from the contacts, and MuJoCo reports none for sleeping bodies: a scoop held by the arm
    stays awake with everything on it (the robot never sleeps), a scoop left resting somewhere does not.
    """

    WALL_SEGMENTS = 16
    sleeping = True  # forty beans awake cost 2.7 ms of physics per env.step spread out, ~20 ms in a heap

    def __init__(self, spec):
        self.spec = spec

    def add_to(self, worldbody, table_top):
        s = self.spec
        base = np.array([table_top[0] + s.position[0], table_top[1] + s.position[1], table_top[2]])
        bowl = _body(worldbody, "fixture_bowl", base)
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
            _add_solid(
                bowl, f"fixture_bowl_{name}", f"fixture_bowl_{name}_v", kind, size, colour, pos=pos, quat=quat
            )

    def _add_beans(self, worldbody, starts, *, sleep):
        s = self.spec
        for k, start in enumerate(starts):
            bean = _body(worldbody, f"fixture_bean{k}", start[:3])
            if len(start) > 3:
                bean.set("quat", array_to_string(start[3:]))
            bean.set("sleep", sleep)
            bean.append(new_element("joint", name=f"fixture_bean{k}_joint", type="free", damping="0.0001"))
            _add_solid(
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
        bowl = _body(world.worldbody, "fixture_bowl", base)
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
        model = self._model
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


class LettuceFixture(Fixture):
    """A light lettuce leaf on the table, resting on its central rib so that its edges stand clear of it.

    Success: lifted at least ``success_height`` [m] above its resting height while it touches a part and
    neither the table nor the gripper (so it rests on the tool, not in the fingers).
    """

    def __init__(self, spec):
        self.spec = spec

    def add_to(self, worldbody, table_top):
        s = self.spec
        half = np.asarray(s.size, dtype=float)
        rib = float(s.rib_radius)
        # The body origin is the leaf's centre; the ribs hang below its +y and -y edges along its x axis.
        self._rest = np.array(
            [table_top[0] + s.position[0], table_top[1] + s.position[1], table_top[2] + 2 * rib + half[2]]
        )
        body = _body(worldbody, "fixture_lettuce", self._rest)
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
            _add_solid(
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
        model = self._model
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


def make_fixture(spec) -> Fixture:
    """The fixture for a scenario's ``[fixture]`` table."""
    return {"nail": NailFixture, "bowl": BowlFixture, "lettuce": LettuceFixture}[spec.type](spec)
