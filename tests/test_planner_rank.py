"""``toolmacgyver.planner.rank``: properties of the construction ranking on hand-built tools."""

import json
import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from toolmacgyver.errors import InputError
from toolmacgyver.planner import Attachment, PlannerSettings, Shape, Weights, count_configurations, rank
from toolmacgyver.superquadric import Superquadric

BOX = (0.2, 0.2)
E_CONST_TOL = 1e-9
"""Exactly the same computation (parts relisted): same numbers."""
RIGID_E_CONST_RTOL = 0.05
"""Fitted clouds moved rigidly: the fits move with them up to the optimiser's tolerance."""
ATT_TOL = 0.003
"""[m] e_att of symmetric attachments, and P against the true contact: about the sampling spacing."""


def _sq(scales, exponents=BOX, *, rotation=None, translation=(0.0, 0.0, 0.0)) -> Superquadric:
    return Superquadric.from_params(scales, exponents, rotation=rotation, translation=translation)


def _moved(sq: Superquadric, seed: int) -> tuple[Superquadric, np.ndarray]:
    """The SQ under a random rigid motion, and that motion as a (4, 4) world_from_original."""
    rng = np.random.default_rng(seed)
    motion = np.eye(4)
    motion[:3, :3] = Rotation.random(random_state=seed).as_matrix()
    motion[:3, 3] = rng.uniform(-0.5, 0.5, 3)
    return sq.transformed(motion), motion


def _apply(motion: np.ndarray, points) -> np.ndarray:
    points = np.asarray(points, dtype=float)
    return points @ motion[:3, :3].T + motion[:3, 3]


# A hammer: handle along z (grasp part first), head across it on top, touching at z = 0.115.
HANDLE = _sq([0.012, 0.014, 0.115])
HEAD = _sq([0.05, 0.015, 0.02], translation=(0.0, 0.0, 0.135))
CONTACT = np.array([0.0, 0.0, 0.115])


def _hammer_parts(seed: int = 1):
    """Parts A (= handle), B (= head), C (a shorter stick), D (a blob), each moved; magnets in part frames."""
    shapes = {
        "A": _sq([0.012, 0.014, 0.115]),
        "B": _sq([0.05, 0.015, 0.02]),
        "C": _sq([0.010, 0.011, 0.09]),
        "D": _sq([0.03, 0.03, 0.03], (1.0, 1.0)),
    }
    magnets = {"A": [[0, 0, 0.115]], "B": [[0, 0, 0.02], [0, 0, -0.02]], "C": [[0, 0, -0.09]], "D": []}
    parts, attachments, motions = {}, {}, {}
    for i, (name, sq) in enumerate(shapes.items()):
        parts[name], motions[name] = _moved(sq, seed + i)
        attachments[name] = [Attachment(name, _apply(motions[name], [p])[0]) for p in magnets[name]]
    return parts, attachments, motions


@pytest.fixture(scope="module")
def hammer():
    return _hammer_parts()


def test_a_part_equal_to_its_reference_component_ranks_first(hammer):
    parts, attachments, _ = hammer
    for given in (None, attachments):
        ranking = rank([HANDLE, HEAD], parts, attachments=given)
        best = ranking.best
        assert best.parts == ("A", "B")
        assert best.e_shape == pytest.approx(0.0, abs=1e-6)
        assert best.e_scale == pytest.approx(0.0, abs=1e-6)
        assert best.e_ratio == pytest.approx(0.0, abs=1e-6)


def test_stick_and_block_beat_two_sticks_for_a_hammer(hammer):
    parts, _, _ = hammer
    ranking = rank([HANDLE, HEAD], {"stick": parts["C"], "block": parts["B"], "stick2": parts["A"]})
    order = [c.parts for c in ranking]
    assert order[0] == ("stick2", "block")
    assert order.index(("stick", "block")) < order.index(("stick2", "stick"))
    assert order.index(("stick", "block")) < order.index(("stick", "stick2"))


def test_ranking_is_invariant_to_the_order_of_the_part_list(hammer):
    parts, attachments, _ = hammer
    first = rank([HANDLE, HEAD], parts, attachments=attachments)
    relisted = {name: parts[name] for name in ("D", "B", "C", "A")}
    second = rank([HANDLE, HEAD], relisted, attachments={k: attachments[k] for k in ("C", "A", "D", "B")})
    assert [c.parts for c in first] == [c.parts for c in second]
    assert [c.attachment_choice for c in first] == [c.attachment_choice for c in second]
    np.testing.assert_allclose([c.e_const for c in first], [c.e_const for c in second], rtol=E_CONST_TOL)


