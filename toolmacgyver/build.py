"""The build-and-test loop (paper, sections V.C and VI): perceive -> segment -> fit -> rank -> build -> test.

The robot looks at the table with the scenario's RGB-D cameras, segments the parts, fits superquadrics to
them and to the reference tool's components, and ranks every ordered assignment (Algorithms 1 and 2). Then,
construction by construction in rank order, it puts the scene back to its initial state, really builds the
tool with the arm (pick the handle, bring its magnet to the action part lying on the table until they
engage) and tests it on the task with the tool still in hand. It stops at the first success or after
``max_attempts``. With unknown attachments each construction is tried at its candidate attachment points P,
one attempt each, as the paper does; a construction whose grasp part cannot be picked up is left after
its first attempt (the pick is the same whatever the place).

Every attempt is one JSON line in ``<out>/attempts.jsonl``, written and flushed as it ends, so an interrupted
run keeps every finished attempt; ``summary.json`` follows at the end.
"""

from __future__ import annotations

import enum
import json
import math
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, Literal

import numpy as np

from .errors import InputError

if TYPE_CHECKING:
    from .control.motions import Status

AttachmentMode = Literal["known", "unknown"]
#: The grip site waits here while the camera looks: above the robot's side of the table, out of view [m],
#: relative to the table top's centre.
PARK_OFFSET = (-0.36, 0.0, 0.45)
#: Control steps the scene settles for after parking, before the camera looks (a park that is already in
#: place steps nothing, and the parts would be seen still dropping onto the table).
SETTLE_STEPS = 10
#: Points sampled on each reference component for fitting and alignment.
REFERENCE_POINTS = 2000
#: With unknown attachments each construction takes several attempts (one per place tried), so the default
#: attempt budget is the scenario's ``max_attempts`` times this.
UNKNOWN_ATTEMPTS_FACTOR = 8
#: Unknown attachments: a face's place is the outermost cloud point within this distance [m] of the line
#: through the face's centre along its normal (see :func:`_surface`).
SURFACE_RADIUS = 0.008
#: Unknown attachments: a point P within this fraction of the largest normalised coordinate of the face it
#: is on is also offered at the neighbouring face (P near an edge).
EDGE_FRACTION = 0.75
#: Unknown attachments: a footprint whose convex hull covers at least this fraction of the disc around it is
#: round (a dish, a disc; a square covers 0.64): it has no faces, so its sides are offered every
#: RADIAL_STEP_DEG [deg] around it, starting at the first P's bearing. A magnet anywhere on the rim then lies
#: within half a step of one of them (22.5 deg at a 3 cm radius: 12 mm, inside a 15 mm capture).
ROUND_FOOTPRINT = 0.85
RADIAL_STEP_DEG = 45.0


