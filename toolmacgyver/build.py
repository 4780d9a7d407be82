"""The build-and-test loop (paper, sections V.C and VI): perceive -> segment -> fit -> rank -> build -> test.

The robot looks at the table with the scenario's RGB-D cameras, segments the parts, fits superquadrics to
them and to the reference tool's components, and ranks every ordered assignment (Algorithms 1 and 2). Then,
construction by construction in rank order, it puts the scene back to its initial state, really builds the
tool with the arm (pick the handle, bring its magnet to the action part lying on the table until they
engage) and tests it on the task with the tool still in hand. It stops at the first success or after
``max_attempts``. With unknown attachments each construction is tried at its candidate attachment points P,
one attempt each, as the paper does.

Every attempt is one JSON line in ``<out>/attempts.jsonl``, written and flushed as it ends, so an interrupted
run keeps every finished attempt; ``summary.json`` follows at the end.
"""

from __future__ import annotations

import json
import math
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any, Literal

import numpy as np

from .errors import InputError

AttachmentMode = Literal["known", "unknown"]
#: The grip site waits here while the camera looks: above the robot's side of the table, out of view [m],
#: relative to the table top's centre.
PARK_OFFSET = (-0.36, 0.0, 0.45)
#: Points sampled on each reference component for fitting and alignment.
REFERENCE_POINTS = 2000
#: Neighbours used to estimate the outward surface normal at a candidate attachment point.
NORMAL_NEIGHBOURS = 30


@dataclass(frozen=True)
class BuildOptions:
    """How to run a build.

    Attributes
    ----------
    robot : str
        ``"Panda"`` or ``"Sawyer"``.
    attachments : "known" or "unknown"
        Whether the planner knows where the magnets are (paper, section V.B).
    seed : int
        Seeds the part placements, the segmentation's RANSAC and the fits.
    max_attempts : int or None
        Attempts before giving up; the scenario's ``[build] max_attempts`` when None.
    out_dir : Path
        Where ``attempts.jsonl`` and ``summary.json`` go.
    """

    robot: str = "Panda"
    attachments: AttachmentMode = "known"
    seed: int = 0
    max_attempts: int | None = None
    out_dir: Path = Path("logs/build")

    def __post_init__(self) -> None:
        if self.robot not in ("Panda", "Sawyer"):
            raise InputError(f"robot must be 'Panda' or 'Sawyer', got {self.robot!r}")
        if self.attachments not in ("known", "unknown"):
            raise InputError(f"attachments must be 'known' or 'unknown', got {self.attachments!r}")
        if self.max_attempts is not None and (
            not isinstance(self.max_attempts, int) or self.max_attempts < 1
        ):
            raise InputError(f"max_attempts must be a positive integer, got {self.max_attempts!r}")


@dataclass
class Attempt:
    """One construction really built and tested: what was tried, what happened, why, how long it took."""

    index: int
    construction: tuple[str, ...]
    rank: int
    plan: int
    e_const: float
    attachment: dict[str, Any]
    success: bool
    reason: str
    stages: list[dict[str, Any]] = field(default_factory=list)
    events: list[dict[str, Any]] = field(default_factory=list)
    peak_loads: dict[str, float] = field(default_factory=dict)
    seconds: dict[str, float] = field(default_factory=dict)

    def to_dict(self) -> dict[str, Any]:
        record = asdict(self)
        record["construction"] = list(self.construction)
        record["e_const"] = _json_float(self.e_const)
        return _jsonable(record)


@dataclass
class BuildReport:
    """The outcome of :func:`run_build`: the ranking, every attempt in order, and where the logs are."""

    scenario: str
    robot: str
    attachments: AttachmentMode
    seed: int
    ranking: Any
    perception: Any
    attempts: list[Attempt]
    log_path: Path
    summary_path: Path
    seconds: dict[str, float]

    @property
    def success(self) -> bool:
        return any(a.success for a in self.attempts)

    @property
    def constructions_tried(self) -> int:
        return len({a.construction for a in self.attempts})

    def summary(self) -> dict[str, Any]:
        return _jsonable(
            {
                "scenario": self.scenario,
                "robot": self.robot,
                "attachments": self.attachments,
                "seed": self.seed,
                "success": self.success,
                "attempts": [
                    {
                        "construction": list(a.construction),
                        "rank": a.rank,
                        "plan": a.plan,
                        "success": a.success,
                        "reason": a.reason,
                        "seconds": a.seconds,
                    }
                    for a in self.attempts
                ],
                "constructions_tried": self.constructions_tried,
                "configurations": int(self.ranking.n_configurations) if self.ranking is not None else None,
                "ranking": [
                    _construction_row(c) for c in (self.ranking[:10] if self.ranking is not None else [])
                ],
                "log": str(self.log_path),
                "summary": str(self.summary_path),
                "seconds": self.seconds,
            }
        )


