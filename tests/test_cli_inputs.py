"""Mistakes on the command line: one line naming what was wrong and what would be valid, exit status 2."""

import warnings

import numpy as np
import pytest

from toolmacgyver.cli import main


def _one_line_error(capsys) -> str:
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1, err
    assert "Traceback" not in err
    return err


@pytest.mark.parametrize(
    "command",
    [
        ["fit", "cloud.xyz"],
        ["segment", "cloud.xyz"],
        ["build", "hammer"],
        ["rank", "--reference", "hammer", "--parts", "a.xyz", "b.xyz"],
    ],
)
def test_a_negative_seed_is_refused_by_every_command(command, capsys):
    with pytest.raises(SystemExit) as exited:
        main([*command, "--seed", "-1"])
    assert exited.value.code == 2
    assert "--seed: -1 is negative; give a seed >= 0" in _one_line_error(capsys)


def test_an_unknown_command_is_one_line(capsys):
    with pytest.raises(SystemExit) as exited:
        main(["bogus"])
    assert exited.value.code == 2
    assert "invalid choice: 'bogus'" in _one_line_error(capsys)


def test_a_folder_given_as_a_cloud_is_named_as_a_folder(tmp_path, capsys):
    assert main(["fit", str(tmp_path)]) == 2
    assert "it is a folder" in _one_line_error(capsys)


@pytest.mark.parametrize("size", [5e3, 5e-6])  # a 5 km and a 5 um cloud: implausible in every unit
def test_a_cloud_implausible_in_every_unit_is_warned_about_not_a_crash(tmp_path, capsys, size):
    path = tmp_path / "cloud.xyz"
    np.savetxt(path, np.random.default_rng(0).normal(size=(400, 3)) * size)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        assert main(["fit", str(path), "--json"]) == 0
    assert not caught  # one line on stderr, not a Python warning with its source line
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "outside the plausible" in err and "no unit of m, cm, mm" in err


@pytest.mark.parametrize("kind", ["file", "inside a file"])
def test_build_refuses_an_output_folder_it_cannot_use(tmp_path, capsys, kind):
    existing = tmp_path / "afile"
    existing.write_text("")
    out = existing if kind == "file" else existing / "sub"
    assert main(["build", "hammer", "--out", str(out), "--no-record"]) == 2
    assert "--out" in _one_line_error(capsys)


def test_fit_samples_a_mesh_on_its_surface_as_rank_does(tmp_path, capsys):
    """An 8-vertex box was refused (too few points); sampled, it fits at its own size."""
    import json

    import trimesh

    path = tmp_path / "box.stl"
    trimesh.creation.box((0.04, 0.10, 0.02)).export(path)
    assert main(["fit", str(path), "--json"]) == 0
    captured = capsys.readouterr()
    assert "sampled on its surface" in captured.err
    scales = sorted(json.loads(captured.out)["scales"])
    np.testing.assert_allclose(scales, [0.01, 0.02, 0.05], rtol=0.1)  # half extents, within 10%


@pytest.mark.parametrize(
    ("backend", "message"), [("bogus", "is not a MuJoCo backend"), ("off", "disables rendering")]
)
@pytest.mark.parametrize("command", [["build", "hammer"], ["sweep", "hammer", "--seeds", "0"]])
def test_a_build_that_cannot_render_says_so_before_it_starts(
    tmp_path, capsys, monkeypatch, backend, message, command
):
    monkeypatch.setenv("MUJOCO_GL", backend)
    assert main([*command, "--out", str(tmp_path / "out")]) == 2
    err = _one_line_error(capsys)
    assert message in err and "fix:" in err


def test_osmesa_without_its_library_is_one_line_recommending_egl(tmp_path):
    import ctypes.util
    import subprocess
    import sys

    if ctypes.util.find_library("OSMesa"):
        pytest.skip("this machine has OSMesa")
    done = subprocess.run(
        [sys.executable, "-m", "toolmacgyver", "build", "hammer", "--no-record", "--out", str(tmp_path)],
        env={**__import__("os").environ, "MUJOCO_GL": "osmesa", "PYOPENGL_PLATFORM": "osmesa"},
        capture_output=True,
        text=True,
        timeout=120,
        check=False,
    )
    assert done.returncode == 2
    err = done.stderr.strip()
    assert len(err.splitlines()) == 1 and "Traceback" not in err, err
    assert "MUJOCO_GL=osmesa failed" in err and "use MUJOCO_GL=egl" in err


def test_fit_of_a_two_box_mesh_is_its_envelope_not_four_times_it(tmp_path, capsys):
    """16 vertices, two 4 x 10 x 2 cm boxes 30 cm apart: sampled, the fit spans both (34 cm), no more."""
    import json

    import trimesh

    first = trimesh.creation.box((0.04, 0.10, 0.02))
    second = trimesh.creation.box((0.04, 0.10, 0.02))
    second.apply_translation([0.3, 0.0, 0.0])
    path = tmp_path / "two_boxes.stl"
    trimesh.util.concatenate([first, second]).export(path)
    assert main(["fit", str(path), "--json"]) == 0
    captured = capsys.readouterr()
    assert "sampled on its surface" in captured.err
    assert max(json.loads(captured.out)["scales"]) == pytest.approx(0.17, rel=0.15)  # half of 0.34 m


def _cli(argv: list[str], **env: str):
    import os
    import subprocess
    import sys

    return subprocess.run(
        [sys.executable, "-m", "toolmacgyver", *argv],
        env={**os.environ, **env},
        capture_output=True,
        text=True,
        timeout=120,
        check=False,
    )


