"""The build-and-test loop: options, perception, attachments, the attempt log, the CLI."""

import json
import subprocess
import sys

import numpy as np
import pytest

from toolmacgyver.build import BuildOptions, _outward_normal, reference_components, run_build
from toolmacgyver.errors import InputError
from toolmacgyver.scenario import load_scenario

#: A perceived cluster's centroid lies this close [m] (in the table plane) to its part's body.
CENTROID_TOL = 0.03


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


def test_outward_normal_points_away_from_the_part():
    rng = np.random.default_rng(2)
    # the top face (z = 0.02) and the +x face (x = 0.1) of a box
    top = np.column_stack([rng.uniform(-0.1, 0.1, 400), rng.uniform(-0.02, 0.02, 400), np.full(400, 0.02)])
    side = np.column_stack([np.full(200, 0.1), rng.uniform(-0.02, 0.02, 200), rng.uniform(-0.02, 0.02, 200)])
    cloud = np.vstack([top, side])
    assert _outward_normal(cloud, np.array([0.0, 0.0, 0.02])) @ [0, 0, 1] > 0.99
    assert _outward_normal(cloud, np.array([0.1, 0.0, 0.0])) @ [1, 0, 0] > 0.99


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


@pytest.mark.slow
def test_a_bounded_build_really_builds_and_logs_each_attempt(tmp_path):
    attempts_seen = []
    report = run_build(
        "hammer", BuildOptions(max_attempts=1, out_dir=tmp_path), on_attempt=attempts_seen.append
    )
    assert len(report.attempts) == 1 == len(attempts_seen)
    lines = (tmp_path / "attempts.jsonl").read_text().splitlines()
    assert len(lines) == 1
    record = json.loads(lines[0])
    assert record["construction"] == list(report.ranking[0].parts)
    assert record["stages"] and record["stages"][0]["stage"] == "pick"  # the arm starts with the grasp part
    assert isinstance(record["success"], bool) and record["reason"]
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["attempts"][0]["construction"] == record["construction"]
    assert summary["configurations"] == report.ranking.n_configurations


@pytest.mark.slow
def test_the_hammer_reproduces_the_paper_with_the_panda(tmp_path):
    """Paper, section VI, known attachments: B+C ranks first and breaks on the blow; B+D, ranked second,
    drives the nail. Every attempt is really built and tested; nothing in the scene says which will fail."""
    report = run_build("hammer", BuildOptions(robot="Panda", seed=0, out_dir=tmp_path))
    tried = [(a.construction, a.success) for a in report.attempts]
    assert tried == [(("B", "C"), False), (("B", "D"), True)], [
        (a.construction, a.reason) for a in report.attempts
    ]
    assert report.attempts[0].reason.startswith("strike: broke"), report.attempts[0].reason
    broke = [e for e in report.attempts[0].events if e["source"] == "magnet" and e["kind"] == "broke"]
    assert broke and broke[0]["load"] > 10.0  # above the magnets' 10 N rating
    assert not any(e["kind"] == "broke" for e in report.attempts[1].events if e["source"] == "magnet")
