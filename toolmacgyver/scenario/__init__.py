"""Typed scenario specs: the reference tool, candidate parts with magnets, the table, cameras and the task's
fixture (its dataclass belongs to the task, :mod:`toolmacgyver.tasks`), read from ``tasks/*.toml`` and checked
(see ``tasks/README.md`` for the file format).

>>> from toolmacgyver.scenario import load_scenario
>>> hammer = load_scenario("hammer")
>>> hammer.part("B").magnets[0].polarity
'N'
"""

from ._validate import ScenarioError as ScenarioError
from .load import SCENARIO_DIR as SCENARIO_DIR
from .load import load_scenario as load_scenario
from .load import scenario_dir as scenario_dir
from .load import scenario_names as scenario_names
from .load import scenario_path as scenario_path
from .magnet import MAGNET_AXIS_TOL_DEG as MAGNET_AXIS_TOL_DEG
from .magnet import MAGNET_SURFACE_TOL as MAGNET_SURFACE_TOL
from .magnet import POLARITIES as POLARITIES
from .magnet import MagnetSpec as MagnetSpec
from .parts import GEOMETRIES as GEOMETRIES
from .parts import BoxSpec as BoxSpec
from .parts import PartSpec as PartSpec
from .parts import ScoopSpec as ScoopSpec
from .placement import PlacementSpec as PlacementSpec
from .scene import BuildSpec as BuildSpec
from .scene import CameraSpec as CameraSpec
from .scene import TableSpec as TableSpec
from .spec import Scenario as Scenario

__all__ = [
    "GEOMETRIES",
    "MAGNET_AXIS_TOL_DEG",
    "MAGNET_SURFACE_TOL",
    "POLARITIES",
    "SCENARIO_DIR",
    "BoxSpec",
    "BuildSpec",
    "CameraSpec",
    "MagnetSpec",
    "PartSpec",
    "PlacementSpec",
    "Scenario",
    "ScenarioError",
    "ScoopSpec",
    "TableSpec",
    "load_scenario",
    "scenario_dir",
    "scenario_names",
    "scenario_path",
]
