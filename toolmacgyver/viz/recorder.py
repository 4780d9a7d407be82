"""A :class:`Recorder` streams a whole build to one ``.rrd``: what the robot saw, thought and tried.

It plugs into :func:`toolmacgyver.build.run_build`'s callbacks and the environment's ``step_callbacks``::

    with Recorder("logs/run/recording.rrd", video="logs/run/attempts.mp4") as recorder:
        report = run_build("hammer", options, **recorder.callbacks())
        recorder.log_report(report)

Time: ``sim_time`` [s] runs on across the scene resets between attempts (the simulator's clock restarts at
each reset; the recorder adds the time already simulated), and ``attempt`` is the 1-based attempt number
(0 while perceiving and ranking). Body poses and magnet loads are sampled at a fixed rate of simulated time
(``pose_rate``, at most once per environment step) and sent in column batches. Everything is flushed at each
checkpoint (perception, ranking, every attempt), so a run that fails half-way leaves a readable recording;
leaving the ``with`` block on an exception logs the error first.

What it costs (``benchmarks/recording.py``): the recorder's own time is mostly rendering the contact sheet's
frames with software OpenGL (see :mod:`toolmacgyver.viz.video`) and logging the perception and the ranking
once; the per-step part is small.
"""

from __future__ import annotations

import io
import math
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import rerun as rr

from .._paths import output_file
from ..errors import InputError
from .attempts import TIMELINE as ATTEMPT_TIMELINE
from .attempts import attempt_label, log_attempt, log_attempt_start
from .blueprint import build_blueprint, parts_focus
from .colors import part_colors
from .magnet_loads import SERIES_FLUSH as SERIES_FLUSH
from .magnet_loads import MagnetLoads, log_magnet_event
from .perception import log_perception, log_seen_magnets
from .ranking import log_predictions, log_ranking
from .scene import SceneStream, geometry_key
from .stream import checkpoint, close_recording, open_recording, viewer_unavailable_reason
from .video import (
    FRAME_HEIGHT,
    FRAME_WIDTH,
    FrameRenderer,
    SheetRow,
    VideoWriter,
    ViewPoint,
    check_video_path,
    contact_sheet,
)

#: Body poses and magnet loads are sampled at this rate of simulated time [Hz] (at most once per environment
#: step: 20 Hz control samples every step).
POSE_RATE = 20.0
#: A sample is due when the sim time is within this of its slot [s] (the simulator's clock adds up rounding).
POSE_TIME_TOL = 1e-6
#: Video frames every this many environment steps.
VIDEO_EVERY = 2
#: Frame size [px] of the contact sheet when there is no video (the video's is video.FRAME_WIDTH/HEIGHT).
SHEET_FRAME_SIZE = (320, 240)
#: JPEG quality of the first/last attempt frames stored in the recording.
JPEG_QUALITY = 85


@dataclass
class RecordingOutputs:
    """What a recorder wrote: the recording, the video and contact sheet (None when not made), and notes.

    ``logging_seconds`` is the wall time spent inside the recorder (logging, rendering, flushing, closing).
    """

    recording: Path
    video: Path | None = None
    video_frames: int = 0
    contact_sheet: Path | None = None
    scene_frames: int = 0
    notes: list[str] = field(default_factory=list)
    logging_seconds: float = 0.0

    @property
    def size_bytes(self) -> int:
        return self.recording.stat().st_size if self.recording.exists() else 0


