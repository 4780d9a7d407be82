"""``toolmacgyver doctor``: is this environment able to run toolmacgyver? What to fix if not."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path


def register(subparsers) -> None:
    parser = subparsers.add_parser(
        "doctor",
        help="check versions, offscreen rendering and robosuite scenes (Panda, Sawyer)",
        description="Check the installed versions against the pins, offscreen rendering, and a robosuite "
        "scene with Panda and with Sawyer that loads and steps; write one rendered frame. "
        "Exit status 1 on a problem.",
    )
    parser.add_argument("--out", type=Path, default=Path("logs/doctor.png"), help="rendered frame (PNG)")
    parser.add_argument("--robots", nargs="+", default=["Panda", "Sawyer"], help="robots to load")
    parser.add_argument("--json", action="store_true", help="print the checks as one JSON object")
    parser.set_defaults(func=run, reports_environment=True)  # an unknown MUJOCO_GL is one of its checks


def run(args: argparse.Namespace) -> int:
    from ..doctor import run_checks

    checks = []
    for check in run_checks(robots=tuple(args.robots), frame_path=args.out):
        checks.append(check)
        if not args.json:
            mark = "ok  " if check.ok else "FAIL"
            print(f"{mark} {check.name:<26} {check.detail}  ({check.seconds:.1f} s)", flush=True)
            if not check.ok:
                print(f"     fix: {check.fix}", flush=True)
    failed = [c for c in checks if not c.ok]
    frame_written = args.out.exists() and not any(c.name.startswith("robosuite") for c in failed)
    if args.json:
        print(
            json.dumps(
                {
                    "ok": not failed,
                    "checks": [
                        {
                            "name": c.name,
                            "status": c.status,
                            "detail": c.detail,
                            "fix": c.fix,
                            "seconds": round(c.seconds, 3),
                        }
                        for c in checks
                    ],
                    "frame": str(args.out) if frame_written else None,
                },
                indent=2,
            )
        )
    else:
        if frame_written:
            print(f"frame: {args.out}")
        print("all checks passed" if not failed else f"{len(failed)} check(s) failed", file=sys.stderr)
    return 1 if failed else 0
