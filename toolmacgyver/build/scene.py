"""The scene around the build: the environment, its seeded initial state, the arm parked out of view, what
the cameras see, the reference tool, and the ranking of the perceived parts (paper, sections V and VI)."""

from __future__ import annotations

import numpy as np

from ..errors import InputError
from .options import PARK_OFFSET, REFERENCE_POINTS, SETTLE_STEPS, AttachmentMode, BuildOptions


def initial_scene(env, seed: int) -> None:
    """Put the scene in its initial state for ``seed`` and park the arm out of the cameras' view."""
    from ..control import Arm

    reset_scene(env, seed)
    park(env, Arm(env))


def look(env, *, rng: np.random.Generator):
    """The parts as the scenario's cameras see them now (:func:`toolmacgyver.sim.perception.perceive`).

    Raises
    ------
    InputError
        When a part is not found or the clusters cannot be named, with what was found.
    """
    from ..sim.perception import perceive

    seen = perceive(env, rng=rng)
    if not seen.ok:
        missing = f"did not find part(s) {', '.join(seen.missing)}; " if seen.missing else ""
        raise InputError(
            f"perception {missing}found {len(seen.segmentation.parts)} clusters "
            f"({seen.segmentation.status}); named {sorted(seen.clouds)} of parts {sorted(env.parts)}: "
            "check the camera and the part placements"
        )
    return seen


def rank_seen(spec, env, seen, attachments: AttachmentMode, *, rng: np.random.Generator, on_fit=None):
    """Rank every construction of the perceived parts against the reference tool (Algorithms 1 and 2);
    with known attachments the magnets are read from ``env`` (see :func:`known_attachments`). ``on_fit`` is
    :func:`toolmacgyver.planner.rank`'s."""
    from .. import planner

    reference = reference_components(spec, rng=rng)
    told = known_attachments(env) if attachments == "known" else None
    return planner.rank(reference, seen.clouds, attachments=told, rng=rng, on_fit=on_fit)


def make_build_env(spec, options: BuildOptions):
    """A tool-construction environment for ``spec`` driven by the MINK_ARM_IK controller of ``options.robot``."""
    import robosuite

    from ..control import load_controller_config

    return robosuite.make(
        "ToolConstructionEnv",
        robots=options.robot,
        scenario=spec,
        seed=options.seed,
        controller_configs=load_controller_config(options.robot),
    )


def reset_scene(env, seed: int) -> None:
    """The scene's initial state: the same seeded placements every time (the paper puts the parts back)."""
    env.rng = np.random.default_rng(seed)
    env.reset()


def park(env, arm) -> None:
    """Move the grip site above the robot's side of the table, out of the overhead camera's view."""
    from ..control import Pose, move_to

    target = np.asarray(env.table_offset) + np.asarray(PARK_OFFSET)
    move_to(env, Pose(target, arm.site_pose.quat_wxyz), arm=arm)
    for _ in range(SETTLE_STEPS):  # the parts are placed a little above the table: let them land first
        arm.step(arm.commanded_pose)


def reference_components(spec, *, rng: np.random.Generator) -> list[np.ndarray]:
    """Point clouds (n, 3) [m] of the reference tool's components, grasp part first (the paper's R)."""
    from ..tools import TOOLS, load_mesh, make_tool

    if spec.reference_tool in TOOLS:
        tool = make_tool(spec.reference_tool, **dict(spec.reference_params))
        components = [tool.component_points(i, REFERENCE_POINTS, rng) for i in range(tool.m)]
    else:
        from ..segmentation import segment_mesh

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
    from ..planner import Attachment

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


def look_for_magnets(env, seen) -> dict:
    """The magnets the robot sees on the parts, looking at them from around the table
    (:func:`toolmacgyver.sim.inspection.inspection_frames`, then
    :func:`toolmacgyver.segmentation.magnets.find_magnets`): part -> [SeenMagnet], world frame."""
    from ..segmentation.magnets import find_magnets
    from ..sim.inspection import inspection_frames
    from ..sim.perception import robot_geoms

    clouds = {part: np.asarray(cloud, dtype=float) for part, cloud in seen.clouds.items()}
    targets = []
    for cloud in clouds.values():
        low, high = cloud.min(axis=0), cloud.max(axis=0)
        targets.append(((low + high) / 2, float(np.linalg.norm(high - low) / 2)))
    frames = inspection_frames(env, targets, robot=robot_geoms(env))
    return find_magnets(frames, clouds, seen.segmentation.table)
