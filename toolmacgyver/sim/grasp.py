"""An explicit grasp assist: a weld between the gripper and a part, on only while both fingers really touch it.

robosuite's parallel grippers hold light parts by friction, but a hammer swing or a scoop drag shakes a
friction grasp loose long before the magnets are tested. So, as the design allows, an assist weld per part
holds the part in the hand, glued at the pose where the fingers closed on it. It engages only when the gripper
is commanded to close **and** both fingers are in contact with the part, and it lets go as soon as the gripper
is commanded to open or a finger loses contact for longer than a grace period. It never acts at a distance.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import mujoco
import numpy as np

from .magnets import glue_weld

#: A finger may lose contact for this long [s] (a bounce on impact) before the assist lets go.
CONTACT_GRACE = 0.05


@dataclass
class GraspAssist:
    """Per-part assist welds between the gripper body and each part (names ``grasp_assist_<part>``)."""

    gripper_body: str
    part_bodies: dict[str, str]
    left_finger_geoms: list[str]
    right_finger_geoms: list[str]
    held: str | None = None
    events: list[tuple[float, str, str]] = field(default_factory=list)

    def weld_name(self, part: str) -> str:
        return f"grasp_assist_{part}"

    def bind(self, model: mujoco.MjModel) -> None:
        ids = mujoco.mj_name2id
        self._gripper = ids(model, mujoco.mjtObj.mjOBJ_BODY, self.gripper_body)
        self._parts = {p: ids(model, mujoco.mjtObj.mjOBJ_BODY, b) for p, b in self.part_bodies.items()}
        self._welds = {
            p: ids(model, mujoco.mjtObj.mjOBJ_EQUALITY, self.weld_name(p)) for p in self.part_bodies
        }
        self._left = {ids(model, mujoco.mjtObj.mjOBJ_GEOM, g) for g in self.left_finger_geoms}
        self._right = {ids(model, mujoco.mjtObj.mjOBJ_GEOM, g) for g in self.right_finger_geoms}
        self._left_array = np.array(sorted(self._left))
        self._right_array = np.array(sorted(self._right))
        self._last_contact = 0.0

    def reset(self, data: mujoco.MjData) -> None:
        for weld in self._welds.values():
            data.eq_active[weld] = 0
        self.held = None
        self.events.clear()

    def _touched(self, model: mujoco.MjModel, data: mujoco.MjData) -> dict[int, set[str]]:
        """Part body id -> which fingers ('left', 'right') touch it now."""
        touched: dict[int, set[str]] = {}
        for contact in data.contact[: data.ncon]:
            for finger_geom, other in ((contact.geom1, contact.geom2), (contact.geom2, contact.geom1)):
                side = (
                    "left" if finger_geom in self._left else "right" if finger_geom in self._right else None
                )
                if side is not None:
                    touched.setdefault(int(model.geom_bodyid[other]), set()).add(side)
        return touched

    def update(self, model: mujoco.MjModel, data: mujoco.MjData, closing: bool) -> None:
        """Engage or release after a physics substep, given whether the gripper is commanded to close."""
        if self.held is not None and not closing:
            self._release(data, "opened")
            return
        if self.held is None and not closing:
            return
        touched = self._touched(model, data)
        if self.held is not None:
            if touched.get(self._parts[self.held], set()) == {"left", "right"}:
                self._last_contact = float(data.time)
            elif data.time - self._last_contact > CONTACT_GRACE:
                self._release(data, "lost contact")
            return
        for part, body in self._parts.items():
            if touched.get(body, set()) == {"left", "right"}:
                self._engage(model, data, part)
                return

    def _engage(self, model: mujoco.MjModel, data: mujoco.MjData, part: str) -> None:
        weld = self._welds[part]
        glue_weld(
            model, data, weld, self._gripper, self._parts[part]
        )  # hold the part where the fingers closed
        data.eq_active[weld] = 1
        self.held, self._last_contact = part, float(data.time)
        self.events.append((float(data.time), "grasped", part))

    def _release(self, data: mujoco.MjData, why: str) -> None:
        data.eq_active[self._welds[self.held]] = 0
        self.events.append((float(data.time), f"released ({why})", self.held))
        self.held = None
