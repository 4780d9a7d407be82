"""Rewards like robosuite's own tasks (sparse, staged, scaled) and the gymnasium environment over them."""

import itertools
import math
import re
import warnings

import mujoco
import numpy as np
import pytest

import toolmacgyver  # noqa: F401  (registers the environments)
from toolmacgyver.errors import InputError
from toolmacgyver.sim import env as sim_env

TASKS = ("ToolConstructionHammer", "ToolConstructionSpoon", "ToolConstructionSpatula")
#: Rewards computed from the same state in two ways agree to this.
REWARD_TOL = 1e-12
#: A leaf placed at a fraction of its success height reads back that fraction to this (the contact sinks it).
PROGRESS_TOL = 0.01
#: Magnet gaps [m] of the scripted carry, far to near (all outside the capture distance, 1.5 cm) ...
CARRY_GAPS = (0.10, 0.05, 0.02)
#: ... and where the magnets are left to engage.
MATED_GAP = 0.004


def _make(name="ToolConstructionHammer", robot="Panda", **kwargs):
    import robosuite

    return robosuite.make(name, robots=robot, **kwargs)


@pytest.fixture(scope="module")
def hammer():
    env = _make(seed=0)
    yield env
    env.close()


@pytest.fixture(scope="module")
def shaped_hammer():
    env = _make(seed=0, reward_shaping=True, reward_scale=2.0)
    yield env
    env.close()


def _forward(env):
    mujoco.mj_forward(env.sim.model._model, env.sim.data._data)


def _set_part(env, part_id, position, quat_wxyz=None):
    data = env.sim.data._data
    adr = env._free_qpos(env.parts[part_id])
    quat = data.qpos[adr + 3 : adr + 7].copy() if quat_wxyz is None else quat_wxyz
    data.qpos[adr : adr + 7] = [*position, *quat]
    _forward(env)


def _face_magnet(env, pair, gap):
    """Put part b of ``pair`` where its magnet faces part a's, axes opposed, ``gap`` [m] out along a's axis."""
    from toolmacgyver.rotations import quat_from_z_axis

    model, data = env.sim.model._model, env.sim.data._data
    site_a, site_b = model.site(pair.a.site).id, model.site(pair.b.site).id
    axis_a = data.site_xmat[site_a].reshape(3, 3)[:, 2]
    site_world, local_inv, body = quat_from_z_axis(-axis_a), np.zeros(4), np.zeros(4)
    mujoco.mju_negQuat(local_inv, model.site_quat[site_b])
    mujoco.mju_mulQuat(body, site_world, local_inv)
    rotation = np.zeros(9)
    mujoco.mju_quat2Mat(rotation, body)
    position = data.site_xpos[site_a] + gap * axis_a - rotation.reshape(3, 3) @ model.site_pos[site_b]
    _set_part(env, pair.b.part, position, body)


# -- rewards ---------------------------------------------------------------------------------------------


def test_the_stage_bands_are_ordered_below_success():
    assert sim_env.REWARD_REACH <= sim_env.REWARD_GRASP
    assert sim_env.REWARD_GRASP + sim_env.REWARD_APPROACH <= sim_env.REWARD_ENGAGED
    assert sim_env.REWARD_ENGAGED + sim_env.REWARD_PROGRESS < sim_env.REWARD_SUCCESS


def test_the_default_reward_is_sparse_and_zero_before_success(hammer):
    env = hammer
    assert env.reward_shaping is False and env.reward_scale == 1.0
    env.reset()
    for _ in range(5):
        _, reward, _, info = env.step(np.zeros(env.action_dim))
        assert reward == 0.0 and not info["success"]


@pytest.mark.parametrize(("scale", "expected"), [(3.5, 3.5), (None, sim_env.REWARD_SUCCESS)])
def test_the_sparse_reward_on_success_is_reward_scale(hammer, scale, expected):
    envs = {"default": hammer, "scaled": _make(seed=0, reward_scale=scale)}
    try:
        for name, env in envs.items():
            env.reset()
            pair = next(p for p in env.magnets.pairs if p.opposite)
            _face_magnet(env, pair, MATED_GAP)
            env.magnets.after_substep(env.sim.model._model, env.sim.data._data)
            env.sim.data._data.qpos[env.fixture._qpos] = -1.5 * env.scenario.fixture.success_depth
            _forward(env)
            assert env._check_success()
            wanted = 1.0 if name == "default" else expected
            assert env.reward() == pytest.approx(wanted, abs=REWARD_TOL), name
    finally:
        envs["scaled"].close()
        hammer.reset()


