"""Magnets the robot sees: found in colour frames (:mod:`toolmacgyver.segmentation.magnets`), in the
simulator's inspection views (:mod:`toolmacgyver.sim.inspection`), and used to order an unknown-attachment
build's constructions and places (:mod:`toolmacgyver.build.places`)."""

from __future__ import annotations

import types

import numpy as np
import pytest

from toolmacgyver.errors import InputError
from toolmacgyver.segmentation import RGBDFrame
from toolmacgyver.segmentation.magnets import (
    MAX_EXTENT,
    MIN_PIXELS,
    MagnetAppearance,
    find_magnets,
)
from toolmacgyver.segmentation.scene_plane import Plane

#: A magnet is found within this of its disc's centre [m] and its axis within this of the face's normal [deg].
POINT_TOL = 0.002
AXIS_TOL_DEG = 3.0
#: In the simulator a seen magnet is put back onto the face around it, at the site's centre (the hammer's
#: blocks), or stays at its visible face, 2 mm proud of the site (plus 1 mm of its rim), where no face around
#: it faces its way (the spatula blade's 4 mm edge under a 12 mm disc) [m].
SIM_POINT_TOL = {"hammer": 0.001, "spatula": 0.004}
SIM_AXIS_TOL_DEG = 5.0

WOOD = (200, 150, 90)
NICKEL = (190, 192, 196)
TABLE = (230, 230, 230)
TABLE_PLANE = Plane(np.array([0.0, 0.0, 1.0]), 0.0)


def _wall_view(grey_disc=None, grey_band=None, *, grey_strip=None, width=320, height=240, f=300.0):
    """A camera 0.4 m in front of (+x) a wooden wall x = 0 (y in +-5 cm, z in 0-4 cm) standing on a light grey
    table z = 0, looking at it from 20 degrees above; ``grey_disc`` (centre (3,), radius) or ``grey_band``
    (z_low, z_high) is painted nickel on the wall. Returns the frame and the wall's part cloud (a box 4 cm
    deep behind the face)."""
    eye = np.array([0.4, 0.0, 0.02 + 0.4 * np.tan(np.radians(20))])
    forward = np.array([0.0, 0.0, 0.02]) - eye
    forward /= np.linalg.norm(forward)
    right = np.cross(forward, [0.0, 0.0, 1.0])
    right /= np.linalg.norm(right)
    down = np.cross(forward, right)
    pose = np.eye(4)
    pose[:3, 0], pose[:3, 1], pose[:3, 2], pose[:3, 3] = right, down, forward, eye
    K = np.array([[f, 0.0, width / 2], [0.0, f, height / 2], [0.0, 0.0, 1.0]])
    v, u = np.mgrid[0:height, 0:width]
    rays = np.stack([(u + 0.5 - width / 2) / f, (v + 0.5 - height / 2) / f, np.ones_like(u, float)], -1)
    world_rays = rays @ pose[:3, :3].T
    depth = np.zeros((height, width))
    rgb = np.zeros((height, width, 3), np.uint8)
    t_wall = -eye[0] / world_rays[..., 0]
    hit = eye + t_wall[..., None] * world_rays
    on_wall = (np.abs(hit[..., 1]) <= 0.05) & (hit[..., 2] >= 0.0) & (hit[..., 2] <= 0.04) & (t_wall > 0)
    t_table = -eye[2] / world_rays[..., 2]
    on_table = ~on_wall & (t_table > 0)
    depth[on_wall] = t_wall[on_wall]  # z-depth: the rays' camera z is 1
    depth[on_table] = t_table[on_table]
    rgb[on_wall] = WOOD
    rgb[on_table] = TABLE
    if grey_disc is not None:
        centre, radius = grey_disc
        rgb[on_wall & (np.linalg.norm(hit - centre, axis=-1) <= radius)] = NICKEL
    if grey_strip is not None:  # (centre (3,), half length along y, half height along z)
        centre, half_y, half_z = grey_strip
        inside = (np.abs(hit[..., 1] - centre[1]) <= half_y) & (np.abs(hit[..., 2] - centre[2]) <= half_z)
        rgb[on_wall & inside] = NICKEL
    if grey_band is not None:
        rgb[on_wall & (hit[..., 2] >= grey_band[0]) & (hit[..., 2] <= grey_band[1])] = NICKEL
    ys, zs = np.meshgrid(np.linspace(-0.05, 0.05, 51), np.linspace(0.0, 0.04, 21))
    face = np.stack([np.zeros(ys.size), ys.ravel(), zs.ravel()], 1)
    cloud = np.concatenate([face, face - [0.04, 0.0, 0.0], face * [0, 1, 0] + [-0.02, 0.0, 0.04]])
    return RGBDFrame(depth, K, pose, rgb, "wall"), cloud


