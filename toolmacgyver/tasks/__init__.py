"""The tool tasks: what a built tool is tested on, one :class:`ToolTask` each, in one registry.

A task owns everything particular to it: the name a scenario gives it (``task = ...`` in the TOML), its
fixture's spec (the ``[fixture]`` table, a frozen, self-checking dataclass), the fixture in the simulation (MJCF
and typed state: :class:`toolmacgyver.sim.fixtures.Fixture`), the test motion the built tool performs, and the
robosuite environment that loads its shipped scenario. Scenario parsing, the environment and the build loop
look tasks up here and know nothing else about them.

A new task is one subpackage (or module) of this package that calls :func:`register` at import, one TOML in
``tasks/``, and its tests: the built-in tasks are found by importing every submodule of this package, and
other packages may add tasks through the ``toolmacgyver.tasks`` entry-point group (each entry point names a
module to import). The simulation pieces are named as ``"module:attribute"`` and imported on first use, so that
reading a scenario never imports robosuite.

Example::

    from toolmacgyver.tasks import get_task
    task = get_task("scoop")          # the spoon's
    task.fixture_spec                 # the [fixture] dataclass
    task.make_fixture(spec.fixture)   # the simulated fixture (imports robosuite)
"""

from __future__ import annotations

import importlib
import pkgutil
import threading
import warnings
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from importlib import metadata
from typing import Any, Protocol

from ..errors import InputError

#: Entry-point group through which other packages add tasks (each entry point: a module to import).
ENTRY_POINT_GROUP = "toolmacgyver.tasks"
#: Names of tasks, fixtures and environments.
TASK_NAME_PATTERN = r"[a-z][a-z0-9_]*"
ENV_NAME_PREFIX = "ToolConstruction"


class FixtureSpec(Protocol):
    """What every task's ``[fixture]`` dataclass provides: ``type`` (the task's fixture type), ``position``
    (2,) [m] on the table relative to its centre, its footprint and its TOML form."""

    type: str
    position: tuple[float, float]

    def footprint(self) -> tuple[Any, Any]:
        """``(lo, hi)`` (2,) [m] of the fixture on the table, relative to its centre."""

    def to_dict(self) -> dict[str, Any]:
        """The ``[fixture]`` table."""


def _resolve(reference: str | Callable, what: str) -> Any:
    if not isinstance(reference, str):
        return reference
    module_name, _, attribute = reference.partition(":")
    module = importlib.import_module(module_name)
    try:
        return getattr(module, attribute)
    except AttributeError:
        raise InputError(f"{what} {reference!r}: module {module_name} has no {attribute!r}") from None


@dataclass(frozen=True, kw_only=True)
class ToolTask:
    """One task of tool construction, as a scenario names it.

    Parameters
    ----------
    name : str
        The scenario's ``task`` (``[a-z][a-z0-9_]*``), e.g. the verb of the test.
    fixture_type : str
        The ``[fixture]`` table's ``type`` this task is tested on.
    fixture_spec : type
        The frozen dataclass of the ``[fixture]`` table (a :class:`FixtureSpec`): its fields are the table's
        keys, its ``__post_init__`` checks them (raising :class:`toolmacgyver.scenario.ScenarioError`).
    fixture : str or type
        The simulated fixture: a :class:`toolmacgyver.sim.fixtures.Fixture` subclass taking the spec, or its
        ``"module:Class"`` (imported on first use).
    test : str or callable
        The test motion, ``test(env, handle_part, *, arm=None) -> MotionResult``, or its ``"module:function"``.
    env_name : str
        The robosuite environment class registered for it (``ToolConstruction<Tool>``).
    scenario : str
        The shipped scenario (a name in ``tasks/``) that environment loads by default.
    summary : str
        One sentence: what is built and how it is tested (the environment's docstring).
    needs_engaged_joint : bool
        Success also needs a magnet joint engaged at the end (so that a part held alone, used as it is, does not
        count as a built tool; e.g. a handle alone can drive a nail).
    unsupported_robots : tuple of (str, str)
        Robots (robosuite names) with a controller config whose builds of this task are known not to work, each
        with what was measured; :func:`toolmacgyver.build.run_build` refuses them before any setup.
    predict : str or callable, optional
        The imagined test, ``predict(tool, fixture_spec) -> Prediction`` on an
        :class:`toolmacgyver.predict.ImaginedTool`, or its ``"module:function"`` (see
        :mod:`toolmacgyver.predict`); None: this task's tools are not predicted.
    """

    name: str
    fixture_type: str
    fixture_spec: type
    fixture: str | type = field(repr=False)
    test: str | Callable = field(repr=False)
    env_name: str
    scenario: str
    summary: str = ""
    needs_engaged_joint: bool = False
    unsupported_robots: tuple[tuple[str, str], ...] = ()
    predict: str | Callable | None = field(default=None, repr=False)

    def __post_init__(self) -> None:
        import re

        for key in ("name", "fixture_type"):
            value = getattr(self, key)
            if not isinstance(value, str) or not re.fullmatch(TASK_NAME_PATTERN, value):
                raise InputError(f"ToolTask.{key} must match {TASK_NAME_PATTERN}, got {value!r}")
        if not isinstance(self.env_name, str) or not re.fullmatch(
            rf"{ENV_NAME_PREFIX}[A-Z]\w*", self.env_name
        ):
            raise InputError(
                f"ToolTask.env_name must be {ENV_NAME_PREFIX}<Name> (a Python class name), got {self.env_name!r}"
            )
        if not isinstance(self.fixture_spec, type):
            raise InputError(f"ToolTask.fixture_spec must be a dataclass type, got {self.fixture_spec!r}")
        for key in ("type", "position"):
            if key not in getattr(self.fixture_spec, "__dataclass_fields__", {}):
                raise InputError(f"ToolTask.fixture_spec {self.fixture_spec.__name__} has no field {key!r}")

    def make_fixture(self, spec: FixtureSpec):
        """The simulated fixture for a scenario's ``[fixture]`` spec (imports the simulation)."""
        return _resolve(self.fixture, f"task {self.name!r}: fixture")(spec)

    def run_test(self, env, handle_part: str, *, arm=None):
        """Run the test motion with the built tool in the hand: a ``MotionResult``."""
        return _resolve(self.test, f"task {self.name!r}: test")(env, handle_part, arm=arm)

    def load_predict(self) -> Callable:
        """The imagined test (see ``predict``), imported on first use."""
        return _resolve(self.predict, f"task {self.name!r}: predict")


