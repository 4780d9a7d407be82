"""Planner speed: Algorithm 1 + 2 ranking times against the paper's 15.44 s, and a literal Algorithm 1 loop.

Cases (medians over repeats, single-threaded BLAS):

- n = 4, m = 2, ranking given the fitted SQs and clouds (Algorithm 2 included; every plan built): < 10 ms;
- n = 30, m = 3, all 24,360 permutations: < 1 s;
- n = 100, m = 2 and m = 3, exact top 10 with pruning: < 2 s;
- end to end from ~1000-point clouds (all SQ fits included), n = 4, m = 2: < 0.3 s.

Parts are random superquadrics (scales 1-10 cm, exponents 0.2-1.5, random poses) with one or two magnets on
their surface; the reference is a handle + head (m = 2) or handle + collar + head chain (m = 3). The baseline
in the same run is Algorithm 1 written as the paper's loops (a ``compare`` call per component and assignment),
timed on the same inputs for the Algorithm 1 terms only.

    python benchmarks/planner.py [--quick] [--repeats N]
"""

from __future__ import annotations

import argparse
import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import itertools
import statistics
import time

import numpy as np
from scipy.spatial.transform import Rotation

from toolmacgyver.planner import Attachment, Shape, rank
from toolmacgyver.planner.scoring import relative_scale
from toolmacgyver.superquadric import Superquadric, compare

PAPER_SECONDS = 15.44
"""The paper's average computation time of e_const (section VI)."""


def reference(m: int) -> list[Superquadric]:
    handle = Superquadric.from_params([0.012, 0.014, 0.115], [0.3, 1.0])
    if m == 2:
        return [handle, Superquadric.from_params([0.05, 0.015, 0.02], [0.2, 0.2], translation=[0, 0, 0.135])]
    collar = Superquadric.from_params([0.02, 0.02, 0.02], [1.0, 1.0], translation=[0, 0, 0.135])
    head = Superquadric.from_params([0.05, 0.015, 0.02], [0.2, 0.2], translation=[0, 0, 0.175])
    return [handle, collar, head]


def random_parts(
    n: int, rng: np.random.Generator
) -> tuple[dict[str, Superquadric], dict[str, list[Attachment]]]:
    parts, magnets = {}, {}
    for i in range(n):
        name = f"p{i:03d}"
        parts[name] = Superquadric.from_params(
            rng.uniform(0.01, 0.1, 3),
            rng.uniform(0.2, 1.5, 2),
            rotation=Rotation.random(random_state=int(rng.integers(2**31))).as_matrix(),
            translation=rng.uniform(-0.5, 0.5, 3),
        )
        magnets[name] = [Attachment(name, p) for p in parts[name].sample(int(rng.integers(1, 3)), rng=rng)]
    return parts, magnets


def with_clouds(sqs, rng, points: int = 256):
    """Fitted parts as the pipeline has them: the SQ and the (sub-sampled) cloud it was fitted to."""
    if isinstance(sqs, dict):
        return {k: Shape(points=v.sample(points, rng=rng), superquadric=v) for k, v in sqs.items()}
    return [Shape(points=v.sample(points, rng=rng), superquadric=v) for v in sqs]


def literal_algorithm_1(refs: list[Superquadric], parts: list[Superquadric]) -> list[float]:
    """Alg. 1 lines 2-12 without e_att, as loops: the baseline."""
    out = []
    for row in itertools.permutations(range(len(parts)), len(refs)):
        e_shape = e_scale = e_ratio = 0.0
        for j, i in enumerate(row):
            difference = compare(refs[j], parts[i])
            e_shape += difference.shape_error
            e_scale += difference.scale_error
            for k, other in enumerate(row):
                if k != j:
                    rel_r = relative_scale(refs[j].scales, refs[k].scales)
                    rel_t = relative_scale(parts[i].scales, parts[other].scales)
                    e_ratio += float(np.abs(rel_r - rel_t).sum())
        out.append(e_scale + e_shape + 5.0 * e_ratio)
    return sorted(out)


def timed(function, repeats: int) -> tuple[float, float, object]:
    """Median wall time [s], median CPU time of this process [s] (less disturbed by a busy machine), result."""
    walls, cpus, result = [], [], None
    for _ in range(repeats):
        start, cpu = time.perf_counter(), time.process_time()
        result = function()
        walls.append(time.perf_counter() - start)
        cpus.append(time.process_time() - cpu)
    return statistics.median(walls), statistics.median(cpus), result


