"""Where magnets may go when the attachments are unknown (toolmacgyver.planner.places): upright boxes, their
faces, the part's surface behind them, and the order the places of a joint and of a construction are tried."""

import numpy as np
import pytest

from toolmacgyver.errors import InputError
from toolmacgyver.planner import (
    AttachmentPlan,
    Construction,
    JointFit,
    UprightBox,
    box_faces,
    construction_places,
    faces_near,
    joint_places,
    surface_point,
    upright_box,
)
from toolmacgyver.planner.places import EDGE_FRACTION, RADIAL_STEP_DEG, SURFACE_RADIUS

#: An upright box fitted to a dense cloud of a box matches its extents, faces and normals this closely.
BOX_TOL = 2e-3
#: A round part's side bearings [deg]: the footprint's sampled hull moves its centre a little.
RADIAL_TOL_DEG = 3.0
#: [m] a moved cloud's box and places against the original's moved the same way (float round-off only).
MOTION_TOL = 1e-9
#: [m] how far a place on a clean box's face may lie off the face's plane (round-off).
PLANE_TOL = 1e-9
#: Rigid motions drawn for the invariance tests.
MOTIONS = 8


def _turn(angle: float) -> np.ndarray:
    """Rotation (3, 3) by ``angle`` [rad] about +z."""
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def _box_surface(rng, half, centre, turn=0.0, n=6000) -> np.ndarray:
    """(n, 3) points on the surface of a box of half extents ``half`` [m], turned by ``turn`` [rad] about +z."""
    half = np.asarray(half, dtype=float)
    local = rng.uniform(-1, 1, (n, 3)) * half
    axis = rng.integers(0, 3, n)
    local[np.arange(n), axis] = np.where(rng.uniform(size=n) < 0.5, -1.0, 1.0) * half[axis]
    return np.asarray(centre) + local @ _turn(turn).T


def _dish(rng, radius=0.03, centre=(0.1, 0.0, 0.81), n=4000) -> np.ndarray:
    angle = rng.uniform(0, 2 * np.pi, n)
    r = radius * np.sqrt(rng.uniform(0, 1, n))
    return np.asarray(centre) + np.column_stack(
        [r * np.cos(angle), r * np.sin(angle), rng.uniform(-0.01, 0.01, n)]
    )


def _motion(rng) -> tuple[np.ndarray, np.ndarray]:
    """A random rigid motion that keeps +z up: rotation (3, 3) about +z and translation (3,) [m]."""
    return _turn(rng.uniform(0, 2 * np.pi)), rng.uniform(-0.5, 0.5, 3)


# -- boxes and faces -----------------------------------------------------------------------------------------


def test_unknown_places_are_face_centres_of_the_upright_box_around_the_cloud():
    """P is offered at the centre of the face it lies on, and at the neighbouring face near an edge; the
    box follows a turned footprint; the bottom (on the table) is never offered."""
    rng = np.random.default_rng(3)
    axes = _turn(np.radians(25.0))
    half, centre = np.array([0.05, 0.02, 0.01]), np.array([0.1, -0.2, 0.81])
    cloud = centre + (rng.uniform(-1, 1, (4000, 3)) * half) @ axes.T
    box = upright_box(cloud)
    assert np.allclose(np.sort(box.half), np.sort(half), atol=BOX_TOL)
    on_face = centre + axes @ [0.01, 0.019, 0.0]  # well inside the +v face
    ((_, face_centre, normal),) = faces_near(box, on_face)
    assert abs(normal @ axes[:, 1]) > 1 - BOX_TOL and normal @ axes[:, 1] > 0
    np.testing.assert_allclose(face_centre, centre + axes @ [0.0, 0.02, 0.0], atol=BOX_TOL)
    near_edge = centre + axes @ [-0.049, 0.0, 0.0095]  # by the -u end and the top
    assert [round(float(n[2])) for _, _, n in faces_near(box, near_edge)] == [0, 1]
    below = centre + axes @ [0.0, 0.0, -0.0099]  # on the bottom: offered at the nearest side instead
    assert all(n[2] > -0.5 for _, _, n in faces_near(box, below))


