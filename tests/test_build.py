"""The build-and-test loop: options, perception, attachments, the attempt log, the CLI."""

import json
import subprocess
import sys

import mujoco
import numpy as np
import pytest

from toolmacgyver.build import BuildOptions, reference_components, run_build
from toolmacgyver.control import Status
from toolmacgyver.errors import InputError
from toolmacgyver.scenario import load_scenario

#: A perceived cluster's centroid lies this close [m] (in the table plane) to its part's body.
CENTROID_TOL = 0.03
#: A part put back by a reset lies this close [m] to where it lay in the parked scene (it settles on the table).
RESET_TOL = 0.005


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"robot": "UR5"}, "robot"),
        ({"attachments": "maybe"}, "attachments"),
        ({"max_attempts": 0}, "max_attempts"),
    ],
)
def test_bad_options_are_clear_errors(kwargs, match):
    with pytest.raises(InputError, match=match):
        BuildOptions(**kwargs)


def test_cli_rejects_an_unknown_scenario_in_one_line(tmp_path):
    result = subprocess.run(
        [sys.executable, "-m", "toolmacgyver", "build", "no_such_task", "--out", str(tmp_path)],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert result.returncode == 2
    assert "no_such_task" in result.stderr and "Traceback" not in result.stderr


def test_reference_components_put_the_grasp_part_first():
    spec = load_scenario("hammer")
    components = reference_components(spec, rng=np.random.default_rng(0))
    assert len(components) == 2
    extents = [np.ptp(c, axis=0).max() for c in components]
    assert extents[0] > extents[1]  # the handle is the long one


@pytest.fixture(scope="module")
def parked_hammer():
    from toolmacgyver.build import make_build_env
    from toolmacgyver.build.scene import park, reset_scene
    from toolmacgyver.control import Arm

    spec = load_scenario("hammer")
    env = make_build_env(spec, BuildOptions())
    reset_scene(env, 0)
    park(env, Arm(env))
    yield env
    env.close()


def test_perception_names_one_cloud_per_part_and_completes_it_down_to_the_table(parked_hammer):
    from toolmacgyver.sim.perception import perceive

    env = parked_hammer
    seen = perceive(env, rng=np.random.default_rng(0))
    assert seen.ok and sorted(seen.clouds) == sorted(env.parts)
    table = seen.segmentation.table
    for pid, cloud in seen.clouds.items():
        visible = seen.segmentation.parts[seen.cluster_of[pid]]
        centre = env.part_pose(pid)[0]
        assert np.linalg.norm(visible.mean(axis=0)[:2] - centre[:2]) < CENTROID_TOL, pid
        added = cloud[len(visible) :]
        heights = table.signed_distance(added)
        assert len(added) > 0 and heights.min() > -1e-6  # the footprint on the table and walls up to the top
        assert heights.max() <= table.signed_distance(visible).max() + 1e-6


def test_known_attachments_are_the_magnets_in_the_world(parked_hammer):
    from toolmacgyver.build import known_attachments

    env = parked_hammer
    attachments = known_attachments(env)
    assert sorted(attachments) == sorted(p.id for p in env.scenario.parts if p.magnets)
    data, model = env.sim.data._data, env.sim.model._model
    for pid, entries in attachments.items():
        for k, entry in enumerate(entries):
            site = model.site(env.parts[pid].magnet_sites[k]).id
            np.testing.assert_allclose(entry.position, data.site_xpos[site])
            assert np.linalg.norm(entry.axis) == pytest.approx(1.0)


def test_a_known_target_is_read_after_the_reset_not_where_the_last_attempt_left_it(parked_hammer):
    """The magnet to attach to is chosen by index and found in the scene once it is put back: the attempt
    before may have carried the part off (a spoon's scoop ends lifted out of the bowl)."""
    from toolmacgyver.build.places import AttachPoint
    from toolmacgyver.build.scene import reset_scene

    env = parked_hammer
    model, data = env.sim.model._model, env.sim.data._data
    target = AttachPoint("D", 0, None, "target")
    site = model.site(env.parts["D"].magnet_sites[0]).id
    initial = data.site_xpos[site].copy()
    adr = env._free_qpos(env.parts["D"])
    data.qpos[adr : adr + 3] += [0.0, 0.1, 0.2]  # the last attempt left D up in the air
    mujoco.mj_forward(model, data)
    assert np.linalg.norm(target.in_world(env).point - initial) > 0.1
    reset_scene(env, 0)
    placed = target.in_world(env)
    np.testing.assert_allclose(placed.point, initial, atol=RESET_TOL)  # the parked scene had settled a little
    assert placed.axis @ data.site_xmat[site].reshape(3, 3)[:, 2] == pytest.approx(1.0)


def test_a_handle_that_cannot_be_picked_up_costs_one_attempt_not_one_per_place(
    parked_hammer, tmp_path, monkeypatch
):
    """Unknown attachments: every place of a construction starts with the same pick, so a failed pick ends
    the construction; a failed attach tries the next place."""
    import toolmacgyver.build.loop as loop
    from toolmacgyver.build import Attempt

    def fake_attempt(env, spec, candidate, *, index, **_):
        construction = candidate.construction
        status, stage = (
            (Status.GRASP_FAILED, "pick") if construction.parts[0] == "B" else (Status.TIMEOUT, "attach")
        )
        return Attempt.of(
            construction, candidate.rank, candidate.plan, index, reason="-", status=status, stage=stage
        )

    monkeypatch.setattr(loop, "run_attempt", fake_attempt)
    monkeypatch.setattr(
        loop, "plan_attempt", lambda *args, **kwargs: (None, None)
    )  # every place is buildable
    report = run_build(
        "hammer",
        BuildOptions(attachments="unknown", max_attempts=40, out_dir=tmp_path, see_magnets=False),
        env=parked_hammer,
    )
    per_construction = {}
    for a in report.attempts:
        per_construction.setdefault((a.rank, a.construction), []).append(a)
    assert any(c[0] == "B" for _, c in per_construction) and any(c[0] != "B" for _, c in per_construction)
    for (_, construction), tried in per_construction.items():
        if construction[0] == "B":
            assert len(tried) == 1
    assert any(len(tried) > 1 for (_, c), tried in per_construction.items() if c[0] != "B")


def test_what_the_planner_cannot_build_is_logged_but_not_counted_as_an_attempt(
    parked_hammer, tmp_path, monkeypatch
):
    """A place the arm cannot reach from any grasp is a planning result: nothing moves, it is logged with
    ``physical: false`` and the budget counts only the attempts really built; a part that cannot be held
    ends its construction's places."""
    import toolmacgyver.build.loop as loop
    from toolmacgyver.build import Attempt

    built = []

    def fake_plan(env, candidate, *, seed, index):
        construction, handle = candidate.construction, candidate.construction.parts[0]
        if handle in "BC" and candidate.plan == 0:
            return None, None  # the first place of B's and C's constructions is within reach
        status = Status.GRASP_FAILED if handle == "A" else Status.UNREACHABLE
        return None, Attempt.of(
            construction,
            candidate.rank,
            candidate.plan,
            index,
            reason=status.message("-"),
            status=status,
            stage="plan",
            physical=False,
        )

    def fake_attempt(env, spec, candidate, *, index, **_):
        construction = candidate.construction
        built.append((tuple(construction.parts), candidate.plan))
        return Attempt.of(
            construction,
            candidate.rank,
            candidate.plan,
            index,
            reason="attach: timeout: no engagement",
            status=Status.TIMEOUT,
            stage="attach",
        )

    monkeypatch.setattr(loop, "plan_attempt", fake_plan)
    monkeypatch.setattr(loop, "run_attempt", fake_attempt)
    report = run_build(
        "hammer",
        BuildOptions(attachments="unknown", max_attempts=8, out_dir=tmp_path, see_magnets=False),
        env=parked_hammer,
    )
    # 6 constructions have B or C as handle: one physical attempt each, and the budget of 8 is not spent on
    # the places that were planned out, so every construction is looked at
    assert len(report.attempts) == 6 == len(built)
    assert sorted(built) == sorted((c, 0) for c in {c for c, _ in built}) and len({c for c, _ in built}) == 6
    assert report.planning and all(not p.physical and p.stage == "plan" for p in report.planning)
    held_by_a = [p for p in report.planning if p.construction[0] == "A"]
    assert len({p.construction for p in held_by_a}) == len(held_by_a)  # one refusal per construction
    lines = [json.loads(line) for line in (tmp_path / "attempts.jsonl").read_text().splitlines()]
    assert [line["physical"] for line in lines].count(False) == len(report.planning)
    assert {line["status"] for line in lines} == {"timeout", "grasp failed", "unreachable"}
    assert len(lines) == len(report.attempts) + len(report.planning)


def _faked(candidate, index, status, stage):
    """A faked attempt of ``candidate`` that ended with ``status`` at ``stage`` (success when OK)."""
    from toolmacgyver.build import Attempt

    return Attempt.of(
        candidate.construction,
        candidate.rank,
        candidate.plan,
        index,
        reason="-",
        status=status,
        stage=stage,
        success=status is Status.OK,
    )


def test_a_joint_made_and_failed_ends_its_construction_and_its_magnets_are_tried_first_later(
    parked_hammer, tmp_path, monkeypatch
):
    """Unknown attachments: B+C's magnets engage at its third place and the tool breaks; B+C's other places are
    not tried (they would need other magnets), and the next construction with B starts at B's found magnet."""
    import toolmacgyver.build.loop as loop

    tried = []

    def fake_attempt(env, spec, candidate, *, index, **_):
        construction, place = candidate.construction, candidate.place
        tried.append((construction.parts, place))
        held = place[0].held
        if construction.parts == ("B", "C") and len([t for t in tried if t[0] == ("B", "C")]) == 3:
            status, stage = Status.BROKE, "strike"  # the magnets engaged; the joint let go on the blow
        elif construction.parts[0] == "B" and any(
            np.linalg.norm(held.point - magnet) < 1e-3 for magnet in tried_b_magnet
        ):
            status, stage = Status.OK, ""
        else:
            status, stage = Status.TIMEOUT, "attach"
        if status is Status.BROKE:
            tried_b_magnet.append(np.asarray(held.point))
        return _faked(candidate, index, status, stage)

    tried_b_magnet: list = []
    monkeypatch.setattr(loop, "run_attempt", fake_attempt)
    monkeypatch.setattr(loop, "plan_attempt", lambda *args, **kwargs: (None, None))
    report = run_build(
        "hammer",
        BuildOptions(attachments="unknown", max_attempts=40, out_dir=tmp_path, see_magnets=False),
        env=parked_hammer,
    )
    constructions = [a.construction for a in report.attempts]
    assert constructions[:3] == [("B", "C")] * 3 and ("B", "C") not in constructions[3:]
    later = next(k for k, c in enumerate(constructions) if k >= 3 and c[0] == "B")
    assert report.attempts[later].success  # the first place of the next B construction is at B's magnet
    assert len(report.attempts) == later + 1


def test_found_magnets_put_the_places_at_them_first_and_keep_the_planner_order_otherwise():
    from toolmacgyver.build.places import FOUND_RADIUS, AttachPoint, JointPlace, prefer_found

    def place(x_held, x_target, axis=(1.0, 0.0, 0.0)):
        return (
            JointPlace(
                AttachPoint("B", np.array([x_held, 0.0, 0.0]), np.array(axis), "held"),
                AttachPoint("D", np.array([x_target, 1.0, 0.0]), np.array([0.0, -1.0, 0.0]), "target"),
            ),
        )

    places = [place(0.0, 0.0), place(0.1, 0.0), place(0.2, 0.3), place(0.1, 0.3)]
    found = {"B": [(np.array([0.1 + 0.5 * FOUND_RADIUS, 0.0, 0.0]), np.array([1.0, 0.0, 0.0]))]}
    assert prefer_found(places, found) == [places[1], places[3], places[0], places[2]]
    assert prefer_found(places, {}) == places
    found["D"] = [(np.array([0.3, 1.0, 0.0]), np.array([0.0, -1.0, 0.0]))]
    assert prefer_found(places, found)[0] is places[3]  # both sides at found magnets
    # the same point on a face square to the found one is another face
    square = [place(0.1, 0.0, axis=(0.0, 0.0, 1.0)), place(0.0, 0.0)]
    assert prefer_found(square, {"B": found["B"]}) == square


def test_a_found_magnet_is_offered_with_every_face_of_the_other_part(monkeypatch):
    """Unknown attachments: the handle's magnet found in an earlier construction is tried with each face of
    the new head (4 sides and the top of its box) before the planner's other places, once each."""
    import types

    import toolmacgyver.build.places as places_module
    from toolmacgyver.build.places import AttachPoint, JointPlace, places_to_try

    rng = np.random.default_rng(0)
    handle = rng.uniform([-0.1, -0.01, 0.0], [0.1, 0.01, 0.02], (400, 3))
    head = rng.uniform([0.3, -0.02, 0.0], [0.34, 0.02, 0.05], (400, 3))
    seen = types.SimpleNamespace(clouds={"B": handle, "D": head})
    planned = [
        (
            JointPlace(
                AttachPoint("B", np.array([-0.1, 0.0, 0.01]), np.array([-1.0, 0.0, 0.0]), "held"),
                AttachPoint("D", np.array([0.3, 0.0, 0.025]), np.array([-1.0, 0.0, 0.0]), "target"),
            ),
        )
    ]
    monkeypatch.setattr(places_module, "places", lambda *args: list(planned))
    magnet = (np.array([0.1, 0.0, 0.01]), np.array([1.0, 0.0, 0.0]))  # the handle's other end
    tried = places_to_try(seen, None, "unknown", {"B": [magnet]})
    at_magnet = [p for p in tried if np.allclose(p[0].held.point, magnet[0])]
    assert len(at_magnet) == 5 and tried[:5] == at_magnet  # with every face of D, first
    normals = {tuple(np.round(p[0].target.axis, 1) + 0.0) for p in at_magnet}  # the box follows the cloud
    assert normals == {(1.0, 0.0, 0.0), (-1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, -1.0, 0.0), (0.0, 0.0, 1.0)}
    assert tried[5:] == planned  # then the planner's own
    assert places_to_try(seen, None, "unknown", {}) == planned
    assert places_to_try(seen, None, "known", {"B": [magnet]}) == planned


def _three_parts():
    """A known-attachment construction B+C+D of a three-component tool: joints (0, 1) and (1, 2)."""
    from toolmacgyver.planner import AttachmentPlan, Construction, JointFit

    joints = tuple(
        JointFit(jk, np.zeros(3), (np.zeros(3), np.zeros(3)), magnets)
        for jk, magnets in [((0, 1), (0, 0)), ((1, 2), (1, 0))]
    )
    plan = AttachmentPlan((np.eye(4),) * 3, (0.0,) * 3, joints)
    return Construction(
        ("B", "C", "D"), (1, 2, 3), 0.0, 0.0, 0.0, 0.0, 1.0, (0, 0, 1, 0), make_plans=lambda: (plan,)
    )


def test_a_place_has_a_joint_place_per_joint_and_more_than_one_is_not_supported():
    from toolmacgyver.build.attempt import check_buildable
    from toolmacgyver.build.places import places
    from toolmacgyver.errors import NotSupportedError

    ((first, second),) = places(None, _three_parts(), "known")
    assert (first.held.part, first.held.point, first.target.part, first.target.point) == ("B", 0, "C", 0)
    assert (second.held.part, second.held.point, second.target.part, second.target.point) == ("C", 1, "D", 0)
    check_buildable((first,))
    with pytest.raises(NotSupportedError, match=r"B\+C\+D has 2 joints"):
        check_buildable((first, second))


def test_a_construction_of_three_parts_is_refused_before_the_arm_moves(parked_hammer, tmp_path, monkeypatch):
    """m > 2: no primitive yet brings the assembly in the hand to a third part; the build says so before the
    first plan resets the scene, and logs no attempt."""
    import toolmacgyver.build.attempt as attempt
    import toolmacgyver.build.loop as loop
    from toolmacgyver.errors import NotSupportedError

    resets = []
    monkeypatch.setattr(loop, "rank_seen", lambda *args, **kwargs: [_three_parts()])
    monkeypatch.setattr(attempt, "reset_scene", lambda *args: resets.append(args))
    with pytest.raises(NotSupportedError, match="no primitive"):
        run_build("hammer", BuildOptions(out_dir=tmp_path), env=parked_hammer)
    assert resets == [] and (tmp_path / "attempts.jsonl").read_text() == ""


#: [s] The stage lines' sums against the loop's timings, which are rounded to the millisecond.
STAGE_SUM_TOL = 0.002


@pytest.mark.slow
def test_a_bounded_build_really_builds_and_logs_each_attempt(tmp_path):
    attempts_seen, stages = [], []
    report = run_build(
        "hammer",
        BuildOptions(max_attempts=1, out_dir=tmp_path),
        on_attempt=attempts_seen.append,
        on_stage=lambda name, seconds, outcome: stages.append((name, seconds, outcome)),
    )
    assert len(report.attempts) == 1 == len(attempts_seen)
    # a line per stage as it ends, in order, with its wall time
    assert [name for name, _, _ in stages][:7] == [
        "setup",
        "render",
        "segment",
        "fit",
        "rank",
        "attempt 1: pick",
        "attempt 1: attach",
    ]
    # the stage lines of perceiving and ranking add up to those stages' timings
    seconds = dict((name, s) for name, s, _ in stages[:5])
    assert abs(seconds["render"] + seconds["segment"] - report.seconds["perceive"]) < STAGE_SUM_TOL
    assert abs(seconds["fit"] + seconds["rank"] - report.seconds["rank"]) < STAGE_SUM_TOL
    assert all(seconds >= 0 for _, seconds, _ in stages)
    first = report.attempts[0]
    assert report.success or stages[-1][0] == f"attempt 1: {first.stage}"
    assert first.reason == ("ok" if report.success else f"{first.stage}: {stages[-1][2]}")
    lines = (tmp_path / "attempts.jsonl").read_text().splitlines()
    assert len(lines) == 1
    record = json.loads(lines[0])
    assert record["construction"] == list(report.ranking[0].parts)
    assert record["stages"] and record["stages"][0]["stage"] == "pick"  # the arm starts with the grasp part
    assert isinstance(record["success"], bool) and record["reason"]
    assert record["status"] == first.status.value and all("status" in s for s in record["stages"])
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["attempts"][0]["construction"] == record["construction"]
    assert summary["configurations"] == report.ranking.n_configurations


#: How long [s] a terminated build may take to save what it finished and exit.
STOP_WAIT = 60
#: How long [s] the first attempt of the hammer may take to finish, setup included (~30 s on a quiet machine).
FIRST_ATTEMPT_WAIT = 600


@pytest.mark.slow
def test_a_build_stopped_by_sigterm_keeps_its_finished_attempts(tmp_path):
    """``kill`` during the second attempt: a one-line message, exit 143, and the attempt log, the summary and the
    recording all hold the finished first attempt."""
    import signal
    import time

    from toolmacgyver.viz import read_recording, summary_lines

    build = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "toolmacgyver",
            "build",
            "hammer",
            "--max-attempts",
            "3",
            "--out",
            str(tmp_path),
        ],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
    )
    log, deadline = tmp_path / "attempts.jsonl", time.monotonic() + FIRST_ATTEMPT_WAIT
    physical: list[dict] = []
    while not physical and time.monotonic() < deadline and build.poll() is None:
        lines = log.read_text().splitlines() if log.exists() else []
        physical = [json.loads(line) for line in lines if json.loads(line)["physical"]]
        time.sleep(0.2)
    assert physical, "the first attempt never finished"
    assert not physical[0]["success"]  # B+C breaks at seed 0, so the build goes on to a second attempt
    build.send_signal(signal.SIGTERM)
    _, err = build.communicate(timeout=STOP_WAIT)
    assert build.returncode == 128 + signal.SIGTERM, err  # what the build said, if it ended otherwise
    assert (
        err.strip().splitlines()[-1] == "toolmacgyver build: stopped by SIGTERM; what had finished is saved"
    )
    assert "Traceback" not in err
    logged = [json.loads(line) for line in log.read_text().splitlines() if json.loads(line)["physical"]]
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["interrupted"] is True
    assert [a["construction"] for a in summary["attempts"]] == [a["construction"] for a in logged]
    assert len(logged) >= 1
    recorded = "\n".join(summary_lines(read_recording(tmp_path / "recording.rrd")))
    assert "no attempts recorded" not in recorded and "attempt 1" in recorded, recorded


