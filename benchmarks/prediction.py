"""Prediction quality over a sweep built with ``--predict``: predicted against actual outcome per attempt,
the first physical attempt's success per tool and robot, and the seconds of prediction per build.

Run a sweep with the prediction first, then point this at its folder (or several):

    toolmacgyver sweep hammer spoon spatula --robots Panda,Sawyer --seeds 0-19 --predict --out logs/sweep-predict
    toolmacgyver sweep hammer spoon spatula --robots Panda,Sawyer --seeds 0-19 --predict-log --out logs/sweep-log
    python benchmarks/prediction.py logs/sweep-predict logs/sweep-log --markdown

With ``--predict`` the constructions predicted to fail are seldom built, so the matrix has few of them; a
sweep with ``--predict-log`` builds in the ranking's order and logs the predictions, which measures them on
every construction the ranking alone tries (its first-attempt column is then the ranking's).

Prints, per (scenario, robot): builds, first physical attempt successful, a working tool, median physical
attempts, and how many builds used a part whole (tool substitution) at their first attempt; then the
confusion matrix of every physical attempt (rows: predicted works / fails / nothing said; columns: the
attempt worked / failed) and the accuracy over attempts something was predicted of; then the
median and largest prediction time per build [s] (the build's ``predict`` stage: every construction
imagined and tested). Issue 20's targets: first attempt >= 90%, accuracy >= 90%, <= 20 s per build.
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
from collections import Counter, defaultdict
from pathlib import Path

from toolmacgyver.sweep.cases import predict_suffix

#: Attempt outcomes that say whether the built tool works (its test passed, its joint broke, it missed) or
#: whether its joint can be made (refused: like poles); the others (timeout: the magnets never came
#: together, unreachable, grasp failed, blocked) are the arm's, which the prediction does not model.
TOOL_OUTCOMES = ("ok", "broke", "missed", "refused")


def accuracy(counts: Counter) -> str:
    """Right predictions over those that said something, of ``counts`` ((predicted, worked) -> n)."""
    right = counts[("works", True)] + counts[("fails", False)]
    said = right + counts[("works", False)] + counts[("fails", True)]
    return f"{right}/{said} = {100 * right / said:.0f}%" if said else "-"


#: Physical attempts in the paper's account (section VI), known attachments.
PAPER_ATTEMPTS = {"hammer": 2, "spoon": 1, "spatula": 2}


def markdown(groups) -> str:
    """Per (scenario, robot): the paper's attempts, then for the ranking alone and with the prediction the
    first physical attempt's success, a working tool and the median attempts."""
    lines = [
        "| tool | robot | paper: attempts | ranking only: first attempt works / working tool / attempts (median) "
        "| with prediction: first attempt works / working tool / attempts (median) |",
        "|---|---|---|---|---|",
    ]
    for scenario, robot in sorted({(s, r) for s, r, _ in groups}):
        cells = []
        for modes in (("known", "known+predict-log"), ("known+predict",)):
            group = [run for mode in modes for run in groups.get((scenario, robot, mode), [])]
            if not group:
                cells.append("-")
                continue
            n = len(group)
            first = sum(r["first_success"] == 1 for r in group)
            working = sum(bool(r["success"]) for r in group)
            cells.append(
                f"{first}/{n} / {working}/{n} / {statistics.median(r['n_attempts'] for r in group):g}"
            )
        lines.append(
            f"| {scenario} | {robot} | {PAPER_ATTEMPTS.get(scenario, '-')} | {cells[0]} | {cells[1]} |"
        )
    return "\n".join(lines)


def used_whole(attempt: dict) -> bool:
    """Whether a sweep record's attempt used one part as the tool (``whole``; in records from before that
    field, a construction of one part)."""
    return bool(attempt.get("whole", "+" not in attempt["construction"]))


def load(folder: Path) -> list[dict]:
    runs = folder / "runs.jsonl"
    if not runs.is_file():
        sys.exit(f"{runs}: no such file; run `toolmacgyver sweep ... --predict --out {folder}` first")
    records = [json.loads(line) for line in runs.read_text().splitlines() if line.strip()]
    latest = {r["key"]: r for r in records}  # a resumed sweep may hold a case twice: the last one counts
    return [r for r in latest.values() if r.get("status") == "done"]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("folders", type=Path, nargs="+", help="sweep folders (each holds runs.jsonl)")
    parser.add_argument(
        "--markdown",
        action="store_true",
        help="also print the paper / ranking only / with prediction table (runs of --predict-log or without "
        "the prediction are the ranking's) as markdown",
    )
    args = parser.parse_args()
    runs = [run for folder in args.folders for run in load(folder)]
    if not runs:
        sys.exit(f"{', '.join(map(str, args.folders))}: no finished builds")
    groups: dict[tuple[str, str, str], list[dict]] = defaultdict(list)
    for run in runs:  # records from before the mode was recorded are --predict ones
        mode = run["attachments"] + predict_suffix(run.get("predict", "order"))
        groups[(run.get("scenario_name") or run["scenario"], run["robot"], mode)].append(run)
    print(
        f"{'scenario':18} {'robot':7} {'mode':18} {'builds':>6} {'first ok':>9} {'working':>8} "
        f"{'attempts (median)':>18} {'whole first':>11}"
    )
    for (scenario, robot, mode), group in sorted(groups.items()):
        first = sum(r["first_success"] == 1 for r in group)
        working = sum(bool(r["success"]) for r in group)
        attempts = statistics.median(r["n_attempts"] for r in group)
        whole = sum(bool(r["attempts"]) and used_whole(r["attempts"][0]) for r in group)
        n = len(group)
        print(
            f"{scenario:18} {robot:7} {mode:18} {n:6d} {first:5d}/{n:<3d} {working:4d}/{n:<3d} {attempts:18g} "
            f"{whole:7d}/{n:<3d}"
        )
    confusion: Counter = Counter()
    judged: Counter = Counter()  # the attempts whose outcome says something of the tool itself
    by_scenario: dict[str, Counter] = defaultdict(Counter)
    for run in runs:
        for attempt in run["attempts"]:
            predicted = (attempt.get("predicted") or {}).get("works")
            key = ({True: "works", False: "fails", None: "nothing said"}[predicted], bool(attempt["success"]))
            confusion[key] += 1
            by_scenario[run.get("scenario_name") or run["scenario"]][key] += 1
            if attempt["category"] in TOOL_OUTCOMES:
                judged[key] += 1
    for title, counts in (
        ("physical attempts", confusion),
        (f"attempts whose outcome is the tool's ({', '.join(TOOL_OUTCOMES)})", judged),
    ):
        print(f"\n{title}: predicted (rows) against what happened (columns)")
        print(f"{'':14} {'worked':>7} {'failed':>7}")
        for row in ("works", "fails", "nothing said"):
            print(f"{row:14} {counts[(row, True)]:7d} {counts[(row, False)]:7d}")
        print(f"accuracy: {accuracy(counts)}")

    print("accuracy per scenario, over all its physical attempts:")
    for scenario, counts in sorted(by_scenario.items()):
        print(f"  {scenario}: {accuracy(counts)}")
    if args.markdown:
        print()
        print(markdown(groups))
    seconds = [float(r["phases"].get("predict", 0.0)) for r in runs if r.get("predict", "order") != "off"]
    print(
        f"\nprediction per build: median {statistics.median(seconds):.2f} s, largest {max(seconds):.2f} s "
        f"({len(seconds)} builds)"
    )


if __name__ == "__main__":
    main()