@pytest.mark.parametrize(
    ("backend", "argv", "message"),
    [
        ("bogus", ["scenarios", "hammer"], "MUJOCO_GL='bogus' is not a MuJoCo backend; fix: unset MUJOCO_GL"),
        ("bogus", ["build", "hammer", "--no-record"], "MUJOCO_GL='bogus' is not a MuJoCo backend; fix:"),
        ("off", ["build", "hammer", "--no-record"], "MUJOCO_GL=off disables rendering; fix:"),
        ("glfw", ["build", "hammer", "--no-record"], "MUJOCO_GL=glfw failed"),
    ],
)
def test_a_backend_that_cannot_render_is_one_line_in_a_fresh_process(tmp_path, backend, argv, message):
    """In a fresh process, where MuJoCo is imported after the check (importing it with an unknown MUJOCO_GL
    raises) and robosuite cannot replace the user's backend by egl before the check."""
    import os

    if backend == "glfw" and os.environ.get("DISPLAY"):
        pytest.skip("GLFW can open a window here")
    done = _cli([*argv, "--out", str(tmp_path)] if argv[0] == "build" else argv, MUJOCO_GL=backend)
    assert done.returncode == 2
    err = done.stderr.strip()
    assert len(err.splitlines()) == 1 and "Traceback" not in err, err
    assert message in err and "fix:" in err, err


@pytest.mark.parametrize(
    ("command", "option"), [("build", "--robot"), ("demo", "--robot"), ("sweep", "--robots")]
)
def test_the_robot_options_offer_every_robot_with_a_controller_config(capsys, command, option):
    from toolmacgyver.control.controller import available_robots

    with pytest.raises(SystemExit):
        main([command, "--help"])
    text = " ".join(capsys.readouterr().out.split())
    offered = text[text.index(f"{option} ROBOT") :]
    assert all(robot in offered for robot in available_robots()), offered


def test_a_task_refuses_a_robot_it_is_known_not_to_work_with_before_setup(tmp_path):
    done = _cli(["build", "rake", "--robot", "UR5e", "--no-record", "--out", str(tmp_path)])
    assert done.returncode == 2
    (line,) = done.stderr.strip().splitlines()
    assert "'rake' (task 'pull') is not supported with the UR5e" in line and "wrist" in line, line
    assert (
        line.endswith("robots it builds with: Panda, Sawyer") and not (tmp_path / "attempts.jsonl").exists()
    )


def test_a_build_error_after_robosuite_started_is_its_one_line_and_verbose_shows_the_rest(tmp_path):
    argv = ["build", "hammer", "--robot", "Kinova3", "--no-record", "--out", str(tmp_path)]
    done = _cli(argv)
    assert done.returncode == 2
    assert done.stderr.strip().splitlines() == [
        "toolmacgyver build: error: robot 'Kinova3' has no MINK_ARM_IK controller config; robots with one: "
        "Panda, Sawyer, UR5e"
    ]
    verbose = _cli(["--verbose", *argv])
    assert "[robosuite WARNING]" in verbose.stderr  # robosuite was imported before the error: not vacuous


def test_doctor_reports_an_unknown_backend_as_a_check_and_the_osmesa_fix_is_egl():
    from toolmacgyver import doctor

    fix = doctor._rendering_fix("osmesa")
    assert "MUJOCO_GL=egl" in fix and "osmesa" not in fix.lower()
    done = _cli(["doctor", "--robots", "Panda", "--json"], MUJOCO_GL="bogus")
    assert done.returncode == 1 and "Traceback" not in done.stderr
    import json

    rendering = json.loads(done.stdout)["checks"][1]
    assert rendering["status"] == "fail" and "is not a MuJoCo backend" in rendering["detail"]


def test_the_scenarios_offered_by_build_and_sweep_are_those_in_tasks(tmp_path, monkeypatch):
    from toolmacgyver.commands._args import scenario_choices
    from toolmacgyver.scenario import scenario_names

    offered = scenario_choices()
    assert all(name in offered for name in scenario_names()) and "rake" in offered
    monkeypatch.setenv("TOOLMACGYVER_TASKS", str(tmp_path))  # a folder with no specs: only a path will do
    assert scenario_choices() == "a path to a scenario .toml"


@pytest.mark.parametrize("density", ["-1", "0", "nan"])
def test_a_build_refuses_a_density_that_is_not_positive_in_one_line(tmp_path, density):
    done = _cli(["build", "hammer", "--predict", "--density", density, "--no-record", "--out", str(tmp_path)])
    assert done.returncode == 2
    (line,) = done.stderr.strip().splitlines()
    assert "density must be a positive number [kg/m^3]" in line and "Traceback" not in line, line


@pytest.mark.parametrize("command", [["build", "hammer"], ["sweep", "hammer"]])
def test_the_prediction_flags_take_no_value_and_exclude_each_other(command, capsys):
    from toolmacgyver.cli import build_parser

    parser = build_parser()
    verb, scenario = command
    assert (
        parser.parse_args([verb, "--predict", scenario]).predict == "order"
    )  # the scenario stays positional
    assert parser.parse_args([verb, "--predict-log", scenario]).predict == "log"
    assert parser.parse_args([verb, scenario]).predict == "off"
    with pytest.raises(SystemExit) as stop:
        parser.parse_args([verb, scenario, "--predict", "--predict-log"])
    assert stop.value.code == 2 and "not allowed with argument" in capsys.readouterr().err
