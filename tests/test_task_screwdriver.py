"""The screwdriver task (issue 19): its [fixture] spec's checks, the screw's physics on a bare MuJoCo model, its
registration, and (slow) real builds with both robots in which the top-ranked construction fails for a physical
reason and a lower-ranked one turns the screw."""

from __future__ import annotations

import xml.etree.ElementTree as ET

import mujoco
import numpy as np
import pytest

from toolmacgyver.scenario import Scenario, ScenarioError, load_scenario
from toolmacgyver.tasks import get_task, task_for_fixture

#: The [fixture] dataclass, through the registry: importing ``toolmacgyver.tasks.screwdriver`` here would
#: register it before the registry loads the built-in tasks, changing their order (which error messages list).
ScrewSpec = get_task("turn").fixture_spec

#: Where the bare-model screw stands (table top at the origin) and how long a torque is applied to it [s].
TABLE_TOP = np.zeros(3)
TORQUE_TIME = 0.5
#: A torque this fraction of ``turn_torque`` must not turn the screw by more than CREEP_DEG [deg] in
#: TORQUE_TIME; one ABOVE_FACTOR times it must turn it by more than TURNED_DEG.
BELOW_FACTOR = 0.8
ABOVE_FACTOR = 1.5
CREEP_DEG = 0.5
TURNED_DEG = 30.0


# -- the spec's checks -------------------------------------------------------------------------------------
@pytest.mark.parametrize(
    ("change", "field", "fragment"),
    [
        ({"type": "bolt"}, "type", "'screw'"),
        ({"position": [0.0]}, "position", "2"),
        ({"head_radius": 0.0}, "head_radius", "> 0"),
        ({"head_radius": -0.01}, "head_radius", "> 0"),
        ({"slot_width": 0.0}, "slot_width", "> 0"),
        ({"slot_width": 0.03}, "slot_width", "< 0.03"),
        ({"slot_depth": 0.0}, "slot_depth", "> 0"),
        ({"head_height": 0.01, "slot_depth": 0.006}, "head_height", "> 0.012"),
        ({"slot_yaw_deg": 200.0}, "slot_yaw_deg", "<= 180"),
        ({"slot_yaw_deg": -181.0}, "slot_yaw_deg", ">= -180"),
        ({"turn_torque": 0.0}, "turn_torque", "> 0"),
        ({"turn_torque": float("nan")}, "turn_torque", "number"),
        ({"friction": [0.1, -0.1, 0.0]}, "friction", ">= 0"),
        ({"friction": [0.1, 0.0]}, "friction", "3"),
        ({"success_angle_deg": 0.0}, "success_angle_deg", "> 0"),
        ({"success_angle_deg": 400.0}, "success_angle_deg", "<= 360"),
    ],
)
def test_each_fixture_field_check_names_its_field(change, field, fragment):
    fields = {"position": (0.0, 0.25), "head_radius": 0.03, **change}
    with pytest.raises(ScenarioError) as info:
        ScrewSpec(**fields)
    assert info.value.path == field, str(info.value)
    assert fragment in str(info.value) and "allowed: " in str(info.value), str(info.value)


def test_a_scenario_names_the_fixture_field_with_its_table():
    data = load_scenario("screwdriver").to_dict()
    data["fixture"]["turn_torque"] = -0.05
    with pytest.raises(ScenarioError) as info:
        Scenario.from_dict(data)
    assert info.value.path == "fixture.turn_torque" and "> 0" in str(info.value)


def test_the_spec_round_trips_and_covers_its_jaws():
    spec = load_scenario("screwdriver").fixture
    assert isinstance(spec, ScrewSpec) and ScrewSpec(**spec.to_dict()) == spec
    lo, hi = spec.footprint()
    assert np.all(hi - lo >= 2 * spec.head_radius)
    assert spec.jaw_width == pytest.approx(spec.head_radius - spec.slot_width / 2)


def test_the_task_is_registered_with_its_environment():
    from robosuite.environments.base import REGISTERED_ENVS

    task = get_task("turn")
    assert task_for_fixture("screw") is task and task.fixture_spec is ScrewSpec
    assert task.env_name == "ToolConstructionScrewdriver" and task.needs_engaged_joint
    assert REGISTERED_ENVS["ToolConstructionScrewdriver"].default_scenario == "screwdriver"


def test_the_robosuite_environment_makes_resets_and_steps():
    import robosuite

    env = robosuite.make("ToolConstructionScrewdriver", robots="Panda", seed=0)
    try:
        env.reset()
        _, reward, _, info = env.step(np.zeros(env.action_dim))
        assert env.tool_task.name == "turn" and info["success"] is False and reward == 0.0
        assert env.fixture.measure(env.mj_data)["screw_angle_deg"] == pytest.approx(0.0, abs=CREEP_DEG)
    finally:
        env.close()


