"""``toolmacgyver doctor``: check the environment a user actually has, and say how to fix what is wrong.

Each check returns a :class:`Check` (a result, never an exception): the installed versions against the pins in
the package metadata, the MuJoCo OpenGL backend and offscreen rendering, and a robosuite scene with Panda and
with Sawyer that loads, steps and moves its first joint. One rendered frame lands in ``logs/doctor.png``.
"""

from __future__ import annotations

import contextlib
import gc
import os
import sys
import time
import warnings
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from importlib import metadata
from pathlib import Path
from typing import Literal

import numpy as np

from ._gl import unknown_backend

#: A rendered frame whose pixels all lie within this many grey levels of their mean counts as blank.
BLANK_IMAGE_SPREAD = 2.0
#: A first arm joint that moves less than this [rad] under a lateral command is blocked (the Sawyer trap).
MIN_JOINT0_MOTION = 0.05

Status = Literal["ok", "fail"]


@dataclass(frozen=True)
class Check:
    """The outcome of one check: what was checked, whether it passed, and how to fix it if not."""

    name: str
    status: Status
    detail: str
    fix: str = ""
    seconds: float = 0.0

    @property
    def ok(self) -> bool:
        return self.status == "ok"


def _timed(name: str, function: Callable[[], tuple[Status, str, str]]) -> Check:
    start = time.perf_counter()
    status, detail, fix = function()
    return Check(name, status, detail, fix, time.perf_counter() - start)


def pinned_requirements() -> list[tuple[str, str]]:
    """The (distribution, specifier) pairs toolmacgyver was installed with, from its package metadata."""
    from packaging.requirements import Requirement

    pairs = []
    for line in metadata.requires("toolmacgyver") or []:
        requirement = Requirement(line)
        if requirement.marker is not None and not requirement.marker.evaluate({"extra": ""}):
            continue  # the test extra
        pairs.append((requirement.name, str(requirement.specifier)))
    return pairs


def check_versions() -> Check:
    from packaging.specifiers import SpecifierSet

    def run() -> tuple[Status, str, str]:
        problems, seen = [], []
        for name, specifier in pinned_requirements():
            try:
                version = metadata.version(name)
            except metadata.PackageNotFoundError:
                problems.append(f"{name} is not installed (needs {specifier or 'any version'})")
                continue
            if specifier and version not in SpecifierSet(specifier):
                problems.append(f"{name} {version} does not satisfy {specifier}")
            seen.append(f"{name} {version}")
        if problems:
            return (
                "fail",
                "; ".join(problems),
                "reinstall the pinned set: pip install -e . (or: make clean-venv demo)",
            )
        return "ok", ", ".join(seen), ""

    return _timed("package versions", run)


def check_rendering() -> Check:
    def run() -> tuple[Status, str, str]:
        backend = os.environ.get("MUJOCO_GL", "")
        unknown = unknown_backend()
        if unknown is not None:
            return "fail", *unknown
        if backend.lower() in ("disable", "disabled", "off", "false", "0"):
            return "fail", f"MUJOCO_GL={backend} disables rendering", "unset MUJOCO_GL or set MUJOCO_GL=egl"
        failure = None
        with _half_made_contexts_kept_quiet(), warnings.catch_warnings(record=True) as said:
            warnings.simplefilter("always")  # GLFW warns (no DISPLAY) before it fails: part of this result
            try:
                rgb, depth = _render_probe()
            except Exception as error:  # any backend failure is this check's result, reported with its cause
                failure = f"{type(error).__name__}: {error}"
        if failure is not None and said:
            failure += f" (after: {str(said[0].message).strip()})"
        if failure is not None:
            return (
                "fail",
                f"offscreen rendering with MUJOCO_GL={backend} failed: {failure}",
                _rendering_fix(backend),
            )
        if np.ptp(rgb) <= BLANK_IMAGE_SPREAD or not np.isfinite(depth).all():
            return "fail", "offscreen rendering produced a blank image", "check the OpenGL drivers (Mesa)"
        return "ok", f"MUJOCO_GL={backend}, a 64x48 RGB and depth frame rendered", ""

    return _timed("offscreen rendering", run)


def _render_probe() -> tuple[np.ndarray, np.ndarray]:
    """A 64x48 RGB and depth frame of a lit sphere: offscreen rendering works if this does."""
    import mujoco

    model = mujoco.MjModel.from_xml_string(
        '<mujoco><worldbody><light pos="0 0 2"/><geom type="sphere" size=".1"/></worldbody></mujoco>'
    )
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    return _render(model, data, camera=-1, width=64, height=48)


@contextlib.contextmanager
def _half_made_contexts_kept_quiet():
    """A GL context whose creation failed (OSMesa without its library) raises again when it is collected
    ("Exception ignored in GLContext.__del__", a traceback on stderr): collect it here, silently; the
    failure itself is the check's result."""
    previous = sys.unraisablehook
    sys.unraisablehook = lambda unraisable: None
    try:
        yield
    finally:
        gc.collect()
        sys.unraisablehook = previous


