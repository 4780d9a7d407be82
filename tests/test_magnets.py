"""Magnets as weld equalities: engage on opposite poles, refuse like poles, break above the rated strength."""

import mujoco
import numpy as np
import pytest

from toolmacgyver.sim.magnets import MAGNET_RADIUS, Magnet, MagnetPair, MagnetSystem

CAPTURE = 0.015  # m
#: After engaging, the weld pulls the magnets together to within this distance [m].
MATED_GAP_TOL = 1e-3
#: ... and their axes to anti-parallel within this angle [deg].
MATED_ANGLE_TOL = 2.0


def _scene(polarity_b: str, *, gap: float, strength: float = 5.0, gravity: bool = False):
    """Block A held in place (welded to a mocap body), block B free and turned by 3 degrees, their magnet faces
    ``gap`` apart and facing each other."""
    xml = f"""
    <mujoco>
      <option timestep="0.002" gravity="0 0 {-9.81 if gravity else 0}"/>
      <worldbody>
        <body name="A" pos="0 0 1">
          <joint name="a_free" type="free"/>
          <geom type="box" size="0.02 0.02 0.02" density="600"/>
          <site name="A_mag" pos="0.02 0 0" zaxis="1 0 0"/>
        </body>
        <body name="B" pos="{0.04 + gap} 0.002 1" euler="0 0 3">
          <joint name="b_free" type="free"/>
          <geom type="box" size="0.02 0.02 0.02" density="600"/>
          <site name="B_mag" pos="-0.02 0 0" zaxis="-1 0 0"/>
        </body>
        <body name="anchor" mocap="true" pos="0 0 1"/>
      </worldbody>
      <equality>
        <weld name="hold_A" body1="anchor" body2="A"/>
        <weld name="mag" body1="A" body2="B" active="false" solref="0.02 1"/>
      </equality>
    </mujoco>"""
    model = mujoco.MjModel.from_xml_string(xml)
    data = mujoco.MjData(model)
    pair = MagnetPair(
        Magnet("A", 0, "A_mag", "A", "N", strength),
        Magnet("B", 0, "B_mag", "B", polarity_b, strength),
        weld="mag",
    )
    system = MagnetSystem([pair], capture_distance=CAPTURE, capture_angle_deg=30.0)
    system.bind(model)
    mujoco.mj_forward(model, data)
    system.reset(data)
    return model, data, system


def _step(model, data, system, n=1, push=None):
    b = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "B")
    for _ in range(n):
        mujoco.mj_step1(model, data)
        system.before_substep(data)
        if push is not None:
            data.xfrc_applied[b, :3] = push
        mujoco.mj_step2(model, data)
        system.after_substep(model, data)


def _site_gap_and_angle(model, data):
    a, b = (mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, n) for n in ("A_mag", "B_mag"))
    gap = np.linalg.norm(data.site_xpos[a] - data.site_xpos[b])
    za, zb = data.site_xmat[a].reshape(3, 3)[:, 2], data.site_xmat[b].reshape(3, 3)[:, 2]
    return gap, np.degrees(np.arccos(np.clip(-za @ zb, -1, 1)))


def test_opposite_poles_engage_seat_softly_and_mate():
    model, data, system = _scene("S", gap=0.008, strength=3.0)
    _step(model, data, system, 600)  # seating takes up to SEATING_TIMEOUT = 1 s
    assert [e.kind for e in system.events] == ["engaged"]
    assert system.engaged_mask().tolist() == [True]
    gap, angle = _site_gap_and_angle(model, data)
    assert gap < MATED_GAP_TOL and angle < MATED_ANGLE_TOL
    assert system.pairs[0].seated and system.pairs[0].peak_load < 3.0  # seating never loaded it near breaking


def test_out_of_range_magnets_do_not_engage():
    model, data, system = _scene("S", gap=3 * CAPTURE)
    _step(model, data, system, 100)
    assert system.events == [] and not system.engaged_mask().any()


def test_like_poles_refuse_and_push_apart():
    model, data, system = _scene("N", gap=0.008)
    gap_before, _ = _site_gap_and_angle(model, data)
    _step(model, data, system, 200)
    assert [e.kind for e in system.events] == ["refused"]
    assert not system.engaged_mask().any()
    gap_after, _ = _site_gap_and_angle(model, data)
    assert gap_after > gap_before + 0.01  # pushed away by the repulsion


@pytest.mark.parametrize(("pull", "breaks"), [(3.0, False), (8.0, True)])
def test_weld_breaks_above_rated_strength_and_holds_below(pull, breaks):
    strength = 5.0
    model, data, system = _scene("S", gap=0.005, strength=strength)
    _step(model, data, system, 600)  # engage and seat
    assert system.engaged_mask().all()
    # Pull B straight away from A along the magnet axis (through the magnet point: no torque).
    _step(model, data, system, 300, push=np.array([pull, 0.0, 0.0]))
    kinds = [e.kind for e in system.events]
    assert ("broke" in kinds) is breaks
    if breaks:
        broke = next(e for e in system.events if e.kind == "broke")
        assert broke.load > strength
    else:
        assert system.pairs[0].peak_load < strength


def test_load_counts_torque_through_the_magnet_radius():
    model, data, system = _scene("S", gap=0.005, strength=1000.0)
    _step(model, data, system, 600)
    # A sideways push at B's centre (2 cm from the joint) loads the weld with a force and a bending moment.
    _step(model, data, system, 50, push=np.array([0.0, 1.0, 0.0]))
    load = system.loads(data)[0]
    assert load > 1.0 + 0.5 * (1.0 * 0.02) / MAGNET_RADIUS