def test_the_shaped_reward_rises_along_a_scripted_build_and_reaches_success_only_at_success(shaped_hammer):
    """Gripper far -> at the handle -> grasped -> the magnets closing -> engaged -> the nail half driven ->
    driven: the reward rises at every step, stays below the success reward until the nail is driven, and
    equals it then."""
    env = shaped_hammer
    env.reset()
    model, data = env.sim.model._model, env.sim.data._data
    grip = data.site_xpos[env.robots[0].eef_site_id["right"]].copy()
    pair = next(p for p in env.magnets.pairs if {p.a.part, p.b.part} == {"B", "C"})
    assert pair.a.part == "B" and pair.opposite
    depth = env.scenario.fixture.success_depth
    states = []

    def record():
        states.append((env.staged_reward()[0], env.reward()))

    record()  # the parts where they were placed
    _set_part(env, "B", grip + np.array([0.0, 0.0, -0.1]))
    record()
    _set_part(env, "B", grip)
    record()
    env.grasp_assist._engage(model, data, "B")
    record()
    for gap in CARRY_GAPS:
        _face_magnet(env, pair, gap)
        record()
    _face_magnet(env, pair, MATED_GAP)
    env.magnets.after_substep(model, data)  # the magnet system's own check engages the captured pair
    record()
    for fraction in (0.5, 1.0):
        data.qpos[env.fixture._qpos] = -fraction * depth
        _forward(env)
        record()
    stages, rewards = zip(*states, strict=True)
    assert stages == ("reach",) * 3 + ("grasp",) * 4 + ("engaged",) * 2 + ("success",)
    assert all(later > earlier for earlier, later in itertools.pairwise(rewards)), rewards
    assert max(rewards[:-1]) < env.reward_scale
    assert rewards[-1] == pytest.approx(env.reward_scale, abs=REWARD_TOL)
    unscaled = [reward * sim_env.REWARD_SUCCESS / env.reward_scale for reward in rewards]
    assert unscaled[2] == pytest.approx(sim_env.REWARD_REACH, abs=REWARD_TOL)  # at the handle
    env.grasp_assist.reset(data)
    env.reset()


def test_a_broken_joint_keeps_the_shaped_reward_below_success(shaped_hammer):
    """The nail driven by a tool whose joint broke on the way is not a success; its reward stays below."""
    from toolmacgyver.sim.magnets import MagnetEvent

    env = shaped_hammer
    env.reset()
    pair = next(p for p in env.magnets.pairs if p.opposite)
    _face_magnet(env, pair, MATED_GAP)
    env.magnets.after_substep(env.sim.model._model, env.sim.data._data)
    env.sim.data._data.qpos[env.fixture._qpos] = -env.scenario.fixture.success_depth
    _forward(env)
    env.magnets.events.append(MagnetEvent(time=0.0, kind="broke", pair=0, parts=("B", "C"), magnets=(0, 0)))
    assert env.staged_reward()[0] == "engaged"
    assert env.reward() < env.reward_scale
    env.reset()


def test_leaf_progress_is_its_height_over_the_success_height_while_it_rests_on_a_part():
    env = _make("ToolConstructionSpatula", seed=0)
    try:
        env.reset()
        assert env.task_progress() == 0.0
        fixture, spec = env.fixture, env.scenario.fixture
        data = env.sim.data._data
        half_z, part = spec.size[2], env.parts["D"]
        for fraction in (0.5, 2.0):
            leaf = fixture._rest + np.array([0.0, 0.0, fraction * spec.success_height])
            _set_part(env, "D", leaf - [0.0, 0.0, part.top_offset[2] + half_z - 1e-4], [1, 0, 0, 0])
            data.qpos[fixture._qpos : fixture._qpos + 7] = [*leaf, 1, 0, 0, 0]
            _forward(env)
            assert env.task_progress() == pytest.approx(min(fraction, 1.0), abs=PROGRESS_TOL)
        _set_part(env, "D", leaf - [0.0, 0.3, 0.0])  # the part away: the leaf rests on nothing
        assert env.task_progress() == 0.0
    finally:
        env.close()


