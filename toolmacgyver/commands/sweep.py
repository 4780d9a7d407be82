"""``toolmacgyver sweep``: many builds over scenarios, robots, attachment modes and seeds; success rates."""

from __future__ import annotations

import argparse
import json
import re
import sys
from datetime import datetime
from pathlib import Path

from . import _args


def register(subparsers) -> None:
    parser = subparsers.add_parser(
        "sweep",
        help="run many builds (scenarios x robots x attachments x seeds) in parallel and report success rates",
        description="One build per (scenario, robot, attachments, seed), on a local pool of worker processes "
        "or as Ray tasks. Each finished build is one JSON line in <out>/runs.jsonl, written as it ends; "
        "re-running with the same --out skips the finished ones (and retries those that crashed). The rates "
        "per (scenario, robot, attachments) go to <out>/summary.json and a table.",
    )
    parser.add_argument(
        "scenarios", nargs="*", metavar="SCENARIO", help="scenarios: " + _args.scenario_choices()
    )
    parser.add_argument(
        "--robots", default="Panda", help="comma-separated: Panda,Sawyer,UR5e (default: Panda)"
    )
    parser.add_argument(
        "--attachments", default="known", help="comma-separated: known,unknown (default: known)"
    )
    parser.add_argument(
        "--seeds", default="0-19", help="seeds and ranges, e.g. 0-19 or 0,3,5-7 (default: 0-19)"
    )
    parser.add_argument(
        "--workers",
        type=int,
        default=None,
        help="worker processes, or a local Ray's CPUs (default: the cores)",
    )
    parser.add_argument(
        "--ray",
        nargs="?",
        const="",
        default=None,
        metavar="ADDRESS",
        help="run the builds as Ray tasks: on a local Ray instance, or on the cluster at ADDRESS "
        "(ray://HOST:PORT, HOST:PORT or auto; anything else is read as a scenario); needs pip install '.[ray]'",
    )
    parser.add_argument(
        "--max-attempts", type=int, default=None, metavar="K", help="each build's attempt budget"
    )
    parser.add_argument(
        "--timeout",
        type=float,
        default=1800.0,
        metavar="S",
        help="per-build time limit in seconds (default 1800)",
    )
    parser.add_argument(
        "--blind",
        action="store_true",
        help="unknown attachments as in the paper: do not look at the parts for their magnets, find them by "
        "trying places (default: look from around the table first)",
    )
    parser.add_argument("--record", action="store_true", help="write a rerun recording of every build")
    _args.add_predict_flags(
        parser,
        order_help="build with the prediction (see `toolmacgyver build --predict`); rows say known+predict",
        log_help="predict and log, build in the ranking's order (`build --predict-log`); rows say "
        "known+predict-log",
    )
    parser.add_argument(
        "--out", type=Path, default=None, help="sweep folder (default: logs/sweep-<time>); reuse it to resume"
    )
    parser.add_argument("--json", action="store_true", help="print the summary as JSON instead of a table")
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from ..errors import InputError
    from ..scenario import load_scenario
    from ..sweep import ATTACHMENTS, expand, format_table, parse_choices, parse_seeds, run_sweep
    from ..sweep.cases import scenario_key
    from ..sweep.sweep import check_timeout, prepare_out

    if args.workers is not None and args.workers < 1:
        raise InputError(f"--workers must be at least 1, got {args.workers}")
    if args.max_attempts is not None and args.max_attempts < 1:
        raise InputError(f"--max-attempts must be at least 1, got {args.max_attempts}")
    check_timeout(args.timeout)
    if args.ray and not _looks_like_address(args.ray):  # `--ray hammer spoon`: hammer is a scenario
        args.scenarios, args.ray = [args.ray, *args.scenarios], ""
    if not args.scenarios:
        raise InputError("name at least one scenario: " + _args.scenario_choices())
    for scenario in args.scenarios:
        load_scenario(scenario)  # a bad spec is one error now, not one per build
    from ..doctor import require_rendering

    # Else every build would fail the same way, one error line each. Before robosuite is imported (by the
    # controllers), which sets MUJOCO_GL=egl over the user's choice (other than osmesa and glx).
    require_rendering()
    from .._progress import progress_bar, say
    from ..control.controller import available_robots

    cases = expand(
        list(dict.fromkeys(scenario_key(s) for s in args.scenarios)),
        parse_choices(args.robots, "--robots", available_robots()),
        parse_choices(args.attachments, "--attachments", ATTACHMENTS),
        parse_seeds(args.seeds),
        max_attempts=args.max_attempts,
        record=args.record,
        predict=args.predict,
        blind=args.blind,
    )
    if args.ray is not None:
        from ..sweep.ray_backend import import_ray

        import_ray()  # say how to install it before anything runs
    out = prepare_out(args.out or Path("logs") / f"sweep-{datetime.now().strftime('%Y%m%d-%H%M%S')}")
    backend = (
        "Ray" + (f" at {args.ray}" if args.ray else " (local)") if args.ray is not None else "local pool"
    )
    say(f"sweep: {len(cases)} builds on {backend}, results in {out}/runs.jsonl", file=sys.stderr)
    bar = progress_bar(len(cases), "sweep", unit="build")

    def progress(p) -> None:
        r = p.record
        if r["status"] == "done":
            outcome = (
                f"{'works' if r['success'] else 'no tool'} after {r['n_attempts']} attempt(s)"
                + {True: ", paper's outcome", False: ", not the paper's outcome", None: ""}[
                    r["paper_outcome"]
                ]
            )
        else:
            outcome = f"ERROR {r['error']}"
        eta = "" if p.eta_seconds is None else f", ETA {_clock(p.eta_seconds)}"
        wall = f" [{r['wall_seconds']:.0f} s]" if r.get("wall_seconds") else ""
        say(
            f"[{p.done}/{p.total}] {r['key']}: {outcome}{wall}  ({p.rate_per_minute:.1f} builds/min{eta})",
            file=sys.stderr,
        )
        bar.update(p.done - bar.n)  # done counts the builds found in runs.jsonl too

    # `kill` or a dropped terminal stops the sweep as Ctrl-C does (toolmacgyver.cli), ending its workers
    try:
        result = run_sweep(
            cases,
            out,
            workers=args.workers,
            ray=args.ray is not None,
            ray_address=args.ray or None,
            timeout=args.timeout,
            on_progress=progress,
        )
    finally:
        bar.close()
    if result.skipped:
        print(f"sweep: {result.skipped} build(s) already in {result.runs_path}, skipped", file=sys.stderr)
    if args.json:
        print(json.dumps({"rows": result.rows, "runs": str(result.runs_path)}, indent=2))
    else:
        print(format_table(result.rows))
        print(f"runs: {result.runs_path}\nsummary: {result.summary_path}")
    errors = sum(r["status"] != "done" for r in result.records)
    return 1 if errors else 0


def _looks_like_address(text: str) -> bool:
    """A Ray address: ``auto``, ``HOST:PORT`` or ``ray://HOST:PORT`` (anything else after ``--ray`` is taken
    for the first scenario)."""
    return text == "auto" or text.startswith("ray://") or re.fullmatch(r"[\w.-]+:\d+", text) is not None


def _clock(seconds: float) -> str:
    seconds = round(seconds)
    return f"{seconds // 3600}:{seconds % 3600 // 60:02d}:{seconds % 60:02d}"
