"""The exception root of toolmacgyver and its specific subclasses.

Every error a user can cause derives from :class:`ToolMacgyverError`; the CLI prints its message (which names
the file, field or value and what would be valid) without a traceback.
"""


class ToolMacgyverError(Exception):
    """Root of all toolmacgyver errors."""


class InputError(ToolMacgyverError, ValueError):
    """An argument, array or file content that is not valid."""


class EnvironmentProblem(ToolMacgyverError, RuntimeError):
    """The installed environment (packages, rendering backend) cannot do what was asked."""


class NotSupportedError(ToolMacgyverError, NotImplementedError):
    """A request the planner can express but this release cannot carry out physically (e.g. building a tool
    of more than two parts)."""
