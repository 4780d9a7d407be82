"""What recording costs: logging overhead against the same work unrecorded, and the size of the .rrd.

Two measurements, each against a baseline in the same run:

* ``steps``: the arm moves back and forth between two poses (the MINK_ARM_IK controller, as in a build) for
  ``--steps`` environment steps, with no recorder and with a :class:`toolmacgyver.viz.Recorder` following the
  environment (scene poses and magnet loads at ``--pose-rate`` Hz of sim time, events); plus the one-off
  cost of logging the perception and the ranking against computing them.
* ``build`` (skipped by ``--quick``): ``run_build`` of the scenario (``--robot``, ``--seed``) with at most
  ``--max-attempts`` attempts (default the scenario's, 8 for the hammer; a build stops at its first
  success), without and with the recorder (contact sheet on and off), alternating which goes first: wall
  time and overhead by difference; the same in process CPU time (every thread: rerun's encoder, the
  software renderer's) and in wall time less the main thread's wait for a CPU (Linux), both far less noisy
  than wall time on a shared machine, where the build can spend more time waiting for a core than running;
  the recorder's own clock against the rest of the recorded build; and the recording's size.

    python benchmarks/recording.py --quick
    python benchmarks/recording.py --max-attempts 1 --repeats 1
    python benchmarks/recording.py --robot Sawyer   # more attempts per build (the Sawyer fails more often)
"""

import argparse
import os
import statistics
import tempfile
import threading
import time
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np

import toolmacgyver  # noqa: F401  (headless rendering, the environments)
from toolmacgyver.viz.recorder import POSE_RATE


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


def bench_steps(scenario: str, steps: int, pose_rate: float, repeats: int, folder: Path) -> dict:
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

        def run_bare() -> int:
            env.reset()
            clock = time.perf_counter()
            moved = _motion(env, arm, steps)
            bare.append(time.perf_counter() - clock)
            return moved

        def run_recorded(r: int) -> None:
            env.reset()
            recorder = Recorder(folder / f"steps{r}.rrd", contact_sheet=False, pose_rate=pose_rate)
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

        for r in range(repeats):  # alternating which goes first
            if r % 2 == 0:
                taken = run_bare()
                run_recorded(r)
            else:
                run_recorded(r)
                taken = run_bare()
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


#: What bench_build times: wall, process CPU (all threads) and wall less the main thread's wait for a CPU.
KEYS = ("wall", "cpu", "running")


def _waiting_for_cpu() -> float | None:
    """Seconds this thread has spent runnable but waiting for a CPU (Linux schedstat), None elsewhere."""
    try:
        with open(f"/proc/self/task/{threading.get_native_id()}/schedstat") as stat:
            return int(stat.read().split()[1]) / 1e9
    except (OSError, IndexError, ValueError):
        return None


def _clocks() -> tuple[float, float, float | None]:
    return time.perf_counter(), time.process_time(), _waiting_for_cpu()


def _elapsed(start: tuple[float, float, float | None]) -> dict[str, float | None]:
    """Wall and process CPU time since ``start``, and wall time less the main thread's wait for a CPU."""
    wall, cpu, waited = _clocks()
    running = None if waited is None or start[2] is None else wall - start[0] - (waited - start[2])
    return {"wall": wall - start[0], "cpu": cpu - start[1], "running": running}