def test_a_grey_disc_on_a_wooden_face_is_one_magnet_at_its_centre_facing_out():
    centre = np.array([0.0, 0.01, 0.02])
    frame, cloud = _wall_view((centre, 0.006))
    seen = find_magnets([frame], {"A": cloud}, TABLE_PLANE)
    (magnet,) = seen["A"]
    assert np.linalg.norm(magnet.point - centre) <= POINT_TOL
    assert np.degrees(np.arccos(np.clip(magnet.axis @ [1.0, 0.0, 0.0], -1, 1))) <= AXIS_TOL_DEG
    assert magnet.views == 1 and magnet.pixels >= MIN_PIXELS


def test_the_grey_table_beside_a_part_and_a_bare_part_show_no_magnet():
    """The table is as grey as a magnet, and meets the part's bottom edge; only pixels on the part, clear of
    the table, count."""
    frame, cloud = _wall_view()
    assert find_magnets([frame], {"A": cloud}, TABLE_PLANE) == {"A": []}


def test_grey_patches_too_large_or_too_small_to_be_a_magnet_are_not_one():
    band, cloud = _wall_view(grey_band=(0.01, 0.03))  # a grey strip right across the 10 cm face
    assert 0.1 > MAX_EXTENT and find_magnets([band], {"A": cloud}, TABLE_PLANE) == {"A": []}
    speck, cloud = _wall_view((np.array([0.0, 0.0, 0.02]), 0.0006))  # a few pixels
    assert find_magnets([speck], {"A": cloud}, TABLE_PLANE) == {"A": []}


def test_a_grey_crescent_is_not_a_disc():
    """What shows of a magnet mostly hidden behind an edge is a sliver of its rim: 12 mm by 2 mm here, enough
    pixels at this range, but not round, and its normal says nothing of the magnet's axis."""
    centre = np.array([0.0, 0.0, 0.02])
    strip, cloud = _wall_view(grey_strip=(centre, 0.006, 0.001), f=900.0)
    assert find_magnets([strip], {"A": cloud}, TABLE_PLANE) == {"A": []}
    disc, cloud = _wall_view((centre, 0.006), f=900.0)
    assert len(find_magnets([disc], {"A": cloud}, TABLE_PLANE)["A"]) == 1


def test_magnet_finding_rejects_frames_without_colour_and_bad_appearances():
    frame, cloud = _wall_view()
    grey_less = RGBDFrame(frame.depth, frame.K, frame.world_from_camera, None, "depth only")
    with pytest.raises(InputError, match="colour frames"):
        find_magnets([grey_less], {"A": cloud}, TABLE_PLANE)
    with pytest.raises(InputError, match="max_saturation"):
        MagnetAppearance(max_saturation=1.5)
    with pytest.raises(InputError, match="min_value"):
        MagnetAppearance(min_value=300)


def test_the_appearance_is_grey_whatever_the_shade_and_not_wood():
    shades = np.array([[[60, 61, 63], [190, 192, 196], [250, 250, 252]]], np.uint8)
    wood = np.array([[[200, 150, 90], [100, 75, 45], [230, 180, 120]]], np.uint8)
    assert MagnetAppearance().mask(shades).all() and not MagnetAppearance().mask(wood).any()


# -- the build's use of them (no simulator) ------------------------------------------------------------


def _handle_and_head():
    rng = np.random.default_rng(0)
    handle = rng.uniform([-0.1, -0.01, 0.0], [0.1, 0.01, 0.02], (400, 3))
    head = rng.uniform([0.3, -0.02, 0.0], [0.34, 0.02, 0.05], (400, 3))
    return {"B": handle, "D": head}


def _seen(part, point, axis):
    return types.SimpleNamespace(part=part, point=np.asarray(point, float), axis=np.asarray(axis, float))


def test_a_seen_axis_snaps_to_its_part_face_within_the_snap_angle_and_not_beyond():
    from toolmacgyver.build.places import SNAP_ANGLE_DEG, seen_magnets

    clouds = _handle_and_head()
    near = np.radians(SNAP_ANGLE_DEG / 2)
    far = np.radians(SNAP_ANGLE_DEG * 2)
    tilted = [np.cos(near), np.sin(near), 0.0], [np.cos(far), 0.0, np.sin(far)]
    magnets = seen_magnets(clouds, {"B": [_seen("B", [0.1, 0, 0.01], tilted[0])], "D": [], "C": []})
    assert set(magnets) == {"B"}  # parts without a seen magnet are left out
    ((point, axis),) = magnets["B"]
    assert np.allclose(point, [0.1, 0, 0.01])  # the point is where the disc was seen
    assert np.allclose(axis, [1.0, 0.0, 0.0], atol=0.02)  # the box follows the cloud, to within its spread
    ((_, kept),) = seen_magnets(clouds, {"B": [_seen("B", [0.1, 0, 0.01], tilted[1])]})["B"]
    assert np.allclose(kept, tilted[1])


def test_constructions_whose_parts_all_show_a_magnet_come_first_in_the_ranking_order():
    from toolmacgyver.build.places import by_seen_magnets

    ranking = [types.SimpleNamespace(parts=p) for p in (("B", "C"), ("B", "D"), ("A", "C"), ("C", "D"))]
    magnets = {"B": [object()], "D": [object()], "A": [object()]}
    ordered = by_seen_magnets(list(enumerate(ranking)), magnets)
    assert [i for i, _ in ordered] == [1, 0, 2, 3]  # B+D; then one part bare each, in rank order


