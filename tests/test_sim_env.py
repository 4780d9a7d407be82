"""The robosuite tool-construction environments: registration, lifecycle, observations, magnets, fixtures."""

import mujoco
import numpy as np
import pytest

import toolmacgyver  # noqa: F401  (registers the environments)
from toolmacgyver.sim.magnets import MagnetEvent

TASKS = ("ToolConstructionHammer", "ToolConstructionSpoon", "ToolConstructionSpatula")
#: Parts resting on the table move less than this [m] over a second of zero actions.
SETTLE_TOL = 0.01


def _make(name, robot="Panda", **kwargs):
    import robosuite

    return robosuite.make(name, robots=robot, **kwargs)


@pytest.fixture(scope="module")
def hammer():
    env = _make("ToolConstructionHammer", seed=3)
    yield env
    env.close()


def test_robosuite_make_finds_the_environments_after_import():
    from robosuite.environments.base import REGISTERED_ENVS

    for name in (*TASKS, "ToolConstructionEnv"):
        assert name in REGISTERED_ENVS


def test_the_raw_model_and_data_come_through_the_boundary(hammer):
    from toolmacgyver.sim.boundary import ToolEnv, mj_data, mj_model, wrapper_hint

    assert isinstance(hammer.mj_model, mujoco.MjModel) and isinstance(hammer.mj_data, mujoco.MjData)
    assert hammer.mj_model is mj_model(hammer.sim) and hammer.mj_data is mj_data(hammer.sim)
    assert "env.mj_model" in wrapper_hint(hammer.sim.model, "model")
    assert "env.mj_data" in wrapper_hint(hammer.sim.data, "data")
    assert wrapper_hint(hammer.mj_model, "model") == wrapper_hint(hammer.mj_data, "data") == ""
    members = [*ToolEnv.__annotations__, *vars(ToolEnv)]
    members = [m for m in members if not m.startswith("__") and m not in ("_abc_impl", "_is_protocol")]
    assert len(members) > 20 and not [m for m in members if not hasattr(hammer, m)]


@pytest.mark.parametrize(
    ("modules", "forbidden"),
    [
        # the geometry and the planner run on a real robot's data: not even MuJoCo
        (
            "toolmacgyver, toolmacgyver.scenario, toolmacgyver.superquadric, toolmacgyver.segmentation, "
            "toolmacgyver.planner, toolmacgyver.planner.places, toolmacgyver._json, toolmacgyver.tools",
            ("robosuite", "mujoco", "rerun"),
        ),
        # the prediction too: MuJoCo for its private models, but not the simulation layer
        (
            "toolmacgyver.predict, toolmacgyver.physics, toolmacgyver.tasks.hammer.predict, "
            "toolmacgyver.tasks.spoon.predict, toolmacgyver.tasks.spatula.predict, toolmacgyver.tasks.hammer.geometry",
            ("robosuite", "rerun", "toolmacgyver.sim"),
        ),
    ],
    ids=["geometry-and-planner", "prediction"],
)
def test_the_core_imports_neither_robosuite_nor_rerun(modules, forbidden):
    import subprocess
    import sys

    code = f"import sys, {modules}; print(any(m in sys.modules for m in {forbidden!r}))"
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert result.stdout.strip() == "False"


@pytest.mark.parametrize("robot", ["Panda", "Sawyer"])
@pytest.mark.parametrize("name", TASKS)
def test_each_environment_makes_resets_and_steps(name, robot):
    env = _make(name, robot, seed=0)
    try:
        obs = env.reset()
        parts = [p.id for p in env.scenario.parts]
        for pid in parts:
            assert obs[f"part_{pid}_pos"].shape == (3,) and obs[f"part_{pid}_quat"].shape == (4,)
        assert obs["magnets_engaged"].shape == (len(env.magnets.pairs),)
        start = {pid: obs[f"part_{pid}_pos"].copy() for pid in parts}
        for _ in range(20):
            obs, reward, _, info = env.step(np.zeros(env.action_dim))
        assert reward == 0.0 and not info["success"]
        for pid in parts:  # resting parts stay where they were put
            assert np.linalg.norm(obs[f"part_{pid}_pos"] - start[pid]) < SETTLE_TOL, pid
        assert not obs["magnets_engaged"].any()
    finally:
        env.close()


