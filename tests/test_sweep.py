"""Sweeps: case parsing, outcome reading and rates (fast), and real builds on the local pool and on Ray
(slow): the same outcome per case on both, and a killed worker costs only its own build."""

from __future__ import annotations

import json
import os
import signal
import sys
import threading
import time
from pathlib import Path

import pytest

from toolmacgyver.cli import main
from toolmacgyver.errors import EnvironmentProblem, InputError
from toolmacgyver.sweep import (
    SweepCase,
    expand,
    failure_category,
    outcome_signature,
    paper_outcome,
    parse_choices,
    parse_seeds,
    read_runs,
    run_sweep,
    summarise,
)
from toolmacgyver.sweep.run import BuildTimeout, _time_limit, run_case

#: The slow tests' builds: one attempt each keeps a build near 10 s.
QUICK = dict(scenario="hammer", robot="Panda", attachments="known", max_attempts=1)
#: How long the kill test waits for a worker to start its build [s] (robosuite's import comes first).
START_WAIT = 120.0


# -- cases -------------------------------------------------------------------------------------------------


def test_seeds_parse_ranges_and_lists_sorted_without_repeats():
    assert parse_seeds("0-3") == [0, 1, 2, 3]
    assert parse_seeds("5, 0-2,2,7-7") == [0, 1, 2, 5, 7]


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("-1", "not a seed or a range"),
        ("a-b", "not a seed or a range"),
        ("5-2", "runs backwards"),
        ("", "not a seed"),
        ("0-100000", "more than"),
    ],
)
def test_bad_seeds_are_refused_with_what_is_valid(text, message):
    with pytest.raises(InputError, match=message):
        parse_seeds(text)


def test_choices_are_case_insensitive_and_refuse_unknown_values():
    assert parse_choices("panda,SAWYER,Panda", "--robots", ("Panda", "Sawyer")) == ["Panda", "Sawyer"]
    with pytest.raises(InputError, match="--robots: 'IIWA' is not one of Panda, Sawyer"):
        parse_choices("Panda,IIWA", "--robots", ("Panda", "Sawyer"))


@pytest.mark.parametrize(
    ("field", "value", "message"),
    [
        ("robot", "Kinova3", "robot"),
        ("attachments", "maybe", "attachments"),
        ("seed", -1, "seed"),
        ("seed", 1.5, "seed"),
        ("max_attempts", 0, "max_attempts"),
    ],
)
def test_a_case_refuses_bad_fields(field, value, message):
    with pytest.raises(InputError, match=message):
        SweepCase(**{**QUICK, "seed": 0, field: value})


def test_expand_gives_every_combination_once_with_distinct_keys():
    cases = expand(["hammer", "spoon"], ["Panda", "Sawyer"], ["known", "unknown"], [0, 1, 2])
    assert len(cases) == 2 * 2 * 2 * 3
    assert len({c.key for c in cases}) == len(cases)
    with pytest.raises(InputError, match="at least one scenario"):
        expand([], ["Panda"], ["known"], [0])


# -- reading outcomes --------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("status", "category"),
    [
        ("BROKE", "broke"),
        ("REFUSED", "refused"),
        ("UNREACHABLE", "unreachable"),
        ("MISSED", "missed"),
        ("GRASP_FAILED", "grasp failed"),
        ("TIMEOUT", "timeout"),
        ("BLOCKED", "blocked"),
        (None, "other"),
    ],
)
def test_failure_categories_come_from_the_status_not_the_reason(status, category):
    """The category is the status's value, whatever the reason says (it is text for people)."""
    from types import SimpleNamespace

    from toolmacgyver.control import Status

    attempt = SimpleNamespace(status=None if status is None else Status[status], reason="broke: misleading")
    assert failure_category(attempt) == category


def _attempt(construction, success, category="ok", ratio=None, rank=1):
    loads = {} if ratio is None else {"B0-C0": {"load": 10 * ratio, "rating": 10.0, "ratio": ratio}}
    return {
        "construction": construction,
        "success": success,
        "category": category,
        "peak_loads": loads,
        "rank": rank,
    }


