"""Canonical form of a superquadric and a comparison that does not depend on arbitrary parameter choices.

Many parameter sets describe the same (or almost the same) surface (SUPERQUADRICS.md, "Canonical form and
comparison"). :func:`canonical` applies the *exact* symmetries only, so its result is the same surface:

1. a1 <= a2 (swap a1/a2 and Kx/Ky, turning the frame 90 degrees about z);
2. Kx + Ky <= 0 (turn the frame 180 degrees about x, which negates z and so K);
3. if e1 == e2 and K == 0 the shape is symmetric under any relabelling of the axes: a1 <= a2 <= a3;
4. of the frames the remaining sign flips allow, the one closest to the world frame.

:func:`compare` also takes the *near*-equivalences into account, as the minimum over equivalent forms: the
relabelling of z when e1 ~ e2 and K ~ 0, and the 45-degree form ``e2' = 2 - e2`` with ``a1' = a2' = c min(a1, a2)``
when a1/a2 is in [0.6, 1/0.6] (Liu et al., CVPR 2022). Its shape and scale terms are those of Algorithm 1,
lines 4-5: ``|shape(r_j) - shape(T_ij)|`` and ``|scale(r_j) - scale(T_ij)|``.
"""

from __future__ import annotations

import itertools
from collections.abc import Sequence
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from ._rotation import geodesic_angle
from .model import Superquadric

EXPONENT_SYM_TOL = 0.1
"""|e1 - e2| up to which the z axis may be relabelled in a comparison."""
TAPER_SYM_TOL = 0.05
"""|K| up to which a shape counts as untapered in a comparison (z flips and relabellings allowed)."""
SCALE_SYM_RTOL = 0.05
"""Relative scale difference up to which two axes count as equal for the rotation comparison."""
ROUND_SECTION_TOL = 0.05
"""|e2 - 1| up to which a cross-section with a1 ~ a2 counts as round (any turn about z is a symmetry)."""
EQUIVALENT_RATIO_MIN = 0.6
"""min(a1, a2) / max(a1, a2) from which the 45-degree form with e2' = 2 - e2 is considered."""
SQUARE_RATIO = 0.9
"""From this min(a1, a2) / max(a1, a2) a section is square enough for the 45-degree form to be taken in full
for its proportions (:func:`proportion_scales`)."""
PROPORTION_E2_RAMP = 0.1
"""Width of the e2 range above 1 over which :func:`proportion_scales` moves to the 45-degree form (where
c(e2) is within 3% of 1, so the ramp costs little)."""

_FLIP_X = np.diag([1.0, -1.0, -1.0])  # 180 degrees about x: z -> -z
_SWAP_XY = np.array(
    [[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]]
)  # columns: new x = old y, new y = -old x
_QUARTER = np.pi / 4.0
_TURN_45 = np.array(
    [[np.cos(_QUARTER), -np.sin(_QUARTER), 0.0], [np.sin(_QUARTER), np.cos(_QUARTER), 0.0], [0, 0, 1]]
)


def _proper_signed_permutations() -> np.ndarray:
    """(24, 3, 3) rotations that map coordinate axes to coordinate axes (the cube's rotation group)."""
    out = []
    for perm in itertools.permutations(range(3)):
        for signs in itertools.product((1.0, -1.0), repeat=3):
            m = np.zeros((3, 3))
            m[list(perm), range(3)] = signs
            if np.linalg.det(m) > 0:
                out.append(m)
    return np.array(out)


_AXIS_MAPS = _proper_signed_permutations()
_ODD_ORDERS = {(0, 2, 1), (1, 0, 2), (2, 1, 0)}
"""Orders of the three axes that are odd permutations (their permutation matrix has det -1)."""
_FLIPS = ((1.0, 1.0, 1.0), (-1.0, -1.0, 1.0), (1.0, -1.0, -1.0), (-1.0, 1.0, -1.0))
"""Diagonals of the sign flips that keep a frame right-handed; the last two also negate z (untapered only)."""


class _Form(NamedTuple):
    scales: np.ndarray
    exponents: np.ndarray
    taper: np.ndarray
    rotation: np.ndarray


