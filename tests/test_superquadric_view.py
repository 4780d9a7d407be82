"""Single-view fitting with a viewpoint: space carving, mirror completion, the point budget, the rescue gate,
and the viewpoint's validation and its way in from files (PLY header) and the CLI."""

import json

import numpy as np
import pytest
import trimesh

from toolmacgyver.cli import main
from toolmacgyver.errors import InputError
from toolmacgyver.planner import Shape
from toolmacgyver.superquadric import (
    FitOptions,
    Superquadric,
    ViewOptions,
    _carving,
    _implicit,
    _lm,
    _search,
    _views,
    chamfer_distance,
    fit,
    relative_chamfer,
)
from toolmacgyver.superquadric._rotation import so3_exp
from toolmacgyver.tools import file_viewpoint

JACOBIAN_RTOL = 1e-5
"""Largest |analytic - central difference| of the carving residual, relative to the column's norm."""
SURFACE_TOL = 1e-9
"""Largest |log F| of the carving's surface samples of an SQ (they lie on it)."""
SUBSAMPLE_CD_TOL = 1.5
"""A fit from the voxel budget is within this factor of the random budget's relative Chamfer distance
(both at the sampling floor on clean clouds)."""
VIEW_GAIN = 0.5
"""A handle-like part seen from one side by a noisy depth camera, fitted with its viewpoint: median relative
Chamfer distance to the whole true surface at most this fraction of the plain fit without (no viewpoint, no
containment; measured 0.03-0.25)..."""
CONTAIN_GAIN = 0.5
"""... and so is the fit without a viewpoint held within the view's box (``FitOptions(contain=True)``, as the
planner fits parts; measured 0.05-0.35)."""
DEPTH_NOISE = 0.0015
"""Depth noise [m] along the rays (a VGA structured-light sensor at 0.5 m)."""
EXACT_VIEW_CD = 0.02
"""Median relative Chamfer distance of fits with the viewpoint to perspective views of exact SQs (the
benchmark's failure threshold)."""
CENTRE_TOL = 0.05
"""|rim centre - true centre| / |a| of a sphere seen in perspective (the perspective offset is exact there)."""


def perspective_view(truth: Superquadric, camera: np.ndarray, n: int, rng: np.random.Generator) -> np.ndarray:
    """Surface samples that ``camera`` sees (outward normal towards it; a convex SQ does not occlude itself)."""
    dense = truth.sample(6 * n, rng=rng)
    h = 1e-7 * float(truth.scales.min())
    grad = np.stack(
        [
            truth.log_inside_outside(dense + h * e) - truth.log_inside_outside(dense - h * e)
            for e in np.eye(3)
        ],
        axis=1,
    )
    seen = dense[np.einsum("ij,ij->i", grad, camera - dense) > 0.0]
    return seen[rng.permutation(len(seen))[:n]]


def test_carving_samples_lie_on_the_surface_and_its_jacobian_matches_finite_differences():
    rng = np.random.default_rng(40)
    theta = np.concatenate(
        [np.log([0.5, 0.8, 1.2]), [0.7, 1.3], 0.3 * rng.normal(size=3), [0.2, -0.3], 0.1 * rng.normal(size=3)]
    )[None]
    frames = np.eye(3)[None]
    samples = _carving.surface_samples(theta, frames)
    sq = Superquadric(
        scales=np.exp(theta[0, :3]),
        exponents=theta[0, 3:5],
        rotation=frames[0] @ so3_exp(theta[0, 5:8]),
        translation=theta[0, 10:],
        taper=theta[0, 8:10],
    )
    assert np.abs(sq.log_inside_outside(samples[0])).max() < SURFACE_TOL
    truth = np.concatenate([np.log([0.6, 0.6, 1.0]), [1.0, 1.0], np.zeros(8)])[None]
    surface = _carving.surface_samples(truth, frames)
    camera = np.array([0.3, -0.2, -6.0])
    carving = _carving.view_carving(surface[0][surface[0][:, 2] < 0], camera, margin=0.05)
    r, jac = carving.residual(theta, frames, jacobian=True)
    assert np.count_nonzero(r) > 10  # the SQ reaches outside the silhouette: the test has something to check
    h = 1e-7
    for p in range(_implicit.N_PARAMS):
        step = np.zeros_like(theta)
        step[0, p] = h
        fd = (
            carving.residual(theta + step, frames, jacobian=False)[0]
            - carving.residual(theta - step, frames, jacobian=False)[0]
        ) / (2 * h)
        assert np.linalg.norm(fd - jac[:, p]) <= JACOBIAN_RTOL * max(np.linalg.norm(fd), 1.0)