def test_a_round_part_is_offered_all_round_its_rim_from_the_first_p():
    """A dish's footprint has no faces: its sides are offered every RADIAL_STEP_DEG from P's bearing, on the
    rim's circle, facing out; a magnet anywhere on the rim lies within half a step of one of them. A box
    (a square fills 0.64 of its disc) keeps its faces."""
    rng = np.random.default_rng(4)
    radius, centre = 0.03, np.array([0.1, 0.0, 0.81])
    cloud = _dish(rng, radius, centre)
    p_bearing = np.radians(200.0)
    p = centre + radius * np.array([np.cos(p_bearing), np.sin(p_bearing), 0.0])
    box = upright_box(cloud, toward=p)
    assert box.round
    sides = [face for face in box_faces(box) if abs(face.normal[2]) < 0.5]
    assert len(sides) == round(360 / RADIAL_STEP_DEG) and len(box_faces(box)) == len(sides) + 1
    bearings = [np.degrees(np.arctan2(n[1], n[0])) % 360 for _, _, n in sides]
    assert abs(bearings[0] - 200.0) < RADIAL_TOL_DEG
    steps = np.diff(bearings) % 360
    np.testing.assert_allclose(steps, RADIAL_STEP_DEG, atol=1e-9)  # counter-clockwise, one step apart
    for _, point, normal in sides:
        assert abs(np.hypot(*(point - centre)[:2]) - radius) < BOX_TOL
        np.testing.assert_allclose(
            normal[:2] / np.linalg.norm(normal[:2]), (point - centre)[:2] / radius, atol=0.05
        )
    for magnet_bearing in rng.uniform(0, 360, 20):
        gaps = [abs((b - magnet_bearing + 180) % 360 - 180) for b in bearings]
        assert min(gaps) <= RADIAL_STEP_DEG / 2 + RADIAL_TOL_DEG
    ((_, _, normal),) = faces_near(box, p)  # P on the rim: its own bearing's side
    assert abs(np.degrees(np.arctan2(normal[1], normal[0])) % 360 - 200.0) < RADIAL_TOL_DEG
    square = centre + rng.uniform(-1, 1, (4000, 3)) * [0.03, 0.03, 0.01]
    assert not upright_box(square).round


@pytest.mark.parametrize("seed", range(4))
def test_every_face_faces_out_and_the_cloud_lies_behind_it(seed):
    """Four sides then the top (a round box: its radial sides then the top), unit normals pointing away from
    the box's centre, every cloud point on the inner side of every face's plane; never the bottom."""
    rng = np.random.default_rng(seed)
    for cloud in (
        _box_surface(rng, rng.uniform(0.01, 0.08, 3), rng.uniform(-1, 1, 3), rng.uniform(0, 7)),
        _dish(rng),
    ):
        box = upright_box(cloud, toward=cloud[0])
        faces = box_faces(box)
        expected = [(3, k) for k in range(8)] if box.round else [(0, 1), (0, -1), (1, 1), (1, -1)]
        assert [f.key for f in faces] == [*expected, (2, 1)]
        for key, centre, normal in faces:
            assert abs(np.linalg.norm(normal) - 1.0) < MOTION_TOL and normal[2] > -0.5, key
            assert (centre - box.centre) @ normal > 0, key
            # a round box is the footprint's rectangle made square: the sampled rim may stand out a little
            assert np.max((cloud - centre) @ normal) < (BOX_TOL if box.round else PLANE_TOL), key


@pytest.mark.parametrize("seed", range(4))
def test_faces_near_a_point_are_one_or_two_the_nearest_first(seed):
    """The face of the largest normalised coordinate first; a second one only when its coordinate reaches
    EDGE_FRACTION of the first's; never the bottom."""
    rng = np.random.default_rng(seed)
    half = rng.uniform(0.01, 0.08, 3)
    box = upright_box(_box_surface(rng, half, rng.uniform(-1, 1, 3), rng.uniform(0, 7)))
    for point in box.centre + (rng.uniform(-1.2, 1.2, (50, 3)) * box.half) @ box.axes.T:
        local = box.axes.T @ (point - box.centre) / box.half
        faces = faces_near(box, point)
        assert 1 <= len(faces) <= 2 and all(f.normal[2] > -0.5 for f in faces)
        coordinate = [abs(local[f.key[0]]) for f in faces]
        assert coordinate[0] == max(abs(local[k]) for k in range(3) if not (k == 2 and local[2] < 0))
        if len(faces) == 2:
            assert coordinate[1] >= EDGE_FRACTION * coordinate[0]
        for key, _, normal in faces:
            assert np.sign(local[key[0]]) == key[1] or local[key[0]] == 0
            np.testing.assert_allclose(normal, key[1] * box.axes[:, key[0]])