def _rendering_fix(backend: str) -> str:
    """What to do when offscreen rendering with ``backend`` failed (never the backend that just failed)."""
    egl = (
        "MUJOCO_GL=egl (Mesa's llvmpipe works without a GPU; Debian packages libegl1 libegl-mesa0 "
        "libgl1-mesa-dri)"
    )
    if backend.lower() == "egl":
        return f"install EGL for {egl}, or use MUJOCO_GL=osmesa with libosmesa6 installed"
    return f"on a machine without a display use {egl}"


def require_rendering() -> None:
    """Raise :class:`~toolmacgyver.errors.EnvironmentProblem` with the fix when offscreen rendering does not
    work (a build cannot perceive without it): the check ``toolmacgyver doctor`` makes, before a build starts."""
    from .errors import EnvironmentProblem

    check = check_rendering()
    if not check.ok:
        raise EnvironmentProblem(f"{check.detail}; fix: {check.fix}" if check.fix else check.detail)


def _render(model, data, *, camera, width: int, height: int) -> tuple[np.ndarray, np.ndarray]:
    """RGB (H, W, 3) uint8 and metric depth (H, W) [m] of one camera, robosuite's visual geoms only."""
    import mujoco

    renderer = mujoco.Renderer(model, height, width)
    try:
        option = mujoco.MjvOption()
        if model.ngeom and (model.geom_group == 1).any():
            option.geomgroup[:] = 0
            option.geomgroup[1] = 1  # robosuite shows group 1 (visual) and hides group 0 (collision)
        renderer.update_scene(data, camera=camera, scene_option=option)
        rgb = renderer.render().copy()
        renderer.enable_depth_rendering()
        renderer.update_scene(data, camera=camera, scene_option=option)
        depth = renderer.render().copy()
    finally:
        renderer.close()
    return rgb, depth


def check_robot_scene(robot: str, frames: dict[str, np.ndarray]) -> Check:
    """Load robosuite's Lift task with ``robot``, step it with a lateral motion, render one frame."""

    def run() -> tuple[Status, str, str]:
        try:
            import robosuite

            from .sim.boundary import mj_data, mj_model  # importing sim applies the Sawyer fixes

            env = robosuite.make(
                "Lift",
                robots=robot,
                has_renderer=False,
                has_offscreen_renderer=False,
                use_camera_obs=False,
                hard_reset=False,
                horizon=1000,
            )
        except Exception as error:  # a scene that cannot be built is this check's result
            return (
                "fail",
                f"robosuite could not build Lift with {robot}: {type(error).__name__}: {error}",
                "reinstall the pinned set (robosuite==1.5.1, mujoco==3.9.0); see README, 'Set up'",
            )
        try:
            env.reset()
            arm = env.robots[0]
            q_start = env.sim.data.qpos[arm._ref_joint_pos_indexes].copy()
            action = np.zeros(env.action_dim)
            action[1] = 0.6  # move the gripper sideways: the first joint must turn
            for _ in range(15):
                env.step(action)
            moved = float(abs(env.sim.data.qpos[arm._ref_joint_pos_indexes][0] - q_start[0]))
            rgb, depth = _render(
                mj_model(env.sim), mj_data(env.sim), camera="frontview", width=320, height=240
            )
        finally:
            env.close()
        frames[robot] = rgb
        if moved < MIN_JOINT0_MOTION:
            return (
                "fail",
                f"{robot}'s first joint moved only {moved:.3f} rad under a lateral command",
                "import toolmacgyver.sim before robosuite.make (it frees Sawyer's blocked right_j0)",
            )
        if np.ptp(rgb) <= BLANK_IMAGE_SPREAD or not (depth > 0).any():
            return "fail", f"the {robot} frame rendered blank", "check offscreen rendering (MUJOCO_GL)"
        return "ok", f"Lift with {robot} loads and steps; joint 0 moved {moved:.2f} rad", ""

    return _timed(f"robosuite scene ({robot})", run)


def run_checks(
    *, robots: tuple[str, ...] = ("Panda", "Sawyer"), frame_path: Path | None = None
) -> Iterator[Check]:
    """Run every check in order, yielding each result as soon as it is known.

    The robot scenes are skipped (reported as failed) when rendering does not work, since they render a frame.
    ``frame_path``: where the rendered frames go, side by side, as a PNG (``None``: not written).
    """
    yield check_versions()
    rendering = check_rendering()
    yield rendering
    if not rendering.ok:
        for robot in robots:
            yield Check(
                f"robosuite scene ({robot})",
                "fail",
                "skipped: offscreen rendering does not work",
                "fix offscreen rendering first",
            )
        return
    frames: dict[str, np.ndarray] = {}
    for robot in robots:
        yield check_robot_scene(robot, frames)
    if frame_path is not None and frames:
        from PIL import Image

        frame_path.parent.mkdir(parents=True, exist_ok=True)
        Image.fromarray(np.concatenate([frames[r] for r in robots if r in frames], axis=1)).save(frame_path)
