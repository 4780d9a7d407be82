"""What the robot tried: one entry per attempt on the ``attempt`` timeline, with its stages, events and outcome.

Attempt k (1-based, ``Attempt.index + 1``) sits at ``attempt = k``. Entity paths::

    log/attempts                        TextLog: start and outcome of each attempt (WARN when it failed)
    log/stages                          TextLog: each stage (pick, attach, release, pick_tool, the test)
    log/events                          TextLog: magnet and grasp events (engaged, refused, broke ...)
    attempts/detail                     TextDocument at attempt = k: the whole attempt (stages, events, loads)
    metrics/attempts/e_const            Scalars: e_const of the construction tried
    metrics/attempts/success            Scalars: 1 when the test passed, 0 when not
    metrics/attempts/peak_load/<pair>   Scalars: the highest magnet load of the attempt [N]
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import rerun as rr

TIMELINE = "attempt"


def attempt_label(attempt) -> str:
    """``"attempt 2: B + D (rank 2, place 1)"``; ``"attempt 1: E (used whole)"`` for a part used as the tool
    (rank -1, tool substitution)."""
    tried = "used whole" if attempt.rank < 0 else f"rank {attempt.rank + 1}, place {attempt.plan + 1}"
    return f"attempt {attempt.index + 1}: {' + '.join(attempt.construction)} ({tried})"


def outcome_text(attempt) -> str:
    """One line: label, SUCCESS or FAILED with the reason, and the wall time."""
    mark = "SUCCESS" if attempt.success else "FAILED"
    seconds = attempt.seconds.get("total")
    took = f" [{seconds:.0f} s]" if seconds is not None else ""
    return f"{attempt_label(attempt)} {mark}: {attempt.reason or '-'}{took}"


def event_text(event: Mapping[str, Any]) -> str:
    """A magnet or grasp event dict (``MotionResult.events``) as one line."""
    source, kind = event.get("source", "event"), event.get("kind", "?")
    parts = event.get("parts")
    what = f" {'-'.join(parts)}" if isinstance(parts, Sequence) and not isinstance(parts, str) else ""
    if not what and event.get("part"):
        what = f" {event['part']}"
    load = event.get("load")
    load_text = f", load {load:.2f} N" if isinstance(load, int | float) and load else ""
    time = event.get("time")
    at = f" at t = {time:.2f} s" if isinstance(time, int | float) else ""
    return f"{source} {kind}{what}{load_text}{at}"


def _short(value: Any) -> str:
    """Numbers (and lists of them) with 4 decimals, other values as they are."""
    if isinstance(value, float):
        return f"{value:.4f}"
    if isinstance(value, list | tuple) and value and all(isinstance(v, int | float) for v in value):
        return "(" + ", ".join(_short(float(v)) for v in value) + ")"
    return str(value)


def _stage_reason(stage: Mapping[str, Any]) -> str:
    """A stage's ``"<status>: <reason>"`` (just the reason when it succeeded, or when logged without a status)."""
    status, reason = stage.get("status"), stage.get("reason", "")
    return reason if status in (None, "ok") else f"{status}: {reason}"


def attempt_markdown(attempt) -> str:
    """The whole attempt as markdown: outcome, attachment, stages, events, peak loads and timings."""
    lines = [
        f"# {attempt_label(attempt)}",
        "",
        f"**{'SUCCESS' if attempt.success else 'FAILED'}**: {attempt.reason or '-'}",
    ]
    prediction = getattr(attempt, "prediction", None)
    if prediction:
        label = {True: "works", False: "fails", None: "?"}[prediction["works"]]
        lines.append(f"\npredicted: {label}: {prediction['reason']}")
    e_const = attempt.e_const
    lines.append(f"\ne_const = {e_const:.4f}" if math.isfinite(e_const) else "\ne_const = ∞")
    if attempt.attachment:
        lines += ["", "## Attachment", ""]
        lines += [f"- {key}: {_short(value)}" for key, value in attempt.attachment.items()]
    if attempt.stages:
        lines += [
            "",
            "## Stages",
            "",
            "| stage | ok | steps | sim time [s] | reason |",
            "|---|---|---:|---:|---|",
        ]
        for stage in attempt.stages:
            lines.append(
                f"| {stage.get('stage')} | {'yes' if stage.get('ok') else 'no'} | {stage.get('steps', '')} | "
                f"{stage.get('sim_time', '')} | {_stage_reason(stage)} |"
            )
    if attempt.events:
        lines += ["", "## Events", ""] + [f"- {event_text(e)}" for e in attempt.events]
    if attempt.peak_loads:
        lines += ["", "## Peak magnet loads", ""]
        contacts = getattr(attempt, "peak_contacts", {})
        for pair, load in attempt.peak_loads.items():
            beside = f" (contact between the parts: {contacts[pair]:.2f} N)" if pair in contacts else ""
            lines.append(f"- {pair}: {load:.2f} N{beside}")
    if attempt.seconds:
        lines += ["", "## Wall time", ""] + [f"- {k}: {v:.1f} s" for k, v in attempt.seconds.items()]
    return "\n".join(lines)


def log_attempt_start(stream: rr.RecordingStream, index: int, construction) -> None:
    """Mark the start of attempt ``index`` (0-based) of ``construction`` (a planner Construction)."""
    stream.set_time(TIMELINE, sequence=index + 1)
    e_const = construction.e_const
    score = f" (e_const {e_const:.4f})" if math.isfinite(e_const) else ""
    text = f"attempt {index + 1}: building {' + '.join(construction.parts)}{score}"
    stream.log("log/attempts", rr.TextLog(text, level=rr.TextLogLevel.DEBUG))


def log_attempt(stream: rr.RecordingStream, attempt) -> None:
    """Log a finished :class:`toolmacgyver.build.Attempt` at ``attempt = index + 1``."""
    k = attempt.index + 1
    stream.set_time(TIMELINE, sequence=k)
    level = rr.TextLogLevel.INFO if attempt.success else rr.TextLogLevel.WARN
    for stage in attempt.stages:
        stream.log(
            "log/stages",
            rr.TextLog(
                f"attempt {k} {stage.get('stage')}: {'ok' if stage.get('ok') else _stage_reason(stage) or 'failed'} "
                f"({stage.get('steps', 0)} steps, {stage.get('sim_time', 0)} s)",
                level=rr.TextLogLevel.INFO if stage.get("ok") else rr.TextLogLevel.WARN,
            ),
        )
    for event in attempt.events:
        broke = event.get("kind") in ("broke", "refused")
        stream.log(
            "log/events",
            rr.TextLog(
                f"attempt {k}: {event_text(event)}",
                level=rr.TextLogLevel.WARN if broke else rr.TextLogLevel.INFO,
            ),
        )
    stream.log("log/attempts", rr.TextLog(outcome_text(attempt), level=level))
    stream.log("attempts/detail", rr.TextDocument(attempt_markdown(attempt), media_type="text/markdown"))
    if math.isfinite(attempt.e_const):
        stream.log("metrics/attempts/e_const", rr.Scalars(attempt.e_const))
    stream.log("metrics/attempts/success", rr.Scalars(float(attempt.success)))
    for pair, load in attempt.peak_loads.items():
        stream.log(
            f"metrics/attempts/peak_load/{rr.escape_entity_path_part(str(pair))}", rr.Scalars(float(load))
        )