# -- the screw's physics on a bare model -------------------------------------------------------------------
def _bare_screw(spec: ScrewSpec):
    """The fixture alone in a MuJoCo model (no table, no robot), bound and reset: (fixture, model, data)."""
    root = ET.Element("mujoco")
    ET.SubElement(root, "option", timestep="0.002")
    worldbody = ET.SubElement(root, "worldbody")
    fixture = get_task("turn").make_fixture(spec)
    fixture.add_to(worldbody, TABLE_TOP)
    model = mujoco.MjModel.from_xml_string(ET.tostring(root, encoding="unicode"))
    data = mujoco.MjData(model)
    fixture.bind(model, set(), set())
    fixture.reset(data, np.random.default_rng(0))
    mujoco.mj_forward(model, data)
    return fixture, model, data


def _turn_with(torque: float, spec: ScrewSpec) -> tuple[float, object, object]:
    """The angle [deg] a constant ``torque`` [N m] about the vertical turns the screw in TORQUE_TIME."""
    fixture, model, data = _bare_screw(spec)
    dof = int(model.jnt_dofadr[model.joint("fixture_screw_hinge").id])
    for _ in range(int(TORQUE_TIME / model.opt.timestep)):
        data.qfrc_applied[dof] = torque
        mujoco.mj_step(model, data)
    return fixture.measure(data)["screw_angle_deg"], fixture, data


@pytest.mark.parametrize("turn_torque", [0.02, 0.05, 0.2])
def test_a_torque_below_the_friction_does_not_turn_the_screw_and_one_above_does(turn_torque):
    spec = ScrewSpec(position=(0.0, 0.0), turn_torque=turn_torque)
    below, _, _ = _turn_with(BELOW_FACTOR * turn_torque, spec)
    assert abs(below) < CREEP_DEG
    above, fixture, data = _turn_with(ABOVE_FACTOR * turn_torque, spec)
    backwards, _, _ = _turn_with(-ABOVE_FACTOR * turn_torque, spec)
    assert above > TURNED_DEG and backwards < -TURNED_DEG
    assert fixture.progress(data) == pytest.approx(min(1.0, above / spec.success_angle_deg))


def test_success_is_the_angle_turned_either_way():
    spec = ScrewSpec(position=(0.0, 0.0), success_angle_deg=90.0)
    fixture, model, data = _bare_screw(spec)
    hinge = int(model.jnt_qposadr[model.joint("fixture_screw_hinge").id])
    for angle, ok in ((0.0, False), (89.0, False), (90.5, True), (-91.0, True), (-45.0, False)):
        data.qpos[hinge] = np.radians(angle)
        assert fixture.measure(data)["screw_angle_deg"] == pytest.approx(angle)
        assert fixture.success(data) is ok
        assert fixture.progress(data) == pytest.approx(min(1.0, abs(angle) / 90.0))


def test_the_slot_runs_along_its_yaw_between_two_jaws():
    spec = ScrewSpec(position=(0.1, -0.05), slot_yaw_deg=60.0, slot_width=0.012, head_radius=0.03)
    _, model, data = _bare_screw(spec)
    head = model.body("fixture_screw").id
    slot = data.xmat[head].reshape(3, 3)[:, 0]
    assert np.degrees(np.arctan2(slot[1], slot[0])) == pytest.approx(60.0)
    assert data.xpos[head] == pytest.approx([0.1, -0.05, spec.head_height])
    jaws = [data.geom_xpos[model.geom(f"fixture_screw_jaw{k}").id] for k in (0, 1)]
    across = np.cross([0.0, 0.0, 1.0], slot)
    gap = abs((jaws[0] - jaws[1]) @ across) - 2 * model.geom(f"fixture_screw_jaw{0}").size[1]
    assert gap == pytest.approx(spec.slot_width)


# -- the blade's geometry, on a stand-in for the held tool ------------------------------------------------
#: Axes are recovered to this [rad-ish, unit vectors] and the tip to this [m].
AXIS_TOL = 1e-9
TIP_TOL = 1e-9


class _Held:
    """What :func:`blade_axes` reads of a held tool: the heads' vertices in the handle's frame, the handle's
    pose and the grip."""

    def __init__(self, points, grip):
        from toolmacgyver.control.pose import Pose

        self.head_points = np.asarray(points, dtype=float)
        self.part = Pose(np.zeros(3), np.array([1.0, 0.0, 0.0, 0.0]))
        self.site = Pose(np.asarray(grip, dtype=float), np.array([1.0, 0.0, 0.0, 0.0]))