def test_the_sawyer_wrist_turns_freely_in_still_air():
    """No fluid forces: robosuite's air acting on the Rethink finger tips' placeholder inertia (a 2.4 m
    equivalent box) held the Sawyer's last joint back with its whole 9 N m at 1 rad/s."""
    env = _make("ToolConstructionSpatula", robot="Sawyer", seed=0)
    try:
        env.reset()
        model, data = env.sim.model._model, env.sim.data._data
        assert model.opt.density == 0 and model.opt.viscosity == 0
        wrist = env.robots[0]._ref_joint_vel_indexes[-1]
        data.qvel[wrist] = 1.0
        mujoco.mj_forward(model, data)
        assert np.abs(data.qfrc_fluid).max() == 0.0
        assert abs(data.qfrc_passive[wrist]) <= model.dof_damping[wrist] * 1.0 + 1e-9
    finally:
        env.close()


def test_seeded_resets_are_identical():
    a, b = _make("ToolConstructionHammer", seed=11), _make("ToolConstructionHammer", seed=11)
    try:
        qa, qb = a.reset(), b.reset()
        for key in qa:
            if key.startswith("part_"):
                np.testing.assert_array_equal(qa[key], qb[key])
        other = _make("ToolConstructionHammer", seed=12)
        qc = other.reset()
        other.close()
        assert not np.allclose(qa["part_A_pos"], qc["part_A_pos"])
    finally:
        a.close()
        b.close()


def test_generic_environment_takes_a_spec_path():
    from toolmacgyver.scenario import load_scenario

    spec = load_scenario("spatula")
    env = _make("ToolConstructionEnv", scenario=spec.source, seed=0)
    try:
        assert env.scenario.name == "spatula"
        env.reset()
    finally:
        env.close()


def test_generic_environment_without_a_scenario_is_a_clear_error():
    from toolmacgyver.errors import InputError

    with pytest.raises(InputError, match="scenario"):
        _make("ToolConstructionEnv")


def _place_mated(env, pair_index):
    """Teleport part b so its magnet touches part a's magnet, axes opposed (a scripted build)."""
    data, model = env.sim.data._data, env.sim.model._model
    pair = env.magnets.pairs[pair_index]
    sa = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, pair.a.site)
    sb = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, pair.b.site)
    part_b = env.parts[pair.b.part]
    za = data.site_xmat[sa].reshape(3, 3)[:, 2]
    # orientation of b: rotate b's site axis onto -za
    site_b_local = model.site_quat[sb]
    target_axis = -za
    from toolmacgyver.rotations import quat_from_z_axis

    q_site_world = quat_from_z_axis(target_axis)
    q_local_inv = np.zeros(4)
    mujoco.mju_negQuat(q_local_inv, site_b_local)
    q_body = np.zeros(4)
    mujoco.mju_mulQuat(q_body, q_site_world, q_local_inv)
    rot = np.zeros(9)
    mujoco.mju_quat2Mat(rot, q_body)
    pos_b = data.site_xpos[sa] + 0.004 * za - rot.reshape(3, 3) @ model.site_pos[sb]
    adr = env._free_qpos(part_b)
    data.qpos[adr : adr + 7] = [*pos_b, *q_body]
    data.qvel[model.jnt_dofadr[model.joint(part_b.joints[0]).id] :][:6] = 0
    mujoco.mj_forward(model, data)


def test_opposite_magnets_engage_in_the_scene_and_like_poles_do_not(hammer):
    env = hammer
    env.reset()
    opposite = next(k for k, p in enumerate(env.magnets.pairs) if p.opposite)
    _place_mated(env, opposite)
    for _ in range(5):
        env.step(np.zeros(env.action_dim))
    assert env.magnets.engaged_mask()[opposite]
    kinds = [e.kind for e in env.magnets.events]
    assert "engaged" in kinds


def test_like_poles_refuse_in_the_scene():
    env = _make("ToolConstructionSpatula", seed=0)
    try:
        env.reset()
        like = next(
            k
            for k, p in enumerate(env.magnets.pairs)
            if not p.opposite and {p.a.part, p.b.part} == {"B", "D"}
        )
        _place_mated(env, like)
        for _ in range(5):
            env.step(np.zeros(env.action_dim))
        assert not env.magnets.engaged_mask().any()
        assert [e.kind for e in env.magnets.events if e.pair == like] == ["refused"]
    finally:
        env.close()


def test_works_under_gym_wrapper():
    from robosuite.wrappers import GymWrapper

    env = GymWrapper(_make("ToolConstructionHammer", seed=0))
    try:
        obs, _ = env.reset(seed=0)
        assert obs.shape == env.observation_space.shape
        obs, reward, terminated, _, info = env.step(np.zeros(env.action_space.shape))
        assert obs.shape == env.observation_space.shape and reward == 0.0 and not terminated
        assert "magnet_events" in info and info["success"] is False
    finally:
        env.close()


