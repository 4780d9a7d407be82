"""The task registry: one ToolTask per task, refusing duplicates; a new task is added without editing the others.

The e2e check registers a task from this file alone (its fixture spec, simulated fixture and test motion) and
makes, resets and steps its robosuite environment; the source checks are the ones issue 19 asks anyone to run.
"""

from __future__ import annotations

import dataclasses
import re
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest

import toolmacgyver
from toolmacgyver import tasks
from toolmacgyver.errors import InputError
from toolmacgyver.scenario import SCENARIO_DIR, ScenarioError, load_scenario
from toolmacgyver.sim.fixtures import Fixture, add_body, add_solid
from toolmacgyver.tasks import ToolTask, all_tasks, get_task, register, task_for_fixture

PACKAGE = Path(toolmacgyver.__file__).parent
#: The shipped tasks: (task, fixture type, environment, scenario).
SHIPPED = {
    ("strike", "nail", "ToolConstructionHammer", "hammer"),
    ("scoop", "bowl", "ToolConstructionSpoon", "spoon"),
    ("lift", "lettuce", "ToolConstructionSpatula", "spatula"),
}


@pytest.fixture
def registry():
    """The registry as it is, restored after the test (tests register tasks of their own)."""
    saved = dict(tasks._REGISTRY._tasks)
    yield tasks._REGISTRY
    tasks._REGISTRY._tasks.clear()
    tasks._REGISTRY._tasks.update(saved)


# -- the shipped tasks -------------------------------------------------------------------------------------
def test_shipped_tasks_are_registered_with_their_fixture_env_and_scenario():
    found = {(t.name, t.fixture_type, t.env_name, t.scenario) for t in all_tasks()}
    assert SHIPPED <= found
    for name, fixture_type, _, scenario in SHIPPED:
        task = get_task(name)
        assert task_for_fixture(fixture_type) is task
        assert load_scenario(scenario).task == name
        assert isinstance(load_scenario(scenario).fixture, task.fixture_spec)
        assert (SCENARIO_DIR / f"{scenario}.toml").is_file()


def test_every_task_has_a_robosuite_environment_and_a_test_motion():
    from robosuite.environments.base import REGISTERED_ENVS

    for task in all_tasks():
        assert task.env_name in REGISTERED_ENVS, task.env_name
        assert REGISTERED_ENVS[task.env_name].default_scenario == task.scenario
        assert callable(tasks._resolve(task.test, "test"))
        assert issubclass(tasks._resolve(task.fixture, "fixture"), Fixture)


def test_unknown_task_and_fixture_type_list_the_known_ones():
    with pytest.raises(InputError, match=r"unknown task 'hit'.*strike"):
        get_task("hit")
    with pytest.raises(InputError, match=r"unknown fixture type 'anvil'.*nail"):
        task_for_fixture("anvil")


# -- registering -------------------------------------------------------------------------------------------
@dataclass(frozen=True, kw_only=True)
class PadSpec:
    """A test fixture: a flat pad on the table; success when a part rests on it."""

    position: tuple[float, float]
    type: str = "pad"
    half_size: float = 0.03

    def footprint(self):
        return np.subtract(self.position, self.half_size), np.add(self.position, self.half_size)

    def to_dict(self):
        return {"type": self.type, "position": list(self.position), "half_size": self.half_size}


class PadFixture(Fixture):
    """Its simulated fixture, written against the base class the shipped tasks use."""

    def add_to(self, worldbody, table_top):
        s = self.spec
        body = add_body(worldbody, "fixture_pad", (*np.add(table_top[:2], s.position), table_top[2]))
        add_solid(
            body, "fixture_pad_g", "fixture_pad_v", "box", (s.half_size, s.half_size, 0.002), (0, 0, 1, 1)
        )

    def measure(self, data):
        return {"pad_pressed": 0.0}

    def success(self, data):
        return False

    def progress(self, data):
        return 0.0


def _press(env, handle_part, *, arm=None):
    from toolmacgyver.control import MotionResult, Status

    return MotionResult(Status.MISSED, "a test motion that does nothing")


def _pad_task(**changes) -> ToolTask:
    fields = dict(
        name="press_pad",
        fixture_type="pad",
        fixture_spec=PadSpec,
        fixture=PadFixture,
        test=_press,
        env_name="ToolConstructionPadPress",
        scenario="pad_press",
        summary="Press a pad with the built tool (a test task).",
    )
    return ToolTask(**{**fields, **changes})


