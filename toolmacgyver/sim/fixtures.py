"""The base of every task's fixture (a nail to drive, a bowl of beans, a leaf to lift ...) and MJCF helpers.

A fixture adds its bodies to the task's MJCF and, once the simulation exists, measures its own outcome from the
physics (how far the nail went in, how many beans ride on a part ...). Each task's fixture lives with its task
(:mod:`toolmacgyver.tasks`); :func:`make_fixture` finds it by the spec's ``type``. Nothing here knows which
construction is being tested.
"""

from __future__ import annotations

import mujoco
import numpy as np
from robosuite.utils.mjcf_utils import array_to_string, new_body, new_element, new_geom

#: An object counts as lifted only this far [m] above where it must clear (a rim, its rest height).
LIFT_MARGIN = 0.005
#: Scenes with loose small bodies (beans) let MuJoCo put trees to sleep whose speeds stay below this [m/s,
#: rad/s]: a settled heap of beans keeps creeping at ~1e-4 and would never sleep at MuJoCo's default.
SLEEP_TOLERANCE = 0.002


def enable_sleeping(root) -> None:
    """Turn on MuJoCo's sleeping in the MJCF ``root``'s ``<option>`` with :data:`SLEEP_TOLERANCE`."""
    option = root.find("option")
    option.set("sleep_tolerance", f"{SLEEP_TOLERANCE:g}")
    flag = option.find("flag")
    if flag is None:
        flag = new_element("flag", name=None)
        option.append(flag)
    flag.set("sleep", "enable")


def add_solid(body, name, visual_name, kind, size, colour, *, pos=(0, 0, 0), quat=(1, 0, 0, 0), **physics):
    """A colliding geom (group 0, with ``physics`` attributes) and its visual twin (group 1) on ``body``."""
    shape = {"type": kind, "size": size, "pos": pos, "quat": array_to_string(quat), "rgba": colour}
    body.append(new_geom(name=name, group=0, **shape, **physics))
    body.append(new_geom(name=visual_name, group=1, contype="0", conaffinity="0", **shape))


#: A painted region stands this thick [m] on the table top (visual only).
PAINT = 0.0005


def add_goal_region(worldbody, centre_xy, half_size, table_z: float) -> None:
    """Paint the goal region of a task on the table: a flat green box of half extents ``half_size`` (2,) [m]
    around ``centre_xy`` (2,) [m, world] on the table top at height ``table_z`` [m]; visual only (no contact)."""
    goal = add_body(worldbody, "fixture_goal", (*centre_xy, table_z + PAINT))
    goal.append(
        new_geom(
            name="fixture_goal_v",
            type="box",
            size=(*half_size, PAINT),
            group=1,
            contype="0",
            conaffinity="0",
            rgba=(0.3, 0.8, 0.35, 0.6),
        )
    )


def add_body(parent, name, pos):
    body = new_body(name=name, pos=array_to_string(pos))
    parent.append(body)
    return body


class Fixture:
    """Base class: ``add_to(worldbody, table_top)``, ``bind(model, ...)``, ``reset(data, rng)``, ``measure(data)``
    (named figures), ``success(data)`` and ``progress(data)``; made with the task's ``[fixture]`` spec."""

    #: Whether the scene turns on MuJoCo's sleeping (bodies at rest are not simulated until something touches
    #: them, an equality binds them or their state is set), for fixtures made of many small loose bodies.
    sleeping = False

    def __init__(self, spec):
        self.spec = spec

    def add_to(self, worldbody, table_top: np.ndarray) -> None:
        raise NotImplementedError

    def bind(self, model: mujoco.MjModel, part_bodies: set[int], gripper_geoms: set[int]) -> None:
        self.model = model
        self._part_bodies = part_bodies
        self._gripper_geoms = gripper_geoms

    def reset(self, data: mujoco.MjData, rng: np.random.Generator) -> None:
        pass

    def measure(self, data: mujoco.MjData) -> dict[str, float]:
        raise NotImplementedError

    def success(self, data: mujoco.MjData) -> bool:
        raise NotImplementedError

    def progress(self, data: mujoco.MjData) -> float:
        """The fraction of the success threshold reached now, in [0, 1] (the shaped reward's task term)."""
        raise NotImplementedError

    def _id(self, kind, name) -> int:
        return mujoco.mj_name2id(self.model, kind, name)


def make_fixture(spec) -> Fixture:
    """The fixture for a scenario's ``[fixture]`` spec, made by the task that fixture type belongs to."""
    from ..tasks import task_for_fixture

    return task_for_fixture(spec.type).make_fixture(spec)


__all__ = [
    "LIFT_MARGIN",
    "Fixture",
    "add_body",
    "add_solid",
    "array_to_string",
    "enable_sleeping",
    "make_fixture",
    "new_element",
    "new_geom",
]
