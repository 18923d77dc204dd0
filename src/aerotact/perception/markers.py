"""GelSight marker detection (reference frame) and tracking (every frame).

Works on camera frames from the real sensor or the simulator alike: arrays in, arrays out.

In:  a no-contact reference frame (once, before take-off) and then one camera frame per
     tick (30 Hz), each an (H, W, 3) uint8 colour image, RGB by default (``color_order="bgr"``
     for frames straight from OpenCV).
Out: :func:`detect_markers` -> :class:`MarkerGrid` (all whole markers of the reference, their
     grid indices, the grid basis and the N central markers selected for tracking);
     :meth:`MarkerTracker.update` -> :class:`MarkerField` (reference and current positions,
     displacement, per-marker validity and source, frame validity) and
     :meth:`MarkerField.feature` -> the (2N,) float32 feature of the force estimator
     (paper Sec. III-B-1: the central 39 markers, 78 numbers).

Image frame: x to the right along the columns, y down along the rows, in px; (0, 0) is the
centre of the top-left pixel (the OpenCV convention for sub-pixel positions). Positions are
(x, y) pairs; grid indices are (row, col) pairs, row growing with y, col growing with x.

Method
------
Detection: luminance -> background-normalised darkness ``D = 1 - I / B`` with ``B`` a
morphological closing (dark blobs removed) of the smoothed image, smoothed again ->
Otsu threshold on ``D`` -> connected components filtered by area, fill ratio and
elongation, components touching the image border kept but flagged as cut -> sub-pixel
centroids as darkness-weighted first moments over each blob grown by 2 px -> grid basis
from the nearest-neighbour vectors
(two separate basis vectors, so anisotropic pixel scales and small shears are allowed) ->
integer (row, col) by a breadth-first walk over neighbouring blobs starting at the blob
nearest the view centre (local steps, so lens distortion does not break the indexing; blobs
between grid sites are never reached and drop out) -> the N whole markers nearest the view
centre (at least half a spacing inside the border), in row-major grid order.

Tracking: each frame is turned once into a dark-blob map (black-hat normalised by the local
background, soft-thresholded, 8 bit) and the selected markers are tracked with pyramidal
Lucas-Kanade *from the reference* positions in the reference map, warm-started at the
previous frame's positions. Against the reference rather than frame to frame: the
displacement to the reference is measured directly in every frame, so it cannot drift and a
one-off error (an occluded or corrupt frame, a track that slipped) is gone in the next
frame instead of being carried forever in the chained sum; the printed dots keep their
shape under contact, so comparing with the reference costs no accuracy (in a 900-frame
oscillating-shear check on a real frame both were at 0.04 px median). The warm start keeps
the search local, which the periodic grid needs (a marker moved by a whole spacing looks
like its neighbour). A tracked point is rejected when LK fails, comes closer to the image
border than the marker radius (the marker is cut), ends on a light pixel, or disagrees
with its grid neighbours by more than half a spacing; a rejected marker is re-detected as
a blob near its predicted position, else its displacement is interpolated from its valid
grid neighbours (local affine fit, median when degenerate).
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass
from enum import IntEnum

import cv2
import numpy as np
from scipy.spatial import cKDTree

__all__ = [
    "MarkerSource",
    "MarkerGrid",
    "MarkerField",
    "MarkerTracker",
    "detect_markers",
    "darkness_map",
    "to_gray",
]

_COLOR_ORDERS = ("rgb", "bgr")


class MarkerSource(IntEnum):
    """How a marker position of a :class:`MarkerField` was obtained (stored as int8)."""

    TRACKED = 0
    """Lucas-Kanade from the reference, accepted by every check."""
    REDETECTED = 1
    """LK rejected; a dark blob found near the predicted position."""
    INTERPOLATED = 2
    """Not measured; displacement interpolated from valid grid neighbours."""
    LOST = 3
    """Not measured and no valid neighbours: the previous displacement is held (invalid)."""


# --------------------------------------------------------------------------------------
# messages
# --------------------------------------------------------------------------------------


def _frozen(a: np.ndarray) -> np.ndarray:
    a = np.ascontiguousarray(a)
    a.setflags(write=False)
    return a


@dataclass(frozen=True, eq=False)
class MarkerGrid:
    """Markers found in a no-contact reference frame.

    Attributes
    ----------
    positions_px : ndarray, (M, 2) float64
        Sub-pixel centres (x, y) of every marker on the grid, px, image frame, sorted
        row-major by ``grid_index``. Markers cut by the image border are included but
        flagged in ``cut_by_border`` (their centroid is biased towards the image inside).
    grid_index : ndarray, (M, 2) int64
        (row, col) of each marker; the top-left occupied row and column are 0. Missing
        markers leave gaps (indices are not renumbered).
    cut_by_border : ndarray, (M,) bool
        True for markers whose blob touches the image border (never selected).
    spacing_px : float
        Mean length of the two grid basis vectors, px.
    angle_rad : float
        Direction of the column step (``basis_px[:, 0]``) from the image x axis, rad,
        positive towards +y (clockwise on screen), in (-pi/4, pi/4].
    basis_px : ndarray, (2, 2) float64
        Columns: the image step (x, y) in px from one marker to the next column and to the
        next row (median over the nearest-neighbour vectors).
    selected : ndarray, (N,) int64
        Indices into ``positions_px`` of the N whole markers nearest the view centre (among
        those at least ``selection_margin_px`` inside the border), ascending (so row-major
        by grid index). Distances are measured on the fitted affine grid in grid units and
        rounded to 0.05 spacing; near-ties go to the earlier marker in row-major order.
    area_px : ndarray, (M,) float64
        Thresholded blob areas, px^2.
    peak_darkness : ndarray, (M,) float64
        Largest background-normalised darkness inside each blob, 0 (background) to 1 (black).
    image_shape : (int, int)
        (H, W) of the reference frame, px.
    n_blobs : int
        Dark blobs found before the grid walk (after the shape filters, cut ones included).
    """

    positions_px: np.ndarray
    grid_index: np.ndarray
    cut_by_border: np.ndarray
    spacing_px: float
    angle_rad: float
    basis_px: np.ndarray
    selected: np.ndarray
    area_px: np.ndarray
    peak_darkness: np.ndarray
    image_shape: tuple[int, int]
    n_blobs: int

    @property
    def n_markers(self) -> int:
        """Number M of markers on the grid."""
        return int(self.positions_px.shape[0])

    @property
    def selected_positions_px(self) -> np.ndarray:
        """(N, 2) float64: centres (x, y) of the selected markers, px, row-major order."""
        return self.positions_px[self.selected]

    @property
    def selected_grid_index(self) -> np.ndarray:
        """(N, 2) int64: (row, col) of the selected markers."""
        return self.grid_index[self.selected]

    @property
    def marker_diameter_px(self) -> float:
        """Median equivalent diameter of the whole thresholded blobs, px."""
        return float(2.0 * np.sqrt(np.median(self.area_px[~self.cut_by_border]) / np.pi))


@dataclass(frozen=True, eq=False)
class MarkerField:
    """Marker motion in one frame relative to the no-contact reference.

    Attributes
    ----------
    reference_px : ndarray, (N, 2) float64
        Reference centres (x, y), px, image frame (row-major grid order of the selection).
    position_px : ndarray, (N, 2) float64
        Centres (x, y) in this frame, px.
    displacement_px : ndarray, (N, 2) float64
        ``position_px - reference_px``, px.
    valid : ndarray, (N,) bool
        True when the position is an estimate from this frame (``source`` TRACKED,
        REDETECTED or INTERPOLATED); False when LOST (previous displacement held) or when
        the whole frame was unusable.
    source : ndarray, (N,) int8
        :class:`MarkerSource` value per marker.
    frame_valid : bool
        False for a corrupt frame (wrong dtype or channels, non-finite, black or uniform)
        or when fewer than ``min_valid_fraction`` of the markers were measured (TRACKED or
        REDETECTED). Consumers should skip such frames; the arrays then hold the last good
        estimate.
    grid_index : ndarray, (N, 2) int64
        (row, col) of each marker in the reference grid.
    """

    reference_px: np.ndarray
    position_px: np.ndarray
    displacement_px: np.ndarray
    valid: np.ndarray
    source: np.ndarray
    frame_valid: bool
    grid_index: np.ndarray

    @property
    def n_markers(self) -> int:
        """Number N of tracked markers."""
        return int(self.reference_px.shape[0])

    @property
    def n_measured(self) -> int:
        """Markers TRACKED or REDETECTED in this frame."""
        return int(np.count_nonzero(self.source <= MarkerSource.REDETECTED)) if self.frame_valid else 0

    def feature(self) -> np.ndarray:
        """Displacement feature for the force estimator.

        Returns
        -------
        ndarray, (2N,) float32
            ``[dx_0, dy_0, dx_1, dy_1, ...]`` in px, markers in row-major grid order
            (the order of ``reference_px``); 78 numbers for the paper's 39 markers.
        """
        return self.displacement_px.astype(np.float32).reshape(-1)


# --------------------------------------------------------------------------------------
# image helpers
# --------------------------------------------------------------------------------------


def _check_color_order(color_order: str) -> str:
    co = str(color_order).lower()
    if co not in _COLOR_ORDERS:
        raise ValueError(f"color_order={color_order!r}; allowed: 'rgb' or 'bgr'")
    return co


def _check_reference(frame: object) -> np.ndarray:
    if not isinstance(frame, np.ndarray):
        raise ValueError(f"reference frame must be a numpy array, got {type(frame).__name__}")
    if frame.dtype != np.uint8:
        raise ValueError(f"reference frame dtype is {frame.dtype}; allowed: uint8 (0-255)")
    if frame.ndim != 3 or frame.shape[2] != 3:
        raise ValueError(f"reference frame shape is {frame.shape}; allowed: (H, W, 3) colour")
    if frame.shape[0] < 16 or frame.shape[1] < 16:
        raise ValueError(f"reference frame shape is {frame.shape}; allowed: at least 16 x 16 px")
    return frame


def to_gray(frame: np.ndarray, color_order: str = "rgb") -> np.ndarray:
    """Luminance of a colour frame.

    Parameters
    ----------
    frame : ndarray, (H, W, 3) uint8
        Colour frame in ``color_order``.
    color_order : {"rgb", "bgr"}
        Channel order of ``frame`` (OpenCV capture and ``cv2.imread`` give BGR).

    Returns
    -------
    ndarray, (H, W) uint8
    """
    code = cv2.COLOR_RGB2GRAY if _check_color_order(color_order) == "rgb" else cv2.COLOR_BGR2GRAY
    return cv2.cvtColor(np.ascontiguousarray(frame), code)


def _odd(n: float, lo: int = 3) -> int:
    k = max(lo, int(round(n)))
    return k if k % 2 == 1 else k + 1


def darkness_map(gray: np.ndarray, kernel_px: int) -> np.ndarray:
    """Background-normalised darkness of a grayscale image.

    ``D = 1 - I / B``, with ``I`` the image smoothed by a 3 x 3 Gaussian and ``B`` its
    morphological closing with a ``kernel_px`` square (which fills dark blobs narrower than
    the kernel), box-smoothed over the same size but kept at or below the closing. Near the
    border the smaller of the plain closing and a closing of the image continued by odd
    reflection is used. Uneven illumination and colour cancel in the ratio, so a marker
    reads about its ink opacity everywhere in the view.

    Parameters
    ----------
    gray : ndarray, (H, W) uint8
    kernel_px : int
        Closing size, px; must exceed the marker diameter.

    Returns
    -------
    ndarray, (H, W) float32
        Darkness in [0, 1].
    """
    k = _odd(kernel_px)
    img = cv2.GaussianBlur(gray, (3, 3), 0).astype(np.float32)
    se = cv2.getStructuringElement(cv2.MORPH_RECT, (k, k))
    bg = cv2.morphologyEx(img, cv2.MORPH_CLOSE, se)
    # near the border the closing sees only the brighter inside and overestimates a
    # vignetted corner; a closing of the image continued by odd reflection (which extends
    # illumination ramps, but mirrors dark dots into bright ones) errs the other way near
    # markers: both only overestimate, so the smaller is the better estimate
    pad = np.pad(img, k, mode="reflect", reflect_type="odd")
    bg = np.minimum(bg, cv2.morphologyEx(pad, cv2.MORPH_CLOSE, se)[k:-k, k:-k])
    # smooth the closing, but never above it (the box would carry bright light into a
    # vignetted corner and make it look dark)
    bg = np.minimum(cv2.blur(bg, (k, k)), bg)
    d = 1.0 - img / np.maximum(bg, 1.0)
    return np.clip(d, 0.0, 1.0, out=d)


def _weighted_centroid(d: np.ndarray, mask: np.ndarray, x0: int, y0: int, floor: float):
    """Darkness-weighted centroid (x, y) and second-moment elongation of one blob."""
    w = np.where(mask, np.maximum(d - floor, 0.0), 0.0)
    s = float(w.sum())
    if s <= 0.0:
        return None
    ys, xs = np.mgrid[0 : d.shape[0], 0 : d.shape[1]]
    cx = float((w * xs).sum() / s)
    cy = float((w * ys).sum() / s)
    dx, dy = xs - cx, ys - cy
    cxx, cyy, cxy = (w * dx * dx).sum() / s, (w * dy * dy).sum() / s, (w * dx * dy).sum() / s
    tr, det = cxx + cyy, cxx * cyy - cxy * cxy
    disc = np.sqrt(max(tr * tr / 4.0 - det, 0.0))
    l1, l2 = tr / 2.0 + disc, tr / 2.0 - disc
    ratio = float(np.sqrt(max(l2, 0.0) / l1)) if l1 > 0 else 0.0
    return cx + x0, cy + y0, ratio


def _find_blobs(
    d: np.ndarray,
    threshold: float,
    min_area_px: float,
    max_area_px: float,
    border_margin_px: int,
    min_fill: float,
    min_axis_ratio: float,
):
    """Dark blobs of a darkness map: centroids (K, 2), areas (K,), peaks (K,), cut (K,) bool.

    Blobs whose box comes within ``border_margin_px`` of the image edge are kept (they help
    the grid walk) but flagged ``cut``; the shape filters are not applied to them.
    """
    h, w = d.shape
    binary = (d > threshold).astype(np.uint8)
    n, labels, stats, _ = cv2.connectedComponentsWithStats(binary, connectivity=8)
    pts, areas, peaks, border = [], [], [], []
    pad = 2
    grow = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * pad + 1, 2 * pad + 1))
    for i in range(1, n):
        x, y, bw, bh, area = (int(v) for v in stats[i])
        if area < min_area_px or area > max_area_px:
            continue
        cut = (
            x <= border_margin_px
            or y <= border_margin_px
            or x + bw >= w - border_margin_px
            or y + bh >= h - border_margin_px
        )
        if not cut and (area < min_fill * bw * bh or min(bw, bh) < min_axis_ratio * max(bw, bh)):
            continue
        x0, y0 = max(x - pad, 0), max(y - pad, 0)
        x1, y1 = min(x + bw + pad, w), min(y + bh + pad, h)
        sub_lab = labels[y0:y1, x0:x1]
        own = (sub_lab == i).astype(np.uint8)
        mask = (cv2.dilate(own, grow) > 0) & ((sub_lab == 0) | (sub_lab == i))
        sub_d = d[y0:y1, x0:x1]
        res = _weighted_centroid(sub_d, mask, x0, y0, 0.5 * threshold)
        if res is None or (not cut and res[2] < min_axis_ratio):
            continue
        pts.append(res[:2])
        areas.append(float(area))
        peaks.append(float(sub_d[own > 0].max()))
        border.append(cut)
    return (
        np.asarray(pts, dtype=float).reshape(-1, 2),
        np.asarray(areas, dtype=float),
        np.asarray(peaks, dtype=float),
        np.asarray(border, dtype=bool),
    )


# --------------------------------------------------------------------------------------
# grid fitting
# --------------------------------------------------------------------------------------


def _grid_basis(points: np.ndarray) -> np.ndarray:
    """Grid basis (2, 2) [col step, row step] from nearest-neighbour vectors, px."""
    k = min(5, len(points))
    tree = cKDTree(points)
    dist, idx = tree.query(points, k=k)
    d1 = np.median(dist[:, 1])
    vec = (points[idx[:, 1:]] - points[:, None, :]).reshape(-1, 2)
    vec = vec[np.linalg.norm(vec, axis=1) < 1.5 * d1]
    phi = np.arctan2(vec[:, 1], vec[:, 0])
    # 4-fold symmetric mean direction of the grid axes
    a = np.angle(np.mean(np.exp(4j * phi))) / 4.0
    u = np.array([np.cos(a), np.sin(a)])
    v = np.array([-np.sin(a), np.cos(a)])
    pu, pv = vec @ u, vec @ v
    along_u = np.abs(pu) >= np.abs(pv)
    cu = vec[along_u] * np.sign(pu[along_u])[:, None]
    cv_ = vec[~along_u] * np.sign(pv[~along_u])[:, None]
    if len(cu) == 0 or len(cv_) == 0:
        raise ValueError(
            f"cannot fit a 2-D grid: the {len(points)} blobs lie along one line; "
            "allowed: a 2-D marker array"
        )
    return np.stack([np.median(cu, axis=0), np.median(cv_, axis=0)], axis=1)


def _walk_grid(points: np.ndarray, basis: np.ndarray, start: int, tol: float = 0.3):
    """Integer (col, row) offsets by a breadth-first walk over neighbouring blobs.

    Returns an (K, 2) int array (col, row), with a large negative sentinel for blobs
    never reached.
    """
    inv = np.linalg.inv(basis)
    reach = 1.6 * float(np.max(np.linalg.norm(basis, axis=0)))
    tree = cKDTree(points)
    unset = np.iinfo(np.int64).min
    idx = np.full((len(points), 2), unset, dtype=np.int64)
    idx[start] = 0
    queue = deque([start])
    while queue:
        p = queue.popleft()
        for q in tree.query_ball_point(points[p], reach):
            if q == p or idx[q, 0] != unset:
                continue
            c = inv @ (points[q] - points[p])
            cr = np.round(c)
            if np.max(np.abs(c - cr)) > tol or np.max(np.abs(cr)) > 1:
                continue
            idx[q] = idx[p] + cr.astype(np.int64)
            queue.append(q)
    return idx, unset


def detect_markers(
    frame: np.ndarray,
    n_markers: int = 39,
    *,
    color_order: str = "rgb",
    background_kernel_px: int | None = None,
    min_area_px: float = 4.0,
    border_margin_px: int = 1,
    selection_margin_px: float | None = None,
) -> MarkerGrid:
    """Detect the marker grid in a no-contact reference frame.

    Parameters
    ----------
    frame : ndarray, (H, W, 3) uint8
        Reference frame (nothing touching the gel).
    n_markers : int
        Number N of central markers to select (the paper tracks 39).
    color_order : {"rgb", "bgr"}
        Channel order of ``frame``.
    background_kernel_px : int, optional
        Size of the closing that estimates the background, px; must exceed the marker
        diameter. Default: ``min(H, W) / 8`` (30 px for 240 x 320), at least 15.
    min_area_px : float
        Smallest blob kept, px^2 (dust and noise specks are smaller).
    border_margin_px : int
        Blobs whose bounding box comes within this many px of the image edge are taken as
        cut by the border: kept on the grid, flagged ``cut_by_border``, never selected.
    selection_margin_px : float, optional
        Only markers whose centre lies at least this far inside the image border are
        selected (shear would push outer ones out of view). Default: half a grid spacing.

    Returns
    -------
    MarkerGrid

    Raises
    ------
    ValueError
        Bad frame (dtype, shape), bad parameters, or fewer than ``n_markers`` markers on the
        grid (the message says how many blobs were found).
    """
    frame = _check_reference(frame)
    if int(n_markers) != n_markers or n_markers < 1:
        raise ValueError(f"n_markers={n_markers!r}; allowed: an integer >= 1")
    n_markers = int(n_markers)
    if border_margin_px < 0:
        raise ValueError(f"border_margin_px={border_margin_px}; allowed: >= 0")
    h, w = frame.shape[:2]
    k = background_kernel_px if background_kernel_px is not None else max(15, min(h, w) // 8)
    if k < 3:
        raise ValueError(f"background_kernel_px={background_kernel_px}; allowed: >= 3 px")
    gray = to_gray(frame, color_order)
    d = darkness_map(gray, k)
    d8 = (d * 255.0).astype(np.uint8)
    otsu, _ = cv2.threshold(d8, 0, 255, cv2.THRESH_BINARY | cv2.THRESH_OTSU)
    threshold = float(np.clip(otsu / 255.0, 0.15, 0.6))
    max_area = 0.8 * k * k
    pts, areas, peaks, cut = _find_blobs(d, threshold, min_area_px, max_area, border_margin_px, 0.45, 0.45)
    n_blobs = len(pts)
    need = f"need at least n_markers={n_markers} whole markers on a 2-D grid"
    if np.count_nonzero(~cut) >= 3:
        # drop blobs far from the typical marker size (specks, merged blobs, slivers)
        med = np.median(areas[~cut])
        keep = (areas >= np.where(cut, 0.15, 0.3) * med) & (areas <= 3.0 * med)
        pts, areas, peaks, cut = pts[keep], areas[keep], peaks[keep], cut[keep]
    n_whole = int(np.count_nonzero(~cut))
    if n_whole < max(n_markers, 5):
        raise ValueError(
            f"found {n_blobs} marker-like dark blobs ({n_whole} whole ones of typical size, "
            f"{int(np.count_nonzero(cut))} cut by the border) in the reference frame; {need}"
        )
    basis = _grid_basis(pts[~cut])
    if abs(np.linalg.det(basis)) < 1e-3 * np.linalg.norm(basis) ** 2:
        raise ValueError(f"degenerate marker grid basis {basis.tolist()}; {need}")
    centre = np.array([0.5 * (w - 1), 0.5 * (h - 1)])
    whole = np.flatnonzero(~cut)
    start = int(whole[np.argmin(np.linalg.norm(pts[whole] - centre, axis=1))])
    cr, unset = _walk_grid(pts, basis, start)
    on = cr[:, 0] != unset
    pts, areas, peaks, cut, cr = pts[on], areas[on], peaks[on], cut[on], cr[on]
    # duplicates (two blobs at one grid site): keep the whole one nearest the affine fit
    design = np.column_stack([cr.astype(float), np.ones(len(cr))])
    coef, *_ = np.linalg.lstsq(design[~cut], pts[~cut], rcond=None)
    resid = np.linalg.norm(design @ coef - pts, axis=1) + 1e6 * cut
    order = np.lexsort((resid, cr[:, 0], cr[:, 1]))
    first = np.ones(len(order), dtype=bool)
    first[1:] = np.any(np.diff(cr[order], axis=0) != 0, axis=1)
    keep = np.sort(order[first])
    pts, areas, peaks, cut, cr = pts[keep], areas[keep], peaks[keep], cut[keep], cr[keep]
    grid_index = np.column_stack([cr[:, 1] - cr[:, 1].min(), cr[:, 0] - cr[:, 0].min()])
    if np.count_nonzero(~cut) < n_markers:
        raise ValueError(
            f"found {n_blobs} marker-like dark blobs but only {int(np.count_nonzero(~cut))} "
            f"whole ones lie on one grid; {need}"
        )
    rm = np.lexsort((grid_index[:, 1], grid_index[:, 0]))
    pts, areas, peaks, cut, grid_index = pts[rm], areas[rm], peaks[rm], cut[rm], grid_index[rm]
    # refit the basis on the whole markers: p = [col, row, 1] @ coef (affine least squares)
    design = np.column_stack([grid_index[:, 1], grid_index[:, 0], np.ones(len(pts))]).astype(float)
    coef, *_ = np.linalg.lstsq(design[~cut], pts[~cut], rcond=None)
    basis = coef[:2].T.copy()
    # the N whole markers nearest the view centre that lie at least ``margin`` inside the
    # border (so that shear does not push them out of view); distances in grid units on the fitted
    # grid (noise-free, so the choice does not flicker between reference frames), rounded to
    # 0.05 spacing so near-ties fall back to row-major order
    ideal = design @ coef
    dist = np.linalg.norm(np.linalg.solve(basis, (ideal - centre).T).T, axis=1)
    spacing = float(np.mean(np.linalg.norm(basis, axis=0)))
    margin = 0.5 * spacing if selection_margin_px is None else float(selection_margin_px)
    inner = (
        ~cut
        & (pts[:, 0] >= margin)
        & (pts[:, 0] <= w - 1 - margin)
        & (pts[:, 1] >= margin)
        & (pts[:, 1] <= h - 1 - margin)
    )
    if np.count_nonzero(inner) < n_markers:
        raise ValueError(
            f"only {int(np.count_nonzero(inner))} whole markers lie at least {margin:.1f} px inside "
            f"the image border ({len(pts)} on the grid, {n_blobs} blobs found); {need}"
        )
    dq = np.round(dist / 0.05).astype(np.int64) + np.where(inner, 0, 1 << 40)
    selected = np.sort(np.lexsort((np.arange(len(pts)), dq))[:n_markers])
    return MarkerGrid(
        positions_px=_frozen(pts),
        grid_index=_frozen(grid_index.astype(np.int64)),
        cut_by_border=_frozen(cut),
        spacing_px=spacing,
        angle_rad=float(np.arctan2(basis[1, 0], basis[0, 0])),
        basis_px=_frozen(basis),
        selected=_frozen(selected.astype(np.int64)),
        area_px=_frozen(areas),
        peak_darkness=_frozen(peaks),
        image_shape=(int(h), int(w)),
        n_blobs=int(n_blobs),
    )


# --------------------------------------------------------------------------------------
# tracking
# --------------------------------------------------------------------------------------


class MarkerTracker:
    """Track the central markers of a GelSight sensor relative to its no-contact reference.

    Parameters
    ----------
    reference_frame : ndarray, (H, W, 3) uint8
        No-contact frame (taken before take-off).
    n_markers : int
        Markers to track, the N nearest the view centre (paper: 39 -> 78-dim feature).
    color_order : {"rgb", "bgr"}
        Channel order of every frame.
    grid : MarkerGrid, optional
        A detection of ``reference_frame`` to reuse; default: :func:`detect_markers`.
    win_size_px : int, optional
        LK window side, px (odd). Default: 0.7 of the grid spacing, 11 to 31 (21 for the
        ~30 px spacing of a 320 x 240 GelSight).
    pyramid_levels : int
        LK pyramid levels above the full image (``maxLevel``), 0 to 4.
    min_valid_fraction : float
        A frame whose measured (TRACKED or REDETECTED) fraction is below this is reported
        ``frame_valid=False`` and does not move the warm start.
    min_darkness_fraction : float
        A tracked point must land on a pixel at least this fraction as dark (in the blob
        map) as its marker in the reference, else it is rejected.
    max_neighbour_jump : float
        Largest disagreement between a marker's displacement and the median of its grid
        neighbours', in grid spacings, before it is rejected.
    redetect : bool
        Try blob re-detection before interpolating a rejected marker.

    Raises
    ------
    ValueError
        Bad reference frame or parameters, or too few detectable markers.
    """

    def __init__(
        self,
        reference_frame: np.ndarray,
        n_markers: int = 39,
        *,
        color_order: str = "rgb",
        grid: MarkerGrid | None = None,
        win_size_px: int | None = None,
        pyramid_levels: int = 2,
        min_valid_fraction: float = 0.5,
        min_darkness_fraction: float = 0.35,
        max_neighbour_jump: float = 0.5,
        redetect: bool = True,
    ) -> None:
        reference_frame = _check_reference(reference_frame)
        self.color_order = _check_color_order(color_order)
        if grid is None:
            grid = detect_markers(reference_frame, n_markers, color_order=self.color_order)
        elif grid.image_shape != reference_frame.shape[:2]:
            raise ValueError(
                f"grid was detected on a {grid.image_shape} frame, reference frame is "
                f"{reference_frame.shape[:2]}; they must match"
            )
        if len(grid.selected) != n_markers:
            raise ValueError(
                f"grid selects {len(grid.selected)} markers, n_markers={n_markers}; they must match"
            )
        if not 0 <= int(pyramid_levels) <= 4:
            raise ValueError(f"pyramid_levels={pyramid_levels}; allowed: 0 to 4")
        if not 0.0 <= min_valid_fraction <= 1.0:
            raise ValueError(f"min_valid_fraction={min_valid_fraction}; allowed: 0 to 1")
        if not 0.0 <= min_darkness_fraction < 1.0:
            raise ValueError(f"min_darkness_fraction={min_darkness_fraction}; allowed: [0, 1)")
        if not max_neighbour_jump > 0.0:
            raise ValueError(f"max_neighbour_jump={max_neighbour_jump}; allowed: > 0 (spacings)")
        self.grid = grid
        self.shape = grid.image_shape
        self.spacing_px = grid.spacing_px
        win = win_size_px if win_size_px is not None else min(31, _odd(0.7 * grid.spacing_px, 11))
        if int(win) != win or win < 5 or win % 2 == 0:
            raise ValueError(f"win_size_px={win_size_px}; allowed: an odd integer >= 5")
        self.win_size = (int(win), int(win))
        self.pyramid_levels = int(pyramid_levels)
        self.min_valid_fraction = float(min_valid_fraction)
        self.min_darkness_fraction = float(min_darkness_fraction)
        self.max_neighbour_jump = float(max_neighbour_jump)
        self.redetect = bool(redetect)
        self._criteria = (cv2.TERM_CRITERIA_EPS | cv2.TERM_CRITERIA_COUNT, 20, 0.01)
        diam = grid.marker_diameter_px
        kb = _odd(2.0 * diam + 3)
        self._blackhat_k = cv2.getStructuringElement(cv2.MORPH_RECT, (kb, kb))

        sel = grid.selected
        self.reference_px = _frozen(grid.positions_px[sel].astype(np.float64))
        self.grid_index = _frozen(grid.grid_index[sel])
        self._ref32 = np.ascontiguousarray(self.reference_px, dtype=np.float32).reshape(-1, 1, 2)
        self._area = np.median(grid.area_px[sel])
        ref_map = self.blob_map(reference_frame)
        self._ref_dark = self._sample(ref_map, self.reference_px).astype(np.float64)
        self._dark_floor = self.min_darkness_fraction * self._ref_dark
        self._ref_map = ref_map
        # grid neighbours among the selected markers (Chebyshev distance 1), padded with -1
        gi = self.grid_index
        cheb = np.max(np.abs(gi[:, None, :] - gi[None, :, :]), axis=2)
        nb = [np.flatnonzero(cheb[i] == 1) for i in range(len(gi))]
        width = max(1, max(len(x) for x in nb))
        self._nbr = np.full((len(gi), width), -1, dtype=np.int64)
        for i, x in enumerate(nb):
            self._nbr[i, : len(x)] = x
        self._nbr_mask = self._nbr >= 0
        self._nbr_idx = np.where(self._nbr_mask, self._nbr, 0)
        self._rows = np.arange(len(gi))
        self._jump2_max = (self.max_neighbour_jump * self.spacing_px) ** 2
        self._edge_px = 0.5 * diam + 1.0
        self.reset()

    # ---------------------------------------------------------------- helpers

    @property
    def n_markers(self) -> int:
        """Number N of tracked markers."""
        return int(self.reference_px.shape[0])

    def reset(self) -> None:
        """Forget the motion so far (next frame is searched from the reference positions)."""
        self._prev_disp = np.zeros_like(self.reference_px)

    def blob_map(self, frame: np.ndarray) -> np.ndarray:
        """Dark-blob map the tracker runs on.

        Black-hat (closing minus image, closing wider than two marker diameters) divided by
        the closing: darkness relative to the local background, so illumination, colour and
        smooth contact shading cancel; values below 0.15 (weak texture) are cut and the rest
        stretched to 0-255.

        Parameters
        ----------
        frame : ndarray, (H, W, 3) uint8, in ``color_order``

        Returns
        -------
        ndarray, (H, W) uint8
        """
        gray = to_gray(frame, self.color_order)
        closed = cv2.morphologyEx(gray, cv2.MORPH_CLOSE, self._blackhat_k)
        # darkness in 1/255: 255 * (B - I) / B
        dark = cv2.divide(cv2.subtract(closed, gray), cv2.max(closed, 1), scale=255.0)
        # soft threshold: (dark - 38) * 255 / 217, saturating
        return cv2.convertScaleAbs(cv2.subtract(dark, 38), alpha=255.0 / 217.0)

    @staticmethod
    def _sample(img: np.ndarray, pts: np.ndarray) -> np.ndarray:
        h, w = img.shape
        xi = np.clip(np.rint(pts[:, 0]).astype(np.int64), 0, w - 1)
        yi = np.clip(np.rint(pts[:, 1]).astype(np.int64), 0, h - 1)
        return img[yi, xi]

    def _field(self, disp: np.ndarray, source: np.ndarray, frame_valid: bool) -> MarkerField:
        valid = (source != MarkerSource.LOST) & frame_valid
        return MarkerField(
            reference_px=self.reference_px,
            position_px=self.reference_px + disp,
            displacement_px=disp,
            valid=valid,
            source=source,
            frame_valid=bool(frame_valid),
            grid_index=self.grid_index,
        )

    def _invalid(self) -> MarkerField:
        return self._field(
            self._prev_disp.copy(), np.full(self.n_markers, MarkerSource.LOST, dtype=np.int8), False
        )

    def _frame_ok(self, frame: object) -> bool:
        if not isinstance(frame, np.ndarray):
            return False
        if frame.ndim >= 2 and tuple(frame.shape[:2]) != self.shape:
            raise ValueError(
                f"frame shape {frame.shape} does not match the reference frame "
                f"{self.shape + (3,)}; allowed: frames of the reference size"
            )
        if frame.dtype != np.uint8 or frame.ndim != 3 or frame.shape[2] != 3:
            return False
        sub = frame[::8, ::8]
        return bool(sub.max() >= 16 and int(sub.max()) - int(sub.min()) >= 8)

    def _neighbour_estimate(self, disp: np.ndarray, ok: np.ndarray, i: int):
        """Displacement of marker i from its valid neighbours: affine fit, else median."""
        nb = self._nbr[i]
        nb = nb[(nb >= 0)]
        nb = nb[ok[nb]]
        if len(nb) == 0:
            return None
        if len(nb) >= 3:
            rel = self.reference_px[nb] - self.reference_px[i]
            a = np.column_stack([np.ones(len(nb)), rel])
            sv = np.linalg.svd(a[:, 1:] - a[:, 1:].mean(axis=0), compute_uv=False)
            if sv[-1] > 0.3 * self.spacing_px:
                coef, *_ = np.linalg.lstsq(a, disp[nb], rcond=None)
                return coef[0]
        return np.median(disp[nb], axis=0)

    def _redetect(self, bmap: np.ndarray, guess: np.ndarray, i: int):
        """Blob centroid nearest ``guess`` (x, y) in the blob map, or None."""
        h, w = bmap.shape
        r = int(np.ceil(0.6 * self.spacing_px))
        gx, gy = int(round(guess[0])), int(round(guess[1]))
        x0, y0, x1, y1 = max(gx - r, 0), max(gy - r, 0), min(gx + r + 1, w), min(gy + r + 1, h)
        if x1 - x0 < 3 or y1 - y0 < 3:
            return None
        sub = bmap[y0:y1, x0:x1]
        thr = 0.5 * self._ref_dark[i]
        n, lab, stats, cents = cv2.connectedComponentsWithStats((sub > thr).astype(np.uint8), connectivity=8)
        best, best_d = None, 0.5 * self.spacing_px
        for j in range(1, n):
            area = stats[j, cv2.CC_STAT_AREA]
            if not 0.25 * self._area <= area <= 3.0 * self._area:
                continue
            bx, by, bw, bh = stats[j, :4]
            if bx == 0 or by == 0 or bx + bw == sub.shape[1] or by + bh == sub.shape[0]:
                continue  # cut by the search window: not a whole blob
            dd = float(np.hypot(cents[j, 0] + x0 - guess[0], cents[j, 1] + y0 - guess[1]))
            if dd < best_d:
                best, best_d = j, dd
        if best is None:
            return None
        wgt = np.where(lab == best, sub.astype(np.float64), 0.0)
        s = wgt.sum()
        ys, xs = np.mgrid[0 : sub.shape[0], 0 : sub.shape[1]]
        return np.array([(wgt * xs).sum() / s + x0, (wgt * ys).sum() / s + y0])

    # ---------------------------------------------------------------- per frame

    def update(self, frame: np.ndarray) -> MarkerField:
        """Track the markers in one frame.

        Parameters
        ----------
        frame : ndarray, (H, W, 3) uint8
            Camera frame of the reference size, in ``color_order``.

        Returns
        -------
        MarkerField
            ``frame_valid=False`` (and the last good displacement) for a corrupt frame:
            not an array, wrong dtype or channel count, black or uniform.

        Raises
        ------
        ValueError
            When the frame's (H, W) differs from the reference (a configuration error).
        """
        if not self._frame_ok(frame):
            return self._invalid()
        bmap = self.blob_map(frame)
        guess = (self.reference_px + self._prev_disp).astype(np.float32).reshape(-1, 1, 2)
        nxt, status, _err = cv2.calcOpticalFlowPyrLK(
            self._ref_map,
            bmap,
            self._ref32,
            guess,
            winSize=self.win_size,
            maxLevel=self.pyramid_levels,
            criteria=self._criteria,
            flags=cv2.OPTFLOW_USE_INITIAL_FLOW,
        )
        pos = nxt.reshape(-1, 2).astype(np.float64)
        h, w = self.shape
        x, y = pos[:, 0], pos[:, 1]
        # a marker closer to the border than its radius is cut (LK and centroids are biased);
        # NaN fails every comparison, so non-finite points drop out here too
        e = self._edge_px
        ok = (status.reshape(-1) == 1) & (x >= e) & (x <= w - 1 - e) & (y >= e) & (y <= h - 1 - e)
        if not ok.all():
            pos[~ok] = self.reference_px[~ok] + self._prev_disp[~ok]
        ok &= self._sample(bmap, pos) >= self._dark_floor
        disp = pos - self.reference_px
        # neighbour consistency: |d_i - median_j d_j| <= max_neighbour_jump * spacing,
        # over the valid grid neighbours j of i (checked when i has at least 2)
        nok = ok[self._nbr_idx] & self._nbr_mask
        cnt = nok.sum(axis=1)
        nd = np.where(nok[:, :, None], disp[self._nbr_idx], np.inf)
        nd.sort(axis=1)
        rows = self._rows
        med = 0.5 * (nd[rows, np.maximum(cnt - 1, 0) // 2] + nd[rows, cnt // 2])
        jump2 = np.einsum("ij,ij->i", disp - med, disp - med)
        ok &= ~((cnt >= 2) & (jump2 > self._jump2_max))
        source = np.where(ok, MarkerSource.TRACKED, MarkerSource.LOST).astype(np.int8)
        lost = np.flatnonzero(~ok)
        if len(lost):
            measured = ok.copy()
            for i in lost:
                est = self._neighbour_estimate(disp, ok, i)
                guess_i = self.reference_px[i] + (est if est is not None else self._prev_disp[i])
                found = self._redetect(bmap, guess_i, i) if self.redetect else None
                if found is not None:
                    disp[i] = found - self.reference_px[i]
                    source[i] = MarkerSource.REDETECTED
                    measured[i] = True
                elif est is not None:
                    disp[i] = est
                    source[i] = MarkerSource.INTERPOLATED
                else:
                    disp[i] = self._prev_disp[i]
            ok = measured
        frame_valid = np.count_nonzero(ok) >= self.min_valid_fraction * self.n_markers
        if not frame_valid:
            return self._invalid()
        self._prev_disp = disp.copy()
        return self._field(disp, source, True)