class _Registry:
    """Tasks by name, fixture type and environment name; built-ins and entry points loaded on first use."""

    def __init__(self) -> None:
        self._tasks: dict[str, ToolTask] = {}
        self._loaded = False
        self._loading = threading.RLock()
        self._listeners: list[Callable[[ToolTask], None]] = []

    def register(self, task: ToolTask) -> ToolTask:
        if not isinstance(task, ToolTask):
            raise InputError(f"register() takes a ToolTask, got {type(task).__name__}")
        for other in self._tasks.values():
            for key in ("name", "fixture_type", "env_name", "scenario"):
                if getattr(other, key) == getattr(task, key):
                    raise InputError(
                        f"task {task.name!r}: {key} {getattr(task, key)!r} is already registered by task "
                        f"{other.name!r}; each task needs its own"
                    )
        self._tasks[task.name] = task
        for listener in self._listeners:
            listener(task)
        return task

    def on_register(self, listener: Callable[[ToolTask], None]) -> None:
        """Call ``listener(task)`` for every task registered so far and from now on."""
        self._listeners.append(listener)
        for task in self.all():
            listener(task)

    def _load(self) -> None:
        if self._loaded:
            return
        with self._loading:
            if self._loaded:
                return
            self._loaded = True  # before the imports: their register() calls come back here
            for info in pkgutil.iter_modules(__path__):
                if not info.name.startswith("_"):
                    importlib.import_module(f"{__name__}.{info.name}")
            for entry in metadata.entry_points(group=ENTRY_POINT_GROUP):
                try:
                    importlib.import_module(entry.value.partition(":")[0])
                except Exception as error:  # a broken plugin must not take the shipped tasks down with it
                    warnings.warn(
                        f"toolmacgyver: task plugin {entry.name!r} ({entry.value}) failed to load: {error}",
                        stacklevel=2,
                    )

    def all(self) -> tuple[ToolTask, ...]:
        """The registered tasks by name, so that listings do not depend on which module was imported first."""
        self._load()
        return tuple(self._tasks[name] for name in sorted(self._tasks))

    def get(self, name: str) -> ToolTask:
        self._load()
        try:
            return self._tasks[name]
        except (KeyError, TypeError):
            raise InputError(
                f"unknown task {name!r}; the tasks are: {', '.join(sorted(self._tasks))}"
            ) from None

    def for_fixture(self, fixture_type: str) -> ToolTask:
        self._load()
        for task in self._tasks.values():
            if task.fixture_type == fixture_type:
                return task
        known = ", ".join(sorted(t.fixture_type for t in self._tasks.values()))
        raise InputError(f"unknown fixture type {fixture_type!r}; the fixture types are: {known}")

    def __iter__(self) -> Iterator[ToolTask]:
        return iter(self.all())


_REGISTRY = _Registry()


def register(task: ToolTask) -> ToolTask:
    """Add a task; refuses one whose name, fixture type, environment or scenario another task has."""
    return _REGISTRY.register(task)


def get_task(name: str) -> ToolTask:
    """The task a scenario's ``task = name`` means (:class:`toolmacgyver.errors.InputError` lists the names)."""
    return _REGISTRY.get(name)


def task_for_fixture(fixture_type: str) -> ToolTask:
    """The task tested on fixtures of ``fixture_type``."""
    return _REGISTRY.for_fixture(fixture_type)


def all_tasks() -> tuple[ToolTask, ...]:
    """Every registered task, built-ins first, in registration order."""
    return _REGISTRY.all()


def task_names() -> tuple[str, ...]:
    return tuple(task.name for task in all_tasks())


def on_register(listener: Callable[[ToolTask], None]) -> None:
    """Call ``listener(task)`` for each task registered so far and each registered later (the simulation uses
    it to define one robosuite environment per task)."""
    _REGISTRY.on_register(listener)


__all__ = [
    "ENTRY_POINT_GROUP",
    "FixtureSpec",
    "ToolTask",
    "all_tasks",
    "get_task",
    "on_register",
    "register",
    "task_for_fixture",
    "task_names",
]