@pytest.mark.parametrize("seed", range(MOTIONS))
def test_the_box_and_its_faces_move_with_the_cloud(seed):
    """Translated and turned about +z, the cloud's box is the original's moved: same extents, its face
    centres and normals moved (as sets: a turn may relabel the sides)."""
    rng = np.random.default_rng(10 + seed)
    cloud = _box_surface(rng, rng.uniform(0.01, 0.08, 3), rng.uniform(-1, 1, 3), rng.uniform(0, 7), n=3000)
    rotation, shift = _motion(rng)
    box, moved = upright_box(cloud), upright_box(cloud @ rotation.T + shift)
    np.testing.assert_allclose(moved.centre, rotation @ box.centre + shift, atol=MOTION_TOL)
    np.testing.assert_allclose(np.sort(moved.half), np.sort(box.half), atol=MOTION_TOL)
    expected = sorted(
        (rotation @ c + shift).round(6).tolist() + (rotation @ n).round(6).tolist()
        for _, c, n in box_faces(box)
    )
    got = sorted(c.round(6).tolist() + n.round(6).tolist() for _, c, n in box_faces(moved))
    np.testing.assert_allclose(got, expected, atol=1e-5)


def test_a_face_recessed_inside_its_box_is_found_where_it_is():
    """An L lying on the table: the top over its low leg is on the leg, not at the box's top."""
    rng = np.random.default_rng(5)
    tall = _box_surface(rng, [0.01, 0.02, 0.03], [0.0, 0.0, 0.03])
    low = _box_surface(rng, [0.04, 0.02, 0.01], [0.05, 0.0, 0.01])
    cloud = np.vstack([tall, low])
    box = upright_box(cloud)
    top = next(f for f in box_faces(box) if f.key == (2, 1))
    over_leg = top.centre + box.axes[:, 0] * (0.07 - box.centre[0]) * np.sign(box.axes[0, 0])
    point = surface_point(cloud, over_leg, top.normal)
    assert abs(point[2] - 0.02) < PLANE_TOL and abs(point[2] - top.centre[2]) > 0.03


@pytest.mark.parametrize("seed", range(4))
def test_surface_points_are_on_the_cloud_and_on_its_line(seed):
    """On the line through the face's centre along its normal, within SURFACE_RADIUS of a cloud point, and
    on a clean box's face plane; the centre itself where no point is near the line."""
    rng = np.random.default_rng(20 + seed)
    cloud = _box_surface(rng, rng.uniform(0.02, 0.08, 3), rng.uniform(-1, 1, 3), rng.uniform(0, 7))
    box = upright_box(cloud)
    for _, centre, normal in box_faces(box):
        point = surface_point(cloud, centre, normal)
        offset = point - centre
        np.testing.assert_allclose(offset - (offset @ normal) * normal, 0.0, atol=PLANE_TOL)
        assert np.min(np.linalg.norm(cloud - point, axis=1)) < SURFACE_RADIUS
        assert abs(offset @ normal) < PLANE_TOL
    far = box.centre + np.array([1.0, 1.0, 0.0])
    np.testing.assert_array_equal(surface_point(cloud, far, np.array([0.0, 0.0, 1.0])), far)


# -- the places of a joint and of a construction --------------------------------------------------------------


def _two_parts(rng):
    handle = _box_surface(rng, [0.1, 0.012, 0.01], [0.0, 0.1, 0.81], rng.uniform(0, 7), n=3000)
    head = _box_surface(rng, [0.02, 0.05, 0.015], [0.15, -0.1, 0.815], rng.uniform(0, 7), n=3000)
    return handle, head


