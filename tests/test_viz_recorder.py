"""The Recorder on a real (short) robosuite run, runs that fail half-way, and the --record / view commands."""

import json
import os
import subprocess
import sys
import textwrap
from pathlib import Path
from types import SimpleNamespace

import mujoco
import numpy as np
import pytest
from PIL import Image

from toolmacgyver.cli import main
from toolmacgyver.errors import InputError
from toolmacgyver.viz import Recorder, column_values, count_frames, read_recording

#: Frames of the real-env run: steps before the reset, steps after, a video frame every VIDEO_EVERY steps.
STEPS_BEFORE, STEPS_AFTER, VIDEO_EVERY = 6, 12, 3
#: Body poses per second of sim time: every other step of the 20 Hz controller.
POSE_RATE = 10.0
#: Logged sim times equal the sampling slots k / POSE_RATE up to the simulator's rounding [s].
TIME_TOL = 1e-6
FRAME_SIZE = (96, 72)
#: A logged body pose equals the simulator's to float32 precision [m].
POSITION_TOL = 1e-5


def _attempt(index, parts, success, reason):
    return SimpleNamespace(
        index=index,
        construction=tuple(parts),
        rank=index,
        plan=0,
        e_const=1.5 + index,
        attachment={},
        success=success,
        reason=reason,
        stages=[{"stage": "pick", "ok": success, "reason": reason, "steps": STEPS_AFTER, "sim_time": 0.6}],
        events=[],
        peak_loads={},
        seconds={"total": 1.0},
    )


@pytest.fixture(scope="module")
def recorded(tmp_path_factory):
    """Perceive and rank the hammer scene, then one attempt: a few steps, a reset, a few more steps."""
    import robosuite

    from toolmacgyver import planner
    from toolmacgyver.build import known_attachments, reference_components
    from toolmacgyver.sim.perception import perceive

    folder = tmp_path_factory.mktemp("run")
    env = robosuite.make("ToolConstructionHammer", robots="Panda", seed=0)
    try:
        env.reset()
        rng = np.random.default_rng(0)
        period = 1.0 / env.control_freq
        recorder = Recorder(
            folder / "recording.rrd",
            video=folder / "attempts.mp4",
            pose_rate=POSE_RATE,
            video_every=VIDEO_EVERY,
            frame_size=FRAME_SIZE,
        )
        with recorder:
            seen = perceive(env, rng=rng)
            recorder.on_perception(env, seen)
            ranking = planner.rank(
                reference_components(env.scenario, rng=rng),
                seen.clouds,
                attachments=known_attachments(env),
                rng=0,
            )
            recorder.on_ranking(ranking)
            recorder.on_attempt_start(0, ranking[0])
            action = np.zeros(env.action_dim)
            for _ in range(STEPS_BEFORE):
                env.step(action)
            env.reset()  # the simulator's clock restarts
            for _ in range(STEPS_AFTER):
                env.step(action)
            recorder.on_attempt(_attempt(0, ranking[0].parts, False, "strike: broke"))
        final = {
            name: env.sim.data.body_xpos[env.sim.model.body_name2id(name)].copy()
            for name in ("robot0_link7",)
        }
        assert env.step_callbacks == []  # the recorder let go of the environment
    finally:
        env.close()
    return SimpleNamespace(
        outputs=recorder.outputs,
        seen=seen,
        ranking=ranking,
        final=final,
        env_parts=list(seen.clouds),
        sim_seconds=(STEPS_BEFORE + STEPS_AFTER) * period,
    )


def test_recording_of_a_real_run_has_scene_clouds_sqs_and_the_attempt(recorded):
    outputs = recorded.outputs
    contents = read_recording(outputs.recording)
    assert any(p.startswith("/world/scene/robot0_link") for p in contents.entities)
    assert "/world/cameras/overhead/rgb" in contents.entities
    clouds = [p for p in contents.children("world/parts") if f"/world/parts/{p}/cloud" in contents.entities]
    sqs = [p for p in contents.children("world/parts") if f"/world/parts/{p}/sq/mesh" in contents.entities]
    assert clouds == sorted(recorded.seen.clouds) and sqs == sorted(recorded.ranking.part_names)
    outcomes = [t for t in contents.texts["/log/attempts"] if "FAILED" in t or "SUCCESS" in t]
    assert len(outcomes) == 1 and "strike: broke" in outcomes[0]
    assert contents.blueprints >= 1
    assert outputs.size_bytes < 50e6


