"""Seen magnets: how well does the robot find the magnets by looking at the parts?

For each scenario, robot and seed the scene is put in that seed's initial placement, the arm parks, the
overhead camera looks and the parts are segmented (as ``toolmacgyver build`` does), then the robot looks at
each part from around the table for its magnets (:func:`toolmacgyver.build.scene.look_for_magnets`). Each
seen magnet is matched to the nearest true magnet site of its part; printed per scenario and robot: the true
magnets found, the seen ones that match none (false), the largest distance from the site [mm] and the largest
angle between the axes [deg], raw and as the build uses it (snapped to the part's face,
:func:`toolmacgyver.build.places.seen_magnets`), and the median seconds of the look.

    OPENBLAS_NUM_THREADS=1 python benchmarks/seen_magnets.py [--quick] [--seeds 0-9]
                                                            [--scenarios hammer,spoon,spatula]
                                                            [--robots Panda,Sawyer]

``--quick``: seeds 0-2 and the Panda. The disc's visible face is 2 mm proud of the site at its centre.
"""

from __future__ import annotations

import argparse
import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import statistics
import time

import numpy as np

import toolmacgyver  # noqa: F401  (sets MUJOCO_GL before MuJoCo is imported)
from toolmacgyver.build import BuildOptions, initial_scene, look, make_build_env
from toolmacgyver.build.places import seen_magnets
from toolmacgyver.build.scene import look_for_magnets
from toolmacgyver.scenario import load_scenario
from toolmacgyver.sweep import parse_seeds

#: A seen magnet farther than this [m] from every true magnet of its part is a false one.
MATCH = 0.015


def _angle(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.degrees(np.arccos(np.clip(a @ b, -1.0, 1.0))))


def measure(scenario: str, robot: str, seeds: list[int]) -> dict:
    spec = load_scenario(scenario)
    env = make_build_env(spec, BuildOptions(robot=robot))
    row = {"true": 0, "found": 0, "false": 0, "distance": [], "raw_angle": [], "angle": [], "seconds": []}
    try:
        for seed in seeds:
            initial_scene(env, seed)
            seen = look(env, rng=np.random.default_rng(seed))
            start = time.perf_counter()
            found = look_for_magnets(env, seen)
            row["seconds"].append(time.perf_counter() - start)
            snapped = seen_magnets(seen.clouds, found)
            model, data = env.mj_model, env.mj_data
            for part_id, part in env.parts.items():
                sites = [model.site(name).id for name in part.magnet_sites]
                truth = [
                    (data.site_xpos[s].copy(), data.site_xmat[s].reshape(3, 3)[:, 2].copy()) for s in sites
                ]
                row["true"] += len(truth)
                matched = set()
                for magnet, (_, axis) in zip(found.get(part_id, []), snapped.get(part_id, []), strict=True):
                    distances = [np.linalg.norm(magnet.point - p) for p, _ in truth]
                    if not distances or min(distances) > MATCH:
                        row["false"] += 1
                        continue
                    k = int(np.argmin(distances))
                    matched.add(k)
                    row["distance"].append(distances[k])
                    row["raw_angle"].append(_angle(magnet.axis, truth[k][1]))
                    row["angle"].append(_angle(axis, truth[k][1]))
                row["found"] += len(matched)
    finally:
        env.close()
    return row


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true")
    parser.add_argument("--seeds", default=None)
    parser.add_argument("--scenarios", default="hammer,spoon,spatula")
    parser.add_argument("--robots", default=None)
    args = parser.parse_args()
    seeds = parse_seeds(args.seeds or ("0-2" if args.quick else "0-9"))
    robots = (args.robots or ("Panda" if args.quick else "Panda,Sawyer")).split(",")
    print(
        f"seeds {seeds[0]}-{seeds[-1]}; a false magnet is more than {MATCH * 1000:.0f} mm from every true one"
    )
    print(
        "| scenario | robot | magnets found | false | distance max [mm] | axis max, raw / snapped [deg] | look s |"
    )
    print("|---|---|---|---|---|---|---|")
    for scenario in args.scenarios.split(","):
        for robot in robots:
            row = measure(scenario, robot, seeds)
            distance = max(row["distance"], default=float("nan")) * 1000
            raw, snapped = (
                max(row["raw_angle"], default=float("nan")),
                max(row["angle"], default=float("nan")),
            )
            print(
                f"| {scenario} | {robot} | {row['found']}/{row['true']} | {row['false']} | {distance:.1f} | "
                f"{raw:.1f} / {snapped:.1f} | {statistics.median(row['seconds']):.1f} |",
                flush=True,
            )


if __name__ == "__main__":
    main()
