"""Why B+C ranks first: the ranking as a table with every term, and the SQs that made it.

Entity paths::

    ranking/table                       TextDocument: rank, parts, e_const and every term, attachments, P
    ranking/terms/<term>                Scalars over the ``rank`` timeline (λ-weighted terms and e_const)
    world/parts/<P>/sq                  the SQ fitted to part P (world frame), and its parameters
    world/parts/<P>/magnets             known attachments A of P (dots by polarity, outward arrows)
    reference/components/<j>/sq         the SQ of reference component r_j (reference frame)
    reference/construction/<j>          over the ``rank`` timeline: the part assigned to r_j, aligned to R
                                        (Alg. 2 Align), as its SQ
    reference/construction/P            over the ``rank`` timeline: the candidate attachment points P
    world/candidates/<rank>             P on the parts where they lie on the table (top constructions)
"""

from __future__ import annotations

import math
from collections.abc import Mapping

import numpy as np
import rerun as rr

from .colors import ATTACHMENT_COLOR, part_colors, reference_color
from .geometry import ATTACHMENT_RADIUS, log_attachments, log_superquadric

#: Rows of the ranking table.
TABLE_ROWS = 20
#: Constructions shown one per step of the ``rank`` timeline (aligned SQs, P, term series).
TIMELINE_RANKS = 10
#: Constructions whose P is drawn on the parts in the world.
WORLD_CANDIDATES = 3
#: Names of the terms in the table and the series.
TERMS = ("e_shape", "e_scale", "e_ratio", "e_att")


def _number(value: float, digits: int = 4) -> str:
    if math.isnan(value):
        return "-"
    if math.isinf(value):
        return "∞"
    return f"{value:.{digits}f}"


def _attachment_label(ranking, construction) -> str:
    if not ranking.attachments_known or ranking.attachments is None:
        return f"{len(construction.plans)} place(s) to try"
    labels = []
    for joint in construction.plan.joints if construction.plans else ():
        sides = []
        for side, index in zip(joint.components, joint.attachments, strict=True):
            name = construction.parts[side]
            sides.append(
                "none" if index is None else ranking.attachments[name][index].name or f"{name}#{index}"
            )
        labels.append("/".join(sides))
    return " ".join(labels) or "-"


def _points_mm(construction) -> str:
    if not construction.plans:
        return "-"
    return " ".join(
        "(" + ", ".join(f"{1000 * v:.0f}" for v in joint.point_reference) + ")"
        for joint in construction.plan.joints
    )


def term_gaps(ranking, first: int = 0, second: int = 1) -> dict[str, float]:
    """λ-weighted term differences (second − first) between two ranks; they sum to the e_const gap.

    e_att is left out when attachments are unknown (it is 0 and not part of e_const then).
    """
    a, b = ranking[first], ranking[second]
    weights = ranking.weights
    lambdas = {"e_shape": weights.shape, "e_scale": weights.scale, "e_ratio": weights.ratio}
    if ranking.attachments_known and weights.attachment > 0:
        lambdas["e_att"] = weights.attachment
    return {term: weight * (getattr(b, term) - getattr(a, term)) for term, weight in lambdas.items()}


def why_first(ranking) -> str:
    """One sentence: how much of the gap between rank 1 and rank 2 each (λ-weighted) term explains."""
    if len(ranking) < 2:
        return ""
    first, second = ranking[0], ranking[1]
    gaps = [f"λ·Δ{term} = {delta:+.4f}" for term, delta in term_gaps(ranking).items() if math.isfinite(delta)]
    return (
        f"**{' + '.join(first.parts)}** ranks above **{' + '.join(second.parts)}** by Δe_const = "
        f"{_number(second.e_const - first.e_const)}: "
        + ", ".join(gaps)
        + " (positive: the term favours rank 1)."
    )


def ranking_markdown(ranking, *, limit: int = TABLE_ROWS) -> str:
    """The ranking as a markdown document: Λ, counts, the top ``limit`` rows with every term, and why #1 won."""
    weights = ranking.weights
    known = ranking.attachments_known
    lines = [
        "# Construction ranking (Algorithm 1)",
        "",
        "e_const = λ1 e_scale + λ2 e_shape + λ3 e_ratio + λ4 e_att with Λ = "
        f"(shape {weights.shape:g}, scale {weights.scale:g}, ratio {weights.ratio:g}, "
        f"attachment {weights.attachment:g}); attachments {'known' if known else 'unknown'}; "
        f"{ranking.n_configurations} configurations ({ranking.n_assignments} assignments nPm), "
        f"ranked in {1000 * ranking.timings['total']:.0f} ms.",
        "",
        "| # | parts | e_const | e_shape | e_scale [m] | e_ratio | e_att [m] | attachments | P [mm] |",
        "|---:|---|---:|---:|---:|---:|---:|---|---|",
    ]
    for i, c in enumerate(ranking.constructions[:limit], start=1):
        e_att = _number(c.e_att) if known else "-"
        lines.append(
            f"| {i} | {' + '.join(c.parts)} | {_number(c.e_const)} | {_number(c.e_shape)} | "
            f"{_number(c.e_scale)} | {_number(c.e_ratio)} | {e_att} | {_attachment_label(ranking, c)} | "
            f"{_points_mm(c)} |"
        )
    if len(ranking) > limit:
        lines.append(f"| … | {len(ranking) - limit} more | | | | | | | |")
    reason = why_first(ranking)
    if reason:
        lines += ["", reason]
    failed = {k: v for k, v in ranking.fit_status.items() if v not in ("converged", "given", "ok")}
    if failed:
        lines += ["", "Fits to check: " + ", ".join(f"{k} ({v})" for k, v in failed.items())]
    return "\n".join(lines)


