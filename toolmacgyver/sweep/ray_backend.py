"""The Ray backend: the same builds as Ray tasks, on a local Ray instance or an existing cluster.

Ray is an optional extra (``pip install .[ray]``). Each build is one task of one CPU with no retries: a
worker that dies fails only its own task (``WorkerCrashedError``), recorded as that case's error. On a
cluster every node needs toolmacgyver installed (with the same pins) and the scenario files it is given
by path; the records come back to this process, which writes ``runs.jsonl``.
"""

from __future__ import annotations

import logging
import os
import time
from collections.abc import Callable, Iterable
from pathlib import Path
from typing import Any

from ..errors import EnvironmentProblem
from .cases import SweepCase
from .local import KILL_GRACE
from .run import error_record

#: Seconds between checks for overdue tasks.
WAIT_SECONDS = 5.0
#: Environment variables a build reads that are passed on to Ray's workers (the scenario folder, rendering).
FORWARDED_ENV = ("MUJOCO_GL", "TOOLMACGYVER_TASKS")

#: Ray's shared-memory object store for a local instance [bytes]: records are a few kB, so the default
#: (30% of RAM) would only reserve memory the builds need.
LOCAL_OBJECT_STORE_BYTES = 256 * 2**20
INSTALL_HINT = "--ray needs Ray: pip install 'toolmacgyver[ray]' (or, in a checkout, pip install -e '.[ray]')"


def import_ray():
    """The ``ray`` module, or an :class:`EnvironmentProblem` saying how to install it."""
    try:
        import ray
    except ImportError:
        raise EnvironmentProblem(INSTALL_HINT) from None
    return ray


def _remote_run(case_dict: dict[str, Any], out_dir: str, timeout: float | None) -> dict[str, Any]:
    import toolmacgyver  # noqa: F401  (selects headless rendering before MuJoCo loads)

    from .run import run_case

    return run_case(SweepCase.from_dict(case_dict), Path(out_dir), timeout=timeout)


class RayPool:
    """Run cases as Ray tasks.

    Parameters
    ----------
    address : str or None
        An existing cluster (``"ray://head:10001"``, ``"head:6379"`` or ``"auto"``); None starts a local
        instance with ``workers`` CPUs.
    workers : int
        CPUs of the local instance (ignored for a cluster, which schedules on all its CPUs).
    out_dir : Path
        The sweep folder (each build's own folder is made on the host that runs it).
    timeout : float or None
        Per-build time limit [s].
    """

    def __init__(
        self, address: str | None, workers: int, out_dir: Path, *, timeout: float | None = None
    ) -> None:
        self.address = address
        self.workers = int(workers)
        self.out_dir = Path(out_dir).resolve()
        self.timeout = timeout

    def run(self, cases: Iterable[SweepCase], on_record: Callable[[dict[str, Any]], None]) -> None:
        ray = import_ray()
        env_vars = {"OPENBLAS_NUM_THREADS": os.environ.get("OPENBLAS_NUM_THREADS", "1")}
        for name in FORWARDED_ENV:
            if name in os.environ:
                env_vars[name] = os.environ[name]
        options: dict[str, Any] = dict(
            log_to_driver=False,  # each build's robosuite warnings stay in Ray's worker logs
            logging_level=logging.WARNING,
            runtime_env={"env_vars": env_vars},
        )
        if self.address is None:  # a new instance, even where RAY_ADDRESS or a `ray start` one exists
            options.update(
                address="local",
                num_cpus=self.workers,
                include_dashboard=False,
                object_store_memory=LOCAL_OBJECT_STORE_BYTES,
            )
        else:
            options.update(address=self.address)
        try:
            ray.init(**options)
        except Exception as error:  # Ray raises ConnectionError, ValueError, TimeoutError, RuntimeError ...
            where = f" at {self.address}" if self.address else ""
            raise EnvironmentProblem(f"--ray: cannot start Ray{where}: {_first_line(error)}") from None
        try:
            self._run(ray, list(cases), on_record)
        finally:
            ray.shutdown()

    def _run(self, ray, cases: list[SweepCase], on_record: Callable[[dict[str, Any]], None]) -> None:
        """Keep at most one task per CPU in flight, so a task starts when it is submitted and its deadline
        (the build's limit plus a grace, for a build stuck where its own alarm cannot reach) can be kept
        from here: an overdue task is cancelled and recorded as an error."""
        task = ray.remote(num_cpus=1, max_retries=0)(_remote_run)
        slots = max(1, int(ray.cluster_resources().get("CPU", self.workers)))
        queue = list(reversed(cases))
        pending: dict[Any, tuple[SweepCase, float]] = {}
        cancelled: set = set()
        while queue or pending:
            while queue and len(pending) < slots:
                case = queue.pop()
                ref = task.remote(case.to_dict(), str(self.out_dir), self.timeout)
                pending[ref] = (case, time.monotonic())
            ready, _ = ray.wait(list(pending), num_returns=1, timeout=WAIT_SECONDS)
            for ref in ready:
                case, _ = pending.pop(ref)
                try:
                    record = ray.get(ref)
                except ray.exceptions.RayError as error:
                    message = (
                        f"the build ran past the {self.timeout:.0f} s limit and did not stop; its task was cancelled"
                        if ref in cancelled
                        else f"Ray task failed: {_first_line(error)}"
                    )
                    record = error_record(case, message)
                on_record(record)
            if self.timeout is not None:
                now = time.monotonic()
                for ref, (_, submitted) in pending.items():
                    if ref not in cancelled and now - submitted > self.timeout + KILL_GRACE:
                        ray.cancel(ref, force=True)
                        cancelled.add(ref)


def _first_line(error: BaseException) -> str:
    text = str(error).strip().splitlines()
    return f"{type(error).__name__}: {text[0] if text else ''}".rstrip(": ")
