"""Labelling mesh faces by graph cut: the face graph, a 1-D Gaussian mixture, and alpha-expansion.

After the shape diameter function, faces are soft-clustered by a Gaussian mixture on their (log, normalised)
SDF, then labelled by minimising

    E(f) = sum_p a_p D_p(f_p) + smoothness * sum_(p,q) w_pq [f_p != f_q]

over the face adjacency graph, where D_p = -log P(cluster | face) and a_p is the face area relative to the
mean. The edge weight w_pq is the shared edge's length relative to the mean, times exp(-angle / CREASE_ANGLE)
on concave edges, so that boundaries settle in creases (the minima rule) as in CGAL's segmentation.
Alpha-expansion (Boykov, Veksler, Zabih 2001) reduces every step to an s-t minimum cut, solved with
:func:`scipy.sparse.csgraph.maximum_flow`.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp
import trimesh
from scipy.sparse.csgraph import breadth_first_order, connected_components, maximum_flow

CREASE_ANGLE = 0.25
"""[rad] Concave edges folding by this angle cost 1/e of a flat edge to cut."""

_FLOW_SCALE = 2.0e8  # integer capacities: total capacity is scaled to about this (int32-safe)


def face_graph(mesh: trimesh.Trimesh) -> tuple[np.ndarray, np.ndarray]:
    """Face adjacency and the cost of cutting each adjacency.

    Returns
    -------
    edges : (e, 2) int
        Pairs of faces sharing an edge.
    weights : (e,) float
        Relative cut cost (dimensionless, mean length 1): shared edge length over the mean edge length,
        times ``exp(-angle / CREASE_ANGLE)`` on concave edges.
    """
    edges = np.asarray(mesh.face_adjacency, dtype=np.int64)
    if len(edges) == 0:
        return edges.reshape(0, 2), np.zeros(0)
    vertices = mesh.vertices[mesh.face_adjacency_edges]
    length = np.linalg.norm(vertices[:, 0] - vertices[:, 1], axis=1)
    weights = length / max(length.mean(), 1e-30)
    concave = ~np.asarray(mesh.face_adjacency_convex)
    weights[concave] *= np.exp(-np.asarray(mesh.face_adjacency_angles)[concave] / CREASE_ANGLE)
    return edges, weights


def gaussian_mixture_1d(
    x: np.ndarray, weights: np.ndarray, k: int, *, iterations: int = 60
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Weighted EM for a k-component 1-D Gaussian mixture, started at the weighted quantiles.

    Returns (means (k,), standard deviations (k,), log-responsibilities (n, k)).
    """
    order = np.argsort(x)
    cdf = np.cumsum(weights[order]) / weights.sum()
    means = x[order][np.searchsorted(cdf, (np.arange(k) + 0.5) / k).clip(0, len(x) - 1)]
    spread = max(float(np.sqrt(np.average((x - np.average(x, weights=weights)) ** 2, weights=weights))), 1e-6)
    sigma = np.full(k, spread / k)
    prior = np.full(k, 1.0 / k)
    floor = 1e-3 * spread + 1e-9
    for _ in range(iterations):
        log_p = -0.5 * ((x[:, None] - means) / sigma) ** 2 - np.log(sigma) + np.log(prior)
        log_r = log_p - np.logaddexp.reduce(log_p, axis=1, keepdims=True)
        r = np.exp(log_r) * weights[:, None]
        mass = r.sum(axis=0) + 1e-300
        means = (r * x[:, None]).sum(axis=0) / mass
        sigma = np.sqrt((r * (x[:, None] - means) ** 2).sum(axis=0) / mass).clip(floor, None)
        prior = (mass / mass.sum()).clip(1e-6, None)
    log_p = -0.5 * ((x[:, None] - means) / sigma) ** 2 - np.log(sigma) + np.log(prior)
    return means, sigma, log_p - np.logaddexp.reduce(log_p, axis=1, keepdims=True)


