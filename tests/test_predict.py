"""The prediction (toolmacgyver.predict): the imagined tool, its solids, and each task's imagined test."""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest

from toolmacgyver.build import BuildOptions
from toolmacgyver.errors import InputError
from toolmacgyver.planner import Attachment
from toolmacgyver.predict import DEFAULT_DENSITY, imagine, predict
from toolmacgyver.predict.tool import COLUMN_CELL, columns, static_joint_load
from toolmacgyver.tasks import get_task
from toolmacgyver.tasks.hammer import NailSpec
from toolmacgyver.tasks.spatula import LettuceSpec
from toolmacgyver.tasks.spoon import BowlSpec
from toolmacgyver.tasks.spoon.predict import cup_volume

TABLE = 0.8  # m, the table top in the clouds' world frame
POINT_SPACING = 0.0015  # m between sampled surface points
VOLUME_RTOL = 0.1  # the columns' volume against the true solid's
MATED_TOL = 1e-9  # m
LOAD_RTOL = 1e-9
CUP_RTOL = 0.25  # a dish's imagined cup volume against its true one: the outline's cells are coarse at 5 mm


def _box_cloud(centre, half, spacing=POINT_SPACING) -> np.ndarray:
    """Points on the five faces of a box resting on the table that cameras from above and around see."""
    centre, half = np.asarray(centre, float), np.asarray(half, float)
    points = []
    for axis in range(3):
        for sign in (-1.0, 1.0):
            if axis == 2 and sign < 0:
                continue  # the bottom face lies on the table
            others = [a for a in range(3) if a != axis]
            u = np.arange(-half[others[0]], half[others[0]] + 1e-12, spacing)
            v = np.arange(-half[others[1]], half[others[1]] + 1e-12, spacing)
            uu, vv = np.meshgrid(u, v, indexing="ij")
            face = np.zeros((uu.size, 3))
            face[:, others[0]], face[:, others[1]] = uu.ravel(), vv.ravel()
            face[:, axis] = sign * half[axis]
            points.append(face + centre)
    return np.vstack(points)


def _on_table(x, y, half) -> tuple[np.ndarray, np.ndarray]:
    centre = np.array([x, y, TABLE + half[2]])
    return centre, np.asarray(half, float)


def _construction(parts, magnets=(0, 0)):
    joint = SimpleNamespace(components=(0, 1), attachments=tuple(magnets))
    return SimpleNamespace(parts=tuple(parts), plans=(SimpleNamespace(joints=(joint,)),))


def _hammer_scene(head_rating=10.0, head_polarity="S"):
    """A handle B (22 x 2.4 x 2.4 cm) and a head C (4 x 10 x 4 cm) as the hammer scene has them, with a
    magnet of ``head_rating`` [N] on B's +x end and on C's -x face."""
    b_centre, b_half = _on_table(-0.1, -0.2, (0.11, 0.012, 0.012))
    c_centre, c_half = _on_table(0.15, 0.05, (0.02, 0.05, 0.02))
    clouds = {"B": _box_cloud(b_centre, b_half), "C": _box_cloud(c_centre, c_half)}
    told = {
        "B": [
            Attachment("B", b_centre + np.array([0.11, 0, 0]), np.array([1.0, 0, 0]), "N", head_rating, "B0")
        ],
        "C": [
            Attachment(
                "C",
                c_centre - np.array([0.02, 0, 0]),
                np.array([-1.0, 0, 0]),
                head_polarity,
                head_rating,
                "C0",
            )
        ],
    }
    return clouds, told


def test_columns_of_a_box_cloud_have_the_box_volume():
    centre, half = _on_table(0.0, 0.0, (0.02, 0.05, 0.02))
    _, halves = columns(_box_cloud(centre, half))
    volume = 8.0 * np.prod(halves, axis=1).sum()
    assert volume == pytest.approx(8.0 * np.prod(half), rel=VOLUME_RTOL)


def test_columns_keep_a_concave_outline_open():
    """An L of two boxes: the inside corner, which a convex hull would fill, stays empty."""
    a = _box_cloud(*_on_table(0.0, 0.0, (0.02, 0.05, 0.02)))
    b = _box_cloud(*_on_table(-0.035, -0.0385, (0.015, 0.0115, 0.02)))
    centres, halves = columns(np.vstack([a, b]))
    corner = np.array([-0.035, 0.03, TABLE + 0.01])  # beside the lip, off both boxes
    inside = np.all(np.abs(corner - centres) <= halves, axis=1)
    assert not inside.any()


