"""What recording costs: logging overhead against the same work unrecorded, and the size of the .rrd.

Two measurements, each against a baseline in the same run:

* ``steps``: the arm moves back and forth between two poses (the MINK_ARM_IK controller, as in a build) for
  ``--steps`` environment steps, with no recorder and with a :class:`toolmacgyver.viz.Recorder` following the
  environment (scene poses every ``--step-every`` steps, magnet loads, events); plus the one-off cost of
  logging the perception and the ranking against computing them.
* ``build`` (skipped by ``--quick``): ``run_build`` of the scenario with ``--max-attempts`` attempts, without
  and with the recorder (contact sheet on and off): wall time, overhead by difference, the recorder's own
  clock against the rest of the recorded build (less noisy on a shared machine), and the recording's size.

    python benchmarks/recording.py --quick
    python benchmarks/recording.py --max-attempts 1 --repeats 1
"""

import argparse
import os
import statistics
import tempfile
import time
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np

import toolmacgyver  # noqa: F401  (headless rendering, the environments)


def _motion(env, arm, steps: int) -> int:
    """Move the grip site between two poses 10 cm apart until ``steps`` environment steps have run."""
    from toolmacgyver.build import PARK_OFFSET
    from toolmacgyver.control import Pose, move_to

    start = env.table_offset + np.asarray(PARK_OFFSET)
    quat = arm.site_pose.quat_wxyz
    taken, k = 0, 0
    while taken < steps:
        target = start + (np.array([0.1, 0.1, -0.1]) if k % 2 == 0 else 0.0)
        result = move_to(env, Pose(target, quat), arm=arm, settle_steps=0)
        taken += max(result.steps, 1)
        k += 1
    return taken


def bench_steps(scenario: str, steps: int, step_every: int, repeats: int, folder: Path) -> dict:
    from toolmacgyver import planner
    from toolmacgyver.build import known_attachments, reference_components
    from toolmacgyver.control import Arm, make_env
    from toolmacgyver.sim.perception import perceive
    from toolmacgyver.viz import Recorder

    env = make_env("ToolConstructionEnv", "Panda", scenario=scenario, seed=0)
    try:
        env.reset()
        arm = Arm(env)
        _motion(env, arm, 40)  # warm up (IK, numba) before timing anything
        bare, recorded, sizes, taken = [], [], [], 0
        perceive_s, rank_s, log_s, own = [], [], [], []
        for r in range(repeats):
            env.reset()
            clock = time.perf_counter()
            taken = _motion(env, arm, steps)
            bare.append(time.perf_counter() - clock)

            env.reset()
            path = folder / f"steps{r}.rrd"
            recorder = Recorder(path, contact_sheet=False, step_every=step_every)
            clock = time.perf_counter()
            seen = perceive(env, rng=np.random.default_rng(0))
            rng = np.random.default_rng(0)
            ranking = planner.rank(
                reference_components(env.scenario, rng=rng),
                seen.clouds,
                attachments=known_attachments(env),
                rng=0,
            )
            computed = time.perf_counter()
            recorder.on_perception(env, seen)
            recorder.on_ranking(ranking)
            logged = time.perf_counter()
            perceive_s.append(computed - clock)
            log_s.append(logged - computed)
            rank_s.append(ranking.timings["total"])
            clock = time.perf_counter()
            _motion(env, arm, steps)
            outputs = recorder.close()
            recorded.append(time.perf_counter() - clock)
            sizes.append(outputs.size_bytes)
            own.append(
                (outputs.logging_seconds - log_s[-1]) / (recorded[-1] - outputs.logging_seconds + log_s[-1])
            )
        return {
            "steps": taken,
            "bare_s": statistics.median(bare),
            "recorded_s": statistics.median(recorded),
            "perceive_rank_s": statistics.median(perceive_s),
            "log_perception_ranking_s": statistics.median(log_s),
            "size_mb": statistics.median(sizes) / 1e6,
            "own_share": statistics.median(own),
        }
    finally:
        env.close()


