"""RGB-D scene segmentation: per-stage time and segmentation quality on seeded random MuJoCo table scenes.

Issue 4's figures: every object gets its own cluster with >= 98 % point purity; cluster centroids within 5 mm
of the centroid of the object's visible surface; < 300 ms from a 640x480 depth image to clusters.

The scenes are :mod:`toolmacgyver.sim.tabletop_scene` (a table over a floor, 4-6 objects of distinct shapes:
box, upright and lying cylinder, capsule, ellipsoid, 1 cm plate, long bar), rendered with exact depth by
:class:`toolmacgyver.sim.camera.RgbdCamera`; ground truth is MuJoCo's per-pixel segmentation. Rendering is not
timed. Run::

    .venv/bin/python benchmarks/scene_segmentation.py            # 20 scenes, 320x240 and 640x480
    .venv/bin/python benchmarks/scene_segmentation.py --quick    # 4 scenes, 320x240
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("MUJOCO_GL", "egl")  # headless rendering, chosen before MuJoCo is imported

import argparse
import time
from dataclasses import dataclass

import mujoco
import numpy as np

from toolmacgyver.segmentation import RGBDFrame, frames_to_cloud, segment_scene
from toolmacgyver.sim.camera import ALL_GEOMGROUPS, RgbdCamera
from toolmacgyver.sim.tabletop_scene import random_objects, tabletop_xml

#: Issue 4's targets.
PURITY_TARGET = 0.98
CENTROID_TARGET = 0.005  # [m]
TIME_TARGET = 0.300  # [s], 640x480, one camera
NOISE_SIGMAS = (0.001, 0.002, 0.003, 0.004)  # [m]
STAGES = ("backproject", "voxel", "ransac", "crop", "outliers", "clustering", "parts", "total")
CAMERAS = ("overhead", "oblique")


@dataclass
class Scene:
    model: mujoco.MjModel
    object_geoms: list[int]
    frames: list[RGBDFrame]
    segmentations: list[np.ndarray]  # (H, W) geom id per pixel, one per camera


def render_scene(seed: int, width: int, height: int, n_objects: int | None = None) -> Scene:
    rng = np.random.default_rng(seed)
    objects = random_objects(rng, int(rng.integers(4, 7)) if n_objects is None else n_objects)
    model = mujoco.MjModel.from_xml_string(
        tabletop_xml(objects, offscreen=(max(640, width), max(480, height)))
    )
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    frames, segmentations = [], []
    for name in CAMERAS:
        with RgbdCamera(model, name, width=width, height=height, geomgroup=ALL_GEOMGROUPS) as camera:
            frames.append(camera.render(data))
            segmentations.append(camera.render_segmentation(data))
    geoms = [mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, o.name) for o in objects]
    return Scene(model, geoms, frames, segmentations)


def point_truth(scene: Scene, cloud, n_cameras: int) -> np.ndarray:
    """Geom id seen by each point of a fused cloud."""
    flat = [s.reshape(-1) for s in scene.segmentations[:n_cameras]]
    truth = np.empty(len(cloud), dtype=np.int64)
    for i in range(n_cameras):
        mine = cloud.camera_index == i
        truth[mine] = flat[i][cloud.pixel_index[mine]]
    return truth


def quality(scene: Scene, n_cameras: int, rng_seed: int) -> dict:
    frames = scene.frames[:n_cameras]
    result = segment_scene(frames, rng=np.random.default_rng(rng_seed))
    truth = point_truth(scene, result.cloud, n_cameras)
    visible = frames_to_cloud(frames)
    visible_truth = point_truth(scene, visible, n_cameras)
    owner, purities = [], []
    for k in range(len(result.parts)):
        members = truth[result.labels == k]
        values, counts = np.unique(members, return_counts=True)
        owner.append(int(values[counts.argmax()]))
        purities.append(counts.max() / len(members))
    found, centroid_errors, recalls = 0, [], []
    for geom in scene.object_geoms:
        clusters = [k for k, g in enumerate(owner) if g == geom]
        seen = visible_truth == geom
        if len(clusters) != 1 or not seen.any():
            continue
        k = clusters[0]
        if purities[k] >= PURITY_TARGET:
            found += 1
        surface_centroid = visible.points[seen].mean(axis=0)
        centroid_errors.append(float(np.linalg.norm(result.part_info[k].centroid - surface_centroid)))
        recalls.append(((result.labels == k) & (truth == geom)).sum() / seen.sum())
    return {
        "objects": len(scene.object_geoms),
        "clusters": len(result.parts),
        "found": found,
        "min_purity": min(purities) if purities else float("nan"),
        "max_centroid_error": max(centroid_errors) if centroid_errors else float("nan"),
        "mean_recall": float(np.mean(recalls)) if recalls else float("nan"),
        "merged_flags": sum(info.merged for info in result.part_info),
    }


def with_noise(scene: Scene, sigma: float, seed: int) -> Scene:
    """The scene with Gaussian z-depth noise of ``sigma`` [m] on every valid pixel (a real camera's noise)."""
    rng = np.random.default_rng(seed)
    frames = []
    for f in scene.frames:
        depth = f.depth.copy()
        valid = depth > 0
        depth[valid] += rng.normal(0.0, sigma, int(valid.sum()))
        frames.append(RGBDFrame(depth, f.K, f.world_from_camera, f.rgb, f.camera))
    return Scene(scene.model, scene.object_geoms, frames, scene.segmentations)


def summarise(qs: list[dict]) -> str:
    objects = sum(q["objects"] for q in qs)
    found = sum(q["found"] for q in qs)
    exact = sum(q["clusters"] == q["objects"] for q in qs)
    purity = np.nanmin([q["min_purity"] for q in qs])
    centroid = np.nanmax([q["max_centroid_error"] for q in qs])
    recall = np.nanmean([q["mean_recall"] for q in qs])
    merged = sum(q["merged_flags"] for q in qs)
    return (
        f"{objects:>7} {found:>6} {exact:>5}/{len(qs):<2} {purity:>10.4f} {1000 * centroid:>22.2f} "
        f"{recall:>11.3f} {merged:>12}"
    )


def time_stages(scene: Scene, n_cameras: int, repeats: int) -> dict[str, float]:
    samples = {stage: [] for stage in STAGES}
    for r in range(repeats):
        start = time.perf_counter()
        result = segment_scene(scene.frames[:n_cameras], rng=np.random.default_rng(r))
        wall = time.perf_counter() - start
        for stage in STAGES:
            samples[stage].append(result.timings.get(stage, 0.0) if stage != "total" else wall)
    medians = {stage: float(np.median(values)) for stage, values in samples.items()}
    medians["points"] = len(result.cloud)
    return medians


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="4 scenes, 320x240 only, 3 repeats")
    parser.add_argument("--scenes", type=int, default=20, help="seeded random scenes for quality")
    parser.add_argument("--repeats", type=int, default=7, help="timing repeats (median)")
    parser.add_argument("--sizes", nargs="+", default=["320x240", "640x480"], help="image sizes WxH")
    args = parser.parse_args()
    if args.quick:
        args.scenes, args.repeats, args.sizes = 4, 3, ["320x240"]
    sizes = [tuple(int(v) for v in s.lower().split("x")) for s in args.sizes]

    print("Per-stage time [ms], median of", args.repeats, "runs (scene seed 0, rendering not timed)")
    header = f"{'image':>9} {'cams':>4} {'points':>7} " + " ".join(f"{s[:11]:>11}" for s in STAGES)
    print(header)
    totals = {}
    for width, height in sizes:
        scene = render_scene(0, width, height)
        for n_cameras in (1, 2):
            t = time_stages(scene, n_cameras, args.repeats)
            totals[(width, height, n_cameras)] = t["total"]
            row = " ".join(f"{1000 * t[s]:11.1f}" for s in STAGES)
            print(f"{width}x{height:<4} {n_cameras:>4} {t['points']:>7} {row}")
    for width, height in sizes:
        ratio = totals[(width, height, 2)] / totals[(width, height, 1)]
        print(f"  {width}x{height}: 2 cameras / 1 camera total time = {ratio:.2f}")
    if (640, 480, 1) in totals:
        t = totals[(640, 480, 1)]
        verdict = "meets" if t < TIME_TARGET else "MISSES"
        print(f"  640x480, 1 camera: {1000 * t:.0f} ms, {verdict} the < {1000 * TIME_TARGET:.0f} ms target")
    if (640, 480, 1) in totals and (320, 240, 1) in totals:
        print(f"  640x480 / 320x240 (1 camera) = {totals[(640, 480, 1)] / totals[(320, 240, 1)]:.2f}")

    print()
    print(f"Quality over {args.scenes} seeded scenes (seeds 0..{args.scenes - 1}, 4-6 objects each)")
    print(
        f"{'image':>9} {'cams':>4} {'objects':>7} {'found':>6} {'exact n':>8} {'min purity':>10} "
        f"{'max centroid err [mm]':>22} {'mean recall':>11} {'merged flags':>12}"
    )
    noise_rows: dict[float, list[dict]] = {sigma: [] for sigma in NOISE_SIGMAS}
    for width, height in sizes:
        rows = {1: [], 2: []}
        for seed in range(args.scenes):
            scene = render_scene(seed, width, height)
            for n_cameras in (1, 2):
                rows[n_cameras].append(quality(scene, n_cameras, seed))
            if (width, height) == sizes[0]:
                for sigma in NOISE_SIGMAS:
                    noise_rows[sigma].append(quality(with_noise(scene, sigma, seed), 1, seed))
        for n_cameras, qs in rows.items():
            print(f"{width}x{height:<4} {n_cameras:>4} {summarise(qs)}")
    width, height = sizes[0]
    print(f"with Gaussian depth noise, {width}x{height}, 1 camera (thresholds adapt to the measured noise):")
    for sigma, qs in noise_rows.items():
        print(f"  sigma {1000 * sigma:.0f} mm {summarise(qs)}")
    print(
        f"targets: found = objects (own cluster, purity >= {PURITY_TARGET:.0%}); max centroid error "
        f"< {1000 * CENTROID_TARGET:.0f} mm; merged flags = 0 (objects are >= 3 cm apart)"
    )


if __name__ == "__main__":
    main()
