"""Videos and contact sheets: frame counts as written, sizes, captions coloured by outcome, validation."""

import mujoco
import numpy as np
import pytest
from PIL import Image

from toolmacgyver.errors import InputError
from toolmacgyver.viz import FrameRenderer, VideoWriter, ViewPoint, contact_sheet, count_frames
from toolmacgyver.viz.colors import FAILURE_COLOR, SUCCESS_COLOR
from toolmacgyver.viz.video import SheetRow

#: Caption bar colours survive PNG exactly.
COLOR_TOL = 0


def _frames(n, width=64, height=48, seed=3):
    rng = np.random.default_rng(seed)
    return [rng.integers(0, 255, (height, width, 3), dtype=np.uint8) for _ in range(n)]


@pytest.mark.parametrize("suffix", [".mp4", ".avi", ".gif"])
def test_a_video_has_the_frames_written(tmp_path, suffix):
    path = tmp_path / f"clip{suffix}"
    writer = VideoWriter(path, fps=10)
    for frame in _frames(7):
        writer.write(frame)
    writer.close()
    assert writer.frames == 7 and count_frames(path) == 7


def test_video_writer_rejects_bad_paths_frames_and_rates(tmp_path):
    with pytest.raises(InputError, match="video must end in"):
        VideoWriter(tmp_path / "clip.mov", fps=10)
    with pytest.raises(InputError, match="fps"):
        VideoWriter(tmp_path / "clip.mp4", fps=0)
    writer = VideoWriter(tmp_path / "clip.gif", fps=10)
    with pytest.raises(InputError, match="uint8"):
        writer.write(np.zeros((48, 64, 3), dtype=np.float32))
    writer.write(_frames(1)[0])
    with pytest.raises(InputError, match="64x48"):
        writer.write(_frames(1, width=32)[0])
    writer.close()


def test_contact_sheet_has_a_row_per_attempt_captioned_by_outcome(tmp_path):
    first, last = _frames(2)
    rows = [
        SheetRow(first, last, "1: B+C FAILED", False),
        SheetRow(first, last, "2: ok", True),
    ]
    path = contact_sheet(rows, tmp_path / "sheet.png", caption_height=20)
    with Image.open(path) as image:
        sheet = np.asarray(image.convert("RGB"))
    assert sheet.shape == (2 * (48 + 20), 2 * 64, 3)
    assert np.abs(sheet[1, -1].astype(int) - FAILURE_COLOR).max() <= COLOR_TOL
    assert np.abs(sheet[68 + 1, -1].astype(int) - SUCCESS_COLOR).max() <= COLOR_TOL
    np.testing.assert_array_equal(
        sheet[68 + 20 + 30, 64 + 40], last[30, 40]
    )  # the last frame, untouched pixel
    with pytest.raises(InputError, match="at least one attempt"):
        contact_sheet([], tmp_path / "empty.png")


