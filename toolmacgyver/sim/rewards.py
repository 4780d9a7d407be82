"""The rewards of a tool-construction environment follow robosuite's manipulation tasks (``Lift``,
``Stack``): sparse by default (``reward_scale`` on success, else 0) and staged with ``reward_shaping=True``.
The env does not know which construction is being built (the planner chooses it at run time;
``grasp_component`` indexes the reference tool's components, not the parts), so the handle is the part the
grasp assist holds (before a grasp, the nearest part with a magnet) and the attachment is the closest pair of
opposite-pole magnets between the held part and another part (like poles never engage, so closing them leads
nowhere). The stages, unnormalised, each stage's maximum at most
the next one's minimum (``d`` distances [m]):

=======  ===============================  ==============================================================
stage    holds when                       unnormalised reward (constants of this module)
=======  ===============================  ==============================================================
reach    no part held                     REWARD_REACH * (1 - tanh(REACH_TANH * d_grip_site_to_part))
grasp    the grasp assist holds a part    REWARD_GRASP + REWARD_APPROACH * (1 - tanh(MAGNET_TANH * d_mag))
engaged  a magnet weld is on (any parts)  REWARD_ENGAGED + REWARD_PROGRESS * task progress (in [0, 1])
success  ``_check_success()``             REWARD_SUCCESS
=======  ===============================  ==============================================================

i.e. reach [0, 0.25], grasp [0.5, 1.0], engaged [1.25, 2.0], success 2.25. Task progress is the fraction of
the fixture's success threshold reached, as the task's fixture measures it (``Fixture.progress``: e.g. nail depth
/ ``success_depth``, beans carried / ``success_beans``). A weld that breaks switches off, so the
reward falls back to the grasp stage (and success is out of reach until the next reset). The reward is
scaled by ``reward_scale / REWARD_SUCCESS``, so success gives ``reward_scale``; ``reward_scale=None`` leaves
it unscaled.

Plain arithmetic on distances and progress; :class:`toolmacgyver.sim.env.ToolConstructionEnv` measures them
(its ``reward``, ``staged_reward`` and ``task_progress``).
"""

from __future__ import annotations

import numpy as np

from ..errors import InputError

# The unnormalised bands of the stages (see the module docstring).
#: The reach stage's maximum (the gripper at the part) ...
REWARD_REACH = 0.25
#: ... the grasp stage's minimum (a part held, its magnets far from any other) and the width of its band, won
#: as the held part's magnet closes on an opposite one ...
REWARD_GRASP = 0.5
REWARD_APPROACH = 0.5
#: ... the engaged stage's minimum (a magnet weld on) and the width of its band, won with task progress ...
REWARD_ENGAGED = 1.25
REWARD_PROGRESS = 0.75
#: ... and success, above every stage (Lift's 2.25).
REWARD_SUCCESS = 2.25
#: Slopes of the tanh distance terms [1/m]: reach as Lift's; the carry to the other magnet is longer (20-40 cm
#: across the table), so a gentler slope keeps a gradient at its start.
REACH_TANH = 10.0
MAGNET_TANH = 5.0


def checked_reward_scale(value) -> float | None:
    """``reward_scale`` as a float (> 0 and finite), or None (unscaled)."""
    if value is None:
        return None
    if isinstance(value, bool | np.bool_) or not isinstance(value, int | float | np.integer | np.floating):
        raise InputError(f"reward_scale must be a positive number or None (unscaled), got {value!r}")
    if not (np.isfinite(value) and value > 0):
        raise InputError(f"reward_scale must be a positive finite number or None (unscaled), got {value!r}")
    return float(value)


def scaled(reward: float, reward_scale: float | None) -> float:
    """An unnormalised ``reward`` scaled by ``reward_scale / REWARD_SUCCESS`` (unscaled for None)."""
    if reward_scale is not None:
        reward *= reward_scale / REWARD_SUCCESS
    return float(reward)


def reach_reward(distance: float) -> float:
    """The reach stage's reward for the grip site ``distance`` [m] from the nearest part with a magnet."""
    return float(REWARD_REACH * (1.0 - np.tanh(REACH_TANH * distance)))


def grasp_reward(distance: float) -> float:
    """The grasp stage's reward for the held part's magnet ``distance`` [m] from an opposite one."""
    return float(REWARD_GRASP + REWARD_APPROACH * (1.0 - np.tanh(MAGNET_TANH * distance)))


def engaged_reward(progress: float) -> float:
    """The engaged stage's reward at task ``progress`` in [0, 1]."""
    return float(REWARD_ENGAGED + REWARD_PROGRESS * progress)


def nearest_distance(grips: np.ndarray, parts: np.ndarray) -> float:
    """The smallest distance [m] between any of the grip sites (k, 3) and any of the parts (m, 3) [world]
    (inf when either is empty)."""
    return np.linalg.norm(grips[:, None, :] - parts[None, :, :], axis=-1).min(initial=np.inf)


def held_magnet_distance(
    site_xpos: np.ndarray, opposite_sites: np.ndarray, opposite_bodies: np.ndarray, held_body: int
) -> float:
    """Distance [m] between the closest opposite-pole magnets of the held part (body ``held_body``) and another
    part: ``opposite_sites`` (n, 2) are the two magnet sites of each opposite-pole pair and ``opposite_bodies``
    (n, 2) their bodies; ``site_xpos`` the sites' world positions. Inf if the held part has none."""
    sites = opposite_sites[(opposite_bodies == held_body).any(axis=1)]
    if not len(sites):
        return np.inf
    return float(np.linalg.norm(site_xpos[sites[:, 0]] - site_xpos[sites[:, 1]], axis=1).min())
