"""Mesh segmentation into m components: accuracy, grasp-part-first ordering and time per mesh (issue 4).

Sets:

* ``library/<tool>``: random instances of every library tool (``random_tool_params``), each moved by a random
  rigid transform; truth = the library's face labels.
* ``stars/Hammer``, ``stars/Screwdriver``, ``stars/File`` (../shared/data): truth = the labels of the STARS
  point cloud (metres) carried to the mesh's faces (millimetres) by the nearest labelled point, as issue 4
  asks; a second row scores against the mesh's own per-face colours, which name the same parts exactly
  (the point-cloud transfer itself disagrees with them on 0.3-3% of the area). Parts: Hammer = {handle +
  shaft (one grasp part), head}; Screwdriver = {handle, blade}; File: Materials.txt lists two materials,
  Handle (oak) and Blade (steel); labels 1 and 2 share the oak colour, so m = 2: {labels 1 + 2, label 0}.
* ``metaworld/hammer``: ``hammerhandle.stl`` placed as metaworld's hammer.xml places its handle geom
  (euler 0 1.57 0: the handle's z axis along x) and ``hammerhead.stl`` at pos (0.16, 0, 0); truth = file.
* ``ycb/031_spoon``, ``ycb/033_spatula``: no labels; time, grasp rule and component area shares.
* ``timing/*``: a 10k-face library hammer and the 116k-face STARS hammer (issue 4: < 2 s and < 20 s).

Each set runs twice: the full method and, as the baseline, the SDF graph cut alone (``use_bodies=False``,
CGAL's method: SDF, Gaussian mixture, alpha-expansion), the ratio column compares their median times.

    .venv/bin/python benchmarks/mesh_segmentation.py [--quick] [--instances 50] [--seed 0]
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import argparse
import time
from pathlib import Path

import numpy as np
import trimesh
from scipy.spatial import cKDTree
from scipy.spatial.transform import Rotation

from toolmacgyver.segmentation import score_segmentation, segment_mesh
from toolmacgyver.tools import TOOLS, load_labelled_points, load_mesh, make_tool

DATA = Path(__file__).resolve().parents[1] / ".." / "shared" / "data" / "meshes"
STARS_PARTS = {  # point-cloud labels of each part, grasp part first
    "Hammer": [[0, 2], [1]],  # handle (rubber) + shaft (aluminium) | head (steel)
    "Screwdriver": [[0], [1]],  # handle (PVC) | blade
    "File": [[1, 2], [0]],  # handle (oak: labels 1 and 2 share its colour) | blade (steel)
}


def _random_motion(rng: np.random.Generator) -> np.ndarray:
    matrix = np.eye(4)
    matrix[:3, :3] = Rotation.random(random_state=int(rng.integers(1 << 31))).as_matrix()
    matrix[:3, 3] = rng.normal(scale=0.3, size=3)
    return matrix


def library_cases(instances: int, seed: int):
    for name in TOOLS:
        rng = np.random.default_rng([seed, len(name)])
        cases = []
        for _ in range(instances):
            tool = make_tool(name, rng=rng).transformed(_random_motion(rng))
            cases.append((tool.mesh, tool.face_labels, 2))
        yield f"library/{name}", cases


def _stars(name: str):
    folder = DATA / "stars-workshop-tools" / name
    mesh = load_mesh(folder / "mesh.ply", units="mm")
    points, labels = load_labelled_points(folder / "point-cloud.ply")
    nearest = labels[cKDTree(points).query(mesh.triangles_center)[1]]
    # The mesh's face colours are the point cloud's label colours: the exact per-face truth.
    from toolmacgyver.tools._ply import read_ply

    vertex = read_ply(folder / "point-cloud.ply")["vertex"]
    rgb = np.column_stack([vertex["red"], vertex["green"], vertex["blue"]]) * 255.0
    label_rgb = {int(k): np.median(rgb[labels == k], axis=0) for k in np.unique(labels)}
    face_rgb = mesh.visual.face_colors[:, :3].astype(float)
    by_colour = np.array(list(label_rgb))[
        np.argmin([np.abs(face_rgb - c).sum(axis=1) for c in label_rgb.values()], axis=0)
    ]
    truths = []
    for raw in (nearest, by_colour):
        truth = np.zeros(len(raw), np.int64)
        for part, members in enumerate(STARS_PARTS[name]):
            truth[np.isin(raw, members)] = part
        truths.append(truth)
    return mesh, truths


def _metaworld():
    folder = DATA / "metaworld-hammer"
    handle, head = load_mesh(folder / "hammerhandle.stl"), load_mesh(folder / "hammerhead.stl")
    handle.apply_transform(trimesh.transformations.rotation_matrix(np.pi / 2, (0, 1, 0)))
    head.apply_translation((0.16, 0.0, 0.0))
    mesh = trimesh.util.concatenate([handle, head])
    return mesh, np.r_[np.zeros(len(handle.faces), np.int64), np.ones(len(head.faces), np.int64)]


def real_cases():
    if not DATA.is_dir():
        return
    for name in STARS_PARTS:
        mesh, (by_point, by_colour) = _stars(name)
        yield f"stars/{name} (point labels)", [(mesh, by_point, 2)]
        yield f"stars/{name} (face colours)", [(mesh, by_colour, 2)]
    yield "metaworld/hammer", [(*_metaworld(), 2)]
    for name in ("031_spoon", "033_spatula"):
        yield f"ycb/{name} (unlabelled)", [(load_mesh(DATA / "ycb" / f"{name}.stl"), None, 2)]


def timing_cases():
    yield "timing/10k-face hammer", [(make_tool("hammer", max_edge=0.0032).mesh, None, 2)]
    if DATA.is_dir():
        yield "timing/116k-face STARS hammer", [(_stars("Hammer")[0], None, 2)]


def run(cases, use_bodies: bool) -> dict:
    accuracy, first, seconds, faces, rules, shares = [], [], [], [], set(), []
    for mesh, truth, m in cases:
        start = time.perf_counter()
        seg = segment_mesh(mesh, m, use_bodies=use_bodies)
        seconds.append(time.perf_counter() - start)
        faces.append(len(mesh.faces))
        rules.add(seg.grasp_rule)
        shares.append([c.area / mesh.area for c in seg.components])
        if truth is not None:
            score = score_segmentation(seg.face_labels, truth, mesh.area_faces)
            accuracy.append(score.accuracy)
            first.append(score.grasp_first)
    return {
        "n": len(cases),
        "faces": int(np.median(faces)),
        "acc_min": min(accuracy) if accuracy else None,
        "acc_median": float(np.median(accuracy)) if accuracy else None,
        "first": float(np.mean(first)) if first else None,
        "seconds": float(np.median(seconds)),
        "rules": "/".join(sorted(rules)),
        "shares": np.mean(shares, axis=0),
    }


def _fmt(value, spec: str) -> str:
    return "-" if value is None else format(value, spec)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--quick", action="store_true", help="5 instances per tool instead of --instances")
    parser.add_argument("--instances", type=int, default=50, help="random instances per library tool")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    instances = 5 if args.quick else args.instances
    segment_mesh(make_tool("spoon").mesh, 2)  # compile the numba ray caster outside the timings

    header = (
        f"{'set':34s} {'n':>3s} {'faces':>7s} | {'acc min':>7s} {'acc med':>7s} {'grasp 1st':>9s} "
        f"{'t med [s]':>9s} {'rule':>16s} | {'SDF-only acc min':>16s} {'grasp 1st':>9s} {'t ratio':>7s}"
    )
    print(header)
    print("-" * len(header))
    sets = [*library_cases(instances, args.seed), *real_cases(), *timing_cases()]
    for name, cases in sets:
        full = run(cases, use_bodies=True)
        base = run(cases, use_bodies=False)
        note = ""
        if full["acc_min"] is None:
            note = "  shares " + "/".join(f"{s:.2f}" for s in full["shares"])
        print(
            f"{name:34s} {full['n']:3d} {full['faces']:7d} | {_fmt(full['acc_min'], '7.4f')} "
            f"{_fmt(full['acc_median'], '7.4f')} {_fmt(full['first'], '9.2f')} {full['seconds']:9.3f} "
            f"{full['rules']:>16s} | {_fmt(base['acc_min'], '16.4f')} {_fmt(base['first'], '9.2f')} "
            f"{base['seconds'] / full['seconds']:7.2f}{note}"
        )
    print(
        "\nacc: face-area-weighted accuracy after the best (Hungarian) label matching; grasp 1st: share of "
        "meshes whose component 0 is the true grasp part; t ratio: SDF-only time / full time."
    )


if __name__ == "__main__":
    main()