# -- the loop ----------------------------------------------------------------------------------------------


def run_build(
    scenario,
    options: BuildOptions = BuildOptions(),
    *,
    on_ranking: Callable[[Any], None] | None = None,
    on_attempt: Callable[[Attempt], None] | None = None,
    on_perception: Callable[[Any, Any], None] | None = None,
    on_attempt_start: Callable[[int, Any], None] | None = None,
    env=None,
) -> BuildReport:
    """Perceive, rank, then build and test constructions in rank order until one succeeds.

    Parameters
    ----------
    scenario : str, Path or Scenario
        A scenario name in ``tasks/``, a spec path, or a loaded spec.
    options : BuildOptions
    on_perception : callable, optional
        Called as ``on_perception(env, perception)`` once the parts are seen (env: the live environment).
    on_ranking, on_attempt : callable, optional
        Called with the ranking once it is known, and with each attempt as it ends (after it is logged).
    on_attempt_start : callable, optional
        Called as ``on_attempt_start(index, construction)`` before an attempt resets the scene.
    env : ToolConstructionEnv, optional
        An environment made with the MINK_ARM_IK controller for ``options.robot`` (made here when None).
    """
    from . import planner
    from .control import Arm
    from .scenario import Scenario, load_scenario
    from .sim.perception import perceive

    spec = scenario if isinstance(scenario, Scenario) else load_scenario(scenario)
    timings: dict[str, float] = {}
    start = clock = time.perf_counter()

    def lap(stage: str) -> None:
        nonlocal clock
        now = time.perf_counter()
        timings[stage] = round(now - clock, 3)
        clock = now

    options.out_dir.mkdir(parents=True, exist_ok=True)
    log_path, summary_path = options.out_dir / "attempts.jsonl", options.out_dir / "summary.json"
    log_path.write_text("")
    owns_env = env is None
    env = env if env is not None else make_build_env(spec, options)
    try:
        _reset_scene(env, options.seed)
        arm = Arm(env)
        _park(env, arm)
        lap("setup")
        rng = np.random.default_rng(options.seed)
        seen = perceive(env, rng=rng)
        if not seen.ok:
            raise InputError(
                f"perception found {len(seen.segmentation.parts)} clusters ({seen.segmentation.status}); named "
                f"{sorted(seen.clouds)} of parts {sorted(env.parts)}: check the camera and the part placements"
            )
        lap("perceive")
        if on_perception is not None:
            on_perception(env, seen)
        reference = reference_components(spec, rng=rng)
        attachments = known_attachments(env) if options.attachments == "known" else None
        ranking = planner.rank(reference, seen.clouds, attachments=attachments, rng=rng)
        lap("rank")
        if on_ranking is not None:
            on_ranking(ranking)
        limit = options.max_attempts or spec.build.max_attempts
        attempts: list[Attempt] = []
        with log_path.open("a") as log:
            for rank_index, construction in enumerate(ranking):
                if not math.isfinite(construction.e_const) or len(attempts) >= limit:
                    break  # the rest have a part without magnets (e_att = inf): nothing to attach
                plans = construction.plans if options.attachments == "unknown" else construction.plans[:1]
                for plan_index, plan in enumerate(plans):
                    if len(attempts) >= limit:
                        break
                    if on_attempt_start is not None:
                        on_attempt_start(len(attempts), construction)
                    attempt = _attempt(
                        env,
                        arm,
                        spec,
                        options,
                        seen,
                        construction,
                        plan,
                        rank_index,
                        plan_index,
                        len(attempts),
                    )
                    attempts.append(attempt)
                    log.write(json.dumps(attempt.to_dict()) + "\n")
                    log.flush()
                    if on_attempt is not None:
                        on_attempt(attempt)
                    if attempt.success:
                        break
                if attempts and attempts[-1].success:
                    break
        lap("build_and_test")
        timings["total"] = round(time.perf_counter() - start, 3)
        report = BuildReport(
            spec.name,
            options.robot,
            options.attachments,
            options.seed,
            ranking,
            seen,
            attempts,
            log_path,
            summary_path,
            timings,
        )
        summary_path.write_text(json.dumps(report.summary(), indent=2))
        return report
    finally:
        if owns_env:
            env.close()


