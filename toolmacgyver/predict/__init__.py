"""Predict before building (beyond the paper): imagine a candidate tool from what the robot perceived and test
it in a private physics model, so the construction most likely to work is built first.

- :func:`imagine` puts a construction together from the perceived clouds (and, with known attachments, the
  told magnets), as the arm would build it (:class:`ImaginedTool`);
- a task's predictor (``ToolTask.predict``, e.g. :func:`toolmacgyver.tasks.hammer.predict.predict_strike`)
  tests it: the blow in a private MuJoCo model (:func:`build_scene`), the cup's capacity, the lift's load;
- :func:`predict` does both for one construction and gives a :class:`Prediction`: whether it will work, the
  margin it expects (peak joint load / rating, beans held, ...) and why;
- :func:`predict_whole` does the same for one part used whole as the tool (tool substitution), held by either
  side of where its width changes (:func:`imagine_whole`).

Nothing here reads the scenario's parts or the main simulation: what the camera cannot see (a part's mass
distribution, its true shape behind the view) cannot change a prediction. Imports numpy, scipy and mujoco
only (not robosuite), so it runs on a real robot's clouds too.
"""

from .prediction import Prediction, predict, predict_whole
from .scene import ImaginedScene, build_scene
from .tool import DEFAULT_DENSITY, ImaginedJoint, ImaginedTool, imagine, imagine_whole

__all__ = [
    "DEFAULT_DENSITY",
    "ImaginedJoint",
    "ImaginedScene",
    "ImaginedTool",
    "Prediction",
    "build_scene",
    "imagine",
    "imagine_whole",
    "predict",
    "predict_whole",
]
