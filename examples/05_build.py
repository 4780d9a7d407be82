"""Step 5: build and test the tool with the arm, in rank order, until one works; record everything.

This is ``toolmacgyver build`` as a script: perceive, rank, then for each construction put the scene back,
pick the action part, bring its magnet to the grasp part's, release, pick the tool up by its handle and test
it (strike, scoop or lift). The recording holds the whole run; the contact sheet shows the first and last
frame of every attempt. A full build simulates minutes; ``--max-attempts`` bounds it.

    python examples/05_build.py --max-attempts 2
    python examples/05_build.py --video logs/examples/05_build.mp4     # slow: software rendering
    toolmacgyver view logs/examples/05_build/recording.rrd
"""

import argparse
import os
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import toolmacgyver  # noqa: F401  (headless rendering, the environments)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenario", default="hammer", help="hammer, spoon, spatula or a scenario .toml")
    parser.add_argument("--robot", default="Panda", choices=("Panda", "Sawyer"))
    parser.add_argument("--attachments", default="known", choices=("known", "unknown"))
    parser.add_argument("--max-attempts", type=int, default=3)
    parser.add_argument("--video", type=Path, help="also render the attempts to this .mp4 / .gif")
    parser.add_argument("--out", type=Path, default=Path("logs/examples/05_build"))
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()

    from toolmacgyver.build import BuildOptions, run_build
    from toolmacgyver.viz import Recorder

    options = BuildOptions(
        robot=args.robot,
        attachments=args.attachments,
        seed=args.seed,
        max_attempts=args.max_attempts,
        out_dir=args.out,
    )
    with Recorder(args.out / "recording.rrd", video=args.video, recording_id="05_build") as recorder:
        report = run_build(args.scenario, options, **recorder.callbacks())
        recorder.log_report(report)
    for attempt in report.attempts:
        outcome = "SUCCESS" if attempt.success else f"failed: {attempt.reason}"
        print(f"attempt {attempt.index + 1}: {' + '.join(attempt.construction)} {outcome}")
    outputs = recorder.outputs
    print(f"recording: {outputs.recording} ({outputs.size_bytes / 1e6:.1f} MB)")
    if outputs.contact_sheet:
        print(f"contact sheet: {outputs.contact_sheet}")
    if outputs.video:
        print(f"video: {outputs.video} ({outputs.video_frames} frames)")


if __name__ == "__main__":
    main()
