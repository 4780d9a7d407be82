"""The one place that reaches through robosuite's wrappers to MuJoCo's own model and data.

robosuite wraps the ``mujoco.MjModel`` and ``mujoco.MjData`` of a simulation in classes of its own
(``env.sim.model``, ``env.sim.data``) and keeps the raw structs in private attributes. mink, ``mujoco.Renderer``
and every ``mujoco.mj_*`` function need the raw structs, so they are read here and nowhere else: should
robosuite rename them, this file is the one to change. A tool-construction environment offers them as
``env.mj_model`` / ``env.mj_data``; the functions below are for code that has only a robosuite ``MjSim``
(a composite controller, a plain robosuite env).

:class:`ToolEnv` is what the control, build and viz layers use of a tool-construction environment;
:class:`toolmacgyver.sim.env.ToolConstructionEnv` is one, and a test double need be no more than it lists.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from typing import TYPE_CHECKING, Any, Literal, Protocol

import mujoco
import numpy as np

if TYPE_CHECKING:
    from ..scenario import Scenario
    from ..segmentation.rgbd import RGBDFrame
    from .fixtures import Fixture
    from .grasp import GraspAssist
    from .magnets import MagnetSystem
    from .parts import PartObject


def mj_model(sim: Any) -> mujoco.MjModel:
    """The raw ``mujoco.MjModel`` of a robosuite ``MjSim`` (``env.sim``). Read it again after a hard reset:
    robosuite then builds a new one."""
    return sim.model._model


def mj_data(sim: Any) -> mujoco.MjData:
    """The raw ``mujoco.MjData`` of a robosuite ``MjSim`` (``env.sim``)."""
    return sim.data._data


def wrapper_hint(value: object, expected: Literal["model", "data"]) -> str:
    """For an error message about ``value``, which should have been a raw ``mujoco.MjModel`` (``expected=
    "model"``) or ``mujoco.MjData``: what to pass instead when it is robosuite's wrapper of one, else ``""``."""
    if not hasattr(value, {"model": "_model", "data": "_data"}[expected]):
        return ""
    return (
        f" (for a robosuite env pass env.mj_{expected}, or toolmacgyver.sim.boundary.mj_{expected}(env.sim))"
    )


class ToolEnv(Protocol):
    """What the motions, tool tests, build loop, perception and recorder use of a tool-construction
    environment (a robosuite ``ManipulationEnv`` with the parts, magnets and fixture of a scenario)."""

    #: The scenario the scene was built from.
    scenario: Scenario
    #: The candidate parts by id, with their specs and meshes.
    parts: Mapping[str, PartObject]
    #: Every magnet pair's state, and the engage / refuse / break events since the reset.
    magnets: MagnetSystem
    #: The grasp welds: which part the hand holds, and the grasp events.
    grasp_assist: GraspAssist
    #: The task's fixture (nail, bowl of beans, lettuce): ``measure(data)``, ``spec``.
    fixture: Fixture
    #: Part id -> MuJoCo body id of the part's root body.
    part_body_ids: Mapping[str, int]
    #: The table top's centre (3,) [m, world].
    table_offset: np.ndarray
    #: robosuite's robots; the first is the arm.
    robots: Sequence[Any]
    #: Draws the part placements of the next reset.
    rng: np.random.Generator
    #: Policy steps per second [Hz].
    control_freq: float
    #: Called as ``callback(env, info)`` after every step.
    step_callbacks: list[Callable[[Any, dict], None]]
    #: A part used whole as the tool (:class:`toolmacgyver.control.WholeTool`), or None; reset clears it.
    whole_tool: Any

    @property
    def mj_model(self) -> mujoco.MjModel:
        """The raw MuJoCo model."""
        ...

    @property
    def mj_data(self) -> mujoco.MjData:
        """The raw MuJoCo data."""
        ...

    def part_pose(self, part_id: str) -> tuple[np.ndarray, np.ndarray]:
        """World position (3,) [m] and orientation quat_wxyz (4,) of a part."""
        ...

    def step(self, action: np.ndarray) -> tuple[dict, float, bool, dict]:
        """robosuite's step: observations, reward, done, info."""
        ...

    def reset(self) -> dict:
        """robosuite's reset: the scene's initial state drawn with ``rng``; the observations."""
        ...

    def tool_intact(self) -> bool:
        """No magnet joint has broken since the last reset."""
        ...

    def _check_success(self) -> bool:
        """robosuite's success check: the task done with the tool in one piece."""
        ...

    def _gripper_model(self) -> Any:
        """robosuite's model of the arm's gripper (its geoms, joints and sites)."""
        ...

    def capture_rgbd(
        self, camera: str | None = None, *, width: int | None = None, height: int | None = None
    ) -> RGBDFrame:
        """An RGB-D frame of a scenario camera."""
        ...

    def close(self) -> None: ...
