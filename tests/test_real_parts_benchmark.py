"""Properties of the scene and view generation of ``benchmarks/real_parts.py`` on small synthetic cases."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

import numpy as np
import pytest
import trimesh

_PATH = Path(__file__).resolve().parents[1] / "benchmarks" / "real_parts.py"
_SPEC = importlib.util.spec_from_file_location("real_parts_benchmark", _PATH)
rp = importlib.util.module_from_spec(_SPEC)
sys.modules[_SPEC.name] = rp  # dataclasses look their module up there
_SPEC.loader.exec_module(rp)

BOX_HALF = np.array([0.05, 0.03, 0.02])
"""Half sides [m] of the test box."""
ON_SURFACE = 1e-7
"""[m] exact depth back-projects onto the surface to float precision."""


def _box(name: str = "box", half=BOX_HALF) -> rp.RealObject:
    return rp.RealObject(name, trimesh.creation.box(extents=2 * np.asarray(half)))


def _on_table(obj: rp.RealObject) -> np.ndarray:
    """The box resting on its largest face at the origin, its top at z = 2 BOX_HALF[2]."""
    pose = np.eye(4)
    pose[2, 3] = -obj.mesh.bounds[0, 2]
    return pose


def _distance_to_box(points: np.ndarray, pose: np.ndarray, half=BOX_HALF) -> np.ndarray:
    """Unsigned distance [m] of world points to the surface of the axis-aligned box placed at ``pose``."""
    local = np.abs(trimesh.transform_points(points, np.linalg.inv(pose)))
    outside = np.linalg.norm(np.maximum(local - half, 0.0), axis=1)
    inside = np.maximum((half - local).min(axis=1), 0.0)
    return np.where(outside > 0, outside, inside)


def test_exact_view_of_a_box_lies_on_its_surface_and_sees_the_top():
    box = _box()
    pose = _on_table(box)
    camera = rp.look_at(pose[:3, 3], azimuth=0.3, elevation=np.radians(60.0), distance=0.6)
    view = rp.noisy_view(box, pose, camera, np.random.default_rng(0), noise=rp.EXACT)
    assert len(view.points) > 1000
    assert np.max(_distance_to_box(view.points, pose)) < ON_SURFACE
    top = 2 * BOX_HALF[2]
    assert np.count_nonzero(np.abs(view.points[:, 2] - top) < ON_SURFACE) > 0.3 * len(view.points)
    # The camera sees the front: no point on the faces turned away from it.
    direction = camera[:3, 3] - pose[:3, 3]
    local = trimesh.transform_points(view.points, np.linalg.inv(pose))
    back_x = np.abs(local[:, 0] + np.sign(direction[0]) * BOX_HALF[0]) < ON_SURFACE
    assert not back_x.any()


def test_noisy_view_stays_near_the_surface_within_the_noise():
    box = _box()
    pose = _on_table(box)
    camera = rp.look_at(pose[:3, 3], azimuth=1.0, elevation=np.radians(50.0), distance=0.8)
    noise = rp.NoiseModel(flying=0.0)
    view = rp.noisy_view(box, pose, camera, np.random.default_rng(1), noise=noise)
    sigma = float(noise.sigma(0.8 + np.linalg.norm(BOX_HALF)))
    distance = _distance_to_box(view.points, pose)
    assert np.median(distance) < sigma  # along-ray noise, seen obliquely: most points well within a sigma
    assert np.percentile(distance, 99.9) < 5 * sigma
    assert view.dropped > 0 and view.flying == 0
    assert view.points[:, 2].min() >= noise.table_margin  # the table's margin is removed


def test_grazing_pixels_are_dropped():
    box = _box()
    pose = _on_table(box)
    camera = rp.look_at(pose[:3, 3], azimuth=0.0, elevation=np.radians(10.0), distance=0.6)  # top at 80 deg
    top = 2 * BOX_HALF[2]

    def top_face_points(grazing_deg: float):
        noise = rp.NoiseModel(
            sigma_ref=0.0, grazing_deg=grazing_deg, dropout=0.0, flying=0.0, table_margin=0.0
        )
        view = rp.noisy_view(box, pose, camera, np.random.default_rng(2), noise=noise)
        inner = (np.abs(view.points[:, :2] - pose[:2, 3]) < BOX_HALF[:2] - 1e-3).all(axis=1)
        return int(np.count_nonzero(inner & (np.abs(view.points[:, 2] - top) < ON_SURFACE))), view

    seen, _ = top_face_points(90.0)
    lost, view = top_face_points(75.0)
    assert seen > 20 and lost == 0
    assert view.grazing >= seen and len(view.points) > 0  # the front face (incidence 10 deg) stays


def test_flying_pixels_leave_the_surface_towards_the_table():
    box = _box()
    pose = _on_table(box)
    camera = rp.look_at(pose[:3, 3], azimuth=2.0, elevation=np.radians(45.0), distance=0.6)
    noise = rp.NoiseModel(sigma_ref=0.0, grazing_deg=90.0, dropout=0.0, flying=0.05, table_margin=0.0)
    view = rp.noisy_view(box, pose, camera, np.random.default_rng(3), noise=noise)
    off = _distance_to_box(view.points, pose) > 1e-4
    assert view.flying > 0 and 0 < np.count_nonzero(off) <= view.flying
    assert view.points[off, 2].min() >= -1e-9  # between the box and the table, never below it


def _catalogue():
    def tool(name: str, reference: str) -> rp.RealTool:
        handle = rp.RealObject(f"{name}:handle", trimesh.creation.cylinder(0.012, 0.2), tool=name)
        head = rp.RealObject(f"{name}:head", trimesh.creation.box((0.1, 0.03, 0.03)), tool=name)
        return rp.RealTool(name, reference, (handle, head), "test")

    tools = (tool("a/hammer", "hammer"), tool("b/hammer", "hammer"), tool("c/spoon", "spoon"))
    others = tuple(_box(f"o{i}", BOX_HALF * (1 + 0.1 * i)) for i in range(7))
    return tools, others


def test_generated_set_holds_the_tool_and_eight_distractors_and_repeats_per_seed():
    tools, others = _catalogue()
    first = rp.generate_set(5, 0, tools, others)
    parts = {p.name: p for p in first.parts}
    assert len(first.parts) == rp.PARTS_PER_SET == 10
    assert len(parts) == 10
    assert [parts[n].obj for n in first.truth] == list(first.tool.components)
    names = [p.obj.name for p in first.parts]
    assert len(set(names)) == 10
    assert not any(n.startswith("b/hammer") for n in names)  # never a second tool of the same reference
    for part in first.parts:  # resting on the table, the camera above it within the ranges
        lowest = trimesh.transform_points(part.obj.hull.vertices, part.world_from_part)[:, 2].min()
        assert lowest == pytest.approx(0.0, abs=1e-9)
        height = part.world_from_camera[2, 3]
        assert 0.5 * np.sin(np.radians(35.0)) - 0.01 < height < 0.9 + 0.1

    again = rp.generate_set(5, 0, tools, others)
    assert [p.obj.name for p in again.parts] == names
    for a, b in zip(first.parts, again.parts, strict=True):
        np.testing.assert_array_equal(a.world_from_part, b.world_from_part)
        np.testing.assert_array_equal(a.world_from_camera, b.world_from_camera)
    other = rp.generate_set(6, 0, tools, others)
    assert [p.obj.name for p in other.parts] != names or not np.allclose(
        other.parts[0].world_from_part, first.parts[0].world_from_part
    )
    assert rp.generate_set(5, 2, tools, others).tool is tools[2]  # the tools take turns


def test_resting_faces_of_a_box_are_its_six_faces_largest_first_most_likely():
    normals, weights = rp.resting_faces(_box("rest"))
    assert len(normals) == 6 and weights.sum() == pytest.approx(1.0)
    largest = np.abs(normals[np.argmax(weights)])
    np.testing.assert_allclose(largest, [0, 0, 1], atol=1e-9)  # the 10 x 6 cm faces
