"""The build-and-test loop: options, perception, attachments, the attempt log, the CLI."""

import json
import subprocess
import sys

import mujoco
import numpy as np
import pytest

from toolmacgyver.build import (
    RADIAL_STEP_DEG,
    BuildOptions,
    _all_faces,
    _faces_near,
    _upright_box,
    reference_components,
    run_build,
)
from toolmacgyver.control import Status
from toolmacgyver.errors import InputError
from toolmacgyver.scenario import load_scenario

#: A perceived cluster's centroid lies this close [m] (in the table plane) to its part's body.
CENTROID_TOL = 0.03
#: An upright box fitted to a dense cloud of a box matches its extents, faces and normals this closely.
BOX_TOL = 2e-3
#: A round part's side bearings [deg]: the footprint's sampled hull moves its centre a little.
RADIAL_TOL_DEG = 3.0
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


def test_unknown_places_are_face_centres_of_the_upright_box_around_the_cloud():
    """P is offered at the centre of the face it lies on, and at the neighbouring face near an edge; the
    box follows a turned footprint; the bottom (on the table) is never offered."""
    rng = np.random.default_rng(3)
    turn = np.radians(25.0)
    axes = np.array([[np.cos(turn), -np.sin(turn), 0.0], [np.sin(turn), np.cos(turn), 0.0], [0.0, 0.0, 1.0]])
    half, centre = np.array([0.05, 0.02, 0.01]), np.array([0.1, -0.2, 0.81])
    cloud = centre + (rng.uniform(-1, 1, (4000, 3)) * half) @ axes.T
    box = _upright_box(cloud)
    assert np.allclose(np.sort(box.half), np.sort(half), atol=BOX_TOL)
    on_face = centre + axes @ [0.01, 0.019, 0.0]  # well inside the +v face
    ((_, face_centre, normal),) = _faces_near(box, on_face)
    assert abs(normal @ axes[:, 1]) > 1 - BOX_TOL and normal @ axes[:, 1] > 0
    np.testing.assert_allclose(face_centre, centre + axes @ [0.0, 0.02, 0.0], atol=BOX_TOL)
    near_edge = centre + axes @ [-0.049, 0.0, 0.0095]  # by the -u end and the top
    assert [round(float(n[2])) for _, _, n in _faces_near(box, near_edge)] == [0, 1]
    below = centre + axes @ [0.0, 0.0, -0.0099]  # on the bottom: offered at the nearest side instead
    assert all(n[2] > -0.5 for _, _, n in _faces_near(box, below))


def test_a_round_part_is_offered_all_round_its_rim_from_the_first_p():
    """A dish's footprint has no faces: its sides are offered every RADIAL_STEP_DEG from P's bearing, on the
    rim's circle, facing out; a magnet anywhere on the rim lies within half a step of one of them. A box
    (a square fills 0.64 of its disc) keeps its faces."""
    rng = np.random.default_rng(4)
    radius, centre = 0.03, np.array([0.1, 0.0, 0.81])
    angle = rng.uniform(0, 2 * np.pi, 4000)
    r = radius * np.sqrt(rng.uniform(0, 1, 4000))
    cloud = centre + np.column_stack([r * np.cos(angle), r * np.sin(angle), rng.uniform(-0.01, 0.01, 4000)])
    p_bearing = np.radians(200.0)
    p = centre + radius * np.array([np.cos(p_bearing), np.sin(p_bearing), 0.0])
    box = _upright_box(cloud, toward=p)
    assert box.round
    sides = [face for face in _all_faces(box) if abs(face[2][2]) < 0.5]
    assert len(sides) == round(360 / RADIAL_STEP_DEG) and len(_all_faces(box)) == len(sides) + 1
    bearings = [np.degrees(np.arctan2(n[1], n[0])) % 360 for _, _, n in sides]
    assert abs(bearings[0] - 200.0) < RADIAL_TOL_DEG
    for _, point, normal in sides:
        assert abs(np.hypot(*(point - centre)[:2]) - radius) < BOX_TOL
        np.testing.assert_allclose(
            normal[:2] / np.linalg.norm(normal[:2]), (point - centre)[:2] / radius, atol=0.05
        )
    for magnet_bearing in rng.uniform(0, 360, 20):
        gaps = [abs((b - magnet_bearing + 180) % 360 - 180) for b in bearings]
        assert min(gaps) <= RADIAL_STEP_DEG / 2 + RADIAL_TOL_DEG
    ((_, _, normal),) = _faces_near(box, p)  # P on the rim: its own bearing's side
    assert abs(np.degrees(np.arctan2(normal[1], normal[0])) % 360 - 200.0) < RADIAL_TOL_DEG
    square = centre + rng.uniform(-1, 1, (4000, 3)) * [0.03, 0.03, 0.01]
    assert not _upright_box(square).round