def test_rim_centre_of_a_sphere_in_perspective_is_its_centre():
    rng = np.random.default_rng(41)
    sphere = Superquadric.from_params((0.3, 0.3, 0.3), (1.0, 1.0), translation=(0.1, -0.2, 0.4))
    camera = sphere.translation + np.array([0.5, 1.2, 0.9])  # 0.52 m away: a strong perspective
    view = perspective_view(sphere, camera, 4000, rng)
    centre = _carving.rim_centre(view, camera)
    assert np.linalg.norm(centre - sphere.translation) < CENTRE_TOL * np.linalg.norm(sphere.scales)


def noisy_depth_view(mesh, camera: np.ndarray, n: int, rng: np.random.Generator) -> np.ndarray:
    """What a depth camera at ``camera`` sees of a convex mesh: the surface facing it, with depth noise
    along the rays (``DEPTH_NOISE``)."""
    points, face = trimesh.sample.sample_surface_even(mesh, 8 * n, seed=int(rng.integers(1 << 30)))
    seen = points[np.einsum("ij,ij->i", mesh.face_normals[face], camera - points) > 0.0]
    seen = seen[rng.permutation(len(seen))[:n]]
    rays = (seen - camera) / np.linalg.norm(seen - camera, axis=1, keepdims=True)
    return seen + rays * rng.normal(scale=DEPTH_NOISE, size=(len(seen), 1))


@pytest.mark.parametrize(
    ("shape", "seed"),
    [
        ("cylinder", 50),
        ("capsule", 51),
        ("box", 52),
    ],
)
def test_a_handle_seen_from_one_side_fits_closer_with_its_viewpoint_or_held_in_its_box(shape, seed):
    # A real handle is no exact SQ, and a depth view of it is noisy: without the viewpoint a plate or slab
    # reaching far behind the visible side fits the view as well (the failure the issue reports), unless
    # the fit is held within the view's box, as deep again behind it as the view is deep.
    rng = np.random.default_rng(seed)
    mesh = {
        "cylinder": lambda: trimesh.creation.cylinder(radius=0.015, height=0.28, sections=48),
        "capsule": lambda: trimesh.creation.capsule(radius=0.02, height=0.2),
        "box": lambda: trimesh.creation.box((0.03, 0.05, 0.25)),
    }[shape]()
    mesh.apply_transform(trimesh.transformations.random_rotation_matrix(rng.random(3)))
    truth = mesh.sample(20_000, seed=1)
    size = np.linalg.norm(mesh.bounding_box_oriented.primitive.extents / 2.0)
    plain, contained = FitOptions(), FitOptions(contain=True)
    ratios = []
    for k in range(3):
        direction = rng.normal(size=3)
        camera = 0.7 * direction / np.linalg.norm(direction)
        view = noisy_depth_view(mesh, camera, 2000, rng)
        cds = [
            chamfer_distance(
                fit(view, rng=k, viewpoint=v, options=o).superquadric.sample(20_000, rng=0), truth
            )
            / size
            for v, o in ((camera, None), (None, contained), (None, plain))
        ]
        ratios.append((cds[0] / cds[2], cds[1] / cds[2]))
    with_viewpoint, held_in_box = np.median(ratios, axis=0)
    assert with_viewpoint <= VIEW_GAIN
    assert held_in_box <= CONTAIN_GAIN


