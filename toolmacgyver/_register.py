"""Registration of the robosuite environments when robosuite is imported, without importing it ourselves.

robosuite registers an environment when its class is defined. ``import toolmacgyver`` must make
``robosuite.make("ToolConstructionHammer", ...)`` work, yet the geometry and the planner must stay usable
without robosuite (and without its import time). So: if robosuite is already imported, the environments are
defined now; otherwise a one-shot import hook defines them right after robosuite's own import finishes.
"""

from __future__ import annotations

import importlib.abc
import importlib.util
import sys

#: Defining these registers the environments and the MINK_ARM_IK composite controller with robosuite.
_MODULES = ("toolmacgyver.sim.env", "toolmacgyver.control.controller")


def _define_environments() -> None:
    for module in _MODULES:
        importlib.import_module(module)


class _AfterRobosuiteImport(importlib.abc.MetaPathFinder):
    """Finds ``robosuite`` through the other finders and wraps its loader to register our environments."""

    def find_spec(self, fullname, path=None, target=None):
        if fullname != "robosuite":
            return None
        sys.meta_path.remove(self)  # one shot; also keeps the lookup below from finding us again
        spec = importlib.util.find_spec("robosuite")
        if spec is None or spec.loader is None:
            return None
        original_exec = spec.loader.exec_module

        def exec_module(module):
            original_exec(module)
            _define_environments()

        spec.loader.exec_module = exec_module
        return spec


def register_environments() -> None:
    """Make the toolmacgyver environments known to ``robosuite.make`` (now or when robosuite is imported)."""
    if "robosuite" in sys.modules:
        _define_environments()
    elif not any(isinstance(finder, _AfterRobosuiteImport) for finder in sys.meta_path):
        sys.meta_path.insert(0, _AfterRobosuiteImport())
