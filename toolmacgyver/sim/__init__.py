"""The simulation layer: the only part of toolmacgyver that imports robosuite.

Importing it applies the robosuite fixes of :mod:`toolmacgyver.sim._patches`, so ``robots="Sawyer"`` loads
and moves.
"""

from .. import _gl  # noqa: F401  (MUJOCO_GL must be chosen before robosuite imports MuJoCo)
from ._patches import apply_robosuite_fixes

apply_robosuite_fixes()
