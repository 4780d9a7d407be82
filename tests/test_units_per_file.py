"""Units per file (``b.ply:cm``) and ``--units auto``: the same parts written in m, cm and mm, in one call."""

import json
import warnings
from pathlib import Path

import numpy as np
import pytest
import trimesh
from scipy.spatial.transform import Rotation
from test_cli_inputs import _one_line_error
from test_scene_segmentation_cli import BOXES, scene_cloud

from toolmacgyver.cli import main
from toolmacgyver.commands._args import UNITS, UnitFile, unit_file
from toolmacgyver.tools import UNIT_SCALE, make_tool
from toolmacgyver.tools.loading import (
    HAND_HELD,
    PLAUSIBLE_EXTENT,
    TABLE_SCENE,
    AutoUnitsWarning,
    UnitsWarning,
    choose_units,
)

E_CONST_RTOL = 1e-5
"""Relative difference allowed between a ranking read in mixed units and the all-metres one: the files in cm
and mm hold the same points to float64 rounding (the STL to float32), so the fits agree to far better."""
SCALE_RTOL = 1e-5
"""The same for a fit's scales [m]."""

UNIT_OF = {"handle": "m", "head": "cm", "cube": "cm", "rod": "mm"}
"""The unit each part is written in for the ``mixed`` fixture, which ``auto`` reads right (the handle is 26 cm
across its box, the head 11 cm, the cube 5 cm, the rod 20 cm)."""


def write_ply(path, points, faces=None) -> None:
    """A binary little-endian PLY of (n, 3) float64 points (``double`` x, y, z: cm and mm are not rounded as
    float32 would), with (k, 3) int triangles if given."""
    header = f"ply\nformat binary_little_endian 1.0\nelement vertex {len(points)}\n"
    header += "property double x\nproperty double y\nproperty double z\n"
    body = np.asarray(points, dtype="<f8").tobytes()
    if faces is not None:
        header += f"element face {len(faces)}\nproperty list uchar int vertex_indices\n"
        rows = np.zeros(len(faces), dtype=[("n", "u1"), ("v", "<i4", (3,))])
        rows["n"], rows["v"] = 3, faces
        body += rows.tobytes()
    path.write_bytes((header + "end_header\n").encode("ascii") + body)


def write_parts(folder, units: dict[str, str]) -> dict[str, str]:
    """The library hammer's handle (NPY) and head (PLY) as moved clouds, a 5 cm cube (STL mesh) and a 20 cm rod
    (PLY cloud), each written in ``units[name]``; returns name -> file."""
    folder.mkdir(parents=True, exist_ok=True)
    tool = make_tool("hammer")
    rng = np.random.default_rng(0)
    clouds = {}
    for i, name in enumerate(("handle", "head")):
        rotation = Rotation.random(random_state=i).as_matrix()
        clouds[name] = tool.component_points(i, 600, rng) @ rotation.T + [0.3 * i, 0.1, 0.0]
    clouds["rod"] = trimesh.creation.cylinder(0.01, 0.2).sample(600, seed=1)
    files = {}
    for name, points in clouds.items():
        per_m = 1.0 / UNIT_SCALE[units[name]]
        if name == "handle":
            path = folder / f"{name}.npy"
            np.save(path, points * per_m)
        else:
            path = folder / f"{name}.ply"
            write_ply(path, points * per_m)
        files[name] = str(path)
    cube = trimesh.creation.box([0.05, 0.05, 0.05])
    cube.apply_scale(1.0 / UNIT_SCALE[units["cube"]])
    files["cube"] = str(folder / "cube.stl")
    cube.export(files["cube"])
    return files


@pytest.fixture(scope="module")
def metres(tmp_path_factory):
    return write_parts(tmp_path_factory.mktemp("m"), dict.fromkeys(UNIT_OF, "m"))


@pytest.fixture(scope="module")
def mixed(tmp_path_factory):
    return write_parts(tmp_path_factory.mktemp("mixed"), UNIT_OF)


