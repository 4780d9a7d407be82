"""``toolmacgyver rank``: rank the constructions of a reference tool from part files (Algorithms 1 and 2).

The reference is a library tool name (its ground-truth component labels) or a mesh file (segmented into
``--components`` parts, grasp part first). Each part file (PLY/STL/OBJ/... point cloud or mesh) is one
candidate part named by its file stem. A file may carry its own unit (``b.ply:cm``, ``b.ply:auto``), which
overrides ``--units`` (and, for the reference, ``--reference-units``) for that file. :func:`build_ranking`
does the work and returns the :class:`~toolmacgyver.planner.Ranking` (with the description of the reference
and, with ``--substitutes``, the parts ranked as whole tools), so other commands can reuse it.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from . import _args

POINTS_PER_SURFACE = 2000
"""Points sampled on each reference component and on each part given as a mesh."""


def register(subparsers) -> None:
    parser = subparsers.add_parser(
        "rank",
        help="rank tool constructions from part files (Algorithms 1 and 2 of Nair et al. 2019)",
        description="Fit a superquadric to every reference component and candidate part, and rank all "
        "ordered part assignments by e_const = λ1 e_scale + λ2 e_shape + λ3 e_ratio + λ4 e_att "
        "(paper, Alg. 1), with the attachment fit of Alg. 2 for known (--attachments) or unknown "
        "attachments.",
    )
    parser.add_argument(
        "--reference",
        required=True,
        type=_args.unit_file,
        metavar="TOOL_NAME_OR_MESH[:UNIT]",
        help="a library tool (hammer, spoon, spatula, ...) or a mesh file of the reference tool; "
        "MESH:UNIT reads the file in UNIT whatever --reference-units says",
    )
    parser.add_argument(
        "--parts",
        required=True,
        nargs="+",
        type=_args.unit_file,
        metavar="FILE[:UNIT]",
        help="one point cloud or mesh file per candidate part; the part is named by the file stem. "
        "FILE:UNIT (m, cm, mm or auto) reads that file in UNIT whatever --units says",
    )
    parser.add_argument(
        "--attachments",
        type=Path,
        metavar="FILE",
        help="known attachments, JSON or TOML: {parts: {NAME: [{position, axis, polarity, "
        "strength}]}} in each part file's frame; without it attachments are unknown",
    )
    parser.add_argument(
        "--units",
        default="m",
        choices=_args.UNIT_CHOICES,
        help="length unit of the part, reference and attachment files (default m); auto: per file, the "
        "unit that makes it a hand-held size (1 cm to 1.5 m), said on stderr. Attachments without a "
        "'units' key are in the unit of their part's file",
    )
    parser.add_argument(
        "--reference-units",
        choices=_args.UNIT_CHOICES,
        help="length unit of a reference mesh file, when it differs from --units",
    )
    parser.add_argument(
        "--components",
        "-m",
        type=int,
        default=2,
        metavar="M",
        help="components to segment a reference mesh file into (default 2)",
    )
    parser.add_argument(
        "--reference-scale",
        type=float,
        default=1.0,
        metavar="S",
        help="factor bringing the reference to real-world size (default 1)",
    )
    parser.add_argument(
        "--weights",
        metavar="SHAPE,SCALE,RATIO,ATT",
        default="1,1,5,5",
        help="Λ for (e_shape, e_scale, e_ratio, e_att), default the paper's 1,1,5,5",
    )
    parser.add_argument(
        "--viewpoint",
        type=_args.viewpoint,
        default="auto",
        metavar="auto|none|origin|X,Y,Z",
        help="for every part file that is a point cloud: " + _args.VIEWPOINT_HELP,
    )
    parser.add_argument("--top", type=int, metavar="K", help="show only the best K constructions")
    parser.add_argument(
        "--substitutes",
        type=int,
        default=0,
        metavar="K",
        help="also list the K parts that best stand in for the tool as they are (tool substitution); each part "
        "is cut in two and both halves fitted, which about triples the fitting time (default 0: none)",
    )
    parser.add_argument("--seed", type=_args.seed, default=0, help="seed of sampling and fitting (default 0)")
    parser.add_argument("--json", action="store_true", help="print the ranking as one JSON object")
    parser.add_argument(
        "--record",
        type=Path,
        metavar="PATH.rrd",
        help="also write a rerun recording of the inputs and ranking",
    )
    parser.set_defaults(func=run)


def _weights(text: str):
    from ..errors import InputError
    from ..planner import Weights

    try:
        values = [float(v) for v in text.split(",")]
    except ValueError:
        values = []
    if len(values) != 4:
        raise InputError(f"--weights must be 4 comma-separated numbers SHAPE,SCALE,RATIO,ATT, got {text!r}")
    return Weights(shape=values[0], scale=values[1], ratio=values[2], attachment=values[3])


def _surface_points(mesh, faces, n: int, rng):
    from ..tools.library import sample_faces

    return sample_faces(mesh, faces, n, rng)


def reference_components(reference: str | _args.UnitFile, *, units: str, m: int, rng) -> tuple[str, list]:
    """(description, list of (k, 3) component clouds, grasp part first) for a tool name or mesh file; a
    file is read in its own unit if it has one, else in ``units``."""
    import numpy as np

    from ..errors import InputError
    from ..tools import TOOLS, load_mesh, make_tool

    if isinstance(reference, str):
        reference = _args.unit_file(reference)
    path, name = reference.path, str(reference.path)
    if name in tuple(TOOLS) and reference.units is None:  # keys only: looking up an unknown name raises
        tool = make_tool(name)
        clouds = [tool.component_points(i, POINTS_PER_SURFACE, rng) for i in range(tool.m)]
        return f"{name} ({', '.join(tool.component_names)})", clouds
    if not path.exists():
        if name in tuple(TOOLS):
            raise InputError(
                f"--reference {name}:{reference.units}: {name} is a library tool, at its real-world size; "
                "a unit applies to a mesh file only"
            )
        raise InputError(
            f"--reference {name!r} is neither a library tool ({', '.join(TOOLS)}) nor a file"
            + _args.missing_hint(path)
        )
    if m < 1:
        raise InputError(f"--components must be >= 1, got {m}")
    from ..segmentation import segment_mesh

    mesh = load_mesh(path, units=reference.units_or(units))
    labels = np.asarray(segment_mesh(mesh, m).face_labels)
    clouds = [_surface_points(mesh, np.flatnonzero(labels == j), POINTS_PER_SURFACE, rng) for j in range(m)]
    return f"{path} (segmented into {m})", clouds


def part_points(file: Path | _args.UnitFile, *, units: str, rng, sampled: list | None = None):
    """(k, 3) points [m] of one part file: a point cloud as is, a mesh sampled on its surface; in the
    file's own unit if it has one, else in ``units``. ``sampled`` gets whether it was a mesh."""
    from ..tools import load_surface_points

    if not isinstance(file, _args.UnitFile):
        file = _args.UnitFile(Path(file))
    path = _args.existing(file, "part file")
    points, was_mesh = load_surface_points(path, units=file.units_or(units), n=POINTS_PER_SURFACE, rng=rng)
    if sampled is not None:
        sampled.append(was_mesh)
    return points