@pytest.mark.parametrize(
    ("field", "value"),
    [
        ("name", "strike"),
        ("fixture_type", "nail"),
        ("env_name", "ToolConstructionHammer"),
        ("scenario", "hammer"),
    ],
)
def test_register_refuses_a_duplicate_naming_the_field_and_its_owner(registry, field, value):
    with pytest.raises(InputError, match=rf"{field} '{value}' is already registered by task"):
        register(_pad_task(**{field: value}))


@pytest.mark.parametrize(
    ("changes", "fragment"),
    [
        ({"name": "Press Pad"}, "ToolTask.name"),
        ({"fixture_type": ""}, "ToolTask.fixture_type"),
        ({"env_name": "PadPress"}, "ToolTask.env_name"),
        ({"fixture_spec": "PadSpec"}, "ToolTask.fixture_spec"),
        ({"fixture_spec": dataclasses.make_dataclass("NoPosition", [("type", str)])}, "no field 'position'"),
    ],
)
def test_a_malformed_task_is_refused(changes, fragment):
    with pytest.raises(InputError, match=re.escape(fragment)):
        _pad_task(**changes)


def test_register_takes_only_tool_tasks(registry):
    with pytest.raises(InputError, match="takes a ToolTask"):
        register({"name": "press_pad"})


def _pad_scenario(tmp_path: Path) -> Path:
    text = (SCENARIO_DIR / "hammer.toml").read_text()
    fixture = text.index("[fixture]")
    end = text.find("\n[", fixture + 1)
    pad = '[fixture]\ntype = "pad"\nposition = [0.0, 0.25]\nhalf_size = 0.03\n'
    text = text[:fixture] + pad + (text[end:] if end >= 0 else "")
    text = text.replace('task = "strike"', 'task = "press_pad"').replace(
        'name = "hammer"', 'name = "pad_press"'
    )
    path = tmp_path / "pad_press.toml"
    path.write_text(text)
    return path


def test_a_new_task_is_one_registration_away_from_a_robosuite_env(registry, tmp_path):
    import robosuite

    path = _pad_scenario(tmp_path)
    with pytest.raises(ScenarioError, match=r"got .pad.; allowed: .*'nail'"):
        load_scenario(path)
    register(_pad_task(scenario=str(path)))
    spec = load_scenario(path)
    assert isinstance(spec.fixture, PadSpec) and spec.fixture.half_size == pytest.approx(0.03)
    env = robosuite.make("ToolConstructionPadPress", robots="Panda", seed=0)
    try:
        env.reset()
        _, reward, _, info = env.step(np.zeros(env.action_dim))
        assert env.tool_task.name == "press_pad" and env.sim.model.body("fixture_pad") is not None
        assert reward == 0.0 and info["success"] is False
        assert env.tool_task.run_test(env, "B").status.value == "missed"
    finally:
        env.close()


def test_a_fixture_table_of_another_task_is_refused_with_the_pairs(tmp_path):
    text = (SCENARIO_DIR / "hammer.toml").read_text().replace('task = "strike"', 'task = "scoop"')
    path = tmp_path / "wrong_fixture.toml"
    path.write_text(text)
    with pytest.raises(ScenarioError, match=r"'nail' does not test task 'scoop'.*'bowl' for 'scoop'"):
        load_scenario(path)


# -- the checks anyone can run (issue 19) ------------------------------------------------------------------
def _sources(*, outside: str | None = None):
    for path in sorted(PACKAGE.rglob("*.py")):
        if outside is None or outside not in path.relative_to(PACKAGE).parts:
            yield path, path.read_text()


def test_the_hammer_vocabulary_is_only_in_the_hammer_task():
    pattern = re.compile(r"\"strike\"|\"nail\"")
    found = [
        f"{path.relative_to(PACKAGE)}:{n}"
        for path, text in _sources()
        if path.relative_to(PACKAGE).parts[:2] != ("tasks", "hammer")
        for n, line in enumerate(text.splitlines(), 1)
        if pattern.search(line)
    ]
    assert not found, found


def test_reading_a_scenario_imports_neither_robosuite_nor_rerun():
    code = (
        "import sys, toolmacgyver.scenario as s\n"
        "for name in s.scenario_names(): s.load_scenario(name)\n"
        "print('robosuite' in sys.modules or 'rerun' in sys.modules or 'mujoco' in sys.modules)"
    )
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert result.stdout.strip() == "False", result.stderr