def test_imagine_brings_the_handle_magnet_onto_the_head_magnet_with_axes_opposed():
    clouds, told = _hammer_scene()
    tool = imagine(_construction("BC"), clouds, told)
    rotation, translation = tool.placed["B"]
    magnet = rotation @ told["B"][0].position + translation
    axis = rotation @ told["B"][0].axis
    assert np.linalg.norm(magnet - told["C"][0].position) < MATED_TOL
    assert axis @ told["C"][0].axis == pytest.approx(-1.0, abs=MATED_TOL)
    assert tool.joint.rating == 10.0 and tool.joint.like_poles is False
    assert tool.mass("C") == pytest.approx(DEFAULT_DENSITY * 0.04 * 0.1 * 0.04, rel=VOLUME_RTOL)


def test_the_grip_is_near_the_handle_free_end():
    clouds, told = _hammer_scene()
    tool = imagine(_construction("BC"), clouds, told)
    points = tool.points["B"]
    ends = points @ tool.handle_axis
    assert tool.grip @ tool.handle_axis == pytest.approx(ends.min() + 0.03, abs=COLUMN_CELL)


def test_imagine_refuses_a_part_without_magnets_or_cloud():
    clouds, told = _hammer_scene()
    with pytest.raises(InputError, match="part without magnets"):
        imagine(_construction("BC", (0, None)), clouds, told)
    with pytest.raises(InputError, match="no perceived cloud of part 'X'"):
        imagine(_construction("BX"), clouds, told)
    with pytest.raises(InputError, match="two-part"):
        imagine(SimpleNamespace(parts=("A", "B", "C")), clouds, told)
    with pytest.raises(InputError, match="told magnets"):
        imagine(_construction("BC"), clouds, None)


def test_like_poles_are_predicted_not_to_join_whatever_the_task():
    clouds, told = _hammer_scene(head_polarity="N")
    fixture = NailSpec(position=(0.0, 0.25))
    prediction = predict(get_task("strike"), fixture, _construction("BC"), clouds, told)
    assert prediction.works is False and prediction.margin == {"like_poles": True}


def test_the_static_joint_load_is_the_weight_plus_its_moment_over_the_magnet_radius():
    clouds, told = _hammer_scene()
    tool = imagine(_construction("BC"), clouds, told)
    centres, halves = tool.solids["C"]
    volumes = 8.0 * np.prod(halves, axis=1)
    lever = (centres * volumes[:, None]).sum(axis=0) / volumes.sum() - tool.joint.point
    weight = 9.81 * tool.mass("C")
    expected = weight + weight * np.hypot(lever[0], lever[1]) / 0.01
    assert static_joint_load(tool) == pytest.approx(expected, rel=LOAD_RTOL)


def test_the_imagined_blow_loads_the_joint_whatever_its_rating_and_breaks_a_weak_one():
    """The imagined blow on the hammer scene's B + C: its peak joint load is above a 10 N magnet's rating
    (the real one lets go at 13.5 N); the rating judges the load, it does not change it."""
    fixture = NailSpec(position=(0.0, 0.25))
    weak = predict(get_task("strike"), fixture, _construction("BC"), *_hammer_scene(10.0))
    strong = predict(get_task("strike"), fixture, _construction("BC"), *_hammer_scene(1000.0))
    assert weak.works is False and weak.margin["ratio"] > 1.0 and "breaks" in weak.reason
    assert strong.margin["ratio"] < 1.0 and "breaks" not in strong.reason
    assert weak.margin["load"] == pytest.approx(strong.margin["load"], rel=LOAD_RTOL)
    assert weak.margin["lever"] == pytest.approx(0.02, abs=COLUMN_CELL)  # aimed mid-face, 2 cm from the joint


def _dish_cloud(radius, depth, rim):
    """The top surface of a round dish on the table: a flat rim ring of width ``rim`` at height ``depth``
    around a flat floor ``depth`` below it, with its outer wall."""
    xs = np.arange(-radius - rim, radius + rim, POINT_SPACING)
    xx, yy = np.meshgrid(xs, xs, indexing="ij")
    r = np.hypot(xx, yy)
    keep = r <= radius + rim
    z = np.where(r <= radius, TABLE + 0.002, TABLE + depth)
    top = np.column_stack([xx[keep], yy[keep], z[keep]])
    angles = np.linspace(0, 2 * np.pi, 400, endpoint=False)
    heights = np.arange(TABLE, TABLE + depth, POINT_SPACING)
    aa, hh = np.meshgrid(angles, heights)
    wall = np.column_stack(
        [(radius + rim) * np.cos(aa).ravel(), (radius + rim) * np.sin(aa).ravel(), hh.ravel()]
    )
    return np.vstack([top, wall])


def test_a_dish_holds_its_inner_volume_and_a_board_none():
    radius, depth = 0.03, 0.015
    volume, _ = cup_volume(*columns(_dish_cloud(radius, depth, 0.006)))
    expected = math.pi * radius**2 * (depth - 0.002)
    assert volume == pytest.approx(expected, rel=CUP_RTOL)
    board, _ = cup_volume(*columns(_box_cloud(*_on_table(0.0, 0.0, (0.04, 0.05, 0.004)))))
    assert board == 0.0