def test_ranking_is_invariant_to_rigid_motion_of_the_parts():
    rng = np.random.default_rng(5)
    shapes = {"A": _sq([0.012, 0.014, 0.115]), "B": _sq([0.05, 0.015, 0.02]), "C": _sq([0.02, 0.03, 0.06])}
    clouds = {name: sq.sample(600, rng=rng) for name, sq in shapes.items()}
    magnets = {"A": [[0, 0, 0.115]], "B": [[0, 0, 0.02]], "C": [[0.0, 0.0, 0.06]]}
    reference = [HANDLE.sample(600, rng=rng), HEAD.sample(600, rng=rng)]
    rankings = []
    for seed in (None, 21):
        moved, attachments = {}, {}
        for i, name in enumerate(shapes):
            motion = np.eye(4) if seed is None else _moved(shapes[name], seed + i)[1]
            moved[name] = _apply(motion, clouds[name])
            attachments[name] = [Attachment(name, _apply(motion, magnets[name])[0])]
        rankings.append(rank(reference, moved, attachments=attachments, rng=3))
    still, moved_ranking = rankings
    assert [c.parts for c in still] == [c.parts for c in moved_ranking]
    np.testing.assert_allclose(
        [c.e_const for c in still], [c.e_const for c in moved_ranking], rtol=RIGID_E_CONST_RTOL, atol=ATT_TOL
    )


def test_e_att_is_infinite_for_a_part_without_attachments(hammer):
    parts, attachments, _ = hammer
    ranking = rank([HANDLE, HEAD], parts, attachments=attachments)
    with_d = [c for c in ranking if "D" in c.parts]
    assert with_d and all(c.e_att == math.inf and c.e_const == math.inf for c in with_d)
    assert all(math.isfinite(c.e_att) for c in ranking if "D" not in c.parts)
    # They rank after every finite construction.
    assert ranking.constructions[-len(with_d) :] == tuple(with_d)


def test_symmetric_attachments_give_equal_scores_and_count_as_configurations(hammer):
    parts, attachments, _ = hammer
    ranking = rank([HANDLE, HEAD], parts, attachments=attachments)
    first, second = ranking[0], ranking[1]
    assert first.parts == second.parts == ("A", "B")
    assert {first.plan.joints[0].attachments[1], second.plan.joints[0].attachments[1]} == {0, 1}
    assert first.e_att == pytest.approx(second.e_att, abs=ATT_TOL)
    # Paper's count: Σ over ordered pairs of Π max(1, magnets) = (1 + 2 + 1 + 1)^2 − (1 + 4 + 1 + 1) = 18.
    assert ranking.n_configurations == 18 == len(ranking)
    assert ranking.n_assignments == 12


def test_known_attachments_at_the_contact_give_small_e_att_and_p_at_the_contact(hammer):
    parts, attachments, _ = hammer
    best = rank([HANDLE, HEAD], parts, attachments=attachments).best
    joint = best.plan.joints[0]
    assert np.linalg.norm(joint.point_reference - CONTACT) < ATT_TOL
    assert best.e_att < 2 * ATT_TOL
    # The aligned magnets land on P: reference_from_part maps each chosen attachment next to it.
    for side, name in enumerate(best.parts):
        magnet = attachments[name][joint.attachments[side]].position
        moved = best.plan.reference_from_part[side] @ np.append(magnet, 1.0)
        assert np.linalg.norm(moved[:3] - joint.point_reference) == pytest.approx(joint.distances[side])


def test_unknown_attachments_give_p_as_ordered_places_to_try(hammer):
    parts, _, motions = hammer
    ranking = rank([HANDLE, HEAD], parts)
    best = ranking.best
    assert not ranking.attachments_known and best.e_att == 0.0
    assert 2 <= len(best.plans) <= PlannerSettings().max_plans
    assert np.linalg.norm(best.plan.joints[0].point_reference - CONTACT) < ATT_TOL
    # The handle's places: its two ends (it is symmetric end to end), both among the first plans.
    ends = {
        round(float(np.sign((np.linalg.inv(motions["A"]) @ np.append(p.joints[0].points_part[0], 1))[2])))
        for p in best.plans[:3]
    }
    assert ends == {-1, 1}
    for plan in best.plans:
        for side, transform in enumerate(plan.reference_from_part):
            place = transform @ np.append(plan.joints[0].points_part[side], 1.0)
            assert np.linalg.norm(place[:3] - CONTACT) < 2 * ATT_TOL


