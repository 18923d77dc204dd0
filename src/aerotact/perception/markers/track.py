"""Marker tracking on every camera frame (30 Hz) relative to the no-contact reference.

In:  the reference frame (and its :class:`~aerotact.perception.markers.detect.MarkerGrid`),
     then one (H, W, 3) uint8 camera frame per tick.
Out: :meth:`MarkerTracker.update` -> :class:`MarkerField` (reference and current positions,
     displacement, per-marker validity and :class:`MarkerSource`, frame validity);
     :meth:`MarkerField.feature` -> the (2N,) float32 feature of the force estimator.

Method: each frame is turned once into a dark-blob map (black-hat normalised by the local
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

from dataclasses import dataclass
from enum import IntEnum

import cv2
import numpy as np

from aerotact.perception.markers import blobmap as _blob
from aerotact.perception.markers import lk as _lk
from aerotact.perception.markers.detect import MarkerGrid, detect_markers
from aerotact.perception.markers.image import check_color_order, check_reference, odd_size, read_only, to_gray

__all__ = ["MarkerSource", "MarkerField", "MarkerTracker"]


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


# The two sources of a frame's first pass as int8 scalars: np.where gives int8 without a cast,
# and comparing with them skips the enum's conversion (every frame, docs/performance.md).
_TRACKED8 = np.int8(MarkerSource.TRACKED)
_LOST8 = np.int8(MarkerSource.LOST)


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
# tracking
# --------------------------------------------------------------------------------------


def _darkness(gray: np.ndarray, closed: np.ndarray) -> np.ndarray:
    """The blob map from the image and its closing (both (H, W) uint8), OpenCV's passes."""
    # darkness in 1/255: 255 * (B - I) / B
    dark = cv2.divide(cv2.subtract(closed, gray), cv2.max(closed, 1), scale=255.0)
    # soft threshold: (dark - 38) * 255 / 217, saturating
    return cv2.convertScaleAbs(cv2.subtract(dark, 38), alpha=255.0 / 217.0)