@dataclass(frozen=True)
class BuildOptions:
    """How to run a build.

    Attributes
    ----------
    robot : str
        A robot with a MINK_ARM_IK config in ``controllers/`` (``"Panda"``, ``"Sawyer"``).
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
        from .control.controller import available_robots

        robots = available_robots()
        if self.robot not in robots:
            raise InputError(
                f"robot {self.robot!r} has no MINK_ARM_IK controller config; robots with one: {', '.join(robots)}"
            )
        if self.attachments not in ("known", "unknown"):
            raise InputError(f"attachments must be 'known' or 'unknown', got {self.attachments!r}")
        if self.max_attempts is not None and (
            not isinstance(self.max_attempts, int) or self.max_attempts < 1
        ):
            raise InputError(f"max_attempts must be a positive integer, got {self.max_attempts!r}")


@dataclass
class Attempt:
    """One construction really built and tested: what was tried, what happened, why, how long it took.

    ``physical`` is False for a construction the planner found it could not build from where the parts lie
    (no grasp, or no grasp from which the attachment is within reach): nothing moved, and it does not count
    against the attempt budget (``stage`` is ``"plan"``).

    ``status`` is the :class:`toolmacgyver.control.Status` of the stage that failed (``OK`` on success, None
    until the attempt ends) and ``stage`` its name (``"pick"``, ``"attach"``, the test's, ``"plan"``; ``""`` on
    success): code branches on those. ``reason`` is for people: ``"<stage>: <status>: <why>"``
    (``"pick: grasp failed: part A is 8.0 cm wide ..."``), or ``"ok"``.
    """

    index: int
    construction: tuple[str, ...]
    rank: int
    plan: int
    e_const: float
    attachment: dict[str, Any]
    success: bool
    reason: str
    status: Status | None = None
    stage: str = ""
    stages: list[dict[str, Any]] = field(default_factory=list)
    events: list[dict[str, Any]] = field(default_factory=list)
    peak_loads: dict[str, float] = field(default_factory=dict)
    seconds: dict[str, float] = field(default_factory=dict)
    physical: bool = True

    @classmethod
    def of(cls, construction, rank: int, plan: int, index: int, **fields) -> Attempt:
        """A not-yet-successful attempt at ``construction`` (a ranked Construction); ``fields`` as above."""
        fields = {"attachment": {}, "success": False, "reason": "", **fields}
        return cls(
            index=index,
            construction=tuple(construction.parts),
            rank=rank,
            plan=plan,
            e_const=construction.e_const,
            **fields,
        )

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
    planning: list[Attempt] = field(default_factory=list)
    interrupted: bool = False
    """The run was stopped (Ctrl-C, SIGTERM) before it ended; the report holds what had finished."""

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
                        "status": a.status,
                        "stage": a.stage,
                        "reason": a.reason,
                        "seconds": a.seconds,
                    }
                    for a in self.attempts
                ],
                "planning_failures": [
                    {
                        "construction": list(p.construction),
                        "rank": p.rank,
                        "plan": p.plan,
                        "status": p.status,
                        "reason": p.reason,
                    }
                    for p in self.planning
                ],
                "constructions_tried": self.constructions_tried,
                "configurations": int(self.ranking.n_configurations) if self.ranking is not None else None,
                "ranking": [
                    _construction_row(c) for c in (self.ranking[:10] if self.ranking is not None else [])
                ],
                "log": str(self.log_path),
                "summary": str(self.summary_path),
                "seconds": self.seconds,
                "interrupted": self.interrupted,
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
    on_planning: Callable[[Attempt], None] | None = None,
    on_stage: Callable[[str, float, str], None] | None = None,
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
    on_planning : callable, optional
        Called with each construction (place) the planner found it cannot build from where the parts lie
        (an :class:`Attempt` with ``physical=False``; it does not count against the budget).
    on_stage : callable, optional
        Called as ``on_stage(name, seconds, outcome)`` as each stage ends: ``"setup"``, ``"perceive"``,
        ``"rank"``, then ``"attempt K: pick"``, ``"attempt K: attach"`` and the test's name per attempt, with
        its wall time [s] and ``"ok"`` or the reason it failed.
    env : ToolConstructionEnv, optional
        An environment made with the MINK_ARM_IK controller for ``options.robot`` (made here when None).
    """
    from .control.motions import Status
    from .scenario import Scenario, load_scenario

    spec = scenario if isinstance(scenario, Scenario) else load_scenario(scenario)
    from .control.workspace import check_reach

    check_reach(spec, options.robot)  # a part beyond the arm: say so before minutes of setup
    timings: dict[str, float] = {}
    start = clock = time.perf_counter()

    def lap(stage: str) -> None:
        nonlocal clock
        now = time.perf_counter()
        timings[stage] = round(now - clock, 3)
        clock = now
        if on_stage is not None and stage != "build_and_test":
            on_stage(stage, timings[stage], "ok")

    options.out_dir.mkdir(parents=True, exist_ok=True)
    log_path, summary_path = options.out_dir / "attempts.jsonl", options.out_dir / "summary.json"
    log_path.write_text("")
    owns_env = env is None
    ranking = seen = None
    attempts: list[Attempt] = []
    planning: list[Attempt] = []

    def report(*, interrupted: bool = False) -> BuildReport:
        timings["total"] = round(time.perf_counter() - start, 3)
        done = BuildReport(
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
            planning,
            interrupted,
        )
        summary_path.write_text(json.dumps(done.summary(), indent=2))
        return done

    env = env if env is not None else make_build_env(spec, options)
    try:
        initial_scene(env, options.seed)
        lap("setup")
        rng = np.random.default_rng(options.seed)
        seen = look(env, rng=rng)
        lap("perceive")
        if on_perception is not None:
            on_perception(env, seen)
        ranking = rank_seen(spec, env, seen, options.attachments, rng=rng)
        lap("rank")
        if on_ranking is not None:
            on_ranking(ranking)
        limit = options.max_attempts or spec.build.max_attempts * (
            UNKNOWN_ATTEMPTS_FACTOR if options.attachments == "unknown" else 1
        )
        with log_path.open("a") as log:
            for rank_index, construction in enumerate(ranking):
                if not math.isfinite(construction.e_const) or len(attempts) >= limit:
                    break  # the rest have a part without magnets (e_att = inf): nothing to attach
                places = _places(env, seen, construction, options.attachments)
                for plan_index, (held, target) in enumerate(places):
                    if len(attempts) >= limit:
                        break
                    grasp, refusal = _plan_attempt(
                        env, options, construction, held, target, rank_index, plan_index, len(attempts)
                    )
                    if refusal is not None:
                        planning.append(refusal)
                        log.write(json.dumps(refusal.to_dict()) + "\n")
                        log.flush()
                        if on_planning is not None:
                            on_planning(refusal)
                        if refusal.status is Status.GRASP_FAILED:
                            break  # the part cannot be held: no place of this construction can be built
                        continue
                    if on_attempt_start is not None:
                        on_attempt_start(len(attempts), construction)
                    attempt = _attempt(
                        env,
                        spec,
                        options,
                        construction,
                        held,
                        target,
                        rank_index,
                        plan_index,
                        len(attempts),
                        grasp=grasp,
                        on_stage=on_stage,
                    )
                    log.write(json.dumps(attempt.to_dict()) + "\n")
                    log.flush()
                    attempts.append(attempt)
                    if on_attempt is not None:
                        on_attempt(attempt)
                    if attempt.success or attempt.stage == "pick":
                        break  # a pick does not depend on the place: the other places would fail the same way
                if attempts and attempts[-1].success:
                    break
        lap("build_and_test")
        return report()
    except KeyboardInterrupt:  # Ctrl-C, or SIGTERM through the CLI: keep what finished, then stop
        report(interrupted=True)
        raise
    finally:
        if owns_env:
            env.close()


