"""Magnets between free parts: weld equalities that engage, refuse and break from the physics.

Every pair of magnets on two different parts gets one weld equality, inactive at first. After every physics
substep (:meth:`MagnetSystem.after_substep`, where ``efc_force`` is valid):

- an idle pair whose magnets are within the capture distance and face each other (axes anti-parallel within the
  capture angle) **engages** if the poles are opposite: the weld switches on, glued at the mated pose (magnet
  points together, axes exactly opposed, the current twist kept), so the constraint snaps the parts together;
- like poles **refuse**: the weld stays off and, before each substep (:meth:`MagnetSystem.before_substep`), the
  two parts are pushed apart by a repulsive force that grows as the magnets approach;
- an engaged weld **breaks** when its load exceeds the weaker magnet's rated strength. The load is the pull-off
  equivalent ``|f| + |tau| / r`` of the constraint force ``f`` [N] and torque ``tau`` [N m] measured at the
  magnet, with ``r`` the magnet radius [m]: a disc magnet levered about its rim lets go at ``|tau| = S r``.

Events (engaged, refused, broke) are recorded with the simulation time and the load.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

import mujoco
import numpy as np

from ..physics import (  # noqa: F401 (MAGNET_RADIUS, WELD_SOLREF: re-exported)
    MAGNET_RADIUS,
    SEATING_SOLREF,
    WELD_SOLREF,
    glue_weld,
    pull_off_load,
)

#: Like poles closer than this multiple of the capture distance push each other apart.
REPULSION_RANGE_FACTOR = 3.0
#: The magnets count as seated when this close [m], or after this long [s] engaged.
SEATED_DISTANCE = 0.001
SEATING_TIMEOUT = 1.0

EventKind = Literal["engaged", "refused", "broke"]


@dataclass(frozen=True)
class MagnetEvent:
    """Something that happened to a magnet pair: at ``time`` [s], with ``load`` [N] (0 where not applicable)."""

    time: float
    kind: EventKind
    pair: int
    parts: tuple[str, str]
    magnets: tuple[int, int]
    load: float = 0.0
    distance: float = 0.0


@dataclass(frozen=True)
class Magnet:
    """A magnet of a part, with its site and spec values."""

    part: str
    index: int
    site: str
    body: str
    polarity: str
    strength: float


@dataclass
class MagnetPair:
    """Two magnets on different parts and the weld equality that joins them."""

    a: Magnet
    b: Magnet
    weld: str
    state: Literal["idle", "engaged", "refusing"] = "idle"
    peak_load: float = 0.0
    #: The largest total normal force [N] of the contacts between the two parts while engaged: the load the
    #: parts' shapes bear beside the magnets (a hook, a lip, faces pressed together).
    peak_contact: float = 0.0
    seated: bool = False
    engaged_at: float = 0.0

    @property
    def opposite(self) -> bool:
        return self.a.polarity != self.b.polarity

    @property
    def strength(self) -> float:
        return min(self.a.strength, self.b.strength)  # the weaker magnet lets go first


@dataclass
class MagnetSystem:
    """The runtime state of every magnet pair of a scene; ids are resolved by :meth:`bind`."""

    pairs: list[MagnetPair]
    capture_distance: float
    capture_angle_deg: float
    events: list[MagnetEvent] = field(default_factory=list)

    def bind(self, model: mujoco.MjModel) -> None:
        """Resolve site, body and equality ids in ``model`` (after every model (re)load)."""
        self._mj_model = model
        name2id = mujoco.mj_name2id
        self._site_a = np.array([name2id(model, mujoco.mjtObj.mjOBJ_SITE, p.a.site) for p in self.pairs], int)
        self._site_b = np.array([name2id(model, mujoco.mjtObj.mjOBJ_SITE, p.b.site) for p in self.pairs], int)
        self._body_a = model.site_bodyid[self._site_a] if self.pairs else np.zeros(0, int)
        self._body_b = model.site_bodyid[self._site_b] if self.pairs else np.zeros(0, int)
        self._eq = np.array([name2id(model, mujoco.mjtObj.mjOBJ_EQUALITY, p.weld) for p in self.pairs], int)
        self._cos_capture = np.cos(np.radians(self.capture_angle_deg))
        self._like = np.array([k for k, p in enumerate(self.pairs) if not p.opposite], dtype=int)
        self._pushed_bodies = np.unique(np.concatenate([self._body_a[self._like], self._body_b[self._like]]))

    def reset(self, data: mujoco.MjData) -> None:
        """All welds off, no events (the model's ``eq_active0`` is off for every magnet weld)."""
        for pair, eq in zip(self.pairs, self._eq, strict=True):
            pair.state, pair.peak_load, pair.peak_contact, pair.seated = "idle", 0.0, 0.0, False
            data.eq_active[eq] = 0
            self._mj_model.eq_solref[eq] = WELD_SOLREF
        self.events.clear()

    # -- queries -----------------------------------------------------------------------------------------

    def engaged_mask(self) -> np.ndarray:
        return np.array([p.state == "engaged" for p in self.pairs], dtype=bool)

    def loads(self, data: mujoco.MjData) -> np.ndarray:
        """The current pull-off-equivalent load [N] of every pair (0 where not engaged)."""
        loads = np.zeros(len(self.pairs))
        if data.nefc == 0 or not any(p.state == "engaged" for p in self.pairs):
            return loads
        efc_type, efc_id = data.efc_type[: data.nefc], data.efc_id[: data.nefc]
        is_equality = efc_type == mujoco.mjtConstraint.mjCNSTR_EQUALITY
        for k, (pair, eq) in enumerate(zip(self.pairs, self._eq, strict=True)):
            if pair.state != "engaged":
                continue
            rows = np.flatnonzero(is_equality & (efc_id == eq))
            if rows.size >= 6:
                loads[k] = pull_off_load(data.efc_force[rows[:3]], data.efc_force[rows[3:6]])
        return loads

    def contact_loads(self, model: mujoco.MjModel, data: mujoco.MjData) -> np.ndarray:
        """The total normal force [N] of the contacts between the two parts of every engaged pair (0 where
        not engaged)."""
        loads = np.zeros(len(self.pairs))
        if data.ncon == 0 or not any(p.state == "engaged" for p in self.pairs):
            return loads
        bodies = model.geom_bodyid[np.stack([data.contact.geom1, data.contact.geom2])]
        force = np.zeros(6)
        for k, pair in enumerate(self.pairs):
            if pair.state != "engaged":
                continue
            a, b = self._body_a[k], self._body_b[k]
            between = ((bodies[0] == a) & (bodies[1] == b)) | ((bodies[0] == b) & (bodies[1] == a))
            for i in np.flatnonzero(between):
                mujoco.mj_contactForce(model, data, int(i), force)
                loads[k] += abs(force[0])
        return loads

    def connected_parts(self) -> list[tuple[str, str]]:
        return [(p.a.part, p.b.part) for p in self.pairs if p.state == "engaged"]

    # -- physics hooks -----------------------------------------------------------------------------------

    def _geometry(self, data: mujoco.MjData):
        pa, pb = data.site_xpos[self._site_a], data.site_xpos[self._site_b]
        za = data.site_xmat[self._site_a].reshape(-1, 3, 3)[:, :, 2]
        zb = data.site_xmat[self._site_b].reshape(-1, 3, 3)[:, :, 2]
        distance = np.linalg.norm(pa - pb, axis=1)
        facing = np.einsum("ij,ij->i", za, zb) < -self._cos_capture
        return pa, pb, za, zb, distance, facing

    def before_substep(self, data: mujoco.MjData) -> None:
        """Apply like-pole repulsion through ``xfrc_applied`` (call after ``mj_step1``, before ``mj_step2``)."""
        if self._like.size == 0:
            return
        data.xfrc_applied[self._pushed_bodies] = 0.0
        pa, pb = data.site_xpos[self._site_a], data.site_xpos[self._site_b]
        za = data.site_xmat[self._site_a].reshape(-1, 3, 3)[:, :, 2]
        reach = REPULSION_RANGE_FACTOR * self.capture_distance
        distance = np.full(len(self.pairs), np.inf)
        distance[self._like] = np.linalg.norm(pa[self._like] - pb[self._like], axis=1)
        for k in np.flatnonzero(distance <= reach):
            pair = self.pairs[k]
            # Repulsion falls off as the square of the gap, capped at the rated strength at contact.
            gap = max(distance[k], 0.25 * self.capture_distance)
            magnitude = pair.strength * min(1.0, (0.25 * self.capture_distance / gap) ** 2)
            direction = (pb[k] - pa[k]) / distance[k] if distance[k] > 1e-9 else za[k]
            for body, point, sign in ((self._body_b[k], pb[k], 1.0), (self._body_a[k], pa[k], -1.0)):
                force = sign * magnitude * direction
                lever = point - data.xipos[body]
                data.xfrc_applied[body, :3] += force
                data.xfrc_applied[body, 3:] += np.cross(lever, force)

    def after_substep(self, model: mujoco.MjModel, data: mujoco.MjData) -> list[MagnetEvent]:
        """Engage, refuse or break welds from the state after ``mj_step2``; returns the new events."""
        if not self.pairs:
            return []
        new_events = []
        loads = self.loads(data)
        contacts = self.contact_loads(model, data)
        *_, distance, facing = self._geometry(data)
        captured = (distance < self.capture_distance) & facing
        welded_parts = {frozenset((p.a.part, p.b.part)) for p in self.pairs if p.state == "engaged"}
        for k, pair in enumerate(self.pairs):
            event = None
            if pair.state == "engaged":
                if not pair.seated and (
                    distance[k] < SEATED_DISTANCE or data.time - pair.engaged_at > SEATING_TIMEOUT
                ):
                    self._hold_in_place(model, data, k)
                    pair.seated = True
                pair.peak_load = max(pair.peak_load, loads[k])
                pair.peak_contact = max(pair.peak_contact, contacts[k])
                if loads[k] > pair.strength:
                    data.eq_active[self._eq[k]] = 0
                    pair.state, pair.seated = "idle", False
                    event = "broke"
                    welded_parts.discard(frozenset((pair.a.part, pair.b.part)))
            elif captured[k] and pair.opposite and frozenset((pair.a.part, pair.b.part)) not in welded_parts:
                self._engage(model, data, k)
                pair.state, pair.seated, pair.engaged_at = "engaged", False, float(data.time)
                event = "engaged"
                welded_parts.add(frozenset((pair.a.part, pair.b.part)))
            elif captured[k] and not pair.opposite and pair.state == "idle":
                pair.state = "refusing"
                event = "refused"
            elif pair.state == "refusing" and distance[k] > 2 * self.capture_distance:
                pair.state = "idle"
            if event is not None:
                new_events.append(
                    MagnetEvent(
                        time=float(data.time),
                        kind=event,
                        pair=k,
                        parts=(pair.a.part, pair.b.part),
                        magnets=(pair.a.index, pair.b.index),
                        load=float(loads[k]),
                        distance=float(distance[k]),
                    )
                )
        self.events.extend(new_events)
        return new_events

    def _engage(self, model: mujoco.MjModel, data: mujoco.MjData, k: int) -> None:
        """Switch weld ``k`` on, glued at the mated pose of its two magnets.

        MuJoCo enforces ``x1 + R1 data[3:6] = x2 + R2 data[0:3]`` and ``q1 data[6:10] = q2`` for body welds
        (body1 = part of magnet a, body2 = part of magnet b): data[0:3] is magnet b in part b's frame, data[3:6]
        magnet a in part a's frame, data[6:10] the orientation part b takes relative to part a once mated.
        """
        eq, body_a, body_b = self._eq[k], self._body_a[k], self._body_b[k]
        site_a, site_b = self._site_a[k], self._site_b[k]
        za = data.site_xmat[site_a].reshape(3, 3)[:, 2]
        zb = data.site_xmat[site_b].reshape(3, 3)[:, 2]
        # Smallest rotation that turns b's axis onto -a's axis, applied to part b's current orientation.
        correction = np.zeros(4)
        _rotation_between(zb, -za, correction)
        qb_mated = np.zeros(4)
        mujoco.mju_mulQuat(qb_mated, correction, data.xquat[body_b])
        qa_inv = np.zeros(4)
        mujoco.mju_negQuat(qa_inv, data.xquat[body_a])
        relative = np.zeros(4)
        mujoco.mju_mulQuat(relative, qa_inv, qb_mated)
        model.eq_data[eq, 0:3] = model.site_pos[site_b]  # site_pos is in the parent (part) body frame
        model.eq_data[eq, 3:6] = model.site_pos[site_a]
        model.eq_data[eq, 6:10] = relative
        model.eq_data[eq, 10] = 1.0  # torquescale
        model.eq_solref[eq] = SEATING_SOLREF
        data.eq_active[eq] = 1

    def _hold_in_place(self, model: mujoco.MjModel, data: mujoco.MjData, k: int) -> None:
        """Seated: glue weld ``k`` at the parts' current relative pose and make it stiff.

        Where a contact keeps the magnets a little apart (a lip, a burr), snapping the last millimetres shut
        with the stiff weld would load the joint far beyond its strength; the magnets hold where they sit.
        """
        eq = self._eq[k]
        glue_weld(model, data, eq, self._body_a[k], self._body_b[k], anchor_b=model.eq_data[eq, 0:3].copy())
        model.eq_solref[eq] = WELD_SOLREF


def _rotation_between(u: np.ndarray, v: np.ndarray, out: np.ndarray) -> None:
    """Write into ``out`` the unit quaternion (w, x, y, z) of the shortest rotation taking ``u`` to ``v``."""
    u = u / np.linalg.norm(u)
    v = v / np.linalg.norm(v)
    dot = float(u @ v)
    if dot < -1 + 1e-9:
        perpendicular = np.cross(u, [1.0, 0.0, 0.0])
        if np.linalg.norm(perpendicular) < 1e-6:
            perpendicular = np.cross(u, [0.0, 1.0, 0.0])
        out[:] = [0.0, *(perpendicular / np.linalg.norm(perpendicular))]
        return
    quat = np.array([1.0 + dot, *np.cross(u, v)])
    out[:] = quat / np.linalg.norm(quat)
