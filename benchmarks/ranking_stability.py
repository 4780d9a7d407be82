"""Ranking stability: does the same set of parts, placed elsewhere, get the same ranking?

For each scenario and seed the scene is put in that seed's initial placement, the arm parks out of view, the
cameras look, and the constructions are ranked with known attachments, as ``toolmacgyver build`` does before
its first attempt (no arm motion beyond the park). Printed per scenario: the most common top-3 order and the
share of seeds that give it, the seeds that do not (with their order), and the coefficient of variation of
e_const over the seeds for each construction of that top 3 (and the largest over every construction with
magnets on both parts).

    OPENBLAS_NUM_THREADS=1 python benchmarks/ranking_stability.py [--quick] [--seeds 0-99]
                                                                  [--scenarios hammer,spoon,spatula]

``--quick``: seeds 0-9. Issue 15's target: the same top-3 order at >= 95% of seeds 0-99 for each shipped
scenario, with e_const varying by <= 5% (coefficient of variation) per construction.
"""

from __future__ import annotations

import argparse
import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import statistics
import time
from collections import Counter

import numpy as np

import toolmacgyver  # noqa: F401  (sets MUJOCO_GL before MuJoCo is imported)
from toolmacgyver.build import BuildOptions, initial_scene, look, make_build_env, rank_seen
from toolmacgyver.build.places import known_order
from toolmacgyver.scenario import load_scenario
from toolmacgyver.sweep import parse_seeds

TOP = 3
TARGET_SHARE = 0.95
TARGET_CV = 0.05


def rankings(
    scenario: str, robot: str, seeds: list[int]
) -> tuple[dict[int, list], dict[int, tuple], list[float]]:
    """Per seed, the ranked (construction, e_const) list and the labels of the first :data:`TOP`
    configurations in the order the build tries them (:func:`toolmacgyver.build.places.known_order`: of
    configurations of one construction whose e_const tie, the one needing the least turn of the handle
    first); and the seconds each look-and-rank took."""
    spec = load_scenario(scenario)
    env = make_build_env(spec, BuildOptions(robot=robot))
    ranked: dict[int, list] = {}
    tried: dict[int, tuple] = {}
    seconds = []
    try:
        for seed in seeds:
            initial_scene(env, seed)
            start = time.perf_counter()
            rng = np.random.default_rng(seed)
            seen = look(env, rng=rng)
            ranking = rank_seen(spec, env, seen, "known", rng=rng)
            seconds.append(time.perf_counter() - start)
            ranked[seed] = [(_label(c), float(c.e_const)) for c in ranking]
            order = known_order(env, seen, ranking[: 2 * TOP])
            tried[seed] = tuple(_label(c) for _, c in order[:TOP])
    finally:
        env.close()
    return ranked, tried, seconds


def _label(construction) -> str:
    """The parts and, where a pair has several, which magnets join them (``B+D/0,1``: magnet index per
    joint side), so that two configurations of one construction are told apart."""
    name = "+".join(construction.parts)
    choice = construction.attachment_choice
    return f"{name}/{','.join(map(str, choice))}" if choice else name


def report(scenario: str, ranked: dict[int, list], tried: dict[int, tuple], seconds: list[float]) -> bool:
    tops = {seed: tuple(name for name, _ in rows[:TOP]) for seed, rows in ranked.items()}
    modal, count = Counter(tops.values()).most_common(1)[0]
    share = count / len(tops)
    values: dict[str, list[float]] = {}
    for rows in ranked.values():
        for name, e in rows:
            if np.isfinite(e):
                values.setdefault(name, []).append(e)
    cv = {name: float(np.std(v) / np.mean(v)) for name, v in values.items() if len(v) == len(ranked)}
    worst = max(cv, key=cv.get) if cv else None
    print(
        f"== {scenario}: {len(ranked)} seeds, look + rank {statistics.median(seconds):.2f} s per seed (median)"
    )
    print(f"   top-{TOP} order {' > '.join(modal)} at {count}/{len(tops)} seeds ({100 * share:.0f}%)")
    for k in range(1, TOP):
        same = sum(top[:k] == modal[:k] for top in tops.values())
        print(f"   its first {k}: at {same}/{len(tops)} seeds ({100 * same / len(tops):.0f}%)")
    parts_only = Counter(tuple(label.split("/")[0] for label in top) for top in tops.values())
    order, agree = parts_only.most_common(1)[0]
    print(
        f"   top-{TOP} by parts alone (whichever magnets): {' > '.join(order)} at {agree}/{len(tops)} seeds "
        f"({100 * agree / len(tops):.0f}%)"
    )
    built, built_count = Counter(tried.values()).most_common(1)[0]
    print(
        f"   top-{TOP} as the build tries them (tied magnets the least turn of the handle first): "
        f"{' > '.join(built)} at {built_count}/{len(tried)} seeds ({100 * built_count / len(tried):.0f}%)"
    )
    for k in range(1, TOP):
        same = sum(order[:k] == built[:k] for order in tried.values())
        print(f"   its first {k} as built: at {same}/{len(tried)} seeds ({100 * same / len(tried):.0f}%)")
    for name in modal:
        if name in values:
            v = np.asarray(values[name])
            print(
                f"   {name}: e_const median {np.median(v):.2f}, 5-95% {np.percentile(v, 5):.2f}-"
                f"{np.percentile(v, 95):.2f}, max {v.max():.2f}"
            )
    for seed, top in tops.items():
        if top != modal:
            print(f"     seed {seed}: {' > '.join(top)}")
    print("   e_const CV over seeds: " + ", ".join(f"{n} {100 * cv[n]:.1f}%" for n in modal if n in cv))
    if worst is not None:
        print(f"   largest CV of any construction: {worst} {100 * cv[worst]:.1f}%")
    ok = share >= TARGET_SHARE and all(cv.get(n, 0.0) <= TARGET_CV for n in modal)
    print(
        f"   target (>= {100 * TARGET_SHARE:.0f}% same top {TOP}, CV <= {100 * TARGET_CV:.0f}%): "
        f"{'met' if ok else 'NOT met'}\n"
    )
    return ok


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--quick", action="store_true", help="seeds 0-9")
    parser.add_argument("--seeds", default="0-99")
    parser.add_argument("--scenarios", default="hammer,spoon,spatula")
    parser.add_argument("--robot", default="Panda")
    args = parser.parse_args()
    seeds = parse_seeds("0-9" if args.quick else args.seeds)
    print(
        f"ranking stability, known attachments, {args.robot}, seeds {seeds[0]}-{seeds[-1]} ({len(seeds)})\n"
    )
    for scenario in args.scenarios.split(","):
        ranked, tried, seconds = rankings(scenario, args.robot, seeds)
        report(scenario, ranked, tried, seconds)


if __name__ == "__main__":
    main()