def _rank(capsys, parts, *extra, reference: str = "hammer") -> tuple[list, str]:
    """(the ranking as (parts, e_const) pairs, stderr) of ``rank --json``; no units warning escapes as a Python
    warning."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        assert main(["rank", "--reference", reference, "--parts", *parts, "--json", *extra]) == 0
    assert not [w for w in caught if issubclass(w.category, (UnitsWarning, AutoUnitsWarning))]
    captured = capsys.readouterr()
    constructions = json.loads(captured.out)["constructions"]  # stdout holds the JSON only
    return [(c["parts"], float(c["e_const"])) for c in constructions], captured.err


def _largest_side(file: str) -> float:
    """Largest bounding-box side [m] of a part file written in metres."""
    from toolmacgyver.tools import load_points

    return float(np.ptp(load_points(file), axis=0).max())


def _assert_same_ranking(got, want) -> None:
    assert [parts for parts, _ in got] == [parts for parts, _ in want]
    np.testing.assert_allclose([e for _, e in got], [e for _, e in want], rtol=E_CONST_RTOL)


def test_a_unit_suffix_is_split_only_when_it_is_a_unit():
    assert unit_file("a.ply:cm") == UnitFile(Path("a.ply"), "cm")
    assert unit_file("a.ply:auto").units == "auto"
    assert unit_file("a.ply") == UnitFile(Path("a.ply"))
    for whole in ("a.ply:furlong", "scan:v2.ply", ":cm", "dir:x/a.ply"):
        assert unit_file(whole) == UnitFile(Path(whole)), whole
    named = unit_file("name:cm:m")  # a file whose own name ends in ':cm', given with a unit after it
    assert (str(named.path), named.units) == ("name:cm", "m")
    assert UNITS == tuple(UNIT_SCALE)


@pytest.mark.parametrize("true_size", [0.05, 0.12, 0.3, 0.45])
@pytest.mark.parametrize("units", list(UNIT_SCALE))
def test_auto_recovers_the_unit_of_a_hand_held_object(true_size, units):
    chosen, plausible = choose_units(true_size / UNIT_SCALE[units])
    assert (chosen, plausible) == (units, True)


@pytest.mark.parametrize("size", np.geomspace(1e-6, 1e4, 41))  # 1 um to 10 km, in any unit
def test_auto_never_fails_and_what_it_finds_plausible_is_never_warned_about(size):
    for expected in (HAND_HELD, TABLE_SCENE):
        chosen, plausible = choose_units(size, expected=expected)
        assert chosen in UNIT_SCALE
        metres = size * UNIT_SCALE[chosen]
        assert plausible == (expected.low <= metres <= expected.high)
        if plausible:
            assert PLAUSIBLE_EXTENT[0] <= metres <= PLAUSIBLE_EXTENT[1]


def test_rank_with_a_unit_per_file_and_with_auto_equals_the_all_metres_ranking(metres, mixed, capsys):
    want, err = _rank(capsys, metres.values())
    assert err == ""
    suffixed = [f"{mixed[name]}:{UNIT_OF[name]}" for name in mixed]
    got, err = _rank(capsys, suffixed)
    _assert_same_ranking(got, want)
    assert err == ""
    got, err = _rank(capsys, mixed.values(), "--units", "auto")
    _assert_same_ranking(got, want)
    lines = err.strip().splitlines()
    assert len(lines) == len(mixed)  # one line per file, saying what auto chose
    for name, line in zip(mixed, lines, strict=True):
        assert line.startswith(f"note: {mixed[name]}: read in {UNIT_OF[name]} (units auto)"), line


def test_a_suffix_overrides_units_and_auto_is_a_suffix_too(metres, mixed, capsys):
    want, _ = _rank(capsys, metres.values())
    parts = [f"{mixed['handle']}:m", mixed["head"], mixed["cube"], f"{mixed['rod']}:auto"]
    got, err = _rank(capsys, parts, "--units", "cm")
    _assert_same_ranking(got, want)
    assert err.startswith(f"note: {mixed['rod']}: read in mm (units auto)") and len(err.splitlines()) == 1


def test_a_reference_mesh_file_takes_a_unit_suffix_over_reference_units(metres, tmp_path, capsys):
    mesh = make_tool("hammer").mesh
    write_ply(tmp_path / "hammer.ply", mesh.vertices, mesh.faces)
    write_ply(tmp_path / "hammer_mm.ply", 1000 * mesh.vertices, mesh.faces)
    parts = metres.values()
    want, _ = _rank(capsys, parts, "--top", "3", reference=str(tmp_path / "hammer.ply"))
    for suffix in ("mm", "auto"):
        reference = f"{tmp_path / 'hammer_mm.ply'}:{suffix}"
        got, err = _rank(capsys, parts, "--top", "3", "--reference-units", "cm", reference=reference)
        _assert_same_ranking(got, want)
    assert err.startswith(f"note: {tmp_path / 'hammer_mm.ply'}: read in mm (units auto)")


def test_attachments_without_a_units_key_are_in_their_part_files_unit(metres, mixed, tmp_path, capsys):
    from toolmacgyver.tools import load_points

    # a magnet 1 cm above each part's centre, in the part's own frame [m]
    magnets = {
        name: load_points(file).mean(axis=0) + np.array([0.0, 0.0, 0.01]) for name, file in metres.items()
    }

    def write(units: dict[str, str]):
        path = tmp_path / f"magnets_{len(set(units.values()))}.json"
        parts = {
            name: [{"position": (np.array(at) / UNIT_SCALE[units[name]]).tolist()}]
            for name, at in magnets.items()
        }
        path.write_text(json.dumps({"parts": parts}))
        return str(path)

    want, _ = _rank(capsys, metres.values(), "--attachments", write(dict.fromkeys(UNIT_OF, "m")))
    got, _ = _rank(capsys, mixed.values(), "--units", "auto", "--attachments", write(UNIT_OF))
    _assert_same_ranking(got, want)


def test_fit_with_a_unit_suffix_and_with_auto_equals_the_metres_fit(metres, mixed, capsys):
    def fit(*args) -> tuple[dict, str]:
        assert main(["fit", *args, "--json"]) == 0
        captured = capsys.readouterr()
        return json.loads(captured.out), captured.err

    want, _ = fit(metres["head"])
    for args in ([f"{mixed['head']}:cm"], [mixed["head"], "--units", "auto"], [f"{mixed['head']}:auto"]):
        got, err = fit(*args)
        np.testing.assert_allclose(got["scales"], want["scales"], rtol=SCALE_RTOL)
        np.testing.assert_allclose(got["translation"], want["translation"], rtol=SCALE_RTOL, atol=1e-9)
        assert got["file"] == mixed["head"]
    (line,) = err.strip().splitlines()
    side = 100 * _largest_side(metres["head"])  # [cm]
    assert line == (
        f"note: {mixed['head']}: read in cm (units auto): largest side {side:.4g} cm ({side / 100:.4g} m); "
        f"in mm it would be {side:.4g} mm ({side / 1000:.4g} m), plausible too"
    )


def test_a_unit_mistake_is_refused_in_one_line_naming_the_file_and_the_fix(metres, mixed, capsys):
    """A cloud in mm read as metres: a "tool" of hundreds of metres is no result (exit 2, not a fit)."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        assert main(["fit", mixed["rod"], "--json"]) == 2
    assert not caught
    captured = capsys.readouterr()
    assert captured.out == ""
    line = captured.err.strip()
    assert len(line.splitlines()) == 1 and "Traceback" not in line and "warnings.warn" not in line
    side = 1000 * _largest_side(metres["rod"])  # [mm], read as m
    assert line.startswith(
        f"toolmacgyver fit: error: {mixed['rod']}: largest side {side:.4g} m read in m, outside"
    )
    assert line.endswith(
        f"in mm it is {side:.4g} mm ({side / 1000:.4g} m): give {mixed['rod']}:mm or --units auto"
    )


