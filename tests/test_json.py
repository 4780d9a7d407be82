"""The one JSON serialiser of the logs (toolmacgyver._json): what it turns into what, and that its output parses."""

import dataclasses
import enum
import json
import math
from pathlib import Path

import numpy as np
import pytest

from toolmacgyver._json import dumps, dumps_line, json_float, jsonable

#: Random plain structures drawn per test.
SAMPLES = 200


def _plain(rng: np.random.Generator, depth: int = 0):
    """A random structure of what JSON holds itself: dicts with str keys, lists, str, int, finite float, bool."""
    kind = rng.integers(0, 7 if depth < 3 else 5)
    if kind == 0:
        return int(rng.integers(-1000, 1000))
    if kind == 1:
        return float(rng.normal() * 10.0 ** rng.integers(-12, 12))
    if kind == 2:
        return bool(rng.integers(0, 2))
    if kind == 3:
        return "".join(rng.choice(list('abcé ∞"\\'), size=int(rng.integers(0, 6))))
    if kind == 4:
        return None
    if kind == 5:
        return [_plain(rng, depth + 1) for _ in range(int(rng.integers(0, 4)))]
    return {f"k{i}": _plain(rng, depth + 1) for i in range(int(rng.integers(0, 4)))}


def test_plain_values_are_written_as_json_dumps_writes_them():
    rng = np.random.default_rng(0)
    for _ in range(SAMPLES):
        value = _plain(rng)
        assert dumps(value) == json.dumps(value)
        assert dumps(value, indent=2) == json.dumps(value, indent=2)


def test_jsonable_is_idempotent_and_its_output_parses_back_to_itself():
    rng = np.random.default_rng(1)
    for _ in range(SAMPLES):
        value = {"plain": _plain(rng), "array": rng.normal(size=(2, 3)), "inf": -math.inf, "nan": np.nan}
        once = jsonable(value)
        assert jsonable(once) == once
        assert json.loads(dumps(value)) == once


@pytest.mark.parametrize(
    ("value", "expected"),
    [
        (math.inf, "inf"),
        (-math.inf, "-inf"),
        (math.nan, "nan"),
        (np.float32(0.5), 0.5),
        (np.int64(3), 3),
        (np.bool_(True), True),
        (np.array([[1.0, np.inf], [np.nan, 2.0]]), [[1.0, "inf"], ["nan", 2.0]]),
        ((1, (2.0, "a")), [1, [2.0, "a"]]),
        ({1: "a", ("B", 0): 2.5}, {"1": "a", "('B', 0)": 2.5}),
        (Path("logs/build") / "attempts.jsonl", "logs/build/attempts.jsonl"),
    ],
)
def test_what_json_cannot_hold_becomes_what_it_can(value, expected):
    assert jsonable(value) == expected


def test_json_float_writes_nan_as_asked_and_keeps_finite_values():
    assert json_float(math.nan, nan=None) is None and json_float(math.nan) == "nan"
    assert json_float(np.float64(-0.0)) == 0.0 and json_float(7) == 7.0 and isinstance(json_float(7), float)


class Colour(enum.Enum):
    RED = "red"
    LEVEL = 2


@dataclasses.dataclass(frozen=True)
class Plain:
    name: str
    position: np.ndarray
    colour: Colour = Colour.RED


@dataclasses.dataclass(frozen=True)
class OwnDict:
    load: float

    def to_dict(self):
        return {"load_N": self.load}


def test_enums_dataclasses_and_their_own_to_dict():
    assert jsonable(Colour.LEVEL) == 2
    assert jsonable(Plain("B", np.array([0.0, np.inf, 1.0]))) == {
        "name": "B",
        "position": [0.0, "inf", 1.0],
        "colour": "red",
    }
    assert jsonable([OwnDict(math.inf)]) == [{"load_N": "inf"}]
    assert jsonable(Plain) is Plain  # a class is not an instance


def test_dumps_line_appends_one_flushed_line(tmp_path):
    path = tmp_path / "attempts.jsonl"
    with path.open("a") as log:
        dumps_line(log, {"index": 0, "e_const": math.inf, "point": np.zeros(3)})
        assert (
            path.read_text() == '{"index": 0, "e_const": "inf", "point": [0.0, 0.0, 0.0]}\n'
        )  # before close
        dumps_line(log, [1, 2])
    assert [json.loads(line) for line in path.read_text().splitlines()][1] == [1, 2]


def test_an_object_json_cannot_write_is_still_an_error():
    with pytest.raises(TypeError):
        dumps({"x": object()})
