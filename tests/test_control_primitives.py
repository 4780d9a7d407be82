"""Building primitives and tool tests in the robosuite scenes: pick, attach (engage / refuse), strike, lift,
scoop. The end-to-end ones are marked slow."""

import numpy as np
import pytest

import toolmacgyver  # noqa: F401  (registers the environments)
from toolmacgyver.errors import InputError

control = pytest.importorskip("toolmacgyver.control")
from toolmacgyver.control import Arm, Status, attach, make_env, pick  # noqa: E402
from toolmacgyver.tasks.hammer.motion import strike  # noqa: E402
from toolmacgyver.tasks.spatula.motion import slide_and_lift  # noqa: E402
from toolmacgyver.tasks.spoon.motion import scoop  # noqa: E402

#: A pick lifts the part at least this high [m] (it is asked for 8 cm).
PICK_RISE = 0.05


def _magnet(env, part: str, index: int):
    """World position (3,) and outward axis (3,) of a part's magnet."""
    model, data = env.sim.model._model, env.sim.data._data
    site = model.site(f"part_{part}_magnet{index}").id
    return data.site_xpos[site].copy(), data.site_xmat[site].reshape(3, 3)[:, 2].copy()


def _engaged(env, a: str, b: str) -> bool:
    return (a, b) in env.magnets.connected_parts() or (b, a) in env.magnets.connected_parts()


def _build(env, handle: str, handle_magnet: int, head: str, head_magnet: int):
    arm = Arm(env)
    picked = pick(env, handle, arm=arm)
    assert picked.ok, picked.reason
    point, axis = _magnet(env, head, head_magnet)
    return arm, attach(env, handle, handle_magnet, head, point, axis, arm=arm)


@pytest.fixture(scope="module")
def hammer():
    env = make_env("ToolConstructionHammer", "Panda", seed=0)
    yield env
    env.close()


@pytest.mark.parametrize("robot", ["Panda", "Sawyer"])
def test_pick_lifts_the_part_with_the_grasp_assist_engaged(robot):
    env = make_env("ToolConstructionHammer", robot, seed=0)
    try:
        env.reset()
        start = env.part_pose("B")[0][2]
        result = pick(env, "B")
        assert result.ok, result.reason
        assert env.grasp_assist.held == "B"
        assert env.part_pose("B")[0][2] - start >= PICK_RISE
        assert [e["kind"] for e in result.events if e["source"] == "grasp"] == ["grasped"]
        assert result.steps > 0 and result.sim_time == pytest.approx(result.steps * 0.05)
    finally:
        env.close()


def test_pick_failures_are_results_and_bad_arguments_are_errors(hammer):
    hammer.reset()
    wide = pick(hammer, "A")  # 8 cm across its narrowest side: the gripper opens 7.9 cm
    assert wide.status is Status.GRASP_FAILED and not wide.ok and wide.steps == 0
    with pytest.raises(InputError, match="unknown part 'Z'"):
        pick(hammer, "Z")


def test_attach_engages_the_handle_and_the_head(hammer):
    hammer.reset()
    arm, result = _build(hammer, "B", 0, "C", 0)
    assert result.ok, result.reason
    assert result.details["magnets"] == {"B": 0, "C": 0}
    assert _engaged(hammer, "B", "C")
    assert any(e["kind"] == "engaged" and set(e["parts"]) == {"B", "C"} for e in result.events)
    assert arm.held == "B"  # the handle stays in the hand, ready for the test


def test_attach_validation(hammer):
    hammer.reset()
    point, axis = _magnet(hammer, "C", 0)
    not_held = attach(hammer, "B", 0, "C", point, axis)
    assert not_held.status is Status.GRASP_FAILED and not not_held.ok and not_held.steps == 0
    with pytest.raises(InputError, match="unknown part 'Z'"):
        attach(hammer, "Z", 0, "C", point, axis)
    with pytest.raises(InputError, match="both 'B'"):
        attach(hammer, "B", 0, "B", point, axis)
    with pytest.raises(InputError, match="has 1 magnet"):
        attach(hammer, "B", 3, "C", point, axis)
    with pytest.raises(InputError, match="needs its outward axis"):
        attach(hammer, "B", [0.11, 0, 0], "C", point, axis)
    with pytest.raises(InputError, match="target_axis must be a non-zero"):
        attach(hammer, "B", 0, "C", point, [0, 0, 0])


