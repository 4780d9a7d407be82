"""Mesh segmentation into m components, grasp part first: library tools, real meshes, odd input."""

from __future__ import annotations

import itertools
from pathlib import Path

import numpy as np
import pytest
import trimesh
from scipy.spatial import cKDTree
from scipy.spatial.transform import Rotation

from toolmacgyver.errors import InputError
from toolmacgyver.segmentation import score_segmentation, segment_mesh
from toolmacgyver.segmentation._sdf import shape_diameter
from toolmacgyver.segmentation._sdf_raycast import RayCaster
from toolmacgyver.segmentation.mesh_graphcut import alpha_expansion, potts_energy
from toolmacgyver.tools import TOOLS, load_labelled_points, load_mesh, make_tool

LIBRARY_ACCURACY_TOL = 0.97  # face-area-weighted, after the best label matching (issue 4's figure)
SDF_ONLY_ACCURACY_TOL = 0.95  # the SDF graph cut alone, without the bodies as pieces
REAL_ACCURACY_TOL = 0.90  # against labels carried from the STARS point cloud (issue 4's figure)
RAY_TOL = 2e-3  # [m] chord error of an icosphere(4) of radius 1 against the analytic sphere
PLANE_TOL = 1e-9  # [m] a hit point lies on the plane of the triangle hit
LABEL_AGREEMENT_TOL = 0.99  # the same tool, rigidly moved, segments the same

STARS = Path(__file__).resolve().parents[1] / ".." / "shared" / "data" / "meshes" / "stars-workshop-tools"
needs_data = pytest.mark.skipif(not STARS.is_dir(), reason="../shared/data is absent")


def _moved(tool, rng):
    matrix = np.eye(4)
    matrix[:3, :3] = Rotation.random(random_state=int(rng.integers(1 << 31))).as_matrix()
    matrix[:3, 3] = rng.normal(scale=0.3, size=3)
    return tool.transformed(matrix)


@pytest.mark.parametrize("name", sorted(TOOLS))
def test_library_tools_segment_handle_first(name):
    rng = np.random.default_rng(2024)
    tool = _moved(make_tool(name, rng=rng), rng)
    seg = segment_mesh(tool.mesh, tool.m, rng=np.random.default_rng(0))
    score = score_segmentation(seg.face_labels, tool.face_labels, tool.mesh.area_faces)
    assert score.accuracy >= LIBRARY_ACCURACY_TOL, (name, score)
    assert score.grasp_first, (name, seg.grasp_rule, seg.thickness)
    assert seg.face_labels.shape == (len(tool.mesh.faces),)
    assert len(seg.components) == tool.m
    assert sum(len(c.faces) for c in seg.components) == len(tool.mesh.faces)


@pytest.mark.parametrize("name", ["spoon", "spatula", "screwdriver", "mallet"])
def test_sdf_graph_cut_alone(name):
    rng = np.random.default_rng(7)
    tool = _moved(make_tool(name, rng=rng), rng)
    seg = segment_mesh(tool.mesh, tool.m, use_bodies=False)
    assert seg.method == "sdf"
    score = score_segmentation(seg.face_labels, tool.face_labels, tool.mesh.area_faces)
    assert score.accuracy >= SDF_ONLY_ACCURACY_TOL and score.grasp_first, (name, score)


def test_rigid_motion_does_not_change_the_segmentation():
    rng = np.random.default_rng(3)
    tool = make_tool("spatula", rng=rng)
    a = segment_mesh(tool.mesh, 2, rng=np.random.default_rng(1), use_bodies=False)
    b = segment_mesh(_moved(tool, rng).mesh, 2, rng=np.random.default_rng(1), use_bodies=False)
    agree = tool.mesh.area_faces[a.face_labels == b.face_labels].sum() / tool.mesh.area
    assert agree >= LABEL_AGREEMENT_TOL


def test_same_seed_same_labels():
    tool = make_tool("ladle")
    a = segment_mesh(tool.mesh, 2, rng=np.random.default_rng(4), use_bodies=False)
    b = segment_mesh(tool.mesh, 2, rng=np.random.default_rng(4), use_bodies=False)
    np.testing.assert_array_equal(a.face_labels, b.face_labels)


