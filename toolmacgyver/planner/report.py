"""Plain-text tables of a ranking, for the CLI and logs (returns strings; prints nothing)."""

from __future__ import annotations

import math

from .ranking import Ranking
from .types import Construction


def _number(value: float, digits: int = 4) -> str:
    if math.isinf(value):
        return "inf"
    return f"{value:.{digits}f}"


def _attachments(ranking: Ranking, construction: Construction) -> str:
    """Per joint "A1/B2": the chosen attachment names, "none" for a part without any."""
    if not ranking.attachments_known or ranking.attachments is None:
        return f"{len(construction.plans)} place(s)"
    labels = []
    for joint in construction.plan.joints:
        sides = []
        for side, index in zip(joint.components, joint.attachments, strict=True):
            name = construction.parts[side]
            sides.append(
                "none" if index is None else ranking.attachments[name][index].name or f"{name}#{index}"
            )
        labels.append("/".join(sides))
    return " ".join(labels) or "-"


def format_substitutes(substitutes) -> str:
    """Substitutes (:class:`~toolmacgyver.planner.Substitute`, best first) as an aligned table: rank, part,
    score (``λ1 e_scale + λ2 e_shape + λ3 e_ratio``, no e_att: nothing is attached) and its terms."""
    rows = [("#", "part", "score", "e_shape", "e_scale[m]", "e_ratio")]
    for i, s in enumerate(substitutes, start=1):
        rows.append(
            (str(i), s.name, _number(s.score), _number(s.e_shape), _number(s.e_scale), _number(s.e_ratio))
        )
    widths = [max(len(row[k]) for row in rows) for k in range(len(rows[0]))]
    return "\n".join("  ".join(c.ljust(w) for c, w in zip(row, widths, strict=True)).rstrip() for row in rows)


def format_ranking(ranking: Ranking, *, limit: int | None = None) -> str:
    """The ranking as an aligned table: rank, parts, e_const and every term, attachments, P [mm].

    Parameters
    ----------
    ranking : Ranking
    limit : int, optional
        Show at most this many rows.
    """
    header = ("#", "parts", "e_const", "e_shape", "e_scale[m]", "e_ratio", "e_att[m]", "attachments", "P[mm]")
    rows = [header]
    shown = ranking.constructions if limit is None else ranking.constructions[:limit]
    for i, c in enumerate(shown, start=1):
        points = " ".join(
            "(" + ", ".join(f"{1000 * v:.0f}" for v in joint.point_reference) + ")" for joint in c.plan.joints
        )
        rows.append(
            (
                str(i),
                " + ".join(c.parts),
                _number(c.e_const),
                _number(c.e_shape),
                _number(c.e_scale),
                _number(c.e_ratio),
                _number(c.e_att) if ranking.attachments_known else "-",
                _attachments(ranking, c),
                points or "-",
            )
        )
    widths = [max(len(row[k]) for row in rows) for k in range(len(header))]
    lines = [
        "  ".join(
            cell.ljust(w) if k in (1, 7, 8) else cell.rjust(w)
            for k, (cell, w) in enumerate(zip(row, widths, strict=True))
        ).rstrip()
        for row in rows
    ]
    w = ranking.weights
    summary = (
        f"{len(shown)} shown of {ranking.n_configurations} configurations "
        f"({ranking.n_assignments} assignments nPm); Λ = (shape {w.shape:g}, scale {w.scale:g}, "
        f"ratio {w.ratio:g}, attachment {w.attachment:g}); attachments "
        f"{'known' if ranking.attachments_known else 'unknown'}; {1000 * ranking.timings['total']:.1f} ms"
    )
    return "\n".join([*lines, summary])