def _min_cut(n: int, cost0: np.ndarray, cost1: np.ndarray, edges: np.ndarray, cap: np.ndarray) -> np.ndarray:
    """Minimise sum cost_{x_p}(p) + sum cap_pq [x_p = 0, x_q = 1] over x in {0, 1}^n; returns x (n,) bool."""
    delta = cost1 - cost0
    total = np.abs(delta).sum() + cap.sum()
    scale = _FLOW_SCALE / max(total, 1e-300)
    s, t = n, n + 1
    src = np.flatnonzero(delta > 0)  # s -> p is cut when p takes 1
    snk = np.flatnonzero(delta < 0)  # p -> t is cut when p takes 0
    keep = cap > 0
    rows = np.concatenate([np.full(len(src), s), snk, edges[keep, 0]])
    cols = np.concatenate([src, np.full(len(snk), t), edges[keep, 1]])
    vals = np.concatenate([delta[src], -delta[snk], cap[keep]])
    vals = np.maximum(np.rint(vals * scale), 1).astype(np.int32)
    graph = sp.csr_array((vals, (rows, cols)), shape=(n + 2, n + 2))
    graph.sum_duplicates()
    flow = maximum_flow(graph, s, t, method="dinic").flow
    residual = (graph - flow).tocsr()
    residual.data = (residual.data > 0).astype(np.int8)
    residual.eliminate_zeros()
    reached = breadth_first_order(residual, s, directed=True, return_predecessors=False)
    x = np.ones(n + 2, dtype=bool)
    x[reached] = False
    return x[:n]


def potts_energy(unary: np.ndarray, edges: np.ndarray, weights: np.ndarray, labels: np.ndarray) -> float:
    """``sum_p unary[p, f_p] + sum_pq w_pq [f_p != f_q]``."""
    pairs = weights[labels[edges[:, 0]] != labels[edges[:, 1]]].sum() if len(edges) else 0.0
    return float(unary[np.arange(len(labels)), labels].sum() + pairs)


def alpha_expansion(
    unary: np.ndarray,
    edges: np.ndarray,
    weights: np.ndarray,
    *,
    labels: np.ndarray | None = None,
    cycles: int = 4,
) -> np.ndarray:
    """Potts-model labelling by alpha-expansion.

    Parameters
    ----------
    unary : (n, k) float
        Cost of each label at each node (finite).
    edges : (e, 2) int
        Graph edges.
    weights : (e,) float
        Cost (>= 0) of giving the two ends of an edge different labels.
    labels : (n,) int, optional
        Start labelling (default: the unary minimum).
    cycles : int
        Maximum passes over all labels; stops early when a pass does not lower the energy.

    Returns
    -------
    labels : (n,) int
    """
    n, k = unary.shape
    labels = np.argmin(unary, axis=1) if labels is None else labels.copy()
    energy = potts_energy(unary, edges, weights, labels)
    p, q = edges[:, 0], edges[:, 1]
    for _ in range(cycles):
        improved = False
        for alpha in range(k):
            # x = 1: take alpha. Pairwise terms E(0,0)=A, E(0,1)=B, E(1,0)=C, E(1,1)=0 (Kolmogorov-Zabih).
            a = weights * (labels[p] != labels[q])
            b = weights * (labels[p] != alpha)
            c = weights * (labels[q] != alpha)
            cost0 = unary[np.arange(n), labels].copy()
            cost1 = unary[:, alpha].copy()
            cost1[labels == alpha] = cost0[labels == alpha]
            np.add.at(cost1, p, c - a)
            np.add.at(cost1, q, -c)
            take = _min_cut(n, cost0, cost1, edges, b + c - a)
            candidate = np.where(take, alpha, labels)
            new_energy = potts_energy(unary, edges, weights, candidate)
            if new_energy < energy - 1e-9 * max(abs(energy), 1.0):
                labels, energy, improved = candidate, new_energy, True
        if not improved:
            break
    return labels


def label_components(n: int, edges: np.ndarray, labels: np.ndarray) -> np.ndarray:
    """Connected components (n,) int of the graph keeping only edges whose ends share a label."""
    same = labels[edges[:, 0]] == labels[edges[:, 1]] if len(edges) else np.zeros(0, bool)
    e = edges[same]
    graph = sp.csr_array((np.ones(len(e)), (e[:, 0], e[:, 1])), shape=(n, n))
    return connected_components(graph, directed=False)[1]