def _load_inputs(args: argparse.Namespace, rng, *, echo: bool = True):
    """(reference description, reference component clouds, part clouds (or a :class:`Shape` with the
    viewpoint of a depth view) by name, part units by name): the files named by ``args``, each in its own
    unit (the one ``auto`` chose, said on stderr when ``echo``)."""
    from ..planner import Shape

    sampled: list[bool] = []
    with _args.units_said(echo=echo) as chosen:
        description, components = reference_components(
            args.reference, units=args.reference_units or args.units, m=args.components, rng=rng
        )
        parts = {
            file.path.stem: part_points(file, units=args.units, rng=rng, sampled=sampled)
            for file in args.parts
        }
    units = {}
    for file in args.parts:
        unit = file.units_or(args.units)
        units[file.path.stem] = chosen.get(str(file.path), "m") if unit == _args.AUTO else unit
    option = getattr(args, "viewpoint", "none")
    for file, was_mesh in zip(args.parts, sampled, strict=True):
        name = file.path.stem
        view = _args.resolve_viewpoint(option, file.path, units[name], sampled=was_mesh)
        if view is not None:
            parts[name] = Shape(points=parts[name], viewpoint=view)
    return description, components, parts, units


def _attachments(path: Path, part_units: dict[str, str]):
    """Known attachments by part; a file without a ``units`` key is in each part's own unit (its schema:
    "default the unit of the part files"), so it is read once per unit among the parts."""
    from ..planner import load_attachments

    names = list(part_units)
    by_unit = {unit: load_attachments(path, names, units=unit) for unit in sorted(set(part_units.values()))}
    return {name: by_unit[unit][name] for name, unit in part_units.items()}