def test_an_exact_sq_view_is_fitted_from_the_data_not_the_mirror():
    # Where the view pins the SQ down (an exact SQ), the fit with the viewpoint lets the data win over the
    # mirrored guess (ViewOptions.release_ratio) and ends near the truth.
    rng = np.random.default_rng(53)
    cds = []
    for k in range(4):
        truth = Superquadric.from_params(
            rng.uniform(0.3, 1.0, 3), rng.uniform(0.3, 1.7, 2), quat_wxyz=rng.normal(size=4)
        )
        direction = rng.normal(size=3)
        camera = truth.translation + 4.0 * np.linalg.norm(truth.scales) * direction / np.linalg.norm(
            direction
        )
        view = perspective_view(truth, camera, 1000, rng)
        cds.append(relative_chamfer(fit(view, rng=k, viewpoint=camera).superquadric, truth, rng=0))
    assert np.median(cds) <= EXACT_VIEW_CD


def test_without_a_viewpoint_the_fit_is_unchanged_by_the_view_options():
    rng = np.random.default_rng(45)
    truth = Superquadric.from_params((0.04, 0.07, 0.12), (0.5, 1.4), quat_wxyz=rng.normal(size=4))
    cloud = truth.sample(800, rng=rng)
    plain = fit(cloud, rng=3).superquadric
    other = fit(cloud, rng=3, options=FitOptions(view=ViewOptions(max_points=50, carving=False))).superquadric
    for name in ("scales", "exponents", "rotation", "translation", "taper"):
        assert np.array_equal(getattr(plain, name), getattr(other, name))


def test_voxel_budget_keeps_the_fit_quality():
    rng = np.random.default_rng(46)
    for k in range(3):
        truth = Superquadric.from_params(
            rng.uniform(0.2, 1.0, 3), rng.uniform(0.3, 1.7, 2), quat_wxyz=rng.normal(size=4)
        )
        # A depth sensor's density: much denser on one side (as near a camera).
        cloud = truth.sample(6000, rng=rng)
        side = cloud @ rng.normal(size=3)
        cloud = cloud[rng.random(len(cloud)) < np.where(side > np.median(side), 1.0, 0.1)]
        cds = [
            relative_chamfer(fit(cloud, rng=k, options=FitOptions(subsampling=s)).superquadric, truth, rng=0)
            for s in ("random", "voxel")
        ]
        assert cds[1] <= SUBSAMPLE_CD_TOL * max(cds[0], 0.01)


def test_voxel_subsample_respects_the_budget_and_spreads_the_points():
    rng = np.random.default_rng(47)
    dense = rng.normal(scale=0.01, size=(9000, 3))
    sparse = rng.uniform(-1.0, 1.0, size=(1000, 3))
    cloud = np.vstack([dense, sparse])
    picked = _views.voxel_subsample(cloud, 300, rng)
    assert 0 < len(picked) <= 300
    assert len(np.unique(picked, axis=0)) == len(picked)
    # Random picks would take ~90% from the dense blob; one per voxel takes most from the spread part.
    assert np.mean(np.abs(picked).max(axis=1) > 0.05) > 0.5


def test_the_rescue_is_skipped_when_several_starts_reach_the_minimum():
    result = _lm.LMResult(
        theta=np.zeros((4, 13)),
        cost=np.array([1.0, 1.01, 5.0, 1.02]),
        loss_scale=1.0,
        iterations=np.zeros(4, int),
        converged=np.ones(4, bool),
        dropped=np.array([False, False, False, True]),
    )
    assert _search.agreement(result, 1.05) == 2  # the dropped one does not count
    assert _search.agreement(result, 1.001) == 1


@pytest.mark.parametrize(
    ("viewpoint", "message"),
    [
        ((0.0, 0.0), "viewpoint must be a camera centre"),
        ((0.0, np.nan, 1.0), "viewpoint must be a camera centre"),
        ("abc", "viewpoint must be a camera centre"),
        ((0.0, 0.0, 0.0), "lies inside the cloud's bounding box"),
    ],
)
def test_a_bad_viewpoint_is_refused_naming_the_field(viewpoint, message):
    cloud = np.random.default_rng(48).uniform(-1.0, 1.0, size=(200, 3))
    with pytest.raises(InputError, match=message):
        fit(cloud, viewpoint=viewpoint)


