"""Physical models shared by the simulation (:mod:`toolmacgyver.sim`) and the prediction
(:mod:`toolmacgyver.predict`): how hard a magnet joint is loaded, and gluing a weld where its bodies are
(numpy and MuJoCo only)."""

from __future__ import annotations

import mujoco
import numpy as np

#: Solver reference (time constant [s], damping ratio) of an engaged magnet weld once the magnets are seated ...
WELD_SOLREF = (0.02, 1.0)
#: ... and while they are still closing the gap: a soft pull, as a magnet's force grows gently as the gap
#: closes. A stiff weld snapping a 1.5 cm gap shut in 20 ms loaded the joint with 14-28 N, breaking 8 N
#: magnets before they ever held (measured with both robots).
SEATING_SOLREF = (0.15, 1.0)
#: Radius of a magnet disc [m]: the lever arm that turns a bending moment into a pull-off force.
MAGNET_RADIUS = 0.01


def pull_off_load(force, torque, radius: float = MAGNET_RADIUS) -> float:
    """The pull-off-equivalent load [N] of a magnet joint carrying ``force`` (3,) [N] and ``torque`` (3,)
    [N m] at the magnet: ``|f| + |tau| / r``. A disc magnet of radius ``r`` levered about its rim lets go at
    ``|tau| = S r``, so the load compares directly with the rated strength ``S``."""
    return float(np.linalg.norm(force) + np.linalg.norm(torque) / radius)


def glue_weld(
    model: mujoco.MjModel, data: mujoco.MjData, eq: int, body_a: int, body_b: int, *, anchor_b=(0.0, 0.0, 0.0)
) -> None:
    """Set body weld ``eq`` to hold ``body_b`` where it is now relative to ``body_a`` (it stays as it is).

    ``anchor_b`` (3,) [m] is the weld's anchor in body b's frame (``eq_data[0:3]``); the matching point in
    body a's frame (``eq_data[3:6]``) and b's orientation relative to a (``eq_data[6:10]``) come from the
    current poses. The weld's activation and solver parameters are left to the caller.
    """
    qa_inv, anchor_a, relative = np.zeros(4), np.zeros(3), np.zeros(4)
    anchor_b = np.asarray(anchor_b, dtype=float)
    mujoco.mju_negQuat(qa_inv, data.xquat[body_a])
    anchor_world = data.xpos[body_b] + data.xmat[body_b].reshape(3, 3) @ anchor_b
    mujoco.mju_rotVecQuat(anchor_a, anchor_world - data.xpos[body_a], qa_inv)
    mujoco.mju_mulQuat(relative, qa_inv, data.xquat[body_b])
    model.eq_data[eq, 0:3] = anchor_b
    model.eq_data[eq, 3:6] = anchor_a
    model.eq_data[eq, 6:10] = relative
    model.eq_data[eq, 10] = 1.0  # torquescale