def test_only_the_pairs_of_seen_magnets_are_tried_nearest_the_planners_first(monkeypatch):
    import toolmacgyver.build.places as places_module
    from toolmacgyver.build.places import AttachPoint, JointPlace, places_to_try

    clouds = _handle_and_head()
    seen = types.SimpleNamespace(clouds=clouds)
    planned = [
        (
            JointPlace(
                AttachPoint("B", np.array([0.1, 0.0, 0.01]), np.array([1.0, 0.0, 0.0]), "held"),
                AttachPoint("D", np.array([0.3, 0.0, 0.025]), np.array([-1.0, 0.0, 0.0]), "target"),
            ),
        )
    ]
    monkeypatch.setattr(places_module, "places", lambda *args: list(planned))
    b = (np.array([0.1, 0.0, 0.01]), np.array([1.0, 0.0, 0.0]))
    d_far = (np.array([0.34, 0.0, 0.025]), np.array([1.0, 0.0, 0.0]))
    d_near = (np.array([0.3, 0.0, 0.02]), np.array([-1.0, 0.0, 0.0]))
    magnets = {"B": [b], "D": [d_far, d_near]}
    tried = places_to_try(seen, None, "unknown", {}, magnets)
    assert len(tried) == 2  # the cameras saw every side: the other faces have no magnet to try
    near_first = [np.allclose(p[0].target.point, d[0]) for p, d in zip(tried, (d_near, d_far), strict=True)]
    assert near_first == [True, True] and all(np.allclose(p[0].held.point, b[0]) for p in tried)
    # a magnet seen on one part only: offered with every face of the other, as a found one is
    one_side = places_to_try(seen, None, "unknown", {}, {"B": [b]})
    assert sum(np.allclose(p[0].held.point, b[0]) for p in one_side) == 5
    assert places_to_try(seen, None, "known", {}, magnets) == planned


# -- in the simulator -----------------------------------------------------------------------------------


@pytest.mark.slow
@pytest.mark.parametrize(
    ("scenario", "seed"), [("hammer", 0), pytest.param("spatula", 2, marks=pytest.mark.long)]
)
def test_every_magnet_is_seen_once_where_it_is_and_nothing_else(scenario, seed):
    """Each magnet as the build uses it (its axis snapped to its part's face, :func:`seen_magnets`). The
    spatula's blade is 4 mm thick and its magnets 12 mm wide: their inner faces show too."""
    from toolmacgyver.build import BuildOptions
    from toolmacgyver.build.places import seen_magnets
    from toolmacgyver.build.scene import initial_scene, look, look_for_magnets, make_build_env
    from toolmacgyver.scenario import load_scenario

    env = make_build_env(load_scenario(scenario), BuildOptions(seed=seed))
    try:
        initial_scene(env, seed)
        colours = env.mj_model.site_rgba.copy()
        perceived = look(env, rng=np.random.default_rng(seed))
        found = look_for_magnets(env, perceived)
        assert np.array_equal(env.mj_model.site_rgba, colours)  # the viewer's pole colours are back
        seen = seen_magnets(perceived.clouds, found)
        model, data = env.mj_model, env.mj_data
        for part_id, part in env.parts.items():
            sites = [model.site(name).id for name in part.magnet_sites]
            assert len(found[part_id]) == len(sites) == len(seen.get(part_id, [])), part_id
            for point, axis in seen.get(part_id, []):
                errors = [
                    (
                        np.linalg.norm(point - data.site_xpos[s]),
                        np.degrees(np.arccos(np.clip(axis @ data.site_xmat[s].reshape(3, 3)[:, 2], -1, 1))),
                    )
                    for s in sites
                ]
                distance, angle = min(errors)
                assert distance <= SIM_POINT_TOL[scenario] and angle <= SIM_AXIS_TOL_DEG, (
                    part_id,
                    distance,
                    angle,
                )
    finally:
        env.close()


def test_a_recording_shows_each_seen_magnet_with_its_axis(tmp_path):
    from toolmacgyver.segmentation.magnets import SeenMagnet
    from toolmacgyver.viz import read_recording
    from toolmacgyver.viz.perception import log_seen_magnets
    from toolmacgyver.viz.readback import column_values
    from toolmacgyver.viz.stream import close_recording, open_recording

    seen = {
        "B": [SeenMagnet("B", np.array([0.1, 0.0, 0.81]), np.array([1.0, 0.0, 0.0]), 400, 3)],
        "C": [],
    }
    path = tmp_path / "magnets.rrd"
    stream = open_recording(path)
    log_seen_magnets(stream, seen)
    close_recording(stream)
    contents = read_recording(path)
    assert "/world/parts/B/seen_magnets" in contents.entities
    assert "/world/parts/C/seen_magnets" not in contents.entities  # nothing seen, nothing drawn
    ((_, positions),) = column_values(path, "world/parts/B/seen_magnets", "Points3D:positions")
    assert np.allclose(positions, [[0.1, 0.0, 0.81]])