def test_non_watertight_mesh():
    tool = make_tool("hammer")
    keep = np.arange(len(tool.mesh.faces)) % 7 != 0  # punch holes everywhere
    mesh = tool.mesh.submesh([np.flatnonzero(keep)], append=True, repair=False)
    assert not mesh.is_watertight
    for use_bodies in (True, False):
        seg = segment_mesh(mesh, 2, use_bodies=use_bodies)
        score = score_segmentation(seg.face_labels, tool.face_labels[keep], mesh.area_faces)
        assert score.accuracy >= LIBRARY_ACCURACY_TOL and score.grasp_first, (use_bodies, score)


def test_triangle_soup_and_multi_component_mesh():
    tool = make_tool("rake")  # handle, bar and 10 tines: 12 bodies
    soup = trimesh.Trimesh(
        tool.mesh.triangles.reshape(-1, 3), np.arange(3 * len(tool.mesh.faces)).reshape(-1, 3), process=False
    )
    seg = segment_mesh(soup, 2)
    score = score_segmentation(seg.face_labels, tool.face_labels, soup.area_faces)
    assert score.accuracy >= LIBRARY_ACCURACY_TOL and score.grasp_first
    assert seg.pieces >= 2


def test_two_separate_boxes():
    boxes = trimesh.util.concatenate(
        [
            trimesh.creation.box((0.1, 0.1, 0.1)),
            trimesh.creation.box(
                (0.1, 0.1, 0.1), transform=trimesh.transformations.translation_matrix((0.3, 0, 0))
            ),
        ]
    )
    seg = segment_mesh(boxes, 2)
    truth = np.r_[np.zeros(12, int), np.ones(12, int)]
    assert score_segmentation(seg.face_labels, truth, boxes.area_faces).accuracy == pytest.approx(1.0)
    with pytest.raises(InputError, match=r"at most 2"):
        segment_mesh(boxes, 3)


def test_one_component():
    tool = make_tool("spoon")
    seg = segment_mesh(tool.mesh, 1)
    assert seg.m == 1 and np.all(seg.face_labels == 0) and seg.grasp_rule == "single"


def test_bad_input():
    sphere = trimesh.creation.icosphere(3)
    with pytest.raises(InputError, match=r"m = 2 components asked, but the mesh splits into at most 1"):
        segment_mesh(sphere, 2)  # no parts of distinct thickness, one body
    with pytest.raises(InputError, match=r"mesh with 12 faces"):
        segment_mesh(trimesh.creation.box(), 13)
    for m in (0, 1.5, True, "2"):
        with pytest.raises(InputError, match="m must be a positive int"):
            segment_mesh(sphere, m)
    with pytest.raises(InputError, match="no faces"):
        segment_mesh(trimesh.Trimesh(), 2)
    with pytest.raises(InputError, match=r"needs a trimesh\.Trimesh"):
        segment_mesh(sphere.vertices, 2)
    nan = sphere.copy()
    nan.vertices[0, 0] = np.nan
    with pytest.raises(InputError, match="non-finite"):
        segment_mesh(nan, 2)
    for option, value in (("max_sdf_faces", 10), ("rays", 2.5), ("samples", True)):
        with pytest.raises(InputError, match=f"{option} must be an int"):
            segment_mesh(sphere, 2, **{option: value})
    with pytest.raises(InputError, match="smoothness must be a finite number"):
        segment_mesh(sphere, 2, smoothness=-1.0)
    flat = trimesh.Trimesh(np.zeros((3, 3)), [[0, 1, 2]], process=False)
    with pytest.raises(InputError, match="zero surface area"):
        segment_mesh(flat, 1)


def test_score_is_invariant_to_label_names():
    rng = np.random.default_rng(0)
    truth = rng.integers(0, 3, 100)
    areas = rng.random(100)
    swapped = np.array([2, 0, 1])[truth]
    score = score_segmentation(swapped, truth, areas)
    assert score.accuracy == pytest.approx(1.0) and not score.grasp_first
    assert score_segmentation(truth, truth, areas).grasp_first
    with pytest.raises(InputError, match="shapes differ"):
        score_segmentation(truth[:5], truth, areas)


