"""Algorithm 2 building blocks (Align, ComputeIntersections, joints) and the attachments file."""

import json

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from toolmacgyver.errors import InputError
from toolmacgyver.planner import AXIS_CANDIDATES, PlannerSettings, load_attachments
from toolmacgyver.planner.align import align, prepare_cloud
from toolmacgyver.planner.contact import intersect, neighbour_joints
from toolmacgyver.superquadric import Superquadric

SETTINGS = PlannerSettings()
CHAMFER_RTOL = 0.02
"""A moved part aligns back to the Chamfer distance of the unmoved one (the sampling floor) within this."""
CONTACT_TOL = 0.003
"""[m] P against the true contact point."""


def _cloud(sq: Superquadric, n: int = 256, seed: int = 0, motion=None):
    points = sq.sample(n, rng=seed)
    centre = sq.translation
    if motion is not None:
        points = points @ motion[:3, :3].T + motion[:3, 3]
        centre = motion[:3, :3] @ centre + motion[:3, 3]
    return prepare_cloud(points, centre=centre), points


def _motion(seed: int) -> np.ndarray:
    out = np.eye(4)
    out[:3, :3] = Rotation.random(random_state=seed).as_matrix()
    out[:3, 3] = np.random.default_rng(seed).uniform(-1, 1, 3)
    return out


def test_axis_candidates_are_the_24_rotations_of_the_cube():
    assert AXIS_CANDIDATES.shape == (24, 3, 3)
    np.testing.assert_allclose(np.linalg.det(AXIS_CANDIDATES), 1.0)
    assert len({m.tobytes() for m in AXIS_CANDIDATES}) == 24


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_align_undoes_a_rigid_motion_of_an_asymmetric_part(seed):
    # Tapered along z: thick at one end, so the sign of the long axis is not a symmetry.
    sq = Superquadric.from_params([0.02, 0.03, 0.08], [0.5, 0.5], taper=[0.6, 0.6])
    component, _ = _cloud(sq, seed=10)
    motion = _motion(seed)
    part, _ = _cloud(sq, seed=11, motion=motion)
    alignment = align(part, component, SETTINGS)
    floor = align(_cloud(sq, seed=11)[0], component, SETTINGS).chamfer[0]
    assert alignment.chamfer[0] == pytest.approx(floor, rel=CHAMFER_RTOL)
    # Every equivalent alignment keeps the thick end where it belongs: it undoes the motion up to the shape's
    # own symmetry (a half turn about its axis).
    for q in range(alignment.n_equivalent):
        composed = alignment.rotations[q] @ motion[:3, :3]
        assert composed[2, 2] == pytest.approx(1.0, abs=0.05)
    assert alignment.n_equivalent < len(alignment.chamfer)


def test_align_finds_the_four_flips_of_a_box_equivalent():
    box = Superquadric.from_params([0.05, 0.02, 0.01], [0.2, 0.2])
    component, _ = _cloud(box, seed=1)
    part, _ = _cloud(box, seed=2, motion=_motion(4))
    alignment = align(part, component, SETTINGS)
    assert alignment.n_equivalent == 4 == len(alignment.chamfer)


def test_intersect_finds_the_contact_between_two_touching_blocks():
    below = Superquadric.from_params([0.01, 0.01, 0.05], [0.2, 0.2])
    above = Superquadric.from_params([0.04, 0.015, 0.015], [0.2, 0.2], translation=[0, 0, 0.065])
    a, _ = _cloud(below, seed=1)
    b, _ = _cloud(above, seed=2)
    ident = align(a, a, SETTINGS), align(b, b, SETTINGS)
    contact = intersect(a, (ident[0], 0), b, (ident[1], 0), band=SETTINGS.contact_band * a.spacing)
    np.testing.assert_allclose(contact.point, [0.0, 0.0, 0.05], atol=CONTACT_TOL)
    assert contact.gap < a.spacing
    # Apart by 2 cm: P is in the middle of the gap, the contact centroids on each part's facing surface.
    lifted = Superquadric.from_params([0.04, 0.015, 0.015], [0.2, 0.2], translation=[0, 0, 0.085])
    c, _ = _cloud(lifted, seed=2)
    contact = intersect(
        a, (ident[0], 0), c, (align(c, c, SETTINGS), 0), band=SETTINGS.contact_band * a.spacing
    )
    np.testing.assert_allclose(contact.point, [0.0, 0.0, 0.06], atol=CONTACT_TOL)
    assert contact.on_first[2] == pytest.approx(0.05, abs=CONTACT_TOL)
    assert contact.on_second[2] == pytest.approx(0.07, abs=CONTACT_TOL)
    assert contact.gap == pytest.approx(0.02, abs=CONTACT_TOL)


