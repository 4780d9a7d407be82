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


@pytest.mark.parametrize("size", [2e-3, 8e3])  # 2 mm and 8 km across: implausible in every unit
def test_a_cloud_implausible_in_every_unit_is_one_warning_in_rank_and_segment(tmp_path, capsys, size):
    """Was an IndexError; now a warning line naming the file, and the command's own answer."""
    path = tmp_path / "odd.npy"
    np.save(path, np.random.default_rng(0).uniform(-0.5, 0.5, size=(500, 3)) * size)
    good = tmp_path / "good.npy"
    np.save(good, np.random.default_rng(1).uniform(-1, 1, size=(500, 3)) * [0.02, 0.02, 0.1])
    assert main(["rank", "--reference", "hammer", "--parts", str(path), str(good)]) == 0
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and err.startswith(f"warning: {path}: largest side"), err
    assert main(["segment", str(path)]) == 1  # no table in it: the documented "no part found"
    lines = capsys.readouterr().err.strip().splitlines()
    assert lines[0].startswith(f"warning: {path}: largest side") and "no unit of m, cm, mm" in lines[0]
    assert all(line.startswith("warning: ") and "np.float64" not in line for line in lines), lines


def _spec_with(tmp_path, name: str, parts: str | None = None, magnets: bool = True) -> str:
    from toolmacgyver.scenario import SCENARIO_DIR

    text = (SCENARIO_DIR / "hammer.toml").read_text()
    if not magnets:
        blocks = text.split("[[parts.magnets]]")
        text = blocks[0] + "".join(block[block.index("\n\n") :] for block in blocks[1:])
    if parts is not None:
        head, tail = text.split("[[parts]]", 1)[0], text[text.index("[fixture]") :]
        text = head + parts + tail
    path = tmp_path / f"{name}.toml"
    path.write_text(text)
    return str(path)


def _tiny_parts(n: int) -> str:
    return "".join(
        f'[[parts]]\nid = "P{i}"\ngeometry = "box"\nsize = [0.005, 0.005, 0.005]\ndensity = 600.0\n'
        f"[parts.placement]\nx = [{-0.35 + 0.035 * (i % 20):.3f}, {-0.35 + 0.035 * (i % 20):.3f}]\n"
        f"y = [{-0.35 + 0.035 * (i // 20):.3f}, {-0.35 + 0.035 * (i // 20):.3f}]\n"
        f'[[parts.magnets]]\nposition = [0.005, 0.0, 0.0]\naxis = [1.0, 0.0, 0.0]\npolarity = "{"NS"[i % 2]}"\n'
        "strength = 10.0\n\n"
        for i in range(n)
    )


@pytest.mark.parametrize(
    ("kind", "fragment"),
    [("no_magnets", "(no part has a magnet)"), ("400_parts", "got 400 parts, more than this release builds")],
)
def test_build_refuses_a_scene_it_cannot_build_up_front(tmp_path, capsys, kind, fragment):
    """Not 0 attempts and exit 1 in silence, not a hang: one line before robosuite starts."""
    import time

    path = _spec_with(tmp_path, kind, parts=_tiny_parts(400) if kind == "400_parts" else None, magnets=False)
    start = time.monotonic()
    assert main(["build", path, "--no-record", "--out", str(tmp_path / "out")]) == 2
    assert time.monotonic() - start < 10
    err = _one_line_error(capsys)
    assert fragment in err and f"{path}:" in err and ": parts: " in err and "allowed:" in err, err


@pytest.mark.parametrize("command", ["fit", "segment", "rank"])
@pytest.mark.parametrize("where", ["folder", "inside a file", "not .rrd"])
def test_a_recording_path_that_cannot_be_written_is_refused_before_the_work(tmp_path, capsys, command, where):
    cloud = tmp_path / "stick.npy"
    np.save(cloud, np.random.default_rng(0).uniform(-1, 1, size=(300, 3)) * [0.02, 0.02, 0.1])
    (tmp_path / "afile").write_text("")
    (tmp_path / "run.rrd").mkdir()
    record = {"folder": "run.rrd", "inside a file": "afile/run.rrd", "not .rrd": "run.txt"}[where]
    argv = {"fit": ["fit", str(cloud)], "segment": ["segment", str(cloud)]}.get(
        command, ["rank", "--reference", "hammer", "--parts", str(cloud), str(tmp_path / "afile")]
    )  # rank's second part is not even read: the path is checked first
    assert main([*argv, "--record", str(tmp_path / record)]) == 2
    err = _one_line_error(capsys)
    expected = {"folder": "is a folder; give a file path", "inside a file": "is a file, not a folder"}
    assert f"--record {tmp_path / record}" in err and expected.get(where, "give a file ending in .rrd") in err


@pytest.mark.parametrize(("option", "value"), [("--video", "afile/run.mp4"), ("--record", "run.rrd")])
def test_build_refuses_an_output_file_it_cannot_write_before_it_starts(tmp_path, capsys, option, value):
    (tmp_path / "afile").write_text("")
    (tmp_path / "run.rrd").mkdir()
    assert main(["build", "hammer", "--out", str(tmp_path / "out"), option, str(tmp_path / value)]) == 2
    assert f"{option} {tmp_path / value}" in _one_line_error(capsys)


@pytest.mark.parametrize(
    ("argv", "fragment"),
    [
        (["scenarios", "{d}"], "is a folder; allowed: a .toml spec file"),
        (["build", "{d}"], "is a folder; allowed: a .toml spec file"),
        (["view", "{d}", "--summary"], "is a folder, not a recording"),
        (["rank", "--reference", "hammer", "--parts", "{c}", "{c2}", "--attachments", "{d}"], "is a folder"),
    ],
)
def test_a_folder_where_a_file_is_expected_is_named_as_a_folder(tmp_path, capsys, argv, fragment):
    folder = tmp_path / "given.toml"
    folder.mkdir()
    clouds = [tmp_path / "a.npy", tmp_path / "b.npy"]
    for k, cloud in enumerate(clouds):
        np.save(cloud, np.random.default_rng(k).uniform(-1, 1, size=(300, 3)) * [0.02, 0.02, 0.1])
    argv = [arg.format(d=folder, c=clouds[0], c2=clouds[1]) for arg in argv]
    assert main(argv) == 2
    err = _one_line_error(capsys)
    assert fragment in err and "no such file" not in err, err


@pytest.mark.parametrize(
    ("content", "fragment"), [(b"", "the file is empty"), (None, "damaged or truncated")]
)
def test_an_empty_or_truncated_npy_is_one_line(tmp_path, capsys, content, fragment):
    path = tmp_path / "cloud.npy"
    if content is None:
        np.save(path, np.zeros((500, 3)))
        content = path.read_bytes()[:2000]
    path.write_bytes(content)
    assert main(["fit", str(path)]) == 2
    err = _one_line_error(capsys)
    assert str(path) in err and fragment in err
