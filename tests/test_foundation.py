"""The installed environment: pins, headless rendering, robosuite scenes with Panda and Sawyer, the CLI."""

import configparser
import json
import os
import subprocess
import sys
from importlib import metadata
from pathlib import Path

import numpy as np
import pytest

from toolmacgyver import doctor
from toolmacgyver.cli import build_parser, command_modules

ROOT = Path(__file__).resolve().parents[1]
#: The verified stack (../shared/CONVENTIONS.md, section 0): these must be exact pins.
EXACT_PINS = {"robosuite": "1.5.1", "mujoco": "3.9.0", "mink": "1.2.0", "rerun-sdk": "0.41.0"}


def _install_requires() -> dict[str, str]:
    from packaging.requirements import Requirement

    config = configparser.ConfigParser()
    config.read(ROOT / "setup.cfg")
    lines = [line.strip() for line in config["options"]["install_requires"].splitlines()]
    requirements = [Requirement(line) for line in lines if line and not line.startswith("#")]
    return {r.name: str(r.specifier) for r in requirements}


def test_setup_cfg_pins_the_verified_stack_exactly():
    requires = _install_requires()
    for name, version in EXACT_PINS.items():
        assert requires[name] == f"=={version}", f"{name} must be pinned exactly to {version}"
    for name, specifier in requires.items():
        if name not in EXACT_PINS:
            assert "<" in specifier or "~=" in specifier or specifier.startswith(">="), name


def test_installed_versions_satisfy_the_pins():
    from packaging.specifiers import SpecifierSet

    for name, specifier in _install_requires().items():
        assert metadata.version(name) in SpecifierSet(specifier), (
            f"{name} {metadata.version(name)} vs {specifier}"
        )
    check = doctor.check_versions()
    assert check.ok, check.detail


def test_import_selects_egl_unless_the_user_chose():
    code = "import os, toolmacgyver; print(os.environ['MUJOCO_GL'])"
    env = {k: v for k, v in os.environ.items() if k not in ("MUJOCO_GL", "PYOPENGL_PLATFORM")}
    chosen = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True)
    assert chosen.stdout.strip() == "egl"
    env["MUJOCO_GL"] = "osmesa"
    kept = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True)
    assert kept.stdout.strip() == "osmesa"


def test_offscreen_rendering_check_passes():
    check = doctor.check_rendering()
    assert check.ok, check.detail


@pytest.mark.parametrize("robot", ["Panda", "Sawyer"])
def test_robosuite_scene_loads_steps_and_renders(robot):
    import robosuite

    import toolmacgyver.sim  # noqa: F401  (Sawyer fixes)

    env = robosuite.make(
        "Lift",
        robots=robot,
        has_renderer=False,
        has_offscreen_renderer=False,
        use_camera_obs=False,
        hard_reset=False,
    )
    try:
        env.reset()
        arm = env.robots[0]
        q0 = env.sim.data.qpos[arm._ref_joint_pos_indexes].copy()
        action = np.zeros(env.action_dim)
        action[1] = 0.6
        for _ in range(15):
            env.step(action)
        q1 = env.sim.data.qpos[arm._ref_joint_pos_indexes]
        assert abs(q1[0] - q0[0]) > doctor.MIN_JOINT0_MOTION, "first joint blocked"
        rgb, depth = doctor._render(
            env.sim.model._model, env.sim.data._data, camera="frontview", width=96, height=72
        )
    finally:
        env.close()
    assert rgb.shape == (72, 96, 3) and rgb.dtype == np.uint8
    assert np.ptp(rgb) > doctor.BLANK_IMAGE_SPREAD
    assert depth.shape == (72, 96)
    visible = depth[depth > 0]
    assert visible.size > 0.5 * depth.size and np.ptp(visible) > 0.1  # metres: near table, far wall


def test_sawyer_model_carries_both_fixes():
    from robosuite.models.robots import Sawyer

    import toolmacgyver.sim

    model = Sawyer()
    heads = [m for m in model.asset.findall("mesh") if "head" in m.get("name", "")]
    assert heads and all(m.get("inertia") == "shell" for m in heads)
    excludes = [(e.get("body1"), e.get("body2")) for e in model.contact.findall("exclude")]
    assert ("robot0_right_arm_base_link", "robot0_right_l0") in excludes
    toolmacgyver.sim.apply_robosuite_fixes()  # idempotent: a second call adds nothing
    assert len(Sawyer().contact.findall("exclude")) == len(excludes)


def _cli(*args, env=None):
    return subprocess.run(
        [sys.executable, "-m", "toolmacgyver", *args],
        capture_output=True,
        text=True,
        env=env,
        cwd=ROOT,
        timeout=300,
    )


def test_cli_help_lists_every_command(capsys):
    result = _cli("--help")
    assert result.returncode == 0, result.stderr
    assert {"doctor", "demo"} <= set(command_modules())
    for name in command_modules():
        assert name in result.stdout
        with pytest.raises(SystemExit) as exit_info:
            build_parser().parse_args([name, "--help"])
        assert exit_info.value.code == 0
        assert f"usage: toolmacgyver {name}" in capsys.readouterr().out


def test_doctor_fails_clearly_on_a_backend_that_cannot_start(tmp_path):
    env = {**os.environ, "MUJOCO_GL": "nonsense"}
    result = _cli("doctor", "--json", "--out", str(tmp_path / "frame.png"), env=env)
    assert result.returncode == 1
    report = json.loads(result.stdout)
    rendering = next(c for c in report["checks"] if c["name"] == "offscreen rendering")
    assert rendering["status"] == "fail" and "nonsense" in rendering["detail"] and rendering["fix"]
    assert "Traceback" not in result.stderr
    assert not (tmp_path / "frame.png").exists()


@pytest.mark.slow
def test_doctor_passes_and_writes_a_frame(tmp_path):
    frame = tmp_path / "doctor.png"
    result = _cli("doctor", "--json", "--out", str(frame))
    assert result.returncode == 0, result.stdout + result.stderr
    assert json.loads(result.stdout)["ok"] and frame.stat().st_size > 1000