def _relabel(sq: Superquadric, sq_from_new: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Rotation and scales of ``sq`` seen in a frame whose axes are signed old axes (``sq_from_new``)."""
    perm = np.abs(sq_from_new).argmax(axis=0)  # new axis i is old axis perm[i]
    return sq.rotation @ sq_from_new, sq.scales[perm]


def canonical(sq: Superquadric) -> Superquadric:
    """The same surface with canonical parameters (see the module docstring).

    Parameters
    ----------
    sq : Superquadric

    Returns
    -------
    Superquadric
        Equal surface; a1 <= a2, Kx + Ky <= 0, and the frame closest to the world frame among the rest.
    """
    rotation, scales, taper = sq.rotation, sq.scales, sq.taper
    a1, a2, _ = scales.tolist()
    k1, k2 = taper.tolist()
    e1, e2 = sq.exponents.tolist()
    untapered = k1 == 0.0 and k2 == 0.0
    if e1 == e2 and untapered:  # fully symmetric
        order = np.argsort(scales, kind="stable")
        sq_from_new = np.eye(3)[:, order]
        if tuple(order.tolist()) in _ODD_ORDERS:  # det < 0
            sq_from_new[:, 0] *= -1.0  # a sign flip is a symmetry of every untapered SQ
        rotation, scales = rotation @ sq_from_new, scales[order]
    elif a1 > a2 or (a1 == a2 and k1 > k2):
        rotation, scales, taper = rotation @ _SWAP_XY, scales[[1, 0, 2]], taper[[1, 0]]
        k1, k2 = k2, k1
    if k1 + k2 > 0 or (k1 + k2 == 0 and k1 > 0):
        rotation, taper = rotation @ _FLIP_X, -taper
    # Of the remaining sign flips (diagonal ±1 maps), the one whose frame is closest to the world frame: the
    # largest trace of rotation @ diag(d), i.e. of the signed diagonal (ties: the first listed).
    diagonal = np.diagonal(rotation).tolist()
    flips = _FLIPS if untapered else _FLIPS[:2]
    best = max(flips, key=lambda d: diagonal[0] * d[0] + diagonal[1] * d[1] + diagonal[2] * d[2])
    if best != _FLIPS[0]:
        rotation = rotation @ np.diag(best)
    return Superquadric._trusted(scales, sq.exponents, rotation, sq.translation, taper)


def _equivalence_factor(e2: float) -> float:
    """c(e2) of the 45-degree near-equivalence (Liu et al., CVPR 2022): c(0) = sqrt 2, c(1) = 1, c(2) = 1/sqrt 2."""
    if e2 <= 1.0:
        return (1.0 - np.sqrt(2.0)) * e2 + np.sqrt(2.0)
    return (np.sqrt(2.0) / 2.0 - 1.0) * e2 + 2.0 - np.sqrt(2.0) / 2.0


def proportion_scales(sq: Superquadric) -> np.ndarray:
    """Scales (3,) [m] of the representative of ``sq``'s near-equivalent forms whose cross-section has
    e2 <= 1: the ones to take proportions from (Algorithm 1, line 8).

    A square prism (e2 ~ 0) and the same prism turned 45 degrees about its axis (e2 ~ 2, a diamond of
    half-width sqrt 2 times larger) are the same surface; which of the two a fit lands in depends on where
    it started, so the part's placement would decide its proportions. For e2 > 1 the result moves from the
    canonical scales to the 45-degree form's ``(c min(a1, a2), c min(a1, a2), a3)`` with a weight that
    ramps up over e2 in (1, 1 + :data:`PROPORTION_E2_RAMP`) and over a1/a2 in (:data:`EQUIVALENT_RATIO_MIN`,
    :data:`SQUARE_RATIO`): the full form for a near-square section, the canonical scales for an oblong one,
    and continuous in between, so a cylinder fitted at e2 = 0.999 or at 1.001 has the same proportions (at
    e2 = 1 the form of a round section is the section itself, c(1) = 1).
    """
    base = canonical(sq)
    a1, a2, a3 = base.scales.tolist()
    e2 = float(base.exponents[1])
    ratio = min(a1, a2) / max(a1, a2)
    squareness = np.clip((ratio - EQUIVALENT_RATIO_MIN) / (SQUARE_RATIO - EQUIVALENT_RATIO_MIN), 0.0, 1.0)
    weight = float(np.clip((e2 - 1.0) / PROPORTION_E2_RAMP, 0.0, 1.0) * squareness)
    if weight == 0.0:
        return base.scales.copy()
    side = _equivalence_factor(e2) * min(a1, a2)
    return (1.0 - weight) * base.scales + weight * np.array([side, side, a3])


def _new_z(new_z: int) -> np.ndarray:
    """sq_from_new of the right-handed relabelling that makes old axis ``new_z`` the z axis."""
    others = [i for i in range(3) if i != new_z]
    sq_from_new = np.eye(3)[:, [*others, new_z]]
    if np.linalg.det(sq_from_new) < 0:
        sq_from_new[:, 0] *= -1.0
    return sq_from_new


_NEW_Z = (_new_z(0), _new_z(1))
_NO_TAPER = np.zeros(2)
_NO_TAPER.setflags(write=False)


def _forms(sq: Superquadric) -> list[_Form]:
    """Canonical form of ``sq`` followed by its near-equivalent forms."""
    base = canonical(sq)
    bases = [base]
    e1, e2 = base.exponents.tolist()
    k1, k2 = base.taper.tolist()
    if abs(e1 - e2) <= EXPONENT_SYM_TOL and abs(k1) <= TAPER_SYM_TOL and abs(k2) <= TAPER_SYM_TOL:
        for sq_from_new in _NEW_Z:  # old x or old y becomes the z axis
            rotation, scales = _relabel(base, sq_from_new)
            relabelled = Superquadric._trusted(scales, base.exponents, rotation, base.translation, _NO_TAPER)
            bases.append(canonical(relabelled))
    forms = [_Form(b.scales, b.exponents, b.taper, b.rotation) for b in bases]
    for b in bases:
        a1, a2, a3 = b.scales.tolist()
        if min(a1, a2) / max(a1, a2) >= EQUIVALENT_RATIO_MIN:
            b1, b2 = b.exponents.tolist()
            side = _equivalence_factor(b2) * min(a1, a2)
            k = np.full(2, sum(b.taper.tolist()) / 2.0)  # the mean taper
            forms.append(
                _Form(np.array([side, side, a3]), np.array([b1, 2.0 - b2]), k, b.rotation @ _TURN_45)
            )
    return forms


def _symmetry_maps(form: _Form) -> list[np.ndarray]:
    """Axis maps D (3, 3) under which the form's parameters are (nearly) unchanged: R and R D are one shape."""
    a, e, k = form.scales, form.exponents, form.taper
    untapered = bool(np.all(np.abs(k) <= TAPER_SYM_TOL))
    relabel_z = untapered and abs(e[0] - e[1]) <= EXPONENT_SYM_TOL
    maps = []
    for d in _AXIS_MAPS:
        perm = np.abs(d).argmax(axis=0)
        if perm[2] != 2 and not relabel_z:
            continue
        if d[2, 2] < 0 and not untapered:
            continue
        if perm[0] != 0 and perm[2] == 2 and abs(k[0] - k[1]) > TAPER_SYM_TOL:
            continue
        if np.all(np.abs(a[perm] - a) <= SCALE_SYM_RTOL * np.maximum(a[perm], a)):
            maps.append(d)
    return maps


def _rotation_angle(form_a: _Form, form_b: _Form) -> float:
    """Geodesic angle [rad] between the frames of two forms, minimised over the shapes' symmetries."""
    maps = _symmetry_maps(form_a) + _symmetry_maps(form_b)
    candidates = np.array([form_a.rotation @ d for d in maps])
    angle = float(geodesic_angle(candidates, form_b.rotation[None]).min())
    a = form_a.scales
    round_section = abs(form_a.exponents[1] - 1.0) <= ROUND_SECTION_TOL and abs(
        a[0] - a[1]
    ) <= SCALE_SYM_RTOL * max(a[0], a[1])
    if round_section:  # any turn about z is a symmetry: only the z axes count
        z_a, z_b = form_a.rotation[:, 2], form_b.rotation[:, 2]
        cos = float(z_a @ z_b)
        if np.all(np.abs(form_a.taper) <= TAPER_SYM_TOL):
            cos = abs(cos)
        angle = min(angle, float(np.arctan2(np.linalg.norm(np.cross(z_a, z_b)), cos)))
    return angle


@dataclass(frozen=True, eq=False)
class SQDifference:
    """Canonical difference of two superquadrics (the terms of Algorithm 1, lines 4-5).

    Attributes
    ----------
    shape : (2,) float
        |e1_a - e1_b|, |e2_a - e2_b| of the best-matching equivalent forms.
    scale : (3,) float
        |a_a - a_b| per axis [m] of the same forms.
    taper : (2,) float
        |K_a - K_b| of the same forms.
    rotation_angle : float
        Geodesic angle [rad] between the forms' frames, minimised over the shapes' symmetries.
    """

    shape: np.ndarray
    scale: np.ndarray
    taper: np.ndarray
    rotation_angle: float

    @property
    def shape_error(self) -> float:
        """L1 shape difference ``|shape(a) - shape(b)|`` (Algorithm 1, line 4)."""
        return float(self.shape.sum())

    @property
    def scale_error(self) -> float:
        """L1 scale difference ``|scale(a) - scale(b)|`` [m] (Algorithm 1, line 5)."""
        return float(self.scale.sum())


def _stack(forms: list[_Form]) -> tuple[np.ndarray, np.ndarray]:
    return np.array([f.exponents for f in forms]), np.array([f.scales for f in forms])


def _pair_objective(exp_a, scale_a, exp_b, scale_b) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Shape and scale L1 errors of all form pairs, and the unit-free objective that picks the best pair."""
    shape = np.abs(exp_a[..., :, None, :] - exp_b[..., None, :, :]).sum(-1)
    scale = np.abs(scale_a[..., :, None, :] - scale_b[..., None, :, :]).sum(-1)
    size = 0.5 * (scale_a.mean(-1)[..., :, None] + scale_b.mean(-1)[..., None, :])
    return shape, scale, shape + scale / size


def compare(a: Superquadric, b: Superquadric) -> SQDifference:
    """Canonical difference of two SQs: the minimum over their equivalent forms.

    The pair of forms is the one with the smallest ``shape_error + scale_error / mean scale`` (unit-free), and all
    reported terms are those of that pair.
    """
    forms_a, forms_b = _forms(a), _forms(b)
    exp_a, scale_a = _stack(forms_a)
    exp_b, scale_b = _stack(forms_b)
    _, _, objective = _pair_objective(exp_a, scale_a, exp_b, scale_b)
    i, j = np.unravel_index(int(np.argmin(objective)), objective.shape)
    fa, fb = forms_a[i], forms_b[j]
    return SQDifference(
        shape=np.abs(fa.exponents - fb.exponents),
        scale=np.abs(fa.scales - fb.scales),
        taper=np.abs(fa.taper - fb.taper),
        rotation_angle=_rotation_angle(fa, fb),
    )


def compare_matrix(
    refs: Sequence[Superquadric], parts: Sequence[Superquadric]
) -> tuple[np.ndarray, np.ndarray]:
    """Summed canonical shape and scale errors of every (reference, part) pair, as :func:`compare` gives them.

    Parameters
    ----------
    refs : sequence of m Superquadric
    parts : sequence of n Superquadric

    Returns
    -------
    shape : (m, n) float
        ``compare(refs[i], parts[j]).shape_error``.
    scale : (m, n) float
        ``compare(refs[i], parts[j]).scale_error`` [m].
    """

    def padded(sqs: Sequence[Superquadric]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        forms = [_forms(sq) for sq in sqs]
        width = max((len(f) for f in forms), default=1)
        exps = np.zeros((len(forms), width, 2))
        scales = np.ones((len(forms), width, 3))
        valid = np.zeros((len(forms), width), dtype=bool)
        for i, f in enumerate(forms):
            exps[i, : len(f)], scales[i, : len(f)] = _stack(f)
            valid[i, : len(f)] = True
        return exps, scales, valid

    exp_r, scale_r, valid_r = padded(refs)
    exp_p, scale_p, valid_p = padded(parts)
    shape, scale, objective = _pair_objective(
        exp_r[:, None], scale_r[:, None], exp_p[None, :], scale_p[None, :]
    )  # (m, n, Fr, Fp)
    objective = np.where(valid_r[:, None, :, None] & valid_p[None, :, None, :], objective, np.inf)
    m, n, fr, fp = objective.shape
    best = objective.reshape(m, n, fr * fp).argmin(-1)
    pick = np.take_along_axis
    return (
        pick(shape.reshape(m, n, -1), best[..., None], -1)[..., 0],
        pick(scale.reshape(m, n, -1), best[..., None], -1)[..., 0],
    )