def make_build_env(spec, options: BuildOptions):
    """A tool-construction environment for ``spec`` driven by the MINK_ARM_IK controller of ``options.robot``."""
    import robosuite

    from .control import load_controller_config

    return robosuite.make(
        "ToolConstructionEnv",
        robots=options.robot,
        scenario=spec,
        seed=options.seed,
        controller_configs=load_controller_config(options.robot),
    )


def _reset_scene(env, seed: int) -> None:
    """The scene's initial state: the same seeded placements every time (the paper puts the parts back)."""
    env.rng = np.random.default_rng(seed)
    env.reset()


def _park(env, arm) -> None:
    """Move the grip site above the robot's side of the table, out of the overhead camera's view."""
    from .control import Pose, move_to

    target = np.asarray(env.table_offset) + np.asarray(PARK_OFFSET)
    move_to(env, Pose(target, arm.site_pose.quat_wxyz), arm=arm)


def reference_components(spec, *, rng: np.random.Generator) -> list[np.ndarray]:
    """Point clouds (n, 3) [m] of the reference tool's components, grasp part first (the paper's R)."""
    from .tools import TOOLS, load_mesh, make_tool

    if spec.reference_tool in TOOLS:
        tool = make_tool(spec.reference_tool, **dict(spec.reference_params))
        components = [tool.component_points(i, REFERENCE_POINTS, rng) for i in range(tool.m)]
    else:
        from .segmentation import segment_mesh

        mesh = load_mesh(spec.resolve(spec.reference_tool))
        segmentation = segment_mesh(mesh, 2, rng=rng)
        components = [np.asarray(c.sample(REFERENCE_POINTS)) for c in segmentation.components]
    grasp = spec.grasp_component
    return [components[grasp], *(c for i, c in enumerate(components) if i != grasp)]


def known_attachments(env) -> dict[str, list]:
    """The magnets of every part as planner attachments, in the world frame of the perceived clouds.

    A real robot would look these up in a library of part attachment points (paper, section V) and place
    them with the part's estimated pose; here the part poses come from the simulator.
    """
    from .planner import Attachment

    data, model = env.sim.data._data, env.sim.model._model
    attachments: dict[str, list] = {}
    for pid, part in env.parts.items():
        entries = []
        for k, (site, magnet) in enumerate(zip(part.magnet_sites, part.spec.magnets, strict=True)):
            sid = model.site(site).id
            entries.append(
                Attachment(
                    part=pid,
                    position=data.site_xpos[sid].copy(),
                    axis=data.site_xmat[sid].reshape(3, 3)[:, 2].copy(),
                    polarity=magnet.polarity,
                    strength=magnet.strength,
                    name=f"{pid}{k}",
                )
            )
        if entries:
            attachments[pid] = entries
    return attachments


# -- one attempt -------------------------------------------------------------------------------------------


def _attempt(
    env, arm, spec, options, seen, construction, plan, rank: int, plan_index: int, index: int
) -> Attempt:
    """Reset the scene, build ``construction`` by ``plan`` and test it.

    The robot picks the grasp part (the handle, r1) at its middle, brings its attachment point to the action
    part lying on the table until the magnets engage, and tests the tool without letting go: a handle hanging
    from its magnet by its own weight loads an 8 N joint with about 9 N, so releasing and regrasping would
    break every tool before the test.
    """
    from .control import Arm, attach, pick, skills

    started = time.perf_counter()
    handle, head = construction.parts[0], construction.parts[1]
    attempt = Attempt(
        index=index,
        construction=tuple(construction.parts),
        rank=rank,
        plan=plan_index,
        e_const=construction.e_const,
        attachment={},
        success=False,
        reason="",
    )
    _reset_scene(env, options.seed)
    arm = Arm(env)  # an Arm keeps the controller's last command: a fresh one after each reset
    attempt.seconds["reset"] = round(time.perf_counter() - started, 3)
    joint = plan.joints[0]  # components (0, 1): the handle and the action part
    held = _held(env, seen, handle, joint, side=0, attachments=options.attachments)
    target = _target(env, seen, head, joint, side=1, attachments=options.attachments)
    attempt.attachment = {"held_part": handle, "target_part": head, **held.describe(), **target.describe()}

    def stage(name: str, result) -> bool:
        attempt.stages.append(
            {
                "stage": name,
                "ok": result.ok,
                "reason": result.reason,
                "steps": result.steps,
                "sim_time": round(result.sim_time, 3),
            }
        )
        attempt.events.extend(dict(e) for e in result.events)
        for pair, load in dict(result.details).get("peak_loads", {}).items():
            attempt.peak_loads[str(pair)] = max(attempt.peak_loads.get(str(pair), 0.0), float(load))
        if not result.ok:
            attempt.reason = f"{name}: {result.reason}"
        return result.ok

    clock = time.perf_counter()
    built = stage("pick", pick(env, handle, arm=arm)) and stage(
        "attach",
        attach(env, handle, held.point, head, target.point, target.axis, held_axis=held.axis, arm=arm),
    )
    attempt.seconds["build"] = round(time.perf_counter() - clock, 3)
    if built:
        clock = time.perf_counter()
        attempt.success = stage(spec.task, skills.TESTS[spec.task](env, handle, arm=arm))
        attempt.seconds["test"] = round(time.perf_counter() - clock, 3)
        if attempt.success:
            attempt.reason = "ok"
    attempt.seconds["total"] = round(time.perf_counter() - started, 3)
    return attempt