def initial_scene(env, seed: int) -> None:
    """Put the scene in its initial state for ``seed`` and park the arm out of the cameras' view."""
    from .control import Arm

    _reset_scene(env, seed)
    _park(env, Arm(env))


def look(env, *, rng: np.random.Generator):
    """The parts as the scenario's cameras see them now (:func:`toolmacgyver.sim.perception.perceive`).

    Raises
    ------
    InputError
        When a part is not found or the clusters cannot be named, with what was found.
    """
    from .sim.perception import perceive

    seen = perceive(env, rng=rng)
    if not seen.ok:
        missing = f"did not find part(s) {', '.join(seen.missing)}; " if seen.missing else ""
        raise InputError(
            f"perception {missing}found {len(seen.segmentation.parts)} clusters "
            f"({seen.segmentation.status}); named {sorted(seen.clouds)} of parts {sorted(env.parts)}: "
            "check the camera and the part placements"
        )
    return seen


def rank_seen(spec, env, seen, attachments: AttachmentMode, *, rng: np.random.Generator):
    """Rank every construction of the perceived parts against the reference tool (Algorithms 1 and 2);
    with known attachments the magnets are read from ``env`` (see :func:`known_attachments`)."""
    from . import planner

    reference = reference_components(spec, rng=rng)
    told = known_attachments(env) if attachments == "known" else None
    return planner.rank(reference, seen.clouds, attachments=told, rng=rng)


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
    for _ in range(SETTLE_STEPS):  # the parts are placed a little above the table: let them land first
        arm.step(arm.commanded_pose)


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

    data, model = env.mj_data, env.mj_model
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
    env,
    spec,
    options,
    construction,
    held: _AttachPoint,
    target: _AttachPoint,
    rank: int,
    plan_index: int,
    index: int,
    *,
    grasp=None,
    on_stage: Callable[[str, float, str], None] | None = None,
) -> Attempt:
    """Reset the scene, build ``construction`` joining ``held`` (on the grasp part) to ``target`` (on the
    action part) and test it. ``grasp``: the pick's grasps (from :func:`_plan_attempt`; the pick plans its
    own when None).

    The robot picks the grasp part (the handle, r1) at its middle, brings its attachment point to the action
    part lying on the table until the magnets engage, and tests the tool without letting go: a handle hanging
    from its magnet by its own weight loads an 8 N joint with about 9 N, so releasing and regrasping would
    break every tool before the test.
    """
    from .control import Arm, Status, attach, pick, skills

    started = time.perf_counter()
    handle, head = construction.parts[0], construction.parts[1]
    attempt = Attempt.of(construction, rank, plan_index, index)
    _reset_scene(env, options.seed)
    arm = Arm(env)  # an Arm keeps the controller's last command: a fresh one after each reset
    attempt.seconds["reset"] = round(time.perf_counter() - started, 3)
    held = held.in_body_frame(env)  # the part's pose now: the scene's initial one
    attempt.attachment = {"held_part": handle, "target_part": head, **held.describe(), **target.describe()}
    target = target.in_world(env)  # read after the reset: the last attempt may have moved the part
    attempt.attachment.update(target.describe())

    def stage(name: str, result) -> bool:
        nonlocal last
        now = time.perf_counter()
        if on_stage is not None:
            on_stage(f"attempt {index + 1}: {name}", now - last, result.message)
        last = now
        details = dict(result.details)
        attempt.stages.append(
            {
                "stage": name,
                "ok": result.ok,
                "status": result.status.value,
                "reason": result.reason,
                "steps": result.steps,
                "sim_time": round(result.sim_time, 3),
                # what the motion measured: beans carried, the nail's depth, the heading used ...
                "details": {k: v for k, v in details.items() if k != "peak_loads"},
            }
        )
        attempt.events.extend(dict(e) for e in result.events)
        for pair, load in details.get("peak_loads", {}).items():
            attempt.peak_loads[str(pair)] = max(attempt.peak_loads.get(str(pair), 0.0), float(load))
        if not result.ok:
            attempt.status, attempt.stage, attempt.reason = result.status, name, f"{name}: {result.message}"
        return result.ok

    clock = last = time.perf_counter()
    built = stage("pick", pick(env, handle, grasp=grasp, arm=arm)) and stage(
        "attach",
        attach(env, handle, held.point, head, target.point, target.axis, held_axis=held.axis, arm=arm),
    )
    attempt.seconds["build"] = round(time.perf_counter() - clock, 3)
    if built:
        clock = time.perf_counter()
        attempt.success = stage(spec.task, skills.TESTS[spec.task](env, handle, arm=arm))
        attempt.seconds["test"] = round(time.perf_counter() - clock, 3)
        if attempt.success:
            attempt.status, attempt.reason = Status.OK, "ok"
    attempt.seconds["total"] = round(time.perf_counter() - started, 3)
    return attempt


