"""``toolmacgyver scenarios [NAME_OR_PATH]``: list the scenario specs, or check one and show what it holds."""

from __future__ import annotations

import argparse
import json


def register(subparsers) -> None:
    parser = subparsers.add_parser(
        "scenarios",
        help="list the scenario specs, or check one (a name or a .toml path) and print it",
        description="Without an argument: list the scenarios in the tasks folder ($TOOLMACGYVER_TASKS "
        "overrides it) with their task and parts; exit status 1 if one is invalid. With a name or a path: "
        "check that spec and print its parts, magnets and fixture; an invalid spec prints one error line "
        "naming the file, the field and what is allowed, exit status 2. File format: tasks/README.md.",
    )
    parser.add_argument("spec", nargs="?", metavar="NAME_OR_PATH", help="a scenario name or a spec file")
    parser.add_argument("--json", action="store_true", help="print one JSON object instead of text")
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    if args.spec is None:
        return _list(as_json=args.json)
    return _show(args.spec, as_json=args.json)


def _list(*, as_json: bool) -> int:
    from ..scenario import ScenarioError, load_scenario, scenario_dir, scenario_names

    rows = []
    for name in scenario_names():
        path = scenario_dir() / f"{name}.toml"
        try:
            spec = load_scenario(path)
        except ScenarioError as error:
            rows.append({"name": name, "path": str(path), "valid": False, "error": str(error)})
            continue
        rows.append(
            {
                "name": spec.name,
                "path": str(path),
                "valid": True,
                "task": spec.task,
                "reference_tool": spec.reference_tool,
                "parts": list(spec.part_ids),
                "fixture": spec.fixture.type,
                "description": spec.description,
            }
        )
    invalid = sum(not row["valid"] for row in rows)
    if as_json:
        print(json.dumps({"dir": str(scenario_dir()), "scenarios": rows}, indent=2))
        return 1 if invalid else 0
    print(f"scenarios in {scenario_dir()}:")
    if not rows:
        print("  (none)")
    for row in rows:
        if row["valid"]:
            parts = ",".join(row["parts"])
            head = f"  {row['name']:<12} {row['task']:<7} parts {parts:<10} {row['fixture']:<8}"
            print(f"{head} {row['description']}")
        else:
            print(f"  {row['name']:<12} INVALID {row['error']}")
    return 1 if invalid else 0


def _check_robots(spec) -> tuple[str, ...]:
    """Check that each robot with a controller config can reach every part (ScenarioError if not)."""
    from ..control.controller import available_robots
    from ..control.workspace import check_reach

    robots = available_robots()
    for robot in robots:
        check_reach(spec, robot)
    return robots


def _fmt(values, digits: int = 3) -> str:
    return "[" + ", ".join(f"{v:.{digits}f}" for v in values) + "]"


def _show(spec_arg: str, *, as_json: bool) -> int:
    from ..scenario import ScenarioError, load_scenario, scenario_path

    try:
        path = scenario_path(spec_arg)
        spec = load_scenario(path)
        robots = _check_robots(spec)
    except ScenarioError as error:
        if not as_json:
            raise
        print(json.dumps({"spec": spec_arg, "valid": False, "error": str(error)}, indent=2))
        return 2
    derived = [
        {
            "id": part.id,
            "volume_m3": part.volume,
            "mass_kg": part.mass_estimate,
            "rest_height_m": part.rest_height() if part.geometry != "mesh" else None,
        }
        for part in spec.parts
    ]
    if as_json:
        print(
            json.dumps(
                {
                    "path": str(path),
                    "valid": True,
                    "robots": list(robots),
                    "scenario": spec.to_dict(),
                    "derived": derived,
                },
                indent=2,
            )
        )
        return 0
    print(f"{spec.name} ({path}): task {spec.task}, reference tool {spec.reference_tool!r}")
    if spec.description:
        print(f"  {spec.description}")
    head = f"  {'part':<5} {'geometry':<10} {'size [m]':<28} {'mass [kg]':>9}"
    print(f"{head}  magnets (pole, strength, position [m], axis)")
    for part, extra in zip(spec.parts, derived, strict=True):
        if part.size is not None:
            size = _fmt(part.size)
        elif part.scoop is not None:
            size = f"r {part.scoop.radius:.3f} d {part.scoop.depth:.3f} t {part.scoop.thickness:.3f}"
        elif part.boxes:
            size = f"{len(part.boxes)} boxes"
        else:
            size = f"{part.mesh} x{part.mesh_scale:g}"
        mass = "?" if extra["mass_kg"] is None else f"{extra['mass_kg']:.3f}"
        magnets = "; ".join(
            f"{m.polarity} {m.strength:g} N at {_fmt(m.position)} axis {_fmt(m.axis, 2)}"
            for m in part.magnets
        )
        print(f"  {part.id:<5} {part.geometry:<10} {size:<28} {mass:>9}  {magnets or '-'}")
    fixture = spec.fixture
    print(f"  fixture {fixture.type} at {_fmt(fixture.position)}")
    print(f"valid; every part within reach of {', '.join(robots)}")
    return 0