CHAIN = [
    _sq([0.01, 0.01, 0.1]),
    _sq([0.02, 0.02, 0.03], translation=(0, 0, 0.13)),
    _sq([0.01, 0.01, 0.05], translation=(0, 0, 0.21)),
]


@pytest.mark.parametrize(("reference", "n"), [([HANDLE, HEAD], 8), (CHAIN, 6)])
def test_top_k_with_known_attachments_equals_the_full_ranking_prefix(reference, n):
    rng = np.random.default_rng(9)
    parts, attachments = {}, {}
    for i in range(n):
        scales = rng.uniform(0.01, 0.1, 3)
        parts[f"p{i}"] = _sq(scales, tuple(rng.uniform(0.2, 1.5, 2)))
        count = int(rng.integers(0, 4))
        attachments[f"p{i}"] = [Attachment(f"p{i}", rng.uniform(-1, 1, 3) * scales) for _ in range(count)]
    full = rank(reference, parts, attachments=attachments)
    e_const = full.constructions.e_const
    assert np.all(e_const[1:] >= e_const[:-1])
    for settings in (PlannerSettings(), PlannerSettings(enumerate_limit=1)):
        top = rank(reference, parts, attachments=attachments, top=7, settings=settings)
        assert len(top) == 7
        assert [(c.parts, c.attachment_choice) for c in top] == [
            (c.parts, c.attachment_choice) for c in full[:7]
        ]
        np.testing.assert_allclose(
            top.constructions.e_const, full.constructions.e_const[:7], rtol=E_CONST_TOL
        )
        assert top.n_evaluated < full.n_evaluated


def test_three_components_make_a_chain_of_two_joints():
    reference = CHAIN
    parts = {
        "long": _sq([0.01, 0.01, 0.1]),
        "mid": _sq([0.02, 0.02, 0.03]),
        "short": _sq([0.01, 0.01, 0.05]),
        "other": _sq([0.04, 0.01, 0.01]),
    }
    magnets = {
        "long": [[0, 0, 0.1]],
        "mid": [[0, 0, -0.03], [0, 0, 0.03]],
        "short": [[0, 0, -0.05]],
        "other": [],
    }
    # Dense clouds, so that P is precise on these small parts (256 points are ~8 mm apart on the long one).
    dense = PlannerSettings(align_points=1024)
    ranking = rank(reference, parts, attachments=magnets, settings=dense)
    assert ranking.joints == ((0, 1), (1, 2))
    assert ranking.best.parts == ("long", "mid", "short")
    assert len(ranking.best.plan.joints) == 2
    # Four joint sides, each magnet next to P; the middle part uses both its magnets, one per joint.
    assert ranking.best.e_att < 4 * ATT_TOL
    assert {ranking.best.plan.joints[0].attachments[1], ranking.best.plan.joints[1].attachments[0]} == {0, 1}
    assert ranking.n_assignments == 24
    assert ranking.n_configurations == len(ranking)


def test_count_configurations_reproduces_the_papers_12_18_26():
    names = ["A", "B", "C", "D"]
    sides = [[(0, 0)], [(0, 1)]]  # m = 2, one joint
    for magnets, expected in (((1, 1, 1, 1), 12), ((1, 1, 2, 0), 18), ((1, 1, 2, 2), 26)):
        attachments = {
            n: [Attachment(n, [0, 0, i]) for i in range(k)] for n, k in zip(names, magnets, strict=True)
        }
        assert count_configurations(attachments, names, sides) == expected


def test_reference_scale_brings_the_reference_to_real_size(hammer):
    parts, _, _ = hammer
    half = [HANDLE.transformed(np.eye(4)), HEAD]
    half = [
        Superquadric(scales=s.scales / 2, exponents=s.exponents, translation=s.translation / 2) for s in half
    ]
    scaled = rank(half, parts, reference_scale=2.0).best
    assert scaled.parts == ("A", "B")
    assert scaled.e_scale == pytest.approx(0.0, abs=1e-6)
    assert rank(half, parts).best.e_scale > 0.05