def test_nail_success_check_on_scripted_states(hammer):
    env = hammer
    env.reset()
    data = env.sim.data._data
    assert not env._check_success()
    fixture = env.fixture
    data.qpos[fixture._qpos] = -1.5 * env.scenario.fixture.success_depth
    mujoco.mj_forward(env.sim.model._model, data)
    assert fixture.success(data)
    assert not env._check_success()  # no tool: nothing is welded


def test_lettuce_success_needs_a_part_under_it():
    env = _make("ToolConstructionSpatula", seed=0)
    try:
        env.reset()
        data, model = env.sim.data._data, env.sim.model._model
        fixture = env.fixture
        assert not fixture.success(data)
        # Put the flat part D high above the table and the lettuce resting on it.
        part = env.parts["D"]
        adr = env._free_qpos(part)
        lifted = np.array([0.0, 0.0, env.table_offset[2] + 0.15])
        data.qpos[adr : adr + 7] = [*lifted, 1, 0, 0, 0]
        top = part.top_offset[2]
        half = np.asarray(env.scenario.fixture.size)
        resting = lifted + np.array([0.0, 0.0, top + half[2] - 1e-4])
        data.qpos[fixture._qpos : fixture._qpos + 7] = [*resting, 1, 0, 0, 0]
        mujoco.mj_forward(model, data)
        assert fixture.success(data) and env._check_success()
        # A magnet joint that broke on the way fails the test, even where the magnets snapped back together.
        env.magnets.events.append(
            MagnetEvent(time=0.0, kind="broke", pair=0, parts=("C", "D"), magnets=(0, 0))
        )
        assert fixture.success(data) and not env._check_success()
    finally:
        env.close()


def test_beans_count_only_when_carried_above_the_rim():
    env = _make("ToolConstructionSpoon", seed=0)
    try:
        env.reset()
        data = env.sim.data._data
        fixture = env.fixture
        for _ in range(10):
            env.step(np.zeros(env.action_dim))
        measured = fixture.measure(data)
        assert measured["beans_carried"] == 0 and measured["beans_above_rim"] == 0
        assert len(fixture._bean_bodies) >= 10
    finally:
        env.close()


#: The settled heap: its beans lie within this fraction of the bowl's inner radius from the middle, and it
#: stands at least HEAP_MIN_LAYERS beans high.
HEAP_FRACTION = 0.5
HEAP_MIN_LAYERS = 2
#: Awake, the stored rest poses of the beans move less than this [m] over half a second.
REST_TOL = 0.001


def _bean_positions(env):
    data = env.sim.data._data
    return np.array([data.xpos[b] for b in env.fixture._bean_bodies])


def test_the_beans_start_asleep_in_a_heap_at_rest_in_the_middle_of_the_bowl():
    env = _make("ToolConstructionSpoon", seed=0)
    try:
        env.reset()
        model, data = env.sim.model._model, env.sim.data._data
        spec = env.scenario.fixture
        bowl = data.xpos[model.body("fixture_bowl").id]
        beans = _bean_positions(env)
        assert np.hypot(*(beans[:, :2] - bowl[:2]).T).max() <= HEAP_FRACTION * spec.radius
        floor = bowl[2] + spec.wall_thickness
        assert beans[:, 2].max() - floor >= (2 * HEAP_MIN_LAYERS - 1) * spec.bean_radius
        assert all(data.body_awake[b] == mujoco.mjtSleepState.mjS_ASLEEP for b in env.fixture._bean_bodies)
        # Woken (sleeping off), the heap stays where it is: the stored poses are a rest state, not a drop.
        model.opt.enableflags &= ~int(mujoco.mjtEnableBit.mjENBL_SLEEP)
        for _ in range(10):
            env.step(np.zeros(env.action_dim))
        assert np.abs(_bean_positions(env) - beans).max() < REST_TOL
    finally:
        env.close()


def test_a_disturbed_bean_wakes_up_and_falls_back_onto_the_heap():
    env = _make("ToolConstructionSpoon", seed=0)
    try:
        env.reset()
        data = env.sim.data._data
        fixture = env.fixture
        top = int(np.argmax(_bean_positions(env)[:, 2]))
        adr = fixture._bean_qpos[top]
        start = data.qpos[adr + 2]
        data.qpos[adr + 2] += 0.03
        for _ in range(20):
            env.step(np.zeros(env.action_dim))
        assert abs(data.qpos[adr + 2] - start) < 2 * env.scenario.fixture.bean_radius
        assert data.qpos[adr + 2] < start + 0.03 - REST_TOL
    finally:
        env.close()