def test_poses_are_sampled_at_a_fixed_rate_of_sim_time_that_runs_on_across_the_reset(recorded):
    poses = column_values(
        recorded.outputs.recording, "world/scene/robot0_link7", "Transform3D:translation", timeline="sim_time"
    )
    times = np.array([t.total_seconds() for t, _ in poses])
    # one pose at perception (t = 0), then one in every 1 / POSE_RATE of sim time, the reset included
    slots = np.arange(int(np.floor(recorded.sim_seconds * POSE_RATE + TIME_TOL)) + 1) / POSE_RATE
    assert len(slots) < STEPS_BEFORE + STEPS_AFTER  # fewer samples than steps: the rate is what decides
    np.testing.assert_allclose(times, slots, atol=TIME_TOL)
    assert recorded.outputs.scene_frames == len(slots)
    np.testing.assert_allclose(poses[-1][1][0], recorded.final["robot0_link7"], atol=POSITION_TOL)
    by_attempt = column_values(
        recorded.outputs.recording, "world/scene/robot0_link7", "Transform3D:translation", timeline="attempt"
    )
    assert sorted({t for t, _ in by_attempt}) == [0, 1]  # at perception, then in attempt 1


def test_video_and_contact_sheet_of_a_real_run(recorded):
    outputs = recorded.outputs
    assert outputs.video_frames == (STEPS_BEFORE + STEPS_AFTER) // VIDEO_EVERY
    assert count_frames(outputs.video) == outputs.video_frames
    with Image.open(outputs.contact_sheet) as sheet:
        width, height = sheet.size  # one attempt, first | last, under its caption (wrapped: 14 px a line)
        assert width == 2 * FRAME_SIZE[0] and height >= FRAME_SIZE[1] + 22
        assert (height - FRAME_SIZE[1] - 22) % 14 == 0
    assert outputs.contact_sheet.parent == outputs.recording.parent


def test_a_run_that_raises_half_way_leaves_a_readable_recording(tmp_path, recorded):
    path = tmp_path / "broken.rrd"
    with pytest.raises(RuntimeError, match="controller exploded"):
        with Recorder(path, contact_sheet=False) as recorder:
            recorder.on_ranking(recorded.ranking)
            recorder.on_attempt(_attempt(0, recorded.ranking[0].parts, False, "pick: unreachable"))
            raise RuntimeError("controller exploded")
    contents = read_recording(path)
    assert "/ranking/table" in contents.entities
    assert any("run failed: RuntimeError: controller exploded" in t for t in contents.texts["/log/run"])
    assert len([t for t in contents.texts["/log/attempts"] if "FAILED" in t]) == 1


SCENE_XML = """
<mujoco>
  <worldbody>
    <geom name="floor" type="plane" size="1 1 0.1" group="1"/>
    <body name="thing" pos="0 0 0.5">
      <freejoint/>
      <geom name="thing_box" type="box" size="0.05 0.05 0.05" group="1"/>
    </body>
  </worldbody>
</mujoco>
"""
#: Physics steps per environment step (0.002 s each: a 20 Hz controller).
SUBSTEPS = 25


class _Magnets:
    """One magnet pair whose load and engagement the test sets step by step."""

    def __init__(self):
        side = SimpleNamespace
        self.pairs = [SimpleNamespace(a=side(part="A", index=0), b=side(part="B", index=0), strength=8.0)]
        self.load, self.engaged = 0.0, False

    def loads(self, data):
        return np.array([self.load])

    def engaged_mask(self):
        return np.array([self.engaged])


class _SceneEnv:
    """Just what the Recorder follows: a MuJoCo model and data, step callbacks, the magnets."""

    control_freq = 20

    def __init__(self, xml=SCENE_XML):
        self.magnets, self.step_callbacks = _Magnets(), []
        self.hard_reset(xml)

    def hard_reset(self, xml=SCENE_XML):
        self.mj_model = mujoco.MjModel.from_xml_string(xml)
        self.mj_data = mujoco.MjData(self.mj_model)
        mujoco.mj_forward(self.mj_model, self.mj_data)

    def step(self):
        model, data = self.mj_model, self.mj_data
        for _ in range(SUBSTEPS):
            mujoco.mj_step(model, data)
        for callback in list(self.step_callbacks):
            callback(self, {})


