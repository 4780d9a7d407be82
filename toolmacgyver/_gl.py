"""Choice of the OpenGL backend for headless rendering, made before MuJoCo is imported."""

import os

#: Backends MuJoCo's Python bindings accept in ``MUJOCO_GL``.
MUJOCO_GL_BACKENDS = (
    "egl",
    "osmesa",
    "glfw",
    "glx",
    "cgl",
    "wgl",
    "disable",
    "disabled",
    "off",
    "false",
    "0",
)


def select_headless_gl() -> str:
    """Default ``MUJOCO_GL`` to ``egl`` (Mesa falls back to its software renderer without a GPU).

    A backend the user set is kept, even an invalid one: ``toolmacgyver doctor`` reports it.
    PyOpenGL, which robosuite's renderer uses, is pointed at the same platform.

    Returns
    -------
    str
        The backend now in ``MUJOCO_GL``.
    """
    backend = os.environ.setdefault("MUJOCO_GL", "egl")
    if backend in ("egl", "osmesa"):
        os.environ.setdefault("PYOPENGL_PLATFORM", backend)
    return backend


def unknown_backend() -> tuple[str, str] | None:
    """``(problem, fix)`` when ``MUJOCO_GL`` holds a value that is not a MuJoCo backend (importing MuJoCo
    would raise on it), else None. The commands refuse it before they import MuJoCo; ``doctor`` reports it.
    """
    backend = os.environ.get("MUJOCO_GL", "")
    if backend.lower() in MUJOCO_GL_BACKENDS:
        return None
    return (
        f"MUJOCO_GL={backend!r} is not a MuJoCo backend",
        "unset MUJOCO_GL (toolmacgyver then uses egl) or set one of: " + ", ".join(MUJOCO_GL_BACKENDS[:5]),
    )