class Recorder:
    """Record a build to ``path``.

    Parameters
    ----------
    path : str or Path
        The ``.rrd`` to write; the contact sheet goes beside it (``<stem>.attempts.png``).
    spawn : bool
        Also stream to a live viewer when one can open here (otherwise a note says why not).
    video : str or Path, optional
        Render the attempts to this ``.mp4`` / ``.avi`` / ``.gif`` (slow with software OpenGL), played back in
        real time (``control_freq / video_every`` frames per second).
    contact_sheet : bool
        Render each attempt's first and last frame into a PNG contact sheet.
    pose_rate : float
        Samples of the body poses and magnet loads per second of simulated time [Hz] (at most one per
        environment step).
    video_every : int
        Environment steps between video frames.
    camera : str or ViewPoint, optional
        Camera of the video and sheet frames; default a free view of the table (:class:`ViewPoint`).
    frame_size : (int, int), optional
        Width and height of video and sheet frames [px]; default 480x360 with a video, else
        :data:`SHEET_FRAME_SIZE`.
    recording_id : str, optional
        The run's name in the viewer.
    """

    def __init__(
        self,
        path: str | Path,
        *,
        spawn: bool = False,
        video: str | Path | None = None,
        contact_sheet: bool = True,
        pose_rate: float = POSE_RATE,
        video_every: int = VIDEO_EVERY,
        camera: str | ViewPoint | None = None,
        frame_size: tuple[int, int] | None = None,
        recording_id: str | None = None,
    ) -> None:
        if isinstance(video_every, bool) or not isinstance(video_every, int) or video_every < 1:
            raise InputError(f"video_every must be a positive integer, got {video_every!r}")
        if (
            isinstance(pose_rate, bool)
            or not isinstance(pose_rate, int | float)
            or not (math.isfinite(pose_rate) and pose_rate > 0)
        ):
            raise InputError(f"pose_rate must be a positive number [Hz], got {pose_rate!r}")
        if frame_size is None:
            frame_size = (FRAME_WIDTH, FRAME_HEIGHT) if video is not None else SHEET_FRAME_SIZE
        # The video's path is checked now, before a build, not when its first frame comes.
        video_path = None if video is None else output_file(check_video_path(video), "video")
        started = time.perf_counter()
        self.outputs = RecordingOutputs(Path(path))
        live = False
        if spawn:
            reason = viewer_unavailable_reason()
            if reason is None:
                live = True
            else:
                self.outputs.notes.append(f"no live viewer: {reason}")
        self.stream = open_recording(self.outputs.recording, spawn=live, recording_id=recording_id)
        self.stream.send_blueprint(build_blueprint())
        self.pose_rate, self.video_every = float(pose_rate), video_every
        self._video_path = video_path
        self._video: VideoWriter | None = None
        self._sheet = contact_sheet
        self._frames = (
            FrameRenderer(camera, width=frame_size[0], height=frame_size[1])
            if (video is not None or contact_sheet)
            else None
        )
        self._env = None
        self._scene: SceneStream | None = None
        self._geometry: bytes | None = None  # geometry_key of the scene geometry logged
        self._frames_before = 0  # pose frames of scenes followed before the current one
        self._colors: dict[str, np.ndarray] = {}
        self._loads = MagnetLoads(self.stream)
        self._next_pose = -math.inf
        self._steps = 0
        self._attempt = 0
        self._offset, self._last_raw, self._sim_time = 0.0, 0.0, 0.0
        self._first: np.ndarray | None = None
        self._want_first = False
        self._rows: list[SheetRow] = []
        self._closed = False
        self._busy = time.perf_counter() - started

    # -- wiring --------------------------------------------------------------------------------------------

    def callbacks(self) -> dict[str, Any]:
        """Keyword arguments for :func:`toolmacgyver.build.run_build`."""
        return {
            "on_perception": self.on_perception,
            "on_ranking": self.on_ranking,
            "on_attempt_start": self.on_attempt_start,
            "on_attempt": self.on_attempt,
            "on_prediction": lambda rows: log_predictions(self.stream, rows),
            "on_magnets": lambda seen: log_seen_magnets(self.stream, seen),
        }

    def attach(self, env) -> None:
        """Follow ``env``: log its scene geometry and record every step from now on (idempotent)."""
        if self._env is env:
            return
        self.detach()
        self._env = env
        self._bind_scene(env)
        self._loads.follow(env.magnets.pairs)
        if self._video_path is not None and self._video is None:
            self._video = VideoWriter(self._video_path, fps=float(env.control_freq) / self.video_every)
        self._clock(env)
        self._record_frame(env)
        env.step_callbacks.append(self.on_step)

    def detach(self) -> None:
        """Stop following the environment."""
        if self._env is not None and self.on_step in self._env.step_callbacks:
            self._env.step_callbacks.remove(self.on_step)
        self._env = None

    def _bind_scene(self, env) -> None:
        """Follow the scene of ``env``'s model; its static geometry is logged unless it is already there."""
        model = env.mj_model
        if self._scene is not None:  # a new model (a hard reset): send what the old one buffered
            self._scene.flush()
            self._frames_before += self._scene.frames_logged
        self._scene = SceneStream(self.stream, model)
        key = geometry_key(model, self._scene.geoms)
        if key != self._geometry:
            self._scene.log_geometry(env.mj_data)
            self._geometry = key

    # -- run_build callbacks -------------------------------------------------------------------------------

    def on_perception(self, env, perception) -> None:
        start = time.perf_counter()
        self.attach(env)
        self._colors = part_colors(list(env.parts) if hasattr(env, "parts") else perception.clouds)
        cameras = log_perception(self.stream, perception, colors=self._colors)
        look_at, extent = parts_focus(perception.clouds, getattr(env, "table_offset", None))
        self.stream.send_blueprint(build_blueprint(cameras, look_at=look_at, extent=extent))
        checkpoint(self.stream)
        self._busy += time.perf_counter() - start

    def on_ranking(self, ranking) -> None:
        start = time.perf_counter()
        colors = self._colors or part_colors(ranking.part_names)
        log_ranking(self.stream, ranking, colors={**part_colors(ranking.part_names), **colors})
        checkpoint(self.stream)
        self._busy += time.perf_counter() - start

    def on_attempt_start(self, index: int, construction) -> None:
        start = time.perf_counter()
        self._attempt = index + 1
        self._set_times()
        log_attempt_start(self.stream, index, construction)
        self._want_first = self._frames is not None
        self._first = None
        self._busy += time.perf_counter() - start

    def on_attempt(self, attempt) -> None:
        start = time.perf_counter()
        self._set_times()
        self._flush_samples()
        log_attempt(self.stream, attempt)
        if self._frames is not None and self._env is not None:
            last = self._render(self._env)
            first = self._first if self._first is not None else last
            self._rows.append(SheetRow(first, last, _caption(attempt), bool(attempt.success)))
            for which, frame in (("first", first), ("last", last)):
                self.stream.log(
                    f"attempts/frames/{which}",
                    rr.EncodedImage(contents=_jpeg(frame), media_type="image/jpeg"),
                )
        checkpoint(self.stream)
        self._busy += time.perf_counter() - start

    def log_report(self, report) -> None:
        """A closing line with the outcome of :class:`toolmacgyver.build.BuildReport`."""
        start = time.perf_counter()
        outcome = "built and tested a working tool" if report.success else "no construction passed the test"
        self.stream.log(
            "log/run",
            rr.TextLog(
                f"{report.scenario} ({report.robot}, attachments {report.attachments}): {outcome} after "
                f"{len(report.attempts)} attempt(s); {report.seconds.get('total', 0):.0f} s",
                level=rr.TextLogLevel.INFO if report.success else rr.TextLogLevel.WARN,
            ),
        )
        checkpoint(self.stream)
        self._busy += time.perf_counter() - start

    # -- every step ----------------------------------------------------------------------------------------

    def on_step(self, env, info) -> None:
        start = time.perf_counter()
        self._steps += 1
        if self._scene is None or env.mj_model is not self._scene.model:
            self._bind_scene(env)  # a hard reset made a new model
        self._clock(env)
        data = env.mj_data
        self._loads.observe(env.magnets, data)
        for event in info.get("magnet_events", ()):
            log_magnet_event(
                self.stream, event, sim_time=self._offset + float(event.time), attempt=self._attempt
            )
        if self._sim_time + POSE_TIME_TOL >= self._next_pose:
            self._record_frame(env)
        if self._video is not None and self._steps % self.video_every == 0:
            frame = self._render(env)
            self._video.write(frame)
            if self._want_first:
                self._first, self._want_first = frame, False
        elif self._want_first:
            self._first, self._want_first = self._render(env), False
        self._busy += time.perf_counter() - start

    def _clock(self, env) -> float:
        """Continuous sim time [s]: the simulator restarts its clock at each reset, this one runs on."""
        raw = float(env.mj_data.time)
        if raw + 1e-9 < self._last_raw:
            self._offset += self._last_raw
        self._last_raw = raw
        self._sim_time = self._offset + raw
        return self._sim_time

    def _set_times(self) -> None:
        self.stream.set_time("sim_time", duration=self._sim_time)
        self.stream.set_time(ATTEMPT_TIMELINE, sequence=self._attempt)

    def _record_frame(self, env) -> None:
        """Sample the body poses and magnet loads (:class:`MagnetLoads`); the next sample is due at the next
        multiple of 1 / rate."""
        now, attempt = self._sim_time, self._attempt
        self._next_pose = (
            math.floor(now * self.pose_rate + POSE_TIME_TOL * self.pose_rate) + 1
        ) / self.pose_rate
        self._scene.record(env.mj_data, {"sim_time": now, ATTEMPT_TIMELINE: attempt})
        self._loads.sample(env.magnets, now, attempt)

    def _flush_samples(self) -> None:
        if self._scene is not None:
            self._scene.flush()
        self._loads.flush()

    def _render(self, env) -> np.ndarray:
        return self._frames.render(env.mj_model, env.mj_data)

    # -- the end -------------------------------------------------------------------------------------------

    def fail(self, error: BaseException) -> None:
        """Log why the run stopped (an exception) and checkpoint."""
        self._flush_samples()
        self._set_times()
        self.stream.log(
            "log/run", rr.TextLog(f"run failed: {type(error).__name__}: {error}", level=rr.TextLogLevel.ERROR)
        )
        checkpoint(self.stream)

    def close(self) -> RecordingOutputs:
        """Flush everything, finish the video and the contact sheet, close the recording (idempotent)."""
        if self._closed:
            return self.outputs
        self._closed = True
        started = time.perf_counter()
        self.detach()
        self._flush_samples()
        if self._scene is not None:
            self.outputs.scene_frames = self._frames_before + self._scene.frames_logged
        if self._video is not None:
            self._video.close()
            if self._video.frames:
                self.outputs.video, self.outputs.video_frames = self._video.path, self._video.frames
            else:
                self.outputs.notes.append("no video: no environment step was recorded")
        if self._frames is not None:
            self._frames.close()
        if self._sheet and self._rows:
            sheet = self.outputs.recording.with_name(f"{self.outputs.recording.stem}.attempts.png")
            self.outputs.contact_sheet = contact_sheet(self._rows, sheet)
        close_recording(self.stream)
        self.outputs.logging_seconds = self._busy + time.perf_counter() - started
        return self.outputs

    def __enter__(self) -> Recorder:
        return self

    def __exit__(self, kind, error, traceback) -> None:
        if error is not None:
            self.fail(error)
        self.close()


def _caption(attempt) -> str:
    outcome = "SUCCESS" if attempt.success else f"FAILED: {attempt.reason}"
    return f"{attempt_label(attempt)}  {outcome}"  # the contact sheet wraps it


def _jpeg(frame: np.ndarray) -> bytes:
    from PIL import Image

    buffer = io.BytesIO()
    Image.fromarray(frame).save(buffer, format="JPEG", quality=JPEG_QUALITY)
    return buffer.getvalue()
