"""``toolmacgyver tools``: the library listing, one tool's parameters, export, and its errors."""

from __future__ import annotations

import json

import numpy as np

from toolmacgyver.cli import main
from toolmacgyver.tools import TOOLS, load_mesh


def test_lists_every_tool(capsys):
    assert main(["tools"]) == 0
    out = capsys.readouterr().out
    for name, spec in TOOLS.items():
        assert name in out and " + ".join(spec.components) in out


def test_json_listing(capsys):
    assert main(["tools", "--json"]) == 0
    listing = json.loads(capsys.readouterr().out)
    names = [tool["name"] for tool in listing["tools"]]
    assert names == list(TOOLS)
    hammer = listing["tools"][names.index("hammer")]
    assert hammer["components"] == ["handle", "head"]
    assert hammer["params"]["length"]["valid"] == [0.15, 0.5]


def test_build_and_export_with_override(capsys, tmp_path):
    path = tmp_path / "spoon.ply"
    assert main(["tools", "spoon", "--set", "handle_length=0.15", "--export", str(path), "--json"]) == 0
    built = json.loads(capsys.readouterr().out)["built"]
    assert built["params"]["handle_length"] == 0.15
    mesh = load_mesh(path)
    assert len(mesh.faces) == built["faces"] == sum(built["faces_per_component"])
    colours = np.unique(mesh.visual.face_colors, axis=0)
    assert len(colours) == 2  # one colour per component
    np.testing.assert_allclose(mesh.extents, built["extents_m"], atol=1e-6)


def test_errors_are_one_line(capsys):
    assert main(["tools", "hamer"]) == 2
    assert "unknown tool 'hamer'; valid: hammer" in capsys.readouterr().err
    assert main(["tools", "hammer", "--set", "length"]) == 2
    assert "expected PARAM=NUMBER" in capsys.readouterr().err
    assert main(["tools", "hammer", "--set", "length=3"]) == 2
    assert "outside the valid range" in capsys.readouterr().err
    assert main(["tools", "--export", "x.stl"]) == 2
    assert "need a tool NAME" in capsys.readouterr().err
