"""Ranking real shapes from single noisy depth views (issue 16): real tool components among real distractors.

Objects (../shared/data/meshes, read with :func:`toolmacgyver.tools.load_mesh`, never copied):

- tools, each with its two components (grasp part first) and the library reference it is ranked against:
  ``stars/Hammer`` (hammer: handle = labels 0 + 2, rubber grip and aluminium shaft; head = label 1),
  ``stars/Screwdriver`` (screwdriver: handle = label 0, blade = label 1), ``metaworld/hammer`` (hammer:
  ``hammerhandle.stl``, ``hammerhead.stl``, already two parts), ``ycb/031_spoon`` (spoon) and
  ``ycb/033_spatula`` (spatula). The STARS components are the mesh's faces by their per-face colours, which are
  the colours of the labelled ``point-cloud.ply`` (exact, unlike carrying the point labels to the faces); the
  YCB spoon and spatula have no labels and are split by the project's own
  ``segment_mesh(mesh, 2, rng=default_rng(0))`` (its grasp part first), once per run, whatever the seed;
- distractors: the 13 other YCB objects, the metaworld nail, the STARS File's handle (labels 1 + 2) and blade
  (label 0) (no library tool matches a file) and the components of the other tools. A tool's set never holds
  another tool of its own reference (no STARS hammer parts among the metaworld hammer's), whose pair would be
  an equally right answer.

One set (generated from ``(seed, index)``; the tools take turns): the tool's two components and 8 distractors
drawn without replacement, 10 parts named p0..p9 in random order. Each part rests on a virtual table (z = 0,
world z up) on one face of its convex hull on which it is stable (the hull centroid projects inside that
face), chosen with probability proportional to the solid angle the face subtends at the centroid, turned by a
random yaw; components stay rigid. Each part is seen ONCE, alone (so the part's segment is exact; scene
segmentation is measured by benchmarks/scene_segmentation.py), by a pinhole depth camera of 640 x 480 px with
f = 525 px (a VGA structured-light sensor) that looks at the part's centre from a random azimuth, an elevation
uniform in 35-70 deg and a distance uniform in 0.5-0.9 m. Depth is ray cast (the project's numba BVH ray
caster of ``toolmacgyver.segmentation._sdf_raycast``: trimesh's own needs embreex or rtree, neither installed),
over the pixels of the part's projected bounding box only. Noise model, in this order:

1. pixels whose ray meets the surface at more than 75 deg incidence are lost (grazing);
2. 2 % of the remaining pixels are lost at random;
3. flying pixels: binomial(valid pixels, 0.5 %) pixels of the silhouette band (a part pixel with a background
   4-neighbour, or a background pixel with a part 4-neighbour) take a depth mixed between the part's and the
   table's behind it, z = z_part + u (z_table - z_part), u uniform in [0, 1];
4. every depth gets Gaussian noise along its ray of sigma = 1.5 mm (z / 0.5 m)^2 (4.9 mm at 0.9 m);
5. back-projection through the pixel centres (:func:`toolmacgyver.segmentation.depth_to_points`), then points
   less than 5 mm above the table are dropped, as the scene segmentation's plane removal does
   (``SceneSegmentationParams.plane_margin``).

Ranking: ``rank(reference_clouds, {p0: cloud, ...}, rng=seed)`` with unknown attachments, the reference clouds
made as ``toolmacgyver rank --reference NAME`` makes them (``commands.rank.reference_components``: 2,000
points per library component at its default real-world size) and the parts' clouds as they are, so every SQ is
fitted inside ``rank`` as the command does. Columns of the ranking table:

- sets; top-1: share of sets whose best construction is the tool's own components in the reference's order
  (grasp part as the handle); top-3: among the first three (chance: 1/90 and 3/90 for 10P2 = 90);
- true rank: median (and worst) rank of that construction;
- lost parts: parts whose view holds fewer than 20 points (``SceneSegmentationParams.min_cluster_points``:
  a thin part lying flat is mostly within the table margin), which a scene segmentation would not find; they
  are left out of the ranking, and a set that loses a tool component fails (rank "lost", counted as inf);
- points: median (p10-p90) points per view, all parts of the tool's sets;
- fit ms: median / p90 wall time of each part's SQ fit inside that ``rank`` call (the fit ``prepare`` calls is
  wrapped in a timer, nothing else changes; cpu: median thread CPU time, less disturbed by other load);
- rank s: median / p90 wall time of the whole ``rank`` call (12 fits included: 10 parts, 2 reference
  components), and its median process CPU time; P ms: median time to build the places to try (Algorithm 2's
  P) of the best construction, which the build needs before its first attempt (not in rank s).

Partial-view fit accuracy, for every tool component of every set: relative Chamfer distance (20,000 samples of
the SQ and of the WHOLE true component surface, over the norm of the half-sides of its oriented bounding box,
the analogue of |a|) of the SQ that ``rank`` fitted to the single view; beside it the median over 3 fits to
2,000 fresh area-uniform samples of the whole component (what ``rank`` does with a mesh part file; made once per
component, as fit and measure are rigid-invariant), and their ratio (ratio of the medians; median of the
per-view ratios); floor: the same measure between two 20,000-point samples of the component.

10k-point views: every object of the data is seen from ``--dense-views`` random viewpoints by the same camera
with its focal length and image size raised together (the same field of view at up to 8x the resolution)
until the view holds at least 10,000 points, subsampled to exactly 10,000, and fitted with ``rank``'s fit
options (wall and thread CPU time); an object that never shows 10,000 points above the table margin (a blade
a few mm thick lying flat) is listed instead.

Seen whole: the same sets ranked again with every part's SQ fitted to 2,000 samples of its whole surface (the
full-view fits above) instead of its single view: where the true construction still does not rank first,
what fails it is not the single view but the fits to these shapes and Algorithm 1's scoring of them against
the library reference.

Failures: per tool, the sets whose best construction is not the true one, the objects of their most common
winners, and the median (e_shape, e_scale, 5 e_ratio) of the true construction beside the winner's (e_att is
0 with unknown attachments), i.e. which of Algorithm 1's terms lost it.

Reference scale: the same fitted SQs re-ranked with ``reference_scale`` S (the reference 20 % larger or smaller
than the parts at 1.2 / 0.8; the fit is equivariant under scaling, checked to 5 digits on library components,
so refitting scaled reference clouds would give the scaled SQs): top-1, top-3, the median rank and the median
e_scale [m] of the true construction and of the best.

Targets (issue 16): top-1 >= 60 %, top-3 >= 85 % over >= 100 sets; median partial-view relative Chamfer at most
1.5x the full-view fit's; <= 30 ms per fit (median, 10k-point views); < 1 s per 10-part ranking.

    OPENBLAS_NUM_THREADS=1 python benchmarks/real_parts.py [--quick] [--sets N] [--seed S]
                                                           [--reference-scale 0.8,1.0,1.2] [--dense-views K]

``--quick``: 10 sets and 1 dense view per object. Deterministic for a seed (timings aside).
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import argparse
import time
from collections import Counter
from contextlib import contextmanager
from dataclasses import dataclass, field
from functools import cache
from pathlib import Path

import numpy as np
import trimesh

from toolmacgyver.commands.rank import POINTS_PER_SURFACE, reference_components
from toolmacgyver.planner import Shape, inputs, rank
from toolmacgyver.planner.inputs import PART_FIT
from toolmacgyver.segmentation import SceneSegmentationParams, depth_to_points, segment_mesh
from toolmacgyver.segmentation._sdf_raycast import RayCaster
from toolmacgyver.superquadric import Superquadric, chamfer_distance, fit
from toolmacgyver.tools import load_labelled_points, load_mesh
from toolmacgyver.tools._ply import read_ply
from toolmacgyver.tools.library import sample_faces

DATA = Path(__file__).resolve().parents[1] / ".." / "shared" / "data" / "meshes"

PARTS_PER_SET = 10
ELEVATION_DEG = (35.0, 70.0)
DISTANCE_M = (0.5, 0.9)
TABLE_HALF_SIDES_M = (0.4, 0.3)
"""Parts are placed uniformly over this much of the table (half sides x, y) [m]."""
CHAMFER_POINTS = 20_000
DENSE_POINTS = 10_000
FULL_VIEW_FITS = 3
MAX_DENSE_FACTOR = 8.0
MIN_SEGMENT_POINTS = SceneSegmentationParams().min_cluster_points
"""A view with fewer points is no segment (the scene segmentation drops such clusters): the part is lost."""

VIEWPOINT = True
"""Fit each view with its camera centre (``Shape.viewpoint``), as ``toolmacgyver rank`` does for a PLY file
that says where its camera was; ``--no-viewpoint`` fits the clouds alone."""

TARGET_TOP1, TARGET_TOP3 = 0.60, 0.85
TARGET_CHAMFER_RATIO = 1.5
TARGET_FIT_MS = 30.0
TARGET_RANK_S = 1.0


@dataclass(frozen=True)
class Sensor:
    """A pinhole depth camera: image size [px] and focal length [px], principal point at the image centre."""

    width: int = 640
    height: int = 480
    focal: float = 525.0

    @property
    def K(self) -> np.ndarray:
        return np.array([[self.focal, 0, self.width / 2], [0, self.focal, self.height / 2], [0, 0, 1.0]])

    def scaled(self, factor: float) -> Sensor:
        """The same field of view at ``factor`` times the resolution."""
        return Sensor(round(self.width * factor), round(self.height * factor), self.focal * factor)


@dataclass(frozen=True)
class NoiseModel:
    """Depth-sensor noise (see the module notes): lengths [m], angles [deg], shares in [0, 1]."""

    sigma_ref: float = 0.0015
    ref_depth: float = 0.5
    grazing_deg: float = 75.0
    dropout: float = 0.02
    flying: float = 0.005
    table_margin: float = SceneSegmentationParams().plane_margin

    def sigma(self, z: np.ndarray) -> np.ndarray:
        """Depth noise sigma [m] at z-depth ``z`` [m]: grows with z squared, as structured light does."""
        return self.sigma_ref * (np.asarray(z) / self.ref_depth) ** 2


EXACT = NoiseModel(sigma_ref=0.0, grazing_deg=90.0, dropout=0.0, flying=0.0, table_margin=0.0)
"""No noise and no losses: the exact depth of every pixel that sees the surface."""


# ---------------------------------------------------------------- objects


@dataclass(frozen=True, eq=False)
class RealObject:
    """One rigid real part: ``mesh`` [m] in its own (file) frame; ``tool`` is the tool it belongs to, if any."""

    name: str
    mesh: trimesh.Trimesh
    tool: str | None = None

    @property
    def hull(self) -> trimesh.Trimesh:
        return _hull(self)

    @property
    def caster(self) -> RayCaster:
        return _caster(self)


@cache
def _hull(obj: RealObject) -> trimesh.Trimesh:
    return obj.mesh.convex_hull


@cache
def _caster(obj: RealObject) -> RayCaster:
    return RayCaster.from_triangles(obj.mesh.triangles)


@dataclass(frozen=True, eq=False)
class RealTool:
    """A real tool: its two components (grasp part first) and the library tool it is ranked against."""

    name: str
    reference: str
    components: tuple[RealObject, RealObject]
    split: str


def _stars_components(name: str, groups: list[list[int]]) -> list[trimesh.Trimesh]:
    """The STARS mesh's faces grouped by their colour, which is the colour of a point-cloud label."""
    folder = DATA / "stars-workshop-tools" / name
    mesh = load_mesh(folder / "mesh.ply", units="mm")
    _, labels = load_labelled_points(folder / "point-cloud.ply")
    vertex = read_ply(folder / "point-cloud.ply")["vertex"]
    rgb = np.column_stack([vertex["red"], vertex["green"], vertex["blue"]]).astype(float)
    rgb *= 255.0 if rgb.max() <= 1.0 else 1.0
    colours = np.array([np.median(rgb[labels == k], axis=0) for k in range(labels.max() + 1)])
    face_rgb = mesh.visual.face_colors[:, :3].astype(float)
    face_label = np.argmin(np.abs(face_rgb[:, None, :] - colours[None]).sum(axis=2), axis=1)
    return [mesh.submesh([np.flatnonzero(np.isin(face_label, g))], append=True) for g in groups]