def _plan_attempt(
    env,
    options,
    construction,
    held: _AttachPoint,
    target: _AttachPoint,
    rank: int,
    plan_index: int,
    index: int,
):
    """Plan an attempt on the scene's initial state without moving: ``(grasp, None)`` with the grasps of the
    handle from which the attachment is within reach (:func:`toolmacgyver.control.plan_pick_for_attach`),
    or ``(None, refusal)``, a non-physical :class:`Attempt` saying why it cannot be built from here."""
    from .control import Arm, plan_pick_for_attach

    started = time.perf_counter()
    _reset_scene(env, options.seed)
    held, target = held.in_body_frame(env), target.in_world(env)
    handle = construction.parts[0]
    grasp = plan_pick_for_attach(
        env, handle, held.point, target.point, target.axis, held_axis=held.axis, arm=Arm(env)
    )
    if grasp.ok:
        return grasp, None
    refusal = Attempt.of(
        construction,
        rank,
        plan_index,
        index,
        attachment={
            "held_part": handle,
            "target_part": construction.parts[1],
            **held.describe(),
            **target.describe(),
        },
        reason=f"plan: {grasp.message}",
        status=grasp.status,
        stage="plan",
        seconds={"plan": round(time.perf_counter() - started, 3)},
        physical=False,
    )
    return None, refusal


