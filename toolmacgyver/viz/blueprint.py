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

#: Where the 3D view's eye starts, relative to the table top's centre, per metre of the table's half extent:
#: from the robot's side and a little to its right, 35 degrees above the table, so the parts, their
#: superquadrics and the arm fill the view rather than the whole arena's floor.
EYE_OFFSET_PER_HALF_EXTENT = np.array([-1.7, -1.4, 1.3])


def build_blueprint(
    cameras: Sequence[str] = (), *, table_top: Sequence[float] | None = None, table_half_extent: float = 0.4
) -> rrb.Blueprint:
    """The default layout; ``cameras`` are camera entity paths (``world/cameras/<name>``) to show as images.

    With ``table_top`` (the centre of the table's top [m, world]) the 3D scene opens framing the table, whose
    larger half extent is ``table_half_extent`` [m]; without it, the viewer frames everything logged.
    """
    eye = None
    if table_top is not None:
        target = np.asarray(table_top, dtype=float)
        eye = rrb.EyeControls3D(
            position=target + EYE_OFFSET_PER_HALF_EXTENT * float(table_half_extent),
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
        rrb.TextDocumentView(origin="attempts/detail", name="attempt (attempt timeline)"),
    )
    right = rrb.Vertical(rrb.Tabs(*images), documents, row_shares=[1, 1]) if images else documents
    series = rrb.Horizontal(
        rrb.TimeSeriesView(origin="metrics/magnets", name="magnet loads [N] (sim_time)"),
        rrb.TimeSeriesView(origin="ranking/terms", name="λ-weighted terms by rank"),
        rrb.TimeSeriesView(origin="metrics/attempts", name="attempts: e_const, success, peak loads"),
    )
    log = rrb.TextLogView(origin="log", name="log")
    return rrb.Blueprint(
        rrb.Vertical(
            rrb.Horizontal(rrb.Tabs(world, reference), right, column_shares=[3, 2]),
            rrb.Horizontal(series, log, column_shares=[3, 2]),
            row_shares=[3, 1],
        ),
        collapse_panels=False,
    )