def _segmented(path: Path) -> list[trimesh.Trimesh]:
    mesh = load_mesh(path)
    labels = segment_mesh(mesh, 2, rng=np.random.default_rng(0)).face_labels
    return [mesh.submesh([np.flatnonzero(labels == j)], append=True) for j in range(2)]


@cache
def catalogue() -> tuple[tuple[RealTool, ...], tuple[RealObject, ...]]:
    """The tools and the objects that are never a tool's component here (YCB objects, nail, file parts)."""
    tools = []

    def tool(name: str, reference: str, meshes: list[trimesh.Trimesh], names: tuple[str, str], split: str):
        parts = tuple(RealObject(f"{name}:{n}", m, tool=name) for n, m in zip(names, meshes, strict=True))
        tools.append(RealTool(name, reference, parts, split))

    stars = "STARS face colours"
    tool("stars/Hammer", "hammer", _stars_components("Hammer", [[0, 2], [1]]), ("handle", "head"), stars)
    tool(
        "stars/Screwdriver",
        "screwdriver",
        _stars_components("Screwdriver", [[0], [1]]),
        ("handle", "blade"),
        stars,
    )
    meta = DATA / "metaworld-hammer"
    meshes = [load_mesh(meta / "hammerhandle.stl"), load_mesh(meta / "hammerhead.stl")]
    tool("metaworld/hammer", "hammer", meshes, ("handle", "head"), "metaworld files")
    split = "segment_mesh(m=2)"
    tool("ycb/031_spoon", "spoon", _segmented(DATA / "ycb" / "031_spoon.stl"), ("handle", "scoop"), split)
    tool(
        "ycb/033_spatula", "spatula", _segmented(DATA / "ycb" / "033_spatula.stl"), ("handle", "blade"), split
    )

    others = [
        RealObject(f"ycb/{p.stem}", load_mesh(p))
        for p in sorted((DATA / "ycb").glob("*.stl"))
        if p.stem not in ("031_spoon", "033_spatula")
    ]
    others.append(RealObject("metaworld/nail", load_mesh(meta / "nail.stl")))
    handle, blade = _stars_components("File", [[1, 2], [0]])
    others += [RealObject("stars/File:handle", handle), RealObject("stars/File:blade", blade)]
    return tuple(tools), tuple(others)


