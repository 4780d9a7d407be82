"""The reference-tool library: closed components at real size, labels, parameter validation, registry."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh

from toolmacgyver.errors import InputError
from toolmacgyver.tools import TOOLS, LabelledMesh, Param, ToolSpec, make_tool, random_tool_params, reference
from toolmacgyver.tools.library import register_tool

LENGTH_TOL = 1e-6  # [m] extent along the handle against the tool's overall_length
EDGE_TOL = 1.6  # longest edge may exceed max_edge by this factor (cap fans, shell rims)
REQUIRED = {"hammer", "spoon", "spatula", "screwdriver", "rake", "squeegee", "mallet", "ladle"}


def test_required_tools_are_registered():
    assert REQUIRED <= set(TOOLS)
    for spec in TOOLS.values():
        assert spec.components[0] == "handle"  # grasp part first
        assert len(spec.components) == 2


def _check_tool(tool: LabelledMesh, spec: ToolSpec) -> None:
    assert tool.face_labels.shape == (len(tool.mesh.faces),)
    assert set(np.unique(tool.face_labels)) == set(range(len(spec.components)))
    assert tool.mesh.is_watertight and tool.mesh.is_winding_consistent
    for i in range(tool.m):
        component = tool.component(i)
        assert component.is_watertight, (spec.name, i)
        assert component.is_winding_consistent
        assert component.volume > 0.0  # outward-wound closed bodies
    length = spec.overall_length(tool.params)
    assert abs(tool.mesh.extents[2] - length) < LENGTH_TOL, (spec.name, tool.mesh.extents[2], length)
    assert abs(tool.mesh.bounds[0, 2]) < LENGTH_TOL  # the handle's butt is at the origin


@pytest.mark.parametrize("name", sorted(TOOLS))
def test_default_tool_is_closed_labelled_and_real_size(name):
    spec = TOOLS[name]
    tool = make_tool(name)
    _check_tool(tool, spec)
    assert tool.params == spec.defaults
    assert 0.1 < tool.mesh.extents.max() < 2.0  # a hand tool or a garden tool, in metres
    max_edge = spec.overall_length(tool.params) / 60
    assert tool.mesh.edges_unique_length.max() < EDGE_TOL * max_edge


@pytest.mark.parametrize("name", sorted(TOOLS))
def test_random_tools_are_closed_and_sized(name):
    rng = np.random.default_rng(11)
    spec = TOOLS[name]
    for _ in range(3):
        params = random_tool_params(name, rng)
        for p in spec.params:
            assert p.random_low <= params[p.name] <= p.random_high
        _check_tool(make_tool(name, **params), spec)


def test_parameters_set_the_sizes():
    hammer = make_tool("hammer", length=0.4, head_length=0.14)
    head = hammer.component(1)
    np.testing.assert_allclose(head.extents[0], 0.14, atol=LENGTH_TOL)
    np.testing.assert_allclose(hammer.mesh.extents[2], 0.4, atol=LENGTH_TOL)
    spoon = make_tool("spoon", scoop_width=0.05, scoop_depth=0.015)
    np.testing.assert_allclose(spoon.component(1).extents[:2], (0.05, 0.015), atol=1e-4)
    rake = make_tool("rake", head_width=0.5)
    np.testing.assert_allclose(rake.component(1).extents[0], 0.5, atol=LENGTH_TOL)


def test_rng_draws_unspecified_parameters():
    a = make_tool("spatula", rng=np.random.default_rng(3), blade_angle=0.0)
    b = make_tool("spatula", rng=np.random.default_rng(3), blade_angle=0.0)
    assert a.params == b.params and a.params["blade_angle"] == 0.0
    assert a.params != TOOLS["spatula"].defaults
    np.testing.assert_array_equal(a.mesh.vertices, b.mesh.vertices)


def test_reference_is_make_tool_with_defaults():
    a, b = reference("ladle", bowl_radius=0.05), make_tool("ladle", bowl_radius=0.05)
    np.testing.assert_array_equal(a.mesh.faces, b.mesh.faces)
    assert a.params == b.params


def test_max_edge_controls_tessellation():
    coarse, fine = make_tool("mallet", max_edge=0.01), make_tool("mallet", max_edge=0.004)
    assert len(fine.mesh.faces) > 3 * len(coarse.mesh.faces)
    assert fine.mesh.edges_unique_length.max() < EDGE_TOL * 0.004
    with pytest.raises(InputError, match="max_edge must be a positive length"):
        make_tool("mallet", max_edge=0.0)


@pytest.mark.parametrize(
    ("name", "params", "match"),
    [
        ("crowbar", {}, r"unknown tool 'crowbar'; valid: hammer, ladle, mallet"),
        ("hammer", {"colour": 1.0}, r"hammer has no parameter 'colour'; valid: length, handle_width"),
        ("hammer", {"length": 2.0}, r"'length' = 2 m is outside the valid range \[0.15, 0.5\] m"),
        ("hammer", {"length": float("nan")}, "outside the valid range"),
        ("hammer", {"length": "long"}, r"'length' must be a number \[m\], got 'long'"),
        ("hammer", {"length": True}, "must be a number"),
        ("hammer", {"length": 0.16, "head_height": 0.06}, "at most a third of length"),
        ("spatula", {"blade_angle": 1.0}, r"\[0, 0.8\] rad"),
        ("spoon", {"shell_thickness": 0.004, "scoop_depth": 0.006}, "shell_thickness must be below"),
        ("screwdriver", {"blade_radius": 0.008, "handle_radius": 0.01}, "blade_radius must be below"),
    ],
)
def test_invalid_parameters(name, params, match):
    with pytest.raises(InputError, match=match):
        make_tool(name, **params)


def test_every_check_rejects_something():
    bad = {
        "mallet": {"handle_radius": 0.025, "head_radius": 0.03},
        "ladle": {"bowl_depth": 0.09, "bowl_radius": 0.03},
        "rake": {"tine_radius": 0.008, "head_height": 0.012},
        "squeegee": {"rubber_thickness": 0.01, "holder_thickness": 0.008},
    }
    for name, params in bad.items():
        with pytest.raises(InputError, match=name):
            make_tool(name, **params)


def test_registry_refuses_duplicates_and_bad_specs():
    spec = TOOLS["hammer"]
    with pytest.raises(InputError, match="a tool named 'hammer' is already registered"):
        register_tool(spec)
    with pytest.raises(InputError, match="duplicate parameter names"):
        ToolSpec("twin", ("handle", "head"), (spec.params[0], spec.params[0]), spec.build, "")
    with pytest.raises(InputError, match="at least 2 components"):
        ToolSpec("stick", ("handle",), spec.params, spec.build, "")
    with pytest.raises(InputError, match="low <= random_low <= default"):
        Param("width", 0.5, 0.0, 0.1, "too wide a default")


def test_labelled_mesh_validation():
    box = trimesh.creation.box()
    labels = np.r_[np.zeros(6, int), np.ones(6, int)]
    with pytest.raises(InputError, match=r"face_labels must be \(12,\) int"):
        LabelledMesh(box, labels[:5], ("handle", "head"))
    with pytest.raises(InputError, match=r"labels must cover 0\.\.2"):
        LabelledMesh(box, labels, ("handle", "head", "tip"))
    with pytest.raises(InputError, match="must be distinct"):
        LabelledMesh(box, labels, ("handle", "handle"))
    with pytest.raises(InputError, match="non-empty trimesh"):
        LabelledMesh(trimesh.Trimesh(), np.zeros(0, int), ("a",))
    tool = LabelledMesh(box, labels, ("handle", "head"))
    assert not tool.face_labels.flags.writeable
    with pytest.raises(InputError, match="component index 2 out of range"):
        tool.component(2)
    with pytest.raises(InputError, match="n must be a positive int"):
        tool.component_points(0, 0, np.random.default_rng(0))
    with pytest.raises(InputError, match=r"world_from_tool must be \(4, 4\)"):
        tool.transformed(np.eye(3))


def test_component_points_lie_on_their_component():
    tool = make_tool("hammer")
    rng = np.random.default_rng(5)
    points = tool.component_points(1, 500, rng)
    head = tool.component(1)
    assert points.shape == (500, 3)
    # Every point is on one of the head's faces: inside its bounds, and on the box's surface.
    assert np.all(points >= head.bounds[0] - 1e-9) and np.all(points <= head.bounds[1] + 1e-9)
    on_face = np.isclose(np.abs(points - head.bounds.mean(axis=0)), head.extents / 2, atol=1e-9).any(axis=1)
    assert on_face.all()


def test_transformed_moves_mesh_keeps_labels():
    tool = make_tool("spoon")
    angle = 0.7
    matrix = trimesh.transformations.rotation_matrix(angle, (1, 0, 0), point=(0, 0, 0))
    matrix[:3, 3] = (0.1, 0.2, 0.3)
    moved = tool.transformed(matrix)
    np.testing.assert_array_equal(moved.face_labels, tool.face_labels)
    np.testing.assert_allclose(moved.mesh.area, tool.mesh.area, rtol=1e-12)
    np.testing.assert_allclose(moved.mesh.vertices, trimesh.transform_points(tool.mesh.vertices, matrix))
