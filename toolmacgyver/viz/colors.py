"""Colours of the recording: one colour per part everywhere (its cloud, its SQ, its pixels, its attempts).

A part's colour depends only on its name's place among the sorted names of the scene, so the same scene gets
the same colours in every recording, whatever order the parts were perceived in.
"""

from __future__ import annotations

from collections.abc import Iterable

import numpy as np

#: RGBA (0-255) of the parts, in the order of their sorted names (Okabe-Ito, colour-blind safe, then more).
PALETTE = np.array(
    [
        (230, 159, 0, 255),  # orange
        (86, 180, 233, 255),  # sky blue
        (0, 158, 115, 255),  # bluish green
        (204, 121, 167, 255),  # reddish purple
        (240, 228, 66, 255),  # yellow
        (0, 114, 178, 255),  # blue
        (213, 94, 0, 255),  # vermillion
        (120, 94, 240, 255),  # violet
        (100, 143, 255, 255),  # light blue
        (255, 176, 0, 255),  # gold
    ],
    dtype=np.uint8,
)
#: The reference tool's components r_1, r_2, ... (muted: R is the model, not a part on the table).
REFERENCE_PALETTE = np.array([(80, 120, 180, 255), (190, 120, 70, 255), (120, 160, 90, 255)], dtype=np.uint8)
#: Points the segmentation called table, and clusters not named after a part.
TABLE_COLOR = np.array((150, 150, 150, 255), dtype=np.uint8)
UNNAMED_COLOR = np.array((200, 60, 60, 255), dtype=np.uint8)
#: Magnet polarity +1 (north out) and -1 (south out).
NORTH_COLOR = np.array((220, 40, 40, 255), dtype=np.uint8)
SOUTH_COLOR = np.array((40, 80, 220, 255), dtype=np.uint8)
#: Candidate attachment points P.
ATTACHMENT_COLOR = np.array((255, 255, 255, 255), dtype=np.uint8)
#: Attempt outcomes (contact sheet and text).
SUCCESS_COLOR = (0, 150, 70)
FAILURE_COLOR = (200, 40, 40)


def part_colors(names: Iterable[str]) -> dict[str, np.ndarray]:
    """A (4,) uint8 RGBA colour per part name, assigned in sorted-name order from :data:`PALETTE`."""
    ordered = sorted(set(names))
    return {name: PALETTE[k % len(PALETTE)].copy() for k, name in enumerate(ordered)}


def reference_color(component: int) -> np.ndarray:
    """(4,) uint8 RGBA of reference component ``component`` (0 = the grasp part)."""
    return REFERENCE_PALETTE[component % len(REFERENCE_PALETTE)].copy()


def with_alpha(color: np.ndarray, alpha: int) -> np.ndarray:
    """The same colour with opacity ``alpha`` in [0, 255]."""
    out = np.array(color, dtype=np.uint8).copy()
    out[3] = np.uint8(alpha)
    return out
