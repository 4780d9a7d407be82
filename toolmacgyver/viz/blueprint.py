"""The layout a recording opens with: the 3D scene large, what the camera saw, the ranking, loads and the log.

::

    +-----------------------------+----------------------+
    | 3D: world | reference (tabs)| camera: rgb | labels |
    |                             +----------------------+
    |                             | ranking | attempt k  |
    +-------------+---------------+----------------------+
    | magnet loads| ranking terms | log (attempts, events)|
    +-------------+---------------+----------------------+
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import rerun.blueprint as rrb

#: Where the 3D view's eye starts, relative to the point it looks at, per metre of the extent it frames: from
#: the robot's right and a little beyond the parts, 40 degrees above the table, so the arm parked on its own
#: side does not stand between the eye and the parts, their superquadrics and the fixture.
EYE_OFFSET_PER_EXTENT = np.array([0.6, -1.9, 1.7])
#: [m] The least extent framed: a single small part is still seen with the table around it.
MIN_EXTENT = 0.2


def build_blueprint(
    cameras: Sequence[str] = (), *, look_at: Sequence[float] | None = None, extent: float = 0.4
) -> rrb.Blueprint:
    """The default layout; ``cameras`` are camera entity paths (``world/cameras/<name>``) to show as images.

    With ``look_at`` (a point [m, world], e.g. the centre of the parts on the table) the 3D scene opens looking
    at it from a distance proportional to ``extent`` [m] (the half size of what should fill the view, at least
    :data:`MIN_EXTENT`); without it, the viewer frames everything logged (the whole arena, the parts as specks).
    The side panels start collapsed so the views have the room (a click opens them).
    """
    eye = None
    if look_at is not None:
        target = np.asarray(look_at, dtype=float)
        eye = rrb.EyeControls3D(
            position=target + EYE_OFFSET_PER_EXTENT * max(float(extent), MIN_EXTENT),
            look_target=target,
            eye_up=[0.0, 0.0, 1.0],
        )
    world = rrb.Spatial3DView(
        origin="world",
        name="scene (world)",
        contents=["+ $origin/**", "- /world/cameras/*/depth", "- /world/cameras/*/segmentation"],
        eye_controls=eye,
    )
    reference = rrb.Spatial3DView(origin="reference", name="reference tool R and the ranked constructions")
    images = [
        rrb.Spatial2DView(
            origin=path,
            name=f"{path.rsplit('/', 1)[-1]}: rgb + parts",
            contents=["$origin/rgb", "$origin/segmentation"],
        )
        for path in cameras
    ] + [
        rrb.Spatial2DView(origin=path, name=f"{path.rsplit('/', 1)[-1]}: depth", contents=["$origin/depth"])
        for path in cameras
    ]
    documents = rrb.Tabs(
        rrb.TextDocumentView(origin="ranking/table", name="ranking"),
        rrb.TextDocumentView(origin="ranking/predicted", name="predicted (--predict)"),
        rrb.TextDocumentView(origin="attempts/detail", name="attempt (attempt timeline)"),
    )
    right = rrb.Vertical(rrb.Tabs(*images), documents, row_shares=[1, 1]) if images else documents
    series = rrb.Horizontal(
        rrb.TimeSeriesView(origin="metrics/magnets", name="magnet loads [N] (sim_time)"),
        rrb.TimeSeriesView(origin="ranking/terms", name="λ-weighted terms by rank"),
        rrb.TimeSeriesView(origin="metrics/attempts", name="attempts: e_const, success, peak loads"),
    )
    log = rrb.TextLogView(origin="log", name="log")
    # Half the width for the camera images and the ranking, whose table has nine columns.
    return rrb.Blueprint(
        rrb.Vertical(
            rrb.Horizontal(rrb.Tabs(world, reference), right, column_shares=[1, 1]),
            rrb.Horizontal(series, log, column_shares=[3, 2]),
            row_shares=[3, 1],
        ),
        rrb.BlueprintPanel(state="collapsed"),
        rrb.SelectionPanel(state="collapsed"),
        rrb.TimePanel(state="collapsed", timeline="sim_time"),
    )


def parts_focus(clouds, table_top) -> tuple[np.ndarray | None, float]:
    """Where the 3D view should look and the half size [m] it should frame: the box of the perceived part
    clouds (world frame) on the table top, or nothing if no part was seen."""
    if not clouds:
        return None, 0.0
    points = np.concatenate([np.asarray(c, dtype=float).reshape(-1, 3) for c in clouds.values()])
    low, high = points.min(axis=0), points.max(axis=0)
    centre = (low + high) / 2.0
    if table_top is not None:
        centre[2] = float(np.asarray(table_top, dtype=float)[2])
    return centre, float(np.max(high[:2] - low[:2])) / 2.0