def _box_corners(half, centre, rotation):
    signs = np.array(np.meshgrid(*[[-1.0, 1.0]] * 3, indexing="ij")).reshape(3, -1).T
    return centre + (signs * half) @ rotation.T


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_the_blade_axes_and_tip_follow_the_blade_however_it_is_turned(seed):
    from scipy.spatial.transform import Rotation

    from toolmacgyver.tasks.screwdriver.motion import blade_axes

    rotation = Rotation.random(random_state=seed).as_matrix()
    # the blade 10 cm from the grip along its own long axis, as on a screwdriver (an offset across the blade
    # would leave "away from the grip" along the long axis undefined: its sign was that of a rounding error)
    half, centre = np.array([0.05, 0.01, 0.004]), np.array([0.1, 0.0, 0.0])
    held = _Held(_box_corners(half, rotation @ centre, rotation), grip=np.zeros(3))
    axes = blade_axes(held)
    long = rotation[:, 0] * np.sign(rotation[:, 0] @ (rotation @ centre))
    assert axes["long"] == pytest.approx(long, abs=AXIS_TOL)  # away from the grip
    assert abs(axes["wide"] @ rotation[:, 1]) == pytest.approx(1.0, abs=AXIS_TOL)
    assert abs(axes["thin"] @ rotation[:, 2]) == pytest.approx(1.0, abs=AXIS_TOL)
    assert axes["tip"] == pytest.approx(rotation @ centre + half[0] * long, abs=TIP_TOL)
    # read again with the last wide axis as a hint: the same axis, sign and all, whatever eigh returns
    hinted = blade_axes(held, -axes["wide"])
    assert hinted["wide"] == pytest.approx(-axes["wide"], abs=AXIS_TOL)
    assert hinted["thin"] == pytest.approx(np.cross(hinted["long"], hinted["wide"]), abs=AXIS_TOL)


# -- choosing how to hold the blade in the slot, on scripted reach ----------------------------------------
class _ScriptedTurn:
    """A :class:`TurnScrew` whose arm can turn each option as far as ``reach_deg`` says (no IK, no tool)."""

    def __new__(cls, reach_deg):
        from toolmacgyver.tasks.screwdriver.motion import TurnScrew

        class Scripted(TurnScrew):
            def orient(self, context, tool):
                context["current"] = (
                    round(float(np.degrees(np.arctan2(context["heading"][1], context["heading"][0])))) % 360,
                    (context["sense"], context["tilt_deg"]),
                )

            def followable(self, arm, stages, context):
                return reach_deg.get(context["current"], 0.0)

            def approach_stages(self, context):
                return []

        return Scripted()


def _turn_context(option):
    return {"slot": np.array([1.0, 0.0, 0.0]), "needed_deg": 90.0, "option": option}


def test_the_blade_is_held_the_first_way_the_arm_can_turn_it_all_the_way_the_present_way_first():
    from toolmacgyver.tasks.screwdriver.motion import TURN_DEG

    present, other = (180, (-1.0, 10.0)), (0, (1.0, 0.0))
    test = _ScriptedTurn({present: TURN_DEG, other: TURN_DEG})
    context = _turn_context(present)
    assert test.replan(None, None, context, None)
    assert (context["option"], context["turn_deg"]) == (present, TURN_DEG)
    test = _ScriptedTurn({present: 100.0, other: TURN_DEG})
    context = _turn_context(present)
    assert test.replan(None, None, context, None)
    assert (context["option"], context["turn_deg"]) == (other, TURN_DEG)


def test_where_no_way_turns_all_the_way_the_blade_turns_as_far_as_it_can_if_that_is_far_enough():
    from toolmacgyver.tasks.screwdriver.motion import TURN_MARGIN_DEG

    needed = _turn_context(None)["needed_deg"]
    short, farther = (0, (1.0, 0.0)), (0, (-1.0, -30.0))
    test = _ScriptedTurn({short: needed + TURN_MARGIN_DEG, farther: needed + TURN_MARGIN_DEG + 5.0})
    context = _turn_context(short)
    assert test.replan(None, None, context, None)
    assert (context["option"], context["turn_deg"]) == (farther, needed + TURN_MARGIN_DEG + 5.0)
    # no way turns the success angle and its margin: none is chosen, and the test says unreachable
    test = _ScriptedTurn({short: needed + TURN_MARGIN_DEG - 5.0})
    assert not test.replan(None, None, _turn_context(short), None)