def bench_build(scenario: str, max_attempts: int, repeats: int, folder: Path, contact_sheet: bool) -> dict:
    """Recorded and unrecorded builds, alternating which goes first, after one unrecorded warm-up build."""
    from toolmacgyver.build import BuildOptions, run_build
    from toolmacgyver.viz import Recorder

    run_build(scenario, BuildOptions(max_attempts=1, out_dir=folder / "warmup"))
    bare, recorded, sizes, busy, shares, attempts = [], [], [], [], [], 0
    for r in range(repeats):
        for record in (r % 2 == 0, r % 2 == 1):
            options = BuildOptions(
                max_attempts=max_attempts, out_dir=folder / f"{'rec' if record else 'bare'}{r}"
            )
            clock = time.perf_counter()
            if not record:
                run_build(scenario, options)
                bare.append(time.perf_counter() - clock)
                continue
            with Recorder(options.out_dir / "recording.rrd", contact_sheet=contact_sheet) as recorder:
                report = run_build(scenario, options, **recorder.callbacks())
                recorder.log_report(report)
            recorded.append(time.perf_counter() - clock)
            outputs = recorder.outputs
            sizes.append(outputs.size_bytes)
            busy.append(outputs.logging_seconds)
            shares.append(outputs.logging_seconds / (recorded[-1] - outputs.logging_seconds))
            attempts = len(report.attempts)
    return {
        "attempts": attempts,
        "bare_s": statistics.median(bare),
        "recorded_s": statistics.median(recorded),
        "recorder_busy_s": statistics.median(busy),
        "busy_share": statistics.median(shares),
        "size_mb": statistics.median(sizes) / 1e6,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="the step benchmark only, 150 steps, one repeat")
    parser.add_argument("--scenario", default="hammer")
    parser.add_argument("--steps", type=int, default=600, help="environment steps of the step benchmark")
    parser.add_argument("--step-every", type=int, default=3, help="recorder: scene poses every N steps")
    parser.add_argument("--max-attempts", type=int, default=1, help="attempts of the build benchmark")
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    if args.quick:
        args.steps, args.repeats = 150, 1

    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        s = bench_steps(args.scenario, args.steps, args.step_every, args.repeats, folder)
        print(f"recording overhead, {args.scenario}, medians of {args.repeats} (OPENBLAS_NUM_THREADS=1)")
        print(
            f"{'measurement':<44} {'baseline [s]':>12} {'recorded [s]':>13} {'overhead':>9} {'size [MB]':>10}"
        )
        overhead = s["recorded_s"] / s["bare_s"] - 1
        label = f"{s['steps']} arm steps, poses every {args.step_every}"
        print(f"{label:<44} {s['bare_s']:12.2f} {s['recorded_s']:13.2f} {overhead:9.1%} {s['size_mb']:10.1f}")
        print(f"{'  recorder own time / rest of those steps':<44} {'':>12} {'':>13} {s['own_share']:9.1%}")
        share = s["log_perception_ranking_s"] / s["perceive_rank_s"]
        print(
            f"{'log perception + ranking vs computing them':<44} {s['perceive_rank_s']:12.2f} "
            f"{s['perceive_rank_s'] + s['log_perception_ranking_s']:13.2f} {share:9.1%} {'':>10}"
        )
        if not args.quick:
            for sheet in (True, False):
                b = bench_build(
                    args.scenario, args.max_attempts, args.repeats, folder / f"sheet{sheet}", sheet
                )
                overhead = b["recorded_s"] / b["bare_s"] - 1
                label = f"run_build, {b['attempts']} attempt(s), contact sheet {'on' if sheet else 'off'}"
                row = f"{b['bare_s']:12.2f} {b['recorded_s']:13.2f} {overhead:9.1%} {b['size_mb']:10.1f}"
                print(f"{label:<44} {row}")
                own = f"{'':>12} {b['recorder_busy_s']:13.2f} {b['busy_share']:9.1%}"
                print(f"{'  recorder own time / rest of that build':<44} {own}")


if __name__ == "__main__":
    main()
