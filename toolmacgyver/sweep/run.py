"""One build of a sweep, as run by a worker (a local process or a Ray task): a ``runs.jsonl`` record.

A record holds what a reader of the sweep needs without the build's own folder: every attempt with its
outcome, the category of its failure and the peak load on each magnet joint beside the joint's rating (the
weaker magnet's), so how close each outcome was stays visible. A build that raises becomes an error record:
the sweep goes on.
"""

from __future__ import annotations

import contextlib
import os
import signal
import socket
import threading
import time
import traceback
from collections.abc import Iterator
from datetime import datetime, timezone
from pathlib import Path
from typing import Any

from .cases import SweepCase
from .outcome import failure_category, paper_outcome

#: Lines of a crashed build's traceback kept in its error record.
TRACEBACK_LINES = 12


class BuildTimeout(Exception):
    """A build ran past the sweep's per-build time limit."""


def run_case(case: SweepCase, out_dir: Path, *, timeout: float | None = None) -> dict[str, Any]:
    """Build ``case`` into ``out_dir/runs/<case>/`` and return its record (status ``"done"`` or ``"error"``).

    Parameters
    ----------
    case : SweepCase
    out_dir : Path
        The sweep's folder; the build's ``attempts.jsonl``, ``summary.json`` (and recording) go in a
        sub-folder named after the case.
    timeout : float or None
        Seconds [s] after which the build is stopped and recorded as an error (main thread only).
    """
    from ..build import BuildOptions, run_build
    from ..scenario import load_scenario

    started = time.perf_counter()
    folder = Path(out_dir) / "runs" / case.folder_name
    try:
        with _time_limit(timeout):
            spec = load_scenario(case.scenario)
            options = BuildOptions(
                robot=case.robot,
                attachments=case.attachments,
                seed=case.seed,
                max_attempts=case.max_attempts,
                out_dir=folder,
                predict=case.predict,
                see_magnets=not case.blind,
            )
            if case.record:
                from ..viz import Recorder

                with Recorder(folder / "recording.rrd", recording_id=case.folder_name) as recorder:
                    hooks = recorder.callbacks()
                    report = run_build(spec, options, **hooks)
                    recorder.log_report(report)
            else:
                report = run_build(spec, options)
    except BuildTimeout:
        return error_record(case, f"the build ran past the {timeout:.0f} s limit", started=started)
    except Exception as error:  # a crashed build is one error line; the sweep goes on
        return error_record(
            case,
            f"{type(error).__name__}: {error}",
            started=started,
            trace="".join(traceback.format_exc().splitlines(keepends=True)[-TRACEBACK_LINES:]),
        )
    return done_record(case, spec, report, folder=folder, wall=time.perf_counter() - started)


def done_record(case: SweepCase, spec, report, *, folder: Path, wall: float) -> dict[str, Any]:
    """The record of a finished build."""
    ratings = _ratings(spec)
    attempts = []
    for a in report.attempts:
        loads = {}
        peaks = dict(a.peak_loads)
        for event in a.events:  # a joint that broke peaked at its breaking load, whenever it was measured
            if event.get("source") == "magnet" and event.get("kind") == "broke":
                (pa, pb), (ma, mb) = event["parts"], event["magnets"]
                pair = f"{pa}{ma}-{pb}{mb}"
                peaks[pair] = max(peaks.get(pair, 0.0), float(event["load"]))
        for pair, load in peaks.items():
            rating = ratings.get(pair)
            loads[pair] = {
                "load": round(float(load), 3),
                "rating": rating,
                "ratio": round(float(load) / rating, 3) if rating else None,
                "contact": a.peak_contacts.get(pair),
            }
        attempts.append(
            {
                "construction": "+".join(a.construction),
                "rank": a.rank + 1,  # 0: a part used whole (tool substitution)
                "place": a.plan + 1,
                "whole": a.rank < 0,
                "success": bool(a.success),
                "category": "ok" if a.success else failure_category(a),
                "stage": "" if a.success else a.stage,
                "reason": a.reason,
                "peak_loads": loads,
                "seconds": a.seconds.get("total"),
                "predicted": _predicted(a.prediction),
            }
        )
    planning = [
        {
            "construction": "+".join(p.construction),
            "rank": p.rank + 1,
            "place": p.plan + 1,
            "category": failure_category(p),
            "reason": p.reason,
        }
        for p in getattr(report, "planning", ())
    ]
    first = next((i + 1 for i, a in enumerate(attempts) if a["success"]), None)
    record = {
        **_identity(case),
        "status": "done",
        "scenario_name": spec.name,
        "success": report.success,
        "first_success": first,
        "n_attempts": len(attempts),
        "constructions_tried": report.constructions_tried,
        "constructions": list(dict.fromkeys(a["construction"] for a in attempts)),
        "attempts": attempts,
        "planning": planning,
        "ranking": [
            {"construction": "+".join(c.parts), "e_const": _finite(c.e_const)} for c in report.ranking[:5]
        ],
        "phases": report.seconds,
        "wall_seconds": round(wall, 3),
        "folder": str(folder),
        **_where(),
    }
    record["paper_outcome"] = paper_outcome(record)
    return record


def _predicted(prediction: dict[str, Any] | None) -> dict[str, Any] | None:
    """An attempt's prediction (``--predict``) in brief: ``works`` (True, False or None) and ``reason``."""
    if prediction is None:
        return None
    return {"works": prediction["works"], "reason": prediction["reason"]}


def error_record(
    case: SweepCase, message: str, *, started: float | None = None, trace: str | None = None
) -> dict[str, Any]:
    """The record of a build that did not finish: it crashed, timed out or its worker died."""
    record = {
        **_identity(case),
        "status": "error",
        "error": message,
        "wall_seconds": None if started is None else round(time.perf_counter() - started, 3),
        **_where(),
    }
    if trace:
        record["traceback"] = trace
    return record


def _identity(case: SweepCase) -> dict[str, Any]:
    return {
        "key": case.key,
        "scenario": case.scenario,
        "robot": case.robot,
        "attachments": case.attachments,
        "seed": case.seed,
        "max_attempts": case.max_attempts,
        "predict": case.predict,
        "blind": case.blind,
    }


def _where() -> dict[str, Any]:
    return {
        "host": socket.gethostname(),
        "pid": os.getpid(),
        "finished_at": datetime.now(timezone.utc).isoformat(timespec="seconds"),
    }


def _ratings(spec) -> dict[str, float]:
    """Rated holding force [N] of every possible magnet pair, keyed as the build's peak loads are
    (``"B0-D0"``): the weaker magnet's rating (it is the one that lets go)."""
    magnets = {
        f"{part.id}{k}": float(magnet.strength)
        for part in spec.parts
        for k, magnet in enumerate(part.magnets)
    }
    return {f"{a}-{b}": min(sa, sb) for a, sa in magnets.items() for b, sb in magnets.items() if a != b}


def _finite(value: float) -> float | None:
    value = float(value)
    return round(value, 6) if value == value and abs(value) != float("inf") else None


@contextlib.contextmanager
def _time_limit(seconds: float | None) -> Iterator[None]:
    """Raise :class:`BuildTimeout` in the build after ``seconds`` (SIGALRM: main thread, POSIX only)."""
    usable = seconds is not None and hasattr(signal, "setitimer")
    usable = usable and threading.current_thread() is threading.main_thread()
    if not usable:
        yield
        return

    def expire(signum, frame):
        raise BuildTimeout

    previous = signal.signal(signal.SIGALRM, expire)
    signal.setitimer(signal.ITIMER_REAL, float(seconds))
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0.0)
        signal.signal(signal.SIGALRM, previous)
