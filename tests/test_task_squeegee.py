"""The squeegee task (issue 19): its [fixture] spec's checks, the beads fixture's measures, and the build.

The e2e tests build with the real simulator, known attachments, seed 0: B+C, ranked first or second, has a blade
narrower than the lane of beads and leaves the outer ones where they lay; D+C, the other of the two, does not
join (like poles); B+D, ranked third, pushes them all into the goal.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from toolmacgyver.scenario import Scenario, ScenarioError, load_scenario
from toolmacgyver.tasks import get_task, task_for_fixture

# Looked up, not imported from toolmacgyver.tasks.squeegee: importing a task's module before the registry has
# loaded registers it first, ahead of the built-ins, and changes the order every listing of the tasks shows.
BeadsSpec = get_task("sweep_beads").fixture_spec

#: The seed of the environment tests and of the e2e builds.
SEED = 0
#: How far [m] a bead may start from its place in the rows (the fixture's jitter) plus settling.
START_TOL = 0.004


def _data(**changes) -> dict:
    data = load_scenario("squeegee").to_dict()
    data["fixture"].update(changes)
    return data


# -- the task and its scenario ---------------------------------------------------------------------------
def test_the_squeegee_is_a_registered_task_with_its_environment_and_scenario():
    from robosuite.environments.base import REGISTERED_ENVS

    task = get_task("sweep_beads")
    assert task_for_fixture("beads") is task and task.needs_engaged_joint
    assert task.env_name == "ToolConstructionSqueegee" and task.env_name in REGISTERED_ENVS
    spec = load_scenario("squeegee")
    assert spec.task == "sweep_beads" and isinstance(spec.fixture, BeadsSpec)
    assert 4 <= len(spec.parts) <= 6 and spec.reference_tool == "squeegee"


def test_the_lane_is_wider_than_the_narrow_blade_and_narrower_than_the_wide_one():
    """The scene's premise, in its numbers: C is as wide as the reference's blade, D wider than the lane."""
    spec = load_scenario("squeegee")
    lane = 2 * spec.fixture.lane_size[1]
    narrow, wide = 2 * spec.part("C").size[1], 2 * spec.part("D").size[1]
    assert narrow < lane < wide
    assert narrow == pytest.approx(spec.reference_params["blade_width"])


def test_the_spec_round_trips_and_its_footprint_covers_lane_and_goal():
    spec = load_scenario("squeegee").fixture
    assert BeadsSpec(**spec.to_dict()) == spec
    lo, hi = spec.footprint()
    for centre, half in ((spec.position, spec.lane_size), (spec.goal_position, spec.goal_size)):
        assert np.all(lo <= np.subtract(centre, half)) and np.all(np.add(centre, half) <= hi)


@pytest.mark.parametrize(
    ("change", "field", "fragment"),
    [
        ({"type": "bead"}, "fixture.type", "'bead'"),
        ({"position": [0.0]}, "fixture.position", "got 1 values"),
        ({"goal_position": "far"}, "fixture.goal_position", "expected a list"),
        ({"lane_size": [0.02, 0.0]}, "fixture.lane_size", "> 0"),
        ({"beads": 0}, "fixture.beads", ">= 1"),
        ({"beads": 201}, "fixture.beads", "<= 200"),
        ({"rows": 11}, "fixture.rows", "<= 10"),
        ({"bead_radius": 0.02}, "fixture.bead_radius", "< 0.02"),
        ({"bead_mass": -0.003}, "fixture.bead_mass", "> 0"),
        ({"goal_size": [0.05, 0.13, 0.0]}, "fixture.goal_size", "got 3 values"),
        ({"success_beads": 11}, "fixture.success_beads", "<= 10"),
        ({"success_beads": 0}, "fixture.success_beads", ">= 1"),
        ({"rows": 4}, "fixture.rows", "do not fit along the lane"),
        ({"beads": 40, "rows": 2}, "fixture.beads", "do not fit in a row across the lane"),
        ({"goal_position": [0.0, 0.24]}, "fixture.goal_position", "overlap"),
    ],
)
def test_every_fixture_check_names_its_field_and_what_is_allowed(change, field, fragment):
    with pytest.raises(ScenarioError) as info:
        Scenario.from_dict(_data(**change))
    message = str(info.value)
    assert info.value.path == field, message
    assert fragment in message and "allowed: " in message, message


# -- the fixture in the simulation -----------------------------------------------------------------------
@pytest.fixture(scope="module")
def squeegee_env():
    import robosuite

    env = robosuite.make("ToolConstructionSqueegee", robots="Panda", seed=SEED)
    env.reset()
    yield env
    env.close()


def test_the_beads_start_in_their_rows_on_the_table_the_same_for_the_same_seed(squeegee_env):
    env = squeegee_env
    fixture, spec = env.fixture, env.scenario.fixture
    env.rng = np.random.default_rng(SEED)
    env.reset()
    first = fixture.bead_positions(env.mj_data)
    env.rng = np.random.default_rng(SEED)
    env.reset()
    assert np.array_equal(first, fixture.bead_positions(env.mj_data))
    assert len(first) == spec.beads
    assert np.abs(first[:, :2] - fixture._places[:, :2]).max() <= START_TOL
    assert np.allclose(first[:, 2], env.table_offset[2] + spec.bead_radius, atol=1e-3)
    centre = np.add(env.table_offset[:2], spec.position)
    assert np.all(np.abs(first[:, :2] - centre) <= np.add(spec.lane_size, START_TOL))


def test_beads_count_in_the_goal_and_success_needs_enough_of_them_and_a_joint(squeegee_env):
    env = squeegee_env
    fixture, spec, data = env.fixture, env.scenario.fixture, env.mj_data
    env.reset()
    measured = fixture.measure(data)
    assert measured["beads_in_goal"] == 0 and measured["beads_moved"] == 0
    assert fixture.progress(data) == 0.0 and not fixture.success(data)
    goal = fixture.goal_xy
    for count in (spec.success_beads - 1, spec.success_beads):
        env.reset()
        for k in range(count):  # put k beads at the goal's centre, spread across it
            adr = fixture._qpos[k]
            data.qpos[adr : adr + 2] = goal + np.array([0.0, 0.01 * (k - count / 2)])
        env.sim.forward()
        measured = fixture.measure(data)
        assert measured["beads_in_goal"] == count and measured["beads_moved"] == count
        assert fixture.progress(data) == pytest.approx(min(count / spec.success_beads, 1.0))
        assert fixture.success(data) == (count >= spec.success_beads)
    assert not env._check_success()  # the beads are in, but no tool was built (no magnet joint engaged)


# -- the build, e2e ----------------------------------------------------------------------------------------
@pytest.mark.slow
# The Sawyer build runs in `make test-long` (and the sweeps), to keep `make test` under 15 minutes.
@pytest.mark.long  # two builds of 1.5 min each robot: make test-long (make test's 15 minutes)
@pytest.mark.parametrize("robot", ["Panda", "Sawyer"])
def test_the_narrow_blade_leaves_beads_beside_it_and_the_wide_one_pushes_them_in(tmp_path, robot):
    """Known attachments, seed 0: B+C (its blade matches the reference's) and D+C (the two blades) rank first,
    in a near tie whose order the robot's view decides; B+C misses, leaving the beads beside its blade where
    they lay, and D+C does not join (the blades' like poles push each other away, or the planner finds no
    grasp of D to bring it); B+D, third, pushes the beads in. Nothing in the scene says which will fail."""
    from toolmacgyver.build import BuildOptions, run_build
    from toolmacgyver.control import Status

    spec = load_scenario("squeegee").fixture
    report = run_build("squeegee", BuildOptions(robot=robot, seed=SEED, out_dir=tmp_path))
    ranked = [c.parts for c in report.ranking]
    assert set(ranked[:2]) == {("B", "C"), ("D", "C")} and ranked[2] == ("B", "D"), ranked[:3]
    built = {a.construction: a for a in report.attempts}
    *before, last = built  # B+C (and D+C, unless the planner rules it out) in rank order, then B+D
    assert last == ("B", "D") and ("B", "C") in before and set(before) <= {("B", "C"), ("D", "C")}, [
        (a.construction, a.reason) for a in report.attempts
    ]
    assert before == [parts for parts in ranked if parts in before]
    assert report.success and built[("B", "D")].success
    if ("D", "C") in built:  # the top-ranked was built: its magnets did not engage
        assert built[("D", "C")].stage == "attach" and "engaged" in built[("D", "C")].reason
    narrow_attempt = built[("B", "C")]
    assert (narrow_attempt.stage, narrow_attempt.status) == ("sweep_beads", Status.MISSED)
    records = [json.loads(line) for line in (tmp_path / "attempts.jsonl").read_text().splitlines()]
    by_parts = {tuple(r["construction"]): r for r in records if r["physical"]}
    narrow, wide = (
        next(s["details"] for s in by_parts[parts]["stages"] if s["stage"] == "sweep_beads")
        for parts in (("B", "C"), ("B", "D"))
    )
    lane = 2 * spec.lane_size[1]
    # the narrow blade stays on the table and still misses: the beads beside it are not in its way
    assert narrow["beads_in_goal"] < spec.success_beads and narrow["blade_width"] < lane
    assert narrow["blade_rise"] < spec.bead_radius
    assert wide["beads_in_goal"] >= spec.success_beads and wide["blade_width"] > lane
    assert not any(e["kind"] == "broke" for a in report.attempts for e in a.events if e["source"] == "magnet")


#: Attempts beyond the measured count that an unknown-attachments build may take before it is a regression.
UNKNOWN_SLACK = 2


@pytest.mark.slow
@pytest.mark.long
def test_unknown_attachments_find_the_wide_blade_after_the_narrow_one(tmp_path):
    """Panda, seed 0, without the magnets' places: B+C's places are tried first (once engaged, its narrow blade
    leaves the outer beads), then D+C's (like poles) and B+D's, until the wide blade sweeps the beads in
    (measured: 18 attempts)."""
    from toolmacgyver.build import BuildOptions, run_build

    options = BuildOptions(robot="Panda", attachments="unknown", seed=0, out_dir=tmp_path, see_magnets=False)
    report = run_build("squeegee", options)
    assert report.success, [(a.construction, a.reason) for a in report.attempts]
    assert report.attempts[-1].construction == ("B", "D")
    assert len(report.attempts) <= 18 + UNKNOWN_SLACK