def test_magnet_loads_are_peaks_between_samples_and_a_zero_when_a_pair_lets_go(tmp_path):
    path, env = tmp_path / "magnets.rrd", _SceneEnv()
    with Recorder(path, contact_sheet=False, pose_rate=POSE_RATE) as recorder:
        recorder.attach(env)  # a sample at t = 0
        recorder.on_attempt_start(0, SimpleNamespace(parts=("A", "B"), e_const=1.0))
        for step in range(1, 11):  # samples after steps 2, 4, 6, 8, 10 (t = 0.1 ... 0.5 s)
            env.magnets.engaged = 3 <= step <= 6
            env.magnets.load = float(step) if env.magnets.engaged else 0.0
            env.step()
    loads = column_values(path, "metrics/magnets/A0-B0", "Scalars:scalars", timeline="sim_time")
    # engaged in steps 3-6: the peaks of steps 3-4 and 5-6, then one 0 when it let go; nothing while apart
    assert [(round(t.total_seconds(), 6), v[0]) for t, v in loads] == [(0.2, 4.0), (0.3, 6.0), (0.4, 0.0)]
    attempts = column_values(path, "metrics/magnets/A0-B0", "Scalars:scalars", timeline="attempt")
    assert [t for t, _ in attempts] == [1, 1, 1]


def test_a_hard_reset_to_the_same_scene_does_not_log_its_geometry_again(tmp_path):
    path, env = tmp_path / "rebuilt.rrd", _SceneEnv()
    with Recorder(path, contact_sheet=False, pose_rate=POSE_RATE) as recorder:
        recorder.attach(env)
        for _ in range(4):
            env.step()
        env.hard_reset()  # a new model with the same geoms
        for _ in range(4):
            env.step()
        env.hard_reset(SCENE_XML.replace('size="0.05 0.05 0.05"', 'size="0.05 0.05 0.2"'))  # a taller box
        for _ in range(4):
            env.step()
    boxes = column_values(path, "world/scene/thing/thing_box", "Boxes3D:half_sizes")
    assert [v[0][2] for _, v in boxes] == pytest.approx(
        [0.05, 0.2]
    )  # logged at the start and when it changed
    poses = column_values(path, "world/scene/thing", "Transform3D:translation", timeline="sim_time")
    times = np.array([t.total_seconds() for t, _ in poses])
    np.testing.assert_allclose(times, np.arange(7) / POSE_RATE, atol=TIME_TOL)  # 0, then 12 steps = 0.6 s
    assert recorder.outputs.scene_frames == len(poses)


KILLED = """
import os, sys
from types import SimpleNamespace
from toolmacgyver.viz import Recorder
recorder = Recorder(sys.argv[1], contact_sheet=False)
for k in range(2):
    recorder.on_attempt(SimpleNamespace(index=k, construction=("B", "C"), rank=k, plan=0, e_const=1.0, attachment={},
        success=False, reason="broke", stages=[], events=[], peak_loads={}, seconds={}))
os._exit(3)  # killed: no close, no footer
"""


def test_a_killed_run_keeps_every_checkpointed_attempt(tmp_path):
    path = tmp_path / "killed.rrd"
    result = subprocess.run(
        [sys.executable, "-c", textwrap.dedent(KILLED), str(path)],
        capture_output=True,
        text=True,
        timeout=120,
        env={**os.environ, "OPENBLAS_NUM_THREADS": "1"},
    )
    assert result.returncode == 3, result.stderr
    contents = read_recording(path)
    assert len([t for t in contents.texts["/log/attempts"] if "FAILED" in t]) == 2


def test_recorder_validates_its_arguments(tmp_path):
    with pytest.raises(InputError, match="pose_rate"):
        Recorder(tmp_path / "a.rrd", pose_rate=0)
    with pytest.raises(InputError, match="video_every"):
        Recorder(tmp_path / "a.rrd", video_every=0)
    with pytest.raises(InputError, match="video must end in"):
        Recorder(tmp_path / "b.rrd", video=tmp_path / "b.mov")


def test_spawn_without_a_display_is_a_note_not_a_failure(tmp_path, monkeypatch):
    for name in ("DISPLAY", "WAYLAND_DISPLAY", "WAYLAND_SOCKET"):
        monkeypatch.delenv(name, raising=False)
    recorder = Recorder(tmp_path / "c.rrd", spawn=True)
    outputs = recorder.close()
    if sys.platform.startswith("linux"):
        assert any("no live viewer" in note for note in outputs.notes)
    assert outputs.recording.exists()


@pytest.fixture
def part_files(tmp_path):
    from toolmacgyver.tools import make_tool

    tool, rng = make_tool("hammer"), np.random.default_rng(0)
    for i, name in enumerate(("handle", "head")):
        np.save(tmp_path / f"{name}.npy", tool.component_points(i, 800, rng) + np.array([0.3 * i, 0.0, 0.0]))
    rod = tool.component_points(0, 800, rng) * np.array([1.0, 1.0, 0.5]) + np.array([0.0, 0.3, 0.0])
    np.save(tmp_path / "rod.npy", rod)
    return [str(tmp_path / f"{name}.npy") for name in ("handle", "head", "rod")]