def _run(scenario, attempts, *, attachments="known", seed=0, robot="Panda", status="done", ranking=None):
    record = {
        "key": f"{scenario}/{robot}/{attachments}/seed{seed}",
        "scenario": scenario,
        "robot": robot,
        "attachments": attachments,
        "seed": seed,
        "status": status,
    }
    if status != "done":
        return {**record, "error": "worker process 1 died (signal SIGKILL) during the build"}
    first = next((i + 1 for i, a in enumerate(attempts) if a["success"]), None)
    record.update(
        scenario_name=scenario,
        success=first is not None,
        first_success=first,
        n_attempts=len(attempts),
        constructions_tried=len({a["construction"] for a in attempts}),
        attempts=attempts,
        wall_seconds=10.0,
    )
    if ranking is not None:
        record["ranking"] = [{"construction": name, "e_const": 1.0 + i} for i, name in enumerate(ranking)]
    record["paper_outcome"] = paper_outcome(record)
    return record


def test_the_paper_outcomes_of_section_vi():
    broke, works = _attempt("B+C", False, "broke", 1.4), _attempt("B+D", True, ratio=0.5)
    assert paper_outcome(_run("hammer", [broke, works]))
    assert not paper_outcome(_run("hammer", [works]))  # B+D first: a tool, not the paper's order
    assert not paper_outcome(_run("hammer", [_attempt("B+C", False, "missed"), works]))
    refused, lifts = _attempt("B+D", False, "refused"), _attempt("C+D", True)
    assert paper_outcome(_run("spatula", [refused, lifts]))
    assert paper_outcome(_run("spatula", [refused, refused, lifts]))  # both of D's north-facing magnets
    assert not paper_outcome(_run("spatula", [refused, refused, refused, lifts]))
    assert not paper_outcome(_run("spatula", [_attempt("B+D", False, "unreachable"), refused, lifts]))
    assert paper_outcome(_run("spoon", [_attempt("B+D", True)]))
    assert not paper_outcome(_run("spoon", [_attempt("B+D", False, "missed"), _attempt("B+D", True)]))
    assert not paper_outcome(_run("spoon", [_attempt("C+D", True, rank=3)]))  # ranks 1-2 were planned out
    tied = ["B+D", "B+D", "A+D"]  # B+D with D's two magnets, tied: the build may try its second first
    assert paper_outcome(_run("spoon", [_attempt("B+D", True, rank=2)], ranking=tied))
    assert not paper_outcome(_run("spoon", [_attempt("A+D", True, rank=3)], ranking=tied))
    tries = [_attempt(f"{h}+D", False, "timeout", rank=r) for r, h in enumerate("ABC", 1)]
    assert paper_outcome(_run("spoon", [*tries, _attempt("C+B", True, rank=4)], attachments="unknown"))
    # the 5th construction of the ranking, even if only two were built before it (the rest planned out)
    assert not paper_outcome(
        _run("spoon", [*tries[:2], _attempt("C+B", True, rank=5)], attachments="unknown")
    )
    assert paper_outcome(_run("my_task", [works])) is None  # the paper states nothing for it
    assert paper_outcome(_run("hammer", [], status="error")) is None


def test_summary_counts_rates_failures_margins_and_errors_apart():
    broke, works = _attempt("B+C", False, "broke", 1.4), _attempt("B+D", True, ratio=0.6)
    records = [
        _run("hammer", [broke, works], seed=0),
        _run("hammer", [_attempt("B+C", False, "broke", 1.1), works], seed=1),
        _run("hammer", [works], seed=2),
        _run("hammer", [broke, _attempt("B+D", False, "broke", 1.9)], seed=3),
        _run("hammer", [], seed=4, status="error"),
        _run("spoon", [_attempt("B+D", True, ratio=0.2)], seed=0),
    ]
    hammer, spoon = summarise(records)
    assert (hammer["runs"], hammer["errors"]) == (4, 1)
    assert hammer["success_rate"] == pytest.approx(3 / 4)
    assert hammer["paper_outcome_rate"] == pytest.approx(2 / 4)
    assert hammer["failures"] == {"broke": 4, "error": 1}
    assert hammer["broke_load_ratio_min"] == pytest.approx(1.1)
    assert hammer["held_load_ratio_max"] == pytest.approx(0.6)
    assert hammer["attempts_median"] == 2
    assert (spoon["runs"], spoon["success_rate"], spoon["paper_outcome_rate"]) == (1, 1.0, 1.0)


