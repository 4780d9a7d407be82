"""Loading meshes and point clouds: formats, odd PLY properties, units, and every failure branch."""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np
import pytest
import trimesh

from toolmacgyver.errors import InputError
from toolmacgyver.tools import UnitsWarning, load_labelled_points, load_mesh, load_points
from toolmacgyver.tools._ply import read_ply

DATA = Path(__file__).resolve().parents[1] / ".." / "shared" / "data" / "meshes"
STARS = DATA / "stars-workshop-tools"
needs_data = pytest.mark.skipif(not STARS.is_dir(), reason="../shared/data is absent")

POSITION_TOL = 1e-6  # [m] float32 round trip of coordinates below 1 m


def _cloud(rng: np.random.Generator, n: int = 50) -> np.ndarray:
    return rng.uniform(-0.1, 0.1, size=(n, 3)).astype(np.float32)


def _write_ply(path: Path, points: np.ndarray, labels: np.ndarray, fmt: str, faces: np.ndarray | None = None):
    """A PLY with an extra float, a uint8 label, and a variable-length list property per vertex."""
    n = len(points)
    header = [
        "ply",
        f"format {fmt} 1.0",
        "comment written by test_loading",
        f"element vertex {n}",
        "property float x",
        "property float y",
        "property float z",
        "property double intensity",
        "property uchar segmentation",
        "property list uchar ushort neighbours",
    ]
    if faces is not None:
        header += [
            f"element face {len(faces)}",
            "property uchar red",
            "property uchar green",
            "property uchar blue",
            "property list uchar int vertex_indices",
        ]
    header.append("end_header")
    head = ("\n".join(header) + "\n").encode()
    lengths = np.arange(n) % 3  # 0, 1 or 2 items: a list that is not fixed-size
    if fmt == "ascii":
        rows = []
        for i in range(n):
            items = " ".join(str(i % 7) for _ in range(lengths[i]))
            rows.append(" ".join(f"{v:.9g}" for v in points[i]) + f" 0.5 {labels[i]} {lengths[i]} {items}")
        if faces is not None:
            rows += [f"200 10 20 {len(f)} " + " ".join(map(str, f)) for f in faces]
        path.write_bytes(head + ("\n".join(rows) + "\n").encode())
        return
    order = "<" if fmt == "binary_little_endian" else ">"
    body = bytearray()
    for i in range(n):
        body += np.asarray(points[i], order + "f4").tobytes() + np.asarray(0.5, order + "f8").tobytes()
        body += np.asarray([labels[i], lengths[i]], "u1").tobytes()
        body += np.full(lengths[i], i % 7, order + "u2").tobytes()
    if faces is not None:
        for f in faces:
            body += np.asarray([200, 10, 20, len(f)], "u1").tobytes() + np.asarray(f, order + "i4").tobytes()
    path.write_bytes(head + bytes(body))


@pytest.mark.parametrize("fmt", ["ascii", "binary_little_endian", "binary_big_endian"])
def test_ply_with_extra_and_list_properties(tmp_path, fmt):
    rng = np.random.default_rng(7)
    points = _cloud(rng)
    labels = rng.integers(0, 3, len(points))
    path = tmp_path / "cloud.ply"
    _write_ply(path, points, labels, fmt)
    loaded = load_points(path)
    assert loaded.dtype == np.float64 and loaded.shape == (len(points), 3)
    np.testing.assert_allclose(loaded, points, atol=POSITION_TOL)
    got_points, got_labels = load_labelled_points(path)
    np.testing.assert_array_equal(got_labels, labels)
    np.testing.assert_allclose(got_points, points, atol=POSITION_TOL)
    neighbours = read_ply(path)["vertex"]["neighbours"]
    assert [len(v) for v in neighbours] == list(np.arange(len(points)) % 3)