def test_fit_rank_and_segment_write_recordings_that_view_summarises(
    tmp_path, part_files, capsys, monkeypatch
):
    ranked = tmp_path / "rank.rrd"
    assert main(["rank", "--reference", "hammer", "--parts", *part_files, "--record", str(ranked)]) == 0
    contents = read_recording(ranked)
    for name in ("handle", "head", "rod"):
        assert (
            f"/world/parts/{name}/cloud" in contents.entities
            and f"/world/parts/{name}/sq/mesh" in contents.entities
        )
    assert contents.children("reference/components") == ["0", "1"]
    fitted = tmp_path / "fit.rrd"
    assert main(["fit", part_files[0], "--record", str(fitted)]) == 0
    assert {"/world/fit/cloud", "/world/fit/sq/mesh"} <= set(read_recording(fitted).entities)
    segmented = tmp_path / "segment.rrd"
    assert main(["segment", "hammer", "-m", "2", "--record", str(segmented)]) == 0
    assert read_recording(segmented).children("reference/components") == ["0", "1"]
    capsys.readouterr()
    for name in ("DISPLAY", "WAYLAND_DISPLAY", "WAYLAND_SOCKET"):
        monkeypatch.delenv(name, raising=False)
    assert main(["view", str(ranked)]) == 0
    captured = capsys.readouterr()
    if sys.platform.startswith("linux"):
        assert "cannot open the viewer" in captured.err and "rerun" in captured.err
    assert "handle + head" in captured.out
    assert main(["view", str(Path(tmp_path) / "missing.rrd")]) == 2


@pytest.mark.parametrize(
    ("script", "stem"),
    [("01_fit_superquadric.py", "01_fit"), ("02_segment_reference_tool.py", "02_reference")],
)
def test_the_first_examples_write_their_recording_and_picture(tmp_path, script, stem):
    root = Path(__file__).resolve().parents[1]
    result = subprocess.run(
        [sys.executable, str(root / "examples" / script), "--out", str(tmp_path)],
        capture_output=True,
        text=True,
        timeout=300,
        env={**os.environ, "OPENBLAS_NUM_THREADS": "1"},
    )
    assert result.returncode == 0, result.stderr
    contents = read_recording(tmp_path / f"{stem}.rrd")
    assert contents.entities and (tmp_path / f"{stem}.png").stat().st_size > 0


@pytest.mark.slow
@pytest.mark.long  # 33 s of perceiving and drawing; make test-long
def test_the_ranking_example_draws_a_panel_for_each_of_its_best_constructions(tmp_path):
    from toolmacgyver.viz.ranking_picture import (
        CHART_SIZE,
        HEADER_HEIGHT,
        LEGEND_HEIGHT,
        TITLE_HEIGHT,
        VIEW_SIZE,
    )

    root = Path(__file__).resolve().parents[1]
    result = subprocess.run(
        [sys.executable, str(root / "examples" / "04_rank.py"), "--out", str(tmp_path)],
        capture_output=True,
        text=True,
        timeout=600,
        env={**os.environ, "OPENBLAS_NUM_THREADS": "1"},
    )
    assert result.returncode == 0, result.stderr
    assert "1  B + C" in result.stdout  # the build's first construction at seed 0 (README, the hammer)
    with Image.open(tmp_path / "04_rank.png") as picture:
        width, height = picture.size
    assert width == 3 * VIEW_SIZE[0] + CHART_SIZE[0]
    assert height == TITLE_HEIGHT + 3 * (HEADER_HEIGHT + VIEW_SIZE[1]) + LEGEND_HEIGHT  # SHOWN = 3 panels


def test_build_rejects_no_record_with_recording_options(tmp_path, capsys):
    args = ["build", "hammer", "--out", str(tmp_path), "--no-record", "--video", str(tmp_path / "v.mp4")]
    assert main(args) == 2
    assert "--no-record" in capsys.readouterr().err


@pytest.mark.slow
@pytest.mark.long  # a whole build (40 s): make test-long; test_recording_of_a_real_run covers the contents
def test_build_writes_its_recording_by_default(tmp_path, capsys):
    status = main(["build", "hammer", "--max-attempts", "1", "--out", str(tmp_path), "--json"])
    assert status in (0, 1)  # 1: the attempt did not pass the test, which is a result
    summary = json.loads(capsys.readouterr().out)
    assert summary["recording"] == str(tmp_path / "recording.rrd")
    contents = read_recording(tmp_path / "recording.rrd")
    outcomes = [t for t in contents.texts["/log/attempts"] if "FAILED" in t or "SUCCESS" in t]
    assert len(outcomes) == len(summary["attempts"]) == 1
    assert contents.children("world/parts") and (tmp_path / "recording.attempts.png").exists()