#: Two more placements of each paper tool beside seed 0's, both robots (builds of a minute: `make test-long`).
MORE_PLACEMENTS = [
    pytest.param(robot, seed, marks=pytest.mark.long) for seed in (1, 2) for robot in ("Panda", "Sawyer")
]


def _hammer_cases():
    """The hammer's placements; at seed 2 the Panda's B+D breaks too (18.7 N on its 10 N magnets when built
    after B+C, 9.8 N when built first): its joint is a weld, not yet one that D's hook relieves (issue 15)."""
    known_break = pytest.mark.xfail(
        strict=True, reason="B+D breaks at this placement (18.7 N, 1.87x): the weld is not yet compliant"
    )
    cases = []
    for case in MORE_PLACEMENTS:
        robot, seed = case.values
        marks = [*case.marks, known_break] if (robot, seed) == ("Panda", 2) else case.marks
        cases.append(pytest.param(robot, seed, marks=marks))
    return [("Panda", 0), ("Sawyer", 0), *cases]


@pytest.mark.slow
@pytest.mark.parametrize(("robot", "seed"), _hammer_cases())
def test_the_hammer_reproduces_the_paper(tmp_path, robot, seed):
    """Paper, section VI, known attachments: B+C ranks first and breaks on the blow; B+D, ranked second,
    drives the nail. Every attempt is really built and tested; nothing in the scene says which will fail."""
    report = run_build("hammer", BuildOptions(robot=robot, seed=seed, out_dir=tmp_path))
    tried = [(a.construction, a.success) for a in report.attempts]
    assert tried == [(("B", "C"), False), (("B", "D"), True)], [
        (a.construction, a.reason) for a in report.attempts
    ]
    first = report.attempts[0]
    assert (first.stage, first.status) == ("strike", Status.BROKE), first.reason
    broke = [e for e in report.attempts[0].events if e["source"] == "magnet" and e["kind"] == "broke"]
    assert broke and broke[0]["load"] > 10.0  # above the magnets' 10 N rating
    assert not any(e["kind"] == "broke" for e in report.attempts[1].events if e["source"] == "magnet")