def test_outcome_signature_ignores_time_and_place_only():
    a = _run("hammer", [_attempt("B+D", True)])
    b = {**a, "wall_seconds": 99.0, "host": "elsewhere", "pid": 7}
    assert outcome_signature(a) == outcome_signature(b)
    assert outcome_signature(a) != outcome_signature({**a, "n_attempts": 2})


# -- the sweep folder --------------------------------------------------------------------------------------


def test_runs_file_keeps_the_latest_record_per_build_and_skips_a_cut_line(tmp_path):
    path = tmp_path / "runs.jsonl"
    first = _run("hammer", [], status="error")
    again = _run("hammer", [_attempt("B+D", True)])
    path.write_text(json.dumps(first) + "\n" + json.dumps(again) + "\n" + '{"key": "hammer/Pa')
    assert read_runs(path) == {again["key"]: again}


def test_a_finished_sweep_is_not_run_again(tmp_path):
    cases = [SweepCase(**QUICK, seed=s) for s in (0, 1)]
    records = [{**_run("hammer", [_attempt("B+D", True)], seed=c.seed), "key": c.key} for c in cases]
    (tmp_path / "runs.jsonl").write_text("".join(json.dumps(r) + "\n" for r in records))
    result = run_sweep(cases, tmp_path, workers=1)
    assert (result.ran, result.skipped) == (0, 2)
    assert json.loads(result.summary_path.read_text())["rows"][0]["success_rate"] == 1.0


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"workers": -1}, "--workers"),
        ({"workers": 0}, "--workers"),
        ({"timeout": 0}, "--timeout"),
        ({"timeout": float("inf")}, "--timeout"),
        ({"timeout": float("nan")}, "--timeout"),
    ],
)
def test_sweep_options_are_checked(tmp_path, kwargs, message):
    with pytest.raises(InputError, match=message):
        run_sweep([SweepCase(**QUICK, seed=0)], tmp_path, **kwargs)


def test_sweep_refuses_no_builds_twice_the_same_build_and_a_file_as_folder(tmp_path):
    case = SweepCase(**QUICK, seed=0)
    with pytest.raises(InputError, match="no builds"):
        run_sweep([], tmp_path)
    with pytest.raises(InputError, match="same build twice"):
        run_sweep([case, case], tmp_path)
    (tmp_path / "file").write_text("")
    with pytest.raises(InputError, match="is a file"):
        run_sweep([case], tmp_path / "file")


def test_a_build_that_raises_is_an_error_record_not_a_crash(tmp_path):
    record = run_case(SweepCase(**{**QUICK, "scenario": str(tmp_path / "gone.toml")}, seed=0), tmp_path)
    assert record["status"] == "error"
    assert "gone.toml" in record["error"]
    assert "traceback" in record


def test_a_build_past_its_time_limit_is_stopped():
    with pytest.raises(BuildTimeout), _time_limit(0.05):
        time.sleep(2.0)


# -- the command -------------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (["--seeds", "3-1"], "runs backwards"),
        (["--robots", "Jaco"], "'Jaco' is not one of"),
        (["--attachments", "sometimes"], "is not one of known, unknown"),
        (["--workers", "0"], "--workers"),
        (["--max-attempts", "0"], "--max-attempts"),
        (["--timeout", "-5"], "--timeout"),
        (["--timeout", "inf"], "--timeout"),
        (["--timeout", "1e300"], "--timeout"),
    ],
)
def test_sweep_command_bad_options_are_one_line(tmp_path, capsys, extra, message):
    assert main(["sweep", "hammer", "--out", str(tmp_path), *extra]) == 2
    err = capsys.readouterr().err.strip()
    assert message in err and len(err.splitlines()) == 1


