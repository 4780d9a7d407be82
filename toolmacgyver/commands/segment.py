"""``toolmacgyver segment``: a table-scene point cloud into its parts, or (``-m M``) a mesh into M components.

* ``segment CLOUD_FILE``: the file (PLY, XYZ/CSV, NPY, or a mesh's vertices) is read with
  :func:`toolmacgyver.tools.load_points` and split by :func:`toolmacgyver.segmentation.segment_scene`
  (table plane by RANSAC, what stands on it, statistical outliers, Euclidean clusters). The cloud must be in
  a frame whose ``--up`` axis points away from the table (z up by default). ``--out DIR`` writes one PLY per
  part.
* ``segment MESH_FILE_OR_TOOL_NAME -m M``: :func:`toolmacgyver.segmentation.segment_mesh` splits the mesh (or
  a library tool, then scored against its own labels) into M components, grasp part first; the JSON holds
  the per-face labels. ``--out DIR`` writes one PLY mesh per component.

The file is read in ``--units`` or in the unit written after it (``scene.npy:mm``); ``auto`` takes the unit
that makes a scene table-top sized (10 cm to 5 m) and a mesh hand-held (1 cm to 1.5 m).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from . import _args


def register(subparsers) -> None:
    parser = subparsers.add_parser(
        "segment",
        help="segment a table-scene point cloud into parts, or (-m M) a tool mesh into M components",
        description="Without -m: find the table plane (RANSAC), keep what stands on it, drop statistical "
        "outliers and cluster the rest into one part per object (the candidate parts of Nair et al. 2019, "
        "sect. V.A); exit status 1 when no part is found. With -m M: split a mesh file or a library tool "
        "into M components, grasp part first (the reference components R).",
    )
    parser.add_argument(
        "input",
        type=_args.unit_file,
        metavar="CLOUD_FILE[:UNIT] | MESH_FILE_OR_TOOL_NAME",
        help="point cloud (.ply .xyz .csv .npy ...); with -m a mesh file or a library tool name. "
        "FILE:UNIT reads the file in UNIT",
    )
    parser.add_argument(
        "-m", "--components", type=int, metavar="M", help="segment a mesh into M components instead"
    )
    parser.add_argument(
        "--units",
        default="m",
        choices=_args.UNIT_CHOICES,
        help="length unit of the file (default m); auto: the one that makes it a plausible size, said on "
        "stderr",
    )
    parser.add_argument(
        "--out", type=Path, metavar="DIR", help="write part_00.ply ... (or component_00.ply ...) here"
    )
    parser.add_argument("--json", action="store_true", help="print the result as one JSON object")
    parser.add_argument("--up", type=float, nargs=3, default=(0.0, 0.0, 1.0), metavar=("X", "Y", "Z"))
    parser.add_argument("--voxel", type=float, default=0.004, help="voxel size [m] (default 0.004)")
    parser.add_argument(
        "--plane-threshold", type=float, default=0.004, help="RANSAC inlier distance [m] (default 0.004)"
    )
    parser.add_argument(
        "--margin", type=float, default=0.005, help="height above the table below which points are table [m]"
    )
    parser.add_argument(
        "--cluster-radius", type=float, default=0.01, help="points closer than this are one part [m]"
    )
    parser.add_argument("--min-points", type=int, default=20, help="smallest part, in voxels (default 20)")
    parser.add_argument("--seed", type=_args.seed, default=0, help="RANSAC / sampling seed (default 0)")
    parser.add_argument(
        "--record", type=Path, metavar="PATH.rrd", help="also write a rerun recording of the segmentation"
    )
    parser.set_defaults(func=run)


def write_ply(path: Path, points) -> None:
    """A binary little-endian PLY of (n, 3) float points (float32 x, y, z)."""
    import numpy as np

    header = (
        "ply\nformat binary_little_endian 1.0\ncomment toolmacgyver segment\n"
        f"element vertex {len(points)}\nproperty float x\nproperty float y\nproperty float z\nend_header\n"
    )
    with open(path, "wb") as stream:
        stream.write(header.encode("ascii"))
        stream.write(np.asarray(points, dtype="<f4").tobytes())


def _make_out(folder: Path) -> None:
    _args.output_folder(folder, "--out")


def run(args: argparse.Namespace) -> int:
    _args.record_file(args.record)  # before the segmentation, not after it
    if args.components is not None:
        return run_mesh(args)
    return run_cloud(args)


def run_cloud(args: argparse.Namespace) -> int:
    import warnings

    import numpy as np

    from ..segmentation import SceneSegmentationParams, segment_scene
    from ..tools import load_points
    from ..tools.loading import TABLE_SCENE

    params = SceneSegmentationParams(
        voxel_size=args.voxel,
        plane_threshold=args.plane_threshold,
        plane_margin=args.margin,
        cluster_radius=args.cluster_radius,
        min_cluster_points=args.min_points,
        up=tuple(args.up),
    )
    path = _args.existing(args.input, "cloud file")
    units = args.input.units_or(args.units)
    notes: list[str] = []  # the units lines (on stderr already), then any other warning of the loader
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        with _args.units_said(notes) as chosen:
            points = load_points(path, units=units, expected=TABLE_SCENE)
    units = chosen.get(str(path), units)
    said = len(notes)
    notes += [str(w.message) for w in caught]
    result = segment_scene(points, params=params, rng=np.random.default_rng(args.seed))
    if args.record is not None:
        from ..viz import record_scene_segmentation

        record_scene_segmentation(args.record, result)

    files: list[str | None] = [None] * len(result.parts)
    if args.out is not None and result.parts:
        _make_out(args.out)
        for k, part in enumerate(result.parts):
            path = args.out / f"part_{k:02d}.ply"
            write_ply(path, part)
            files[k] = str(path)

    parts = []
    for k, (part, info) in enumerate(zip(result.parts, result.part_info, strict=True)):
        parts.append(
            {
                "index": k,
                "points": info.n_points,
                "centroid": np.round(info.centroid, 6).tolist(),
                "extents": np.round(part.max(axis=0) - part.min(axis=0), 6).tolist(),
                "height": round(info.height, 6),
                "merged": info.merged,
                "neck_ratio": None if info.neck_ratio is None else round(info.neck_ratio, 3),
                "file": files[k],
            }
        )
    all_warnings = notes + list(result.warnings)
    if args.json:
        table = None
        if result.table is not None:
            table = {
                "normal": np.round(result.table.normal, 6).tolist(),
                "offset": round(result.table.offset, 6),
            }
        print(
            json.dumps(
                {
                    "input": str(path),
                    "units": units,
                    "points": len(points),
                    "status": result.status,
                    "table": table,
                    "table_noise_mm": None
                    if np.isnan(result.table_noise)
                    else round(1000 * result.table_noise, 3),
                    "parts": parts,
                    "warnings": all_warnings,
                    "timings_ms": {k: round(1000 * v, 2) for k, v in result.timings.items()},
                },
                indent=2,
            )
        )
    else:
        for note in all_warnings[said:]:
            print(f"warning: {note}", file=sys.stderr)
        print(f"{path}: {len(points)} points, status {result.status}, {len(parts)} parts")
        if result.table is not None:
            normal = ", ".join(f"{v:.4f}" for v in result.table.normal)
            print(
                f"table plane: normal ({normal}), offset {result.table.offset:.4f} m, "
                f"noise {1000 * result.table_noise:.2f} mm"
            )
        if parts:
            print(
                f"{'part':>4} {'points':>7}  {'centroid [m]':<26} {'extents [m]':<26} {'height':>7}  merged"
            )
            for p in parts:
                centroid = " ".join(f"{v:8.4f}" for v in p["centroid"])
                extents = " ".join(f"{v:8.4f}" for v in p["extents"])
                merged = "yes" if p["merged"] else "no"
                row = f"{p['index']:>4} {p['points']:>7}  {centroid:<26} {extents:<26}"
                print(f"{row} {p['height']:7.4f}  {merged}")
        for k, path in enumerate(files):
            if path:
                print(f"part {k}: {path}")
        print(f"time: {1000 * result.timings['total']:.1f} ms")
    return 0 if result.ok else 1


def run_mesh(args: argparse.Namespace) -> int:
    import warnings

    import numpy as np

    from ..errors import InputError
    from ..segmentation import score_segmentation, segment_mesh
    from ..tools import TOOLS, load_mesh, reference

    if args.components < 1:
        raise InputError(f"-m must be a number of components >= 1, got {args.components}")
    truth = None
    path, units = args.input.path, args.input.units_or(args.units)
    notes: list[str] = []  # the units lines (on stderr already), then any other warning of the loader
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        with _args.units_said(notes) as chosen:
            if str(path) in tuple(TOOLS) and args.input.units is None:
                tool = reference(str(path))
                mesh, truth, units = tool.mesh, tool.face_labels, "m"
            elif path.exists():
                mesh = load_mesh(path, units=units)
            elif str(path) in tuple(TOOLS):
                raise InputError(
                    f"{path}:{args.input.units}: {path} is a library tool, at its real-world size; a unit "
                    "applies to a mesh file only"
                )
            else:
                raise InputError(
                    f"{str(path)!r} is neither a mesh file nor a library tool ({', '.join(TOOLS)})"
                    + _args.missing_hint(path)
                )
    units = chosen.get(str(path), units)
    said = len(notes)
    notes += [str(w.message) for w in caught]
    result = segment_mesh(mesh, args.components, rng=np.random.default_rng(args.seed))
    if args.record is not None:
        from ..viz import record_mesh_segmentation

        record_mesh_segmentation(args.record, mesh, result)
    accuracy = None
    if truth is not None and int(truth.max()) + 1 == args.components:
        accuracy = score_segmentation(result.face_labels, truth, mesh.area_faces).accuracy

    components = []
    for k, component in enumerate(result.components):
        file = None
        if args.out is not None:
            _make_out(args.out)
            file = str(args.out / f"component_{k:02d}.ply")
            component.export(file)
        components.append(
            {
                "index": k,
                "faces": len(component.faces),
                "points": len(component.vertices),
                "extents": np.round(component.extents, 6).tolist(),
                "thickness": round(float(result.thickness[k]), 6),
                "file": file,
            }
        )
    if args.json:
        report = {
            "input": str(path),
            "units": units,
            "m": result.m,
            "method": result.method,
            "pieces": result.pieces,
            "grasp_rule": result.grasp_rule,
            "accuracy": None if accuracy is None else round(accuracy, 4),
            "seconds": round(result.seconds, 3),
            "components": components,
            "face_labels": result.face_labels.tolist(),
            "warnings": notes,
        }
        print(json.dumps(report))
        return 0
    for note in notes[said:]:
        print(f"warning: {note}", file=sys.stderr)
    print(
        f"{path}: {len(mesh.faces)} faces into {result.m} components ({result.method}, "
        f"{result.pieces} pieces, grasp part by {result.grasp_rule}) in {result.seconds:.2f} s"
    )
    if accuracy is not None:
        print(f"face-area-weighted accuracy against the tool's own labels: {accuracy:.1%}")
    print(f"{'comp':>4} {'faces':>7} {'points':>7}  {'extents [m]':<26} {'thickness':>9}")
    for c in components:
        extents = " ".join(f"{v:8.4f}" for v in c["extents"])
        print(f"{c['index']:>4} {c['faces']:>7} {c['points']:>7}  {extents:<26} {c['thickness']:9.4f}")
        if c["file"]:
            print(f"     {c['file']}")
    return 0