@pytest.mark.parametrize("fmt", ["ascii", "binary_little_endian", "binary_big_endian"])
def test_ply_mesh_with_quads_and_face_colours(tmp_path, fmt):
    rng = np.random.default_rng(8)
    box = trimesh.creation.box((0.1, 0.2, 0.3))
    quads = np.array([[0, 1, 3, 2]])  # one quad plus the box triangles
    faces = [*box.faces.tolist(), *quads.tolist()]
    path = tmp_path / "mesh.ply"
    _write_ply(path, box.vertices.astype(np.float32), rng.integers(0, 3, 8), fmt, faces=faces)
    mesh = load_mesh(path)
    assert len(mesh.faces) == len(box.faces) + 2  # the quad becomes two triangles
    np.testing.assert_allclose(mesh.extents, (0.1, 0.2, 0.3), atol=POSITION_TOL)
    assert np.all(mesh.visual.face_colors[:, 0] == 200)


def test_truncated_binary_ply(tmp_path):
    rng = np.random.default_rng(9)
    path = tmp_path / "cloud.ply"
    _write_ply(path, _cloud(rng), np.zeros(50, int), "binary_little_endian")
    path.write_bytes(path.read_bytes()[:-40])
    with pytest.raises(InputError, match=r"cloud\.ply.*truncated"):
        load_points(path)


def test_truncated_fixed_size_binary_ply(tmp_path):
    box = trimesh.creation.box()
    path = tmp_path / "box.ply"
    path.write_bytes(trimesh.exchange.ply.export_ply(box, encoding="binary")[:-10])
    with pytest.raises(InputError, match=r"box\.ply.*truncated.*'face'"):
        load_mesh(path)


def test_truncated_ascii_ply(tmp_path):
    rng = np.random.default_rng(10)
    path = tmp_path / "cloud.ply"
    _write_ply(path, _cloud(rng), np.zeros(50, int), "ascii")
    path.write_text("\n".join(path.read_text().splitlines()[:-5]))
    with pytest.raises(InputError, match="truncated"):
        load_points(path)


@pytest.mark.parametrize(
    ("text", "match"),
    [
        ("solid nothing\n", "magic line 'ply'"),
        ("ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\n", "end_header"),
        ("ply\nformat weird 1.0\nend_header\n", "format"),
        ("ply\nformat ascii 1.0\nelement vertex 1\nproperty quad x\nend_header\n0\n", "cannot parse"),
        ("ply\nformat ascii 1.0\nelement vertex 1\nproperty float q\nend_header\n0\n", "x, y, z"),
        (
            "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\nproperty float z\n"
            "end_header\n0 zero 0\n",
            "vertex",
        ),
        ("ply\nelement vertex 1\nproperty float x\nend_header\n0\n", "no 'format'"),
    ],
)
def test_malformed_ply(tmp_path, text, match):
    path = tmp_path / "bad.ply"
    path.write_text(text)
    with pytest.raises(InputError, match=match):
        load_points(path)


def test_ply_point_cloud_is_not_a_mesh(tmp_path):
    rng = np.random.default_rng(11)
    path = tmp_path / "cloud.ply"
    _write_ply(path, _cloud(rng), np.zeros(50, int), "ascii")
    with pytest.raises(InputError, match="no faces"):
        load_mesh(path)


def test_ply_face_index_out_of_range(tmp_path):
    path = tmp_path / "bad.ply"
    path.write_text(
        "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\n"
        "element face 1\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n1 0 0\n0 1 0\n3 0 1 7\n"
    )
    with pytest.raises(InputError, match="valid range is"):
        load_mesh(path)


