"""A local sweep worker: ``python -m toolmacgyver.sweep._worker``, one per pool slot.

It reads one job per line on stdin (``{"case": {...}, "out": DIR, "timeout": s}``) and answers each with one
record per line on the stdout it was started with. Everything else the build prints (robosuite's warnings,
MuJoCo's messages, from Python or C) goes to stderr, which the pool points at the worker's log file, so the
answer channel carries nothing but records.
"""

from __future__ import annotations

import json
import os
import signal
import sys
from pathlib import Path

#: prctl(2) option: the signal the kernel sends this process when its parent thread ends.
PR_SET_PDEATHSIG = 1


def main() -> int:
    answers = os.fdopen(os.dup(sys.stdout.fileno()), "w", buffering=1)
    os.dup2(sys.stderr.fileno(), sys.stdout.fileno())
    # The pool owns interrupts: Ctrl-C stops the sweep, which ends its workers (they do not die mid-write).
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    _die_with_the_sweep()

    import toolmacgyver  # noqa: F401  (selects headless rendering before MuJoCo loads)
    from toolmacgyver._quiet import quiet_robosuite

    quiet_robosuite()  # the worker's log keeps what is about the builds

    from .._json import dumps_line
    from .cases import SweepCase
    from .run import run_case

    _log("ready")
    for line in sys.stdin:
        if not line.strip():
            continue
        job = json.loads(line)
        case = SweepCase.from_dict(job["case"])
        _log(f"start {case.key}")
        record = run_case(case, Path(job["out"]), timeout=job.get("timeout"))
        _log(f"end {case.key} ({record['status']})")
        dumps_line(answers, record)
    return 0


def _die_with_the_sweep() -> None:
    """On Linux, have the kernel kill this worker when the sweep that started it is gone, however it ended
    (``kill -9``, a dropped ssh session): a hung build would otherwise run on unseen."""
    try:
        import ctypes

        ctypes.CDLL(None, use_errno=True).prctl(PR_SET_PDEATHSIG, signal.SIGKILL)
    except (OSError, AttributeError):  # not Linux: the worker ends when its stdin closes, after its build
        return
    if os.getppid() == 1:  # the sweep died before the request was made
        os._exit(1)


def _log(message: str) -> None:
    """One line in the worker's log (its stderr): the pool's tests find a worker's pid and build here."""
    sys.stderr.write(f"worker {os.getpid()}: {message}\n")
    sys.stderr.flush()


if __name__ == "__main__":
    sys.exit(main())
