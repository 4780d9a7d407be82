"""The object observables of a tool-construction environment (robosuite's ``"object"`` modality): each part's
pose (``part_<id>_pos`` [m, world], ``part_<id>_quat`` xyzw, as robosuite observations order a quaternion), the
magnets (``magnets_engaged`` per pair, ``magnet_loads`` [N]), the fixture's state (``fixture_state``) and the
grasp (``part_grasped`` per part)."""

from __future__ import annotations

import numpy as np
from robosuite.utils.observables import Observable, sensor

from .. import rotations


def object_observables(env, modality: str = "object") -> dict[str, Observable]:
    """The observables of ``env`` (a :class:`~toolmacgyver.sim.env.ToolConstructionEnv` with its references
    set up) by name, sampled at its control frequency."""
    sensors = []
    for pid, body in env.part_body_ids.items():
        sensors += _part_sensors(env, pid, body, modality)

    @sensor(modality=modality)
    def magnets_engaged(obs_cache):
        return env.magnets.engaged_mask().astype(float)

    @sensor(modality=modality)
    def magnet_loads(obs_cache):
        return env.magnets.loads(env.mj_data)

    @sensor(modality=modality)
    def fixture_state(obs_cache):
        return np.array(list(env.fixture.measure(env.mj_data).values()))

    @sensor(modality=modality)
    def part_grasped(obs_cache):
        return np.array([float(pid == env.grasp_assist.held) for pid in env.part_body_ids])

    sensors += [magnets_engaged, magnet_loads, fixture_state, part_grasped]
    return {
        s.__name__: Observable(name=s.__name__, sensor=s, sampling_rate=env.control_freq) for s in sensors
    }


def _part_sensors(env, pid: str, body: int, modality: str):
    @sensor(modality=modality)
    def pos(obs_cache):
        return np.array(env.sim.data.body_xpos[body])

    @sensor(modality=modality)
    def quat(obs_cache):
        return rotations.xyzw_from_wxyz(env.sim.data.body_xquat[body])  # robosuite observations are xyzw

    pos.__name__, quat.__name__ = f"part_{pid}_pos", f"part_{pid}_quat"
    return [pos, quat]
