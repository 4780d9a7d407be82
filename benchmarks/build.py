"""End-to-end builds: wall time per phase, and the outcome beside the paper's (section VI).

Each run is a full ``toolmacgyver build`` without a recording: perceive (render, segment, fit), rank, then
build and test constructions in rank order until one works. Printed per run: the wall time of each phase
(setup, perceive, rank, build-and-test; and reset / build / test summed over the attempts), the attempts in
order with their outcome, and the paper's result for the same scenario where its text gives one.

    python benchmarks/build.py [--quick] [--repeats N] [--scenarios hammer,spoon,spatula]
                               [--robots Panda,Sawyer] [--attachments known,unknown]

``--quick``: the hammer with the Panda and known attachments, once. The issue's target: a full
known-attachment hammer run in under 3 minutes of wall time.
"""

from __future__ import annotations

import argparse
import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import statistics
import tempfile
import time
from pathlib import Path

import toolmacgyver  # noqa: F401  (sets MUJOCO_GL before MuJoCo is imported)
from toolmacgyver.build import BuildOptions, run_build

#: What the paper's text (section VI) says of each build: the constructions tried in order, the one that
#: worked, and the number of physical attempts where it is stated. Its Table I (an image) is not in the
#: text we have, so only these are compared.
PAPER = {
    ("hammer", "known"): "B+C broke on impact, then B+D worked: 2 attempts",
    ("spoon", "known"): "the 1st construction (D+B) worked: 1 attempt",
    ("spatula", "known"): "B+D refused (like poles), then C+D worked: 2 attempts",
    ("spoon", "unknown"): "D+B, the 4th part combination, worked after 14 attempts",
    ("hammer", "unknown"): "a working tool within the first 4 configurations (of 12)",
    ("spatula", "unknown"): "a working tool within the first 4 configurations (of 26)",
}
TARGET_SECONDS = 180.0
"""Issue 7: a known-attachment hammer run in under 3 minutes here."""


def one_run(scenario: str, robot: str, attachments: str, seed: int) -> dict:
    with tempfile.TemporaryDirectory() as out:
        start = time.perf_counter()
        report = run_build(
            scenario, BuildOptions(robot=robot, attachments=attachments, seed=seed, out_dir=Path(out))
        )
        wall = time.perf_counter() - start
    phases = dict(report.seconds)
    for key in ("reset", "build", "test"):
        phases[f"attempts:{key}"] = sum(a.seconds.get(key, 0.0) for a in report.attempts)
    return {
        "wall": wall,
        "phases": phases,
        "attempts": [
            f"{'+'.join(a.construction)}{'' if a.plan == 0 else f' (place {a.plan + 1})'}: "
            f"{'SUCCESS' if a.success else a.reason}"
            for a in report.attempts
        ],
        "planned_out": [f"{'+'.join(p.construction)}: {p.reason}" for p in report.planning],
        "success": report.success,
        "constructions": report.constructions_tried,
        "configurations": int(report.ranking.n_configurations),
    }


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--quick", action="store_true", help="the Panda hammer with known attachments, once")
    parser.add_argument("--repeats", type=int, default=1, help="runs per case (their median wall time)")
    parser.add_argument("--scenarios", default="hammer,spoon,spatula")
    parser.add_argument("--robots", default="Panda,Sawyer")
    parser.add_argument("--attachments", default="known")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    if args.quick:
        cases = [("hammer", "Panda", "known")]
        repeats = 1
    else:
        cases = [
            (s, r, a)
            for a in args.attachments.split(",")
            for s in args.scenarios.split(",")
            for r in args.robots.split(",")
        ]
        repeats = max(1, args.repeats)
    print(f"end-to-end builds, seed {args.seed}, {repeats} run(s) per case, OPENBLAS_NUM_THREADS=1\n")
    for scenario, robot, attachments in cases:
        runs = [one_run(scenario, robot, attachments, args.seed) for _ in range(repeats)]
        run = runs[0]
        wall = statistics.median(r["wall"] for r in runs)
        verdict = ""
        if (scenario, attachments) == ("hammer", "known"):
            verdict = f"  (target < {TARGET_SECONDS:.0f} s: {'ok' if wall < TARGET_SECONDS else 'SLOW'})"
        print(f"== {scenario}, {robot}, {attachments} attachments: {wall:.1f} s wall (median){verdict}")
        print("   phases [s]: " + ", ".join(f"{k} {v:.1f}" for k, v in run["phases"].items()))
        for i, line in enumerate(run["attempts"], 1):
            print(f"   attempt {i}: {line}")
        for line in run["planned_out"]:
            print(f"   planned out (no attempt): {line}")
        outcome = "worked" if run["success"] else "no working tool"
        print(
            f"   ours: {outcome} after {len(run['attempts'])} attempt(s), {run['constructions']} "
            f"construction(s) of {run['configurations']} configurations"
        )
        print(f"   paper: {PAPER.get((scenario, attachments), 'not stated in the text')}\n")


if __name__ == "__main__":
    main()
