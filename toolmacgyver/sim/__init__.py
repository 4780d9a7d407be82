"""The simulation layer: the only part of toolmacgyver that imports robosuite.

Importing it applies the robosuite fixes of :mod:`toolmacgyver.sim._patches`, so ``robots="Sawyer"`` loads
and moves. :func:`make_gym_env` (a gymnasium environment, :mod:`toolmacgyver.sim.gym_env`) is imported on
first use, since gymnasium is an optional dependency.
"""

from .. import _gl  # noqa: F401  (MUJOCO_GL must be chosen before robosuite imports MuJoCo)
from ._patches import apply_robosuite_fixes

apply_robosuite_fixes()

_GYM_NAMES = ("make_gym_env", "ToolConstructionGymEnv")


def __getattr__(name: str):
    if name in _GYM_NAMES:
        from . import gym_env

        return getattr(gym_env, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
