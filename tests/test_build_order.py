"""The order the build loop tries ranked configurations in: toolmacgyver.build.places.break_ties/held_turn."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pytest

from toolmacgyver.build.places import TIE_E_CONST, AttachPoint, JointPlace, break_ties, held_turn

ANGLE_TOL = 1e-9


@dataclass(frozen=True)
class _Ranked:
    """What break_ties reads of a ranked configuration."""

    parts: tuple[str, ...]
    e_const: float
    name: str


def _place(held_axis, target_axis):
    held = AttachPoint("B", np.zeros(3), np.asarray(held_axis, dtype=float), "held")
    target = AttachPoint("D", np.ones(3), np.asarray(target_axis, dtype=float), "target")
    return (JointPlace(held, target),)


@pytest.mark.parametrize(
    ("held", "target", "turn"),
    [
        ((1.0, 0.0, 0.0), (-1.0, 0.0, 0.0), 0.0),  # already facing each other
        ((1.0, 0.0, 0.0), (1.0, 0.0, 0.0), np.pi),  # the handle must be turned round
        ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), np.pi / 2),
        ((0.0, 0.0, 1.0), (1.0, 0.0, 0.0), 0.0),  # a vertical axis: no turn about the vertical says anything
    ],
)
def test_the_held_turn_is_the_angle_between_the_held_axis_and_the_reversed_target_axis(held, target, turn):
    assert held_turn(None, _place(held, target)) == pytest.approx(turn, abs=ANGLE_TOL)


def test_tied_configurations_of_one_construction_go_the_least_turn_first_and_nothing_else_moves():
    ranking = [
        _Ranked(("B", "D"), 10.00, "B+D/0"),
        _Ranked(("B", "D"), 10.00 + TIE_E_CONST / 2, "B+D/1"),
        _Ranked(("A", "D"), 11.0, "A+D/0"),
        _Ranked(("A", "D"), 11.0 + 2 * TIE_E_CONST, "A+D/1"),  # not a tie: the ranking's order stands
        _Ranked(("C", "D"), 12.0, "C+D/0"),
    ]
    turns = {"B+D/0": np.pi, "B+D/1": 0.0, "A+D/0": np.pi, "A+D/1": 0.0, "C+D/0": 0.0}
    order = break_ties(ranking, lambda c: turns[c.name])
    assert [c.name for _, c in order] == ["B+D/1", "B+D/0", "A+D/0", "A+D/1", "C+D/0"]
    assert [index for index, _ in order] == [1, 0, 2, 3, 4]  # each keeps its rank in the records


def test_a_tie_of_equal_turns_keeps_the_ranking_s_order():
    ranking = [_Ranked(("B", "D"), 10.0, "first"), _Ranked(("B", "D"), 10.0, "second")]
    assert [c.name for _, c in break_ties(ranking, lambda c: 0.0)] == ["first", "second"]