def test_reference_components_put_the_grasp_part_first():
    spec = load_scenario("hammer")
    components = reference_components(spec, rng=np.random.default_rng(0))
    assert len(components) == 2
    extents = [np.ptp(c, axis=0).max() for c in components]
    assert extents[0] > extents[1]  # the handle is the long one


@pytest.fixture(scope="module")
def parked_hammer():
    from toolmacgyver.build import _park, _reset_scene, make_build_env
    from toolmacgyver.control import Arm

    spec = load_scenario("hammer")
    env = make_build_env(spec, BuildOptions())
    _reset_scene(env, 0)
    _park(env, Arm(env))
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
    from toolmacgyver.build import _AttachPoint, _reset_scene

    env = parked_hammer
    model, data = env.sim.model._model, env.sim.data._data
    target = _AttachPoint("D", 0, None, "target")
    site = model.site(env.parts["D"].magnet_sites[0]).id
    initial = data.site_xpos[site].copy()
    adr = env._free_qpos(env.parts["D"])
    data.qpos[adr : adr + 3] += [0.0, 0.1, 0.2]  # the last attempt left D up in the air
    mujoco.mj_forward(model, data)
    assert np.linalg.norm(target.in_world(env).point - initial) > 0.1
    _reset_scene(env, 0)
    placed = target.in_world(env)
    np.testing.assert_allclose(placed.point, initial, atol=RESET_TOL)  # the parked scene had settled a little
    assert placed.axis @ data.site_xmat[site].reshape(3, 3)[:, 2] == pytest.approx(1.0)