def test_like_poles_are_refused_in_the_spatula():
    env = make_env("ToolConstructionSpatula", "Panda", seed=0)
    try:
        env.reset()
        _, result = _build(env, "B", 0, "D", 1)  # both north
        assert result.status is Status.REFUSED, result.message
        assert any(e["kind"] == "refused" for e in result.events)
        assert not env.magnets.engaged_mask().any()
    finally:
        env.close()


@pytest.mark.slow
@pytest.mark.parametrize("robot", ["Panda", "Sawyer"])
def test_strike_breaks_the_plain_head_and_the_braced_head_drives_the_nail(robot):
    """B+C: the joint lets go. B+D: D's lip takes the blow, the joint holds, the nail goes in (paper, VI).
    Both arms: Sawyer's weaker wrist (9 N m) gets a paced turn and a traced swing, not a different outcome."""
    env = make_env("ToolConstructionHammer", robot, seed=0)
    try:
        outcomes = {}
        for head in ("C", "D"):
            env.reset()
            arm, built = _build(env, "B", 0, head, 0)
            assert built.ok, built.reason
            outcomes[head] = strike(env, "B", arm=arm)
            outcomes[head + "_intact"] = env.tool_intact()
        plain, braced = outcomes["C"], outcomes["D"]
        # The plain head comes off (while the swing turns it over, or on the blow); the braced head holds.
        assert plain.status is Status.BROKE, plain.message
        assert not any(e["kind"] == "broke" for e in braced.events), braced.reason
        assert braced.details["nail_depth"] >= env.fixture.spec.success_depth
        strength = min(m.strength for p in ("B", "D") for m in env.scenario.part(p).magnets)
        assert 0 < max(braced.details["peak_loads"].values()) < strength
        # D's hook bears the blow by contact beside the magnets (the paper: D "provided needed support")
        assert max(braced.details["peak_contacts"].values()) > max(braced.details["peak_loads"].values())
        assert braced.ok and outcomes["D_intact"], (
            braced.reason
        )  # seated softly, nothing broke while building
    finally:
        env.close()


@pytest.mark.slow
@pytest.mark.parametrize("robot", ["Panda", "Sawyer"])
def test_spatula_slides_and_lifts_with_the_blade_attached(robot):
    """C+D: the blade slides under the arched leaf and lifts it, resting on the blade; the joint holds."""
    env = make_env("ToolConstructionSpatula", robot, seed=0)
    try:
        env.reset()
        arm, built = _build(env, "C", 0, "D", 1)
        assert built.ok, built.reason
        result = slide_and_lift(env, "C", arm=arm)
        assert result.ok, result.reason
        assert _engaged(env, "C", "D") and env.tool_intact() and result.details["lifted"]
        assert result.details["on_tool"]
        assert result.details["lettuce_height"] >= env.scenario.fixture.success_height
        strength = min(m.strength for p in ("C", "D") for m in env.scenario.part(p).magnets)
        assert 0 < max(result.details["peak_loads"].values()) < strength
    finally:
        env.close()


@pytest.mark.slow
def test_the_spoon_carries_beans_out_of_the_heap_with_the_scoop_attached():
    """B+D (Panda): the scoop skims the heap, levels and lifts at least ``success_beans`` beans above the
    rim, resting in it; the joint holds."""
    env = make_env("ToolConstructionSpoon", "Panda", seed=0)
    try:
        env.reset()
        arm, built = _build(env, "B", 0, "D", 1)
        assert built.ok, built.reason
        result = scoop(env, "B", arm=arm)
        assert result.ok, result.reason
        assert _engaged(env, "B", "D") and env.tool_intact()
        spec = env.fixture.spec
        assert spec.success_beans <= result.details["beans_carried"] <= result.details["beans_above_rim"]
        strength = min(m.strength for p in ("B", "D") for m in env.scenario.part(p).magnets)
        assert 0 < max(result.details["peak_loads"].values()) < strength
    finally:
        env.close()


