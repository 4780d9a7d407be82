"""Space carving of one depth view: the SQ's own surface must stay inside the silhouette and behind the depth
the camera measured.

Free-space *points* (:mod:`._views`) cannot bound a thin SQ: a plate whose face holds the points of a stick
passes between any finite set of free points outside the stick's silhouette. So the SQ is sampled instead, at
a fixed grid of its parameters (eta, omega), and each sample is projected into the view:

- outside the silhouette (dilated by a gap for pixels a sensor loses at grazing incidence and at a table),
  its residual is the lateral distance to it (image-plane distance times the sample's depth), bilinear in a
  distance transform so that it is smooth;
- inside it, in front of the nearest measured depth of its cell by more than a margin, its residual is the
  depth difference (the camera saw through that place).

Behind the measured surface nothing is known, so nothing is asked there. The Jacobian is by forward
through the samples' parametric form (analytic) and the distance transform's gradient.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import ndimage
from scipy.spatial import cKDTree

from . import _implicit
from ._rotation import so3_exp_and_right_jacobian

SAMPLE_GRID = (7, 12)
"""(eta, omega) samples of the SQ surface: 7 latitudes from pole to pole, 12 longitudes."""
CELL_SPACINGS = 2.0
"""Image grid cell, in median nearest-neighbour spacings of the observed points in the image plane."""
GAP_CELLS = 2
"""Cells of the silhouette's dilation before a sample counts as outside it."""
MAX_CELLS = 64
"""The silhouette spans at most this many cells (coarser for a dense view: the grid stays small)."""
CROP_CELLS = GAP_CELLS + 2
"""The silhouette's morphology (closing, hole filling, the gap's dilation) runs on its bounding box grown by
this many cells: the closing's one, the gap's, and one more of background so the box's rim stays connected
(so the result is that of the whole grid)."""
PAD_EXTENTS = 1.0
"""The image grid reaches this many silhouette extents beyond the silhouette on every side."""
MIN_DEPTH = 1e-3
"""Depths (normalised) are held at or above this, so a sample at or behind the camera stays finite."""


def _grid() -> tuple[np.ndarray, np.ndarray]:
    eta = np.linspace(-np.pi / 2, np.pi / 2, SAMPLE_GRID[0])
    omega = np.linspace(-np.pi, np.pi, SAMPLE_GRID[1], endpoint=False)
    eta, omega = np.meshgrid(eta, omega, indexing="ij")
    return eta.ravel(), omega.ravel()


_ETA, _OMEGA = _grid()
_CE, _SE, _CW, _SW = np.cos(_ETA), np.sin(_ETA), np.cos(_OMEGA), np.sin(_OMEGA)


def _log_abs(base: np.ndarray) -> np.ndarray:
    """log |base|, finite (a huge negative number at 0, where it multiplies a 0 power)."""
    return np.log(np.maximum(np.abs(base), 1e-300))


# |.|, sign and log |.| of the grid's fixed trigonometric factors (cos eta, sin eta, cos omega, sin omega),
# once: C(u)^e = sign(cos u) |cos u|^e (Barr 1981), all four powers in one call
_ABS = np.abs(np.stack([_CE, _SE, _CW, _SW]))
_SIGN = np.sign(np.stack([_CE, _SE, _CW, _SW]))
_LOG_CE, _LOG_SE, _LOG_CW, _LOG_SW = (_log_abs(v) for v in (_CE, _SE, _CW, _SW))