@pytest.mark.parametrize("size", [1e-6, 1e4])  # 1 um and 10 km across: implausible in every unit
def test_auto_on_a_cloud_implausible_in_every_unit_says_so_in_one_line(tmp_path, capsys, size):
    path = tmp_path / "cloud.npy"
    np.save(path, np.random.default_rng(0).normal(size=(400, 3)) * size)
    assert main(["fit", f"{path}:auto", "--json"]) == 0
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and err.startswith(f"warning: {path}: read in ")
    assert "no unit of m, cm, mm makes it 0.01-1.5 m" in err


def test_a_bad_suffix_is_part_of_the_path_and_the_missing_file_is_named(mixed, capsys):
    bad = f"{mixed['head']}:furlong"
    assert main(["fit", bad]) == 2
    err = _one_line_error(capsys)
    assert f"{bad!r}: no such file" in err and "a unit after ':' is one of m, cm, mm, auto" in err
    assert main(["rank", "--reference", "hammer", "--parts", mixed["handle"], bad]) == 2
    assert f"{bad!r}: no such file" in _one_line_error(capsys)


def test_a_path_with_a_colon_that_exists_is_read_as_a_path(metres, tmp_path, capsys):
    colon = tmp_path / "scan:v2.npy"
    np.save(colon, np.load(metres["handle"]) * 100)
    assert main(["fit", f"{colon}:cm", "--json"]) == 0  # with a unit after it
    with_unit = json.loads(capsys.readouterr().out)
    assert main(["fit", str(metres["handle"]), "--json"]) == 0
    np.testing.assert_allclose(
        with_unit["scales"], json.loads(capsys.readouterr().out)["scales"], rtol=SCALE_RTOL
    )
    assert main(["fit", str(colon), "--units", "cm", "--json"]) == 0  # and without
    assert json.loads(capsys.readouterr().out)["file"] == str(colon)


def test_a_unit_on_a_library_tool_is_refused(metres, capsys):
    assert main(["rank", "--reference", "hammer:cm", "--parts", metres["rod"], metres["cube"]]) == 2
    assert "hammer is a library tool, at its real-world size" in _one_line_error(capsys)


def test_a_scene_is_judged_by_a_table_top_size_not_a_hand_held_one():
    assert choose_units(2.0) == ("cm", True)  # a 2 m "part" is more likely 2 cm than a 2 m broom
    assert choose_units(2.0, expected=TABLE_SCENE) == ("m", True)  # a 2 m scene is 2 m
    assert choose_units(2000.0, expected=TABLE_SCENE) == ("mm", True)


def test_segment_auto_reads_a_millimetre_scene_as_a_table_top(tmp_path, capsys):
    points = scene_cloud(np.random.default_rng(4), BOXES)
    cloud = tmp_path / "scene.npy"
    np.save(cloud, points * 1000)
    assert main(["segment", f"{cloud}:auto", "--json"]) == 0
    captured = capsys.readouterr()
    report = json.loads(captured.out)
    assert report["units"] == "mm" and len(report["parts"]) == len(BOXES)
    assert captured.err.startswith(f"note: {cloud}: read in mm (units auto)")