# A third robot's build of a minute: in `make test-long`, so that `make test` stays under 15 minutes.
@pytest.mark.slow
@pytest.mark.long
def test_the_ur5e_builds_a_hammer_that_drives_the_nail(tmp_path):
    """The UR5e's Robotiq 85 closes on the parts (its linkage pinned, its geometry measured as it moves): with
    known attachments at seed 0 every pick takes, and the build ends in a hammer whose blow drives the nail
    the scenario's success depth."""
    report = run_build("hammer", BuildOptions(robot="UR5e", seed=0, out_dir=tmp_path))
    assert report.success and report.attempts[-1].success, [
        (a.construction, a.reason) for a in report.attempts
    ]
    assert not any(a.status is Status.GRASP_FAILED for a in report.attempts)
    last = json.loads((tmp_path / "attempts.jsonl").read_text().splitlines()[-1])
    (struck,) = [s for s in last["stages"] if s["stage"] == "strike"]
    assert struck["details"]["nail_depth"] >= load_scenario("hammer").fixture.success_depth


@pytest.mark.slow
@pytest.mark.parametrize(("robot", "seed"), [("Panda", 0), ("Sawyer", 0), *MORE_PLACEMENTS])
def test_the_spatula_reproduces_the_paper(tmp_path, robot, seed):
    """Paper, section VI: B+D is tried first (both of D's magnets) and its like poles refuse; C+D works."""
    report = run_build("spatula", BuildOptions(robot=robot, seed=seed, out_dir=tmp_path))
    constructions = [a.construction for a in report.attempts]
    assert constructions[0] == ("B", "D") and constructions[-1] == ("C", "D"), constructions
    assert report.success and report.constructions_tried == 2
    first = [a for a in report.attempts if a.construction == ("B", "D")]
    assert any(a.status is Status.REFUSED for a in first), [a.reason for a in first]


