"""Plain-text table of a build's predictions, for the CLI (returns strings; prints nothing)."""

from __future__ import annotations

import math


def _margin(margin: dict) -> str:
    """The prediction's figures in a few words: ``load/rating``, beans, nail depth."""
    words = []
    if "rating" in margin:
        words.append(f"{margin['load']:.1f}/{margin['rating']:g} N ({margin['ratio']:.2f})")
    elif margin.get("rigid"):
        words.append("no joint")
    elif "load" in margin:
        words.append(f"{margin['load']:.1f} N")
    if "beans" in margin:
        words.append(f"{margin['beans']} beans")
    if "nail_depth" in margin:
        words.append(f"nail {margin['nail_depth'] * 1e3:.0f} mm")
    if margin.get("like_poles"):
        words.append("like poles")
    return ", ".join(words) or "-"


def format_predictions(rows) -> str:
    """``rows`` ((rank index, construction, Prediction), in the order the build tries them) as an aligned
    table: that order, the paper's rank, parts and magnets, e_const, the prediction, its margin and why. A
    part used whole (tool substitution: rank index None, a :class:`~toolmacgyver.build.substitute.WholeCandidate`)
    shows ``whole`` for its rank and its substitution score O_S^eq for e_const."""
    header = ("try", "rank", "parts", "magnets", "e_const", "predicted", "margin", "why")
    table = [header]
    for k, (index, construction, prediction) in enumerate(rows, start=1):
        plans = getattr(construction, "plans", ())
        magnets = (
            " ".join(
                "/".join("-" if a is None else str(a) for a in joint.attachments) for joint in plans[0].joints
            )
            if plans
            else "-"
        )
        e_const = construction.e_const
        table.append(
            (
                str(k),
                "whole" if index is None else str(index + 1),
                " + ".join(construction.parts),
                magnets,
                f"{e_const:.4f}" if math.isfinite(e_const) else ("-" if math.isnan(e_const) else "inf"),
                prediction.label,
                _margin(prediction.margin),
                prediction.reason,
            )
        )
    widths = [max(len(row[i]) for row in table) for i in range(len(header))]
    return "\n".join(
        "  ".join(cell.ljust(width) for cell, width in zip(row, widths, strict=True)).rstrip()
        for row in table
    )