def log_predictions(stream: rr.RecordingStream, rows) -> None:
    """Log a build's predictions (``--predict``; ``rows``: (rank index, construction, Prediction) in the order
    the build tries them) as the ``ranking/predicted`` table."""
    from ..build.report import format_predictions

    text = "# Predicted, in the order tried\n\n```\n" + format_predictions(rows) + "\n```"
    stream.log("ranking/predicted", rr.TextDocument(text, media_type="text/markdown"), static=True)


def log_ranking(
    stream: rr.RecordingStream,
    ranking,
    *,
    colors: Mapping[str, np.ndarray] | None = None,
    table_rows: int = TABLE_ROWS,
    timeline_ranks: int = TIMELINE_RANKS,
    world_candidates: int = WORLD_CANDIDATES,
) -> None:
    """Log a :class:`toolmacgyver.planner.Ranking`: its table, term series, every SQ, magnets, aligned parts, P.

    The part SQs and candidate points are drawn in the parts' own frame, which is the world frame for clouds
    perceived in the simulator.
    """
    colors = dict(colors) if colors is not None else part_colors(ranking.part_names)
    stream.log(
        "ranking/table",
        rr.TextDocument(ranking_markdown(ranking, limit=table_rows), media_type="text/markdown"),
        static=True,
    )
    for name, sq in zip(ranking.part_names, ranking.parts, strict=True):
        status = ranking.fit_status.get(f"part:{name}", "")
        log_superquadric(
            stream, f"world/parts/{name}/sq", sq, color=colors[name], title=f"part {name} ({status})"
        )
        if ranking.attachments is not None:
            log_attachments(stream, f"world/parts/{name}/magnets", ranking.attachments.get(name, ()))
    for j, sq in enumerate(ranking.reference):
        status = ranking.fit_status.get(f"reference:{j}", "")
        log_superquadric(
            stream, f"reference/components/{j}/sq", sq, color=reference_color(j), title=f"r{j + 1} ({status})"
        )
    _log_term_series(stream, ranking, timeline_ranks)
    _log_aligned(stream, ranking, colors, timeline_ranks)
    for k, construction in enumerate(ranking.constructions[:world_candidates]):
        if not construction.plans:
            continue
        points, labels = [], []
        for joint in construction.plan.joints:
            for side, point in zip(joint.components, joint.points_part, strict=True):
                points.append(point)
                labels.append(f"#{k + 1} {'+'.join(construction.parts)} on {construction.parts[side]}")
        stream.log(
            f"world/candidates/{k + 1}",
            rr.Points3D(
                points, colors=ATTACHMENT_COLOR, radii=ATTACHMENT_RADIUS, labels=labels, show_labels=False
            ),
            static=True,
        )
    best = ranking.best if len(ranking) else None
    stream.log(
        "log/run",
        rr.TextLog(
            f"ranked {ranking.n_configurations} configurations; best {' + '.join(best.parts) if best else '-'} "
            f"e_const {_number(best.e_const) if best else '-'}",
            level=rr.TextLogLevel.INFO,
        ),
    )


def _log_term_series(stream: rr.RecordingStream, ranking, count: int) -> None:
    """λ-weighted terms and e_const against rank (finite values only: e_att = ∞ has no point)."""
    shown = ranking.constructions[:count]
    if not shown:
        return
    weights = ranking.weights
    lambdas = {
        "e_shape": weights.shape,
        "e_scale": weights.scale,
        "e_ratio": weights.ratio,
        "e_att": weights.attachment,
    }
    series = {"e_const": [c.e_const for c in shown]}
    for term in TERMS:
        if term == "e_att" and not ranking.attachments_known:
            continue
        series[term] = [lambdas[term] * getattr(c, term) for c in shown]
    for term, values in series.items():
        values = np.asarray(values, dtype=np.float64)
        ranks = np.arange(1, len(values) + 1)
        finite = np.isfinite(values)
        name = term if term == "e_const" else f"λ·{term}"
        stream.log(f"ranking/terms/{term}", rr.SeriesLines(names=name), static=True)
        if finite.any():
            stream.send_columns(
                f"ranking/terms/{term}",
                indexes=[rr.TimeColumn("rank", sequence=ranks[finite])],
                columns=rr.Scalars.columns(scalars=values[finite]),
            )


def _log_aligned(stream: rr.RecordingStream, ranking, colors, count: int) -> None:
    """On the ``rank`` timeline: each construction's parts placed on R by Alg. 2 Align, and its P.

    Logged from the last shown rank to the first, so that on the other timelines (where all these rows share
    one time) the viewer shows rank 1.
    """
    shown = ranking.constructions[:count]
    for k in reversed(range(len(shown))):
        construction = shown[k]
        if not construction.plans:
            continue
        stream.set_time("rank", sequence=k + 1)
        plan = construction.plan
        for j, (name, pose) in enumerate(zip(construction.parts, plan.reference_from_part, strict=True)):
            sq = ranking.parts[construction.part_indices[j]].transformed(pose)
            log_superquadric(
                stream,
                f"reference/construction/{j}",
                sq,
                color=colors[name],
                title=f"rank {k + 1}: part {name} as r{j + 1} (Chamfer {1000 * plan.alignment_error[j]:.1f} mm)",
                static=False,
            )
        points = [joint.point_reference for joint in plan.joints]
        stream.log(
            "reference/construction/P",
            rr.Points3D(
                points,
                colors=ATTACHMENT_COLOR,
                radii=ATTACHMENT_RADIUS,
                labels=[f"#{k + 1} {' + '.join(construction.parts)}"] * len(points),
            ),
        )
    stream.disable_timeline("rank")