def _points_on(rng, clouds, plans):
    """``plans`` pairs of P [m], each a random point of each cloud nudged a little."""
    return [tuple(c[rng.integers(len(c))] + rng.normal(0, 0.002, 3) for c in clouds) for _ in range(plans)]


@pytest.mark.parametrize("seed", range(4))
def test_a_joints_places_start_at_p_cover_the_target_and_repeat_no_pair(seed):
    rng = np.random.default_rng(30 + seed)
    clouds = _two_parts(rng)
    points = _points_on(rng, clouds, plans=3)
    places = joint_places(clouds, points, parts=("B", "C"))
    boxes = [upright_box(c, toward=p) for c, p in zip(clouds, points[0], strict=True)]
    keys = [(held.key, target.key) for held, target in places]
    assert len(set(keys)) == len(keys) <= 4 * len(points) + 2 * len(box_faces(boxes[1]))
    first = [[f.key for f in faces_near(b, p)] for b, p in zip(boxes, points[0], strict=True)]
    assert keys[0] == (first[0][0], first[1][0])  # the first P's own faces first
    assert {f.key for f in box_faces(boxes[1])} <= {target for _, target in keys}  # then every target face
    assert keys[-1][0] in first[0]  # the last block holds the first P's held faces
    for held, target in places:
        assert (held.part, target.part) == ("B", "C")
        for place, cloud in ((held, clouds[0]), (target, clouds[1])):
            assert np.min(np.linalg.norm(cloud - place.point, axis=1)) < SURFACE_RADIUS
            assert abs(np.linalg.norm(place.normal) - 1.0) < MOTION_TOL


@pytest.mark.parametrize("seed", range(MOTIONS))
def test_a_joints_places_move_with_the_parts(seed):
    """Both parts and their P moved by one rigid motion about +z: the same places in the same order, moved."""
    rng = np.random.default_rng(40 + seed)
    clouds = _two_parts(rng)
    points = _points_on(rng, clouds, plans=2)
    rotation, shift = _motion(rng)
    move = lambda x: np.asarray(x) @ rotation.T + shift  # noqa: E731
    places = joint_places(clouds, points)
    moved = joint_places(tuple(move(c) for c in clouds), [tuple(move(p) for p in pair) for pair in points])
    assert len(moved) == len(places)
    for pair, moved_pair in zip(places, moved, strict=True):
        for place, moved_place in zip(pair, moved_pair, strict=True):
            np.testing.assert_allclose(moved_place.point, move(place.point), atol=MOTION_TOL)
            np.testing.assert_allclose(moved_place.normal, rotation @ place.normal, atol=MOTION_TOL)


def _construction(parts, joints_per_plan):
    """A Construction of ``parts`` whose plans have the given joints ((j, k), P_j, P_k)."""
    m = len(parts)
    plans = tuple(
        AttachmentPlan(
            (np.eye(4),) * m,
            (0.0,) * m,
            tuple(JointFit(jk, np.zeros(3), (np.asarray(a), np.asarray(b))) for jk, a, b in joints),
        )
        for joints in joints_per_plan
    )
    return Construction(tuple(parts), tuple(range(m)), 0.0, 0.0, 0.0, 0.0, 0.0, make_plans=lambda: plans)


def test_a_two_part_construction_has_its_joints_places_in_order():
    rng = np.random.default_rng(50)
    clouds = _two_parts(rng)
    points = _points_on(rng, clouds, plans=3)
    construction = _construction("BC", [[((0, 1), a, b)] for a, b in points])
    places = construction_places(construction, {"B": clouds[0], "C": clouds[1], "D": clouds[1]})
    expected = joint_places(clouds, points, parts=("B", "C"))
    assert [len(p) for p in places] == [1] * len(expected)
    for (got,), want in zip(places, expected, strict=True):
        for g, w in zip(got, want, strict=True):
            assert (g.part, g.key) == (w.part, w.key)
            np.testing.assert_array_equal(g.point, w.point)


