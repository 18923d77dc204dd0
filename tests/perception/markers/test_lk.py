"""The compiled reference LK and the tracker's compiled checks (aerotact.perception.markers.lk)
against OpenCV's LK and the tracker's NumPy checks."""

from __future__ import annotations

import math

import numpy as np
import pytest

from aerotact.perception.markers import MarkerSource, MarkerTracker
from aerotact.perception.markers import lk as lkmod
from tests.perception.markers.conftest import SIGMA, nearest
from tests.perception.markers.synthetic import press_field, render

pytestmark = pytest.mark.skipif(not lkmod.AVAILABLE, reason="numba does not load")


def _press_sequence(pos, n=10):
    for s in np.linspace(0.0, 1.0, n):
        disp = press_field(pos, translation_px=(9.0 * s, -6.0 * s), spread=0.04 * s)
        yield render(pos + disp, sigma_px=SIGMA, noise_dn=2.0, seed=int(100 * s)), disp


def test_compiled_and_opencv_lk_track_the_same_positions(truth, reference):
    pos, _ = truth
    fast, ocv = MarkerTracker(reference, lk="compiled"), MarkerTracker(reference, lk="opencv")
    _, j = nearest(fast.reference_px, pos)
    for k, (img, disp) in enumerate(_press_sequence(pos)):
        a, b = fast.update(img), ocv.update(img)
        assert np.all(a.source == MarkerSource.TRACKED) and np.all(b.source == MarkerSource.TRACKED), k
        # OpenCV's fixed point against float64: a rounding apart, both near the truth
        assert np.abs(a.displacement_px - b.displacement_px).max() < 0.01, k
        assert np.median(np.linalg.norm(a.displacement_px - disp[j], axis=1)) < 0.1, k


def test_compiled_lk_follows_a_known_shift_and_fails_outside_the_image(reference):
    tr = MarkerTracker(reference)
    lk = tr._ref_lk
    shifted = np.roll(reference, (3, -4), axis=(0, 1))  # every marker moves by (-4, +3) px
    got, st = lk.track(tr.blob_map(shifted), tr.reference_px + [-3.0, 2.0])  # a guess 1 px off
    assert st.all()
    np.testing.assert_allclose(np.median(got - tr.reference_px, axis=0), [-4.0, 3.0], atol=0.02)
    far = tr.reference_px.copy()
    far[0] = [-500.0, 10.0]  # starts outside the image: reported failed, the others unaffected
    got2, st2 = lk.track(tr.blob_map(shifted), far)
    assert st2[0] == 0 and st2[1:].all()
    np.testing.assert_array_equal(got2[1:], lk.track(tr.blob_map(shifted), tr.reference_px)[0][1:])


def test_compiled_checks_equal_the_numpy_checks(truth, reference):
    """Every branch (LK failure, border, non-finite, light pixel, neighbour jump) bit for bit."""
    pos, _ = truth
    tr = MarkerTracker(reference)
    rng = np.random.default_rng(4)
    rejected = 0
    for img, _disp in _press_sequence(pos, n=4):
        bmap = tr.blob_map(img)
        p0, st0 = tr._ref_lk.track(bmap, tr.reference_px)
        for trial in range(40):
            p = p0 + rng.normal(0.0, [0.0, 0.5, 3.0, 12.0][trial % 4], p0.shape)
            st = st0.copy()
            st[rng.integers(0, len(st), 2)] = 0
            if trial % 5 == 0:
                p[rng.integers(0, len(p))] = np.nan
            if trial % 7 == 0:
                p[rng.integers(0, len(p))] = [1.0, 400.0]
            tr._prev_disp = rng.normal(0.0, 1.0, p0.shape)
            d1, ok1 = tr._checks(bmap, p, st)
            d2, ok2 = tr._checks_numpy(bmap, p, st)
            np.testing.assert_array_equal(ok1, ok2)
            np.testing.assert_array_equal(d1, d2)
            rejected += int((~ok1).sum())
    assert rejected > 200  # the rejecting branches ran