@dataclass(frozen=True)
class _AttachPoint:
    """Where one side of a joint attaches: a magnet index (known) or a point and outward axis (unknown)."""

    part: str
    point: Any
    axis: np.ndarray | None
    role: str

    def describe(self) -> dict[str, Any]:
        if isinstance(self.point, int | np.integer):
            return {f"{self.role}_magnet": int(self.point)}
        return {
            f"{self.role}_point": np.asarray(self.point).tolist(),
            f"{self.role}_axis": None if self.axis is None else np.asarray(self.axis).tolist(),
        }


def _outward_normal(cloud: np.ndarray, point: np.ndarray) -> np.ndarray:
    """The surface normal at ``point`` from its nearest cloud points, pointing away from the cloud's centre."""
    nearest = cloud[np.argsort(np.linalg.norm(cloud - point, axis=1))[:NORMAL_NEIGHBOURS]]
    normal = np.linalg.eigh(np.cov((nearest - nearest.mean(axis=0)).T))[1][:, 0]
    return normal if normal @ (point - cloud.mean(axis=0)) >= 0 else -normal


def _target(env, seen, part: str, joint, *, side: int, attachments: str) -> _AttachPoint:
    """The attachment point on the part lying on the table, in the world frame (its initial pose)."""
    if attachments == "known":
        k = joint.attachments[side]
        site = env.sim.model._model.site(env.parts[part].magnet_sites[k]).id
        data = env.sim.data._data
        return _AttachPoint(
            part, data.site_xpos[site].copy(), data.site_xmat[site].reshape(3, 3)[:, 2].copy(), "target"
        )
    point = np.asarray(joint.points_part[side])  # the part's "own frame" is the perceived world frame
    return _AttachPoint(part, point, _outward_normal(seen.clouds[part], point), "target")


def _held(env, seen, part: str, joint, *, side: int, attachments: str) -> _AttachPoint:
    """The attachment point on the part the robot carries: a magnet index, or a point in its body frame."""
    if attachments == "known":
        return _AttachPoint(part, int(joint.attachments[side]), None, "held")
    from .control import Pose

    world = np.asarray(joint.points_part[side])
    normal = _outward_normal(seen.clouds[part], world)
    position, quat_wxyz = env.part_pose(part)
    body = Pose(position, quat_wxyz)
    rotation = body.rotation
    return _AttachPoint(part, rotation.T @ (world - position), rotation.T @ normal, "held")


# -- helpers -----------------------------------------------------------------------------------------------


def _construction_row(construction) -> dict[str, Any]:
    return {
        "parts": list(construction.parts),
        "e_const": _json_float(construction.e_const),
        "e_shape": _json_float(construction.e_shape),
        "e_scale": _json_float(construction.e_scale),
        "e_ratio": _json_float(construction.e_ratio),
        "e_att": _json_float(construction.e_att),
    }


def _json_float(value: float) -> float | str:
    value = float(value)
    return value if math.isfinite(value) else ("inf" if value > 0 else "-inf" if value < 0 else "nan")


def _jsonable(value: Any) -> Any:
    if isinstance(value, dict):
        return {str(k): _jsonable(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_jsonable(v) for v in value]
    if isinstance(value, np.ndarray):
        return _jsonable(value.tolist())
    if isinstance(value, np.generic):
        return _jsonable(value.item())
    if isinstance(value, float):
        return _json_float(value)
    if isinstance(value, Path):
        return str(value)
    return value
