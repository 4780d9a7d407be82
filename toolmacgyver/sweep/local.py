"""The local backend: a pool of worker processes on this machine, one build at a time each.

Each pool slot is a thread that owns one worker process (:mod:`toolmacgyver.sweep._worker`), hands it a
case, and waits for its record. A worker that dies (killed, out of memory, a crash in C) costs only the
build it was running: the slot records an error for that case, starts a new worker and goes on. A worker
kept across builds pays robosuite's import once, not per build.
"""

from __future__ import annotations

import json
import os
import queue
import signal
import subprocess
import sys
import threading
from collections.abc import Callable, Iterable
from pathlib import Path
from typing import Any

from .._json import dumps_line
from .cases import SweepCase
from .run import error_record

#: Seconds past the build's own time limit after which a silent worker is killed (a hang in C code does not
#: see the build's alarm).
KILL_GRACE = 60.0


class LocalPool:
    """Run cases on ``workers`` local processes.

    Parameters
    ----------
    workers : int
        Worker processes, >= 1.
    out_dir : Path
        The sweep folder; worker logs go to ``out_dir/workers/worker-<slot>.log``.
    timeout : float or None
        Per-build time limit [s].
    command : list of str, optional
        The worker's command line (default: this Python running :mod:`toolmacgyver.sweep._worker`).
    """

    def __init__(
        self, workers: int, out_dir: Path, *, timeout: float | None = None, command: list[str] | None = None
    ) -> None:
        self.workers = int(workers)
        self.out_dir = Path(out_dir)
        self.timeout = timeout
        self.command = list(command or [sys.executable, "-m", "toolmacgyver.sweep._worker"])
        self._procs: dict[int, subprocess.Popen] = {}
        self._lock = threading.Lock()
        self._stopping = threading.Event()
        self._closed = False
        self._failure: BaseException | None = None

    def run(self, cases: Iterable[SweepCase], on_record: Callable[[dict[str, Any]], None]) -> None:
        """Run every case; ``on_record(record)`` is called for each as it ends, from one thread at a time.

        An exception from ``on_record`` (``runs.jsonl`` cannot be written) stops the pool and is raised here.
        """
        jobs: queue.Queue[SweepCase] = queue.Queue()
        for case in cases:
            jobs.put(case)
        (self.out_dir / "workers").mkdir(parents=True, exist_ok=True)
        report_lock = threading.Lock()

        def report(record: dict[str, Any]) -> None:
            with report_lock:
                on_record(record)

        threads = [
            threading.Thread(target=self._serve, args=(slot, jobs, report), daemon=True, name=f"sweep-{slot}")
            for slot in range(min(self.workers, jobs.qsize()))
        ]
        try:
            for thread in threads:
                thread.start()
            for thread in threads:
                while thread.is_alive():
                    thread.join(timeout=0.5)  # short waits, so Ctrl-C is seen at once
        finally:
            self._stopping.set()
            self.close()
            for thread in threads:
                thread.join(timeout=5.0)
        if self._failure is not None:
            raise self._failure

    def close(self) -> None:
        """End every worker (their builds in flight are not recorded: a re-run does them)."""
        with self._lock:
            self._closed = True
            procs, self._procs = list(self._procs.values()), {}
        for proc in procs:
            if proc.poll() is None:
                proc.kill()
            proc.wait()
            for stream in (proc.stdin, proc.stdout):
                if stream is not None:
                    stream.close()

    # -- one slot ------------------------------------------------------------------------------------------

    def _serve(self, slot: int, jobs: queue.Queue, report: Callable[[dict[str, Any]], None]) -> None:
        while not self._stopping.is_set():
            try:
                case = jobs.get_nowait()
            except queue.Empty:
                return
            try:
                record = self._run_one(slot, case)
            except Exception as error:  # a fault of the pool itself costs this case, not the rest
                if self._stopping.is_set():
                    return
                record = error_record(
                    case, f"the sweep could not run the build: {type(error).__name__}: {error}"
                )
            if record is None or self._stopping.is_set():
                return
            try:
                report(record)
            except BaseException as error:  # runs.jsonl cannot be written: stop, and say why
                self._failure = error
                self._stopping.set()
                return

    def _run_one(self, slot: int, case: SweepCase) -> dict[str, Any] | None:
        proc, log = self._worker(slot)
        job = {"case": case.to_dict(), "out": str(self.out_dir), "timeout": self.timeout}
        watchdog, expired = None, threading.Event()
        if self.timeout is not None:

            def expire() -> None:
                expired.set()
                proc.kill()

            watchdog = threading.Timer(self.timeout + KILL_GRACE, expire)
            watchdog.daemon = True
            watchdog.start()
        try:
            dumps_line(proc.stdin, job)
            line = proc.stdout.readline()
        except (BrokenPipeError, OSError, ValueError):
            line = ""
        finally:
            if watchdog is not None:
                watchdog.cancel()
        if line.endswith("\n"):  # a whole answer; a worker killed mid-write leaves a line without its end
            try:
                return json.loads(line)
            except json.JSONDecodeError:
                return error_record(
                    case, f"worker process {proc.pid} answered something other than a record (see {log})"
                )
        if self._stopping.is_set():
            return None
        status = proc.wait()
        with self._lock:
            self._procs.pop(slot, None)
        if expired.is_set():
            return error_record(
                case,
                f"the build ran past the {self.timeout:.0f} s limit and did not stop; its worker was killed",
            )
        return error_record(
            case, f"worker process {proc.pid} died ({_describe_exit(status)}) during the build (see {log})"
        )

    def _worker(self, slot: int) -> tuple[subprocess.Popen, Path]:
        path = self.out_dir / "workers" / f"worker-{slot}.log"
        with self._lock:
            if self._closed:
                raise RuntimeError("the pool is closed")
            proc = self._procs.get(slot)
            if proc is not None and proc.poll() is None:
                return proc, path
            env = dict(os.environ)
            env.setdefault("OPENBLAS_NUM_THREADS", "1")  # one build per core: threaded BLAS only contends
            with path.open("a") as log:
                proc = subprocess.Popen(
                    self.command,
                    stdin=subprocess.PIPE,
                    stdout=subprocess.PIPE,
                    stderr=log,
                    text=True,
                    bufsize=1,
                    env=env,
                    start_new_session=True,  # a terminal's Ctrl-C reaches the sweep, which ends the workers
                )
            self._procs[slot] = proc
            return proc, path


def _describe_exit(status: int) -> str:
    if status < 0:
        try:
            return f"signal {signal.Signals(-status).name}"
        except ValueError:
            return f"signal {-status}"
    return f"exit status {status}"