def bench_build(
    scenario: str,
    max_attempts: int | None,
    repeats: int,
    folder: Path,
    contact_sheet: bool,
    *,
    robot: str = "Panda",
    seed: int = 0,
) -> dict:
    """Recorded and unrecorded builds, alternating which goes first, after one unrecorded warm-up build."""
    from toolmacgyver.build import BuildOptions, run_build
    from toolmacgyver.viz import Recorder

    run_build(scenario, BuildOptions(robot=robot, seed=seed, max_attempts=1, out_dir=folder / "warmup"))
    runs: dict[bool, list[dict]] = {False: [], True: []}
    sizes, busy, shares, attempts = [], [], [], 0
    for r in range(repeats):
        for record in (r % 2 == 0, r % 2 == 1):
            options = BuildOptions(
                robot=robot,
                seed=seed,
                max_attempts=max_attempts,
                out_dir=folder / f"{'rec' if record else 'bare'}{r}",
            )
            start = _clocks()
            if not record:
                run_build(scenario, options)
                runs[False].append(_elapsed(start))
                continue
            with Recorder(options.out_dir / "recording.rrd", contact_sheet=contact_sheet) as recorder:
                report = run_build(scenario, options, **recorder.callbacks())
                recorder.log_report(report)
            runs[True].append(_elapsed(start))
            outputs = recorder.outputs
            sizes.append(outputs.size_bytes)
            busy.append(outputs.logging_seconds)
            shares.append(outputs.logging_seconds / (runs[True][-1]["wall"] - outputs.logging_seconds))
            attempts = len(report.attempts)

    def median(record: bool, key: str) -> float | None:
        values = [run[key] for run in runs[record]]
        return None if None in values else statistics.median(values)

    return {
        "attempts": attempts,
        **{
            f"{'recorded' if rec else 'bare'}_{key}": median(rec, key)
            for rec in (False, True)
            for key in KEYS
        },
        "overheads": [b["wall"] / a["wall"] - 1 for a, b in zip(runs[False], runs[True], strict=True)],
        "recorder_busy_s": statistics.median(busy),
        "busy_share": statistics.median(shares),
        "size_mb": statistics.median(sizes) / 1e6,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="the step benchmark only, 150 steps, one repeat")
    parser.add_argument("--scenario", default="hammer")
    parser.add_argument("--robot", choices=("Panda", "Sawyer"), default="Panda", help="robot of the builds")
    parser.add_argument("--seed", type=int, default=0, help="seed of the builds")
    parser.add_argument("--steps", type=int, default=600, help="environment steps of the step benchmark")
    parser.add_argument(
        "--pose-rate", type=float, default=POSE_RATE, help="recorder: poses per second of sim time [Hz]"
    )
    parser.add_argument(
        "--max-attempts",
        type=int,
        default=None,
        help="attempts of the build benchmark (default: the scenario's, a full build)",
    )
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    if args.quick:
        args.steps, args.repeats = 150, 1

    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        s = bench_steps(args.scenario, args.steps, args.pose_rate, args.repeats, folder)
        print(f"recording overhead, {args.scenario}, medians of {args.repeats} (OPENBLAS_NUM_THREADS=1)")
        print(
            f"{'measurement':<44} {'baseline [s]':>12} {'recorded [s]':>13} {'overhead':>9} {'size [MB]':>10}"
        )
        overhead = s["recorded_s"] / s["bare_s"] - 1
        label = f"{s['steps']} arm steps, poses at {args.pose_rate:g} Hz"
        print(f"{label:<44} {s['bare_s']:12.2f} {s['recorded_s']:13.2f} {overhead:9.1%} {s['size_mb']:10.1f}")
        print(f"{'  recorder own time / rest of those steps':<44} {'':>12} {'':>13} {s['own_share']:9.1%}")
        share = s["log_perception_ranking_s"] / s["perceive_rank_s"]
        print(
            f"{'log perception + ranking vs computing them':<44} {s['perceive_rank_s']:12.2f} "
            f"{s['perceive_rank_s'] + s['log_perception_ranking_s']:13.2f} {share:9.1%} {'':>10}"
        )
        if not args.quick:
            labels = {
                "wall": "wall time",
                "cpu": "  process CPU time (all threads)",
                "running": "  wall time less waiting for a CPU",
            }
            for sheet in (True, False):
                b = bench_build(
                    args.scenario,
                    args.max_attempts,
                    args.repeats,
                    folder / f"sheet{sheet}",
                    sheet,
                    robot=args.robot,
                    seed=args.seed,
                )
                print(
                    f"run_build, {args.robot}, seed {args.seed}, {b['attempts']} attempt(s), "
                    f"contact sheet {'on' if sheet else 'off'}"
                )
                for key in KEYS:
                    bare, recorded = b[f"bare_{key}"], b[f"recorded_{key}"]
                    if bare is None:
                        continue
                    size = f"{b['size_mb']:10.1f}" if key == "wall" else ""
                    row = f"{bare:12.2f} {recorded:13.2f} {recorded / bare - 1:9.1%} {size}"
                    print(f"{labels[key]:<44} {row}")
                own = f"{'':>12} {b['recorder_busy_s']:13.2f} {b['busy_share']:9.1%}"
                print(f"{'  recorder own time / rest of that build':<44} {own}")
                pairs = ", ".join(f"{o:.1%}" for o in b["overheads"])
                print(f"{'  wall overhead of each pair':<44} {pairs}")


if __name__ == "__main__":
    main()
