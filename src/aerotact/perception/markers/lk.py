"""Pyramidal Lucas-Kanade from a fixed reference, compiled (numba): the tracker's inner loop.

The marker tracker always tracks the *same* points of the *same* reference map (the
no-contact frame's markers, see :mod:`.track`), so everything LK computes from the first
image is a constant of the sensor: the reference pyramid, its derivatives, each marker's
window of intensities and gradients, and the 2 x 2 normal matrix with its inverse. OpenCV's
``calcOpticalFlowPyrLK`` (whose Python binding takes images only, not a prebuilt pyramid)
rebuilds all of that on every frame; here it is built once in :class:`ReferenceLK`, and a
frame costs the next image's pyramid plus the Gauss-Newton iterations.

The method is OpenCV's (Bouguet's pyramidal LK with the template's gradient): per level,
coarse to fine, ``delta = -G^-1 sum(grad I * (J(x + d) - I(x)))`` over the window, stop at
``|delta| <= eps``, at ``max_iter``, or on an oscillation (a step undoing the last one,
then half of it is taken back); a window whose smallest eigenvalue (OpenCV's scale: per
pixel of the window, in (Scharr / 1024)^2) is below ``min_eig`` fails. Only the arithmetic
differs: float64 bilinear interpolation and sums instead of OpenCV's 14-bit fixed-point
weights and 5 fractional bits of intensity, so a tracked position differs from OpenCV's by
its rounding (0.0015 px at most on the bench's push frames; the test allows 0.01 px:
``tests/perception/markers/test_lk.py``). Reads outside an image
reflect about its edge (OpenCV's ``BORDER_REFLECT_101``).
"""

from __future__ import annotations

import cv2
import numpy as np

from aerotact.jit import AVAILABLE  # where numba does not load, the tracker keeps OpenCV's LK
from aerotact.jit import njit as _jit

__all__ = ["AVAILABLE", "ReferenceLK", "darkness_map", "frame_range", "track_checks"]


def _reflect(i, n):  # pragma: no cover - compiled
    """Index i mapped into [0, n) by BORDER_REFLECT_101 (n >= 2; |i| < 2n)."""
    if i < 0:
        i = -i
    if i >= n:
        i = 2 * n - 2 - i
    return i


def _sample_window(img, x0, y0, win, out):  # pragma: no cover - compiled
    """Bilinear samples of ``img`` (float32 or uint8, (H, W)) at (x0 + u, y0 + v), u, v in
    [0, win), into ``out`` (win, win) float64."""
    h, w = img.shape
    ix = int(np.floor(x0))
    iy = int(np.floor(y0))
    a = x0 - ix
    b = y0 - iy
    w00 = (1.0 - a) * (1.0 - b)
    w01 = a * (1.0 - b)
    w10 = (1.0 - a) * b
    w11 = a * b
    if ix >= 0 and iy >= 0 and ix + win < w and iy + win < h:
        for v in range(win):
            r0 = iy + v
            for u in range(win):
                c0 = ix + u
                out[v, u] = (w00 * img[r0, c0] + w01 * img[r0, c0 + 1]
                             + w10 * img[r0 + 1, c0] + w11 * img[r0 + 1, c0 + 1])
    else:
        for v in range(win):
            r0 = _reflect(iy + v, h)
            r1 = _reflect(iy + v + 1, h)
            for u in range(win):
                c0 = _reflect(ix + u, w)
                c1 = _reflect(ix + u + 1, w)
                out[v, u] = w00 * img[r0, c0] + w01 * img[r0, c1] + w10 * img[r1, c0] + w11 * img[r1, c1]


def _templates(level_imgs_x, level_imgs_y, level_imgs_i, pts, win, min_eig, tmpl, gx, gy, ginv, ok):  # pragma: no cover
    """Per level L and point k: the window of the reference (``tmpl[L, k]``), of its
    gradients (``gx``, ``gy``), the normal matrix's inverse ``ginv[L, k] = (A22, -A12, A11) /
    det`` and whether the window is trackable (``ok``)."""
    n_lev = len(level_imgs_i)
    half = 0.5 * (win - 1)
    n = pts.shape[0]
    for lev in range(n_lev):
        s = 1.0 / (1 << lev)
        for k in range(n):
            x0 = pts[k, 0] * s - half
            y0 = pts[k, 1] * s - half
            _sample_window(level_imgs_i[lev], x0, y0, win, tmpl[lev, k])
            _sample_window(level_imgs_x[lev], x0, y0, win, gx[lev, k])
            _sample_window(level_imgs_y[lev], x0, y0, win, gy[lev, k])
            a11 = 0.0
            a12 = 0.0
            a22 = 0.0
            for v in range(win):
                for u in range(win):
                    dx = gx[lev, k, v, u]
                    dy = gy[lev, k, v, u]
                    a11 += dx * dx
                    a12 += dx * dy
                    a22 += dy * dy
            det = a11 * a22 - a12 * a12
            # OpenCV's scale: derivatives in Scharr units (32x the gradient), sums / 2^20
            c = 1024.0 / 1048576.0
            e_min = (a22 + a11 - np.sqrt((a11 - a22) ** 2 + 4.0 * a12 * a12)) * c / (2.0 * win * win)
            ok[lev, k] = e_min >= min_eig and det * c * c >= 1.1920929e-07
            if det != 0.0:
                ginv[lev, k, 0] = a22 / det
                ginv[lev, k, 1] = -a12 / det
                ginv[lev, k, 2] = a11 / det