@dataclass(frozen=True)
class _AttachPoint:
    """Where one side of a joint attaches: a magnet index (known) or a point and outward axis (unknown)."""

    part: str
    point: Any
    axis: np.ndarray | None
    role: str

    def in_body_frame(self, env) -> _AttachPoint:
        """A world point and axis (unknown attachments) in the body frame of ``self.part`` at its pose now;
        a magnet index (known attachments) as it is."""
        if isinstance(self.point, int | np.integer):
            return self
        from .control import Pose

        position, quat_wxyz = env.part_pose(self.part)
        rotation = Pose(position, quat_wxyz).rotation
        axis = None if self.axis is None else rotation.T @ self.axis
        return _AttachPoint(self.part, rotation.T @ (np.asarray(self.point) - position), axis, self.role)

    def in_world(self, env) -> _AttachPoint:
        """A magnet index (known attachments) as its world point and outward axis in the scene now; a world
        point (unknown attachments) as it is."""
        if not isinstance(self.point, int | np.integer):
            return self
        data = env.mj_data
        site = env.mj_model.site(env.parts[self.part].magnet_sites[int(self.point)]).id
        return _AttachPoint(
            self.part, data.site_xpos[site].copy(), data.site_xmat[site].reshape(3, 3)[:, 2].copy(), self.role
        )

    def describe(self) -> dict[str, Any]:
        if isinstance(self.point, int | np.integer):
            return {f"{self.role}_magnet": int(self.point)}
        return {
            f"{self.role}_point": np.asarray(self.point).tolist(),
            f"{self.role}_axis": None if self.axis is None else np.asarray(self.axis).tolist(),
        }


