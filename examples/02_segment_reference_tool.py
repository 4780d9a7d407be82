"""Step 2: split a reference tool into its components and fit one superquadric to each (the paper's R).

The reference tool (here the library hammer, or any mesh file) is segmented into m components, grasp part
first; each component's surface is sampled and fitted with a superquadric. These SQs are what the candidate
parts are compared against.

    python examples/02_segment_reference_tool.py                 # the library hammer
    python examples/02_segment_reference_tool.py --tool spatula
    python examples/02_segment_reference_tool.py --mesh my_tool.stl --units mm
"""

import argparse
import os
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np
import trimesh

from toolmacgyver.segmentation import score_segmentation, segment_mesh
from toolmacgyver.superquadric import fit
from toolmacgyver.tools import TOOLS, load_mesh, make_tool


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--tool", default="hammer", choices=sorted(TOOLS), help="a library tool")
    parser.add_argument("--mesh", type=Path, help="a mesh file instead of a library tool")
    parser.add_argument("--units", default="m", choices=("m", "cm", "mm"))
    parser.add_argument("-m", "--components", type=int, default=2)
    parser.add_argument("--out", type=Path, default=Path("logs/examples"))
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    rng = np.random.default_rng(args.seed)

    truth = None
    if args.mesh is not None:
        mesh, name = load_mesh(args.mesh, units=args.units), args.mesh.stem
    else:
        tool = make_tool(args.tool)
        mesh, truth, name = tool.mesh, tool.face_labels, args.tool
    segmentation = segment_mesh(mesh, args.components, rng=rng)
    print(
        f"{name}: {len(mesh.faces)} faces into {segmentation.m} components by {segmentation.method} "
        f"({segmentation.pieces} pieces; grasp part chosen by the {segmentation.grasp_rule} rule)"
    )
    if truth is not None and int(truth.max()) + 1 == args.components:
        score = score_segmentation(segmentation.face_labels, truth, mesh.area_faces)
        print(f"  agrees with the tool's own labels on {score.accuracy:.1%} of its area")
    clouds, sqs = [], []
    for j in range(segmentation.m):
        cloud, _ = trimesh.sample.sample_surface(segmentation.components[j], 2000, seed=args.seed + j)
        result = fit(cloud, rng=args.seed)
        clouds.append(cloud)
        sqs.append(result.superquadric)
        scales = np.round(result.superquadric.scales * 1000, 1)
        print(f"  r{j + 1}: SQ scales {scales} mm, exponents {np.round(result.superquadric.exponents, 2)}")

    from PIL import Image

    from toolmacgyver.viz import MeshItem, PointsItem, record_mesh_segmentation, render_snapshot
    from toolmacgyver.viz.colors import reference_color

    args.out.mkdir(parents=True, exist_ok=True)
    path = record_mesh_segmentation(
        args.out / "02_reference.rrd", mesh, segmentation, superquadrics=sqs, clouds=clouds
    )
    colors = [np.array(reference_color(j)[:3]) / 255.0 for j in range(segmentation.m)]
    parts = [
        MeshItem(mesh.vertices, mesh.faces[segmentation.face_labels == j], (*colors[j], 1.0))
        for j in range(segmentation.m)
    ]
    fitted = [
        MeshItem(sq.to_mesh(32).vertices, sq.to_mesh(32).faces, (*colors[j], 1.0)) for j, sq in enumerate(sqs)
    ]
    dots = [PointsItem(cloud, (0.9, 0.62, 0.0, 1.0), 0.0008) for cloud in clouds]
    panels = [
        render_snapshot(parts, width=360, height=300),
        render_snapshot(fitted, dots, width=360, height=300),
    ]
    Image.fromarray(np.hstack(panels)).save(args.out / "02_reference.png")
    print(f"recording: {path}; picture: {args.out / '02_reference.png'}")


if __name__ == "__main__":
    main()