def _mismatch(img, x0, y0, win, tmpl, gx, gy, rows):  # pragma: no cover - compiled
    """``(sum d * gx, sum d * gy)`` over the window, d = J(x0 + u, y0 + v) - tmpl[v, u], J
    the bilinear sample of ``img`` (uint8 (H, W)): rows interpolated first (``rows``, (win + 1,
    win) scratch), then columns; four partial sums per gradient (a fixed order: the same bits
    on every machine, without fastmath)."""
    h, w = img.shape
    ix = int(np.floor(x0))
    iy = int(np.floor(y0))
    a = x0 - ix
    b = y0 - iy
    a0 = 1.0 - a
    b0 = 1.0 - b
    if ix >= 0 and iy >= 0 and ix + win < w and iy + win < h:
        for v in range(win + 1):
            # (through row views: the loops index from 0, which the compiler vectorises)
            seg = img[iy + v, ix:ix + win + 1]
            out = rows[v]
            for u in range(win):
                out[u] = a0 * seg[u] + a * seg[u + 1]
    else:
        for v in range(win + 1):
            r = _reflect(iy + v, h)
            for u in range(win):
                rows[v, u] = a0 * img[r, _reflect(ix + u, w)] + a * img[r, _reflect(ix + u + 1, w)]
    # four independent partial sums (the add's latency, not its throughput, bounds one sum)
    p1 = 0.0
    q1 = 0.0
    r1 = 0.0
    t1 = 0.0
    p2 = 0.0
    q2 = 0.0
    r2 = 0.0
    t2 = 0.0
    w4 = win - (win & 3)
    for v in range(win):
        top, bot, tv, xv, yv = rows[v], rows[v + 1], tmpl[v], gx[v], gy[v]  # (row views, as above)
        for u in range(0, w4, 4):
            d0 = b0 * top[u] + b * bot[u] - tv[u]
            d1 = b0 * top[u + 1] + b * bot[u + 1] - tv[u + 1]
            d2 = b0 * top[u + 2] + b * bot[u + 2] - tv[u + 2]
            d3 = b0 * top[u + 3] + b * bot[u + 3] - tv[u + 3]
            p1 += d0 * xv[u]
            q1 += d1 * xv[u + 1]
            r1 += d2 * xv[u + 2]
            t1 += d3 * xv[u + 3]
            p2 += d0 * yv[u]
            q2 += d1 * yv[u + 1]
            r2 += d2 * yv[u + 2]
            t2 += d3 * yv[u + 3]
        for u in range(w4, win):
            d0 = b0 * top[u] + b * bot[u] - tv[u]
            p1 += d0 * xv[u]
            p2 += d0 * yv[u]
    return (p1 + q1) + (r1 + t1), (p2 + q2) + (r2 + t2)


