"""The rake task: its fixture spec (every validation branch), the puck fixture's measures, and builds with the
real simulator (known attachments, both robots)."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

import toolmacgyver  # noqa: F401  (registers the environments)
from toolmacgyver.build import BuildOptions, run_build
from toolmacgyver.control import Status
from toolmacgyver.scenario import ScenarioError, load_scenario
from toolmacgyver.tasks import get_task

#: How close the fixture's progress must be to the fraction of the way the puck was put [1].
PROGRESS_TOL = 1e-6
#: The rake's fixture spec, looked up through the registry (importing the task's module directly would register
#: it before the others and reorder the registry's listings).
PuckSpec = get_task("pull").fixture_spec
#: Clearance [m] the shipped rake leaves between any two parts' footprints, and between each part and the lane
#: the puck travels (the arm reaches across the lane to the far puck).
PART_GAP, LANE_GAP = 0.03, 0.08
#: Attempts beyond the measured count that an unknown-attachments build may take before it is a regression.
UNKNOWN_SLACK = 2
#: A start and a goal that are valid together [m], for the spec tests.
VALID = {"position": (0.24, 0.26), "goal_position": (0.06, 0.26)}


# -- the spec ----------------------------------------------------------------------------------------------
@pytest.mark.parametrize(
    ("field", "value", "message"),
    [
        ("type", "disc", r"type: got 'disc'; allowed: 'puck'"),
        ("position", (0.1,), r"position: got 1 values"),
        ("goal_position", (0.0, "x"), r"goal_position: item 1 is 'x'"),
        ("size", (0.03, 0.0, 0.01), r"size: item 1 is 0; allowed: a list of 3 numbers, each > 0"),
        ("mass", 0.0, r"mass: got 0; allowed: a number > 0"),
        ("friction", (-1.0, 0.0, 0.0), r"friction: item 0 is -1"),
        ("goal_size", (0.0, 0.05), r"goal_size: item 0 is 0"),
        ("goal_position", (0.25, 0.27), r"goal_position: the puck starts inside the goal"),
    ],
)
def test_a_bad_puck_spec_names_the_field_and_what_is_allowed(field, value, message):
    with pytest.raises(ScenarioError, match=message):
        PuckSpec(**{**VALID, field: value})


def test_the_fixture_table_of_the_toml_is_checked_with_its_line(tmp_path):
    from toolmacgyver.scenario.load import SCENARIO_DIR

    text = (SCENARIO_DIR / "rake.toml").read_text().replace("mass = 0.2\n", "mass = -0.2\n")
    (tmp_path / "rake.toml").write_text(text)
    with pytest.raises(ScenarioError, match=r"fixture\.mass: got -0\.2") as error:
        load_scenario(tmp_path / "rake.toml")
    assert "rake.toml:" in str(error.value)


def test_the_shipped_rake_puts_the_puck_beyond_the_goal_from_the_robot():
    spec = load_scenario("rake")
    task = get_task(spec.task)
    assert (task.fixture_type, task.env_name) == ("puck", "ToolConstructionRake")
    puck, goal = np.array(spec.fixture.position), np.array(spec.fixture.goal_position)
    lo, hi = spec.fixture.footprint()
    assert np.all(lo <= np.minimum(puck, goal)) and np.all(hi >= np.maximum(puck, goal))
    assert puck[0] > goal[0]  # the robot stands at -x: the puck is pulled towards it
    assert spec.fixture.to_dict()["goal_size"] == list(spec.fixture.goal_size)


def _gap(a, b) -> float:
    """Distance between two xy boxes ``(lo, hi)``; <= 0 when they overlap."""
    separation = np.maximum(a[0] - b[1], b[0] - a[1])
    return float(np.linalg.norm(separation)) if np.all(separation > 0) else float(separation.max())


def test_the_shipped_rake_keeps_its_parts_apart_and_off_the_puck_lane():
    spec = load_scenario("rake")
    parts = [part.footprint() for part in spec.parts]
    lane = spec.fixture.footprint()
    for i, part in enumerate(parts):
        assert _gap(part, lane) >= LANE_GAP, spec.parts[i].id
        for j in range(i):
            assert _gap(part, parts[j]) >= PART_GAP, (spec.parts[i].id, spec.parts[j].id)


# -- the fixture in the simulation ------------------------------------------------------------------------
@pytest.fixture(scope="module")
def rake_env():
    import robosuite

    env = robosuite.make("ToolConstructionRake", robots="Panda")
    env.reset()
    yield env
    env.close()


def _put_puck(env, xy):
    fixture, data = env.fixture, env.mj_data
    data.qpos[fixture._qpos : fixture._qpos + 2] = xy
    mujoco.mj_forward(env.mj_model, data)


def test_the_puck_starts_out_of_the_goal_and_progress_is_the_share_of_the_way_pulled(rake_env):
    env = rake_env
    env.reset()
    fixture = env.fixture
    start = fixture.puck_position(env.mj_data)[:2]
    goal = fixture.goal_xy
    assert not env._check_success() and env.task_progress() == 0.0
    for fraction in (0.25, 0.5):
        _put_puck(env, start + fraction * (goal - start))
        assert env.task_progress() == pytest.approx(fraction, abs=PROGRESS_TOL)
        assert not fixture.success(env.mj_data)
    _put_puck(env, goal + 0.5 * np.asarray(env.scenario.fixture.goal_size))
    assert fixture.success(env.mj_data) and env.task_progress() == pytest.approx(1.0, abs=PROGRESS_TOL)
    measured = fixture.measure(env.mj_data)
    assert measured["in_goal"] == 1.0 and measured["to_goal"] < np.linalg.norm(env.scenario.fixture.goal_size)
    env.reset()
    assert np.allclose(fixture.puck_position(env.mj_data)[:2], start)


def test_the_puck_stays_out_of_the_goal_pushed_past_it(rake_env):
    env = rake_env
    env.reset()
    goal = env.fixture.goal_xy
    _put_puck(env, goal - 1.5 * np.asarray(env.scenario.fixture.goal_size))
    assert not env.fixture.success(env.mj_data)
    assert 0.0 < env.task_progress() <= 1.0
    env.reset()


# -- builds ------------------------------------------------------------------------------------------------
@pytest.mark.slow
@pytest.mark.parametrize("robot", ["Panda", "Sawyer"])
def test_the_board_on_a_small_magnet_lets_go_and_the_low_block_pulls_the_puck_in(tmp_path, robot):
    """B+C ranks first (C is shaped like the reference's head); joined 6 cm above the table, its magnets let go
    under the puck's friction and its moment; B+D, joined 2.3 cm up with magnets alike, holds and pulls the puck
    into the goal. Nothing in the motion knows which construction it holds."""
    spec = load_scenario("rake")
    report = run_build("rake", BuildOptions(robot=robot, seed=0, max_attempts=2, out_dir=tmp_path))
    tried = [(a.construction, a.status) for a in report.attempts]
    assert tried == [(("B", "C"), Status.BROKE), (("B", "D"), Status.OK)], [
        (a.construction, a.reason) for a in report.attempts
    ]
    rating = {p: min(m.strength for m in spec.part(p).magnets) for p in "BCD"}
    # the first to let go (the magnets, still touching, may snap back and let go again as the board drags)
    broke = next(e for e in report.attempts[0].events if e["source"] == "magnet" and e["kind"] == "broke")
    assert broke["load"] >= min(rating["B"], rating["C"])
    held = report.attempts[1].events
    assert not any(e["kind"] == "broke" for e in held if e["source"] == "magnet")
    assert max(report.attempts[1].peak_loads.values()) < min(rating["B"], rating["D"])
    (pull,) = [s for s in report.attempts[1].stages if s["stage"] == "pull"]
    assert pull["details"]["in_goal"]


@pytest.mark.slow
@pytest.mark.long
@pytest.mark.parametrize(("robot", "tries"), [("Panda", 9), ("Sawyer", 10)])
def test_unknown_attachments_find_the_low_block_after_the_board(tmp_path, robot, tries):
    """Without the magnets' places the robot tries the offered places of B+C (its magnet, 2.5 cm off its
    face's centre, is never found) and then B+D's, which pulls the puck in (measured: 9 and 10 attempts)."""
    report = run_build(
        "rake", BuildOptions(robot=robot, attachments="unknown", seed=0, out_dir=tmp_path, see_magnets=False)
    )
    assert report.success, [(a.construction, a.reason) for a in report.attempts]
    assert report.attempts[-1].construction == ("B", "D")
    assert len(report.attempts) <= tries + UNKNOWN_SLACK
