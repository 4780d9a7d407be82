"""``toolmacgyver build``: perceive, rank, then build and test constructions with the arm until one works."""

from __future__ import annotations

import argparse
import contextlib
import json
import sys
from datetime import datetime
from pathlib import Path

from . import _args


def register(subparsers) -> None:
    parser = subparsers.add_parser(
        "build",
        help="build and test a tool with the robot arm (the paper's build-and-test cycle)",
        description="Perceive the parts with the RGB-D camera, segment, fit superquadrics, rank the constructions "
        "(Algorithms 1 and 2), then build and test them with the arm in rank order until one succeeds. Every "
        "attempt is written to <out>/attempts.jsonl as it ends.",
    )
    parser.add_argument("scenario", help=_args.scenario_choices())
    parser.add_argument(
        "--robot",
        default="Panda",
        help="a robot with a controller config in controllers/ (Panda, Sawyer, UR5e)",
    )
    parser.add_argument(
        "--attachments",
        choices=("known", "unknown"),
        default="known",
        help="whether the planner knows where the magnets are (default: known)",
    )
    parser.add_argument("--seed", type=_args.seed, default=0, help="seeds placements, segmentation and fits")
    parser.add_argument(
        "--max-attempts",
        type=int,
        default=None,
        metavar="K",
        help="give up after K attempts (default: the scenario's [build] max_attempts)",
    )
    parser.add_argument(
        "--blind",
        action="store_true",
        help="unknown attachments as in the paper: do not look at the parts for their magnets, find them by "
        "trying places (default: look from around the table first)",
    )
    parser.add_argument(
        "--out",
        type=Path,
        default=None,
        help="output folder (default: logs/<scenario>-<robot>-<attachments>-<time>)",
    )
    _args.add_predict_flags(
        parser,
        order_help="predict each construction in an imagined test before building, and try those predicted "
        "to work first (known attachments)",
        log_help="predict and log each construction's prediction, but build in the ranking's order",
    )
    parser.add_argument(
        "--density",
        type=float,
        default=None,
        metavar="KG_M3",
        help="the parts' density the prediction assumes [kg/m^3] (default 600, softwood)",
    )
    parser.add_argument("--json", action="store_true", help="print a JSON summary instead of tables")
    parser.add_argument(
        "--record",
        type=Path,
        default=None,
        metavar="PATH.rrd",
        help="rerun recording of the run (default: <out>/recording.rrd); open it with `toolmacgyver view`",
    )
    parser.add_argument("--no-record", action="store_true", help="do not write a rerun recording")
    parser.add_argument(
        "--spawn", action="store_true", help="also stream to a live rerun viewer, if one can open"
    )
    parser.add_argument(
        "--video",
        type=Path,
        default=None,
        metavar="PATH.mp4",
        help="render the attempts to a video (.mp4, .avi or .gif; slow with software rendering)",
    )
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from ..errors import InputError
    from ..scenario import load_scenario

    if args.max_attempts is not None and args.max_attempts < 1:
        raise InputError(f"--max-attempts must be at least 1, got {args.max_attempts}")
    _args.record_file(args.record)  # where the outputs go, checked before the build starts
    if args.video is not None:
        _args.output_file(args.video, "--video")
    spec = load_scenario(args.scenario)
    from ..doctor import require_rendering

    # The cameras are the build's first step: say now, in one line, if they cannot work. Before robosuite is
    # imported, which sets MUJOCO_GL=egl over the user's choice (other than osmesa and glx).
    require_rendering()
    from .._progress import FitBar, progress_bar, say
    from ..build import BuildOptions, run_build
    from ..build.report import format_predictions
    from ..planner.report import format_ranking

    stamp = datetime.now().strftime("%Y%m%d-%H%M%S")
    out = _args.output_folder(
        args.out or Path("logs") / f"{spec.name}-{args.robot.lower()}-{args.attachments}-{stamp}"
    )
    options = BuildOptions(
        robot=args.robot,
        attachments=args.attachments,
        seed=args.seed,
        max_attempts=args.max_attempts,
        out_dir=out,
        predict=args.predict,
        see_magnets=not args.blind,
        **({} if args.density is None else {"density": args.density}),
    )
    quiet = args.json
    # Lines go to stdout (stderr with --json) above two bars on stderr, drawn on a terminal only: the
    # superquadric fits, then the physical attempts out of the budget.
    lines = sys.stderr if quiet else sys.stdout
    fit_bar = FitBar()
    attempts_bar = []

    def show_ranking(ranking) -> None:
        if not quiet:
            say(
                f"{spec.name}: {ranking.n_assignments} assignments, {ranking.n_configurations} configurations"
            )
            say(format_ranking(ranking, limit=10))
        budget = options.attempt_budget(spec.build.max_attempts)
        attempts_bar.append(progress_bar(budget, "attempts", unit="attempt"))

    def show_magnets(seen) -> None:
        counts = ", ".join(f"{part} {len(magnets)}" for part, magnets in sorted(seen.items()))
        say(f"magnets seen on the parts (looked at from around the table): {counts}")

    def show_predictions(rows) -> None:
        if not quiet:
            say(
                "predicted, in the order tried (those predicted to work with margin, the rest, like poles last):"
                if options.predict == "order"
                else "predicted, in the order tried (the ranking's):"
            )
            say(format_predictions(rows))

    def show_attempt(attempt) -> None:
        if not quiet:
            mark = "SUCCESS" if attempt.success else "failed "
            say(
                f"attempt {attempt.index + 1}: {'+'.join(attempt.construction)} ({_tried_as(attempt)}) "
                f"{mark} {attempt.reason}  [{attempt.seconds.get('total', 0):.0f} s]"
            )
        else:
            say(
                f"attempt {attempt.index + 1}: {'+'.join(attempt.construction)} "
                f"{'success' if attempt.success else 'failed'}",
                file=sys.stderr,
            )
        for bar in attempts_bar:
            bar.update()

    def show_stage(name: str, seconds: float, outcome: str) -> None:
        said = "" if outcome == "ok" else f" - {outcome}"
        say(f"  {name} {seconds:.1f} s{said}", file=lines)

    def show_planning(refusal) -> None:
        say(
            f"planned: {'+'.join(refusal.construction)} (rank {refusal.rank + 1}, place {refusal.plan + 1}) "
            f"not built, {refusal.reason.removeprefix('plan: ')}",
            file=lines,
        )

    if args.no_record and (args.spawn or args.video or args.record):
        raise InputError("--no-record cannot be combined with --record, --spawn or --video")
    recorder = None
    if not args.no_record:
        from ..viz import Recorder

        recorder = Recorder(
            args.record or out / "recording.rrd", spawn=args.spawn, video=args.video, recording_id=out.name
        )
        for note in recorder.outputs.notes:
            print(f"note: {note}", file=sys.stderr)
    with recorder or contextlib.nullcontext():
        hooks = recorder.callbacks() if recorder else {}
        try:
            report = run_build(
                spec,
                options,
                on_perception=hooks.get("on_perception"),
                on_attempt_start=hooks.get("on_attempt_start"),
                on_ranking=_both(show_ranking, hooks.get("on_ranking")),
                on_attempt=_both(show_attempt, hooks.get("on_attempt")),
                on_planning=show_planning,
                on_stage=show_stage,
                on_fit=fit_bar,
                on_prediction=_both(show_predictions, hooks.get("on_prediction")),
                on_magnets=_both(show_magnets, hooks.get("on_magnets")),
            )
        finally:
            fit_bar.close()
            for bar in attempts_bar:
                bar.close()
        if recorder:
            recorder.log_report(report)
    recorded = recorder.outputs if recorder else None
    if quiet:
        summary = report.summary()
        if recorded:
            summary.update(
                recording=str(recorded.recording),
                video=str(recorded.video) if recorded.video else None,
                contact_sheet=str(recorded.contact_sheet) if recorded.contact_sheet else None,
            )
        print(json.dumps(summary, indent=2))
    else:
        outcome = "built and tested a working tool" if report.success else "no construction passed the test"
        print(
            f"{outcome} after {len(report.attempts)} attempt(s), {report.constructions_tried} construction(s)"
            + (f" ({len(report.planning)} more planned and found not buildable)" if report.planning else "")
            + "; "
            f"{report.seconds.get('total', 0):.0f} s"
        )
        print(f"attempt log: {report.log_path}\nsummary: {report.summary_path}")
        if recorded:
            print(f"recording: {recorded.recording} ({recorded.size_bytes / 1e6:.1f} MB)")
            if recorded.video:
                print(f"video: {recorded.video} ({recorded.video_frames} frames)")
            if recorded.contact_sheet:
                print(f"contact sheet: {recorded.contact_sheet}")
    return 0 if report.success else 1


def _both(first, second):
    """A callback that calls ``first`` then ``second`` (either may be None)."""
    if first is None or second is None:
        return first or second

    def both(*args):
        first(*args)
        second(*args)

    return both


def _tried_as(attempt) -> str:
    """``rank R, place P`` of a construction's attempt; ``used whole`` for a part used as the tool."""
    if attempt.rank < 0:
        return "used whole"
    return f"rank {attempt.rank + 1}, place {attempt.plan + 1}"