def distractor_pool(tool: RealTool, tools: tuple[RealTool, ...], others: tuple[RealObject, ...]):
    """Every object that may stand beside ``tool``'s components: not its own, not of a tool of its reference."""
    foreign = [c for t in tools if t.reference != tool.reference for c in t.components]
    return [*others, *foreign]


# ---------------------------------------------------------------- placement


@cache
def resting_faces(obj: RealObject) -> tuple[np.ndarray, np.ndarray]:
    """Outward unit normals (k, 3) of the hull faces ``obj`` can rest on and their probabilities (k,).

    Coplanar hull triangles (normals within 1 deg, offsets within 0.5 mm) form one face; it is stable when the
    hull's centroid projects inside it; its probability is the solid angle it subtends at the centroid,
    normalised over the stable faces.
    """
    hull = obj.hull
    com = hull.center_mass
    tri = hull.triangles - com
    a, b, c = tri[:, 0], tri[:, 1], tri[:, 2]
    la, lb, lc = (np.linalg.norm(x, axis=1) for x in (a, b, c))
    det = np.abs(np.einsum("ij,ij->i", a, np.cross(b, c)))
    den = la * lb * lc + (a * b).sum(1) * lc + (a * c).sum(1) * lb + (b * c).sum(1) * la
    omega = 2.0 * np.arctan2(det, den)
    normals = hull.face_normals
    offsets = (normals * a).sum(axis=1)
    order = np.argsort(-omega)
    free = np.ones(len(tri), bool)
    out_n, out_w = [], []
    cos_tol = np.cos(np.radians(1.0))
    for i in order:
        if not free[i]:
            continue
        group = free & (normals @ normals[i] > cos_tol) & (np.abs(offsets - offsets[i]) < 5e-4)
        free &= ~group
        n = normals[group].mean(axis=0)
        n /= np.linalg.norm(n)
        if _projects_inside(tri[group], n):
            out_n.append(n)
            out_w.append(omega[group].sum())
    weights = np.array(out_w)
    return np.array(out_n).reshape(-1, 3), weights / weights.sum()


def _projects_inside(triangles: np.ndarray, n: np.ndarray) -> bool:
    """Whether the ray from the origin along ``n`` meets one of ``triangles`` (k, 3, 3)."""
    d = triangles @ n  # the plane's offsets
    p = n[None, :] * d.mean(axis=1, keepdims=True)
    v0, v1, v2 = triangles[:, 1] - triangles[:, 0], triangles[:, 2] - triangles[:, 0], p - triangles[:, 0]
    d00, d01, d11 = (v0 * v0).sum(1), (v0 * v1).sum(1), (v1 * v1).sum(1)
    d20, d21 = (v2 * v0).sum(1), (v2 * v1).sum(1)
    den = d00 * d11 - d01 * d01
    with np.errstate(divide="ignore", invalid="ignore"):
        v = (d11 * d20 - d01 * d21) / den
        w = (d00 * d21 - d01 * d20) / den
    return bool(np.any((v >= -1e-9) & (w >= -1e-9) & (v + w <= 1 + 1e-9)))


