"""robosuite environments for tool construction: a table with candidate parts carrying magnets, a fixture to
test the built tool on, and an overhead RGB-D camera.

``ToolConstructionEnv(robots, scenario=...)`` takes any scenario (a name in ``tasks/`` or a path to a spec);
each registered task (:mod:`toolmacgyver.tasks`) gets a subclass that fixes its shipped scenario
(``ToolConstructionHammer``, ``ToolConstructionSpoon``, ``ToolConstructionSpatula`` ...), defined here when the
task registers. robosuite registers every subclass of its environments by class name, so
``robosuite.make("ToolConstructionHammer", robots="Panda")`` works once :mod:`toolmacgyver` is imported. The
lifecycle follows robosuite's (``_load_model``, ``_setup_references``, ``_setup_observables``,
``_reset_internal``, ``reward``, ``_check_success``); the magnets act on every physics substep (see
:mod:`toolmacgyver.sim.magnets`). The rewards, sparse or staged, are :mod:`toolmacgyver.sim.rewards`' (its
constants are importable from here too), the object observables :mod:`toolmacgyver.sim.observables`' and
the pieces of the scene's model (arena, magnets, welds) :mod:`toolmacgyver.sim.scene_model`'s.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, ClassVar

import mujoco
import numpy as np
from robosuite.environments.manipulation.manipulation_env import ManipulationEnv
from robosuite.models.tasks import ManipulationTask

from .. import tasks
from ..errors import InputError
from . import boundary, rewards, scene_model
from .fixtures import enable_sleeping
from .grasp import GraspAssist
from .observables import object_observables
from .parts import PartObject
from .rewards import MAGNET_TANH as MAGNET_TANH
from .rewards import REACH_TANH as REACH_TANH
from .rewards import REWARD_APPROACH as REWARD_APPROACH
from .rewards import REWARD_ENGAGED as REWARD_ENGAGED
from .rewards import REWARD_GRASP as REWARD_GRASP
from .rewards import REWARD_PROGRESS as REWARD_PROGRESS
from .rewards import REWARD_REACH as REWARD_REACH
from .rewards import REWARD_SUCCESS
from .scene_model import WELD_SOLIMP as WELD_SOLIMP
from .scene_model import WELD_SOLREF as WELD_SOLREF

#: Gap left under a part when it is placed on the table [m]; it settles in the first steps.
PLACEMENT_DROP = 0.002

#: What the tool-construction environments change from robosuite's defaults: no camera observations and no
#: initialisation noise (renders and noise are opt-in), soft resets (stable ids, 2 ms instead of 160 ms), and a
#: long horizon, since a build-and-test attempt takes minutes of simulated time.
DEFAULTS: dict[str, Any] = {
    "use_camera_obs": False,
    "has_renderer": False,
    "has_offscreen_renderer": False,
    "initialization_noise": None,
    "hard_reset": False,
    "horizon": 100_000,
    "ignore_done": True,
    "camera_names": "overhead",
}


class ToolConstructionEnv(ManipulationEnv):
    """A robot at a table with the candidate parts of a scenario, their magnets and the task's fixture.

    Parameters
    ----------
    robots : str or list of str
        ``"Panda"`` or ``"Sawyer"`` (any single-arm robosuite manipulator).
    scenario : str, Path or Scenario
        A scenario name in ``tasks/`` (``"hammer"``), a path to a ``.toml`` spec, or a loaded
        :class:`toolmacgyver.scenario.Scenario`.
    seed : int, optional
        Seeds the part placements: two environments with the same seed reset identically (see
        :meth:`reseed`).
    use_object_obs : bool
        Observe the parts (``part_<id>_pos``, ``part_<id>_quat`` xyzw), the magnets (``magnets_engaged``,
        ``magnet_loads`` [N]), the fixture (``fixture_state``) and the grasp (``part_grasped``).
    reward_scale : float or None
        The reward on success (> 0, default 1); ``None`` leaves the rewards unscaled (success = 2.25), as in
        robosuite's ``Lift``.
    reward_shaping : bool
        ``False`` (default): sparse, ``reward_scale`` on success, else 0. ``True``: staged, below the success
        reward until success (see :mod:`toolmacgyver.sim.rewards`).
    **kwargs
        robosuite's usual keyword arguments (``controller_configs``, ``control_freq``, ``has_renderer``,
        ``camera_names`` ...), with the defaults of :data:`DEFAULTS`.
    """

    default_scenario: ClassVar[str | None] = None

    def __init__(
        self,
        robots,
        scenario=None,
        *,
        seed: int | None = None,
        use_object_obs: bool = True,
        reward_scale: float | None = 1.0,
        reward_shaping: bool = False,
        **kwargs,
    ):
        from ..scenario import Scenario, load_scenario

        #: robosuite's GymWrapper reads the reward range from ``reward_scale``.
        self.reward_scale = rewards.checked_reward_scale(reward_scale)
        if not isinstance(reward_shaping, bool | np.bool_):
            raise InputError(f"reward_shaping must be True or False, got {reward_shaping!r}")
        self.reward_shaping = bool(reward_shaping)
        scenario = scenario if scenario is not None else self.default_scenario
        if scenario is None:
            raise InputError(
                "ToolConstructionEnv needs scenario=NAME or PATH (e.g. 'hammer' or 'my_task.toml')"
            )
        self.scenario = scenario if isinstance(scenario, Scenario) else load_scenario(scenario)
        #: The scenario's task (:class:`toolmacgyver.tasks.ToolTask`): its fixture, test and success check.
        self.tool_task = tasks.get_task(self.scenario.task)
        self.use_object_obs = use_object_obs
        self._source_dir = Path(self.scenario.source).parent if self.scenario.source else None
        self.table_full_size = tuple(self.scenario.table.size)
        self.table_friction = tuple(self.scenario.table.friction)
        self.table_offset = np.asarray(self.scenario.table.offset, dtype=float)
        self.parts: dict[str, PartObject] = {}
        self.magnets = scene_model.magnet_system(self.scenario)
        self.magnet_events_this_step: list = []
        #: A part used whole as the tool (tool substitution, :class:`toolmacgyver.control.WholeTool`), set
        #: by the build after a reset and cleared by every reset; None when the tool is joined from parts.
        self.whole_tool = None
        self._cameras: dict = {}
        #: Called as ``callback(env, info)`` after every ``step`` (recorders, progress displays).
        self.step_callbacks: list = []
        options = {**DEFAULTS, **kwargs}
        super().__init__(robots=robots, seed=seed, **options)

    # -- model ---------------------------------------------------------------------------------------------

    def _load_model(self):
        super()._load_model()
        robot_model = self.robots[0].robot_model
        robot_model.set_base_xpos(robot_model.base_xpos_offset["table"](self.table_full_size[0]))
        arena = scene_model.table_arena(
            self.scenario,
            table_full_size=self.table_full_size,
            table_friction=self.table_friction,
            table_offset=self.table_offset,
        )
        self.parts = {spec.id: PartObject(spec, source_dir=self._source_dir) for spec in self.scenario.parts}
        self.model = ManipulationTask(
            mujoco_arena=arena,
            mujoco_robots=[robot.robot_model for robot in self.robots],
            mujoco_objects=list(self.parts.values()),
        )
        for pair in self.magnets.pairs:
            self.model.equality.append(scene_model.weld(pair.weld, pair.a.body, pair.b.body))
        self.fixture = self.tool_task.make_fixture(self.scenario.fixture)
        self.fixture.add_to(self.model.worldbody, self.table_offset)
        if self.fixture.sleeping and not self._has_tendon_equality():
            # MuJoCo 3.9 cannot put a tree to sleep that a tendon equality touches (mj_wakeEquality raises),
            # and some grippers couple their fingers so (the Robotiq ones of the IIWA, the Jaco's three
            # fingers): with those the beans are simulated awake, which is slower, not different.
            enable_sleeping(self.model.root)
        scene_model.still_air(self.model.root)
        gripper = self._gripper_model()
        self.grasp_assist = GraspAssist(
            gripper_body=gripper.root_body,
            part_bodies={pid: part.root_body for pid, part in self.parts.items()},
            left_finger_geoms=list(gripper.important_geoms["left_finger"]),
            right_finger_geoms=list(gripper.important_geoms["right_finger"]),
        )
        for pid, part in self.parts.items():
            self.model.equality.append(
                scene_model.weld(self.grasp_assist.weld_name(pid), gripper.root_body, part.root_body)
            )

    def _gripper_model(self):
        gripper = self.robots[0].gripper
        return gripper["right"] if isinstance(gripper, dict) else gripper

    @property
    def mj_model(self) -> mujoco.MjModel:
        """The raw MuJoCo model of the simulation (a new one after a hard reset)."""
        return boundary.mj_model(self.sim)

    @property
    def mj_data(self) -> mujoco.MjData:
        """The raw MuJoCo data of the simulation."""
        return boundary.mj_data(self.sim)

    def _setup_references(self):
        super()._setup_references()
        model = self.mj_model
        self.part_body_ids = {
            pid: self.sim.model.body_name2id(part.root_body) for pid, part in self.parts.items()
        }
        gripper_geoms = {self.sim.model.geom_name2id(g) for g in self._gripper_model().contact_geoms}
        self.magnets.bind(model)
        # For the shaped reward: the two magnet sites of each opposite-pole pair (n, 2) and their parts' bodies,
        # and the bodies of the parts that carry a magnet.
        opposite = [p for p in self.magnets.pairs if p.opposite]
        site_id = self.sim.model.site_name2id
        sites = [[site_id(p.a.site), site_id(p.b.site)] for p in opposite]
        self._opposite_sites = np.array(sites, dtype=int).reshape(-1, 2)
        self._opposite_bodies = model.site_bodyid[self._opposite_sites]
        self._magnet_part_bodies = np.array(
            [self.part_body_ids[s.id] for s in self.scenario.parts if s.magnets], dtype=int
        )
        self.grasp_assist.bind(model)
        self.fixture.bind(model, set(self.part_body_ids.values()), gripper_geoms)

    def _setup_observables(self):
        observables = super()._setup_observables()
        if self.use_object_obs:
            observables.update(object_observables(self))
        return observables

    # -- reset and step ------------------------------------------------------------------------------------

    def _reset_internal(self):
        super()._reset_internal()
        data = self.mj_data
        self.magnets.reset(data)
        self.grasp_assist.reset(data)
        self._gripper_closing = False
        self.whole_tool = None
        data.xfrc_applied[:] = 0.0
        if not self.deterministic_reset:
            for pid, part in self.parts.items():
                data.qpos[self._free_qpos(part) : self._free_qpos(part) + 7] = self.sample_part_pose(pid)
        self.fixture.reset(data, self.rng)
        mujoco.mj_forward(self.mj_model, data)

    def _free_qpos(self, part: PartObject) -> int:
        return int(self.sim.model.get_joint_qpos_addr(part.joints[0])[0])

    def sample_part_pose(self, part_id: str) -> np.ndarray:
        """A start pose (x, y, z, qw, qx, qy, qz) for a part, drawn from its placement ranges with ``self.rng``."""
        spec = self.scenario.part(part_id)
        bounds = self.scenario.mesh_bounds(spec) if spec.geometry == "mesh" else None
        position, quat_wxyz = spec.start_pose(self.rng, table_top=self.table_offset, mesh_bounds=bounds)
        return np.concatenate([position + np.array([0.0, 0.0, PLACEMENT_DROP]), quat_wxyz])

    def _pre_action(self, action, policy_step=False):
        super()._pre_action(action, policy_step)
        if policy_step and len(action):
            self._gripper_closing = float(action[-1]) > 0  # robosuite grippers: -1 open, +1 close, last
        self.magnets.before_substep(self.mj_data)

    def _update_observables(self, force=False):
        if not force:  # called after every physics substep: the constraint forces are valid now
            model, data = self.mj_model, self.mj_data
            self.magnet_events_this_step.extend(self.magnets.after_substep(model, data))
            self.grasp_assist.update(model, data, self._gripper_closing)
        super()._update_observables(force=force)

    def step(self, action):
        self.magnet_events_this_step = []
        observations, reward, done, info = super().step(action)
        info["magnet_events"] = list(self.magnet_events_this_step)
        info["success"] = self._check_success()
        for callback in self.step_callbacks:
            callback(self, info)
        return observations, reward, done, info

    # -- task ----------------------------------------------------------------------------------------------

    def tool_intact(self) -> bool:
        """No magnet joint has broken since the last reset."""
        return not any(event.kind == "broke" for event in self.magnets.events)

    def _check_success(self) -> bool:
        """The fixture's check (the task's: nail driven, beans carried ...) with the tool in one piece: no magnet
        joint broke since the reset, even one that snapped back (magnets still touching re-engage at once); a
        task that ``needs_engaged_joint`` also needs a joint engaged, so that a built tool did it (or a part used
        whole as the tool, :attr:`whole_tool`)."""
        data = self.mj_data
        if not (self.fixture.success(data) and self.tool_intact()):
            return False
        if self.whole_tool is not None:
            return True
        return not self.tool_task.needs_engaged_joint or bool(self.magnets.engaged_mask().any())

    def _has_tendon_equality(self) -> bool:
        equality = self.model.root.find("equality")
        return equality is not None and equality.find("tendon") is not None

    def reward(self, action=None) -> float:
        """``reward_scale`` on success, else 0, or with ``reward_shaping`` the staged reward of
        :meth:`staged_reward`, scaled by ``reward_scale / REWARD_SUCCESS`` (unscaled if ``reward_scale`` is None).
        """
        if self.reward_shaping:
            reward = self.staged_reward()[1]
        else:
            reward = REWARD_SUCCESS if self._check_success() else 0.0
        return rewards.scaled(reward, self.reward_scale)

    def staged_reward(self) -> tuple[str, float]:
        """The stage reached now (``"reach"``, ``"grasp"``, ``"engaged"``, ``"success"``) and its unnormalised
        reward, in the bands of :mod:`toolmacgyver.sim.rewards`."""
        if self._check_success():
            return "success", REWARD_SUCCESS
        data = self.mj_data
        if self.magnets.engaged_mask().any():
            return "engaged", rewards.engaged_reward(self.task_progress())
        held = self.grasp_assist.held
        if held is not None:
            distance = rewards.held_magnet_distance(
                data.site_xpos, self._opposite_sites, self._opposite_bodies, self.part_body_ids[held]
            )
            return "grasp", rewards.grasp_reward(distance)
        grip = np.array([data.site_xpos[self.robots[0].eef_site_id[arm]] for arm in self.robots[0].arms])
        parts = data.xpos[self._magnet_part_bodies]
        return "reach", rewards.reach_reward(rewards.nearest_distance(grip, parts))

    def task_progress(self) -> float:
        """The fraction in [0, 1] of the fixture's success threshold reached now (the task's fixture says how:
        ``Fixture.progress``)."""
        return float(np.clip(self.fixture.progress(self.mj_data), 0.0, 1.0))

    def reseed(self, seed: int | None) -> None:
        """Draw the next resets' placements from a fresh ``numpy.random.default_rng(seed)``: ``reseed(s)`` then
        ``reset()`` gives the same scene every time (the scene ``toolmacgyver build --seed s`` starts from)."""
        self.seed = seed
        self.rng = np.random.default_rng(seed)

    # -- convenience ---------------------------------------------------------------------------------------

    def capture_rgbd(self, camera: str | None = None, *, width: int | None = None, height: int | None = None):
        """An RGB-D frame (:class:`toolmacgyver.sim.camera.RGBDFrame`) of a scenario camera, exact metric depth.

        ``camera`` defaults to the scenario's overhead camera, the size to the spec's. The renderer is kept for
        the next capture and freed by :meth:`close`.
        """
        from .camera import RgbdCamera

        spec = self.camera_spec(camera)
        size = (width or spec.width, height or spec.height)
        model = self.mj_model
        key = (spec.name, *size)
        cached = self._cameras.get(key)
        if cached is None or cached.model is not model:
            if cached is not None:
                cached.close()
            model.vis.global_.offwidth = max(model.vis.global_.offwidth, size[0])
            model.vis.global_.offheight = max(model.vis.global_.offheight, size[1])
            cached = self._cameras[key] = RgbdCamera(model, spec.name, width=size[0], height=size[1])
        return cached.render(self.mj_data)

    def camera_spec(self, camera: str | None = None):
        """The scenario's spec of a camera (default: the overhead one); unknown names list the valid ones."""
        cameras = {c.name: c for c in (self.scenario.camera, *self.scenario.extra_cameras)}
        name = camera or self.scenario.camera.name
        if name not in cameras:
            raise InputError(f"unknown camera {name!r}; the scenario has: {', '.join(cameras)}")
        return cameras[name]

    def close(self):
        for camera in self._cameras.values():
            camera.close()
        self._cameras.clear()
        super().close()

    def part_pose(self, part_id: str) -> tuple[np.ndarray, np.ndarray]:
        """World position (3,) [m] and orientation quat_wxyz (4,) of a part."""
        body = self.part_body_ids[part_id]
        return self.sim.data.body_xpos[body].copy(), self.sim.data.body_xquat[body].copy()


def define_task_env(task: tasks.ToolTask) -> type[ToolConstructionEnv]:
    """The robosuite environment of a task: a :class:`ToolConstructionEnv` subclass named ``task.env_name`` that
    loads ``task.scenario``, defined in this module (so that it pickles) and registered with robosuite."""
    existing = globals().get(task.env_name)
    if isinstance(existing, type) and issubclass(existing, ToolConstructionEnv):
        return existing
    doc = (
        f"{task.summary}\n\nTask {task.name!r}, scenario {task.scenario!r}; see :class:`ToolConstructionEnv`."
    )
    env = type(task.env_name, (ToolConstructionEnv,), {"default_scenario": task.scenario, "__doc__": doc})
    env.__module__ = __name__
    globals()[task.env_name] = env
    return env


tasks.on_register(define_task_env)


def __getattr__(name: str):
    # ``from toolmacgyver.sim.env import ToolConstructionHammer``: the classes exist once the tasks are loaded
    for task in tasks.all_tasks():
        if task.env_name == name:
            return define_task_env(task)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