@pytest.mark.slow
@pytest.mark.parametrize(("robot", "seed"), [("Panda", 0), ("Sawyer", 0), *MORE_PLACEMENTS])
def test_the_spoon_reproduces_the_paper(tmp_path, robot, seed):
    """Paper, section VI: C, the closer-shaped scoop, has no magnets and is ruled out (e_att = inf); B+D,
    ranked first, carries beans out of the bowl at the first attempt."""
    report = run_build("spoon", BuildOptions(robot=robot, seed=seed, out_dir=tmp_path))
    assert [(a.construction, a.success) for a in report.attempts] == [(("B", "D"), True)], [
        (a.construction, a.reason) for a in report.attempts
    ]
    assert all(np.isinf(c.e_att) for c in report.ranking if "C" in c.parts)
    record = json.loads((tmp_path / "attempts.jsonl").read_text().splitlines()[0])
    (scooped,) = [s for s in record["stages"] if s["stage"] == "scoop"]
    assert scooped["details"]["beans_carried"] >= load_scenario("spoon").fixture.success_beans


@pytest.mark.slow
@pytest.mark.long
# Blind, as in the paper: the spoon takes 31 attempts at seed 0 (224 s, a quarter of `make test`): it is measured
# by `python benchmarks/build.py --scenarios spoon --attachments unknown` and the sweep, not here. The spatula
# (11 attempts) and the hammer (96 s) are run by `make test-long`.
@pytest.mark.parametrize(("scenario", "robot"), [("spatula", "Panda"), ("hammer", "Sawyer")])
def test_unknown_attachments_find_a_working_tool_within_four_constructions(tmp_path, scenario, robot):
    """Paper, section V.B / VI: without the magnets' places the robot tries the candidate points P of each
    construction in turn; a working tool turns up within the first 4 constructions."""
    options = BuildOptions(robot=robot, attachments="unknown", seed=0, out_dir=tmp_path, see_magnets=False)
    report = run_build(scenario, options)
    assert report.success and report.constructions_tried <= 4
    assert len(report.attempts) > report.constructions_tried  # several places per construction
    lines = (tmp_path / "attempts.jsonl").read_text().splitlines()
    assert len(lines) == len(report.attempts) + len(report.planning)  # planned-out places are logged too
    assert sum(not json.loads(line)["physical"] for line in lines) == len(report.planning)
    assert all("held_point" in json.loads(line)["attachment"] for line in lines)
    assert json.loads((tmp_path / "summary.json").read_text())["seen_magnets"] is None  # it did not look