def test_view_options_are_validated():
    with pytest.raises(InputError, match=r"ViewOptions\.max_points"):
        ViewOptions(max_points=-1)
    with pytest.raises(InputError, match=r"ViewOptions\.carving_margin"):
        ViewOptions(carving_margin=0.0)
    with pytest.raises(InputError, match=r"FitOptions\.subsampling"):
        FitOptions(subsampling="nearest")
    with pytest.raises(InputError, match=r"FitOptions\.view"):
        FitOptions(view={"max_points": 10})


def test_shape_viewpoint_is_checked():
    with pytest.raises(InputError, match=r"Shape\.viewpoint needs points"):
        Shape(superquadric=Superquadric.from_params((1, 1, 1), (1, 1)), viewpoint=(0, 0, 1))
    with pytest.raises(InputError, match=r"Shape\.viewpoint"):
        Shape(points=np.zeros((20, 3)), viewpoint=(0, 1))


def write_ply(path, points, comments=()) -> None:
    header = ["ply", "format ascii 1.0", *(f"comment {c}" for c in comments)]
    header += [f"element vertex {len(points)}", "property float x", "property float y", "property float z"]
    body = [" ".join(f"{v:.6f}" for v in p) for p in points]
    path.write_text("\n".join([*header, "end_header", *body]) + "\n")


def test_the_viewpoint_is_read_from_a_ply_header(tmp_path):
    path = tmp_path / "view.ply"
    write_ply(path, np.zeros((3, 3)), comments=["made by a scanner", "viewpoint 0.1 -0.2 1.5"])
    assert np.allclose(file_viewpoint(path), [0.1, -0.2, 1.5])
    write_ply(path, np.zeros((3, 3)))
    assert file_viewpoint(path) is None
    write_ply(path, np.zeros((3, 3)), comments=["viewpoint 0.1 nope"])
    with pytest.raises(InputError, match="comment viewpoint X Y Z"):
        file_viewpoint(path)


def test_fit_command_takes_the_viewpoint_from_the_header_in_the_file_unit(tmp_path, capsys):
    rng = np.random.default_rng(49)
    truth = Superquadric.from_params((0.012, 0.015, 0.14), (0.3, 0.4), quat_wxyz=(1.0, 0.2, 0.3, 0.1))
    camera = np.array([0.1, 0.5, 0.4])
    view = perspective_view(truth, camera, 1500, rng)
    path = tmp_path / "stick.ply"
    write_ply(path, 1000.0 * view, comments=[f"viewpoint {' '.join(str(1000.0 * c) for c in camera)}"])
    assert main(["fit", f"{path}:mm", "--json"]) == 0
    record = json.loads(capsys.readouterr().out)
    assert np.allclose(record["viewpoint"], camera, atol=1e-6)
    assert main(["fit", f"{path}:mm", "--json", "--viewpoint", "none"]) == 0
    assert json.loads(capsys.readouterr().out)["viewpoint"] is None
    with pytest.raises(SystemExit):
        main(["fit", str(path), "--viewpoint", "1,2"])
    assert "--viewpoint must be auto, none, origin or X,Y,Z" in capsys.readouterr().err


def test_rank_command_fits_part_views_with_the_viewpoint_of_their_header(tmp_path, capsys):
    rng = np.random.default_rng(54)
    files = []
    for name, scales in (("handle", (0.012, 0.015, 0.14)), ("head", (0.02, 0.03, 0.05))):
        truth = Superquadric.from_params(scales, (0.3, 0.4), quat_wxyz=rng.normal(size=4))
        camera = np.array([0.2, 0.4, 0.5])
        path = tmp_path / f"{name}.ply"
        write_ply(
            path,
            perspective_view(truth, camera, 800, rng),
            comments=[f"viewpoint {' '.join(map(str, camera))}"],
        )
        files.append(str(path))
    assert main(["rank", "--reference", "hammer", "--parts", *files, "--json", "--top", "1"]) == 0
    assert json.loads(capsys.readouterr().out)["part_files"].keys() == {"handle", "head"}
    with pytest.raises(SystemExit):
        main(["rank", "--reference", "hammer", "--parts", *files, "--viewpoint", "nowhere"])
    assert "--viewpoint must be auto, none, origin or X,Y,Z" in capsys.readouterr().err