def test_ray_caster_against_a_sphere():
    sphere = trimesh.creation.icosphere(4)
    caster = RayCaster.from_triangles(sphere.triangles)
    rng = np.random.default_rng(1)
    origins = rng.normal(scale=0.2, size=(2000, 3))
    directions = rng.normal(size=(2000, 3))
    directions /= np.linalg.norm(directions, axis=1, keepdims=True)
    t, face = caster.first_hit(origins, directions)
    b = np.einsum("ij,ij->i", origins, directions)
    expected = -b + np.sqrt(b * b - (origins * origins).sum(axis=1) + 1.0)
    assert np.all(face >= 0)
    np.testing.assert_allclose(t, expected, atol=RAY_TOL)
    hits = origins + t[:, None] * directions
    off_plane = np.einsum("ij,ij->i", hits - sphere.triangles[face, 0], sphere.face_normals[face])
    assert np.abs(off_plane).max() < PLANE_TOL
    t, face = caster.first_hit(np.full((3, 3), 5.0), np.tile([1.0, 0, 0], (3, 1)))
    assert np.all(face == -1) and np.all(np.isinf(t))


def test_shape_diameter_measures_thickness():
    rng = np.random.default_rng(2)
    for thickness in (0.002, 0.01):
        plate = trimesh.creation.box((0.2, 0.2, thickness))
        plate = trimesh.Trimesh(*trimesh.remesh.subdivide_to_size(plate.vertices, plate.faces, 0.02))
        top = np.flatnonzero(plate.face_normals[:, 2] > 0.99)
        sdf = shape_diameter(plate, top, rng=rng)
        # Rays within a 60 degree half-cone: lengths between t and 2 t; the robust mean is near the middle.
        assert np.all((sdf >= thickness) & (sdf <= 2 * thickness)), (thickness, sdf.min(), sdf.max())
    open_plate = trimesh.Trimesh(np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0.0]]), [[0, 1, 2]])
    assert np.isnan(shape_diameter(open_plate, np.array([0]), rng=rng)).all()  # no far side


def test_alpha_expansion_matches_brute_force():
    rng = np.random.default_rng(5)
    for _ in range(10):
        n, k = 6, 3
        unary = rng.random((n, k))
        edges = np.array([e for e in itertools.combinations(range(n), 2) if rng.random() < 0.5]).reshape(
            -1, 2
        )
        weights = rng.random(len(edges))
        best = min(
            potts_energy(unary, edges, weights, np.array(f)) for f in itertools.product(range(k), repeat=n)
        )
        got = potts_energy(unary, edges, weights, alpha_expansion(unary, edges, weights))
        assert got <= 2.0 * best + 1e-12  # alpha-expansion's bound for the Potts model
        if k == 2:
            assert got == pytest.approx(best)


def _stars(name: str, groups: list[list[int]]):
    mesh = load_mesh(STARS / name / "mesh.ply", units="mm")
    points, labels = load_labelled_points(STARS / name / "point-cloud.ply")
    nearest = labels[cKDTree(points).query(mesh.triangles_center)[1]]
    truth = np.zeros(len(nearest), int)
    for part, members in enumerate(groups):
        truth[np.isin(nearest, members)] = part
    return mesh, truth


@needs_data
def test_stars_screwdriver_and_hammer():
    for name, groups in (("Screwdriver", [[0], [1]]), ("Hammer", [[0, 2], [1]])):  # handle (and shaft) first
        mesh, truth = _stars(name, groups)
        seg = segment_mesh(mesh, 2)
        score = score_segmentation(seg.face_labels, truth, mesh.area_faces)
        assert score.accuracy >= REAL_ACCURACY_TOL and score.grasp_first, (name, score)
    assert len(mesh.faces) > 100_000  # the hammer: a 116k-face, non-watertight mesh
