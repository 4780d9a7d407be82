"""``toolmacgyver segment CLOUD_FILE``: parts of a table-scene point cloud, as JSON, a table and PLY files."""

import json

import numpy as np

from toolmacgyver.cli import main
from toolmacgyver.tools import load_points

BOXES = [
    ((-0.15, -0.1), (0.03, 0.02, 0.04)),
    ((0.12, 0.08), (0.05, 0.015, 0.02)),
    ((0.0, 0.12), (0.02, 0.02, 0.06)),
]


def scene_cloud(rng, boxes):
    """A 0.6 x 0.4 m table at z = 0.8 with a floor below it and boxes standing on it, (n, 3) [m]."""
    table = np.column_stack([rng.uniform((-0.3, -0.2), (0.3, 0.2), (20000, 2)), np.full(20000, 0.8)])
    floor = np.column_stack([rng.uniform(-0.6, 0.6, (3000, 2)), np.zeros(3000)])
    clouds = [table, floor]
    for (x, y), half in boxes:
        top = rng.uniform(-1, 1, (2500, 2)) * half[:2] + (x, y)
        clouds.append(np.column_stack([top, np.full(len(top), 0.8 + 2 * half[2])]))
        side = rng.uniform(-1, 1, (1500, 3)) * half
        side[:, 0] = np.where(rng.random(1500) < 0.5, -half[0], half[0])
        clouds.append(side + np.array([x, y, 0.8 + half[2]]))
    return np.concatenate(clouds)


def write_ascii_ply(path, points):
    header = f"ply\nformat ascii 1.0\nelement vertex {len(points)}\nproperty float x\nproperty float y\n"
    header += "property float z\nend_header\n"
    path.write_text(header + "\n".join(f"{x:.6f} {y:.6f} {z:.6f}" for x, y, z in points) + "\n")


def test_segment_writes_one_ply_per_part(tmp_path, capsys):
    points = scene_cloud(np.random.default_rng(3), BOXES)
    cloud = tmp_path / "scene.ply"
    write_ascii_ply(cloud, points)
    status = main(["segment", str(cloud), "--json", "--out", str(tmp_path / "parts")])
    report = json.loads(capsys.readouterr().out)
    assert status == 0 and report["status"] == "ok" and report["points"] == len(points)
    assert len(report["parts"]) == len(BOXES)
    centroids = np.array([p["centroid"] for p in report["parts"]])
    assert np.all(np.diff(centroids[:, 0]) > 0)  # sorted by x
    for part, ((x, y), half) in zip(report["parts"], sorted(BOXES), strict=True):
        assert np.allclose(part["centroid"][:2], (x, y), atol=0.01)
        assert abs(part["height"] - 2 * half[2]) < 0.002 and not part["merged"]
        written = load_points(part["file"])
        assert len(written) == part["points"]
        assert np.allclose(written.max(axis=0) - written.min(axis=0), part["extents"], atol=1e-5)
    assert abs(report["table"]["offset"] - 0.8) < 1e-3


def test_segment_units_and_human_output(tmp_path, capsys):
    points = scene_cloud(np.random.default_rng(4), BOXES)
    cloud = tmp_path / "scene_mm.npy"
    np.save(cloud, points * 1000)
    assert main(["segment", str(cloud), "--units", "mm"]) == 0
    out = capsys.readouterr().out
    assert f"{len(points)} points, status ok, {len(BOXES)} parts" in out and "table plane" in out


def test_segment_empty_table_and_bad_file(tmp_path, capsys):
    empty = tmp_path / "empty.npy"
    np.save(empty, scene_cloud(np.random.default_rng(5), []))
    assert main(["segment", str(empty), "--json"]) == 1
    report = json.loads(capsys.readouterr().out)
    assert report["status"] == "no_parts" and report["parts"] == []
    assert main(["segment", str(tmp_path / "missing.ply")]) == 2
    assert "missing.ply" in capsys.readouterr().err
    assert main(["segment", str(empty), "--voxel", "0.02"]) == 2  # cluster_radius must exceed the voxel
    assert "cluster_radius" in capsys.readouterr().err


#: Issue 4: mesh segmentation accuracy on library tools.
MESH_ACCURACY_TOL = 0.97


def test_segment_mesh_mode_on_a_library_tool_and_a_file(tmp_path, capsys):
    assert main(["segment", "hammer", "-m", "2", "--json", "--out", str(tmp_path)]) == 0
    report = json.loads(capsys.readouterr().out)
    assert report["m"] == 2 and report["accuracy"] >= MESH_ACCURACY_TOL
    faces = [c["faces"] for c in report["components"]]
    assert len(report["face_labels"]) == sum(faces)
    assert np.array_equal(np.bincount(report["face_labels"]), faces)
    assert all((tmp_path / f"component_{k:02d}.ply").exists() for k in range(2))
    mesh_file = tmp_path / "component_00.ply"
    assert main(["segment", str(mesh_file), "-m", "1"]) == 0
    assert "into 1 components" in capsys.readouterr().out
    assert main(["segment", "no_such_tool", "-m", "2"]) == 2
    assert "neither a mesh file nor a library tool" in capsys.readouterr().err
    assert main(["segment", "hammer", "-m", "0"]) == 2
    assert "-m must be a number of components >= 1" in capsys.readouterr().err
