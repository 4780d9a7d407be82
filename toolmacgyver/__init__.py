"""toolmacgyver: a robot arm constructs the tool it lacks from parts on a table.

After "Tool Macgyvering: Tool Construction Using Geometric Reasoning" (Nair, Balloch, Chernova, ICRA 2019).

Importing the package selects headless rendering (``MUJOCO_GL=egl``) unless the user chose a backend, so it
must happen before MuJoCo is imported. The geometry (:mod:`toolmacgyver.superquadric`,
:mod:`toolmacgyver.segmentation`) and the planner (:mod:`toolmacgyver.planner`) never import robosuite or
rerun.
"""

from ._gl import select_headless_gl as _select_headless_gl

_select_headless_gl()

from ._register import register_environments as _register_environments  # noqa: E402
from .errors import ToolMacgyverError as ToolMacgyverError  # noqa: E402

# robosuite.make("ToolConstructionHammer", ...) works after `import toolmacgyver`; robosuite itself is only
# imported when the user imports it (see toolmacgyver._register).
_register_environments()

__version__ = "0.1.0"
