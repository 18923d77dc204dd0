"""The tracker's blob map in one compiled call (numba), bit for bit with OpenCV's passes.

:meth:`MarkerTracker.blob_map <aerotact.perception.markers.track.MarkerTracker.blob_map>` is
three OpenCV calls and a look-up: the frame's luminance (``cv2.cvtColor``), its closing by a
``k x k`` square (``cv2.morphologyEx``), and the darkness of every pixel against that closing
(a 256 x 256 table of OpenCV's arithmetic). Here they are one pass each over a frame, in one
call:

- **luminance**: OpenCV's fixed point for 8-bit RGB/BGR to gray,
  ``(9798 R + 19235 G + 3735 B + 2^14) >> 15``;
- **closing**: a dilation then an erosion by the square, each a maximum (minimum) over a
  ``k``-wide window along the rows and then along the columns (the square is their product).
  A window's extreme is taken by doubling, ``m_2s[j] = max(m_s[j], m_s[j + s])``, in passes
  the compiler vectorises; pixels beyond the frame read as 0 for the maximum and 255 for the
  minimum, which is OpenCV's default border for both. Maxima and minima are exact in any
  order, so the closing is OpenCV's bit for bit;
- **darkness**: ``255 (B - I) / max(B, 1)``, rounded and saturated, less 38, times 255 / 217,
  rounded and saturated, in float32: the table of every (B, I) pair.

The luminance's coefficients and the darkness formula are OpenCV's as this build computes
them, so both are checked against OpenCV once a process (:func:`available`: every darkness
pair, and a probe of 64,000 colours; the tests check every colour). Where a check fails, or
numba does not load, the tracker keeps OpenCV's passes.
"""

from __future__ import annotations

import numpy as np

from aerotact.jit import AVAILABLE as _NUMBA
from aerotact.jit import njit as _jit

__all__ = ["BlobMapper", "available"]


def _gray(frame, bgr, out):  # pragma: no cover - compiled
    """out (H, W) uint8 = OpenCV's 8-bit luminance of ``frame`` (H, W, 3) uint8, C-contiguous."""
    h, w = out.shape
    ci = 2 if bgr else 0
    ck = 0 if bgr else 2
    f = frame.reshape(-1)
    o = out.reshape(-1)
    for p in range(h * w):
        v = np.int32(f[3 * p + ci]) * 9798 + np.int32(f[3 * p + 1]) * 19235 + np.int32(f[3 * p + ck]) * 3735
        o[p] = np.uint8((v + 16384) >> 15)


def _extreme(ra, rb, out, n, use_max):  # pragma: no cover - compiled
    """out[j] = max (min) of ra[j] and rb[j], j < n: a select on whole rows, which the compiler
    vectorises (the rows are separate views, not one row at an offset index)."""
    if use_max:
        for j in range(n):
            x, y = ra[j], rb[j]
            out[j] = x if x > y else y
    else:
        for j in range(n):
            x, y = ra[j], rb[j]
            out[j] = x if x < y else y


def _along_rows(src, k, use_max, ident, dst, r0, a_buf, b_buf):  # pragma: no cover - compiled
    """dst[r0 + i, j] = max (min) of src[i, j - k // 2 .. j + k // 2], pixels beyond the row
    read as ``ident``; ``a_buf``, ``b_buf``: (H, W + k - 1) uint8 work arrays."""
    h, w = src.shape
    r = k // 2
    for i in range(h):
        ra = a_buf[i]
        for j in range(r):
            ra[j] = ident
            ra[r + w + j] = ident
        rs = src[i]
        for j in range(w):
            ra[r + j] = rs[j]
    s = 1
    n = w + 2 * r
    a, b = a_buf, b_buf
    while 2 * s <= k:  # a[i, j] = extreme of the s samples from j on
        n -= s
        for i in range(h):
            ra = a[i]
            _extreme_c(ra, ra[s:], b[i], n, use_max)
        a, b = b, a
        s *= 2
    off = k - s  # the k samples from j on: the s from j and the s from j + k - s
    for i in range(h):
        ra = a[i]
        _extreme_c(ra, ra[off:], dst[r0 + i], w, use_max)


def _along_cols(pad, k, use_max, dst, a_buf, b_buf):  # pragma: no cover - compiled
    """dst[i, j] = max (min) of pad[i .. i + k - 1, j]; ``pad`` (H + k - 1, W) holds the rows
    with k // 2 rows of the identity above and below; ``a_buf``, ``b_buf`` of its shape."""
    n, w = pad.shape
    a = pad  # (read only: the passes write a_buf, then b_buf and a_buf in turn)
    b = a_buf
    s = 1
    while 2 * s <= k:
        n -= s
        for i in range(n):
            _extreme_c(a[i], a[i + s], b[i], w, use_max)
        a, b = b, (b_buf if s == 1 else a)
        s *= 2
    off = k - s
    for i in range(dst.shape[0]):
        _extreme_c(a[i], a[i + off], dst[i], w, use_max)


def _darkness(c, g):  # pragma: no cover - compiled
    """The blob map's value of a pixel ``g`` under its closing ``c`` (uint8 each)."""
    f32 = np.float32
    num = f32(c - g) if c > g else f32(0.0)
    den = f32(c) if c > 0 else f32(1.0)
    d = np.rint(f32(255.0) * num / den)
    d = d if d < f32(255.0) else f32(255.0)
    e = d - f32(38.0)
    e = e if e > f32(0.0) else f32(0.0)
    v = np.rint(e * f32(255.0 / 217.0))
    return np.uint8(v if v < f32(255.0) else f32(255.0))


