"""``toolmacgyver fit CLOUD_FILE``: reads a cloud file, prints the fit (JSON or human), errors as one line."""

import json

import numpy as np
import pytest
import trimesh

from toolmacgyver.cli import main
from toolmacgyver.superquadric import Superquadric, compare

EXPONENT_TOL = 0.02
SCALE_RTOL = 0.01


@pytest.fixture
def truth() -> Superquadric:
    return Superquadric.from_params(
        (0.03, 0.05, 0.08), (0.5, 1.3), euler_zyx=(0.3, 0.2, -1.0), translation=(0.1, 0.2, 0.3)
    )


def write_ascii_ply(path, points) -> None:
    trimesh.PointCloud(points).export(path, encoding="ascii")


def test_fit_json_holds_the_parameters(tmp_path, truth, capsys):
    path = tmp_path / "cloud.ply"
    write_ascii_ply(path, truth.sample(1500, rng=np.random.default_rng(0)))
    assert main(["fit", str(path), "--json"]) == 0
    record = json.loads(capsys.readouterr().out)
    for key in ("scales", "exponents", "taper", "quat_wxyz", "translation", "residual_mean", "status"):
        assert key in record
    assert record["status"] == "converged"
    fitted = Superquadric.from_dict(record)
    diff = compare(fitted, truth)
    assert diff.shape.max() < EXPONENT_TOL
    assert np.max(diff.scale / truth.canonical().scales) < SCALE_RTOL
    assert record["residual_mean"] < 1e-5  # float32 coordinates in the PLY


def test_fit_reads_millimetres(tmp_path, truth, capsys):
    path = tmp_path / "cloud_mm.ply"
    write_ascii_ply(path, 1000.0 * truth.sample(1500, rng=np.random.default_rng(1)))
    assert main(["fit", str(path), "--units", "mm", "--json"]) == 0
    record = json.loads(capsys.readouterr().out)
    assert np.allclose(sorted(record["scales"]), sorted(truth.scales), rtol=SCALE_RTOL)
    assert np.allclose(record["translation"], truth.translation, atol=1e-4)


def test_fit_prints_a_human_summary(tmp_path, truth, capsys):
    path = tmp_path / "cloud.npy"
    np.save(path, truth.sample(800, rng=np.random.default_rng(2)))
    assert main(["fit", str(path)]) == 0
    out = capsys.readouterr().out
    assert "converged" in out and "scales a1 a2 a3" in out and "quat" not in out.split("rotation wxyz")[0]


def test_fit_reports_bad_files_in_one_line(tmp_path, capsys):
    assert main(["fit", str(tmp_path / "missing.ply")]) == 2
    err = capsys.readouterr().err
    assert err.startswith("toolmacgyver fit: error:") and len(err.strip().splitlines()) == 1
    few = tmp_path / "few.npy"
    np.save(few, 0.1 * np.random.default_rng(3).normal(size=(5, 3)))
    assert main(["fit", str(few)]) == 2
    assert "at least 13" in capsys.readouterr().err
