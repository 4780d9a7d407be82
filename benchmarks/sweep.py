"""Sweep speed-up: the same builds on 1 and 2 local worker processes and on a local Ray instance.

Each configuration runs the same N builds (by default the hammer, Panda, known attachments, seeds 0, 1, 3
and 4: full builds, no recordings, each the paper's two-attempt build, so of about equal work and the ratio
measures the parallel speed-up rather than the luck of the schedule; ``--seeds 0-3`` includes seed 2, whose
8 attempts take as long as the other three builds together) into a fresh folder; the wall time of the whole
sweep is timed, including starting the workers (or Ray). Printed: each build's own time, the wall time per
configuration (median over the repeats) and the speed-up against 1 worker in the same run, beside the best
a 2-worker pool could do with those builds in that order (each taken by the first free worker, no overhead).

    OPENBLAS_NUM_THREADS=1 python benchmarks/sweep.py [--quick] [--repeats R] [--seeds 0,1,3,4]
                                                      [--scenario hammer] [--robot Panda] [--no-ray]

``--quick``: one repeat of builds cut to one attempt each. The issue's target: 2 workers at least 1.7x
faster than 1 on 4 builds.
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
from toolmacgyver.sweep import SweepCase, outcome_signature, parse_seeds, run_sweep


def timed_sweep(cases, workers: int, ray: bool) -> tuple[float, list[dict]]:
    with tempfile.TemporaryDirectory() as out:
        start = time.perf_counter()
        result = run_sweep(cases, Path(out), workers=workers, ray=ray)
        wall = time.perf_counter() - start
    failed = [r for r in result.records if r["status"] != "done"]
    if failed:
        raise SystemExit(f"a build failed to run: {failed[0]['key']}: {failed[0]['error']}")
    return wall, result.records


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--quick", action="store_true", help="one repeat, one attempt per build")
    parser.add_argument("--repeats", type=int, default=2)
    parser.add_argument("--seeds", default="0,1,3,4")
    parser.add_argument("--scenario", default="hammer")
    parser.add_argument("--robot", default="Panda")
    parser.add_argument("--no-ray", action="store_true", help="skip the Ray configuration")
    args = parser.parse_args()
    repeats = 1 if args.quick else max(1, args.repeats)
    cases = [
        SweepCase(
            scenario=args.scenario,
            robot=args.robot,
            attachments="known",
            seed=seed,
            max_attempts=1 if args.quick else None,
        )
        for seed in parse_seeds(args.seeds)
    ]
    configs = [("1 worker", 1, False), ("2 workers", 2, False)]
    if not args.no_ray:
        configs.append(("Ray, local, 2 CPUs", 2, True))
    print(
        f"{len(cases)} builds ({args.scenario}, {args.robot}, known, seeds {args.seeds}"
        f"{', 1 attempt each' if args.quick else ''}), {repeats} repeat(s), {os.cpu_count()} cores, "
        "OPENBLAS_NUM_THREADS=1\n"
    )
    walls: dict[str, list[float]] = {name: [] for name, _, _ in configs}
    reference = None
    build_seconds: list[float] = []
    for _ in range(repeats):
        for name, workers, ray in configs:
            wall, records = timed_sweep(cases, workers, ray)
            walls[name].append(wall)
            signature = [outcome_signature(r) for r in records]
            if reference is None:
                reference, build_seconds = signature, [r["wall_seconds"] for r in records]
            elif signature != reference:
                print(f"  note: {name} gave other outcomes than the first configuration")
    print("builds [s]: " + ", ".join(f"{s:.1f}" for s in build_seconds) + " (1 worker, first repeat)")
    # the best a 2-worker pool can do with these builds taken in order (each to the first free worker)
    free = [0.0, 0.0]
    for seconds in build_seconds:
        free[free.index(min(free))] += seconds
    ideal = sum(build_seconds) / max(free)
    base = statistics.median(walls["1 worker"])
    print("| configuration | wall s (median) | speed-up vs 1 worker |\n|---|---|---|")
    for name, _, _ in configs:
        wall = statistics.median(walls[name])
        print(f"| {name} | {wall:.1f} | {base / wall:.2f}x |")
    print(
        f"\nbest possible with 2 workers for these builds in this order: {ideal:.2f}x; target: 2 workers >= 1.7x"
    )


if __name__ == "__main__":
    main()
