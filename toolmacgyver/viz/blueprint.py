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

import rerun.blueprint as rrb


def build_blueprint(cameras: Sequence[str] = ()) -> rrb.Blueprint:
    """The default layout; ``cameras`` are camera entity paths (``world/cameras/<name>``) to show as images."""
    world = rrb.Spatial3DView(
        origin="world",
        name="scene (world)",
        contents=["+ $origin/**", "- /world/cameras/*/depth", "- /world/cameras/*/segmentation"],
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