def test_weights_select_the_terms_of_e_const_and_are_reported(hammer):
    parts, _, _ = hammer
    only_shape = Weights(shape=1, scale=0, ratio=0, attachment=0)
    ranking = rank([HANDLE, HEAD], parts, weights=only_shape)
    assert all(c.e_const == pytest.approx(c.e_shape, rel=1e-12) for c in ranking)
    assert ranking.weights == only_shape
    only_scale = rank([HANDLE, HEAD], parts, weights=Weights(shape=0, scale=1, ratio=0, attachment=0))
    assert all(c.e_const == pytest.approx(c.e_scale, rel=1e-12) for c in only_scale)


def test_all_zero_weights_are_refused():
    with pytest.raises(InputError, match="Weights are all 0: every e_const would be 0"):
        Weights(shape=0, scale=0, ratio=0, attachment=0)


def test_ranking_serialises_to_strict_json(hammer):
    parts, attachments, _ = hammer
    data = rank([HANDLE, HEAD], parts, attachments=attachments).to_dict()
    text = json.dumps(data, allow_nan=False)
    back = json.loads(text)
    assert back["constructions"][0]["parts"] == ["A", "B"]
    assert back["constructions"][-1]["e_const"] == "inf"
    assert back["n_configurations"] == 18


def test_given_points_and_superquadric_are_used_without_refitting(hammer):
    parts, _, _ = hammer
    rng = np.random.default_rng(2)
    shapes = {name: Shape(points=sq.sample(300, rng=rng), superquadric=sq) for name, sq in parts.items()}
    ranking = rank([HANDLE, HEAD], shapes)
    assert set(ranking.fit_status.values()) == {"given"}
    assert ranking.best.parts == ("A", "B")


# -- bad input -------------------------------------------------------------------------------------------


def test_fewer_parts_than_components_is_an_error():
    with pytest.raises(InputError, match=r"1 candidate part.*2 reference components"):
        rank([HANDLE, HEAD], {"A": HANDLE})


def test_empty_tiny_and_nan_clouds_are_errors_naming_the_part():
    good = HANDLE.sample(100, rng=0)
    with pytest.raises(InputError, match=r"part 'bad'.*shape \(0,\)"):
        rank([HANDLE, HEAD], {"ok": good, "bad": np.array([])})
    with pytest.raises(InputError, match=r"part 'bad': 5 points; at least 13"):
        rank([HANDLE, HEAD], {"ok": good, "bad": good[:5]})
    nan = good.copy()
    nan[7, 1] = np.nan
    with pytest.raises(InputError, match=r"part 'bad': 1 of 100 points are not finite.*row 7"):
        rank([HANDLE, HEAD], {"ok": good, "bad": nan})
    with pytest.raises(InputError, match=r"reference component 1: points must be an \(n, 3\) array"):
        rank([HANDLE, np.zeros((20, 2))], {"ok": good, "ok2": good})


def test_attachments_naming_an_unknown_part_list_the_valid_names(hammer):
    parts, _, _ = hammer
    with pytest.raises(InputError, match="unknown part 'Z'; valid parts: A, B, C, D"):
        rank([HANDLE, HEAD], parts, attachments={"Z": [[0, 0, 0]]})
    with pytest.raises(InputError, match="unknown part 'Z'"):
        rank([HANDLE, HEAD], parts, attachments=[Attachment("Z", [0, 0, 0])])
    with pytest.raises(InputError, match="listed under part 'A' names part 'B'"):
        rank([HANDLE, HEAD], parts, attachments={"A": [Attachment("B", [0, 0, 0])]})


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"top": 0}, "top must be an integer >= 1"),
        ({"reference_scale": -1.0}, "reference_scale must be finite and > 0"),
        ({"reference_scale": math.nan}, "reference_scale must be finite and > 0"),
        ({"weights": (1, 1, 5, 5)}, "weights must be a Weights"),
        ({"rng": -3}, "rng must be"),
    ],
)
def test_bad_keyword_arguments_are_errors(hammer, kwargs, message):
    parts, _, _ = hammer
    with pytest.raises(InputError, match=message):
        rank([HANDLE, HEAD], parts, **kwargs)


