"""Where the hammer is struck: its face and aim, from geometry alone (numpy only).

The real test (:mod:`.motion`) calls it with the parts' meshes in the simulation; the prediction
(:mod:`.predict`) with the perceived clouds of an imagined hammer. Either way the face and the aim come from
the head's shape, never from which construction it is.
"""

from __future__ import annotations

import numpy as np

#: The strike face starts this high [m] above the nail head and is driven to STRIKE_DEPTH below it.
STRIKE_HEIGHT = 0.10
STRIKE_DEPTH = 0.06
#: Commanded speed of the blow [m/s].
STRIKE_SPEED = 0.3
#: After the blow the hammer rests on the nail for this long [s] before it is lifted off.
STRIKE_HOLD = 0.25
#: Head material counts as beside the handle when it reaches this far [m] behind the joint.
BRACE_DEPTH = 0.005


def strike_face(
    head_points: np.ndarray, handle_points: np.ndarray, grip: np.ndarray, joint: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The striking face of the head: its outward normal (3,) and the point (3,) aimed at, and the handle's
    direction (3,) from the grip to the head, from ``head_points`` (n, 3) and ``handle_points`` (k, 3) [m]
    (vertices or surface points), the ``grip`` (3,) on the handle and the ``joint`` (3,) where they meet.

    The two ends of the head's long axis across the handle are the candidate faces. A blow on a face pushes
    the head back across the handle; the face chosen is the one for which that push drives the head's
    material beside the handle (behind the joint, a lip) against the handle, so the head's shape braces the
    joint (:func:`brace`). When neither does (a plain block), the end already facing down is used.

    The blow is aimed at the face's point on the line through the centroid of the head's points. For a plain
    block that is the middle of the face; for an L-shaped head such as the hammer scene's D, whose lip beside
    the handle carries half its mesh corners, it lies near the joint, so the blow has a short lever on the
    magnets, and the blow drives the lip against the handle's side. Measured in the hammer scene (Panda, seed
    1): the nail pushes back with up to 18 N while the lip's tip bears on the handle with up to 26 N, and the
    magnets carry 5.8 N at most; C's joint (struck mid-face, 2 cm from the joint, nothing beside the handle)
    lets go at 13.5 N on its 10 N magnets.
    """
    points = np.asarray(head_points, dtype=float)
    centroid = points.mean(axis=0)
    handle_points = np.asarray(handle_points, dtype=float)
    handle = np.linalg.eigh(np.cov((handle_points - handle_points.mean(axis=0)).T))[1][:, 2]
    if (centroid - grip) @ handle < 0:  # the handle's axis, pointing from the grip to the head
        handle = -handle
    across = points - centroid
    across -= np.outer(across @ handle, handle)  # the head's extent across the handle
    axis = np.linalg.eigh(np.cov(across.T))[1][:, 2]
    candidates = []
    for normal in (axis, -axis):
        face = centroid + float(((points - centroid) @ normal).max()) * normal
        candidates.append((brace(points, joint, handle, normal), -normal[2], normal, face))
    candidates.sort(key=lambda c: (-round(c[0], 6), -c[1]))
    _, _, normal, face = candidates[0]
    return normal, face, handle


def brace(points: np.ndarray, joint: np.ndarray, handle: np.ndarray, normal: np.ndarray) -> float:
    """How much of the head's material beside the handle (behind the joint) a blow on the face with outward
    ``normal`` drives against the handle: the blow pushes the head along ``-normal``, so material on the
    ``normal`` side of the handle's axis bears on the handle, and the joint is braced. [m^2]; 0 when no
    material reaches behind the joint (a plain block)."""
    offsets = points - joint
    behind = offsets[offsets @ handle < -BRACE_DEPTH]
    radial = behind - np.outer(behind @ handle, handle)
    return float(np.clip(radial @ normal, 0.0, None).sum() * BRACE_DEPTH)


def tool_rotation(normal: np.ndarray, handle: np.ndarray, heading: np.ndarray) -> np.ndarray:
    """The rotation (3, 3) taking the face normal to straight down and the handle direction to ``heading``."""
    from ... import rotations

    handle = handle - (handle @ normal) * normal
    source = np.column_stack([normal, handle / np.linalg.norm(handle)])
    target = np.column_stack([[0.0, 0.0, -1.0], heading])
    return rotations.align_vectors(target.T, source.T, weights=[10.0, 1.0])
