"""Segmenting a reference-tool mesh into its m components, grasp part first (paper, section V.A).

:func:`segment_mesh` works on any triangle mesh, watertight or not, in one piece or many, of any size:

1. **Pieces.** Faces are grouped into bodies (connected by shared edges). When at least m bodies each hold
   1% of the area, the bodies are the pieces: CAD exports and the project's own tools keep each part a
   separate body (a handle through the eye of a head, a blade's tang in a handle). Otherwise the pieces come
   from the paper's method (CGAL's segmentation): the shape diameter function (SDF) of each face, a Gaussian
   mixture of m clusters on its log (fewer if the clusters are not distinct in thickness), and an
   alpha-expansion graph cut on the face graph whose boundaries prefer concave creases. For meshes above
   ``max_sdf_faces`` the SDF is computed on a sample of faces and carried to the rest by the nearest
   sampled face of the same body.
2. **Fragments** (pieces under 1% of the area: scan debris, tiny shells, graph-cut islands) join the piece
   nearest to them.
3. **Merging** down to m parts: the partition into contiguous groups of least total concavity (depth of the
   surface inside each group's convex hull), see :mod:`.mesh_parts`.
4. **Ordering**: grasp part first; the handle is the part that meets the rest at one of its ends (T joint),
   or, end to end, the thicker one (larger median SDF), see :func:`.mesh_parts.grasp_first`.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Literal

import numpy as np
import trimesh
from scipy.optimize import linear_sum_assignment
from scipy.spatial import cKDTree

from ..errors import InputError
from ._sdf import shape_diameter
from ._sdf_raycast import RayCaster
from .mesh_graphcut import alpha_expansion, face_graph, gaussian_mixture_1d, label_components
from .mesh_parts import contact_graph, grasp_first, merge_atoms, sample_atoms

FRAGMENT_FRACTION = 0.01
"""Pieces with less than this fraction of the surface area are fragments, merged into a neighbour."""

MIN_THICKNESS_RATIO = 1.3
"""Two SDF clusters count as distinct parts only when their (geometric) mean thicknesses differ this much."""


@dataclass(frozen=True)
class MeshSegmentation:
    """The m components of a mesh, grasp part first.

    Attributes
    ----------
    face_labels : (f,) int64
        Component of every face of the input mesh (0 = grasp part), in the input's face order.
    components : tuple of trimesh.Trimesh
        The faces of each component as a mesh [m], ``components[0]`` the grasp part.
    method : {"bodies", "sdf"}
        Where the pieces came from: the mesh's bodies, or the SDF graph cut.
    pieces : int
        Number of pieces merged into the m components.
    grasp_rule : {"end-joint", "thicker", "single"}
        Which ordering rule chose the grasp part.
    thickness : (m,) float
        Median shape diameter of each component [m].
    seconds : float
        Wall time of the segmentation [s].
    """

    face_labels: np.ndarray
    components: tuple[trimesh.Trimesh, ...]
    method: Literal["bodies", "sdf"]
    pieces: int
    grasp_rule: Literal["end-joint", "thicker", "single"]
    thickness: np.ndarray
    seconds: float

    @property
    def m(self) -> int:
        return len(self.components)


def _weighted_median(values: np.ndarray, weights: np.ndarray) -> float:
    order = np.argsort(values)
    cdf = np.cumsum(weights[order])
    return float(values[order][np.searchsorted(cdf, 0.5 * cdf[-1])])


def _check(mesh: trimesh.Trimesh, m: object) -> int:
    if not isinstance(mesh, trimesh.Trimesh):
        raise InputError(f"segment_mesh needs a trimesh.Trimesh, got {type(mesh).__name__}")
    if len(mesh.faces) == 0:
        raise InputError("segment_mesh: the mesh has no faces")
    if not np.isfinite(mesh.vertices).all():
        raise InputError("segment_mesh: the mesh has non-finite (NaN or inf) vertices")
    if isinstance(m, bool) or not isinstance(m, int | np.integer) or m < 1:
        raise InputError(f"segment_mesh: m must be a positive int, got {m!r}")
    if mesh.area_faces.sum() <= 0.0:
        raise InputError("segment_mesh: the mesh is degenerate (zero surface area)")
    if m > len(mesh.faces):
        raise InputError(f"segment_mesh: m = {m} components asked of a mesh with {len(mesh.faces)} faces")
    return int(m)


def _attach_fragments(centres: np.ndarray, piece: np.ndarray, areas: np.ndarray, total: float) -> np.ndarray:
    """Join pieces under FRAGMENT_FRACTION of ``total`` area to the large piece they come closest to (a tine
    to the bar it is set in); returns compact piece ids."""
    piece_area = np.bincount(piece, weights=areas)
    large = piece_area >= FRAGMENT_FRACTION * total
    if not large.any():
        large[np.argmax(piece_area)] = True
    keep = large[piece]
    if not keep.all():
        distance, nearest = cKDTree(centres[keep]).query(centres[~keep])
        target = piece[keep][nearest]
        fragment = piece[~keep]
        order = np.lexsort((distance, fragment))  # by fragment, closest contact first
        first = order[np.r_[True, fragment[order][1:] != fragment[order][:-1]]]
        closest = dict(zip(fragment[first].tolist(), target[first].tolist(), strict=True))
        piece = piece.copy()
        piece[~keep] = [closest[f] for f in fragment.tolist()]
    return np.unique(piece, return_inverse=True)[1]


def _face_sdf(
    work: trimesh.Trimesh, bodies: np.ndarray, faces: np.ndarray, rng: np.random.Generator, rays: int, caster
) -> np.ndarray:
    """SDF [m] on ``faces``, NaNs filled from the nearest valid face of the same body (or the global median)."""
    sdf = shape_diameter(work, faces, rays=rays, rng=rng, caster=caster)
    ok = np.isfinite(sdf)
    if not ok.any():
        return np.full(len(faces), float(work.scale) * 0.01)
    if not ok.all():
        sdf[~ok] = _nearest_in_body(work, bodies, faces[ok], sdf[ok], faces[~ok])
    return sdf


def _nearest_in_body(work, bodies, known_faces, values, query_faces) -> np.ndarray:
    """Value of the nearest known face in the same body (another body's when a body has none)."""
    offset = 10.0 * float(work.scale)  # bodies apart along a 4th coordinate
    known = np.column_stack([work.triangles_center[known_faces], offset * bodies[known_faces]])
    query = np.column_stack([work.triangles_center[query_faces], offset * bodies[query_faces]])
    return values[cKDTree(known).query(query)[1]]


def _sdf_pieces(work, bodies, edges, weights, m, rng, rays, max_sdf_faces, smoothness, caster):
    """Pieces from the SDF: Gaussian mixture of m clusters and alpha-expansion graph cut; also the SDF."""
    n = len(work.faces)
    areas = work.area_faces
    if n > max_sdf_faces:
        faces = np.sort(rng.choice(n, size=max_sdf_faces, replace=False, p=areas / areas.sum()))
        sdf = np.empty(n)
        sdf[faces] = _face_sdf(work, bodies, faces, rng, rays, caster)
        rest = np.setdiff1d(np.arange(n), faces)
        sdf[rest] = _nearest_in_body(work, bodies, faces, sdf[faces], rest)
    else:
        sdf = _face_sdf(work, bodies, np.arange(n), rng, rays, caster)
    # Smooth over the face graph (a few Jacobi steps, weighted by the cut cost: creases stop the smoothing).
    log_sdf = np.log(np.maximum(sdf, 1e-12))
    if len(edges):
        for _ in range(3):
            acc = log_sdf.copy()
            wsum = np.ones(n)
            np.add.at(acc, edges[:, 0], weights * log_sdf[edges[:, 1]])
            np.add.at(acc, edges[:, 1], weights * log_sdf[edges[:, 0]])
            np.add.at(wsum, edges[:, 0], weights)
            np.add.at(wsum, edges[:, 1], weights)
            log_sdf = acc / wsum
    # Mixture of m clusters on log SDF; fewer when two clusters are not distinct in thickness (means closer
    # than MIN_THICKNESS_RATIO), so that a shape without parts of distinct thickness is not cut by noise.
    for k in range(m, 0, -1):
        means, _, log_r = gaussian_mixture_1d(log_sdf, areas, k)
        if k == 1 or np.diff(np.sort(means)).min() >= np.log(MIN_THICKNESS_RATIO):
            break
    unary = np.minimum(-log_r, 30.0) * (areas / areas.mean())[:, None]
    labels = alpha_expansion(unary, edges, smoothness * weights)
    return label_components(n, edges, labels), np.exp(log_sdf)


def segment_mesh(
    mesh: trimesh.Trimesh,
    m: int,
    *,
    rng: np.random.Generator | None = None,
    use_bodies: bool = True,
    max_sdf_faces: int = 6000,
    rays: int = 24,
    smoothness: float = 1.0,
    samples: int = 3000,
) -> MeshSegmentation:
    """Split ``mesh`` into ``m`` components, grasp part first.

    Parameters
    ----------
    mesh : trimesh.Trimesh
        Any triangle mesh [m] (watertight or not, one body or many); not modified.
    m : int
        Number of components (the paper's m, e.g. 2 for handle + head).
    rng : numpy.random.Generator, optional
        Randomness of the sampling (default: ``np.random.default_rng(0)``, so results repeat).
    use_bodies : bool
        Take the mesh's bodies as pieces when there are enough of them (step 1 of the module notes); with
        False the SDF graph cut always runs.
    max_sdf_faces : int
        Faces on which the SDF is computed; larger meshes are sampled.
    rays : int
        Rays per face of the SDF.
    smoothness : float
        Weight of the graph cut's boundary term against its SDF term.
    samples : int
        Surface samples for the concavity of the merge step and the ordering.

    Returns
    -------
    MeshSegmentation

    Raises
    ------
    InputError
        Not a mesh, no faces, non-finite vertices, zero area, ``m`` not a positive int, or more components
        than the mesh can give (more than its faces, or than the pieces the SDF graph cut finds).
    """
    start = time.perf_counter()
    m = _check(mesh, m)
    for name, value, low in (
        ("max_sdf_faces", max_sdf_faces, 100),
        ("rays", rays, 3),
        ("samples", samples, 200),
    ):
        if isinstance(value, bool) or not isinstance(value, int | np.integer) or value < low:
            raise InputError(f"segment_mesh: {name} must be an int >= {low}, got {value!r}")
    if not np.isfinite(smoothness) or smoothness < 0:
        raise InputError(f"segment_mesh: smoothness must be a finite number >= 0, got {smoothness!r}")
    rng = np.random.default_rng(0) if rng is None else rng
    work = trimesh.Trimesh(mesh.vertices, mesh.faces, process=False)
    work.merge_vertices()  # STL triangle soups share no vertices; face order is kept
    areas = work.area_faces
    total = float(areas.sum())
    edges, weights = face_graph(work)
    n = len(work.faces)
    bodies = label_components(n, edges, np.zeros(n, np.int64))
    body_area = np.bincount(bodies, weights=areas)
    caster = RayCaster.from_triangles(work.triangles) if m > 1 else None
    sdf = None
    if m == 1:
        piece, method = np.zeros(n, np.int64), "bodies"
    elif use_bodies and (body_area >= FRAGMENT_FRACTION * total).sum() >= m:
        piece, method = bodies, "bodies"
    else:
        piece, sdf = _sdf_pieces(
            work, bodies, edges, weights, m, rng, rays, max_sdf_faces, smoothness, caster
        )
        method = "sdf"
    piece = _attach_fragments(work.triangles_center, piece, areas, total)
    k = int(piece.max()) + 1
    if k < m:
        raise InputError(
            f"segment_mesh: m = {m} components asked, but the mesh splits into at most {k} (bodies and SDF "
            f"graph cut); pass m <= {k}"
        )
    atoms = sample_atoms(work, piece, samples, rng, caster=caster)
    radius = 2.5 * atoms.spacing
    group = merge_atoms(atoms, contact_graph(atoms, k, radius), m) if k > m else np.arange(m)
    label = group[piece]
    # Thickness of each part: median SDF over (a sample of) its faces.
    thickness = np.empty(m)
    for part in range(m):
        faces = np.flatnonzero(label == part)
        if sdf is not None:
            thickness[part] = _weighted_median(sdf[faces], areas[faces])
            continue
        if m == 1:
            thickness[part] = np.nan
            continue
        weight = areas[faces] + 1e-30
        pick = rng.choice(faces, size=min(len(faces), 400), replace=False, p=weight / weight.sum())
        values = shape_diameter(work, pick, rays=rays, rng=rng, caster=caster)
        thickness[part] = np.nanmedian(values) if np.isfinite(values).any() else 0.0
    parts = atoms.regrouped(group)
    ordering = grasp_first(parts, thickness, contact_graph(parts, m, radius))
    rank = np.empty(m, np.int64)
    rank[ordering.order] = np.arange(m)
    face_labels = rank[label]
    face_labels.flags.writeable = False
    components = tuple(
        mesh.submesh([np.flatnonzero(face_labels == i)], append=True, repair=False) for i in range(m)
    )
    return MeshSegmentation(
        face_labels=face_labels,
        components=components,
        method=method,
        pieces=k,
        grasp_rule=ordering.rule,
        thickness=thickness[ordering.order],
        seconds=time.perf_counter() - start,
    )


@dataclass(frozen=True)
class SegmentationScore:
    """Agreement of a segmentation with ground truth.

    ``accuracy``: fraction of the surface area whose predicted component matches its true one, after the
    best one-to-one matching of predicted to true labels (Hungarian, on the area-weighted confusion).
    ``matching[i]``: the true label matched to predicted label i. ``grasp_first``: the predicted component 0
    is matched to true label 0 (the true grasp part).
    """

    accuracy: float
    matching: np.ndarray
    grasp_first: bool


def score_segmentation(predicted: np.ndarray, truth: np.ndarray, areas: np.ndarray) -> SegmentationScore:
    """Face-area-weighted accuracy of ``predicted`` (f,) labels against ``truth`` (f,), with ``areas`` (f,) [m^2]."""
    predicted, truth, areas = np.asarray(predicted), np.asarray(truth), np.asarray(areas, float)
    if not (predicted.shape == truth.shape == areas.shape) or predicted.ndim != 1:
        raise InputError(
            f"score_segmentation: shapes differ: predicted {predicted.shape}, truth {truth.shape}, "
            f"areas {areas.shape}"
        )
    k = int(max(predicted.max(), truth.max())) + 1
    confusion = np.zeros((k, k))
    np.add.at(confusion, (predicted, truth), areas)
    rows, cols = linear_sum_assignment(-confusion)
    matching = np.empty(k, np.int64)
    matching[rows] = cols
    accuracy = float(confusion[rows, cols].sum() / max(areas.sum(), 1e-300))
    return SegmentationScore(accuracy, matching, bool(matching[0] == 0))