@pytest.mark.parametrize("value", [-1.0, 0.0, math.nan, math.inf, "big", True])
def test_an_invalid_reward_scale_is_an_input_error_naming_it(value):
    with pytest.raises(InputError, match="reward_scale") as error:
        _make(reward_scale=value)
    assert repr(value) in str(error.value)


def test_reward_shaping_must_be_a_bool():
    with pytest.raises(InputError, match=r"reward_shaping.*'yes'"):
        _make(reward_shaping="yes")


# -- gymnasium -------------------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def gym_hammer():
    from toolmacgyver.sim import make_gym_env

    env = make_gym_env("ToolConstructionHammer", horizon=3)
    yield env
    env.close()


def _placements(env):
    return np.concatenate(
        [np.concatenate(env.robosuite_env.part_pose(pid)) for pid in env.robosuite_env.parts]
    )


def test_reset_with_a_seed_reproduces_the_scene(gym_hammer):
    env = gym_hammer
    first, _ = env.reset(seed=3)
    placed = _placements(env)
    env.step(env.action_space.sample())
    again, _ = env.reset(seed=3)
    np.testing.assert_array_equal(first, again)
    np.testing.assert_array_equal(placed, _placements(env))
    other, _ = env.reset(seed=4)
    assert not np.array_equal(placed, _placements(env)) and not np.array_equal(first, other)


def test_a_seeded_reset_is_the_scene_a_build_starts_from(gym_hammer):
    """reset(seed=s) through gym is the build's seeded scene (toolmacgyver.build resets from default_rng(s))."""
    env = gym_hammer
    env.reset(seed=3)
    placed = _placements(env)
    env.robosuite_env.rng = np.random.default_rng(3)
    env.robosuite_env.reset()
    np.testing.assert_array_equal(placed, _placements(env))


def test_episodes_truncate_at_the_horizon(gym_hammer):
    env = gym_hammer
    env.reset(seed=0)
    flags = [env.step(np.zeros(env.action_space.shape, np.float32))[2:4] for _ in range(env.horizon)]
    assert flags == [(False, False)] * (env.horizon - 1) + [(False, True)]
    env.reset(seed=0)
    assert env.step(np.zeros(env.action_space.shape, np.float32))[3] is False


def test_the_default_horizon_is_finite():
    from toolmacgyver.sim.gym_env import DEFAULT_HORIZON, ToolConstructionGymEnv

    assert 0 < DEFAULT_HORIZON < sim_env.DEFAULTS["horizon"]
    env = _make(seed=0)
    try:
        assert ToolConstructionGymEnv(env).horizon == DEFAULT_HORIZON
        with pytest.raises(InputError, match=r"horizon.*0"):
            ToolConstructionGymEnv(env, horizon=0)
    finally:
        env.close()


@pytest.mark.parametrize("name", TASKS)
def test_gymnasium_check_env_passes(name):
    from gymnasium.utils.env_checker import check_env

    from toolmacgyver.sim import make_gym_env

    env = make_gym_env(name, reward_shaping=True)
    try:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            check_env(env)
    finally:
        env.close()
    # gymnasium's notes on the unbounded observation Box and on the missing gymnasium spec (so no render modes
    # to try) are expected; any other note of check_env is not
    notes = [str(w.message) for w in caught if "WARN" in str(w.message)]
    assert not [note for note in notes if not re.search("infinity|render modes", note)], notes


def test_make_gym_env_takes_a_scenario_and_refuses_other_environments():
    from toolmacgyver.sim import make_gym_env

    env = make_gym_env("spatula", seed=0)
    try:
        assert env.robosuite_env.scenario.name == "spatula"
        assert env.observation_space.shape == env.reset(seed=0)[0].shape
    finally:
        env.close()
    with pytest.raises(InputError, match=r"'Lift'.*ToolConstructionHammer"):
        make_gym_env("Lift")
