"""Step 3: look at the table with the RGB-D camera and segment it into one point cloud per part.

The arm moves aside; the scenario's overhead camera takes an RGB image and an exact depth image; the pixels
where it still sees the robot are dropped (a robot knows its own body); the table plane is found by RANSAC
and removed; what stands on it is clustered into parts; each cluster is completed with the face it rests on.
These clouds are the candidate parts C.

    python examples/03_segment_scene.py                  # the hammer scene
    python examples/03_segment_scene.py --scenario spoon
"""

import argparse
import os
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np

import toolmacgyver  # noqa: F401  (headless rendering, the environments)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenario", default="hammer", help="hammer, spoon, spatula or a scenario .toml")
    parser.add_argument("--robot", default="Panda", choices=("Panda", "Sawyer"))
    parser.add_argument("--out", type=Path, default=Path("logs/examples"))
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()

    from toolmacgyver.build import PARK_OFFSET
    from toolmacgyver.control import Arm, Pose, make_env, move_to
    from toolmacgyver.sim.perception import perceive
    from toolmacgyver.viz import SceneStream, close_recording, log_perception, open_recording, part_colors
    from toolmacgyver.viz.blueprint import build_blueprint

    env = make_env("ToolConstructionEnv", args.robot, scenario=args.scenario, seed=args.seed)
    try:
        env.reset()
        arm = Arm(env)  # first move the arm aside, out of the camera's view, as the build does
        move_to(env, Pose(env.table_offset + np.asarray(PARK_OFFSET), arm.site_pose.quat_wxyz), arm=arm)
        seen = perceive(env, rng=np.random.default_rng(args.seed))
        segmentation = seen.segmentation
        noise = segmentation.table_noise * 1000
        print(f"{len(segmentation.parts)} clusters ({segmentation.status}); table noise {noise:.2f} mm")
        for name, cloud in sorted(seen.clouds.items()):
            size = np.ptp(cloud, axis=0) * 1000
            print(f"  part {name}: {len(cloud)} points, extent {np.round(size).astype(int)} mm")

        args.out.mkdir(parents=True, exist_ok=True)
        stream = open_recording(args.out / "03_scene.rrd", recording_id="03_scene")
        colors = part_colors(env.parts)
        cameras = log_perception(stream, seen, colors=colors)
        SceneStream(stream, env.sim.model._model).log_geometry(env.sim.data._data)
        stream.send_blueprint(build_blueprint(cameras))
        close_recording(stream)
        _picture(seen, colors, args.out / "03_scene.png")
        print(f"recording: {args.out / '03_scene.rrd'}; picture: {args.out / '03_scene.png'}")
    finally:
        env.close()


def _picture(seen, colors, path: Path) -> None:
    """The camera image, and the same image with each part's pixels painted in its colour."""
    from PIL import Image

    from toolmacgyver.viz.perception import CLASS_FIRST_PART, segmentation_image

    frame = seen.frames[0]
    names = {cluster: part for part, cluster in seen.cluster_of.items()}
    classes = segmentation_image(seen.segmentation, seen.frames, names, 0)
    painted = frame.rgb.astype(float)
    for k, name in enumerate(sorted(names.values())):
        mask = classes == CLASS_FIRST_PART + k
        painted[mask] = 0.35 * painted[mask] + 0.65 * colors[name][:3]
    Image.fromarray(np.hstack([frame.rgb, painted.astype(np.uint8)])).save(path)


if __name__ == "__main__":
    main()
