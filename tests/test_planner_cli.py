"""``toolmacgyver rank`` on files: a library reference tool, part point clouds and meshes, attachments."""

import json
from pathlib import Path

import numpy as np
import pytest
import trimesh
from scipy.spatial.transform import Rotation

from toolmacgyver.cli import main
from toolmacgyver.tools import make_tool


@pytest.fixture(scope="module")
def part_files(tmp_path_factory):
    """The library hammer's handle and head as moved point clouds, and a cube and a rod as meshes (STL)."""
    folder = tmp_path_factory.mktemp("parts")
    tool = make_tool("hammer")
    rng = np.random.default_rng(0)
    for i, name in enumerate(("handle", "head")):
        rotation = Rotation.random(random_state=i).as_matrix()
        np.save(
            folder / f"{name}.npy", tool.component_points(i, 1500, rng) @ rotation.T + [0.3 * i, 0.1, 0.0]
        )
    trimesh.creation.box([0.05, 0.05, 0.05]).export(folder / "cube.stl")
    trimesh.creation.cylinder(0.01, 0.2).export(folder / "rod.stl")
    return folder


def _files(folder):
    return [str(folder / name) for name in ("handle.npy", "head.npy", "cube.stl", "rod.stl")]


def test_rank_json_lists_constructions_in_rank_order(part_files, capsys):
    assert main(["rank", "--reference", "hammer", "--parts", *_files(part_files), "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    constructions = data["constructions"]
    assert len(constructions) == 12 and constructions[0]["parts"] == ["handle", "head"]
    values = [c["e_const"] for c in constructions]
    assert values == sorted(values)
    for key in ("e_shape", "e_scale", "e_ratio", "e_att", "attachment_points"):
        assert key in constructions[0]
    assert len(constructions[0]["attachment_points"]) == 1 and data["attachments_known"] is False


def test_rank_table_with_known_attachments_and_top(part_files, capsys):
    attachments = part_files / "magnets.toml"
    handle, head = (np.load(part_files / f"{name}.npy").mean(axis=0).tolist() for name in ("handle", "head"))
    attachments.write_text(
        "[parts]\ncube = []\nrod = [{ position = [0, 0, 0.1], name = 'r1' }]\n"
        f"handle = [{{ position = {handle} }}]\n"
        f"head = [{{ position = {head} }}, {{ position = {[head[0], head[1], head[2] + 0.01]} }}]\n"
    )
    args = [
        "rank",
        "--reference",
        "hammer",
        "--parts",
        *_files(part_files),
        "--attachments",
        str(attachments),
    ]
    assert main([*args, "--top", "3"]) == 0
    out = capsys.readouterr().out
    assert "handle + head" in out.splitlines()[2]
    assert "3 shown of 18 configurations" in out
    assert main([*args, "--json", "--top", "20"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["constructions"][-1]["e_const"] == "inf"  # the cube has no magnet
    assert data["n_configurations"] == 18


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (["--weights", "1,1,5"], "--weights must be 4 comma-separated numbers"),
        (["--weights", "1,-1,5,5"], "Weights.scale must be finite and >= 0"),
        (["--top", "0"], "top must be an integer >= 1"),
    ],
)
def test_rank_bad_options_fail_with_one_line(part_files, capsys, extra, message):
    assert main(["rank", "--reference", "hammer", "--parts", *_files(part_files), *extra]) == 2
    assert message in capsys.readouterr().err


def test_rank_errors_name_what_was_wrong(part_files, capsys, tmp_path):
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps({"parts": {"nail": []}}))
    files = _files(part_files)
    assert main(["rank", "--reference", "hammer", "--parts", *files, "--attachments", str(bad)]) == 2
    assert "unknown part 'nail'; valid parts: cube, handle, head, rod" in capsys.readouterr().err
    assert main(["rank", "--reference", "anvil", "--parts", *files]) == 2
    assert "neither a library tool" in capsys.readouterr().err
    assert main(["rank", "--reference", "hammer", "--parts", files[0]]) == 2
    assert "need at least 2 parts" in capsys.readouterr().err
    assert main(["rank", "--reference", "hammer", "--parts", files[0], files[0]]) == 2
    assert "distinct stems" in capsys.readouterr().err


def test_rank_segments_a_reference_mesh_file(part_files, capsys, tmp_path):
    segmentation = pytest.importorskip("toolmacgyver.segmentation")
    if not hasattr(segmentation, "segment_mesh"):
        pytest.skip("toolmacgyver.segmentation.segment_mesh is not available")
    path = tmp_path / "hammer.stl"
    make_tool("hammer").mesh.export(path)
    assert (
        main(["rank", "--reference", str(path), "--parts", *_files(part_files), "--json", "--top", "1"]) == 0
    )
    data = json.loads(capsys.readouterr().out)
    assert data["constructions"][0]["parts"] == ["handle", "head"]


DATA = Path(__file__).resolve().parents[1] / ".." / "shared" / "data" / "meshes"


@pytest.mark.skipif(not DATA.is_dir(), reason="../shared/data is not available")
def test_real_hammer_parts_rank_first_among_real_meshes(capsys):
    files = [
        DATA / "metaworld-hammer" / "hammerhandle.stl",
        DATA / "metaworld-hammer" / "hammerhead.stl",
        DATA / "metaworld-hammer" / "nail.stl",
        DATA / "ycb" / "031_spoon.stl",
        DATA / "ycb" / "033_spatula.stl",
    ]
    assert main(["rank", "--reference", "hammer", "--parts", *map(str, files), "--json", "--top", "3"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["constructions"][0]["parts"] == ["hammerhandle", "hammerhead"]
    assert data["n_assignments"] == 20


def test_rank_lists_a_whole_tool_among_the_parts_as_the_best_substitute(part_files, capsys):
    """A whole hammer (its handle and head in one cloud) among the parts: the best stand-in as it is."""
    whole = part_files / "whole.npy"
    tool = make_tool("hammer")
    rng = np.random.default_rng(7)
    np.save(
        whole, np.vstack([tool.component_points(i, 1500, rng) for i in range(2)]) + np.array([0.0, 0.4, 0.0])
    )
    files = [*_files(part_files), str(whole)]
    assert main(["rank", "--reference", "hammer", "--parts", *files, "--json", "--substitutes", "2"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert [s["name"] for s in data["substitutes"]][:1] == ["whole"] and len(data["substitutes"]) == 2
    assert main(["rank", "--reference", "hammer", "--parts", *files, "--top", "1", "--substitutes", "3"]) == 0
    text = capsys.readouterr().out
    assert "substitutes: each part used whole" in text and "whole" in text.split("substitutes:")[1]
    assert main(["rank", "--reference", "hammer", "--parts", *files, "--json"]) == 0  # none by default
    assert json.loads(capsys.readouterr().out)["substitutes"] == []


def test_rank_refuses_a_negative_substitute_count(part_files, capsys):
    assert main(["rank", "--reference", "hammer", "--parts", *_files(part_files), "--substitutes", "-1"]) == 2
    assert "--substitutes must be >= 0, got -1" in capsys.readouterr().err
