"""The tool tests of the paper's experiments (section VI), by task name: ``TESTS[scenario.task]`` is the test
to run with the assembled tool in the hand, called ``test(env, handle_part, arm=...)``."""

from .hammering import strike
from .lifting import slide_and_lift
from .scooping import scoop

#: Scenario task -> the test of the built tool.
TESTS = {"strike": strike, "scoop": scoop, "lift": slide_and_lift}

__all__ = ["TESTS", "scoop", "slide_and_lift", "strike"]
