"""Recording streams: an ``.rrd`` file written as it goes, optionally mirrored to a live viewer.

rerun's file sink writes what the batcher hands it; :func:`checkpoint` forces that, so a run that dies later
(an exception, a kill) still leaves every checkpointed message readable. A file without rerun's footer (one
that was never closed) reads back with ``rerun.chunk.RrdReader(path).stream()`` and opens in the viewer.
"""

from __future__ import annotations

import os
import shutil
import sys
from pathlib import Path

import rerun as rr

from .._paths import output_file
from ..errors import EnvironmentProblem, InputError

#: The application id every toolmacgyver recording carries (the viewer groups recordings by it).
APPLICATION_ID = "toolmacgyver"
#: Port of a viewer spawned with ``--spawn`` (rerun's default).
VIEWER_PORT = 9876


def viewer_executable() -> Path | None:
    """The ``rerun`` viewer binary shipped with rerun-sdk (or one on PATH), None when there is none."""
    try:
        import rerun_cli

        shipped = Path(rerun_cli.__file__).parent / ("rerun.exe" if sys.platform == "win32" else "rerun")
        if shipped.exists():
            return shipped
    except ImportError:
        pass
    found = shutil.which("rerun")
    return Path(found) if found else None


def viewer_unavailable_reason() -> str | None:
    """Why the viewer cannot open a window here (None when it can): no binary, or no display on Linux."""
    if viewer_executable() is None:
        return f"the rerun viewer binary is not installed (it ships with `pip install rerun-sdk=={rr.__version__}`)"
    if sys.platform.startswith("linux") and not (
        os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY") or os.environ.get("WAYLAND_SOCKET")
    ):
        return "there is no display (DISPLAY / WAYLAND_DISPLAY unset)"
    return None


def open_instructions(path: Path) -> str:
    """How to open a recording elsewhere: the commands to run on a machine with a display."""
    version = rr.__version__
    return (
        f"open it with `toolmacgyver view {path}` or `rerun {path}` on a machine with a display "
        f"(rerun-sdk=={version} installs the viewer), or drop the file onto the web viewer "
        f"https://app.rerun.io/version/{version}/"
    )


def open_recording(
    path: str | Path | None,
    *,
    recording_id: str | None = None,
    spawn: bool = False,
    application_id: str = APPLICATION_ID,
) -> rr.RecordingStream:
    """A new recording stream writing to ``path`` (an ``.rrd``), and to a spawned viewer when ``spawn``.

    Parameters
    ----------
    path : str, Path or None
        The file to write (its folder is created); None for a viewer-only stream (needs ``spawn``).
    recording_id : str, optional
        Names this run in the viewer; a random id when None.
    spawn : bool
        Also start the viewer and stream to it live. Raises :class:`EnvironmentProblem` when the viewer
        cannot run here (see :func:`viewer_unavailable_reason`); callers that treat the viewer as optional
        check that first.

    Returns
    -------
    rerun.RecordingStream
        World axes (z up) already logged; close it with :func:`close_recording`.
    """
    if path is None and not spawn:
        raise InputError("a recording needs a file path, a viewer (spawn=True), or both")
    stream = rr.RecordingStream(application_id, recording_id=recording_id)
    sinks = []
    if path is not None:
        path = Path(path)
        if path.suffix != ".rrd":
            raise InputError(f"a recording is an .rrd file, got {str(path)!r}")
        output_file(path, "recording")  # a folder, or a folder that cannot be made: one clear error
        sinks.append(rr.FileSink(str(path)))
    if spawn:
        reason = viewer_unavailable_reason()
        if reason is not None:
            raise EnvironmentProblem(f"cannot spawn the rerun viewer: {reason}")
        rr.spawn(connect=False, port=VIEWER_PORT, recording=stream, executable_path=str(viewer_executable()))
        sinks.append(rr.GrpcSink(f"rerun+http://127.0.0.1:{VIEWER_PORT}/proxy"))
    stream.set_sinks(*sinks)
    stream.log("world", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
    return stream


def checkpoint(stream: rr.RecordingStream) -> None:
    """Write everything logged so far to the sinks (blocks until it is handed over)."""
    stream.flush()


def close_recording(stream: rr.RecordingStream) -> None:
    """Flush, write the file's footer and detach the sinks; the stream logs nothing afterwards."""
    stream.flush()
    stream.disconnect()
