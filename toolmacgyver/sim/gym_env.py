"""A gymnasium environment over a tool-construction environment: flat observations and actions, seeded resets
that reproduce the scene, and a finite horizon.

::

    from toolmacgyver.sim import make_gym_env

    env = make_gym_env("ToolConstructionHammer", reward_shaping=True)
    obs, info = env.reset(seed=3)  # the scene `toolmacgyver build hammer --seed 3` starts from
    obs, reward, terminated, truncated, info = env.step(env.action_space.sample())

``terminated`` is the environment's success check; ``truncated`` comes after ``horizon`` steps,
:data:`DEFAULT_HORIZON` = 500 control steps by default (25 s at robosuite's default ``control_freq`` of 20 Hz):
room for one build-and-test attempt, which took 280-410 steps where it succeeded in the known-attachment
sweep (pick, attach, test). ``reset(seed=s)`` reseeds the generator the environment draws its placements
from (:meth:`ToolConstructionEnv.reseed`), so the same seed gives the same placements and first observation.
``gymnasium.utils.env_checker.check_env`` passes on it. robosuite 1.5.1's own ``GymWrapper`` fails
``check_env`` even for ``Lift``: its class attribute ``metadata = None`` raises ``AttributeError: 'NoneType'
object has no attribute 'get'``, and with ``metadata`` set, its float64 observations are not in its float32
observation space.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, ClassVar

import numpy as np

from ..errors import EnvironmentProblem, InputError
from ..scenario import Scenario
from .env import ToolConstructionEnv

try:
    import gymnasium
    from gymnasium import spaces
except ImportError as error:  # gymnasium is the optional extra [gym]
    raise EnvironmentProblem(
        f"toolmacgyver.sim.make_gym_env needs gymnasium ({error}); install it with pip install 'toolmacgyver[gym]'"
    ) from None

#: Control steps before an episode is truncated (25 s at 20 Hz: one build-and-test attempt, see above).
DEFAULT_HORIZON = 500


class ToolConstructionGymEnv(gymnasium.Env):
    """A :class:`gymnasium.Env` over a :class:`~toolmacgyver.sim.env.ToolConstructionEnv`.

    Parameters
    ----------
    env : ToolConstructionEnv
        The robosuite environment (kept as :attr:`robosuite_env`; closed by :meth:`close`).
    horizon : int
        Steps [control steps] after which ``step`` returns ``truncated=True``.
    keys : sequence of str, optional
        The robosuite observations concatenated, in order, into the flat observation (float64). Default:
        ``object-state`` (if the env observes objects), then each robot's ``robot<i>_proprio-state``, as
        robosuite's GymWrapper.

    Actions are robosuite's (``env.action_spec``), as float32 in a Box. Observations are float64 in an
    unbounded Box. Arm ``initialization_noise`` (off by default) draws from numpy's global generator, which
    ``reset(seed=...)`` does not touch: leave it off for reproducible episodes.
    """

    metadata: ClassVar[dict[str, Any]] = {"render_modes": []}

    def __init__(self, env: ToolConstructionEnv, *, horizon: int = DEFAULT_HORIZON, keys=None):
        if not isinstance(env, ToolConstructionEnv):
            raise InputError(f"expected a ToolConstructionEnv, got {type(env).__name__}")
        if isinstance(horizon, bool) or not isinstance(horizon, int | np.integer) or horizon < 1:
            raise InputError(f"horizon must be a whole number of steps >= 1, got {horizon!r}")
        self.robosuite_env = env
        self.horizon = int(horizon)
        if keys is None:
            keys = ["object-state"] if env.use_object_obs else []
            keys += [f"robot{i}_proprio-state" for i in range(len(env.robots))]
        observed = env.observation_spec()  # the current observation, without a reset (no placement drawn)
        missing = [key for key in keys if key not in observed]
        if missing:
            raise InputError(f"no observation {missing}; the environment has: {', '.join(observed)}")
        self.keys = tuple(keys)
        size = self._flatten(observed).size
        self.observation_space = spaces.Box(-np.inf, np.inf, shape=(size,), dtype=np.float64)
        low, high = env.action_spec
        self.action_space = spaces.Box(low.astype(np.float32), high.astype(np.float32), dtype=np.float32)
        self._steps = 0

    def _flatten(self, observations) -> np.ndarray:
        return np.concatenate([np.asarray(observations[key], dtype=np.float64).ravel() for key in self.keys])

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        """Reset the scene; with ``seed``, from a generator seeded with it (the same seed, the same scene)."""
        super().reset(seed=seed)
        if seed is not None:
            self.robosuite_env.reseed(seed)
        observations = self.robosuite_env.reset()
        self._steps = 0
        return self._flatten(observations), {}

    def step(self, action):
        observations, reward, _, info = self.robosuite_env.step(np.asarray(action, dtype=np.float64))
        self._steps += 1
        terminated = bool(info["success"])
        truncated = self._steps >= self.horizon
        return self._flatten(observations), float(reward), terminated, truncated, info

    def close(self):
        self.robosuite_env.close()


def make_gym_env(
    env_name_or_scenario, robot: str = "Panda", *, horizon: int = DEFAULT_HORIZON, keys=None, **kwargs
) -> ToolConstructionGymEnv:
    """``robosuite.make`` a tool-construction environment and wrap it in a :class:`ToolConstructionGymEnv`.

    Parameters
    ----------
    env_name_or_scenario : str, Path or Scenario
        A registered environment name (``"ToolConstructionHammer"``) or a scenario (a name in ``tasks/``, a
        path to a spec, or a loaded :class:`toolmacgyver.scenario.Scenario`) for ``ToolConstructionEnv``.
    robot : str
        The robosuite robot (``robots=``), with robosuite's default controller unless ``controller_configs``
        is given.
    horizon : int
        Steps before truncation (see :data:`DEFAULT_HORIZON`); the robosuite env's own horizon is not used.
    keys : sequence of str, optional
        See :class:`ToolConstructionGymEnv`.
    **kwargs
        For the environment: ``seed``, ``reward_shaping``, ``reward_scale``, ``control_freq``, ...
    """
    import robosuite
    from robosuite.environments.base import REGISTERED_ENVS

    name = env_name_or_scenario
    if isinstance(name, str) and name in REGISTERED_ENVS:
        if not issubclass(REGISTERED_ENVS[name], ToolConstructionEnv):
            ours = sorted(n for n, cls in REGISTERED_ENVS.items() if issubclass(cls, ToolConstructionEnv))
            raise InputError(
                f"{name!r} is not a tool-construction environment; use one of {', '.join(ours)} or a scenario"
            )
        env = robosuite.make(name, robots=robot, **kwargs)
    elif isinstance(name, str | Path | Scenario):
        env = robosuite.make("ToolConstructionEnv", robots=robot, scenario=name, **kwargs)
    else:
        raise InputError(f"expected an environment name or a scenario, got {name!r}")
    try:
        return ToolConstructionGymEnv(env, horizon=horizon, keys=keys)
    except InputError:
        env.close()
        raise
