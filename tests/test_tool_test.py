"""The test-motion skeleton's control flow, on fakes (the real motions run in test_control_primitives and the
e2e builds): a tool that comes apart while it is lifted is a BROKE result, not a crash; no reachable heading is
UNREACHABLE; the stages run in order and a stage that may be stopped by contact does not fail the test."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

pytest.importorskip("robosuite")
from toolmacgyver.control import tool_test
from toolmacgyver.control.results import MotionResult, Status


class FakeRecord:
    def result(self, status, reason="ok", **details):
        return MotionResult(status, reason, details=details)

    def failure_of(self, cause, context, **details):
        return MotionResult(cause.status, f"{cause.reason} ({context})", details=details)

    def events(self):
        return ()


class FakeArm:
    def __init__(self, reachable=True):
        self.reachable = reachable
        self.steps = 0

    def record(self):
        return FakeRecord()

    def reach(self, pose):
        return SimpleNamespace(converged=self.reachable)

    def step(self, pose, gripper):
        self.steps += 1

    commanded_pose = None


def _env(broke_at=None):
    events = [] if broke_at is None else [SimpleNamespace(kind="broke", load=broke_at, time=1.5)]
    return SimpleNamespace(_check_success=lambda: False, magnets=SimpleNamespace(events=events))


class Recorded(tool_test.ToolTest):
    headings_deg = (0.0, 90.0)

    def __init__(self):
        self.planned, self.ran = [], []

    def prepare(self, env, tool):
        return {"target": np.array([1.0, 0.0, 0.0])}

    def direction(self, env, context):
        return np.array([1.0, 0.0, 0.0])

    def plan(self, env, tool, heading, context, option=None):
        self.planned.append(np.round(heading, 6).tolist())
        return [
            tool_test.Stage("press", pose="press", contact_ok=True),
            tool_test.Stage("lift", pose="lift"),
        ]

    def measure(self, env, plan, context):
        return {"measured": True}

    def missed(self, env, details):
        return "nothing happened"


@pytest.fixture
def fakes(monkeypatch):
    state = {"parts": ["B", "C"], "intact": True}
    monkeypatch.setattr(tool_test, "take_up", lambda env, arm, handle, record: None)
    monkeypatch.setattr(tool_test, "tool_parts", lambda env, handle: list(state["parts"]))
    monkeypatch.setattr(tool_test, "intact", lambda env, handle: state["intact"])

    def held_tool(env, arm, handle):
        heads = [p for p in state["parts"] if p != handle]
        np.vstack([np.zeros((1, 3)) for _ in heads])  # as the real one: no heads, no geometry (ValueError)
        return SimpleNamespace(handle=handle)

    monkeypatch.setattr(tool_test, "HeldTool", held_tool)

    class FakePeaks:
        def __init__(self, env):
            self.contacts = {"B0-C0": 0.5}

        def finish(self):
            return {"B0-C0": 1.0}

    monkeypatch.setattr(tool_test, "PeakLoads", FakePeaks)
    return state


def test_a_tool_that_comes_apart_while_lifted_is_broke_not_a_crash(fakes):
    fakes.update(parts=["B"], intact=False)
    result = tool_test.run_tool_test(Recorded(), _env(broke_at=10.4), "B", arm=FakeArm())
    assert result.status is Status.BROKE and "10.4 N" in result.reason


def test_no_reachable_heading_is_unreachable_after_trying_each(fakes):
    test = Recorded()
    result = tool_test.run_tool_test(test, _env(), "B", arm=FakeArm(reachable=False))
    assert result.status is Status.UNREACHABLE and result.reason == test.unreachable
    assert test.planned == [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]  # the headings turn the direction about z


def test_stages_run_in_order_and_a_contact_stop_is_accepted_where_allowed(fakes, monkeypatch):
    ran = []

    def run(stage, env, arm):
        ran.append(stage.name)
        return MotionResult(Status.BLOCKED, "a contact") if stage.name == "press" else MotionResult(Status.OK)

    monkeypatch.setattr(tool_test.Stage, "run", run)
    arm = FakeArm()
    result = tool_test.run_tool_test(Recorded(), _env(), "B", arm=arm)
    assert ran == ["press", "lift"] and arm.steps == tool_test.SETTLE_STEPS
    assert result.status is Status.MISSED and result.reason == "nothing happened"
    assert result.details["measured"] and result.details["peak_loads"] == {"B0-C0": 1.0}
    assert result.details["press_ok"] is False  # the stopped stage is reported


def test_a_required_stage_that_fails_stops_the_test_with_its_status(fakes, monkeypatch):
    def run(stage, env, arm):
        return (
            MotionResult(Status.UNREACHABLE, "IK left 30 mm")
            if stage.name == "lift"
            else MotionResult(Status.OK)
        )

    monkeypatch.setattr(tool_test.Stage, "run", run)
    result = tool_test.run_tool_test(Recorded(), _env(), "B", arm=FakeArm())
    assert result.status is Status.UNREACHABLE and result.reason == "IK left 30 mm (during lift)"