def test_text_point_clouds(tmp_path):
    rng = np.random.default_rng(12)
    points = rng.uniform(-0.2, 0.2, (20, 3))
    labels = rng.integers(0, 4, 20)
    (tmp_path / "plain.xyz").write_text("\n".join(" ".join(f"{v:.17g}" for v in p) for p in points))
    (tmp_path / "header.csv").write_text(
        "label,z,y,x\n"
        + "\n".join(f"{k},{p[2]:.17g},{p[1]:.17g},{p[0]:.17g}" for k, p in zip(labels, points, strict=True))
    )
    (tmp_path / "comment.txt").write_text(
        "# scan\n" + "\n".join(" ".join(f"{v:.17g}" for v in p) + " 1.0" for p in points)
    )
    for name in ("plain.xyz", "header.csv", "comment.txt"):
        np.testing.assert_allclose(load_points(tmp_path / name), points, atol=1e-12)
    got_points, got_labels = load_labelled_points(tmp_path / "header.csv", "label")
    np.testing.assert_array_equal(got_labels, labels)
    np.testing.assert_allclose(got_points, points, atol=1e-12)


def test_npy_and_units(tmp_path):
    rng = np.random.default_rng(13)
    points_mm = rng.uniform(-100.0, 100.0, (30, 3))
    np.save(tmp_path / "cloud.npy", points_mm)
    np.testing.assert_allclose(load_points(tmp_path / "cloud.npy", units="mm"), points_mm / 1000.0)
    np.testing.assert_allclose(load_points(tmp_path / "cloud.npy", units="cm"), points_mm / 100.0)
    with pytest.warns(UnitsWarning, match=r"units='mm'"):
        load_points(tmp_path / "cloud.npy")  # a 200 m "metre" cloud


def test_no_units_warning_at_plausible_size(tmp_path):
    mesh = trimesh.creation.box((0.3, 0.02, 0.02))
    mesh.export(tmp_path / "bar.stl")
    with warnings.catch_warnings():
        warnings.simplefilter("error", UnitsWarning)
        loaded = load_mesh(tmp_path / "bar.stl")
    np.testing.assert_allclose(loaded.extents, (0.3, 0.02, 0.02), atol=POSITION_TOL)


def test_tiny_units_warning(tmp_path):
    trimesh.creation.box((0.3, 0.02, 0.02)).export(tmp_path / "bar.stl")
    with pytest.warns(UnitsWarning, match=r"units='m'"):
        load_mesh(tmp_path / "bar.stl", units="mm")


@pytest.mark.parametrize("extension", ["stl", "obj", "off", "glb"])
def test_mesh_formats_round_trip(tmp_path, extension):
    mesh = trimesh.creation.annulus(r_min=0.01, r_max=0.03, height=0.05)
    path = tmp_path / f"ring.{extension}"
    mesh.export(path)
    loaded = load_mesh(path)
    assert loaded.is_watertight
    np.testing.assert_allclose(loaded.volume, mesh.volume, rtol=1e-5)


def test_scene_is_concatenated_with_transforms(tmp_path):
    scene = trimesh.Scene()
    scene.add_geometry(trimesh.creation.box((0.1, 0.1, 0.1)))
    scene.add_geometry(
        trimesh.creation.box((0.1, 0.1, 0.1)),
        transform=trimesh.transformations.translation_matrix((0.5, 0, 0)),
    )
    scene.export(tmp_path / "two.glb")
    for key, blob in scene.export(file_type="gltf").items():
        (tmp_path / key).write_bytes(blob)
    for name in ("two.glb", "model.gltf"):
        mesh = load_mesh(tmp_path / name)
        assert len(mesh.faces) == 24
        np.testing.assert_allclose(mesh.extents, (0.6, 0.1, 0.1), atol=POSITION_TOL)
    np.testing.assert_allclose(np.ptp(load_points(tmp_path / "two.glb"), axis=0), (0.6, 0.1, 0.1), atol=1e-6)


