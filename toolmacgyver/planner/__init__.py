"""The planner (paper section V): Algorithm 1 (construction ranking), Algorithm 2 (attachment fit),
substitution, and where magnets may go when the attachments are unknown (:mod:`.places`).

Pure numpy/scipy over point clouds and superquadrics; no robosuite, no rerun. The same call ranks parts seen
by the simulator's camera and parts scanned by a real robot.
"""

from .align import AXIS_CANDIDATES as AXIS_CANDIDATES
from .attachments_file import load_attachments as load_attachments
from .construction import count_configurations as count_configurations
from .construction import rank as rank
from .inputs import Shape as Shape
from .places import Face as Face
from .places import SurfacePlace as SurfacePlace
from .places import UprightBox as UprightBox
from .places import box_faces as box_faces
from .places import construction_places as construction_places
from .places import faces_near as faces_near
from .places import joint_places as joint_places
from .places import surface_point as surface_point
from .places import upright_box as upright_box
from .ranking import Constructions as Constructions
from .ranking import Ranking as Ranking
from .scoring import ErrorTables as ErrorTables
from .scoring import evaluate as evaluate
from .scoring import permutations as permutations
from .scoring import relative_scale as relative_scale
from .substitution import Substitute as Substitute
from .substitution import SubstitutionRanking as SubstitutionRanking
from .substitution import cut_at_change as cut_at_change
from .substitution import rank_substitutes as rank_substitutes
from .substitution import split_at_change as split_at_change
from .topk import best_assignments as best_assignments
from .types import Attachment as Attachment
from .types import AttachmentPlan as AttachmentPlan
from .types import Construction as Construction
from .types import JointFit as JointFit
from .types import PlannerSettings as PlannerSettings
from .types import Weights as Weights
