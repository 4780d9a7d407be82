"""``toolmacgyver tools``: list the reference-tool library, show one tool's parameters, export its mesh."""

from __future__ import annotations

import argparse
import json

LABEL_COLOURS = ((200, 60, 60, 255), (60, 120, 220, 255), (60, 180, 80, 255), (220, 180, 40, 255))


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "tools",
        help="list the reference-tool library (components, default parameters)",
        description="List the parametric reference tools (components grasp part first, parameters in metres "
        "or radians), show one tool's parameters with their valid ranges, or build and export a tool mesh.",
    )
    p.add_argument("name", nargs="?", help="a tool to describe (and build with --set / --export)")
    p.add_argument(
        "--set",
        metavar="PARAM=VALUE",
        action="append",
        default=[],
        help="override a parameter of NAME, e.g. --set length=0.4 (repeatable)",
    )
    p.add_argument(
        "--export",
        metavar="PATH",
        help="write NAME's mesh (.stl, .obj, .glb, or .ply with one face colour per component)",
    )
    p.add_argument("--json", action="store_true", help="print one JSON object instead of a table")
    p.set_defaults(func=run)


def _overrides(pairs: list[str]) -> dict[str, float]:
    from ..errors import InputError

    values = {}
    for pair in pairs:
        key, sep, text = pair.partition("=")
        try:
            values[key.strip()] = float(text)
        except ValueError:
            raise InputError(f"--set {pair!r}: expected PARAM=NUMBER") from None
        if not sep:
            raise InputError(f"--set {pair!r}: expected PARAM=NUMBER")
    return values


def _describe(spec) -> dict:
    return {
        "name": spec.name,
        "components": list(spec.components),
        "doc": spec.doc,
        "params": {
            p.name: {
                "default": p.default,
                "valid": [p.low, p.high],
                "random": [p.random_low, p.random_high],
                "unit": p.unit,
                "doc": p.doc,
            }
            for p in spec.params
        },
    }


def run(args: argparse.Namespace) -> int:
    from ..errors import InputError
    from ..tools import TOOLS, make_tool

    if args.name is None:
        if args.set or args.export:
            raise InputError("--set and --export need a tool NAME")
        if args.json:
            print(json.dumps({"tools": [_describe(spec) for spec in TOOLS.values()]}))
            return 0
        for spec in TOOLS.values():
            defaults = ", ".join(f"{p.name}={p.default:g}" for p in spec.params)
            print(f"{spec.name:12s} {' + '.join(spec.components):18s} {defaults}")
        return 0
    spec = TOOLS[args.name]
    tool = make_tool(spec.name, **_overrides(args.set))
    built = {
        "params": dict(tool.params),
        "faces": len(tool.mesh.faces),
        "faces_per_component": [int((tool.face_labels == i).sum()) for i in range(tool.m)],
        "extents_m": tool.mesh.extents.round(6).tolist(),
    }
    if args.export:
        mesh = tool.mesh.copy()
        if args.export.lower().endswith(".ply"):
            mesh.visual.face_colors = [LABEL_COLOURS[k % len(LABEL_COLOURS)] for k in tool.face_labels]
        try:
            mesh.export(args.export)
        except (OSError, ValueError) as error:
            raise InputError(f"--export {args.export!r}: {error}") from None
        built["exported"] = args.export
    if args.json:
        print(json.dumps({**_describe(spec), "built": built}))
        return 0
    print(f"{spec.name}: {spec.doc}")
    print(f"components (grasp part first): {', '.join(spec.components)}")
    for p in spec.params:
        value = tool.params[p.name]
        print(
            f"  {p.name:18s} {value:8.4g} {p.unit:3s} valid [{p.low:g}, {p.high:g}]  random "
            f"[{p.random_low:g}, {p.random_high:g}]  {p.doc}"
        )
    extents = " x ".join(f"{e:.4f}" for e in built["extents_m"])
    print(f"mesh: {built['faces']} faces {built['faces_per_component']}, extents {extents} m")
    if args.export:
        print(f"wrote {args.export}")
    return 0
