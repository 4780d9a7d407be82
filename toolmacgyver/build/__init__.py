"""The build-and-test loop (paper, sections V.C and VI): perceive -> segment -> fit -> rank -> build -> test.

The robot looks at the table with the scenario's RGB-D cameras, segments the parts, fits superquadrics to
them and to the reference tool's components, and ranks every ordered assignment (Algorithms 1 and 2). Then,
construction by construction in rank order, it puts the scene back to its initial state, really builds the
tool with the arm (pick the handle, bring its magnet to the action part lying on the table until they
engage) and tests it on the task with the tool still in hand. It stops at the first success or after
``max_attempts``. With unknown attachments each construction is tried at its candidate attachment points P,
one attempt each, as the paper does; a construction whose grasp part cannot be picked up is left after
its first attempt (the pick is the same whatever the place).

Every attempt is one JSON line in ``<out>/attempts.jsonl``, written and flushed as it ends, so an interrupted
run keeps every finished attempt; ``summary.json`` follows at the end.

The package by job: :mod:`.loop` (ranking order, attempt budget, planning vs physical attempts),
:mod:`.attempt` (one attempt's stages: pick, attach, test, and the plan before it), :mod:`.places` (where each
joint is made, in the scene's frames), :mod:`.scene` (environment, initial state, perception, ranking),
:mod:`.records` and :mod:`.outputs` (the attempt records, ``attempts.jsonl`` and ``summary.json``).
"""

from ..planner.places import EDGE_FRACTION as EDGE_FRACTION  # moved to the planner; kept for existing imports
from ..planner.places import RADIAL_STEP_DEG as RADIAL_STEP_DEG
from ..planner.places import ROUND_FOOTPRINT as ROUND_FOOTPRINT
from ..planner.places import SURFACE_RADIUS as SURFACE_RADIUS
from .loop import run_build as run_build
from .options import PARK_OFFSET as PARK_OFFSET
from .options import REFERENCE_POINTS as REFERENCE_POINTS
from .options import SETTLE_STEPS as SETTLE_STEPS
from .options import UNKNOWN_ATTEMPTS_FACTOR as UNKNOWN_ATTEMPTS_FACTOR
from .options import AttachmentMode as AttachmentMode
from .options import BuildOptions as BuildOptions
from .records import Attempt as Attempt
from .records import BuildReport as BuildReport
from .scene import initial_scene as initial_scene
from .scene import known_attachments as known_attachments
from .scene import look as look
from .scene import make_build_env as make_build_env
from .scene import rank_seen as rank_seen
from .scene import reference_components as reference_components