def _track(next_levels, guess, tmpl, gx, gy, ginv, ok, win, max_iter, eps2, out, status):  # pragma: no cover
    """Track every point from its guess (level-0 px) through the levels, coarse to fine;
    ``out`` (N, 2) float64 the result, ``status`` (N,) uint8 1 = tracked."""
    n_lev = len(next_levels)
    half = 0.5 * (win - 1)
    n = guess.shape[0]
    rows = np.empty((win + 1, win), np.float64)
    for k in range(n):
        st = 1
        top = n_lev - 1
        s = 1.0 / (1 << top)
        px = guess[k, 0] * s
        py = guess[k, 1] * s
        for lev in range(top, -1, -1):
            if lev != top:
                px *= 2.0
                py *= 2.0
            if not ok[lev, k]:
                if lev == 0:
                    st = 0
                continue
            img = next_levels[lev]
            h, w = img.shape
            pdx = 0.0
            pdy = 0.0
            for j in range(max_iter):
                x0 = px - half
                y0 = py - half
                if x0 < -win or x0 >= w or y0 < -win or y0 >= h:
                    if lev == 0:
                        st = 0
                    break
                b1, b2 = _mismatch(img, x0, y0, win, tmpl[lev, k], gx[lev, k], gy[lev, k], rows)
                dx = -(ginv[lev, k, 0] * b1 + ginv[lev, k, 1] * b2)
                dy = -(ginv[lev, k, 1] * b1 + ginv[lev, k, 2] * b2)
                px += dx
                py += dy
                if dx * dx + dy * dy <= eps2:
                    break
                if j > 0 and abs(dx + pdx) < 0.01 and abs(dy + pdy) < 0.01:
                    px -= 0.5 * dx
                    py -= 0.5 * dy
                    break
                pdx = dx
                pdy = dy
        out[k, 0] = px
        out[k, 1] = py
        status[k] = st


def _frame_range(frame):  # pragma: no cover - compiled
    """(max, min) of a uint8 array of any layout (the tracker's every-8th-pixel view)."""
    hi = 0
    lo = 255
    for i in range(frame.shape[0]):
        for j in range(frame.shape[1]):
            for c in range(frame.shape[2]):
                v = frame[i, j, c]
                if v > hi:
                    hi = v
                if v < lo:
                    lo = v
    return hi, lo


def _sort_small(a, n):  # pragma: no cover - compiled
    """``a[:n]`` sorted in place, ascending, NaN last (np.sort's order), by insertion: the grid
    neighbours of a marker are a handful."""
    for i in range(1, n):
        v = a[i]
        j = i - 1
        # a[j] goes right of v when larger, or when it is NaN and v is not
        while j >= 0 and (a[j] > v or (a[j] != a[j] and v == v)):
            a[j + 1] = a[j]
            j -= 1
        a[j + 1] = v


def _track_checks(bmap, pos, status, ref, prev, edge, dark_floor, nbr_idx, nbr_mask, jump2_max, disp, ok):  # pragma: no cover
    """The tracker's per-point checks in one pass (``MarkerTracker._checks_numpy`` is the
    reference, operation for operation): a point fails when LK failed, it is within ``edge``
    of the border (or not finite), or it lands on a pixel of ``bmap`` lighter than
    ``dark_floor``; a failed point is put at ``ref + prev``; then a point whose displacement
    is more than sqrt(``jump2_max``) from the median of its valid grid neighbours' (two or
    more) fails. Writes ``disp`` (N, 2) and ``ok`` (N,)."""
    h, w = bmap.shape
    n = pos.shape[0]
    for i in range(n):
        x = pos[i, 0]
        y = pos[i, 1]
        good = status[i] == 1 and x >= edge and x <= w - 1 - edge and y >= edge and y <= h - 1 - edge
        if not good:
            x = ref[i, 0] + prev[i, 0]
            y = ref[i, 1] + prev[i, 1]
        xi = min(max(int(np.rint(x)), 0), w - 1)
        yi = min(max(int(np.rint(y)), 0), h - 1)
        ok[i] = good and bmap[yi, xi] >= dark_floor[i]
        disp[i, 0] = x - ref[i, 0]
        disp[i, 1] = y - ref[i, 1]
    width = nbr_idx.shape[1]
    bx = np.empty(width)
    by = np.empty(width)
    jump = np.zeros(n, np.bool_)
    for i in range(n):
        c = 0
        for j in range(width):
            if nbr_mask[i, j] and ok[nbr_idx[i, j]]:
                bx[c] = disp[nbr_idx[i, j], 0]
                by[c] = disp[nbr_idx[i, j], 1]
                c += 1
        if c >= 2:
            # the medians of np.sort's order, sorted in place (no new arrays per point)
            _sort_small(bx, c)
            _sort_small(by, c)
            lo = (c - 1) // 2
            hi = c // 2
            ex = disp[i, 0] - 0.5 * (bx[lo] + bx[hi])
            ey = disp[i, 1] - 0.5 * (by[lo] + by[hi])
            jump[i] = ex * ex + ey * ey > jump2_max
    for i in range(n):
        if jump[i]:
            ok[i] = False


def _darkness_map(gray, closed, table, out):  # pragma: no cover - compiled
    """``out[i, j] = table[closed[i, j], gray[i, j]]``: the blob map's arithmetic after the
    closing as one lookup per pixel (``MarkerTracker.blob_map`` builds ``table`` by running
    OpenCV's passes on every (closed, gray) pair, so the result is theirs bit for bit)."""
    h, w = gray.shape
    for i in range(h):
        for j in range(w):
            out[i, j] = table[closed[i, j], gray[i, j]]