def test_a_three_part_constructions_places_combine_its_joints_earliest_first():
    rng = np.random.default_rng(51)
    handle, head = _two_parts(rng)
    tip = _box_surface(rng, [0.01, 0.01, 0.01], [0.3, 0.2, 0.81])
    clouds = {"B": handle, "C": head, "D": tip}
    plans = [[((0, 1), handle[i], head[i]), ((1, 2), head[-i - 1], tip[i])] for i in (0, 7)]
    places = construction_places(_construction("BCD", plans), clouds)
    per_joint = [
        joint_places((handle, head), [(p[0][1], p[0][2]) for p in plans], parts=("B", "C")),
        joint_places((head, tip), [(p[1][1], p[1][2]) for p in plans], parts=("C", "D")),
    ]
    assert len(places) == len(per_joint[0]) * len(per_joint[1])

    def signature(pair):
        return [(q.part, q.key, q.point.tolist()) for q in pair]

    lists = [[signature(pair) for pair in joint] for joint in per_joint]
    index = [tuple(lists[n].index(signature(pair)) for n, pair in enumerate(place)) for place in places]
    assert index[0] == (0, 0) and len(set(index)) == len(index)
    assert [sum(i) for i in index] == sorted(sum(i) for i in index)


# -- bad input --------------------------------------------------------------------------------------------


_GOOD = _box_surface(np.random.default_rng(0), [0.05, 0.02, 0.01], [0.0, 0.0, 0.81], n=500)


@pytest.mark.parametrize(
    ("call", "match"),
    [
        (lambda: upright_box(_GOOD[:, :2]), r"\(n, 3\)"),
        (lambda: upright_box(_GOOD[:2]), "n >= 3"),
        (lambda: upright_box(np.where(np.arange(500)[:, None] == 3, np.nan, _GOOD)), "non-finite"),
        (lambda: upright_box(np.column_stack([np.arange(5.0), np.arange(5.0), np.arange(5.0)])), "no area"),
        (lambda: upright_box(_GOOD * [1, 1, 0]), "no height"),
        (lambda: upright_box(_GOOD, toward=[0.0, 1.0]), "toward"),
        (lambda: upright_box("cloud"), r"\(n, 3\)"),
        (lambda: faces_near("box", [0.0, 0.0, 0.0]), "UprightBox"),
        (lambda: faces_near(upright_box(_GOOD), [0.0, np.inf, 0.0]), "point"),
        (lambda: box_faces(None), "UprightBox"),
        (lambda: surface_point(_GOOD, [0.0, 0.0, 0.0], [0.0, 0.0, 2.0]), "unit"),
        (lambda: surface_point(_GOOD, [0.0, 0.0, 0.0], [0.0, 0.0, 1.0], radius=0.0), "radius"),
        (lambda: joint_places((_GOOD, _GOOD), []), "pairs"),
        (lambda: joint_places((_GOOD, _GOOD, _GOOD), [(_GOOD[0], _GOOD[1])]), "two sides"),
        (lambda: joint_places((_GOOD, _GOOD), [(_GOOD[0],)]), "pairs"),
        (lambda: UprightBox(np.zeros(3), np.eye(3) * 2, np.ones(3)), "orthonormal"),
        (lambda: UprightBox(np.zeros(3), np.eye(3)[:, [0, 2, 1]], np.ones(3)), "orthonormal"),
        (lambda: UprightBox(np.zeros(3), np.eye(3), [1.0, 0.0, 1.0]), "> 0"),
        (lambda: UprightBox(np.zeros(2), np.eye(3), np.ones(3)), "centre"),
        (lambda: construction_places("B+C", {}), "Construction"),
        (
            lambda: construction_places(_construction("BC", [[((0, 1), _GOOD[0], _GOOD[1])]]), {"B": _GOOD}),
            "C",
        ),
        (lambda: construction_places(_construction("BC", []), {"B": _GOOD, "C": _GOOD}), "no joints"),
        (
            lambda: construction_places(
                _construction("BCD", [[((0, 1), _GOOD[0], _GOOD[1])], [((0, 2), _GOOD[0], _GOOD[1])]]),
                {"B": _GOOD, "C": _GOOD, "D": _GOOD},
            ),
            "do not share",
        ),
    ],
)
def test_bad_input_is_a_clear_error(call, match):
    with pytest.raises(InputError, match=match):
        call()