def test_bad_files(tmp_path):
    with pytest.raises(InputError, match=r"missing\.stl.*no such file"):
        load_mesh(tmp_path / "missing.stl")
    with pytest.raises(InputError, match=r"unknown extension '\.dae'.*valid: \.stl"):
        load_mesh(tmp_path / "model.dae")
    with pytest.raises(InputError, match=r"unknown extension '\.stl'"):
        load_labelled_points(tmp_path / "model.stl")
    (tmp_path / "junk.stl").write_bytes(b"\x00\x01 this is not an stl")
    with pytest.raises(InputError, match=r"junk\.stl"):
        load_mesh(tmp_path / "junk.stl")
    (tmp_path / "empty.xyz").write_text("# nothing\n")
    with pytest.raises(InputError, match="no points"):
        load_points(tmp_path / "empty.xyz")
    (tmp_path / "header.csv").write_text("x,y,z\n")
    with pytest.raises(InputError, match="header but no points"):
        load_points(tmp_path / "header.csv")
    (tmp_path / "ragged.txt").write_text("0 0 0\n1 1\n")
    with pytest.raises(InputError, match="different numbers of columns"):
        load_points(tmp_path / "ragged.txt")
    (tmp_path / "two.txt").write_text("0 0\n1 1\n")
    with pytest.raises(InputError, match="at least 3 columns"):
        load_points(tmp_path / "two.txt")
    (tmp_path / "words.txt").write_text("0 0 0\n1 one 1\n")
    with pytest.raises(InputError, match="not a numeric table"):
        load_points(tmp_path / "words.txt")
    (tmp_path / "nan.xyz").write_text("0 0 0\n0.1 nan 0\n")
    with pytest.raises(InputError, match=r"1 of 2 points are not finite.*row 1"):
        load_points(tmp_path / "nan.xyz")
    np.save(tmp_path / "flat.npy", np.zeros((4, 2)))
    with pytest.raises(InputError, match=r"expected \(n, 3\) points, got shape \(4, 2\)"):
        load_points(tmp_path / "flat.npy")
    np.save(tmp_path / "strings.npy", np.array(["a", "b"]))
    with pytest.raises(InputError, match="numeric"):
        load_points(tmp_path / "strings.npy")
    (tmp_path / "broken.npy").write_bytes(b"not numpy")
    with pytest.raises(InputError, match=r"broken\.npy"):
        load_points(tmp_path / "broken.npy")
    with pytest.raises(InputError, match=r"units 'inch' is not valid; valid: \['cm', 'm', 'mm'\]"):
        load_points(tmp_path / "nan.xyz", units="inch")


def test_missing_or_fractional_label_field(tmp_path):
    (tmp_path / "cloud.csv").write_text("x,y,z,label\n0,0,0,1.5\n0.1,0.1,0.1,2\n")
    with pytest.raises(InputError, match=r"no per-point field 'segmentation'; fields present"):
        load_labelled_points(tmp_path / "cloud.csv")
    with pytest.raises(InputError, match="not integral"):
        load_labelled_points(tmp_path / "cloud.csv", "label")


def test_nan_vertices_in_mesh(tmp_path):
    path = tmp_path / "nan.ply"
    path.write_text(
        "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\n"
        "element face 1\nproperty list uchar int vertex_indices\nend_header\n0 0 0\nnan 0 0\n0 1 0\n3 0 1 2\n"
    )
    with pytest.raises(InputError, match="not finite"):
        load_mesh(path)


@needs_data
def test_stars_hammer_mesh_and_labels():
    mesh = load_mesh(STARS / "Hammer" / "mesh.ply", units="mm")
    assert len(mesh.faces) == 115_886
    np.testing.assert_allclose(mesh.extents.max(), 0.3115, atol=1e-4)
    points, labels = load_labelled_points(STARS / "Hammer" / "point-cloud.ply")
    assert points.shape == (2000, 3) and set(np.unique(labels)) == {0, 1, 2}
    # The labelled cloud (metres) and the mesh (millimetres) share a frame after scaling.
    np.testing.assert_allclose(points.min(axis=0), mesh.bounds[0], atol=2e-3)
    with pytest.warns(UnitsWarning, match=r"units='mm'"):
        load_points(STARS / "Hammer" / "mesh.ply")