if AVAILABLE:
    _reflect = _jit(_reflect)
    _sample_window = _jit(_sample_window)
    _mismatch = _jit(_mismatch)
    _templates = _jit(_templates)
    _track = _jit(_track)
    frame_range = _jit(_frame_range)
    _sort_small = _jit(_sort_small)
    darkness_map = _jit(_darkness_map)
    track_checks = _jit(_track_checks)
else:  # pragma: no cover
    frame_range = track_checks = darkness_map = None


def _pyramid(img: np.ndarray, levels: int) -> list[np.ndarray]:
    out = [img]
    for _ in range(levels):
        out.append(cv2.pyrDown(out[-1]))
    return out


class ReferenceLK:
    """Pyramidal LK of fixed points of a fixed reference image into each new image.

    Parameters
    ----------
    reference : ndarray, (H, W) uint8
        The image the points are in (the tracker's blob map of the no-contact frame).
    points_px : ndarray, (N, 2)
        The points (x, y) in ``reference``, px.
    win_size_px : int
        Window side, px (odd).
    pyramid_levels : int
        Levels above the full image (OpenCV's ``maxLevel``), 0 to 4.
    max_iter, eps_px : int, float
        Gauss-Newton stops after ``max_iter`` steps per level or at a step of at most
        ``eps_px`` (OpenCV's ``TERM_CRITERIA_COUNT | EPS`` with 20, 0.01).
    min_eig : float
        Smallest eigenvalue of a trackable window, OpenCV's ``minEigThreshold`` (1e-4).

    Raises
    ------
    RuntimeError
        numba is not available (use OpenCV's ``calcOpticalFlowPyrLK``).
    """

    def __init__(self, reference: np.ndarray, points_px: np.ndarray, win_size_px: int, pyramid_levels: int,
                 max_iter: int = 20, eps_px: float = 0.01, min_eig: float = 1e-4) -> None:
        if not AVAILABLE:  # pragma: no cover
            raise RuntimeError("ReferenceLK needs numba")
        if reference.ndim != 2 or reference.dtype != np.uint8:
            raise ValueError(f"reference must be an (H, W) uint8 image, got {reference.shape} {reference.dtype}")
        pts = np.ascontiguousarray(points_px, dtype=np.float64).reshape(-1, 2)
        self.shape = reference.shape
        self.win = int(win_size_px)
        self.levels = int(pyramid_levels)
        self.max_iter = int(max_iter)
        self.eps2 = float(eps_px) ** 2
        pyr = _pyramid(reference, self.levels)
        # Scharr / 32: the image gradient per px (OpenCV's LK works in Scharr units)
        ix = tuple(cv2.Scharr(p, cv2.CV_32F, 1, 0, scale=1.0 / 32.0) for p in pyr)
        iy = tuple(cv2.Scharr(p, cv2.CV_32F, 0, 1, scale=1.0 / 32.0) for p in pyr)
        n_lev, n, w = len(pyr), len(pts), self.win
        self._tmpl = np.zeros((n_lev, n, w, w))
        self._gx = np.zeros((n_lev, n, w, w))
        self._gy = np.zeros((n_lev, n, w, w))
        self._ginv = np.zeros((n_lev, n, 3))
        self._ok = np.zeros((n_lev, n), dtype=np.bool_)
        _templates(ix, iy, tuple(pyr), pts, w, float(min_eig), self._tmpl, self._gx, self._gy, self._ginv, self._ok)

    def track(self, image: np.ndarray, guess_px: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Track the points into ``image`` from ``guess_px``.

        Parameters
        ----------
        image : ndarray, (H, W) uint8, the reference's size
        guess_px : ndarray, (N, 2)
            Start positions (x, y), px.

        Returns
        -------
        positions : ndarray, (N, 2) float64, px
        status : ndarray, (N,) uint8
            1 tracked, 0 failed (untrackable window, or it left the image).
        """
        if image.shape != self.shape:
            raise ValueError(f"image shape {image.shape} does not match the reference {self.shape}")
        guess = np.ascontiguousarray(guess_px, dtype=np.float64).reshape(-1, 2)
        out = np.empty_like(guess)
        status = np.empty(len(guess), np.uint8)
        _track(tuple(_pyramid(image, self.levels)), guess, self._tmpl, self._gx, self._gy, self._ginv, self._ok,
               self.win, self.max_iter, self.eps2, out, status)
        return out, status
