"""Step 4: rank every way of building the reference tool from the parts seen (Algorithms 1 and 2).

Each ordered assignment of parts to the reference components is scored by
e_const = λ1 e_scale + λ2 e_shape + λ3 e_ratio + λ4 e_att: how well the parts' superquadrics match the
components' in shape and size, whether their size ratio matches R's, and how far the attachment point P that
Algorithm 2 finds (after aligning the parts to R) is from the nearest magnets.

    python examples/04_rank.py                           # known magnets
    python examples/04_rank.py --attachments unknown     # P are places to try
"""

import argparse
import os
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np

import toolmacgyver  # noqa: F401  (headless rendering, the environments)

#: Constructions drawn in the picture.
SHOWN = 3


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenario", default="hammer", help="hammer, spoon, spatula or a scenario .toml")
    parser.add_argument("--robot", default="Panda", choices=("Panda", "Sawyer"))
    parser.add_argument("--attachments", default="known", choices=("known", "unknown"))
    parser.add_argument("--out", type=Path, default=Path("logs/examples"))
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()

    from toolmacgyver.build import BuildOptions, initial_scene, look, make_build_env, rank_seen
    from toolmacgyver.planner.report import format_ranking
    from toolmacgyver.scenario import load_scenario
    from toolmacgyver.viz import Recorder

    # Exactly what `toolmacgyver build` does before its first attempt, so the ranking is the build's.
    spec = load_scenario(args.scenario)
    env = make_build_env(spec, BuildOptions(robot=args.robot, attachments=args.attachments, seed=args.seed))
    args.out.mkdir(parents=True, exist_ok=True)
    try:
        initial_scene(env, args.seed)  # the seed's placement, the arm parked out of the cameras' view
        rng = np.random.default_rng(args.seed)
        with Recorder(args.out / "04_rank.rrd", contact_sheet=False, recording_id="04_rank") as recorder:
            seen = look(env, rng=rng)  # render, segment, fuse the views: one cloud per part
            recorder.on_perception(env, seen)
            # fit SQs to the clouds and to the reference tool R, then Algorithms 1 and 2
            ranking = rank_seen(spec, env, seen, args.attachments, rng=rng)
            recorder.on_ranking(ranking)
    finally:
        env.close()
    print(format_ranking(ranking, limit=8))
    _picture(ranking, seen.clouds, args.out / "04_rank.png")
    print(f"recording: {args.out / '04_rank.rrd'}; picture: {args.out / '04_rank.png'}")


def _picture(ranking, clouds, path: Path) -> None:
    """The best constructions side by side: R's SQs (grey), the parts' SQs and clouds aligned to R, P (red)."""
    from PIL import Image, ImageDraw

    from toolmacgyver.viz import MeshItem, PointsItem, part_colors, render_snapshot

    colors = part_colors(ranking.part_names)
    panels = []
    for k, construction in enumerate(ranking.constructions[:SHOWN]):
        meshes = []
        for sq in ranking.reference:
            mesh = sq.to_mesh(24)
            meshes.append(MeshItem(mesh.vertices, mesh.faces, (0.5, 0.5, 0.5, 0.45)))
        plan = construction.plan
        joints = np.array([joint.point_reference for joint in plan.joints])
        points = [PointsItem(joints, (0.9, 0.1, 0.1, 1.0), 0.006)]
        for j, name in enumerate(construction.parts):
            pose = plan.reference_from_part[j]  # Alg. 2 Align: the part's frame to the reference frame
            mesh = ranking.parts[construction.part_indices[j]].transformed(pose).to_mesh(24)
            rgb = colors[name][:3] / 255.0
            meshes.append(MeshItem(mesh.vertices, mesh.faces, (*rgb, 0.5)))
            points.append(
                PointsItem(clouds[name] @ pose[:3, :3].T + pose[:3, 3], (*(0.6 * rgb), 1.0), 0.0015)
            )
        image = Image.fromarray(
            render_snapshot(meshes, points, width=300, height=300, azimuth=120, elevation=-20)
        )
        label = f"#{k + 1} {' + '.join(construction.parts)}  e_const {construction.e_const:.2f}"
        ImageDraw.Draw(image).text((8, 8), label, fill=(0, 0, 0))
        panels.append(np.asarray(image))
    Image.fromarray(np.hstack(panels)).save(path)


if __name__ == "__main__":
    main()
