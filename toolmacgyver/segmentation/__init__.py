"""Segmentation: reference-tool meshes into their components (paper, section V.A).

Re-exports only; one line per public name.
"""

from .mesh import MeshSegmentation as MeshSegmentation
from .mesh import SegmentationScore as SegmentationScore
from .mesh import score_segmentation as score_segmentation
from .mesh import segment_mesh as segment_mesh

# RGB-D table scenes into candidate parts (paper, section V.A: plane subtraction and clustering).
from .rgbd import PointCloud as PointCloud
from .rgbd import RGBDFrame as RGBDFrame
from .rgbd import depth_to_points as depth_to_points
from .rgbd import frame_to_points as frame_to_points
from .rgbd import frames_to_cloud as frames_to_cloud
from .rgbd import fuse_clouds as fuse_clouds
from .scene import LABEL_NOISE as LABEL_NOISE
from .scene import LABEL_OUTLIER as LABEL_OUTLIER
from .scene import LABEL_REMOVED as LABEL_REMOVED
from .scene import LABEL_TABLE as LABEL_TABLE
from .scene import PartInfo as PartInfo
from .scene import SceneSegmentation as SceneSegmentation
from .scene import segment_scene as segment_scene
from .scene_clusters import euclidean_clusters as euclidean_clusters
from .scene_clusters import footprint_neck as footprint_neck
from .scene_filters import VoxelGrid as VoxelGrid
from .scene_filters import statistical_outliers as statistical_outliers
from .scene_filters import voxel_downsample as voxel_downsample
from .scene_params import SceneSegmentationParams as SceneSegmentationParams
from .scene_plane import Plane as Plane
from .scene_plane import PlaneFit as PlaneFit
from .scene_plane import fit_plane_ransac as fit_plane_ransac
from .scene_plane import remove_plane as remove_plane
from .scene_support import complete_on_support as complete_on_support