def _rotation_to(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """A rotation (3, 3) taking unit vector ``a`` onto unit vector ``b``."""
    v, c = np.cross(a, b), float(a @ b)
    if c < -1.0 + 1e-12:  # opposite: half a turn about any axis normal to a
        axis = np.cross(a, [1.0, 0, 0] if abs(a[0]) < 0.9 else [0, 1.0, 0])
        axis /= np.linalg.norm(axis)
        return 2.0 * np.outer(axis, axis) - np.eye(3)
    vx = np.array([[0, -v[2], v[1]], [v[2], 0, -v[0]], [-v[1], v[0], 0]])
    return np.eye(3) + vx + vx @ vx / (1.0 + c)


def random_placement(obj: RealObject, rng: np.random.Generator) -> np.ndarray:
    """``world_from_part`` (4, 4): resting on a stable hull face on the table z = 0, random yaw and spot."""
    normals, weights = resting_faces(obj)
    n = normals[rng.choice(len(normals), p=weights)]
    yaw = rng.uniform(0.0, 2.0 * np.pi)
    spin = np.array([[np.cos(yaw), -np.sin(yaw), 0], [np.sin(yaw), np.cos(yaw), 0], [0, 0, 1.0]])
    rotation = spin @ _rotation_to(n, np.array([0.0, 0.0, -1.0]))
    vertices = obj.hull.vertices @ rotation.T
    xy = rng.uniform(-1.0, 1.0, 2) * TABLE_HALF_SIDES_M
    pose = np.eye(4)
    pose[:3, :3] = rotation
    pose[:3, 3] = [*(xy - vertices[:, :2].mean(axis=0)), -vertices[:, 2].min()]
    return pose


# ---------------------------------------------------------------- camera and views


def look_at(target: np.ndarray, azimuth: float, elevation: float, distance: float) -> np.ndarray:
    """``world_from_camera`` (4, 4), OpenCV axes (x right, y down, z forward), looking at ``target`` [m] from
    ``distance`` [m] at ``azimuth`` and ``elevation`` [rad] (world z up)."""
    direction = np.array(
        [np.cos(elevation) * np.cos(azimuth), np.cos(elevation) * np.sin(azimuth), np.sin(elevation)]
    )
    forward = -direction
    right = np.cross(forward, [0.0, 0.0, 1.0])
    right /= np.linalg.norm(right)
    pose = np.eye(4)
    pose[:3, :3] = np.column_stack([right, np.cross(forward, right), forward])
    pose[:3, 3] = np.asarray(target, float) + distance * direction
    return pose


def random_camera(target: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """A ``world_from_camera`` looking at ``target`` from the benchmark's range of viewpoints."""
    azimuth = rng.uniform(0.0, 2.0 * np.pi)
    elevation = np.radians(rng.uniform(*ELEVATION_DEG))
    return look_at(target, azimuth, elevation, rng.uniform(*DISTANCE_M))


@dataclass(frozen=True)
class DepthView:
    """One noisy depth view of one part: the image crop that holds the part (0: no depth) and its intrinsics,
    the world points [m] and what the noise did (pixel counts)."""

    depth: np.ndarray
    K: np.ndarray
    points: np.ndarray
    hit: int
    grazing: int
    dropped: int
    flying: int
    below_margin: int
    seconds: float


def render_depth(
    obj: RealObject, world_from_part: np.ndarray, world_from_camera: np.ndarray, sensor: Sensor
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Exact z-depth [m] (inf: no hit), cosine of incidence and the table's depth [m] behind each pixel, over
    the crop of the image that holds the part's projected bounding box, and the (3, 3) intrinsics of that crop.

    Rays are cast only through the pixels of the crop; back-projecting the crop with its own intrinsics gives
    the points the whole image would.
    """
    H, W = sensor.height, sensor.width
    K = sensor.K
    camera_from_world = np.linalg.inv(world_from_camera)
    corners = trimesh.transform_points(obj.hull.vertices, camera_from_world @ world_from_part)
    uv = corners[:, :2] / corners[:, 2:] * sensor.focal + K[:2, 2]
    u0, v0 = np.clip(np.floor(uv.min(axis=0)).astype(int) - 1, 0, [W, H])
    u1, v1 = np.clip(np.ceil(uv.max(axis=0)).astype(int) + 1, 0, [W, H])
    v, u = np.mgrid[v0:v1, u0:u1]
    rays_cam = np.stack([(u + 0.5 - K[0, 2]) / K[0, 0], (v + 0.5 - K[1, 2]) / K[1, 1], np.ones(u.shape)], -1)
    rays_world = rays_cam.reshape(-1, 3) @ world_from_camera[:3, :3].T  # z-depth is the ray parameter
    part_from_world = np.linalg.inv(world_from_part)
    origin = trimesh.transform_points(world_from_camera[None, :3, 3], part_from_world)
    directions = rays_world @ part_from_world[:3, :3].T
    t, face = obj.caster.first_hit(np.repeat(origin, len(directions), axis=0), directions)
    hit = face >= 0
    unit = directions[hit] / np.linalg.norm(directions[hit], axis=1, keepdims=True)
    cosine = np.zeros(len(face))
    cosine[hit] = np.abs((obj.mesh.face_normals[face[hit]] * unit).sum(axis=1))
    with np.errstate(divide="ignore"):
        t_table = -world_from_camera[2, 3] / rays_world[:, 2]
    table = np.where(t_table > 0, t_table, np.inf)
    crop = K.copy()
    crop[0, 2] -= u0
    crop[1, 2] -= v0
    return t.reshape(u.shape), cosine.reshape(u.shape), table.reshape(u.shape), crop


def _band(mask: np.ndarray) -> np.ndarray:
    """Pixels of the silhouette band: a pixel whose 4-neighbourhood holds both ``mask`` and not ``mask``."""
    padded = np.pad(mask, 1, mode="edge")
    neighbours = [padded[:-2, 1:-1], padded[2:, 1:-1], padded[1:-1, :-2], padded[1:-1, 2:]]
    any_in = np.logical_or.reduce(neighbours)
    any_out = ~np.logical_and.reduce(neighbours)
    return (mask & any_out) | (~mask & any_in)


def noisy_view(
    obj: RealObject,
    world_from_part: np.ndarray,
    world_from_camera: np.ndarray,
    rng: np.random.Generator,
    *,
    sensor: Sensor | None = None,
    noise: NoiseModel | None = None,
) -> DepthView:
    """One depth view of ``obj`` placed at ``world_from_part`` with the module's noise model, back-projected to
    world points [m] (rows of points follow :func:`depth_to_points`'s row-major pixel order)."""
    start = time.perf_counter()
    sensor, noise = sensor or Sensor(), noise or NoiseModel()
    exact, cosine, table, K = render_depth(obj, world_from_part, world_from_camera, sensor)
    silhouette = np.isfinite(exact)
    grazing = silhouette & (cosine < np.cos(np.radians(noise.grazing_deg)))
    valid = silhouette & ~grazing
    dropped = valid & (rng.random(valid.shape) < noise.dropout)
    valid &= ~dropped
    depth = np.where(valid, exact, 0.0)
    n_fly = int(rng.binomial(int(valid.sum()), noise.flying)) if noise.flying > 0 else 0
    band = np.flatnonzero(_band(silhouette) & np.isfinite(table))
    n_fly = min(n_fly, len(band))
    if n_fly:
        chosen = rng.choice(band, size=n_fly, replace=False)
        near = _nearest_part_depth(exact, chosen)
        far = table.reshape(-1)[chosen]
        depth.reshape(-1)[chosen] = near + rng.random(n_fly) * (far - near)
    measured = depth > 0
    depth[measured] += rng.normal(size=int(measured.sum())) * noise.sigma(depth[measured])
    depth[depth < 0] = 0.0
    points = depth_to_points(depth, K, world_from_camera).points
    low = points[:, 2] < noise.table_margin
    return DepthView(
        depth=depth,
        K=K,
        points=points[~low],
        hit=int(silhouette.sum()),
        grazing=int(grazing.sum()),
        dropped=int(dropped.sum()),
        flying=n_fly,
        below_margin=int(low.sum()),
        seconds=time.perf_counter() - start,
    )


def _nearest_part_depth(exact: np.ndarray, pixels: np.ndarray) -> np.ndarray:
    """The part's depth at each flat pixel index, or at its nearest 4-neighbour on the part."""
    H, W = exact.shape
    out = exact.reshape(-1)[pixels].copy()
    v, u = np.divmod(pixels, W)
    for dv, du in ((-1, 0), (1, 0), (0, -1), (0, 1)):
        vv, uu = np.clip(v + dv, 0, H - 1), np.clip(u + du, 0, W - 1)
        out = np.where(np.isfinite(out), out, exact[vv, uu])
    return out


# ---------------------------------------------------------------- sets


@dataclass(frozen=True, eq=False)
class PlacedPart:
    """One part of a set: the object, its pose on the table and the camera that sees it."""

    name: str
    obj: RealObject
    world_from_part: np.ndarray
    world_from_camera: np.ndarray


@dataclass(frozen=True, eq=False)
class PartSet:
    """A generated set: the tool, its 10 parts and the true construction (part names, grasp part first)."""

    index: int
    tool: RealTool
    parts: tuple[PlacedPart, ...]
    truth: tuple[str, str]
    views: dict[str, DepthView] = field(default_factory=dict)


def generate_set(seed: int, index: int, tools=None, others=None) -> PartSet:
    """Set ``index`` of ``seed``: tool ``index mod len(tools)``, its two components and 8 distractors, each
    placed and given a camera (no views yet: :func:`view_set`)."""
    if tools is None or others is None:
        tools, others = catalogue()
    rng = np.random.default_rng([seed, index])
    tool = tools[index % len(tools)]
    pool = distractor_pool(tool, tools, others)
    chosen = [pool[i] for i in rng.choice(len(pool), size=PARTS_PER_SET - 2, replace=False)]
    objects = [*tool.components, *chosen]
    order = rng.permutation(len(objects))
    parts, names = [], {}
    for slot, k in enumerate(order):
        obj = objects[k]
        pose = random_placement(obj, rng)
        centre = trimesh.transform_points(obj.hull.bounds.mean(axis=0, keepdims=True), pose)[0]
        parts.append(PlacedPart(f"p{slot}", obj, pose, random_camera(centre, rng)))
        names[k] = f"p{slot}"
    return PartSet(index, tool, tuple(parts), (names[0], names[1]))


def view_set(part_set: PartSet, seed: int, noise: NoiseModel | None = None) -> PartSet:
    """Render one noisy view of every part of ``part_set`` (into ``part_set.views``)."""
    rng = np.random.default_rng([seed, part_set.index, 1])
    for part in part_set.parts:
        part_set.views[part.name] = noisy_view(
            part.obj, part.world_from_part, part.world_from_camera, rng, noise=noise
        )
    return part_set


# ---------------------------------------------------------------- measures


@cache
def _surface(obj: RealObject) -> tuple[np.ndarray, float, float]:
    """20,000 area-uniform samples (own frame), the norm of the OBB half sides [m], and the sampling floor."""
    rng = np.random.default_rng(0)
    faces = np.arange(len(obj.mesh.faces))
    samples = sample_faces(obj.mesh, faces, CHAMFER_POINTS, rng)
    size = float(np.linalg.norm(obj.mesh.bounding_box_oriented.primitive.extents / 2.0))
    floor = chamfer_distance(samples, sample_faces(obj.mesh, faces, CHAMFER_POINTS, rng)) / size
    return samples, size, floor


def surface_chamfer(sq: Superquadric, obj: RealObject, world_from_part: np.ndarray, seed: int) -> float:
    """Relative Chamfer distance of ``sq`` (world frame) to the whole surface of ``obj`` placed so."""
    samples, size, _ = _surface(obj)
    truth = trimesh.transform_points(samples, world_from_part)
    return chamfer_distance(sq.sample(CHAMFER_POINTS, rng=seed), truth) / size


def timed_fit(points: np.ndarray, rng, viewpoint=None) -> tuple[Superquadric, float, float]:
    """The fit ``rank`` makes of a part's cloud (its options), with its wall and thread CPU time [s]."""
    start, cpu = time.perf_counter(), time.thread_time()
    result = fit(points, rng=rng, options=PART_FIT, viewpoint=viewpoint if VIEWPOINT else None)
    return result.superquadric, time.perf_counter() - start, time.thread_time() - cpu


@cache
def _reference_clouds(name: str, seed: int) -> list[np.ndarray]:
    return reference_components(name, units="m", m=2, rng=np.random.default_rng(seed))[1]


@cache
def full_view_fit(obj: RealObject, seed: int, k: int = 0) -> tuple[np.ndarray, Superquadric]:
    """2,000 fresh area-uniform samples of the whole ``obj`` (own frame) and the SQ fitted to them, as
    ``rank`` fits a mesh part file (fit ``k`` of :data:`FULL_VIEW_FITS`)."""
    rng = np.random.default_rng([seed, k, 3])
    points = sample_faces(obj.mesh, np.arange(len(obj.mesh.faces)), POINTS_PER_SURFACE, rng)
    return points, fit(points, rng=rng, options=PART_FIT).superquadric


@cache
def full_view_chamfers(obj: RealObject, seed: int) -> tuple[float, ...]:
    """Relative Chamfer distances of :data:`FULL_VIEW_FITS` fits, each to 2,000 fresh area-uniform samples of
    the whole ``obj`` (what ``rank`` fits for a mesh part file); the fit and the measure are rigid-invariant,
    so they are made once per object in its own frame."""
    return tuple(
        surface_chamfer(full_view_fit(obj, seed, k)[1], obj, np.eye(4), seed + k)
        for k in range(FULL_VIEW_FITS)
    )


@contextmanager
def recorded_fits():
    """Record (points, wall [s], thread CPU [s]) of every SQ fit that ``rank`` makes meanwhile.

    Instrumentation only: the fit that :func:`toolmacgyver.planner.inputs.prepare` calls is wrapped in a timer
    and called with the same arguments, so the ranking is the one ``toolmacgyver rank`` makes.
    """
    original, records = inputs.fit, []

    def timed(points, **kwargs):
        start, cpu = time.perf_counter(), time.thread_time()
        result = original(points, **kwargs)
        records.append((len(points), time.perf_counter() - start, time.thread_time() - cpu))
        return result

    inputs.fit = timed
    try:
        yield records
    finally:
        inputs.fit = original


@dataclass
class SetResult:
    """What one set measured; fit lists follow the parts' order in the ranking, terms are (e_shape, e_scale,
    e_ratio) of the true construction and of the best."""

    tool: str
    true_rank: float  # inf: a component of the tool was lost (too few points to be a segment)
    lost: int  # parts of the set with too few points, left out of the ranking
    rank_wall: float
    rank_cpu: float
    plans_seconds: float
    points: list[int]
    fit_wall: list[float]
    fit_cpu: list[float]
    chamfer: list[tuple[str, float, float, float]]  # (component, partial view, full-view median, floor)
    scales: dict[float, tuple[int, float, float]]  # scale -> (true rank, e_scale true, e_scale best)
    winner: tuple[str, ...]
    terms: tuple[tuple[float, float, float], tuple[float, float, float]]
    whole_rank: int  # the true construction's rank with every part fitted to its whole surface


def _true_index(ranking, truth: tuple[str, str]) -> int:
    rows = np.asarray(ranking.constructions.rows)
    want = [ranking.part_names.index(n) for n in truth]
    return int(np.flatnonzero((rows == want).all(axis=1))[0])


def run_set(part_set: PartSet, seed: int, scales: list[float]) -> SetResult:
    """Rank one viewed set as ``toolmacgyver rank`` would (fits timed inside), and measure it."""
    refs = _reference_clouds(part_set.tool.reference, seed)
    clouds = {
        part.name: part_set.views[part.name].points
        for part in part_set.parts
        if len(part_set.views[part.name].points) >= MIN_SEGMENT_POINTS
    }
    cameras = {part.name: part.world_from_camera[:3, 3] for part in part_set.parts}
    items = {
        name: Shape(points=points, viewpoint=cameras[name] if VIEWPOINT else None)
        for name, points in clouds.items()
    }
    seen = all(name in clouds for name in part_set.truth)
    rank_seed = int(seed * 1000 + part_set.index)
    with recorded_fits() as fits:
        start, cpu = time.perf_counter(), time.process_time()
        ranking = rank(refs, items, rng=rank_seed)
        rank_wall, rank_cpu = time.perf_counter() - start, time.process_time() - cpu
    part_fits = fits[len(refs) :]
    start = time.perf_counter()
    ranking.best.plans  # noqa: B018  (built on first access)
    plans_seconds = time.perf_counter() - start

    chamfer = []
    for part in part_set.parts:
        if part.name in part_set.truth and part.name in clouds:
            sq = ranking.parts[ranking.part_names.index(part.name)]
            full = full_view_chamfers(part.obj, seed)
            partial = surface_chamfer(sq, part.obj, part.world_from_part, rank_seed)
            chamfer.append((part.obj.name, partial, float(np.median(full)), _surface(part.obj)[2]))

    by_scale = {}
    ref_shapes = [Shape(points=p, superquadric=sq) for p, sq in zip(refs, ranking.reference, strict=True)]
    part_shapes = {
        name: Shape(points=clouds[name], superquadric=sq)
        for name, sq in zip(ranking.part_names, ranking.parts, strict=True)
    }
    for s in scales:
        r = ranking if s == 1.0 else rank(ref_shapes, part_shapes, rng=rank_seed, reference_scale=s)
        i = _true_index(r, part_set.truth) if seen else None
        by_scale[s] = (np.inf, np.nan, r[0].e_scale) if i is None else (i + 1, r[i].e_scale, r[0].e_scale)
    # the same parts as if each were seen whole (its fit to samples of its whole surface): what the ranking
    # does when perception is not what fails
    whole = {p.name: Shape(*full_view_fit(p.obj, seed)) for p in part_set.parts}
    whole_rank = _true_index(rank(ref_shapes, whole, rng=rank_seed), part_set.truth) + 1
    i = _true_index(ranking, part_set.truth) if seen else None
    objects = {p.name: p.obj.name for p in part_set.parts}
    best = ranking[0]
    true_terms = (np.nan,) * 3 if i is None else (ranking[i].e_shape, ranking[i].e_scale, ranking[i].e_ratio)
    return SetResult(
        tool=part_set.tool.name,
        true_rank=np.inf if i is None else i + 1,
        lost=len(part_set.parts) - len(clouds),
        rank_wall=rank_wall,
        rank_cpu=rank_cpu,
        plans_seconds=plans_seconds,
        points=[n for n, _, _ in part_fits],
        fit_wall=[w for _, w, _ in part_fits],
        fit_cpu=[c for _, _, c in part_fits],
        chamfer=chamfer,
        scales=by_scale,
        winner=tuple(objects[n] for n in best.parts),
        terms=(true_terms, (best.e_shape, best.e_scale, best.e_ratio)),
        whole_rank=whole_rank,
    )


def dense_view(obj: RealObject, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray] | None:
    """A view of ``obj`` (random rest and viewpoint) by a sharper camera (the same field of view at up to
    :data:`MAX_DENSE_FACTOR` times the resolution), subsampled to 10,000 points, and the camera centre; None if
    it never has them."""
    pose = random_placement(obj, rng)
    centre = trimesh.transform_points(obj.hull.bounds.mean(axis=0, keepdims=True), pose)[0]
    camera = random_camera(centre, rng)
    factor = 1.0
    for _ in range(4):
        view = noisy_view(obj, pose, camera, rng, sensor=Sensor().scaled(factor))
        if len(view.points) >= DENSE_POINTS:
            return view.points[rng.choice(len(view.points), DENSE_POINTS, replace=False)], camera[:3, 3]
        if factor >= MAX_DENSE_FACTOR:
            return None
        factor = min(MAX_DENSE_FACTOR, factor * 1.15 * np.sqrt(DENSE_POINTS / max(len(view.points), 1)))
    return None


# ---------------------------------------------------------------- report


def _pct(values, q) -> float:
    return float(np.percentile(values, q)) if len(values) else float("nan")


def _med(values) -> float:
    return float(np.median(values)) if len(values) else float("nan")


def ranking_table(results: list[SetResult], tools) -> bool:
    print(
        "| tool (reference, split) | sets | top-1 | top-3 | true rank median (worst) | lost parts "
        "| points median (p10-p90) "
        "| fit ms median / p90 (cpu) | rank s median / p90 (cpu) | P ms | seen whole: top-1 / top-3 |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    groups = [
        (f"{t.name} ({t.reference}, {t.split})", [r for r in results if r.tool == t.name]) for t in tools
    ]
    groups.append(("**all**", results))
    for label, rows in groups:
        if not rows:
            continue
        ranks = np.array([r.true_rank for r in rows])
        whole = np.array([r.whole_rank for r in rows])
        points = np.concatenate([r.points for r in rows])
        fits = 1e3 * np.concatenate([r.fit_wall for r in rows])
        cpu = 1e3 * np.concatenate([r.fit_cpu for r in rows])
        walls = np.array([r.rank_wall for r in rows])
        worst = "lost" if np.isinf(ranks.max()) else f"{ranks.max():.0f}"
        print(
            f"| {label} | {len(rows)} | {100 * np.mean(ranks == 1):.0f}% | {100 * np.mean(ranks <= 3):.0f}% "
            f"| {np.median(ranks):.0f} ({worst}) | {sum(r.lost for r in rows)} "
            f"| {np.median(points):.0f} ({_pct(points, 10):.0f}-"
            f"{_pct(points, 90):.0f}) | {np.median(fits):.0f} / {_pct(fits, 90):.0f} ({np.median(cpu):.0f}) "
            f"| {np.median(walls):.2f} / {_pct(walls, 90):.2f} ({_med([r.rank_cpu for r in rows]):.2f}) "
            f"| {1e3 * _med([r.plans_seconds for r in rows]):.0f} "
            f"| {100 * np.mean(whole == 1):.0f}% / {100 * np.mean(whole <= 3):.0f}% |"
        )
    ranks = np.array([r.true_rank for r in results])
    walls = np.array([r.rank_wall for r in results])
    top1, top3 = np.mean(ranks == 1), np.mean(ranks <= 3)
    ok = len(results) >= 100 and top1 >= TARGET_TOP1 and top3 >= TARGET_TOP3
    print(
        f"\ntargets: top-1 >= {100 * TARGET_TOP1:.0f}% ({100 * top1:.0f}%), top-3 >= {100 * TARGET_TOP3:.0f}% "
        f"({100 * top3:.0f}%) over >= 100 sets ({len(results)}): {'met' if ok else 'NOT met'}; "
        f"rank < {TARGET_RANK_S:.0f} s per set (median {np.median(walls):.2f} s): "
        f"{'met' if np.median(walls) < TARGET_RANK_S else 'NOT met'}. Chance: top-1 1/90, top-3 3/90."
    )
    return ok


def chamfer_table(results: list[SetResult]) -> None:
    rows: dict[str, list] = {}
    for r in results:
        for name, partial, full, floor in r.chamfer:
            rows.setdefault(name, []).append((partial, full, floor))
    print(
        "| component | views | partial-view rel CD median | full-view rel CD median | ratio of medians "
        "| median per-view ratio | floor |"
    )
    print("|---|---|---|---|---|---|---|")
    every = []
    for name in sorted(rows):
        v = np.array(rows[name])
        every.append(v)
        print(
            f"| {name} | {len(v)} | {np.median(v[:, 0]):.4f} | {np.median(v[:, 1]):.4f} "
            f"| {np.median(v[:, 0]) / np.median(v[:, 1]):.2f}x | {np.median(v[:, 0] / v[:, 1]):.2f}x "
            f"| {np.median(v[:, 2]):.4f} |"
        )
    v = np.vstack(every)
    ratio = np.median(v[:, 0]) / np.median(v[:, 1])
    print(
        f"| **all** | {len(v)} | {np.median(v[:, 0]):.4f} | {np.median(v[:, 1]):.4f} | {ratio:.2f}x "
        f"| {np.median(v[:, 0] / v[:, 1]):.2f}x | {np.median(v[:, 2]):.4f} |"
    )
    print(
        f"\ntarget: median partial-view rel CD <= {TARGET_CHAMFER_RATIO}x the full-view fit's: "
        f"{'met' if ratio <= TARGET_CHAMFER_RATIO else 'NOT met'} ({ratio:.2f}x)"
    )


def dense_table(timings: dict[str, list[tuple[float, float]]]) -> None:
    print("| objects | fits | points | fit ms median | p90 | max | cpu ms median |")
    print("|---|---|---|---|---|---|---|")
    groups = {
        "tool components": [k for k in timings if ":" in k and not k.startswith("stars/File")],
        "distractors": [k for k in timings if ":" not in k or k.startswith("stars/File")],
    }
    groups["**all**"] = list(timings)
    everything = None
    for label, keys in groups.items():
        v = 1e3 * np.array([t for k in keys for t in timings[k]]).reshape(-1, 2)
        everything = v
        print(
            f"| {label} | {len(v)} | {DENSE_POINTS} | {np.median(v[:, 0]):.0f} | {_pct(v[:, 0], 90):.0f} "
            f"| {v[:, 0].max():.0f} | {np.median(v[:, 1]):.0f} |"
        )
    median = np.median(everything[:, 0])
    print(
        f"\ntarget: <= {TARGET_FIT_MS:.0f} ms per fit (median, 10k-point views): "
        f"{'met' if median <= TARGET_FIT_MS else 'NOT met'} ({median:.0f} ms)"
    )


def scale_table(results: list[SetResult], scales: list[float]) -> None:
    print(
        "| reference scale | top-1 | top-3 | true rank median | e_scale of the true construction median "
        "| e_scale of the best median |"
    )
    print("|---|---|---|---|---|---|")
    for s in scales:
        v = np.array([r.scales[s] for r in results])
        print(
            f"| {s:g} | {100 * np.mean(v[:, 0] == 1):.0f}% | {100 * np.mean(v[:, 0] <= 3):.0f}% "
            f"| {np.median(v[:, 0]):.0f} | {np.nanmedian(v[:, 1]):.4f} | {np.median(v[:, 2]):.4f} |"
        )


def failure_table(results: list[SetResult], tools) -> None:
    print(
        "| tool | failed sets | most common winners | true e_shape / e_scale / 5 e_ratio (median) "
        "| winner's (median) |"
    )
    print("|---|---|---|---|---|")
    for t in tools:
        rows = [r for r in results if r.tool == t.name and r.true_rank > 1]
        if not rows:
            continue
        winners = Counter(" + ".join(r.winner) for r in rows).most_common(2)
        ranked = [r.terms[0] for r in rows if np.isfinite(r.true_rank)]
        true = np.median(ranked, axis=0) if ranked else [np.nan] * 3
        best = np.median([r.terms[1] for r in rows], axis=0)
        print(
            f"| {t.name} | {len(rows)} | {'; '.join(f'{w} ({c})' for w, c in winners)} "
            f"| {true[0]:.2f} / {true[1]:.3f} / {5 * true[2]:.2f} | {best[0]:.2f} / {best[1]:.3f} / "
            f"{5 * best[2]:.2f} |"
        )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--quick", action="store_true", help="10 sets, 1 dense view per object")
    parser.add_argument("--sets", type=int, default=100, help="generated sets of 10 parts (default 100)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--reference-scale", default="0.8,1.0,1.2", help="reference scales to re-rank at")
    parser.add_argument("--dense-views", type=int, default=2, help="10k-point views per object (default 2)")
    parser.add_argument(
        "--no-viewpoint", action="store_true", help="fit the views without their camera centres (as before)"
    )
    args = parser.parse_args()
    global VIEWPOINT
    VIEWPOINT = not args.no_viewpoint
    n_sets = 10 if args.quick else args.sets
    dense = 1 if args.quick else args.dense_views
    scales = sorted({1.0, *(float(s) for s in args.reference_scale.split(","))})

    start = time.perf_counter()
    tools, others = catalogue()
    print(
        f"real parts from single noisy views: {n_sets} sets of {PARTS_PER_SET}, seed {args.seed}, "
        f"viewpoint {'given' if VIEWPOINT else 'not given'}, "
        f"OPENBLAS_NUM_THREADS={os.environ['OPENBLAS_NUM_THREADS']} (loading {time.perf_counter() - start:.1f} s)",
        flush=True,
    )
    results, view_stats = [], []
    for index in range(n_sets):
        part_set = view_set(generate_set(args.seed, index, tools, others), args.seed)
        view_stats += list(part_set.views.values())
        results.append(run_set(part_set, args.seed, scales))
        r = results[-1]
        print(
            f"  set {index:3d} {r.tool:18s} true rank {r.true_rank:3.0f}  lost {r.lost}  rank {r.rank_wall:5.2f} s  "
            f"winner {' + '.join(r.winner)}",
            flush=True,
        )
    hit = sum(v.hit for v in view_stats)
    print(
        f"\nviews: {len(view_stats)}, render median {1e3 * _med([v.seconds for v in view_stats]):.0f} ms; of "
        f"the pixels on a part {100 * sum(v.grazing for v in view_stats) / hit:.1f}% lost to grazing, "
        f"{100 * sum(v.dropped for v in view_stats) / hit:.1f}% at random; flying "
        f"{100 * sum(v.flying for v in view_stats) / hit:.2f}%; "
        f"{100 * sum(v.below_margin for v in view_stats) / hit:.1f}% within the table margin\n"
    )
    ranking_table(results, tools)
    print()
    chamfer_table(results)
    print()
    scale_table(results, scales)
    print()
    failure_table(results, tools)
    print(flush=True)
    rng = np.random.default_rng([args.seed, 10**6])
    timings: dict[str, list[tuple[float, float]]] = {}
    missing = []
    for obj in [*(c for t in tools for c in t.components), *others]:
        for _ in range(dense):
            seen = dense_view(obj, rng)
            if seen is None:
                missing.append(obj.name)
                continue
            points, camera = seen
            _, wall, cpu = timed_fit(points, int(rng.integers(2**31)), camera)
            timings.setdefault(obj.name, []).append((wall, cpu))
    if timings:
        dense_table(timings)
    else:
        print("no dense views (--dense-views 0): no 10k-point fit timings")
    if missing:
        print(f"no 10k-point view (too little above the table margin): {', '.join(sorted(set(missing)))}")
    print(f"\ntotal {time.perf_counter() - start:.0f} s")


if __name__ == "__main__":
    main()