def test_a_dish_scoop_carries_beans_and_a_board_scoop_none():
    bowl = BowlSpec(position=(0.0, 0.3))
    b_centre, b_half = _on_table(-0.15, -0.2, (0.10, 0.008, 0.006))
    dish = _dish_cloud(0.03, 0.015, 0.006) + np.array([0.1, 0.0, 0.0])
    board = _box_cloud(*_on_table(0.1, 0.0, (0.036, 0.036, 0.004)))
    handle_magnet = Attachment("B", b_centre + np.array([0.1, 0, 0]), np.array([1.0, 0, 0]), "N", 8.0)
    for cloud, works in ((dish, True), (board, False)):
        edge = np.array([cloud[:, 0].min(), 0.0, TABLE + 0.004])
        told = {"B": [handle_magnet], "D": [Attachment("D", edge, np.array([-1.0, 0, 0]), "S", 8.0)]}
        clouds = {"B": _box_cloud(b_centre, b_half), "D": cloud}
        prediction = predict(get_task("scoop"), bowl, _construction("BD"), clouds, told)
        assert prediction.works is works, prediction.reason
        assert (prediction.margin["beans"] >= bowl.success_beans) is works


def test_a_thick_blade_is_predicted_not_to_slide_under_the_leaf():
    lettuce = LettuceSpec(position=(0.0, 0.3))
    b_centre, b_half = _on_table(-0.15, -0.2, (0.09, 0.012, 0.008))
    told_b = Attachment("B", b_centre + np.array([0.09, 0, 0]), np.array([1.0, 0, 0]), "N", 8.0)
    for thickness, works in ((0.002, True), (0.02, False)):
        centre, half = _on_table(0.1, 0.0, (0.04, 0.05, thickness))
        told = {
            "B": [told_b],
            "D": [Attachment("D", centre - np.array([0.04, 0, 0]), np.array([-1.0, 0, 0]), "S", 8.0)],
        }
        clouds = {"B": _box_cloud(b_centre, b_half), "D": _box_cloud(centre, half)}
        prediction = predict(get_task("lift"), lettuce, _construction("BD"), clouds, told)
        assert prediction.works is works, prediction.reason


def test_a_task_without_a_predictor_predicts_nothing():
    clouds, told = _hammer_scene()
    task = get_task("pull")
    assert task.predict is None
    prediction = predict(task, None, _construction("BC"), clouds, told)
    assert prediction.works is None and prediction.label == "?"


@pytest.mark.parametrize(
    ("works", "margin", "priority"),
    [
        (True, {"ratio": 0.2}, 0),
        (True, {"ratio": 0.97}, 1),  # predicted to hold, but without margin: the ranking decides
        (True, {}, 0),
        (False, {"ratio": 1.4}, 1),  # an imagined failure does not veto
        (None, {}, 1),
        (False, {"like_poles": True}, 2),
    ],
)
def test_the_build_moves_only_confident_predictions(works, margin, priority):
    from toolmacgyver.predict import Prediction

    assert Prediction(works, margin).priority == priority


def test_the_build_assumes_the_prediction_default_density():
    assert BuildOptions().density == DEFAULT_DENSITY


@pytest.mark.parametrize("density", [0.0, -600.0, float("nan"), float("inf"), True])
def test_a_density_that_is_not_a_positive_number_is_refused(density):
    with pytest.raises(InputError, match="density must be a positive number"):
        BuildOptions(density=density)


@pytest.mark.parametrize(
    ("given", "mode"), [(True, "order"), (False, "off"), ("log", "log"), ("order", "order")]
)
def test_the_prediction_modes(given, mode):
    assert BuildOptions(predict=given).predict == mode


def test_an_unknown_prediction_mode_is_refused():
    with pytest.raises(InputError, match="predict must be one of off, order, log"):
        BuildOptions(predict="maybe")


def test_the_prediction_needs_known_attachments():
    from toolmacgyver.sweep import SweepCase

    with pytest.raises(InputError, match="the prediction needs known attachments"):
        BuildOptions(attachments="unknown", predict=True)
    with pytest.raises(InputError, match="--predict needs known attachments"):
        SweepCase(scenario="hammer", robot="Panda", attachments="unknown", seed=0, predict="log")


def test_the_build_tries_confident_predictions_first_and_like_poles_last_but_before_no_magnets():
    from toolmacgyver.build.loop import by_prediction
    from toolmacgyver.predict import Prediction

    ranked = [SimpleNamespace(e_const=e) for e in (1.0, 2.0, 3.0, 4.0, math.inf)]
    predictions = {
        0: Prediction(False, {"like_poles": True}),
        1: Prediction(False, {"ratio": 1.4}),
        2: Prediction(True, {"ratio": 0.3}),
        3: Prediction(None),
    }
    order = [i for i, _ in by_prediction(list(enumerate(ranked)), predictions)]
    assert order == [2, 1, 3, 0, 4]
