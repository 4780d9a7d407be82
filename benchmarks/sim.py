"""Speed of the tool-construction environments: ms per env.step (no rendering), per RGB-D capture, per reset.

Targets (issue 6): env.step <= 10 ms (Panda, 20 Hz control = 25 physics substeps), RGB-D capture <= 50 ms at
640x480. robosuite's own Lift task is measured in the same run as the baseline for env.step.

    OPENBLAS_NUM_THREADS=1 python benchmarks/sim.py [--quick] [--robot Panda]
"""

from __future__ import annotations

import argparse
import os
import statistics
import time

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("MUJOCO_GL", "egl")

import numpy as np

import toolmacgyver  # noqa: F401


def _median_ms(function, repeats: int) -> tuple[float, float]:
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        function()
        times.append(1000 * (time.perf_counter() - start))
    return statistics.median(times), float(np.percentile(times, 90))


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--quick", action="store_true", help="fewer repeats")
    parser.add_argument("--robot", default="Panda")
    args = parser.parse_args()
    import robosuite

    steps = 40 if args.quick else 200
    captures = 5 if args.quick else 20
    resets = 5 if args.quick else 20
    rows = []
    baseline = robosuite.make(
        "Lift",
        robots=args.robot,
        has_renderer=False,
        has_offscreen_renderer=False,
        use_camera_obs=False,
        hard_reset=False,
    )
    baseline.reset()
    zero = np.zeros(baseline.action_dim)
    lift_step = _median_ms(lambda: baseline.step(zero), steps)
    baseline.close()
    for name in ("ToolConstructionHammer", "ToolConstructionSpoon", "ToolConstructionSpatula"):
        env = robosuite.make(name, robots=args.robot, seed=0)
        env.reset()
        zero = np.zeros(env.action_dim)
        step = _median_ms(lambda env=env, zero=zero: env.step(zero), steps)
        env.capture_rgbd()  # the first capture creates the OpenGL context
        capture = _median_ms(lambda env=env: env.capture_rgbd(), captures)
        capture_small = _median_ms(lambda env=env: env.capture_rgbd(width=320, height=240), captures)
        reset = _median_ms(lambda env=env: env.reset(), resets)
        rows.append((name, step, capture, capture_small, reset))
        env.close()
    print(f"robot {args.robot}, control 20 Hz (25 substeps of 2 ms), medians (p90) over repeats")
    print(f"{'environment':<26} {'step ms':>14} {'rgbd 640x480':>14} {'rgbd 320x240':>14} {'reset ms':>12}")
    print(f"{'Lift (robosuite baseline)':<26} {lift_step[0]:>7.1f} ({lift_step[1]:>4.1f})")
    for name, step, capture, small, reset in rows:
        print(
            f"{name:<26} {step[0]:>7.1f} ({step[1]:>4.1f}) {capture[0]:>7.1f} ({capture[1]:>4.0f})"
            f" {small[0]:>7.1f} ({small[1]:>4.0f}) {reset[0]:>6.1f} ({reset[1]:>3.0f})"
        )
    print("step ratio to Lift: " + ", ".join(f"{r[0][16:]} {r[1][0] / lift_step[0]:.2f}x" for r in rows))


if __name__ == "__main__":
    main()