#: Unknown attachments, the magnets seen: the paper's sequence with known ones, at seed 0 (measured).
SEEN_SEQUENCES = {
    ("hammer", "Panda"): [(("B", "C"), "broke"), (("B", "D"), "ok")],
    ("spoon", "Panda"): [(("B", "D"), "ok")],
    ("spatula", "Sawyer"): [(("B", "D"), "refused"), (("B", "D"), "refused"), (("C", "D"), "ok")],
}


@pytest.mark.slow
@pytest.mark.parametrize(
    ("scenario", "robot"),
    # the spoon's (one attempt, 30 s) in `make test-long`, so that `make test` stays under 15 minutes
    [pytest.param(*key, marks=pytest.mark.long) if key[0] == "spoon" else key for key in SEEN_SEQUENCES],
)
def test_unknown_attachments_with_the_magnets_seen_build_as_if_told_where_they_are(tmp_path, scenario, robot):
    """Looking at the parts from around the table first, the robot tries the seen magnets' places: the
    paper's sequence of known attachments (the hammer's B + C breaks, then B + D; the spoon's B + D; the
    spatula's B + D refused at both of D's magnets, then C + D), not 4 to 31 blind attempts."""
    report = run_build(scenario, BuildOptions(robot=robot, attachments="unknown", seed=0, out_dir=tmp_path))
    assert [(a.construction, a.status.value) for a in report.attempts] == SEEN_SEQUENCES[(scenario, robot)]
    summary = json.loads((tmp_path / "summary.json").read_text())
    seen = summary["seen_magnets"]
    assert all(seen[part] for construction, _ in SEEN_SEQUENCES[(scenario, robot)] for part in construction)
    assert summary["seconds"]["inspect"] > 0