def test_a_long_caption_is_wrapped_not_cut(tmp_path):
    """A failure's reason can be long: the caption band grows by a line per wrap and the frames move down."""
    from PIL import ImageDraw

    first, last = _frames(2)
    reason = "attach: unreachable: IK left 36.9 mm / 1.1 deg (stalled after 27 iterations) (during carry)"
    rows = [SheetRow(first, last, reason, False), SheetRow(first, last, "2: ok", True)]
    path = contact_sheet(rows, tmp_path / "sheet.png", caption_height=20)
    with Image.open(path) as image:
        sheet = np.asarray(image.convert("RGB"))
    per_line = int((2 * 64 - 12) // ImageDraw.Draw(Image.new("RGB", (1, 1))).textlength("x"))
    lines = -(-len(reason) // per_line)  # at least this many
    band = sheet.shape[0] - 2 * 48 - 20  # the first row's band: all but the two frames and the second band
    assert band >= 20 + (lines - 1) * 12
    np.testing.assert_array_equal(sheet[band + 30, 64 + 40], last[30, 40])  # the frames sit under the band


MODEL = """
<mujoco><visual><global offwidth="64" offheight="48"/></visual>
  <worldbody><light pos="0 0 2"/><geom type="box" size="0.1 0.1 0.1" rgba="1 0 0 1" group="1"/>
  <camera name="cam" pos="0 -1 0.3" xyaxes="1 0 0 0 0.3 1"/></worldbody></mujoco>
"""


@pytest.mark.parametrize("camera", ["cam", ViewPoint(lookat=(0.0, 0.0, 0.0), distance=1.0)])
def test_frame_renderer_sees_the_scene(camera):
    model = mujoco.MjModel.from_xml_string(MODEL)
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    renderer = FrameRenderer(camera, width=96, height=64)  # larger than the buffer: it is enlarged
    try:
        image = renderer.render(model, data)
    finally:
        renderer.close()
    assert image.shape == (64, 96, 3) and image.dtype == np.uint8
    red = (image[:, :, 0] > 100) & (image[:, :, 1] < 60)
    assert red[32, 48] and red.mean() > 0.02  # the red box is in the middle
    # the model's own buffer settings are back (the environment's cameras make their renderers from them)
    assert (model.vis.global_.offwidth, model.vis.global_.offheight) == (64, 48)
    assert model.vis.quality.offsamples == 4 and model.vis.quality.shadowsize == 4096


#: A supersampled pixel is the mean of its k x k block, up to rounding [8-bit levels].
BOX_FILTER_TOL = 1


def test_a_supersampled_frame_is_the_box_filtered_larger_frame():
    model = mujoco.MjModel.from_xml_string(MODEL)
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    view = ViewPoint(lookat=(0.0, 0.0, 0.0), azimuth=120.0, distance=1.0)
    small, large = (
        FrameRenderer(view, width=48, height=32),
        FrameRenderer(view, width=96, height=64, supersample=1),
    )
    try:
        image, big = small.render(model, data), large.render(model, data)
    finally:
        small.close()
        large.close()
    assert image.shape == (32, 48, 3)
    blocks = big.reshape(32, 2, 48, 2, 3).astype(float).mean(axis=(1, 3))
    assert np.abs(image - blocks).max() <= BOX_FILTER_TOL
    edge = np.ptp(big.reshape(32, 2, 48, 2, 3), axis=(1, 3)).max(axis=2) > 50
    assert edge.any()  # blocks that straddle the box's edge: the filter had something to smooth


def test_frame_renderer_validates_size_and_camera():
    with pytest.raises(InputError, match="width"):
        FrameRenderer(width=8)
    with pytest.raises(InputError, match="camera"):
        FrameRenderer(3)
    with pytest.raises(InputError, match="supersample"):
        FrameRenderer(supersample=0)
    model = mujoco.MjModel.from_xml_string(MODEL)
    renderer = FrameRenderer("nope", width=32, height=32)
    with pytest.raises(InputError, match="'cam'"):
        renderer.render(model, mujoco.MjData(model))


def test_snapshot_frames_the_geometry_on_a_white_background():
    from toolmacgyver.superquadric import Superquadric
    from toolmacgyver.viz import MeshItem, PointsItem, render_snapshot

    mesh = Superquadric.from_params([0.3, 0.2, 0.1], [0.5, 0.5], translation=[5.0, 5.0, 5.0]).to_mesh(16)
    dots = np.random.default_rng(1).normal([5.0, 5.0, 5.0], 0.2, (50, 3))
    image = render_snapshot(
        [MeshItem(mesh.vertices, mesh.faces, (1.0, 0.0, 0.0, 1.0))],
        [PointsItem(dots, (0, 0, 1, 1))],
        width=80,
        height=60,
    )
    assert image.shape == (60, 80, 3)
    red = (image[:, :, 0] > 120) & (image[:, :, 1] < 80) & (image[:, :, 2] < 80)
    assert red[25:35, 35:45].any()  # the SQ is in the middle, wherever it is in the world
    assert (image[0, 0] == 255).all() and (image[-1, -1] == 255).all()
    with pytest.raises(InputError, match="at least one mesh"):
        render_snapshot()
