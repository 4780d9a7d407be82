"""Every task with robosuite's single-arm robots and their default controllers: it makes, resets and steps
(issue 17)."""

import mujoco
import numpy as np
import pytest
import robosuite

import toolmacgyver  # noqa: F401  (registers the environments)

TASKS = ("ToolConstructionHammer", "ToolConstructionSpoon", "ToolConstructionSpatula")
ROBOTS = ("Panda", "Sawyer", "UR5e", "Kinova3", "IIWA", "Jaco")
STEPS = 5


@pytest.mark.parametrize("robot", ROBOTS)
@pytest.mark.parametrize("task", TASKS)
def test_every_task_makes_resets_and_steps_with_every_arm(task, robot):
    env = robosuite.make(
        task, robots=robot, has_renderer=False, has_offscreen_renderer=False, use_camera_obs=False, seed=0
    )
    try:
        obs = env.reset()
        assert all(np.all(np.isfinite(v)) for v in obs.values() if isinstance(v, np.ndarray))
        for _ in range(STEPS):
            obs, reward, done, _ = env.step(np.zeros(env.action_dim))
        assert reward == 0.0 and not done  # nothing is built by standing still
        assert np.all(np.isfinite(env.sim.data._data.qpos))
    finally:
        env.close()


@pytest.mark.parametrize(("robot", "sleeps"), [("Panda", True), ("IIWA", False)])
def test_the_beans_sleep_unless_the_gripper_has_a_tendon_equality(robot, sleeps):
    """MuJoCo cannot sleep a tree that a tendon equality touches; the IIWA's Robotiq gripper has one."""
    env = robosuite.make(
        "ToolConstructionSpoon", robots=robot, has_renderer=False, has_offscreen_renderer=False,
        use_camera_obs=False, seed=0,
    )  # fmt: skip
    try:
        model = env.sim.model._model
        has_tendon = any(model.eq_type[i] == mujoco.mjtEq.mjEQ_TENDON for i in range(model.neq))
        assert has_tendon != sleeps
        assert bool(model.opt.enableflags & mujoco.mjtEnableBit.mjENBL_SLEEP) == sleeps
    finally:
        env.close()


def test_domain_randomization_works_without_colour_randomisation():
    """robosuite's TextureModder asserts MuJoCo 3.1.1; the README says to pass randomize_color=False."""
    from robosuite.wrappers import DomainRandomizationWrapper

    env = robosuite.make(
        "ToolConstructionHammer", robots="Panda", has_renderer=False, has_offscreen_renderer=True,
        use_camera_obs=False, seed=0,
    )  # fmt: skip
    try:
        wrapped = DomainRandomizationWrapper(env, randomize_color=False, seed=0)
        wrapped.reset()
        _, reward, _, _ = wrapped.step(np.zeros(env.action_dim))
        assert reward == 0.0
    finally:
        env.close()