def test_two_builds_from_one_seed_are_identical():
    """Explicit randomness: the same seed and the same commands give the same rollout."""
    finals = []
    for _ in range(2):
        env = make_env("ToolConstructionHammer", "Panda", seed=5)
        try:
            env.reset()
            pick(env, "B")
            finals.append(np.array(env.sim.data.qpos))
        finally:
            env.close()
    np.testing.assert_allclose(finals[0], finals[1], atol=1e-9)


def _attach_plan_from(env, arm, handle, grasp_pose, target):
    """The attachment pose :func:`attach` would plan holding ``handle`` as grasped at ``grasp_pose``."""
    from toolmacgyver.control._common import _part_pose
    from toolmacgyver.control.attaching import STANDOFF, _plan_attach_pose, held_attachment

    point, axis = held_attachment(env, handle, 0)
    site_from_part = grasp_pose.inverse().compose(_part_pose(env, handle))
    return _plan_attach_pose(env, arm, handle, site_from_part, point, axis, *target, STANDOFF)


def test_the_handle_is_taken_where_the_attachment_can_be_reached():
    """Spatula, Panda, seed 0: holding C at its middle, no pose puts C's magnet at D's first magnet; the
    planner takes C elsewhere along its length, from where every grasp it offers reaches, and moves nothing."""
    from toolmacgyver.control import plan_grasp, plan_pick_for_attach

    env = make_env("ToolConstructionSpatula", "Panda", seed=0)
    try:
        env.reset()
        arm, target = Arm(env), _magnet(env, "D", 0)
        qpos = env.sim.data._data.qpos.copy()
        middle = next(
            pose
            for pose, approach in plan_grasp(env, "C", current=arm.site_pose).options
            if arm.reach(approach).converged and arm.reach(pose).converged
        )
        assert _attach_plan_from(env, arm, "C", middle, target) is None  # the old way: out of reach
        plan = plan_pick_for_attach(env, "C", 0, *target, arm=arm)
        assert plan.ok, plan.reason
        assert all(_attach_plan_from(env, arm, "C", pose, target) is not None for pose, _ in plan.options)
        np.testing.assert_array_equal(env.sim.data._data.qpos, qpos)  # planning only
        far = plan_pick_for_attach(env, "C", 0, target[0] + [2.0, 0, 0], target[1], arm=arm)
        assert far.status is Status.UNREACHABLE and far.reason.startswith("from none of"), far.message
    finally:
        env.close()


def test_a_part_that_cannot_be_held_is_a_planning_result(hammer):
    from toolmacgyver.control import plan_pick_for_attach

    hammer.reset()
    plan = plan_pick_for_attach(hammer, "A", 0, *_magnet(hammer, "D", 0))
    assert plan.status is Status.GRASP_FAILED and plan.reason.startswith("part A is 8.0 cm wide"), (
        plan.message
    )


@pytest.mark.slow
def test_the_planned_grasp_makes_the_attachment_that_the_middle_grasp_could_not():
    from toolmacgyver.control import plan_pick_for_attach

    env = make_env("ToolConstructionSpatula", "Panda", seed=0)
    try:
        env.reset()
        arm, (point, axis) = Arm(env), _magnet(env, "D", 0)
        plan = plan_pick_for_attach(env, "C", 0, point, axis, arm=arm)
        picked = pick(env, "C", grasp=plan, arm=arm)
        assert picked.ok, picked.reason
        joined = attach(env, "C", 0, "D", point, axis, arm=arm)
        assert joined.ok and _engaged(env, "C", "D"), joined.reason
    finally:
        env.close()