def _places(env, seen, construction, attachments: str) -> list[tuple[_AttachPoint, _AttachPoint]]:
    """Where to join the construction's grasp part (held) to its action part (target), in the order to try.

    Known attachments: the magnets the ranking chose (one place). Unknown attachments (paper, section V.B):
    the candidate attachment points P of every alignment, in the planner's order. A magnet has to sit flat
    on a face, so each P is offered at the centre of the face of the part that P is on (and of the
    neighbouring face too when P is near an edge, see :data:`EDGE_FRACTION`), facing out of it, on the
    part's own surface (:func:`_surface`); after every P, the action part's other faces, nearest the first P
    first. The faces are those of the part's upright bounding box: the parts lie on the table, so their sides
    are vertical and the box follows the cloud's footprint (:func:`_upright_box`); the bottom faces the table
    and is never offered. Each pair of faces is tried once.
    """
    if attachments == "known":
        joint = construction.plans[0].joints[0]  # components (0, 1): the handle and the action part
        held_part, target_part = construction.parts[0], construction.parts[1]
        return [
            (
                _AttachPoint(held_part, int(joint.attachments[0]), None, "held"),
                _AttachPoint(target_part, int(joint.attachments[1]), None, "target"),
            )
        ]
    places, tried = [], set()
    parts = construction.parts[:2]
    first = [np.asarray(construction.plans[0].joints[0].points_part[side]) for side in (0, 1)]
    boxes = {part: _upright_box(seen.clouds[part], toward=first[side]) for side, part in enumerate(parts)}
    for plan in [*construction.plans, None]:
        sides = []
        for side, role in ((0, "held"), (1, "target")):
            part = parts[side]
            if plan is not None:
                faces = _faces_near(boxes[part], np.asarray(plan.joints[0].points_part[side]))
            elif role == "held":
                faces = _faces_near(boxes[part], first[side])
            else:  # then every other face of the action part, nearest the first P first
                faces = sorted(_all_faces(boxes[part]), key=lambda f: np.linalg.norm(f[1] - first[side]))
            sides.append(
                [
                    (key, _AttachPoint(part, _surface(seen.clouds[part], point, normal), normal, role))
                    for key, point, normal in faces
                ]
            )
        for held_key, held in sides[0]:
            for target_key, target in sides[1]:
                if (held_key, target_key) not in tried:
                    tried.add((held_key, target_key))
                    places.append((held, target))
    return places


def _all_faces(box: _Box) -> list[tuple[tuple[int, int], np.ndarray, np.ndarray]]:
    """The sides and the top of ``box``: ``(key, centre (3,), outward normal (3,))``; a round box's sides are
    its radial directions (:func:`_radial_face`)."""
    if box.round:
        sides = [_radial_face(box, k) for k in range(round(360.0 / RADIAL_STEP_DEG))]
    else:
        sides = [
            ((axis, sign), box.centre + sign * box.axes[:, axis] * box.half[axis], sign * box.axes[:, axis])
            for axis, sign in ((0, 1), (0, -1), (1, 1), (1, -1))
        ]
    return [*sides, _top_face(box)]


def _top_face(box: _Box) -> tuple[tuple[int, int], np.ndarray, np.ndarray]:
    return (2, 1), box.centre + box.axes[:, 2] * box.half[2], box.axes[:, 2].copy()


def _radial_face(box: _Box, k: int) -> tuple[tuple[int, int], np.ndarray, np.ndarray]:
    """The ``k``-th side of a round box: outward along the box's first axis turned by k RADIAL_STEP_DEG about
    the vertical, at the footprint's radius (the box's half width)."""
    angle = np.radians(k * RADIAL_STEP_DEG)
    u, v = box.axes[:, 0], box.axes[:, 1]
    normal = np.cos(angle) * u + np.sin(angle) * v
    return (3, k), box.centre + normal * box.half[0], normal


def _surface(cloud: np.ndarray, centre: np.ndarray, normal: np.ndarray) -> np.ndarray:
    """The part's own surface on the line through a box face's ``centre`` (3,) along its ``normal`` (3,):
    the outermost cloud point within :data:`SURFACE_RADIUS` of the line, moved onto it. A face recessed
    inside the box (the corner of an L) is found where it is, not at the box."""
    offsets = cloud - centre
    along = offsets @ normal
    lateral = np.linalg.norm(offsets - np.outer(along, normal), axis=1)
    near = lateral < SURFACE_RADIUS
    return centre + float(along[near].max()) * normal if near.any() else centre


@dataclass(frozen=True)
class _Box:
    """An upright box: centre (3,) [m], axes (3, 3) (columns: two horizontal, then +z), half extents (3,)."""

    centre: np.ndarray
    axes: np.ndarray
    half: np.ndarray
    round: bool = False