def test_a_plan_is_feasible_only_if_its_turn_goes_beyond_the_success_angle_by_the_margin():
    from toolmacgyver.control.tool_test import Plan
    from toolmacgyver.tasks.screwdriver.motion import TURN_MARGIN_DEG

    option = (1.0, 0.0)
    plan = Plan(0.0, (), {"option": option})
    for reach, feasible in ((90.0 + TURN_MARGIN_DEG, True), (90.0 + TURN_MARGIN_DEG - 5.0, False)):
        test = _ScriptedTurn({(0, option): reach})
        context = _turn_context(None) | {"heading": np.array([1.0, 0.0, 0.0]), "sense": 1.0, "tilt_deg": 0.0}
        test.orient(context, None)
        assert (test.feasible(None, None, plan, context) is not None) == feasible
        if feasible:
            assert context["turn_deg"] == reach


# -- real builds (slow) ------------------------------------------------------------------------------------
#: The fitting blade's joint must carry the turn with this margin: its peak load at most its rating over it.
LOAD_MARGIN = 1.5
#: A blade in the slot rests within this [m] of its floor; one too thick rests on the jaws, at least
#: ON_JAWS of the slot's depth above it.
IN_SLOT = 0.002
ON_JAWS = 0.5
#: The blade that does not fit turns the screw at most this fraction of the angle needed (a corner of the
#: bar dipping into the slot catches a jaw for a moment before the soft joint lets it slip).
MISS_FRACTION = 0.5


@pytest.mark.slow
# The Sawyer build runs in `make test-long` (and the sweeps), to keep `make test` under 15 minutes.
@pytest.mark.parametrize("robot", ["Panda", pytest.param("Sawyer", marks=pytest.mark.long)])
def test_the_thick_bar_rests_on_the_jaws_and_the_flat_strip_turns_the_screw(tmp_path, robot):
    """Known attachments, seed 0: A+C ranks first, its 16 mm bar cannot enter the 10 mm slot and the screw is
    not turned far enough (MISSED, with the tip on the jaws); A+D, ranked second, enters and turns it at
    least a quarter turn, its joint well within its rating. Nothing in the scene says which will fail."""
    from toolmacgyver.build import BuildOptions, run_build
    from toolmacgyver.control import Status

    spec = load_scenario("screwdriver")
    report = run_build("screwdriver", BuildOptions(robot=robot, seed=0, max_attempts=2, out_dir=tmp_path))
    tried = [(a.construction, a.success) for a in report.attempts]
    assert tried == [(("A", "C"), False), (("A", "D"), True)], [
        (a.construction, a.reason) for a in report.attempts
    ]
    missed, turned = report.attempts
    assert (missed.stage, missed.status) == ("turn", Status.MISSED), missed.reason
    details = missed.stages[-1]["details"]
    assert details["tip_above_floor"] > ON_JAWS * spec.fixture.slot_depth
    assert abs(details["screw_angle_deg"]) < MISS_FRACTION * spec.fixture.success_angle_deg
    details = turned.stages[-1]["details"]
    assert details["tip_above_floor"] < IN_SLOT
    assert abs(details["screw_angle_deg"]) >= spec.fixture.success_angle_deg
    rating = min(m.strength for part in ("A", "D") for m in spec.part(part).magnets)
    assert turned.peak_loads and max(turned.peak_loads.values()) * LOAD_MARGIN <= rating
    assert not any(e["kind"] == "broke" for e in turned.events if e["source"] == "magnet")


#: Attempts beyond the measured count that an unknown-attachments build may take before it is a regression.
UNKNOWN_SLACK = 2


@pytest.mark.slow
@pytest.mark.long
def test_unknown_attachments_find_the_strip_after_the_bar_and_the_block(tmp_path):
    """Sawyer, seed 0, without the magnets' places: the places of A+C (whose bar misses when it engages, which
    ends A+C) and of B+A (B has no magnet; A's magnet, found by A+C, is tried with each of B's faces) come
    before A+D's, which turns the screw at its third place (measured: 20 attempts; 17 before found magnets
    were tried with every face of the other part)."""
    from toolmacgyver.build import BuildOptions, run_build

    options = BuildOptions(robot="Sawyer", attachments="unknown", seed=0, out_dir=tmp_path, see_magnets=False)
    report = run_build("screwdriver", options)
    assert report.success, [(a.construction, a.reason) for a in report.attempts]
    assert report.attempts[-1].construction == ("A", "D")
    assert len(report.attempts) <= 20 + UNKNOWN_SLACK
