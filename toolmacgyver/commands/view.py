"""``toolmacgyver view PATH.rrd``: open a recording in the rerun viewer, or summarise it where none can open."""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
from pathlib import Path


def register(subparsers) -> None:
    parser = subparsers.add_parser(
        "view",
        help="open a recording (.rrd) in the rerun viewer, or summarise it",
        description="Open a recording written by `toolmacgyver build` (or --record) in the rerun viewer that "
        "ships with rerun-sdk. Where no viewer can open (no display), print what the recording holds and how "
        "to open it elsewhere.",
    )
    parser.add_argument("path", type=Path, metavar="PATH.rrd", help="the recording")
    parser.add_argument(
        "--summary", action="store_true", help="print what the recording holds instead of opening the viewer"
    )
    parser.add_argument("--json", action="store_true", help="with --summary: one JSON object")
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from ..viz import (
        open_instructions,
        read_recording,
        summary_lines,
        viewer_executable,
        viewer_unavailable_reason,
    )

    contents = read_recording(args.path)  # also checks that the file is a recording
    reason = None if args.summary else viewer_unavailable_reason()
    if not args.summary and reason is None:
        return subprocess.call([str(viewer_executable()), str(args.path)])
    if args.json:
        print(
            json.dumps(
                {
                    "path": str(args.path),
                    "entities": sorted(contents.entities),
                    "parts": contents.children("world/parts"),
                    "attempts": [
                        t for t in contents.texts.get("/log/attempts", []) if "SUCCESS" in t or "FAILED" in t
                    ],
                    "blueprints": contents.blueprints,
                }
            )
        )
        return 0
    if reason is not None:
        print(f"toolmacgyver view: cannot open the viewer here: {reason}", file=sys.stderr)
        print(open_instructions(args.path), file=sys.stderr)
    print("\n".join(summary_lines(contents)))
    return 0
