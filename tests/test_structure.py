"""The package's shape, kept from drifting (issue #19): small modules, short functions in the control layer and
the build loop, MuJoCo's raw structs reached only through sim.boundary, and failures branched on by their
Status, never by parsing a reason.

Lines are counted as ``wc -l`` counts them (a module) and from the ``def`` line to the last line, docstring
included (a function).
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[1] / "toolmacgyver"
ROOT = PACKAGE.parent

#: The most lines a module may have.
MAX_MODULE_LINES = 400
#: The most lines a function of the packages in SHORT_FUNCTION_PACKAGES may have.
MAX_FUNCTION_LINES = 80
SHORT_FUNCTION_PACKAGES = ("control", "build")
#: The one module that may read robosuite's private ``_model`` / ``_data`` (the raw MuJoCo structs).
BOUNDARY = "toolmacgyver/sim/boundary.py"
RAW_STRUCT_ATTRIBUTES = ("_model", "_data")

#: Known exceptions, path (``toolmacgyver/...``) -> why. Only modules of toolmacgyver/tasks/** or
#: toolmacgyver/build/** may be listed, while other branches own them; fix them there and delete the entry.
#: None today.
LONG_MODULES: dict[str, str] = {}
#: Known exceptions, ``path::qualified.name`` -> why, on the same terms. None today.
LONG_FUNCTIONS: dict[str, str] = {}


def _modules() -> list[Path]:
    return sorted(PACKAGE.rglob("*.py"))


def _name(path: Path) -> str:
    return path.relative_to(ROOT).as_posix()


def _line_count(path: Path) -> int:
    return path.read_bytes().count(b"\n")


def _functions(tree: ast.AST):
    """(qualified name, lines) of every function and method, nested ones included."""

    def walk(node: ast.AST, prefix: str):
        for child in ast.iter_child_nodes(node):
            if isinstance(child, ast.FunctionDef | ast.AsyncFunctionDef):
                name = f"{prefix}{child.name}"
                yield name, child.end_lineno - child.lineno + 1
                yield from walk(child, f"{name}.")
            elif isinstance(child, ast.ClassDef):
                yield from walk(child, f"{prefix}{child.name}.")
            else:
                yield from walk(child, prefix)

    yield from walk(tree, "")


def _raw_struct_accesses(tree: ast.AST) -> list[int]:
    """Lines that read ``x._model`` / ``x._data`` (or name them to getattr / hasattr / setattr). An import of
    the module ``toolmacgyver._data`` is not an attribute access."""
    lines = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Attribute) and node.attr in RAW_STRUCT_ATTRIBUTES:
            lines.append(node.lineno)
        elif (
            isinstance(node, ast.Call)
            and isinstance(node.func, ast.Name)
            and node.func.id in ("getattr", "hasattr", "setattr")
            and any(isinstance(a, ast.Constant) and a.value in RAW_STRUCT_ATTRIBUTES for a in node.args[1:2])
        ):
            lines.append(node.lineno)
    return lines


def _reason_prefix_tests(tree: ast.AST) -> list[int]:
    """Lines that call ``.startswith(...)`` on something that is a reason (``result.reason``, ``reason``,
    ``attempt["reason"]``)."""
    return [
        node.lineno
        for node in ast.walk(tree)
        if isinstance(node, ast.Call)
        and isinstance(node.func, ast.Attribute)
        and node.func.attr == "startswith"
        and "reason" in ast.unparse(node.func.value).lower()
    ]


def _parsed(path: Path) -> ast.AST:
    return ast.parse(path.read_text(), filename=str(path))


# -- the limits --------------------------------------------------------------------------------------------


def test_every_module_is_at_most_400_lines():
    long = {
        _name(p): n
        for p in _modules()
        if (n := _line_count(p)) > MAX_MODULE_LINES and _name(p) not in LONG_MODULES
    }
    assert not long, f"modules over {MAX_MODULE_LINES} lines (split them by job): {long}"


@pytest.mark.parametrize("package", SHORT_FUNCTION_PACKAGES)
def test_every_function_of_the_control_layer_and_the_build_loop_is_at_most_80_lines(package):
    long = {}
    for path in sorted((PACKAGE / package).rglob("*.py")):
        for name, lines in _functions(_parsed(path)):
            key = f"{_name(path)}::{name}"
            if lines > MAX_FUNCTION_LINES and key not in LONG_FUNCTIONS:
                long[key] = lines
    assert not long, f"functions over {MAX_FUNCTION_LINES} lines (split them into named steps): {long}"


def test_the_known_exceptions_are_in_tasks_or_build_and_still_over_the_limit():
    for key in [*LONG_MODULES, *LONG_FUNCTIONS]:
        assert key.startswith(("toolmacgyver/tasks/", "toolmacgyver/build/")), key
    for name in LONG_MODULES:
        assert _line_count(ROOT / name) > MAX_MODULE_LINES, f"{name} is short now: drop it from LONG_MODULES"
    for key in LONG_FUNCTIONS:
        name, function = key.split("::")
        lines = dict(_functions(_parsed(ROOT / name))).get(function, 0)
        assert lines > MAX_FUNCTION_LINES, f"{key} is short now (or gone): drop it from LONG_FUNCTIONS"


def test_only_sim_boundary_reads_mujocos_raw_structs():
    found = {
        _name(p): lines
        for p in _modules()
        if _name(p) != BOUNDARY and (lines := _raw_struct_accesses(_parsed(p)))
    }
    assert not found, f"._model / ._data read outside {BOUNDARY} (use env.mj_model / env.mj_data): {found}"


def test_no_code_parses_a_reason():
    found = {_name(p): lines for p in _modules() if (lines := _reason_prefix_tests(_parsed(p)))}
    assert not found, f".startswith( on a reason (branch on the Status instead): {found}"


# -- the detectors find what they look for -----------------------------------------------------------------


def test_the_detectors_find_planted_violations():
    code = ast.parse(
        "from .._data import data_dir\n"
        "import toolmacgyver._data\n"
        "model = env.sim.model._model\n"
        "ok = hasattr(value, '_data')\n"
        "if result.reason.startswith('IK'):\n"
        "    pass\n"
        "if attempt['reason'].startswith('x') or name.startswith('B'):\n"
        "    pass\n"
    )
    assert _raw_struct_accesses(code) == [3, 4]
    assert _reason_prefix_tests(code) == [5, 7]


def test_function_lengths_count_from_def_to_last_line_with_methods_and_nested_functions():
    code = ast.parse(
        "def f():\n"
        '    """Doc."""\n'
        "    def g():\n"
        "        return 1\n"
        "    return g\n"
        "class C:\n"
        "    @property\n"
        "    def h(self):\n"
        "        return 2\n"
    )
    assert dict(_functions(code)) == {"f": 5, "f.g": 2, "C.h": 2}