def build_ranking(args: argparse.Namespace):
    """Load the inputs named by ``args`` and rank: returns ``(Ranking, reference description, substitutes)``,
    the last a :class:`~toolmacgyver.planner.SubstitutionRanking` (None with ``--substitutes 0``)."""
    import numpy as np

    from .._progress import FitBar
    from ..errors import InputError
    from ..planner import rank

    rng = np.random.default_rng(args.seed)
    weights = _weights(args.weights)
    names = [file.path.stem for file in args.parts]
    duplicates = sorted({name for name in names if names.count(name) > 1})
    if duplicates:
        raise InputError(f"part files must have distinct stems (the part names), repeated: {duplicates}")
    description, components, parts, part_units = _load_inputs(args, rng)
    attachments = None
    if args.attachments is not None:
        attachments = _attachments(args.attachments, part_units)
    fit_bar = FitBar()  # on stderr, on a terminal only
    try:
        ranking = rank(
            components,
            parts,
            attachments=attachments,
            weights=weights,
            top=args.top,
            rng=args.seed,
            reference_scale=args.reference_scale,
            on_fit=fit_bar,
        )
    finally:
        fit_bar.close()
    return ranking, description, _substitutes(args, components, parts, weights)


def _substitutes(args: argparse.Namespace, components, parts, weights):
    """Every part as a whole tool (paper, section IV: substitution), cut into the reference's two components
    where its width changes (:func:`~toolmacgyver.planner.split_at_change`), ranked by its fit to R."""
    from ..planner import rank_substitutes, split_at_change

    if args.substitutes <= 0 or len(components) != 2:
        return None  # a part is cut in two: substitutes are scored against two-component references
    candidates = {name: split_at_change(getattr(part, "points", part)) for name, part in parts.items()}
    return rank_substitutes(components, candidates, weights=weights, rng=args.seed)


def run(args: argparse.Namespace) -> int:
    from ..errors import InputError
    from ..planner.report import format_ranking, format_substitutes

    if args.substitutes < 0:  # before the fits, not after them
        raise InputError(f"--substitutes must be >= 0, got {args.substitutes}")
    _args.record_file(args.record)  # before the fits, not after them
    ranking, description, substitutes = build_ranking(args)
    if args.record is not None:
        _record(args, ranking)
    shown = [] if substitutes is None else list(substitutes)[: args.substitutes]
    if args.json:
        data = ranking.to_dict()
        data["reference_source"] = description
        data["part_files"] = {file.path.stem: str(file.path) for file in args.parts}
        data["substitutes"] = [s.to_dict(rank=i + 1) for i, s in enumerate(shown)]
        print(json.dumps(data, allow_nan=False))
    else:
        print(f"reference: {description}; parts: {', '.join(ranking.part_names)}")
        print(format_ranking(ranking))
        if shown:
            print("\nsubstitutes: each part used whole, cut in two where its width changes")
            print(format_substitutes(shown))
    return 0


def _record(args: argparse.Namespace, ranking) -> None:
    """Write ``--record``: the same clouds :func:`build_ranking` ranked (same seed, same order), and the ranking."""
    import numpy as np

    from ..viz import record_ranking

    _, components, parts, _ = _load_inputs(args, np.random.default_rng(args.seed), echo=False)
    clouds = {name: getattr(part, "points", part) for name, part in parts.items()}
    record_ranking(args.record, ranking, clouds=clouds, reference=components)