def test_with_magnets_seen_the_constructions_showing_them_go_first_and_each_seen_pair_is_tried(
    parked_hammer, tmp_path, monkeypatch
):
    """Unknown attachments, magnets seen (faked here: B's, C's and D's where they are, plus a second on D's far
    face; none on A): constructions whose parts all show one come first, each tries only its pairs of seen
    magnets, and a pair that joined and failed its test does not end its construction, since the other pair
    is another joint."""
    import toolmacgyver.build.loop as loop
    from toolmacgyver.segmentation.magnets import SeenMagnet

    env = parked_hammer
    model, data = env.mj_model, env.mj_data

    def at_site(part, k=0, shift=(0.0, 0.0, 0.0), flip=False):
        site = model.site(env.parts[part].magnet_sites[k]).id
        axis = data.site_xmat[site].reshape(3, 3)[:, 2].copy()
        return SeenMagnet(part, data.site_xpos[site] + np.asarray(shift), -axis if flip else axis, 500, 3)

    d_axis = data.site_xmat[model.site(env.parts["D"].magnet_sites[0]).id].reshape(3, 3)[:, 2]
    seen = {
        "A": [],
        "B": [at_site("B")],
        "C": [at_site("C")],
        "D": [at_site("D"), at_site("D", shift=-0.04 * d_axis, flip=True)],  # the far face, facing away
    }
    monkeypatch.setattr(loop, "look_for_magnets", lambda env, perceived: seen)
    tried = []

    def fake_attempt(env, spec, candidate, *, index, **_):
        construction, joint = candidate.construction, candidate.place[0]
        tried.append((construction.parts, joint.target.point.copy()))
        later_b_and_d = construction.parts == ("B", "D") and [t[0] for t in tried].count(("B", "D")) > 1
        # every joint made breaks on the blow but the second pair of B + D tried, which works
        status, stage = (Status.OK, "") if later_b_and_d else (Status.BROKE, "strike")
        return _faked(candidate, index, status, stage)

    monkeypatch.setattr(loop, "run_attempt", fake_attempt)
    monkeypatch.setattr(loop, "plan_attempt", lambda *args, **kwargs: (None, None))
    report = run_build(
        "hammer", BuildOptions(attachments="unknown", max_attempts=40, out_dir=tmp_path), env=env
    )
    assert report.success and report.attempts[-1].construction == ("B", "D")
    constructions = [parts for parts, _ in tried]
    assert all("A" not in parts for parts in constructions)  # those showing magnets all came first
    b_and_d = [point for parts, point in tried if parts == ("B", "D")]
    assert len(b_and_d) == 2 and not np.allclose(b_and_d[0], b_and_d[1])  # both of D's seen magnets
    # the pair B's magnet meets without turning B round (D's own, facing B) before the far one
    assert np.allclose(b_and_d[0], seen["D"][0].point, atol=0.005)
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert sorted(summary["seen_magnets"]) == ["A", "B", "C", "D"] and summary["seen_magnets"]["A"] == []
