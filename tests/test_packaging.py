"""The wheel: built from this checkout, installed apart from it, it carries the scenarios and the controller
configs and works from any folder (the CLI lists the scenarios, robosuite makes and steps a task)."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
#: Seconds the wheel build and the installed checks may take (robosuite's import and one env make dominate).
SUBPROCESS_TIMEOUT = 300


def _run(args, *, cwd, env=None):
    done = subprocess.run(
        args, cwd=cwd, env=env, capture_output=True, text=True, timeout=SUBPROCESS_TIMEOUT, check=False
    )
    assert done.returncode == 0, f"{args} failed:\n{done.stdout}\n{done.stderr}"
    return done


@pytest.fixture(scope="module")
def installed(tmp_path_factory):
    """The wheel of this checkout installed into a folder of its own; the dependencies are the ones this
    Python already has (``PYTHONPATH`` puts the wheel's package before the checkout's editable install)."""
    pytest.importorskip("wheel")
    root = tmp_path_factory.mktemp("wheel")
    source = root / "source"  # a copy, so the build's build/ and egg-info stay out of the checkout
    for folder in ("toolmacgyver", "tasks", "controllers"):
        shutil.copytree(REPO / folder, source / folder, ignore=shutil.ignore_patterns("__pycache__"))
    for name in ("setup.py", "setup.cfg", "pyproject.toml", "README.md"):
        shutil.copy2(REPO / name, source / name)
    build = ["pip", "wheel", "--quiet", "--no-deps", "--no-build-isolation", "-w", root, source]
    _run([sys.executable, "-m", *build], cwd=root)
    (wheel,) = root.glob("toolmacgyver-*.whl")
    site = root / "site"
    _run([sys.executable, "-m", "pip", "install", "--quiet", "--no-deps", "--target", site, wheel], cwd=root)
    env = {**os.environ, "PYTHONPATH": str(site)}
    env.pop("TOOLMACGYVER_TASKS", None)
    outside = tmp_path_factory.mktemp("elsewhere")
    return wheel, site, env, outside


@pytest.mark.slow
def test_the_wheel_carries_every_scenario_and_controller_config(installed):
    wheel, *_ = installed
    names = set(zipfile.ZipFile(wheel).namelist())
    for folder, pattern in (("tasks", "*.toml"), ("controllers", "*.json")):
        shipped = sorted((REPO / folder).glob(pattern))
        assert shipped
        for path in shipped:
            assert f"toolmacgyver/_data/{folder}/{path.name}" in names


@pytest.mark.slow
def test_the_installed_package_lists_the_scenarios_from_any_folder(installed):
    _, site, env, outside = installed
    where = _run(
        [sys.executable, "-c", "import toolmacgyver; print(toolmacgyver.__file__)"], cwd=outside, env=env
    )
    assert where.stdout.strip().startswith(str(site))  # the wheel's copy, not the checkout
    listed = _run([sys.executable, "-m", "toolmacgyver", "scenarios"], cwd=outside, env=env).stdout
    for name in ("hammer", "spoon", "spatula"):
        assert name in listed


@pytest.mark.slow
def test_the_installed_package_makes_and_steps_a_task_with_its_controller(installed):
    _, site, env, outside = installed
    script = (
        "import numpy as np, robosuite, toolmacgyver\n"
        "from toolmacgyver.control import CONTROLLER_DIR, load_controller_config\n"
        f"assert str(CONTROLLER_DIR).startswith({str(site)!r}), CONTROLLER_DIR\n"
        "env = robosuite.make('ToolConstructionHammer', robots='Panda', seed=0,\n"
        "                     controller_configs=load_controller_config('Panda'))\n"
        "env.reset()\n"
        "env.step(np.zeros(env.action_dim))\n"
        "env.close()\n"
        "print('stepped')\n"
    )
    assert "stepped" in _run([sys.executable, "-c", script], cwd=outside, env=env).stdout