# _darkness of every (closing, image) pair: [closed, gray] -> blob map value (64 kB)
_grid = np.arange(256, dtype=np.uint8)
_DARKNESS_TABLE = read_only(_darkness(*np.meshgrid(_grid, _grid)))
del _grid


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
        LK pyramid levels above the full image (``maxLevel``), 0 to 4. One: the search starts
        at the last frame's displacement, so a marker moves at most a few px between frames
        at 30 Hz, well inside one level's reach (~ the window side); a second level changed
        the tracked displacements of a push by at most 0.002 px (rms 0.00015 px) and cost
        0.15 ms a frame (docs/performance.md).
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
    lk : {"compiled", "opencv"}
        The LK implementation: ``compiled`` (:class:`~aerotact.perception.markers.lk.ReferenceLK`,
        the reference's windows built once; the default where numba loads) or OpenCV's
        ``calcOpticalFlowPyrLK`` (the same method in fixed point, rebuilding the reference's
        pyramid every frame). They agree to 0.0015 px on the bench's push frames.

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
        pyramid_levels: int = 1,
        min_valid_fraction: float = 0.5,
        min_darkness_fraction: float = 0.35,
        max_neighbour_jump: float = 0.5,
        redetect: bool = True,
        lk: str | None = None,
    ) -> None:
        reference_frame = check_reference(reference_frame)
        self.color_order = check_color_order(color_order)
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
        win = win_size_px if win_size_px is not None else min(31, odd_size(0.7 * grid.spacing_px, 11))
        if int(win) != win or win < 5 or win % 2 == 0:
            raise ValueError(f"win_size_px={win_size_px}; allowed: an odd integer >= 5")
        self.win_size = (int(win), int(win))
        self.pyramid_levels = int(pyramid_levels)
        self.min_valid_fraction = float(min_valid_fraction)
        self.min_darkness_fraction = float(min_darkness_fraction)
        self.max_neighbour_jump = float(max_neighbour_jump)
        self.redetect = bool(redetect)
        if lk is None:
            lk = "compiled" if _lk.AVAILABLE else "opencv"
        if lk not in ("compiled", "opencv") or (lk == "compiled" and not _lk.AVAILABLE):
            raise ValueError(f"lk={lk!r}; allowed: 'opencv', or 'compiled' where numba loads")
        self.lk = lk
        self._criteria = (cv2.TERM_CRITERIA_EPS | cv2.TERM_CRITERIA_COUNT, 20, 0.01)
        diam = grid.marker_diameter_px
        kb = odd_size(2.0 * diam + 3)
        self._blackhat_k = cv2.getStructuringElement(cv2.MORPH_RECT, (kb, kb))
        # the blob map in one compiled call where it computes OpenCV's passes here (bit for bit)
        self._blob = (_blob.BlobMapper(self.shape, kb, self.color_order == "bgr") if _blob.available() else None)

        sel = grid.selected
        self.reference_px = read_only(grid.positions_px[sel].astype(np.float64))
        self.grid_index = read_only(grid.grid_index[sel])
        self._ref32 = np.ascontiguousarray(self.reference_px, dtype=np.float32).reshape(-1, 1, 2)
        self._area = np.median(grid.area_px[sel])
        ref_map = self.blob_map(reference_frame)
        self._ref_dark = self._sample(ref_map, self.reference_px).astype(np.float64)
        self._dark_floor = self.min_darkness_fraction * self._ref_dark
        self._ref_map = ref_map
        self._ref_lk = (_lk.ReferenceLK(ref_map, self.reference_px, self.win_size[0], self.pyramid_levels,
                                        max_iter=self._criteria[1], eps_px=self._criteria[2])
                        if lk == "compiled" else None)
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
        blob = self._blob
        if blob is not None and blob.accepts(frame):
            return blob(frame)
        gray = to_gray(frame, self.color_order)
        closed = cv2.morphologyEx(gray, cv2.MORPH_CLOSE, self._blackhat_k)
        if _lk.AVAILABLE:  # the passes of _darkness in one lookup per pixel, bit for bit
            out = np.empty_like(gray)
            _lk.darkness_map(gray, closed, _DARKNESS_TABLE, out)
            return out
        return _darkness(gray, closed)

    @staticmethod
    def _sample(img: np.ndarray, pts: np.ndarray) -> np.ndarray:
        h, w = img.shape
        xi = np.clip(np.rint(pts[:, 0]).astype(np.int64), 0, w - 1)
        yi = np.clip(np.rint(pts[:, 1]).astype(np.int64), 0, h - 1)
        return img[yi, xi]

    def _field(self, disp: np.ndarray, source: np.ndarray, frame_valid: bool) -> MarkerField:
        valid = source != _LOST8 if frame_valid else np.zeros(source.shape, dtype=bool)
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
        hi, lo = _lk.frame_range(sub) if _lk.AVAILABLE else (int(sub.max()), int(sub.min()))
        return bool(hi >= 16 and int(hi) - int(lo) >= 8)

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

    def _checks(self, bmap: np.ndarray, pos: np.ndarray, status: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Displacements (N, 2) and acceptance (N,) of LK's points: compiled where numba loads
        (:func:`~aerotact.perception.markers.lk.track_checks`), else :meth:`_checks_numpy`."""
        if not _lk.AVAILABLE:  # pragma: no cover
            return self._checks_numpy(bmap, pos, status)
        disp = np.empty_like(self.reference_px)
        ok = np.empty(self.n_markers, dtype=bool)
        _lk.track_checks(bmap, pos, status, self.reference_px, self._prev_disp, self._edge_px, self._dark_floor,
                         self._nbr_idx, self._nbr_mask, self._jump2_max, disp, ok)
        return disp, ok

    def _checks_numpy(self, bmap: np.ndarray, pos: np.ndarray, status: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The checks of :meth:`_checks` in NumPy (the reference the compiled pass is tested on)."""
        pos = pos.copy()
        h, w = self.shape
        x, y = pos[:, 0], pos[:, 1]
        # a marker closer to the border than its radius is cut (LK and centroids are biased);
        # NaN fails every comparison, so non-finite points drop out here too
        e = self._edge_px
        ok = (status == 1) & (x >= e) & (x <= w - 1 - e) & (y >= e) & (y <= h - 1 - e)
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
        return disp, ok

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
        guess = self.reference_px + self._prev_disp
        if self._ref_lk is not None:
            pos, status = self._ref_lk.track(bmap, guess)
        else:
            nxt, status, _err = cv2.calcOpticalFlowPyrLK(
                self._ref_map,
                bmap,
                self._ref32,
                guess.astype(np.float32).reshape(-1, 1, 2),
                winSize=self.win_size,
                maxLevel=self.pyramid_levels,
                criteria=self._criteria,
                flags=cv2.OPTFLOW_USE_INITIAL_FLOW,
            )
            pos = nxt.reshape(-1, 2).astype(np.float64)
        disp, ok = self._checks(bmap, pos, status.reshape(-1))
        source = np.where(ok, _TRACKED8, _LOST8)
        n_ok = np.count_nonzero(ok)
        if n_ok < self.n_markers:
            lost = np.flatnonzero(~ok)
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
            n_ok = np.count_nonzero(measured)
        frame_valid = n_ok >= self.min_valid_fraction * self.n_markers
        if not frame_valid:
            return self._invalid()
        self._prev_disp = disp.copy()
        return self._field(disp, source, True)
