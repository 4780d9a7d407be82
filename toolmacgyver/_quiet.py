"""Silence robosuite's known-harmless startup lines in the command line (``--verbose`` shows them).

Importing robosuite 1.5.1 logs five warnings that say nothing about the user's run (no private macro file,
how to make one, no robosuite_models, no whole-body IK for the GR1 robot) and every ``robosuite.make`` with
a controller file logs where it was loaded from. They are dropped by a filter on robosuite's logger, by
message; anything else robosuite logs still shows.
"""

from __future__ import annotations

import logging

#: robosuite's logger (``robosuite.utils.log_utils.ROBOSUITE_DEFAULT_LOGGER``).
ROBOSUITE_LOGGER = "robosuite_logs"
#: The starts of the messages that are dropped.
HARMLESS = (
    "No private macro file found",
    "It is recommended to use a private macro file",
    "To setup, run: python",
    "Could not import robosuite_models",
    "Could not load the mink-based whole-body IK",
    "Loading controller configuration from",
)


class _DropHarmless(logging.Filter):
    def filter(self, record: logging.LogRecord) -> bool:
        return not str(record.msg).startswith(HARMLESS)


def quiet_robosuite() -> None:
    """Drop :data:`HARMLESS` messages from robosuite's logger, now and after robosuite is imported
    (idempotent; a logger's filters are kept when robosuite adds its handlers)."""
    logger = logging.getLogger(ROBOSUITE_LOGGER)
    if not any(isinstance(f, _DropHarmless) for f in logger.filters):
        logger.addFilter(_DropHarmless())