def test_beans_resting_in_a_scoop_above_the_rim_count_as_carried():
    """Scripted: the scoop D held level above the bowl with beans in its hollow is a success; the same beans
    above the rim without a scoop under them (in free fall) are not carried."""
    env = _make("ToolConstructionSpoon", seed=0)
    try:
        env.reset()
        model, data = env.sim.model._model, env.sim.data._data
        spec, fixture = env.scenario.fixture, env.fixture
        scoop = env.scenario.part("D").scoop
        bowl = data.xpos[model.body("fixture_bowl").id]
        rim = bowl + np.array([0.0, 0.0, spec.depth + 0.06])
        part_adr = env._free_qpos(env.parts["D"])
        data.qpos[part_adr : part_adr + 7] = [*rim, 1, 0, 0, 0]
        for k in range(spec.success_beans):  # dropped into the hollow from just above the rim
            angle = 2 * np.pi * k / spec.success_beans
            ring = 0.4 * (scoop.radius - spec.bean_radius) * np.array([np.cos(angle), np.sin(angle), 0.0])
            adr = fixture._bean_qpos[k]
            data.qpos[adr : adr + 7] = [*(rim + ring + [0.0, 0.0, spec.bean_radius]), 1, 0, 0, 0]
        held = data.qpos[part_adr : part_adr + 7].copy()
        dof = int(model.body_dofadr[model.body("part_D_root").id])
        # A scoop held by the arm stays awake with everything on it; held kinematically here, the scoop and its
        # beans would fall asleep, and MuJoCo reports no contacts of sleeping bodies.
        model.opt.enableflags &= ~int(mujoco.mjtEnableBit.mjENBL_SLEEP)
        for _ in range(250):  # the scoop held still (kinematically) while the beans fall in and settle
            data.qpos[part_adr : part_adr + 7] = held
            data.qvel[dof : dof + 6] = 0.0
            mujoco.mj_step(model, data)
        measured = fixture.measure(data)
        assert measured["beans_carried"] == spec.success_beans and fixture.success(data)
        data.qpos[part_adr : part_adr + 3] = rim + np.array([0.0, 0.3, 0.0])  # the scoop away
        mujoco.mj_forward(model, data)
        measured = fixture.measure(data)
        assert measured["beans_above_rim"] >= spec.success_beans and measured["beans_carried"] == 0
        assert not fixture.success(data)
    finally:
        env.close()


#: The arched leaf's middle stands this close [m] to twice its rib radius above the table once settled.
ARCH_TOL = 0.001


def test_the_lettuce_arches_over_a_blade_wide_gap_between_its_ribs():
    """The leaf rests on its two edge ribs: its middle stays clear of the table, and the blade D fits between
    the ribs, so a blade can slide under it along them."""
    env = _make("ToolConstructionSpatula", seed=0)
    try:
        env.reset()
        model, data = env.sim.model._model, env.sim.data._data
        for _ in range(20):
            env.step(np.zeros(env.action_dim))
        spec = env.scenario.fixture
        body = model.body("fixture_lettuce").id
        underside = data.xpos[body][2] - spec.size[2] - env.table_offset[2]
        assert abs(underside - 2 * spec.rib_radius) < ARCH_TOL
        ribs = [model.geom(f"fixture_lettuce_rib{k}").id for k in (0, 1)]
        axes = [data.geom_xmat[g].reshape(3, 3)[:, 2] for g in ribs]
        leaf_x = data.xmat[body].reshape(3, 3)[:, 0]
        assert all(abs(a @ leaf_x) > 0.99 for a in axes)  # along the leaf's x axis
        gap = abs(data.geom_xpos[ribs[0]][1] - data.geom_xpos[ribs[1]][1]) - 2 * spec.rib_radius
        blade = 2 * min(env.scenario.part("D").size[:2])
        assert gap > blade
    finally:
        env.close()


def test_spatula_perception_finds_the_thin_blade():
    """All four parts, the 4 mm plate D included, are named; a part taken off the table is reported missing."""
    from toolmacgyver.sim.perception import perceive

    env = _make("ToolConstructionSpatula", seed=0)
    try:
        env.reset()
        for _ in range(20):
            env.step(np.zeros(env.action_dim))
        seen = perceive(env, rng=np.random.default_rng(0))
        assert seen.ok and sorted(seen.clouds) == sorted(env.parts) and not seen.missing
        d = seen.clouds["D"]
        heights = seen.segmentation.table.signed_distance(d)
        assert 0.003 < heights.max() < 0.005  # its 4 mm top, not the table
        data = env.sim.data._data
        adr = env._free_qpos(env.parts["D"])
        data.qpos[adr : adr + 3] = [0.0, 0.0, -1.0]  # under the table
        mujoco.mj_forward(env.sim.model._model, data)
        gone = perceive(env, rng=np.random.default_rng(0))
        assert gone.missing == ("D",) and not gone.ok
    finally:
        env.close()
