"""``toolmacgyver demo``: the main job, run headless, with its outputs under ``logs/demo/``."""

from __future__ import annotations

import argparse
from pathlib import Path


def register(subparsers) -> None:
    parser = subparsers.add_parser(
        "demo",
        help="run the main job headless and say where its outputs are",
        description="The most complete real pipeline the project has today; "
        "see the README, 'What you will see'.",
    )
    parser.add_argument("--out", type=Path, default=Path("logs/demo"), help="output folder")
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from ..doctor import run_checks

    args.out.mkdir(parents=True, exist_ok=True)
    frame = args.out / "scene.png"
    failed = 0
    for check in run_checks(frame_path=frame):
        print(f"{'ok  ' if check.ok else 'FAIL'} {check.name:<26} {check.detail}", flush=True)
        failed += not check.ok
    if failed:
        print("the environment is not ready: run `toolmacgyver doctor` for the fixes")
        return 1
    print(f"outputs: {frame}")
    return 0
