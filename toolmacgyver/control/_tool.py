"""What the tool tests share: is the tool in the hand and whole, the peak magnet loads over an interval, and
the geometry of the parts joined to the handle."""

from __future__ import annotations

import numpy as np

from .grasping import part_world_mesh
from .motions import Arm, MotionResult
from .primitives import tool_parts


def holding_tool(env, arm: Arm, handle_part: str, record) -> MotionResult | None:
    """A failed result when the hand does not hold ``handle_part`` or nothing is joined to it, else None."""
    if arm.held != handle_part:
        return record.result(False, f"grasp failed: the hand holds {arm.held}, not the handle {handle_part}")
    if len(tool_parts(env, handle_part)) < 2:
        return record.result(False, f"broke: nothing is joined to the handle {handle_part}")
    return None


def intact(env, handle_part: str) -> bool:
    """No magnet joint broke since the reset and something is still joined to the handle."""
    return env.tool_intact() and len(tool_parts(env, handle_part)) > 1


class PeakLoads:
    """Peak pull-off load [N] of every engaged magnet pair over an interval (the pairs' running peak is
    restarted for the interval and restored to the overall maximum afterwards)."""

    def __init__(self, env):
        self.env = env
        self._events = len(env.magnets.events)
        self._saved = [pair.peak_load for pair in env.magnets.pairs]
        for pair in env.magnets.pairs:
            pair.peak_load = 0.0

    def finish(self) -> dict[str, float]:
        peaks = {}
        for pair, saved in zip(self.env.magnets.pairs, self._saved, strict=True):
            if pair.peak_load > 0:
                peaks[f"{pair.a.part}{pair.a.index}-{pair.b.part}{pair.b.index}"] = float(pair.peak_load)
            pair.peak_load = max(saved, pair.peak_load)
        breaks = [e for e in self.env.magnets.events[self._events :] if e.kind == "broke"]
        for event in breaks:
            key = f"{event.parts[0]}{event.magnets[0]}-{event.parts[1]}{event.magnets[1]}"
            peaks[key] = max(peaks.get(key, 0.0), float(event.load))
        return peaks


def head_geometry(env, handle_part: str, grip: np.ndarray):
    """The blade (the parts joined to the handle): its vertices (n, 3) in the world, the handle's direction
    (3,) from the grip towards the blade, and the blade's thinnest axis (3,) (its face normal)."""
    heads = [p for p in tool_parts(env, handle_part) if p != handle_part]
    points = np.vstack([part_world_mesh(env, p).vertices for p in heads])
    centroid = points.mean(axis=0)
    handle = centroid - grip
    handle /= np.linalg.norm(handle)
    normal = np.linalg.eigh(np.cov((points - centroid).T))[1][:, 0]
    return points, handle, normal
