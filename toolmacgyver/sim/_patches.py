"""Fixes to robosuite 1.5.1's Sawyer model, applied once when :mod:`toolmacgyver.sim` is imported.

1. ``ValueError: mesh volume is too small: robot0_head_1``: the head meshes are thin shells, so MuJoCo must
   compute their inertia as shells (robosuite issues #735, #780; fixed upstream in PR #662).
2. Joint ``right_j0`` is blocked: collision sphere ``link0_collision`` (body ``right_l0``) touches cylinder
   ``base_col`` of its parent ``right_arm_base_link``, which is welded to the world, so MuJoCo's parent filter
   does not apply. An explicit contact exclusion frees the joint (../shared/CONVENTIONS.md, section 3).
"""

from __future__ import annotations

import functools

_APPLIED_FLAG = "_toolmacgyver_patched"


def apply_robosuite_fixes() -> None:
    """Patch ``robosuite.models.robots.Sawyer.__init__`` in place; idempotent."""
    from robosuite.models.robots.manipulators.sawyer_robot import Sawyer
    from robosuite.utils.mjcf_utils import new_element

    if getattr(Sawyer.__init__, _APPLIED_FLAG, False):
        return
    original_init = Sawyer.__init__

    @functools.wraps(original_init)
    def patched_init(self, *args, **kwargs):
        original_init(self, *args, **kwargs)
        prefix = self.naming_prefix
        for mesh in self.asset.findall("mesh"):
            if mesh.get("name", "").startswith(f"{prefix}head"):
                mesh.set("inertia", "shell")
        self.contact.append(
            new_element("exclude", name=None, body1=f"{prefix}right_arm_base_link", body2=f"{prefix}right_l0")
        )

    setattr(patched_init, _APPLIED_FLAG, True)
    Sawyer.__init__ = patched_init