def _upright_box(cloud: np.ndarray, toward: np.ndarray | None = None) -> _Box:
    """The smallest-footprint box with vertical sides around a part's cloud (n, 3) lying on the table: the
    footprint's minimum-area rectangle (over the directions of its convex hull's edges), its height from the
    cloud's lowest to highest point.

    A round footprint (:data:`ROUND_FOOTPRINT`) has no meaningful rectangle: its box is square, centred on the
    footprint, with its first axis towards ``toward`` (3,) [m] where given (the first P: its radial sides start
    there), and ``round`` set."""
    from scipy.spatial import ConvexHull

    xy = cloud[:, :2]
    footprint = ConvexHull(xy)
    hull = xy[footprint.vertices]
    edges = np.diff(np.vstack([hull, hull[:1]]), axis=0)
    best = None
    for angle in np.unique(np.round(np.arctan2(edges[:, 1], edges[:, 0]) % (np.pi / 2), 9)):
        u = np.array([np.cos(angle), np.sin(angle)])
        v = np.array([-u[1], u[0]])
        lo, hi = np.array([hull @ u, hull @ v]).min(axis=1), np.array([hull @ u, hull @ v]).max(axis=1)
        area = float(np.prod(hi - lo))
        if best is None or area < best[0]:
            best = (area, u, v, lo, hi)
    _, u, v, lo, hi = best
    mid = (lo + hi) / 2
    z_lo, z_hi = float(cloud[:, 2].min()), float(cloud[:, 2].max())
    middle = mid[0] * u + mid[1] * v
    footprint_half = (hi - lo) / 2
    reach = float(np.linalg.norm(hull - middle, axis=1).max())
    is_round = footprint.volume >= ROUND_FOOTPRINT * np.pi * reach**2  # ConvexHull.volume: the area in 2-D
    if is_round:
        bearing = np.asarray(toward, dtype=float)[:2] - middle if toward is not None else np.zeros(2)
        u = bearing / np.linalg.norm(bearing) if np.linalg.norm(bearing) > 1e-9 else np.array([1.0, 0.0])
        v = np.array([-u[1], u[0]])
        footprint_half = np.full(2, footprint_half.max())
    axes = np.column_stack([[*u, 0.0], [*v, 0.0], [0.0, 0.0, 1.0]])
    centre = np.array([*middle, (z_lo + z_hi) / 2])
    return _Box(centre, axes, np.array([*footprint_half, (z_hi - z_lo) / 2]), round=is_round)


def _faces_near(box: _Box, point: np.ndarray) -> list[tuple[tuple[int, int], np.ndarray, np.ndarray]]:
    """The faces of ``box`` at ``point`` (3,) [m, world]: ``(key, centre (3,), outward normal (3,))`` of the
    face whose normalised coordinate is largest, then of the next one when it reaches
    :data:`EDGE_FRACTION` of it. The bottom (on the table) is never one of them."""
    local = box.axes.T @ (point - box.centre) / box.half
    if box.round:  # the top where P is over it, else the radial side nearest P's bearing (and the top)
        lateral = float(np.hypot(local[0], local[1]))
        step = round(np.degrees(np.arctan2(local[1], local[0])) / RADIAL_STEP_DEG)
        side = _radial_face(box, step % round(360.0 / RADIAL_STEP_DEG))
        if local[2] > lateral:
            return [_top_face(box), side] if lateral >= EDGE_FRACTION * local[2] else [_top_face(box)]
        return [side, _top_face(box)] if local[2] >= EDGE_FRACTION * lateral else [side]
    order = [k for k in np.argsort(-np.abs(local)) if not (k == 2 and local[k] < 0)]
    faces = []
    for rank, axis in enumerate(order[:2]):
        if rank == 1 and abs(local[axis]) < EDGE_FRACTION * abs(local[order[0]]):
            break
        sign = 1.0 if local[axis] >= 0 else -1.0
        normal = sign * box.axes[:, axis]
        faces.append(((int(axis), int(sign)), box.centre + normal * box.half[axis], normal))
    return faces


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
    if isinstance(value, enum.Enum):  # a Status
        return value.value
    return value
