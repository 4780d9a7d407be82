"""Bad input through the API and the CLI: one clear error naming the value, never a traceback or a silent
wrong answer (issue 18)."""

import json

import numpy as np
import pytest

from toolmacgyver.cli import main
from toolmacgyver.errors import InputError
from toolmacgyver.planner import Attachment, rank
from toolmacgyver.superquadric import fit
from toolmacgyver.tools import make_tool


def _one_line_error(capsys) -> str:
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1, err
    assert "Traceback" not in err
    return err


@pytest.mark.parametrize(
    ("points", "fragment"),
    [
        (np.zeros((20, 3), dtype=complex), "got dtype complex128: a point cloud has no imaginary part"),
        (np.full((20, 3), "1.0"), "got dtype <U3"),
        ([[1j, 0, 0]] * 20, "points must be an (n, 3) array of numbers"),
    ],
)
def test_a_cloud_that_is_not_real_numbers_is_refused(points, fragment):
    with pytest.raises(InputError) as info:
        fit(points)
    assert fragment in str(info.value)


def test_a_cloud_given_as_python_lists_still_fits():
    cloud = np.random.default_rng(0).normal(size=(200, 3))
    from_lists, from_array = fit(cloud.tolist()).superquadric, fit(cloud).superquadric
    assert from_lists.to_dict() == from_array.to_dict()


@pytest.fixture(scope="module")
def hammer_parts():
    tool = make_tool("hammer")
    rng = np.random.default_rng(1)
    reference = [tool.component_points(i, 800, rng) for i in range(2)]
    parts = {"handle": reference[0] + [0.4, 0.0, 0.0], "head": reference[1] + [0.4, 0.2, 0.0]}
    return reference, parts


def test_an_attachment_far_from_its_part_is_refused(hammer_parts):
    reference, parts = hammer_parts
    near = {name: [Attachment(name, points.mean(axis=0))] for name, points in parts.items()}
    assert np.isfinite(rank(reference, parts, attachments=near).best.e_const)
    far = {
        **near,
        "head": [Attachment("head", parts["head"].mean(axis=0) + np.array([5.0, 0.0, 0.0]), name="h1")],
    }
    with pytest.raises(InputError, match=r"attachment h1 of part 'head' lies 5 m from the part's centre"):
        rank(reference, parts, attachments=far)


def _write_parts(folder, parts) -> list[str]:
    paths = []
    for name, points in parts.items():
        np.save(folder / f"{name}.npy", points)
        paths.append(str(folder / f"{name}.npy"))
    return paths


def test_rank_refuses_far_attachments_and_non_utf8_files_in_one_line(tmp_path, hammer_parts, capsys):
    _, parts = hammer_parts
    files = _write_parts(tmp_path, parts)
    far = tmp_path / "far.json"
    far.write_text(json.dumps({"parts": {"handle": [{"position": [5.0, 0.0, 0.0]}]}}))
    assert main(["rank", "--reference", "hammer", "--parts", *files, "--attachments", str(far)]) == 2
    assert "of part 'handle' lies" in _one_line_error(capsys)
    latin = tmp_path / "latin.toml"
    latin.write_bytes('[parts]\nhandle = [{ position = [0.4, 0, 0], name = "gr\xfcn" }]\n'.encode("latin-1"))
    assert main(["rank", "--reference", "hammer", "--parts", *files, "--attachments", str(latin)]) == 2
    err = _one_line_error(capsys)
    assert str(latin) in err and "is not UTF-8 text" in err


def test_all_zero_weights_are_refused_on_the_command_line(tmp_path, hammer_parts, capsys):
    _, parts = hammer_parts
    files = _write_parts(tmp_path, parts)
    assert main(["rank", "--reference", "hammer", "--parts", *files, "--weights", "0,0,0,0"]) == 2
    assert "Weights are all 0" in _one_line_error(capsys)


def test_a_truncated_recording_is_one_line_in_view(tmp_path, capsys):
    import rerun as rr

    path = tmp_path / "run.rrd"
    stream = rr.RecordingStream("toolmacgyver-test", recording_id="truncated")
    stream.save(str(path))
    for k in range(200):
        stream.log("log/run", rr.TextLog(f"line {k} " + "x" * 200))
    stream.flush()
    stream.disconnect()
    data = path.read_bytes()
    cut = tmp_path / "cut.rrd"
    cut.write_bytes(data[: len(data) // 2])
    assert main(["view", str(cut), "--summary"]) == 2
    err = _one_line_error(capsys)
    assert str(cut) in err and "damaged or truncated" in err


def test_an_npz_archive_named_npy_is_one_line(tmp_path, capsys):
    path = tmp_path / "cloud.npy"
    with path.open("wb") as handle:
        np.savez(handle, points=np.zeros((20, 3)))
    assert main(["fit", str(path)]) == 2
    err = _one_line_error(capsys)
    assert "is an .npz archive (arrays points), not one .npy array" in err
