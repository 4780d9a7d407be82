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
