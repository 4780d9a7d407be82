"""Run a sweep: skip what ``runs.jsonl`` already holds, run the rest on a backend, append each record as
it ends, and summarise."""

from __future__ import annotations

import json
import os
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from .._json import dumps, dumps_line
from ..errors import InputError
from .cases import SweepCase
from .summary import summarise

RUNS_FILE = "runs.jsonl"
SUMMARY_FILE = "summary.json"
#: The longest per-build time limit [s] (7 days); beyond, a timer cannot be set (and a typo is likelier).
MAX_TIMEOUT = 7 * 24 * 3600.0


@dataclass(frozen=True)
class Progress:
    """Where a sweep stands after one more record: passed to ``on_progress``."""

    record: dict[str, Any]
    done: int
    total: int
    skipped: int
    elapsed: float

    @property
    def rate_per_minute(self) -> float:
        """Builds finished per minute of this invocation."""
        ran = self.done - self.skipped
        return 60.0 * ran / self.elapsed if self.elapsed > 0 else 0.0

    @property
    def eta_seconds(self) -> float | None:
        """Seconds until the last build ends, at this invocation's rate so far."""
        ran = self.done - self.skipped
        return None if ran == 0 else (self.total - self.done) * self.elapsed / ran


@dataclass(frozen=True)
class SweepResult:
    """What a sweep leaves: the latest record of every case asked for, and the summary rows."""

    records: list[dict[str, Any]]
    rows: list[dict[str, Any]]
    ran: int
    skipped: int
    runs_path: Path
    summary_path: Path


def read_runs(path: Path) -> dict[str, dict[str, Any]]:
    """The latest record per key in a ``runs.jsonl`` (a line cut short by a kill is skipped)."""
    latest: dict[str, dict[str, Any]] = {}
    if not path.is_file():
        return latest
    with path.open(encoding="utf-8", errors="replace") as lines:
        for line in lines:
            try:
                record = json.loads(line)
            except json.JSONDecodeError:
                continue
            if isinstance(record, dict) and "key" in record:
                latest[record["key"]] = record
    return latest


def prepare_out(out_dir: Path) -> Path:
    """``out_dir`` made if needed; an :class:`InputError` when it is a file or cannot be made."""
    from ..commands._args import output_folder

    return output_folder(out_dir, "--out")


def check_timeout(timeout: float | None) -> None:
    """A per-build time limit must be a positive, finite number of seconds, at most :data:`MAX_TIMEOUT`."""
    if timeout is not None and not (0 < timeout <= MAX_TIMEOUT):
        raise InputError(
            f"--timeout must be a number of seconds in (0, {MAX_TIMEOUT:.0f}] (7 days), got {timeout:g}"
        )


def run_sweep(
    cases: Sequence[SweepCase],
    out_dir: Path,
    *,
    workers: int | None = None,
    ray: bool = False,
    ray_address: str | None = None,
    timeout: float | None = None,
    on_progress: Callable[[Progress], None] | None = None,
) -> SweepResult:
    """Run every case not yet finished in ``out_dir/runs.jsonl`` and summarise them all.

    Parameters
    ----------
    cases : sequence of SweepCase
    out_dir : Path
        Holds ``runs.jsonl`` (one record per finished build, appended and flushed as each ends),
        ``summary.json``, each build's folder under ``runs/`` and the local workers' logs under ``workers/``.
    workers : int or None
        Local worker processes, or a local Ray instance's CPUs; the machine's cores when None.
    ray : bool
        Run the builds as Ray tasks; on the cluster at ``ray_address``, else on a local instance.
    timeout : float or None
        Per-build time limit [s]; a build past it is an error record.
    on_progress : callable, optional
        Called with a :class:`Progress` after each record is written.
    """
    if not cases:
        raise InputError("the sweep has no builds to run")
    keys = [c.key for c in cases]
    if len(set(keys)) != len(keys):
        raise InputError("the sweep names the same build twice")
    check_timeout(timeout)
    workers = (os.cpu_count() or 1) if workers is None else int(workers)
    if workers < 1:
        raise InputError(f"--workers must be at least 1, got {workers}")
    out_dir = prepare_out(out_dir)
    runs_path, summary_path = out_dir / RUNS_FILE, out_dir / SUMMARY_FILE
    latest = read_runs(runs_path)
    todo = [c for c in cases if latest.get(c.key, {}).get("status") != "done"]
    skipped = len(cases) - len(todo)
    started = time.perf_counter()
    done = skipped

    if todo:
        if ray:
            from .ray_backend import RayPool

            backend = RayPool(ray_address, workers, out_dir, timeout=timeout)
        else:
            from .local import LocalPool

            backend = LocalPool(workers, out_dir, timeout=timeout)
        with runs_path.open("a", encoding="utf-8") as runs:
            if runs.tell() and not runs_path.read_bytes().endswith(b"\n"):
                runs.write("\n")  # a line cut short by a kill: the next record starts on its own line

            def on_record(record: dict[str, Any]) -> None:
                nonlocal done
                dumps_line(runs, record)
                latest[record["key"]] = record
                done += 1
                if on_progress is not None:
                    on_progress(Progress(record, done, len(cases), skipped, time.perf_counter() - started))

            try:
                backend.run(todo, on_record)
            finally:  # stopped (Ctrl-C, kill) or not, the summary holds every build that finished
                records, rows = _write_summary(cases, latest, summary_path)
    else:
        records, rows = _write_summary(cases, latest, summary_path)
    return SweepResult(records, rows, len(todo), skipped, runs_path, summary_path)


def _write_summary(cases: Sequence[SweepCase], latest: dict[str, dict[str, Any]], path: Path):
    records = [latest[c.key] for c in cases if c.key in latest]
    rows = summarise(records)
    summary = {"builds": len(cases), "finished": sum(r["status"] == "done" for r in records), "rows": rows}
    path.write_text(dumps(summary, indent=2) + "\n")
    return records, rows