def test_sweep_command_needs_a_scenario(tmp_path, capsys):
    assert main(["sweep", "--out", str(tmp_path)]) == 2
    assert "name at least one scenario" in capsys.readouterr().err


def test_sweep_command_names_an_unknown_scenario(tmp_path, capsys):
    assert main(["sweep", "anvil", "--out", str(tmp_path)]) == 2
    assert "no scenario 'anvil'" in capsys.readouterr().err


def test_ray_missing_is_one_line_saying_how_to_install(tmp_path, capsys, monkeypatch):
    monkeypatch.setitem(sys.modules, "ray", None)  # as if Ray were not installed
    from toolmacgyver.sweep.ray_backend import import_ray

    with pytest.raises(EnvironmentProblem, match=r"pip install"):
        import_ray()
    assert main(["sweep", "hammer", "--seeds", "0", "--ray", "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err.strip()
    assert "toolmacgyver[ray]" in err and len(err.splitlines()) == 1


def test_sweep_command_prints_the_table_of_a_finished_sweep(tmp_path, capsys):
    case = SweepCase(**{**QUICK, "max_attempts": None}, seed=0)
    record = {
        **_run("hammer", [_attempt("B+C", False, "broke", 1.3), _attempt("B+D", True)]),
        "key": case.key,
    }
    (tmp_path / "runs.jsonl").write_text(json.dumps(record) + "\n")
    assert main(["sweep", "hammer", "--seeds", "0", "--out", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert "| hammer | Panda | known | 1 | 100% | 100% (B+C broke, then B+D: 2 attempts)" in out


def test_ray_before_the_scenarios_does_not_swallow_one(tmp_path, capsys):
    case = SweepCase(**{**QUICK, "max_attempts": None}, seed=0)
    record = {**_run("hammer", [_attempt("B+D", True)]), "key": case.key}
    (tmp_path / "runs.jsonl").write_text(json.dumps(record) + "\n")
    assert main(["sweep", "--ray", "hammer", "--seeds", "0", "--out", str(tmp_path)]) == 0  # nothing to run
    assert "| hammer | Panda | known | 1 |" in capsys.readouterr().out


def test_one_scenario_one_key_and_distinct_folders():
    from toolmacgyver.scenario import scenario_path
    from toolmacgyver.sweep.cases import scenario_key

    assert scenario_key("hammer") == scenario_key(str(scenario_path("hammer"))) == "hammer"
    a, b = (SweepCase(**{**QUICK, "scenario": name}, seed=0) for name in ("/x/a b.toml", "/x/a_b.toml"))
    assert a.folder_name != b.folder_name


class _Replay:
    """A backend that answers each case from a list of records (to test the sweep folder alone)."""

    def __init__(self, records):
        self.records = records

    def run(self, cases, on_record):
        for case in cases:
            on_record(next(r for r in self.records if r["key"] == case.key))


def test_a_record_after_a_cut_line_starts_on_its_own_line(tmp_path, monkeypatch):
    import toolmacgyver.sweep.local as local

    cases = [SweepCase(**QUICK, seed=s) for s in (0, 1)]
    done = [{**_run("hammer", [_attempt("B+D", True)], seed=c.seed), "key": c.key} for c in cases]
    (tmp_path / "runs.jsonl").write_text(json.dumps(done[0]) + "\n" + '{"key": "hammer/Pa')
    monkeypatch.setattr(local, "LocalPool", lambda *args, **kwargs: _Replay(done))
    result = run_sweep(cases, tmp_path, workers=1)
    assert (result.ran, result.skipped) == (1, 1)
    assert set(read_runs(tmp_path / "runs.jsonl")) == {c.key for c in cases}


def _fake_worker(body: str) -> list[str]:
    """A worker command that answers each job with ``body`` (Python; ``job`` is the parsed job)."""
    script = f"import json, os, sys\nfor line in sys.stdin:\n    job = json.loads(line)\n    {body}\n"
    return [sys.executable, "-c", script]


@pytest.mark.parametrize(
    ("body", "message"),
    [
        ('sys.stdout.write(\'{"key": "cut\'); sys.stdout.flush(); os._exit(9)', "died (exit status 9)"),
        ("print('not a record', flush=True)", "answered something other than a record"),
    ],
)
def test_the_pool_records_a_worker_that_dies_mid_answer_or_answers_garbage(tmp_path, body, message):
    from toolmacgyver.sweep.local import LocalPool

    records = []
    cases = [SweepCase(**QUICK, seed=s) for s in (0, 1, 2)]
    LocalPool(2, tmp_path, command=_fake_worker(body)).run(cases, records.append)
    assert sorted(r["key"] for r in records) == sorted(c.key for c in cases)  # every case, each once
    assert all(r["status"] == "error" and message in r["error"] for r in records)
    assert all("worker-" in r["error"] for r in records)  # it says where the worker's log is


def test_the_pool_stops_and_says_so_when_the_runs_file_cannot_be_written(tmp_path):
    from toolmacgyver.sweep.local import LocalPool

    answer = "print(json.dumps({'key': job['case']['scenario'], 'status': 'done'}), flush=True)"
    calls = []

    def full_disk(record):
        calls.append(record)
        raise OSError(28, "No space left on device")

    cases = [SweepCase(**QUICK, seed=s) for s in range(6)]
    with pytest.raises(OSError, match="No space left"):
        LocalPool(1, tmp_path, command=_fake_worker(answer)).run(cases, full_disk)
    assert len(calls) == 1  # it stopped at the first failed write


# -- real builds -------------------------------------------------------------------------------------------


@pytest.mark.slow
@pytest.mark.long  # four real builds twice (48 s): in `make test-long`, to keep `make test` under 15 minutes
def test_ray_and_the_process_pool_give_the_same_outcome_per_build(tmp_path):
    pytest.importorskip("ray")
    cases = [SweepCase(**QUICK, seed=s) for s in (0, 1)]
    pool = run_sweep(cases, tmp_path / "pool", workers=2)
    ray = run_sweep(cases, tmp_path / "ray", workers=2, ray=True)
    assert [r["status"] for r in pool.records] == ["done", "done"]
    assert [outcome_signature(r) for r in pool.records] == [outcome_signature(r) for r in ray.records]
    # the two seeds differ (seed 0: B+C first, its joint breaks; seed 1: B+D first), so the check has teeth
    assert pool.records[0]["attempts"] != pool.records[1]["attempts"]


@pytest.mark.slow
@pytest.mark.long  # real builds (34 s): in `make test-long`, to keep `make test` under 15 minutes
def test_a_killed_worker_loses_only_its_build_and_a_rerun_completes_it(tmp_path):
    cases = [SweepCase(**QUICK, seed=s) for s in (0, 1, 2)]
    victim = cases[0].key
    killed: list[int] = []

    def kill_the_worker_that_starts(key: str) -> None:
        deadline = time.monotonic() + START_WAIT
        while time.monotonic() < deadline and not killed:
            for log in (tmp_path / "workers").glob("worker-*.log"):
                for line in log.read_text().splitlines():
                    if line.endswith(f": start {key}"):
                        pid = int(line.split()[1].rstrip(":"))
                        os.kill(pid, signal.SIGKILL)
                        killed.append(pid)
                        return
            time.sleep(0.05)

    killer = threading.Thread(target=kill_the_worker_that_starts, args=(victim,))
    killer.start()
    first = run_sweep(cases, tmp_path, workers=2)
    killer.join()
    assert killed, "no worker started the victim's build"
    by_key = {r["key"]: r for r in first.records}
    assert by_key[victim]["status"] == "error"
    assert "SIGKILL" in by_key[victim]["error"]
    assert [by_key[c.key]["status"] for c in cases[1:]] == ["done", "done"]
    second = run_sweep(cases, tmp_path, workers=2)
    assert (second.ran, second.skipped) == (1, 2)
    assert [r["status"] for r in second.records] == ["done"] * 3
    lines = Path(second.runs_path).read_text().splitlines()
    assert len(lines) == 4  # three builds and the one error line, each written once


@pytest.mark.slow
def test_a_terminated_sweep_ends_its_workers(tmp_path):
    """``kill`` (SIGTERM) on a sweep stops it as Ctrl-C does: its workers end with it, none is left building."""
    import subprocess

    sweep = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "toolmacgyver",
            "sweep",
            "hammer",
            "--seeds",
            "0",
            "--workers",
            "1",
            "--out",
            str(tmp_path),
        ],
        stderr=subprocess.PIPE,
        text=True,
    )
    log, deadline, worker = tmp_path / "workers" / "worker-0.log", time.monotonic() + START_WAIT, None
    while worker is None and time.monotonic() < deadline:
        started = [
            line for line in (log.read_text() if log.exists() else "").splitlines() if ": start " in line
        ]
        worker = int(started[0].split()[1].rstrip(":")) if started else None
        time.sleep(0.05)
    assert worker is not None, "the worker never started its build"
    sweep.send_signal(signal.SIGTERM)
    _, err = sweep.communicate(timeout=30)
    assert sweep.returncode == 128 + signal.SIGTERM and "stopped by SIGTERM" in err
    with pytest.raises(ProcessLookupError):
        os.kill(worker, 0)
    assert (
        not (tmp_path / "runs.jsonl").read_text().strip()
    )  # the build in flight is not recorded: a re-run does it
    assert (
        json.loads((tmp_path / "summary.json").read_text())["finished"] == 0
    )  # the summary is written anyway


def test_a_joint_that_broke_is_recorded_at_its_breaking_load_beside_its_rating(tmp_path):
    """The blow's measurement window may miss the step a joint let go in; the break event has the load."""
    from types import SimpleNamespace

    from toolmacgyver.control import Status
    from toolmacgyver.scenario import load_scenario
    from toolmacgyver.sweep.run import done_record

    broke = SimpleNamespace(
        construction=("B", "D"),
        rank=1,
        plan=0,
        success=False,
        seconds={"total": 5.0},
        reason="strike: broke: a magnet joint of the tool let go at 10.2 N",
        status=Status.BROKE,
        stage="strike",
        peak_loads={"B0-D0": 7.5},
        peak_contacts={"B0-D0": 3.0},
        events=[{"source": "magnet", "kind": "broke", "parts": ["B", "D"], "magnets": [0, 0], "load": 10.2}],
        prediction=None,
    )
    report = SimpleNamespace(
        attempts=[broke], planning=[], constructions_tried=1, ranking=[], seconds={}, success=False
    )
    record = done_record(
        SweepCase(**QUICK, seed=0), load_scenario("hammer"), report, folder=tmp_path, wall=1.0
    )
    (attempt,) = record["attempts"]
    assert attempt["category"] == "broke" and attempt["stage"] == "strike"
    assert attempt["peak_loads"]["B0-D0"] == {"load": 10.2, "rating": 10.0, "ratio": 1.02, "contact": 3.0}
    assert attempt["predicted"] is None


def test_builds_with_the_prediction_are_their_own_cases_and_rows():
    plain, predicted = SweepCase(**QUICK, seed=3), SweepCase(**QUICK, seed=3, predict=True)
    logged = SweepCase(**QUICK, seed=3, predict="log")
    assert predicted.predict == "order" and "known+predict/" in predicted.key
    assert "known+predict-log/" in logged.key
    assert len({plain.folder_name, predicted.folder_name, logged.folder_name}) == 3
    with pytest.raises(InputError, match="predict 'maybe' is not one of off, order, log"):
        SweepCase(**QUICK, seed=3, predict="maybe")
    records = [
        _run("hammer", [_attempt("B+C", True)]),
        {**_run("hammer", [_attempt("B+C", True)]), "predict": True},
    ]
    rows = summarise(records)
    assert [row["attachments"] for row in rows] == ["known", "known+predict"]
    assert all(row["paper_outcome"] is not None for row in rows)  # the paper's sequence is known for both