def ranked_with_plans(refs, parts, attachments, top, plans: int | None):
    """rank(), then build the plans (P, transforms) of the first ``plans`` constructions (all when None)."""
    ranking = rank(refs, parts, attachments=attachments, top=top)
    for construction in ranking[: len(ranking) if plans is None else plans]:
        construction.plans  # noqa: B018  (built on first access)
    return ranking


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--quick", action="store_true", help="fewer repeats, skip the slow literal baseline")
    parser.add_argument("--repeats", type=int, default=None, help="repeats per case (default 7, quick 2)")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    repeats = args.repeats or (2 if args.quick else 7)
    rng = np.random.default_rng(args.seed)

    rows = []
    cases = [
        ("given SQs, known att., all plans", 4, 2, None, "known", None, 0.010),
        ("given SQs, unknown att., all plans", 4, 2, None, "unknown", None, 0.010),
        ("given SQs, known att., all", 30, 3, None, "known", 10, 1.0),
        ("given SQs, unknown att., all", 30, 3, None, "unknown", 10, 1.0),
        ("given SQs, known att., top 10", 100, 2, 10, "known", 10, 2.0),
        ("given SQs, unknown att., top 10", 100, 2, 10, "unknown", 10, 2.0),
        ("given SQs, known att., top 10", 100, 3, 10, "known", 10, 2.0),
        ("given SQs, unknown att., top 10", 100, 3, 10, "unknown", 10, 2.0),
    ]
    for label, n, m, top, mode, plans, target in cases:
        sqs, magnets = random_parts(n, rng)
        refs, parts = with_clouds(reference(m), rng), with_clouds(sqs, rng)
        attachments = magnets if mode == "known" else None
        ranked_with_plans(refs, parts, attachments, top, plans)  # warm up (imports, numpy caches)
        wall, cpu, ranking = timed(
            lambda r=refs, p=parts, a=attachments, k=top, b=plans: ranked_with_plans(r, p, a, k, b), repeats
        )
        rows.append((label, n, m, ranking, wall, cpu, target))

    # End to end: ~1000-point clouds, every SQ fitted inside rank().
    sqs, magnets = random_parts(4, rng)
    clouds = {k: v.sample(1000, rng=rng) for k, v in sqs.items()}
    ref_clouds = [sq.sample(1000, rng=rng) for sq in reference(2)]
    ranked_with_plans(ref_clouds, clouds, magnets, None, None)
    wall, cpu, ranking = timed(lambda: ranked_with_plans(ref_clouds, clouds, magnets, None, None), repeats)
    rows.append(("from 1000-pt clouds (6 fits), known att.", 4, 2, ranking, wall, cpu, 0.3))

    header = (
        f"{'case (all plans = P built for every construction)':<50} {'n':>4} {'m':>2} {'nPm':>7} {'configs':>8} "
        f"{'e_att on':>8} {'wall':>9} {'cpu':>9} {'target':>7} {'paper/wall':>10}"
    )
    print(header)
    for label, n, m, ranking, wall, cpu, target in rows:
        mark = "ok" if wall < target else ("ok (cpu)" if cpu < target else "SLOW")
        print(
            f"{label:<50} {n:>4} {m:>2} {ranking.n_assignments:>7} {ranking.n_configurations:>8} "
            f"{ranking.n_evaluated:>8} {1000 * wall:>7.1f}ms {1000 * cpu:>7.1f}ms {1000 * target:>5.0f}ms "
            f"{PAPER_SECONDS / wall:>9.0f}x  {mark}"
        )
    print(
        f"medians of {repeats} runs. paper: {PAPER_SECONDS} s on average for e_const (n = 4, m = 2). "
        "'e_att on': assignments whose e_att was computed (the rest were pruned by their lower bound). "
        "'cpu': process CPU time, less disturbed by other load on the machine."
    )

    # Baseline in the same run: Algorithm 1's terms (no e_att) as literal loops vs vectorised.
    print()
    print(
        f"{'Algorithm 1 terms only (no e_att)':<50} {'n':>4} {'m':>2} {'literal loops':>14} {'vectorised':>11}"
    )
    sizes = [(4, 2)] if args.quick else [(4, 2), (12, 3)]
    for n, m in sizes:
        sqs, _ = random_parts(n, rng)
        refs, parts = reference(m), list(sqs.values())
        loop_wall, _, literal = timed(lambda r=refs, p=parts: literal_algorithm_1(r, p), max(1, repeats // 2))
        ref_shapes, shapes = with_clouds(refs, rng), with_clouds(parts, rng)
        fast_wall, _, ranking = timed(lambda r=ref_shapes, p=shapes: rank(r, p), repeats)
        agree = np.allclose(ranking.constructions.e_const, literal, rtol=1e-9)
        print(
            f"{'':<50} {n:>4} {m:>2} {1000 * loop_wall:>12.1f}ms {1000 * fast_wall:>9.1f}ms "
            f"{loop_wall / fast_wall:>6.1f}x faster, {'same scores' if agree else 'SCORES DIFFER'}"
        )


if __name__ == "__main__":
    main()