def test_neighbour_joints_join_touching_components_and_span_separated_ones():
    def at(z):
        return _cloud(Superquadric.from_params([0.01, 0.01, 0.02], [0.2, 0.2], translation=[0, 0, z]))[0]

    assert neighbour_joints([at(0.0), at(0.04), at(0.08)], 0.002) == ((0, 1), (1, 2))
    # Far apart (gaps of 6 cm and 16 cm): the spanning tree still connects them, along the least gaps.
    assert neighbour_joints([at(0.0), at(0.30), at(0.10)], 0.002) == ((0, 2), (1, 2))


def test_prepare_cloud_rejects_too_few_points():
    with pytest.raises(InputError, match="Algorithm 2 needs"):
        prepare_cloud(np.zeros((3, 3)))


# -- attachments file --------------------------------------------------------------------------------------


def test_load_attachments_from_json_and_toml_agree(tmp_path):
    data = {
        "units": "mm",
        "parts": {
            "B": [{"position": [0, 0, 50], "axis": [0, 0, 2], "polarity": "S", "strength": 20.0}],
            "D": [],
        },
    }
    (tmp_path / "a.json").write_text(json.dumps(data))
    (tmp_path / "a.toml").write_text(
        'units = "mm"\n[parts]\n'
        'B = [{ position = [0, 0, 50], axis = [0, 0, 2], polarity = "S", strength = 20.0 }]\n'
        "D = []\n"
    )
    for name in ("a.json", "a.toml"):
        loaded = load_attachments(tmp_path / name, ["A", "B", "C", "D"])
        assert set(loaded) == {"A", "B", "C", "D"}
        assert loaded["A"] == () and loaded["D"] == ()
        (magnet,) = loaded["B"]
        np.testing.assert_allclose(magnet.position, [0, 0, 0.05])
        np.testing.assert_allclose(magnet.axis, [0, 0, 1])
        assert magnet.polarity == -1 and magnet.strength == 20.0 and magnet.name == "B1"


def test_load_attachments_uses_the_given_units_without_a_units_key(tmp_path):
    path = tmp_path / "a.json"
    path.write_text(json.dumps({"parts": {"A": [{"position": [1, 2, 3]}]}}))
    np.testing.assert_allclose(load_attachments(path, ["A"], units="cm")["A"][0].position, [0.01, 0.02, 0.03])


@pytest.mark.parametrize(
    ("content", "message"),
    [
        ({"parts": {"Z": []}}, "unknown part 'Z'; valid parts: A, B"),
        ({"parts": {"A": [{"position": [0, 0]}]}}, r"parts.A\[0\]: position must be 3 numbers"),
        ({"parts": {"A": [{"axis": [0, 0, 1]}]}}, "missing 'position'"),
        ({"parts": {"A": [{"position": [0, 0, 0], "colour": 1}]}}, r"unknown key\(s\) \['colour'\]"),
        ({"parts": {"A": [{"position": [0, 0, 0], "polarity": "Q"}]}}, "polarity must be one of"),
        ({"parts": {"A": {"position": [0, 0, 0]}}}, "parts.A must be a list"),
        ({"parts": {"A": ["x"]}}, "must be an object/table"),
        ({"parts": []}, "needs a 'parts' table"),
        ({"units": "inch", "parts": {}}, "units 'inch' is not valid"),
        ({"magnets": {}}, r"unknown key\(s\) \['magnets'\]"),
    ],
)
def test_load_attachments_errors_name_the_field(tmp_path, content, message):
    path = tmp_path / "bad.json"
    path.write_text(json.dumps(content))
    with pytest.raises(InputError, match=message):
        load_attachments(path, ["A", "B"])


def test_load_attachments_rejects_unreadable_files(tmp_path):
    with pytest.raises(InputError, match=r"unknown extension '\.yaml'"):
        load_attachments(tmp_path / "a.yaml", ["A"])
    with pytest.raises(InputError, match="cannot read attachments file"):
        load_attachments(tmp_path / "missing.json", ["A"])
    (tmp_path / "broken.toml").write_text("parts = [")
    with pytest.raises(InputError, match="is not valid TOML"):
        load_attachments(tmp_path / "broken.toml", ["A"])
    (tmp_path / "list.json").write_text("[1, 2]")
    with pytest.raises(InputError, match="top level must be"):
        load_attachments(tmp_path / "list.json", ["A"])
