"""Pictures of the attempts: frames rendered with ``mujoco.Renderer``, an MP4 (or GIF) video, a contact sheet.

Encoders: ``.mp4`` is MPEG-4 Part 2 (``mp4v``) and ``.avi`` Motion-JPEG, both through OpenCV's FFmpeg backend
(``opencv-python`` is a robosuite dependency, so it is installed wherever robosuite is); ``.gif`` uses Pillow
and keeps the frames in memory until it is closed. imageio/ffmpeg are not needed.

Rendering is slow with software OpenGL (llvmpipe), and what it costs is the scene's 170 000 visual triangles
rather than the pixels: a 480x360 frame took 93 ms with MuJoCo's defaults (4x multisampling, the floor's
reflection drawn by a second pass) and 23 ms without either, 320x240 and 640x480 about the same. So
:class:`FrameRenderer` draws no reflections or shadows, renders without multisampling at ``supersample``
times the size and box-filters it down (the same anti-aliasing for 25 ms), and frames are only rendered when
asked.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import mujoco
import numpy as np

from .._paths import output_file
from ..errors import EnvironmentProblem, InputError
from .colors import FAILURE_COLOR, SUCCESS_COLOR

#: Video frame size [px].
FRAME_WIDTH, FRAME_HEIGHT = 480, 360
#: Frames are rendered this many times larger in each direction and box-filtered down (anti-aliasing).
SUPERSAMPLE = 2
#: Render passes a frame leaves out: the floor's mirror image is a second pass over the whole scene, and the
#: scene casts no shadows.
FRAME_RENDER_OFF = (mujoco.mjtRndFlag.mjRND_REFLECTION, mujoco.mjtRndFlag.mjRND_SHADOW)
#: robosuite's visual geoms only (group 1).
GEOMGROUP = (0, 1, 0, 0, 0, 0)
VIDEO_SUFFIXES = (".mp4", ".avi", ".gif")
#: zlib level of the contact sheet's PNG (1: fastest; 6, Pillow's default, took 3.4x as long for 10 % less).
SHEET_PNG_LEVEL = 1


@dataclass(frozen=True)
class ViewPoint:
    """A free camera orbiting ``lookat`` [m]: azimuth and elevation [deg], distance [m]."""

    lookat: tuple[float, float, float] = (-0.15, 0.0, 0.95)
    azimuth: float = 150.0
    elevation: float = -28.0
    distance: float = 1.8

    def camera(self) -> mujoco.MjvCamera:
        camera = mujoco.MjvCamera()
        camera.type = mujoco.mjtCamera.mjCAMERA_FREE
        camera.lookat[:] = self.lookat
        camera.azimuth, camera.elevation, camera.distance = self.azimuth, self.elevation, self.distance
        return camera


class FrameRenderer:
    """Renders RGB frames of a model from a named camera or a :class:`ViewPoint` (one OpenGL context).

    Parameters
    ----------
    camera : str or ViewPoint, optional
        A camera of the model, or a free viewpoint (default :class:`ViewPoint`: the table from the front left).
    width, height : int
        Frame size [px].
    supersample : int
        Render at this many times the size (without multisampling) and box-filter down; 1 renders as is.
    """

    def __init__(
        self,
        camera: str | ViewPoint | None = None,
        *,
        width: int = FRAME_WIDTH,
        height: int = FRAME_HEIGHT,
        supersample: int = SUPERSAMPLE,
    ) -> None:
        camera = ViewPoint() if camera is None else camera
        for name, value in (("width", width), ("height", height)):
            if isinstance(value, bool) or not isinstance(value, int) or value < 16:
                raise InputError(f"frame {name} must be an integer >= 16 px, got {value!r}")
        if isinstance(supersample, bool) or not isinstance(supersample, int) or not 1 <= supersample <= 4:
            raise InputError(f"supersample must be an integer from 1 to 4, got {supersample!r}")
        if not isinstance(camera, str | ViewPoint):
            raise InputError(f"camera must be a camera name or a ViewPoint, got {camera!r}")
        self.camera, self.width, self.height, self.supersample = camera, width, height, supersample
        self._renderer: mujoco.Renderer | None = None
        self._option = mujoco.MjvOption()
        self._option.geomgroup[:] = np.asarray(GEOMGROUP, dtype=np.uint8)

    def _for(self, model: mujoco.MjModel) -> mujoco.Renderer:
        if self._renderer is not None and self._renderer.model is model:
            return self._renderer
        self.close()
        if (
            isinstance(self.camera, str)
            and mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_CAMERA, self.camera) < 0
        ):
            names = [mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_CAMERA, i) for i in range(model.ncam)]
            raise InputError(f"video camera {self.camera!r} is not in the model; its cameras are {names}")
        width, height = self.supersample * self.width, self.supersample * self.height
        # The context takes its buffers from the model's visual settings when it is made: large enough for the
        # frame, no multisampling, no shadow map. They are the model's own again right after (the
        # environment's cameras and other renderers keep theirs).
        visual = model.vis
        saved = (
            visual.global_.offwidth,
            visual.global_.offheight,
            visual.quality.offsamples,
            visual.quality.shadowsize,
        )
        visual.global_.offwidth, visual.global_.offheight = max(saved[0], width), max(saved[1], height)
        visual.quality.offsamples, visual.quality.shadowsize = 0, 0
        try:
            self._renderer = mujoco.Renderer(model, height=height, width=width)
        except mujoco.FatalError as error:
            raise EnvironmentProblem(
                f"cannot create a MuJoCo offscreen renderer ({error}); set MUJOCO_GL=egl (or osmesa)"
            ) from None
        finally:
            (
                visual.global_.offwidth,
                visual.global_.offheight,
                visual.quality.offsamples,
                visual.quality.shadowsize,
            ) = saved
        return self._renderer

    def render(self, model: mujoco.MjModel, data: mujoco.MjData) -> np.ndarray:
        """(height, width, 3) uint8 RGB of the current state."""
        renderer = self._for(model)
        camera = self.camera.camera() if isinstance(self.camera, ViewPoint) else self.camera
        renderer.update_scene(data, camera=camera, scene_option=self._option)
        for flag in FRAME_RENDER_OFF:  # after update_scene, which resets the scene's flags
            renderer.scene.flags[flag] = 0
        frame = renderer.render()
        if self.supersample == 1:
            return frame.copy()
        from PIL import Image

        return np.array(Image.fromarray(frame).reduce(self.supersample))

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None


def check_video_path(path: str | Path) -> Path:
    """``path`` as a Path if it names a video format :class:`VideoWriter` writes, else an InputError."""
    path = Path(path)
    if path.suffix.lower() not in VIDEO_SUFFIXES:
        raise InputError(f"video must end in one of {', '.join(VIDEO_SUFFIXES)}, got {str(path)!r}")
    return path


class VideoWriter:
    """Writes RGB frames to ``path`` as they come (``.mp4`` / ``.avi`` via OpenCV, ``.gif`` via Pillow).

    Parameters
    ----------
    path : str or Path
    fps : float
        Frames per second of playback.
    """

    def __init__(self, path: str | Path, *, fps: float) -> None:
        self.path = check_video_path(path)
        if not (isinstance(fps, int | float) and fps > 0):
            raise InputError(f"fps must be a positive number, got {fps!r}")
        self.fps, self.frames = float(fps), 0
        self._writer = None
        self._gif: list = []
        self._size: tuple[int, int] | None = None
        output_file(self.path, "video")

    def _open_cv(self, width: int, height: int):
        try:
            import cv2
        except ImportError:
            raise EnvironmentProblem(
                f"writing {self.path.suffix} needs OpenCV (opencv-python, a robosuite dependency); "
                "write a .gif instead"
            ) from None
        fourcc = "mp4v" if self.path.suffix.lower() == ".mp4" else "MJPG"
        writer = cv2.VideoWriter(str(self.path), cv2.VideoWriter_fourcc(*fourcc), self.fps, (width, height))
        if not writer.isOpened():
            raise EnvironmentProblem(
                f"OpenCV cannot encode {fourcc} into {str(self.path)!r} (no FFmpeg backend?); write a .gif instead"
            )
        return writer

    def write(self, frame: np.ndarray) -> None:
        """Append one (H, W, 3) uint8 RGB frame; every frame must have the size of the first."""
        frame = np.asarray(frame)
        if frame.ndim != 3 or frame.shape[2] != 3 or frame.dtype != np.uint8:
            raise InputError(f"a video frame is (H, W, 3) uint8 RGB, got {frame.shape} {frame.dtype}")
        size = (frame.shape[1], frame.shape[0])
        if self._size is None:
            self._size = size
            if self.path.suffix.lower() != ".gif":
                self._writer = self._open_cv(*size)
        elif size != self._size:
            raise InputError(
                f"video frames must all be {self._size[0]}x{self._size[1]}, got {size[0]}x{size[1]}"
            )
        if self._writer is not None:
            self._writer.write(np.ascontiguousarray(frame[:, :, ::-1]))  # OpenCV wants BGR
        else:
            from PIL import Image

            self._gif.append(Image.fromarray(frame).convert("P", palette=Image.Palette.ADAPTIVE))
        self.frames += 1

    def close(self) -> None:
        """Finish the file (a video without frames writes nothing)."""
        if self._writer is not None:
            self._writer.release()
            self._writer = None
        if self._gif:
            self._gif[0].save(
                self.path, save_all=True, append_images=self._gif[1:], duration=round(1000 / self.fps), loop=0
            )
            self._gif = []


def count_frames(path: str | Path) -> int:
    """Frames in a video written by :class:`VideoWriter` (decoded one by one, not trusted from the header).

    A GIF stores a run of identical frames once, for their summed duration (Pillow merges them), so it can
    hold fewer frames than were written; MP4 and AVI keep every frame.
    """
    path = Path(path)
    if path.suffix.lower() == ".gif":
        from PIL import Image

        with Image.open(path) as image:
            return int(getattr(image, "n_frames", 1))
    import cv2

    capture = cv2.VideoCapture(str(path))
    frames = 0
    while capture.grab():
        frames += 1
    capture.release()
    return frames


@dataclass(frozen=True)
class SheetRow:
    """One attempt on the contact sheet: its first and last frames and a caption."""

    first: np.ndarray
    last: np.ndarray
    caption: str
    success: bool


def contact_sheet(rows: Sequence[SheetRow], path: str | Path, *, caption_height: int = 22) -> Path:
    """A PNG with one row per attempt (first frame | last frame) under a caption coloured by the outcome;
    a caption longer than the row is wrapped onto more lines (``caption_height`` [px] is one line's band)."""
    import textwrap

    from PIL import Image, ImageDraw

    if not rows:
        raise InputError("a contact sheet needs at least one attempt")
    height, width = rows[0].first.shape[:2]
    measure = ImageDraw.Draw(Image.new("RGB", (1, 1)))
    per_line = max(10, int((2 * width - 12) // max(measure.textlength("x"), 1.0)))
    captions = [textwrap.wrap(row.caption, per_line) or [""] for row in rows]
    line_height = caption_height - 8
    bands = [caption_height + (len(lines) - 1) * line_height for lines in captions]
    sheet = Image.new("RGB", (2 * width, sum(bands) + len(rows) * height), (255, 255, 255))
    draw = ImageDraw.Draw(sheet)
    top = 0
    for row, lines, band in zip(rows, captions, bands, strict=True):
        color = SUCCESS_COLOR if row.success else FAILURE_COLOR
        draw.rectangle([0, top, 2 * width, top + band - 1], fill=color)
        for i, line in enumerate(lines):
            draw.text((6, top + 5 + i * line_height), line, fill=(255, 255, 255))
        for j, frame in enumerate((row.first, row.last)):
            image = Image.fromarray(np.asarray(frame, dtype=np.uint8))
            if image.size != (width, height):
                image = image.resize((width, height))
            sheet.paste(image, (j * width, top + band))
            draw.text((j * width + 6, top + band + 4), ("start", "end")[j], fill=(255, 255, 255))
        top += band + height
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    sheet.save(path, compress_level=SHEET_PNG_LEVEL)  # zlib level 1: a third of the default's time
    return path