def test_a_full_ranking_of_too_many_assignments_asks_for_top():
    parts = {f"p{i}": HANDLE for i in range(60)}
    with pytest.raises(InputError, match=r"nPm = 11,703,240 assignments .* pass top=K"):
        rank([HANDLE, HEAD, HANDLE, HEAD], parts)


def test_bad_reference_and_parts_containers_are_errors():
    with pytest.raises(InputError, match="reference must be a sequence"):
        rank(HANDLE, [HANDLE, HEAD])
    with pytest.raises(InputError, match="reference has no components"):
        rank([], [HANDLE])
    with pytest.raises(InputError, match="parts must be a mapping"):
        rank([HANDLE], HANDLE.sample(50, rng=0))
    with pytest.raises(InputError, match="part names must be non-empty strings"):
        rank([HANDLE], {"": HANDLE})
    with pytest.raises(InputError, match="parts must be a mapping"):
        rank([HANDLE], 3)


def test_parts_may_be_named_pairs_or_an_anonymous_sequence():
    named = rank([HANDLE, HEAD], [("stick", HANDLE), ("block", HEAD)])
    assert named.part_names == ("stick", "block") and named.best.parts == ("stick", "block")
    anonymous = rank([HANDLE, HEAD], [HEAD, HANDLE])
    assert anonymous.part_names == ("c1", "c2") and anonymous.best.parts == ("c2", "c1")


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"position": [0, 0]}, "position must be 3 finite numbers"),
        ({"position": [0, 0, math.nan]}, "position must be 3 finite numbers"),
        ({"axis": [0, 0, 0]}, "axis must be non-zero"),
        ({"polarity": "X"}, "polarity must be one of"),
        ({"polarity": True}, "polarity must be one of"),
        ({"strength": -2.0}, "strength must be finite and > 0"),
        ({"part": ""}, "Attachment.part must be a non-empty"),
    ],
)
def test_attachment_validation(kwargs, message):
    with pytest.raises(InputError, match=message):
        Attachment(**{"part": "A", "position": [0, 0, 0], **kwargs})


def test_attachment_normalises_axis_and_polarity():
    magnet = Attachment("A", [0, 0, 1], axis=[0, 0, 3], polarity="s", strength=12)
    np.testing.assert_allclose(magnet.axis, [0, 0, 1])
    assert magnet.polarity == -1 and magnet.strength == 12.0


@pytest.mark.parametrize(
    ("field", "value"),
    [
        ("align_points", 8),
        ("chamfer_points", 0),
        ("max_plans", 1.5),
        ("contact_band", -1.0),
        ("place_merge", math.inf),
    ],
)
def test_planner_settings_validation(field, value):
    with pytest.raises(InputError, match=f"PlannerSettings.{field}"):
        PlannerSettings(**{field: value})


def test_a_single_component_reference_needs_no_joint(hammer):
    parts, attachments, _ = hammer
    ranking = rank([HANDLE], parts, attachments=attachments)
    assert ranking.joints == () and ranking.n_assignments == 4 == ranking.n_configurations
    assert ranking.best.parts == ("A",) and ranking.best.e_att == 0.0 and ranking.best.e_ratio == 0.0
    assert ranking.best.plan.joints == ()


def test_the_table_shows_every_term_and_the_chosen_magnets(hammer):
    from toolmacgyver.planner.report import format_ranking

    parts, attachments, _ = hammer
    named = {
        k: [Attachment(k, a.position, name=f"{k}-m{i}") for i, a in enumerate(v)]
        for k, v in attachments.items()
    }
    table = format_ranking(rank([HANDLE, HEAD], parts, attachments=named), limit=3)
    lines = table.splitlines()
    assert lines[0].split() == [
        "#",
        "parts",
        "e_const",
        "e_shape",
        "e_scale[m]",
        "e_ratio",
        "e_att[m]",
        "attachments",
        "P[mm]",
    ]
    assert len(lines) == 5 and "A + B" in lines[1] and "A-m0/B-m" in lines[1]
    assert "3 shown of 18 configurations (12 assignments nPm)" in lines[-1]
    unknown = format_ranking(rank([HANDLE, HEAD], parts))
    assert "place(s)" in unknown.splitlines()[1] and "attachments unknown" in unknown