def _mismatch_reference(img, x0, y0, win, tmpl, gx, gy):
    """The Gauss-Newton step's sums as documented, in Python floats: rows interpolated first,
    then columns (reads reflected about the edge); per gradient four partial sums, the columns
    u = 0, 1, 2, 3 mod 4 of each row's first multiple of 4 and the rest on the first."""
    h, w = img.shape
    ix, iy = math.floor(x0), math.floor(y0)
    a, b = x0 - ix, y0 - iy

    def at(i, n):
        i = -i if i < 0 else i
        return 2 * n - 2 - i if i >= n else i

    rows = [[(1.0 - a) * float(img[at(iy + v, h), at(ix + u, w)]) + a * float(img[at(iy + v, h), at(ix + u + 1, w)])
             for u in range(win)] for v in range(win + 1)]
    w4 = win - win % 4
    sx, sy = [0.0] * 4, [0.0] * 4
    for v in range(win):
        for u in range(win):
            d = (1.0 - b) * rows[v][u] + b * rows[v + 1][u] - float(tmpl[v, u])
            lane = u % 4 if u < w4 else 0
            sx[lane] += d * float(gx[v, u])
            sy[lane] += d * float(gy[v, u])
    return (sx[0] + sx[1]) + (sx[2] + sx[3]), (sy[0] + sy[1]) + (sy[2] + sy[3])


def test_compiled_mismatch_sums_in_the_documented_order():
    """Bit for bit, inside the image and across its reflected border (no fused multiply-add, no
    reordered sums: the same positions on every machine)."""
    rng = np.random.default_rng(11)
    img = rng.integers(0, 256, (60, 80), dtype=np.uint8)
    inside = 0
    for trial in range(80):
        win = int(rng.choice([5, 7, 21]))
        tmpl, gx, gy = (rng.normal(0.0, s, (win, win)) for s in (50.0, 5.0, 5.0))
        x0, y0 = rng.uniform(-win, 80.0), rng.uniform(-win, 60.0)
        got = lkmod._mismatch(img, x0, y0, win, tmpl, gx, gy, np.empty((win + 1, win)))
        assert got == _mismatch_reference(img, x0, y0, win, tmpl, gx, gy), (trial, x0, y0, win)
        inside += 0 <= x0 < 79 - win and 0 <= y0 < 59 - win
    assert 10 < inside < 70  # both branches ran


def test_small_sort_is_nps_order_nan_last():
    rng = np.random.default_rng(7)
    for trial in range(400):
        n = int(rng.integers(0, 10))
        a = rng.normal(0.0, 1.0, 10)
        a[: n // 2] = np.round(a[: n // 2])  # ties, and -0.0 beside 0.0
        if trial % 3 == 0:
            a[rng.integers(0, 10, 2)] = np.nan
        if trial % 5 == 0:
            a[rng.integers(0, 10)] = -0.0
        b = a.copy()
        lkmod._sort_small(b, n)
        np.testing.assert_array_equal(b[:n], np.sort(a[:n]))
        np.testing.assert_array_equal(b[n:], a[n:])  # the rest untouched


def test_unknown_lk_is_refused_by_name(reference):
    with pytest.raises(ValueError, match="lk='cuda'.*allowed"):
        MarkerTracker(reference, lk="cuda")


def test_blob_map_lookup_equals_opencvs_passes(reference, truth):
    import cv2

    from aerotact.perception.markers.image import to_gray
    from aerotact.perception.markers.track import _DARKNESS_TABLE, _darkness

    tr = MarkerTracker(reference)
    pos, _ = truth
    img = render(pos + press_field(pos, translation_px=(3.0, 2.0), spread=0.03), sigma_px=SIGMA, noise_dn=3.0, seed=2)
    gray = to_gray(img)
    closed = cv2.morphologyEx(gray, cv2.MORPH_CLOSE, tr._blackhat_k)
    np.testing.assert_array_equal(tr.blob_map(img), _darkness(gray, closed))
    # the table is OpenCV's passes on every pair, the impossible ones (closing below the image) too
    g, c = np.meshgrid(np.arange(256, dtype=np.uint8), np.arange(256, dtype=np.uint8))
    out = np.empty_like(g)
    lkmod.darkness_map(g, c, _DARKNESS_TABLE, out)
    np.testing.assert_array_equal(out, _darkness(g, c))