def test_a_handle_that_cannot_be_picked_up_costs_one_attempt_not_one_per_place(
    parked_hammer, tmp_path, monkeypatch
):
    """Unknown attachments: every place of a construction starts with the same pick, so a failed pick ends
    the construction; a failed attach tries the next place."""
    import toolmacgyver.build as build

    def fake_attempt(env, spec, options, construction, held, target, rank, plan_index, index, **_):
        handle = construction.parts[0]
        status, stage = (Status.GRASP_FAILED, "pick") if handle == "B" else (Status.TIMEOUT, "attach")
        return build.Attempt(
            index,
            tuple(construction.parts),
            rank,
            plan_index,
            0.0,
            {},
            False,
            "-",
            status=status,
            stage=stage,
        )

    monkeypatch.setattr(build, "_attempt", fake_attempt)
    monkeypatch.setattr(build, "_plan_attempt", lambda *args: (None, None))  # every place is buildable
    report = run_build(
        "hammer",
        BuildOptions(attachments="unknown", max_attempts=40, out_dir=tmp_path),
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
    import toolmacgyver.build as build

    built = []

    def fake_plan(env, options, construction, held, target, rank, plan_index, index):
        handle = construction.parts[0]
        if handle in "BC" and plan_index == 0:
            return None, None  # the first place of B's and C's constructions is within reach
        status = Status.GRASP_FAILED if handle == "A" else Status.UNREACHABLE
        return None, build.Attempt(
            index,
            tuple(construction.parts),
            rank,
            plan_index,
            0.0,
            {},
            False,
            status.message("-"),
            status=status,
            stage="plan",
            physical=False,
        )

    def fake_attempt(env, spec, options, construction, held, target, rank, plan_index, index, **_):
        built.append((tuple(construction.parts), plan_index))
        return build.Attempt(
            index,
            tuple(construction.parts),
            rank,
            plan_index,
            0.0,
            {},
            False,
            "attach: timeout: no engagement",
            status=Status.TIMEOUT,
            stage="attach",
        )

    monkeypatch.setattr(build, "_plan_attempt", fake_plan)
    monkeypatch.setattr(build, "_attempt", fake_attempt)
    report = run_build(
        "hammer", BuildOptions(attachments="unknown", max_attempts=8, out_dir=tmp_path), env=parked_hammer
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
    assert [name for name, _, _ in stages][:5] == [
        "setup",
        "perceive",
        "rank",
        "attempt 1: pick",
        "attempt 1: attach",
    ]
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
    assert build.returncode == 128 + signal.SIGTERM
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


@pytest.mark.slow
@pytest.mark.parametrize("robot", ["Panda", "Sawyer"])
def test_the_hammer_reproduces_the_paper(tmp_path, robot):
    """Paper, section VI, known attachments: B+C ranks first and breaks on the blow; B+D, ranked second,
    drives the nail. Every attempt is really built and tested; nothing in the scene says which will fail."""
    report = run_build("hammer", BuildOptions(robot=robot, seed=0, out_dir=tmp_path))
    tried = [(a.construction, a.success) for a in report.attempts]
    assert tried == [(("B", "C"), False), (("B", "D"), True)], [
        (a.construction, a.reason) for a in report.attempts
    ]
    first = report.attempts[0]
    assert (first.stage, first.status) == ("strike", Status.BROKE), first.reason
    broke = [e for e in report.attempts[0].events if e["source"] == "magnet" and e["kind"] == "broke"]
    assert broke and broke[0]["load"] > 10.0  # above the magnets' 10 N rating
    assert not any(e["kind"] == "broke" for e in report.attempts[1].events if e["source"] == "magnet")


@pytest.mark.slow
@pytest.mark.parametrize("robot", ["Panda", "Sawyer"])
def test_the_spatula_reproduces_the_paper(tmp_path, robot):
    """Paper, section VI: B+D is tried first (both of D's magnets) and its like poles refuse; C+D works."""
    report = run_build("spatula", BuildOptions(robot=robot, seed=0, out_dir=tmp_path))
    constructions = [a.construction for a in report.attempts]
    assert constructions[0] == ("B", "D") and constructions[-1] == ("C", "D"), constructions
    assert report.success and report.constructions_tried == 2
    first = [a for a in report.attempts if a.construction == ("B", "D")]
    assert any(a.status is Status.REFUSED for a in first), [a.reason for a in first]


@pytest.mark.slow
@pytest.mark.parametrize("robot", ["Panda", "Sawyer"])
def test_the_spoon_reproduces_the_paper(tmp_path, robot):
    """Paper, section VI: C, the closer-shaped scoop, has no magnets and is ruled out (e_att = inf); B+D,
    ranked first, carries beans out of the bowl at the first attempt."""
    report = run_build("spoon", BuildOptions(robot=robot, seed=0, out_dir=tmp_path))
    assert [(a.construction, a.success) for a in report.attempts] == [(("B", "D"), True)], [
        (a.construction, a.reason) for a in report.attempts
    ]
    assert all(np.isinf(c.e_att) for c in report.ranking if "C" in c.parts)
    record = json.loads((tmp_path / "attempts.jsonl").read_text().splitlines()[0])
    (scooped,) = [s for s in record["stages"] if s["stage"] == "scoop"]
    assert scooped["details"]["beans_carried"] >= load_scenario("spoon").fixture.success_beans


@pytest.mark.slow
@pytest.mark.parametrize(
    ("scenario", "robot"), [("spatula", "Panda"), ("hammer", "Sawyer"), ("spoon", "Panda")]
)
def test_unknown_attachments_find_a_working_tool_within_four_constructions(tmp_path, scenario, robot):
    """Paper, section V.B / VI: without the magnets' places the robot tries the candidate points P of each
    construction in turn; a working tool turns up within the first 4 constructions."""
    report = run_build(scenario, BuildOptions(robot=robot, attachments="unknown", seed=0, out_dir=tmp_path))
    assert report.success and report.constructions_tried <= 4
    assert len(report.attempts) > report.constructions_tried  # several places per construction
    lines = (tmp_path / "attempts.jsonl").read_text().splitlines()
    assert len(lines) == len(report.attempts) + len(report.planning)  # planned-out places are logged too
    assert sum(not json.loads(line)["physical"] for line in lines) == len(report.planning)
    assert all("held_point" in json.loads(line)["attachment"] for line in lines)
