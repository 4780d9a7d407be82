"""Rates over a sweep: one row per (scenario, robot, attachments), from the ``runs.jsonl`` records."""

from __future__ import annotations

from collections import Counter
from collections.abc import Iterable, Sequence
from typing import Any

import numpy as np

from .cases import predict_suffix
from .outcome import PAPER_OUTCOMES


def summarise(records: Iterable[dict[str, Any]]) -> list[dict[str, Any]]:
    """One row per (scenario, robot, attachments) in the order first seen.

    Rates are over the runs that finished (``status == "done"``); runs that crashed or whose worker died
    are counted as ``errors`` beside them. Attempts are physical ones; what the planner found it could not
    build (nothing moved) is counted apart, in ``planning_failures``. Margins: of the attempts that broke,
    the smallest peak load over the joint's rating (a break is clear when this is well above 1); of the
    attempts that worked, the largest (a hold is clear when this is well below 1).
    """
    groups: dict[tuple[str, str, str], list[dict[str, Any]]] = {}
    for record in records:
        attachments = record["attachments"] + predict_suffix(record.get("predict", "off"))
        if record.get("blind") and record["attachments"] == "unknown":
            attachments += "+blind"
        groups.setdefault((record["scenario"], record["robot"], attachments), []).append(record)
    return [_row(key, runs) for key, runs in groups.items()]


def _row(key: tuple[str, str, str], runs: list[dict[str, Any]]) -> dict[str, Any]:
    scenario, robot, attachments = key
    done = [r for r in runs if r["status"] == "done"]
    errors = [r for r in runs if r["status"] != "done"]
    n = len(done)
    attempts = [r["n_attempts"] for r in done]
    paper = [r["paper_outcome"] for r in done if r.get("paper_outcome") is not None]
    failures = Counter(a["category"] for r in done for a in r["attempts"] if not a["success"]) + Counter(
        "error" for _ in errors
    )
    planning = Counter(p["category"] for r in done for p in r.get("planning", ()))
    broke = [_max_ratio(a) for r in done for a in r["attempts"] if a["category"] == "broke"]
    held = [_max_ratio(a) for r in done for a in r["attempts"] if a["success"]]
    mode = attachments.split("+")[0]  # the paper's outcome is the same sequence with or without prediction
    expected = PAPER_OUTCOMES.get((done[0].get("scenario_name", scenario) if done else scenario, mode))
    return {
        "scenario": scenario,
        "robot": robot,
        "attachments": attachments,
        "runs": n,
        "errors": len(errors),
        "seeds": sorted(r["seed"] for r in runs),
        "success_rate": _rate(sum(r["success"] for r in done), n),
        "paper_outcome": expected.text if expected else None,
        "paper_outcome_rate": _rate(sum(paper), len(paper)) if expected and paper else None,
        "attempts_median": _quantile(attempts, 0.5),
        "attempts_p90": _quantile(attempts, 0.9),
        "first_success_median": _quantile([r["first_success"] for r in done if r["first_success"]], 0.5),
        "wall_seconds_median": _quantile([r["wall_seconds"] for r in done], 0.5),
        "failures": dict(failures.most_common()),
        "planning_failures": dict(planning.most_common()),
        "broke_load_ratio_min": min((b for b in broke if b is not None), default=None),
        "held_load_ratio_max": max((h for h in held if h is not None), default=None),
    }


def _max_ratio(attempt: dict[str, Any]) -> float | None:
    ratios = [v["ratio"] for v in attempt.get("peak_loads", {}).values() if v.get("ratio") is not None]
    return max(ratios) if ratios else None


def _rate(count: int, total: int) -> float | None:
    return None if total == 0 else round(count / total, 4)


def _quantile(values: Sequence[float], q: float) -> float | None:
    values = [v for v in values if v is not None]
    return None if not values else round(float(np.quantile(values, q, method="lower")), 3)


def format_table(rows: Sequence[dict[str, Any]]) -> str:
    """The summary as a Markdown table (it reads in a terminal and pastes into a README)."""
    header = (
        "| scenario | robot | attachments | runs | success | paper's outcome | attempts median / p90 "
        "| failures | margins (broke ≥ / held ≤) | wall s median |"
    )
    lines = [header, "|" + "---|" * header.count(" | ") + "---|"]
    for row in rows:
        runs = f"{row['runs']}" + (f" (+{row['errors']} error)" if row["errors"] else "")
        paper = (
            "—"
            if row["paper_outcome_rate"] is None
            else f"{_percent(row['paper_outcome_rate'])} ({row['paper_outcome']})"
        )
        failures = ", ".join(f"{k} {v}" for k, v in row["failures"].items()) or "none"
        if row.get("planning_failures"):
            failures += "; planned out: " + ", ".join(f"{k} {v}" for k, v in row["planning_failures"].items())
        margins = f"{_ratio(row['broke_load_ratio_min'])} / {_ratio(row['held_load_ratio_max'])}"
        lines.append(
            f"| {row['scenario']} | {row['robot']} | {row['attachments']} | {runs} "
            f"| {_percent(row['success_rate'])} | {paper} "
            f"| {_number(row['attempts_median'])} / {_number(row['attempts_p90'])} | {failures} | {margins} "
            f"| {_number(row['wall_seconds_median'], 0)} |"
        )
    return "\n".join(lines)


def _percent(rate: float | None) -> str:
    return "—" if rate is None else f"{100 * rate:.0f}%"


def _ratio(value: float | None) -> str:
    return "—" if value is None else f"{value:.2f}x"


def _number(value: float | None, digits: int = 1) -> str:
    if value is None:
        return "—"
    return f"{value:.0f}" if float(value).is_integer() or digits == 0 else f"{value:.{digits}f}"
