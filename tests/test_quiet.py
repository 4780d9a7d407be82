"""The command line hides robosuite's known-harmless startup lines; ``--verbose`` and library use keep them."""

import subprocess
import sys

import pytest

from toolmacgyver.cli import main

#: Seconds for a fresh Python to import robosuite here.
IMPORT_TIMEOUT = 120


def _stderr_of(code: str) -> str:
    done = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, timeout=IMPORT_TIMEOUT, check=True
    )
    return done.stderr


@pytest.mark.parametrize("quiet", [False, True])
def test_robosuite_startup_lines_are_dropped_only_when_asked(quiet):
    setup = "from toolmacgyver._quiet import quiet_robosuite; quiet_robosuite(); " if quiet else ""
    err = _stderr_of(
        f"import toolmacgyver; {setup}import robosuite; robosuite.ROBOSUITE_DEFAULT_LOGGER.warning('kept')"
    )
    assert "kept" in err  # anything else robosuite logs still shows
    assert ("No private macro file found" in err) is not quiet
    assert ("Could not load the mink-based whole-body IK" in err) is not quiet


def test_verbose_is_a_global_option(capsys):
    assert main(["--verbose", "scenarios"]) == 0
    assert "hammer" in capsys.readouterr().out
