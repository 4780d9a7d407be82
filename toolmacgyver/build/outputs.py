"""The files a build writes in its ``out_dir``: ``attempts.jsonl`` and ``summary.json``.

Every attempt (and every place the planner found it cannot build) is one JSON line in ``attempts.jsonl``,
written and flushed as it ends, so an interrupted run keeps every finished attempt; ``summary.json`` follows
at the end, and when the run is stopped.
"""

from __future__ import annotations

from pathlib import Path
from types import TracebackType
from typing import IO

from .._json import dumps, dumps_line
from .records import Attempt, BuildReport

ATTEMPTS_FILE = "attempts.jsonl"
SUMMARY_FILE = "summary.json"


class AttemptLog:
    """``out_dir/attempts.jsonl``, emptied when made; append to it inside ``with``."""

    def __init__(self, out_dir: Path):
        out_dir.mkdir(parents=True, exist_ok=True)
        self.path, self.summary_path = out_dir / ATTEMPTS_FILE, out_dir / SUMMARY_FILE
        self.path.write_text("")
        self._stream: IO[str] | None = None

    def __enter__(self) -> AttemptLog:
        self._stream = self.path.open("a")
        return self

    def __exit__(
        self, kind: type[BaseException] | None, error: BaseException | None, trace: TracebackType | None
    ) -> None:
        if self._stream is not None:
            self._stream.close()
            self._stream = None

    def append(self, attempt: Attempt) -> None:
        """One line for ``attempt``, flushed."""
        if self._stream is None:
            raise RuntimeError("AttemptLog.append outside its with block")
        dumps_line(self._stream, attempt.to_dict())


def write_summary(report: BuildReport) -> None:
    """``report.summary()`` into ``report.summary_path`` (indented JSON)."""
    report.summary_path.write_text(dumps(report.summary(), indent=2))
