"""The planner (paper section V): Algorithm 1 (construction ranking), Algorithm 2 (attachment fit),
substitution.

Pure numpy/scipy over point clouds and superquadrics; no robosuite, no rerun. The same call ranks parts seen
by the simulator's camera and parts scanned by a real robot.
"""

from .align import AXIS_CANDIDATES as AXIS_CANDIDATES
from .attachments_file import load_attachments as load_attachments
from .construction import count_configurations as count_configurations
from .construction import rank as rank
from .inputs import Shape as Shape
from .ranking import Constructions as Constructions
from .ranking import Ranking as Ranking
from .scoring import ErrorTables as ErrorTables
from .scoring import evaluate as evaluate
from .scoring import permutations as permutations
from .scoring import relative_scale as relative_scale
from .substitution import Substitute as Substitute
from .substitution import SubstitutionRanking as SubstitutionRanking
from .substitution import rank_substitutes as rank_substitutes
from .topk import best_assignments as best_assignments
from .types import Attachment as Attachment
from .types import AttachmentPlan as AttachmentPlan
from .types import Construction as Construction
from .types import JointFit as JointFit
from .types import PlannerSettings as PlannerSettings
from .types import Weights as Weights