def _square(src, k, use_max, ident, dst, pad, a_buf, b_buf, ra_buf, rb_buf):  # pragma: no cover - compiled
    """dst = max (min) of src over the k x k square around each pixel, pixels beyond the frame
    read as ``ident``: along the rows into ``pad``'s middle rows, then along its columns (``dst``
    may be ``src``)."""
    h, w = src.shape
    r = k // 2
    for i in range(r):
        for j in range(w):
            pad[i, j] = ident
            pad[r + h + i, j] = ident
    _along_rows_c(src, k, use_max, ident, pad, r, ra_buf, rb_buf)
    _along_cols_c(pad, k, use_max, dst, a_buf, b_buf)


def _blob_map(frame, bgr, k, out, closed, pad, a_buf, b_buf, ra_buf, rb_buf):  # pragma: no cover - compiled
    """out = the blob map of ``frame`` (see the module docstring); ``closed`` receives the
    closing. Work arrays: ``pad``, ``a_buf``, ``b_buf`` (H + k - 1, W), ``ra_buf``, ``rb_buf``
    (H, W + k - 1), uint8."""
    h, w = out.shape
    _gray_c(frame, bgr, out)
    _square_c(out, k, True, np.uint8(0), closed, pad, a_buf, b_buf, ra_buf, rb_buf)  # dilation
    _square_c(closed, k, False, np.uint8(255), closed, pad, a_buf, b_buf, ra_buf, rb_buf)  # erosion
    o = out.reshape(-1)
    c = closed.reshape(-1)
    for p in range(h * w):
        o[p] = _darkness_c(c[p], o[p])


def _darkness_table(out):  # pragma: no cover - compiled
    """out[c, g] = _darkness(c, g) for every pair (the check against OpenCV's table)."""
    for c in range(256):
        for g in range(256):
            out[c, g] = _darkness_c(np.uint8(c), np.uint8(g))


if _NUMBA:
    # inlined where it is called: as a call, its loop no longer vectorises (3-5x slower)
    _extreme_c = _jit(_extreme, inline=True)
    _gray_c = _jit(_gray)
    _along_rows_c = _jit(_along_rows)
    _along_cols_c = _jit(_along_cols)
    _square_c = _jit(_square)
    _darkness_c = _jit(_darkness)
    _blob_map_c = _jit(_blob_map)
    _darkness_table_c = _jit(_darkness_table)

_checked: bool | None = None


def _probe_colours() -> np.ndarray:
    """64,000 colours, (40, 40, 40, 3) uint8: every channel at 40 levels, the ends among them."""
    levels = np.unique(np.r_[np.linspace(0, 255, 34).round(), 1, 2, 127, 128, 253, 254]).astype(np.uint8)
    r, g, b = np.meshgrid(levels, levels, levels, indexing="ij")
    return np.ascontiguousarray(np.stack([r, g, b], axis=-1).reshape(len(levels), -1, 3))


def available() -> bool:
    """The compiled blob map loads and computes OpenCV's luminance and darkness here (checked
    once a process: every darkness pair, both channel orders on :func:`_probe_colours`)."""
    global _checked
    if _checked is None:
        _checked = _NUMBA and _agrees_with_opencv()
    return _checked


def _agrees_with_opencv() -> bool:
    import cv2

    from aerotact.perception.markers.track import _DARKNESS_TABLE

    table = np.empty((256, 256), np.uint8)
    _darkness_table_c(table)
    if not np.array_equal(table, _DARKNESS_TABLE):
        return False
    probe = _probe_colours()
    gray = np.empty(probe.shape[:2], np.uint8)
    for bgr, code in ((False, cv2.COLOR_RGB2GRAY), (True, cv2.COLOR_BGR2GRAY)):
        _gray_c(probe, bgr, gray)
        if not np.array_equal(gray, cv2.cvtColor(probe, code)):
            return False
    return True


class BlobMapper:
    """The blob map of frames of one shape with a ``k x k`` closing, in one compiled call,
    with its work arrays kept (about 8 frames of uint8).

    Parameters
    ----------
    shape : (H, W)
        Frame size [px].
    k : int
        Side of the closing's square [px], odd, >= 1.
    bgr : bool
        The frames' channel order is BGR (else RGB).
    """

    def __init__(self, shape: tuple[int, int], k: int, bgr: bool) -> None:
        h, w = (int(s) for s in shape)
        if h < 1 or w < 1 or k < 1 or k % 2 == 0:
            raise ValueError(f"BlobMapper needs a frame of at least 1 x 1 px and an odd k >= 1, got {shape}, k={k}")
        self.shape, self.k, self.bgr = (h, w), int(k), bool(bgr)
        self._pad = [np.empty((h + k - 1, w), np.uint8) for _ in range(3)]
        self._rows = [np.empty((h, w + k - 1), np.uint8) for _ in range(2)]
        self._closed = np.empty((h, w), np.uint8)

    def accepts(self, frame: np.ndarray) -> bool:
        """``frame`` is what the compiled call reads: (H, W, 3) uint8 of this shape, C-contiguous."""
        return (isinstance(frame, np.ndarray) and frame.shape == self.shape + (3,) and frame.dtype == np.uint8
                and frame.flags.c_contiguous)

    def __call__(self, frame: np.ndarray) -> np.ndarray:
        """The blob map of ``frame`` ((H, W, 3) uint8, C-contiguous), a new (H, W) uint8 array."""
        if not self.accepts(frame):
            got = (frame.shape, frame.dtype, "C-contiguous" if frame.flags.c_contiguous else "strided") \
                if isinstance(frame, np.ndarray) else type(frame).__name__
            raise ValueError(f"BlobMapper takes C-contiguous {self.shape + (3,)} uint8 frames, got {got}")
        out = np.empty(self.shape, np.uint8)
        _blob_map_c(frame, self.bgr, self.k, out, self._closed, *self._pad, *self._rows)
        return out
