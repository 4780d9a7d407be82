"""Sweeps: many builds over scenarios, robots, attachment modes and seeds, and their success rates.

A single build shows what happens at one placement; a sweep shows how often the method works. Each build
runs on a local pool of worker processes or as a Ray task (``pip install .[ray]``), one JSON record per build
is appended to ``runs.jsonl`` as it ends (a re-run skips finished builds), and the rates per (scenario,
robot, attachments) go to ``summary.json`` and a printed table.
"""

from .cases import ATTACHMENTS as ATTACHMENTS
from .cases import ROBOTS as ROBOTS
from .cases import SweepCase as SweepCase
from .cases import expand as expand
from .cases import parse_choices as parse_choices
from .cases import parse_seeds as parse_seeds
from .outcome import PAPER_OUTCOMES as PAPER_OUTCOMES
from .outcome import failure_category as failure_category
from .outcome import outcome_signature as outcome_signature
from .outcome import paper_outcome as paper_outcome
from .summary import format_table as format_table
from .summary import summarise as summarise
from .sweep import Progress as Progress
from .sweep import SweepResult as SweepResult
from .sweep import read_runs as read_runs
from .sweep import run_sweep as run_sweep