@dataclass(frozen=True, eq=False)
class _Samples:
    """The SQs' (B, m, 3) samples in their own frames (``local``) and in the fit's frame (``world``), with
    what their derivatives (:meth:`shape_derivatives`) need."""

    world: np.ndarray
    local: np.ndarray
    rotation: np.ndarray  # (B, 3, 3) R0 exp([w]x)
    right_jacobian: np.ndarray  # (B, 3, 3) Jr(w)
    scales: np.ndarray  # (B, 3) a
    taper: np.ndarray  # (B, 2) Kx, Ky
    powers: np.ndarray  # (B, 4, m) C(eta)^e1, S(eta)^e1, C(omega)^e2, S(omega)^e2
    factors: np.ndarray  # (B, 2, m) taper factors f_x, f_y, held at the floor
    tapered: np.ndarray  # (B, 2, m) bool: not held

    def shape_derivatives(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(B, m, 3) d local / d e1, (B, m, 2) d local_xy / d e2 and (B, m, 2) d local_x / d Kx,
        d local_y / d Ky."""
        a, (kx, ky) = self.scales, self.taper[:, :, None].transpose(1, 0, 2)
        ce, zeta, cw, sw = self.powers.transpose(1, 0, 2)
        fx, fy = self.factors.transpose(1, 0, 2)
        tx, ty = self.tapered.transpose(1, 0, 2)
        bx, by = a[:, 0:1] * ce * cw, a[:, 1:2] * ce * sw  # before the taper
        dce, dzeta = ce * _LOG_CE, zeta * _LOG_SE
        d_e1 = np.stack(
            [
                a[:, 0:1] * cw * (dce * fx + ce * np.where(tx, kx * dzeta, 0.0)),
                a[:, 1:2] * sw * (dce * fy + ce * np.where(ty, ky * dzeta, 0.0)),
                a[:, 2:3] * dzeta,
            ],
            axis=-1,
        )
        d_e2 = np.stack([bx * _LOG_CW * fx, by * _LOG_SW * fy], axis=-1)
        d_taper = np.stack([np.where(tx, bx * zeta, 0.0), np.where(ty, by * zeta, 0.0)], axis=-1)
        return d_e1, d_e2, d_taper


def _samples(theta: np.ndarray, frames: np.ndarray, rotation=None) -> _Samples:
    """The SQs (B, 13) in frames (B, 3, 3) at the fixed (eta, omega) grid; ``rotation``: their
    ``so3_exp_and_right_jacobian`` if already known (the radial residual shares it)."""
    a = np.exp(theta[:, _implicit.SLICE_LOG_SCALES])
    exponents = theta[:, [3, 3, 4, 4], None]  # e1 for eta's factors, e2 for omega's
    powers = _SIGN * _ABS**exponents
    ce, zeta, cw, sw = powers.transpose(1, 0, 2)
    taper = theta[:, _implicit.SLICE_TAPER]
    raw = 1.0 + taper[:, :, None] * zeta[:, None]  # (B, 2, m)
    factors = np.maximum(raw, _implicit.TAPER_FLOOR)
    local = np.stack(
        [a[:, 0:1] * ce * cw * factors[:, 0], a[:, 1:2] * ce * sw * factors[:, 1], a[:, 2:3] * zeta], axis=-1
    )  # (B, m, 3)
    exp_w, jr = (
        rotation if rotation is not None else so3_exp_and_right_jacobian(theta[:, _implicit.SLICE_ROTVEC])
    )
    rot = frames @ exp_w
    world = local @ np.swapaxes(rot, 1, 2) + theta[:, None, _implicit.SLICE_TRANSLATION]
    return _Samples(world, local, rot, jr, a, taper, powers, factors, raw > _implicit.TAPER_FLOOR)


def surface_samples(theta: np.ndarray, frames: np.ndarray) -> np.ndarray:
    """(B, m, 3) points of the SQs (B, 13) in reference frames (B, 3, 3) at the fixed (eta, omega) grid."""
    return _samples(theta, frames).world


def _chain(s: _Samples, grad: np.ndarray) -> np.ndarray:
    """(B, 13, k, m) d r / d theta of residuals r (k per sample) from their (B, k, m, 3) gradients w.r.t. the
    samples (fit frame), by the chain rule through the samples' parametric form: in the SQ's frame
    g = R^T grad, so that d r / d (shape) = g . d local / d (shape), d r / d w = Jr^T (local x g) (from
    R exp([Jr d]x) L ~ R (L + (Jr d) x L)) and d r / d t = grad."""
    g = grad @ s.rotation[:, None]  # row vectors: grad^T R = (R^T grad)^T
    gx, gy, gz = g[..., 0], g[..., 1], g[..., 2]
    lx, ly, lz = (s.local[:, None, :, i] for i in range(3))
    batch, k, m, _ = grad.shape
    jac = np.empty((batch, _implicit.N_PARAMS, k, m))
    jac[:, 0], jac[:, 1], jac[:, 2] = gx * lx, gy * ly, gz * lz
    d1, d2, dk = (d[:, None] for d in s.shape_derivatives())
    jac[:, 3] = gx * d1[..., 0] + gy * d1[..., 1] + gz * d1[..., 2]
    jac[:, 4] = gx * d2[..., 0] + gy * d2[..., 1]
    jac[:, 8], jac[:, 9] = gx * dk[..., 0], gy * dk[..., 1]
    turned = np.stack([ly * gz - lz * gy, lz * gx - lx * gz, lx * gy - ly * gx], axis=-1)
    jac[:, _implicit.SLICE_ROTVEC] = np.moveaxis(turned @ s.right_jacobian[:, None], -1, 1)
    jac[:, _implicit.SLICE_TRANSLATION] = np.moveaxis(grad, -1, 1)
    return jac


def _bilinear(image: np.ndarray, grid: np.ndarray):
    """Bilinear interpolation of an (H, W) image at (..., 2) grid coordinates (held inside the image), and
    a callable that gives its exact slope (..., 2) w.r.t. them."""
    top = np.array(image.shape) - 1
    held = np.clip(grid, 0.0, top - 1e-9)
    base = np.floor(held)
    fx, fy = (held - base)[..., 0], (held - base)[..., 1]
    flat = _flat_index(base.astype(int), image.shape)
    pixels = image.ravel()
    width = image.shape[1]
    f00, f10 = pixels.take(flat), pixels.take(flat + width)
    f01, f11 = pixels.take(flat + 1), pixels.take(flat + width + 1)
    value = (1 - fx) * (1 - fy) * f00 + fx * (1 - fy) * f10 + (1 - fx) * fy * f01 + fx * fy * f11

    def slope() -> np.ndarray:
        inside = (grid >= 0.0) & (grid <= top - 1e-9)
        return inside * np.stack(
            [(1 - fy) * (f10 - f00) + fy * (f11 - f01), (1 - fx) * (f01 - f00) + fx * (f11 - f10)], -1
        )

    return value, slope


def _flat_index(cells: np.ndarray, shape: tuple[int, ...]) -> np.ndarray:
    """Row-major flat index of (..., 2) integer cells of an (H, W) grid (a 1-D take beats 2-D indexing)."""
    return cells[..., 0] * shape[1] + cells[..., 1]


@dataclass(frozen=True, eq=False)
class ViewCarving:
    """The silhouette and the measured depth of one view on an image grid, for :meth:`residual`.

    Attributes
    ----------
    camera : (3,) float
        Camera centre (normalised frame of the fit).
    axes : (3, 3) float
        Camera axes (columns; z along the view).
    origin : (2,) float
        Image-plane coordinates (tangent plane at unit depth) of the grid's corner.
    cell : float
        Grid cell (image-plane units).
    outside : (H, W) float
        Image-plane distance to the dilated silhouette (0 inside it).
    front : (H, W) float
        Depth before which a sample is in free space: the nearest measured depth of the cell minus the
        margin (-inf where the cell holds no measurement, so nothing is asked there).
    """

    camera: np.ndarray
    axes: np.ndarray
    origin: np.ndarray
    cell: float
    outside: np.ndarray
    front: np.ndarray

    @property
    def size(self) -> int:
        """Residuals per SQ: two per surface sample."""
        return 2 * len(_ETA)

    def _project(self, samples: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Grid coordinates (..., 2), depth (...) and camera-axes coordinates (..., 3) of samples."""
        local = (samples - self.camera) @ self.axes
        depth = np.maximum(local[..., 2], MIN_DEPTH)
        grid = (local[..., :2] / depth[..., None] - self.origin) / self.cell - 0.5
        return grid, depth, local

    def residual(
        self, theta: np.ndarray, frames: np.ndarray, *, jacobian: bool, rotation=None
    ) -> tuple[np.ndarray, np.ndarray | None]:
        """(B, 2m) non-negative residuals of SQs (B, 13) in frames (B, 3, 3), and their Jacobian
        (B, 13, 2m), analytic (the distance transform is interpolated bilinearly, and so is its slope).
        ``rotation``: ``so3_exp_and_right_jacobian`` of the rotation vectors, if already computed."""
        r, jac = self.deferred_residual(theta, frames, rotation=rotation)
        return r, jac() if jacobian else None

    def deferred_residual(self, theta: np.ndarray, frames: np.ndarray, *, rotation=None):
        """:meth:`residual` with its Jacobian as a callable, evaluated only if asked for."""
        s = _samples(theta, frames, rotation)
        grid, depth, local = self._project(s.world)
        distance, slope_of = _bilinear(self.outside, grid)
        cells = np.clip(np.rint(grid).astype(int), 0, np.array(self.front.shape) - 1)
        front = self.front.ravel().take(_flat_index(cells, self.front.shape))
        gap = front - depth
        r = np.concatenate([distance * depth, np.maximum(gap, 0.0)], axis=1)

        def jacobian() -> np.ndarray:
            # d grid / d local: (1 / (z cell)) [[1, 0, -u/z], [0, 1, -v/z]]; the residual distance * z.
            free = local[..., 2] > MIN_DEPTH
            inv = np.where(free, 1.0 / (depth * self.cell), 0.0)
            slope = slope_of()
            grad = np.zeros((len(theta), 2, *local.shape[1:]))  # (B, lateral | gap, m, 3), camera axes
            grad[:, 0, :, :2] = slope * (depth * inv)[..., None]
            grad[:, 0, :, 2] = np.where(free, distance, 0.0) - inv * (
                slope[..., 0] * local[..., 0] + slope[..., 1] * local[..., 1]
            )
            grad[:, 1, :, 2] = np.where((gap > 0.0) & free, -1.0, 0.0)
            jac = _chain(s, grad @ self.axes.T)  # to the fit's frame
            return jac.reshape(len(theta), _implicit.N_PARAMS, -1)

        return r, jacobian


@dataclass(frozen=True, eq=False)
class _Image:
    axes: np.ndarray
    origin: np.ndarray
    cell: float
    local: np.ndarray  # (n, 3) camera-axes coordinates of the outline points
    index: np.ndarray  # (n, 2) their cells
    occupied: np.ndarray  # (H, W) the filled silhouette
    box: tuple[slice, slice]  # the cells within CROP_CELLS of it


def _projected(outline: np.ndarray, camera: np.ndarray):
    """``(axes, local, image)``: a camera frame looking at the points' mean (columns x, y, forward), the (n, 3)
    points in it and their (n, 2) image coordinates; None when fewer than 4 points or any behind the camera."""
    forward = outline.mean(axis=0) - camera
    axes = _camera_axes(forward / np.linalg.norm(forward))
    local = (outline - camera) @ axes
    if len(local) < 4 or np.any(local[:, 2] <= 0.0):
        return None
    return axes, local, local[:, :2] / local[:, 2:3]


def _image(outline: np.ndarray, camera: np.ndarray) -> _Image | None:
    """The silhouette of (n, 3) points seen from ``camera`` on an image grid, or None if there is none."""
    projected = _projected(outline, camera)
    if projected is None:
        return None
    axes, local, image = projected
    spacing, _ = cKDTree(image).query(image, k=2)
    cell = CELL_SPACINGS * float(np.median(spacing[:, 1]))
    extent = float((image.max(axis=0) - image.min(axis=0)).max())
    if not (cell > 0.0 and extent > 0.0):
        return None
    cell = max(cell, extent / MAX_CELLS)  # a bounded grid, whatever the density
    pad = PAD_EXTENTS * extent
    origin = image.min(axis=0) - pad
    shape = np.ceil((image.max(axis=0) + pad - origin) / cell).astype(int) + 1
    index = np.clip(np.floor((image - origin) / cell).astype(int), 0, shape - 1)
    # the morphology runs on the silhouette's box (the padding is empty), the same result at a fraction of
    # the grid; the distance transform alone needs all of it
    box = tuple(
        slice(max(lo - CROP_CELLS, 0), min(hi + CROP_CELLS + 1, side))
        for lo, hi, side in zip(index.min(axis=0), index.max(axis=0), shape, strict=True)
    )
    occupied = np.zeros(tuple(shape), dtype=bool)
    occupied[index[:, 0], index[:, 1]] = True
    occupied[box] = ndimage.binary_fill_holes(ndimage.binary_closing(occupied[box], iterations=1))
    return _Image(axes, origin, cell, local, index, occupied, box)


def view_carving(outline: np.ndarray, camera: np.ndarray, *, margin: float) -> ViewCarving | None:
    """The :class:`ViewCarving` of the (n, 3) observed points seen from ``camera`` (same normalised frame),
    with free space ``margin`` in front of the measured depth; None if the view has no usable silhouette."""
    image = _image(outline, camera)
    if image is None:
        return None
    near = np.full(image.occupied.shape, np.inf)
    np.minimum.at(near, (image.index[:, 0], image.index[:, 1]), image.local[:, 2])
    front = np.where(np.isfinite(near), near - margin, -np.inf)
    gap = image.occupied.copy()
    gap[image.box] = ndimage.binary_dilation(image.occupied[image.box], iterations=GAP_CELLS)
    outside = ndimage.distance_transform_edt(~gap) * image.cell
    return ViewCarving(camera, image.axes, image.origin, image.cell, outside, front)


def rim_centre(outline: np.ndarray, camera: np.ndarray) -> np.ndarray | None:
    """(3,) centre of a view's rim, the centre of a centrally symmetric convex body (an untapered SQ) seen
    from ``camera``, from the (n, 3) outline points; None without a silhouette.

    The rim is the convex hull of the points in the image (its vertices lie where the rays graze the
    surface); the centre is on the ray through the hull's area centroid (the projection of the centre for a
    centrally symmetric silhouette), at the rim's depth (the vertices' median, weighted by the hull's
    perimeter, so the dense corners do not dominate and a flying pixel does not move it) plus the
    perspective offset: for a sphere of radius a at distance D the rim lies a^2 / D = rho^2 / D_m in front
    of the centre (rho the rim's radius: twice the square root of the hull's smaller second moment).
    """
    from scipy.spatial import ConvexHull, QhullError

    projected = _projected(outline, camera)
    if projected is None:
        return None
    axes, local, image = projected
    try:
        hull = ConvexHull(image)
    except QhullError:
        return None
    polygon = image[hull.vertices]  # counter-clockwise
    nxt = np.roll(polygon, -1, axis=0)
    cross = polygon[:, 0] * nxt[:, 1] - nxt[:, 0] * polygon[:, 1]
    area = 0.5 * cross.sum()
    if not area > 0.0:
        return None
    centroid = ((polygon + nxt) * cross[:, None]).sum(axis=0) / (6.0 * area)
    p, q = polygon - centroid, nxt - centroid
    c = p[:, 0] * q[:, 1] - q[:, 0] * p[:, 1]
    sxx = (c * (p[:, 0] ** 2 + p[:, 0] * q[:, 0] + q[:, 0] ** 2)).sum() / (12.0 * area)
    syy = (c * (p[:, 1] ** 2 + p[:, 1] * q[:, 1] + q[:, 1] ** 2)).sum() / (12.0 * area)
    sxy = (
        c * (2 * p[:, 0] * p[:, 1] + p[:, 0] * q[:, 1] + q[:, 0] * p[:, 1] + 2 * q[:, 0] * q[:, 1])
    ).sum() / (24.0 * area)
    minor = float(np.linalg.eigvalsh(np.array([[sxx, sxy], [sxy, syy]]))[0])
    edges = np.linalg.norm(nxt - polygon, axis=1)
    weights = 0.5 * (edges + np.roll(edges, 1))
    depths = local[hull.vertices, 2]
    order = np.argsort(depths)
    cumulative = np.cumsum(weights[order])
    rim_depth = float(depths[order][np.searchsorted(cumulative, 0.5 * cumulative[-1])])
    rho2 = 4.0 * max(minor, 0.0) * rim_depth**2
    depth = rim_depth + rho2 / rim_depth
    return camera + axes @ np.array([centroid[0] * depth, centroid[1] * depth, depth])


def _camera_axes(forward: np.ndarray) -> np.ndarray:
    """(3, 3) camera axes (columns) with z along the unit ``forward``."""
    helper = np.eye(3)[int(np.argmin(np.abs(forward)))]
    right = np.cross(helper, forward)
    right /= np.linalg.norm(right)
    return np.column_stack([right, np.cross(forward, right), forward])


def mirrored(points: np.ndarray, centre: np.ndarray, carving: ViewCarving | None) -> np.ndarray:
    """Plausible hidden side of a single view: the (n, 3) ``points`` reflected through the rim's ``centre``
    (:func:`rim_centre`); reflected points the view contradicts (outside the silhouette, or in front of the
    measured depth) are dropped."""
    reflected = 2.0 * centre - points
    if carving is None:
        return reflected
    grid, depth, _ = carving._project(reflected)
    inside = _bilinear(carving.outside, grid)[0] <= 0.0
    cells = np.clip(np.rint(grid).astype(int), 0, np.array(carving.front.shape) - 1)
    behind = depth >= carving.front[cells[:, 0], cells[:, 1]]
    return reflected[inside & behind]
