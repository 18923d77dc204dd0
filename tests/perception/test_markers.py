"""Tests of GelSight marker detection and tracking (aerotact.perception.markers).

Synthetic frames with known sub-pixel marker positions (``synthetic.py``); frames of the
project's GelSight simulator when it imports and runs (skipped otherwise). Seeded.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial import cKDTree

from aerotact.perception.markers import (
    MarkerField,
    MarkerGrid,
    MarkerSource,
    MarkerTracker,
    detect_markers,
)
from tests.perception.synthetic import SHAPE, grid_positions, press_field, render

SPACING = 29.0  # px: 1.7 mm markers, ~80 in a 320 x 240 view, as on the real sensor
SIGMA = 3.2


def _whole(positions: np.ndarray, margin: float) -> np.ndarray:
    h, w = SHAPE
    x, y = positions[:, 0], positions[:, 1]
    return (x > margin) & (x < w - 1 - margin) & (y > margin) & (y < h - 1 - margin)


@pytest.fixture(scope="module")
def truth():
    return grid_positions(spacing_px=SPACING, angle_deg=1.5)


@pytest.fixture(scope="module")
def reference(truth):
    return render(truth[0], sigma_px=SIGMA)


@pytest.fixture(scope="module")
def tracker(reference):
    return MarkerTracker(reference)


def _match(found: np.ndarray, true: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    d, j = cKDTree(true).query(found)
    return d, j


# ------------------------------------------------------------------------------ detection


@pytest.mark.parametrize(
    "spacing, sigma, profile",
    [(SPACING, SIGMA, "gaussian"), (SPACING, 3.0, "disc"), (10.0, 1.4, "gaussian")],
)
def test_detection_finds_every_marker_subpixel(spacing, sigma, profile):
    pos, _ = grid_positions(spacing_px=spacing, angle_deg=1.5)
    grid = detect_markers(render(pos, sigma_px=sigma, profile=profile))
    assert isinstance(grid, MarkerGrid)
    whole = ~grid.cut_by_border
    d, j = _match(grid.positions_px, pos)
    assert np.all(d < 0.25 * spacing)  # every detection is a true marker
    assert len(set(j.tolist())) == grid.n_markers  # no duplicates
    # every marker well inside the view is found, and as a whole marker
    inside = np.flatnonzero(_whole(pos, 2.5 * sigma + 2))
    found_whole = set(j[whole].tolist())
    assert set(inside.tolist()) <= found_whole
    assert np.median(d[whole]) < 0.2
    assert grid.spacing_px == pytest.approx(spacing, rel=0.01)
    assert np.degrees(grid.angle_rad) == pytest.approx(1.5, abs=0.2)


def test_detection_with_noise_and_blur(truth):
    pos, _ = truth
    grid = detect_markers(render(pos, sigma_px=SIGMA, noise_dn=3.0, blur_px=0.7, seed=4))
    d, _ = _match(grid.positions_px[~grid.cut_by_border], pos)
    assert np.median(d) < 0.2
    inner = _whole(grid.positions_px[~grid.cut_by_border], 2.5 * SIGMA + 2)  # no tail cut off
    assert d[inner].max() < 0.3


def test_grid_indices_match_truth_up_to_offset(truth, reference):
    pos, idx = truth
    grid = detect_markers(reference)
    _, j = _match(grid.positions_px, pos)
    offset = idx[j] - grid.grid_index
    assert np.all(offset == offset[0])
    # row-major order
    key = grid.grid_index[:, 0] * 1000 + grid.grid_index[:, 1]
    assert np.all(np.diff(key) > 0)


def test_missing_markers_are_tolerated(truth):
    pos, idx = truth
    centre = np.array([0.5 * (SHAPE[1] - 1), 0.5 * (SHAPE[0] - 1)])
    order = np.argsort(np.linalg.norm(pos - centre, axis=1))
    drop = order[[0, 5, 17]]  # three central markers missing (e.g. a printing defect)
    keep = np.setdiff1d(np.arange(len(pos)), drop)
    grid = detect_markers(render(pos[keep], sigma_px=SIGMA))
    d, j = _match(grid.positions_px, pos)
    assert not set(drop.tolist()) & set(j.tolist())
    offset = idx[j] - grid.grid_index
    assert np.all(offset == offset[0])
    assert len(grid.selected) == 39


def test_selection_is_the_39_central_markers_in_row_major_order(truth, reference):
    pos, _ = truth
    grid = detect_markers(reference)
    sel = grid.selected
    assert sel.shape == (39,)
    assert np.all(np.diff(sel) > 0)
    assert not np.any(grid.cut_by_border[sel])
    h, w = SHAPE
    centre = np.array([0.5 * (w - 1), 0.5 * (h - 1)])
    dist = np.linalg.norm(grid.positions_px - centre, axis=1)
    eligible = _whole(grid.positions_px, 0.5 * grid.spacing_px) & ~grid.cut_by_border
    others = np.setdiff1d(np.flatnonzero(eligible), sel)
    # the selection is the nearest set (up to the 0.05-spacing tie tolerance)
    assert dist[sel].max() <= dist[others].min() + 0.06 * grid.spacing_px


def test_selection_is_stable_across_noisy_references(truth):
    pos, _ = truth
    picks = []
    for seed in range(4):
        g = detect_markers(render(pos, sigma_px=SIGMA, noise_dn=3.0, blur_px=0.7, seed=seed))
        _, j = _match(g.selected_positions_px, pos)
        picks.append(j)
    for j in picks[1:]:
        np.testing.assert_array_equal(j, picks[0])


def test_n_markers_is_configurable(reference):
    g = detect_markers(reference, n_markers=12)
    assert g.selected.shape == (12,)
    assert MarkerTracker(reference, n_markers=12, grid=g).update(reference).feature().shape == (24,)


def test_bgr_flag_gives_the_same_detection(reference):
    rgb = detect_markers(reference)
    bgr = detect_markers(np.ascontiguousarray(reference[:, :, ::-1]), color_order="bgr")
    np.testing.assert_allclose(bgr.positions_px, rgb.positions_px, atol=1e-9)
    np.testing.assert_array_equal(bgr.selected, rgb.selected)


def test_grid_arrays_are_read_only(reference):
    g = detect_markers(reference)
    with pytest.raises(ValueError):
        g.positions_px[0, 0] = 1.0


# ------------------------------------------------------------------------------- tracking


def _sequence(pos, final_translation, final_spread, n, **kw):
    for s in np.linspace(0.0, 1.0, n):
        t = tuple(s * np.asarray(final_translation))
        disp = press_field(pos, translation_px=t, spread=s * final_spread)
        yield render(pos + disp, sigma_px=SIGMA, **kw), disp


def test_tracking_translation_and_spread_up_to_one_spacing(truth, reference):
    pos, _ = truth
    tr = MarkerTracker(reference)
    _, j = _match(tr.reference_px, pos)
    worst_disp = 0.0
    for k, (img, disp) in enumerate(_sequence(pos, (22.0, -14.0), 0.06, 14, noise_dn=2.0, seed=7)):
        f = tr.update(img)
        err = np.linalg.norm(f.displacement_px - disp[j], axis=1)
        assert f.frame_valid
        assert np.all(f.source == MarkerSource.TRACKED), k
        assert np.median(err) <= 0.2, (k, np.median(err))
        assert err.max() < 0.6
        worst_disp = max(worst_disp, np.linalg.norm(disp[j], axis=1).max())
    assert worst_disp > 0.95 * SPACING  # the test did reach about one spacing


def test_tracking_cold_jump_of_a_third_spacing(truth, reference):
    pos, _ = truth
    tr = MarkerTracker(reference)
    _, j = _match(tr.reference_px, pos)
    disp = press_field(pos, translation_px=(7.0, 6.0), spread=0.0)
    f = tr.update(render(pos + disp, sigma_px=SIGMA))
    assert np.median(np.linalg.norm(f.displacement_px - disp[j], axis=1)) < 0.1


def test_occluded_marker_is_interpolated_then_tracked_again(truth, reference):
    pos, _ = truth
    tr = MarkerTracker(reference)
    _, j = _match(tr.reference_px, pos)
    disp = press_field(pos, translation_px=(3.0, -2.0), spread=0.02)
    tr.update(render(pos + disp, sigma_px=SIGMA))
    hidden = 20  # an interior marker of the selection
    keep = np.setdiff1d(np.arange(len(pos)), [j[hidden]])
    f = tr.update(render((pos + disp)[keep], sigma_px=SIGMA))
    assert f.frame_valid
    assert f.source[hidden] == MarkerSource.INTERPOLATED
    assert f.valid[hidden]
    assert np.linalg.norm(f.displacement_px[hidden] - disp[j[hidden]]) < 1.0
    others = np.setdiff1d(np.arange(tr.n_markers), [hidden])
    assert np.all(f.source[others] == MarkerSource.TRACKED)
    g = tr.update(render(pos + disp, sigma_px=SIGMA))
    assert g.source[hidden] == MarkerSource.TRACKED
    assert np.linalg.norm(g.displacement_px[hidden] - disp[j[hidden]]) < 0.2


def test_feature_layout(tracker, truth):
    pos, _ = truth
    disp = press_field(pos, translation_px=(2.5, -1.5), spread=0.01)
    f = tracker.update(render(pos + disp, sigma_px=SIGMA))
    tracker.reset()
    x = f.feature()
    assert x.shape == (78,) and x.dtype == np.float32
    np.testing.assert_allclose(x[0::2], f.displacement_px[:, 0], atol=1e-5)
    np.testing.assert_allclose(x[1::2], f.displacement_px[:, 1], atol=1e-5)
    np.testing.assert_allclose(f.position_px - f.reference_px, f.displacement_px)
    assert f.reference_px.shape == (39, 2) and f.valid.shape == (39,) and f.source.dtype == np.int8


def test_tracking_is_deterministic(reference, truth):
    pos, _ = truth
    frames = [img for img, _ in _sequence(pos, (8.0, 3.0), 0.02, 4, noise_dn=2.0, seed=3)]
    out = []
    for _ in range(2):
        tr = MarkerTracker(reference)
        out.append(np.stack([tr.update(f).feature() for f in frames]))
    np.testing.assert_array_equal(out[0], out[1])


def test_reference_frame_gives_zero_motion(reference, tracker):
    f = tracker.update(reference)
    tracker.reset()
    assert np.abs(f.displacement_px).max() < 0.02
    assert f.frame_valid and f.valid.all()


# ---------------------------------------------------------------------- bad frames / inputs


@pytest.mark.parametrize(
    "make",
    [
        lambda r: np.zeros_like(r),  # black
        lambda r: np.full_like(r, 200),  # uniform (lens cap, saturation)
        lambda r: r.astype(np.float32) * np.nan,  # NaN, float
        lambda r: r.astype(np.uint16),  # wrong dtype
        lambda r: r[:, :, 0].copy(),  # no colour channels
        lambda r: np.dstack([r, r[:, :, :1]]),  # four channels
        lambda r: None,  # not an array
    ],
    ids=["black", "uniform", "nan", "uint16", "gray", "rgba", "none"],
)
def test_bad_frame_gives_an_invalid_field_and_the_stream_goes_on(reference, truth, make):
    pos, _ = truth
    tr = MarkerTracker(reference)
    disp = press_field(pos, translation_px=(4.0, 1.0))
    good = tr.update(render(pos + disp, sigma_px=SIGMA))
    bad = tr.update(make(reference))
    assert isinstance(bad, MarkerField)
    assert not bad.frame_valid
    assert not bad.valid.any()
    assert np.all(bad.source == MarkerSource.LOST)
    np.testing.assert_array_equal(bad.feature(), good.feature())  # last good estimate held
    again = tr.update(render(pos + disp, sigma_px=SIGMA))
    assert again.frame_valid and np.all(again.source == MarkerSource.TRACKED)


def test_frame_size_mismatch_raises_naming_both_shapes(tracker):
    with pytest.raises(ValueError, match=r"\(120, 160, 3\).*\(240, 320, 3\)"):
        tracker.update(np.zeros((120, 160, 3), np.uint8))


def test_reference_without_markers_raises():
    blank = render(np.zeros((0, 2)))
    with pytest.raises(ValueError, match=r"found 0 marker-like dark blobs.*n_markers=39"):
        detect_markers(blank)
    with pytest.raises(ValueError, match="found"):
        MarkerTracker(blank)


def test_too_few_markers_raises(truth):
    pos, _ = truth
    few = pos[np.argsort(np.linalg.norm(pos - np.array([160.0, 120.0]), axis=1))[:12]]
    with pytest.raises(ValueError, match="n_markers=39"):
        detect_markers(render(few, sigma_px=SIGMA))


@pytest.mark.parametrize(
    "frame, match",
    [
        (np.zeros((240, 320, 3), np.float32), "dtype"),
        (np.zeros((240, 320), np.uint8), "shape"),
        ([[0, 1]], "numpy array"),
    ],
)
def test_bad_reference_raises(frame, match):
    with pytest.raises(ValueError, match=match):
        detect_markers(frame)


def test_bad_parameters_raise(reference):
    with pytest.raises(ValueError, match="color_order"):
        detect_markers(reference, color_order="hsv")
    with pytest.raises(ValueError, match="n_markers"):
        detect_markers(reference, n_markers=0)
    with pytest.raises(ValueError, match="pyramid_levels"):
        MarkerTracker(reference, pyramid_levels=9)
    with pytest.raises(ValueError, match="win_size_px"):
        MarkerTracker(reference, win_size_px=20)


# ------------------------------------------------------------------- simulator frames


@pytest.fixture(scope="module")
def sim():
    try:
        from aerotact.sensors.gelsight.contact import GelContact
        from aerotact.sensors.gelsight.sensor import GelSightModel

        model = GelSightModel(seed=3)
        ref = model.reference_frame(np.random.default_rng(0))
        _, truth = model.frame(GelContact(normal_force_n=1.0), np.random.default_rng(1))
        assert ref.shape == (240, 320, 3) and truth.marker_px.shape[1] == 2
    except Exception as exc:  # the simulator is developed in parallel; use it when it works
        pytest.skip(f"GelSight simulator unavailable: {exc!r}")
    return model, ref, GelContact


def test_simulator_reference_detection(sim):
    model, ref, _ = sim
    grid = detect_markers(ref)
    true = model.markers.reference_px
    d, j = _match(grid.positions_px[~grid.cut_by_border], true)
    assert len(set(j.tolist())) == len(j)
    assert np.median(d) < 0.2


def test_simulator_press_and_shear_tracking(sim):
    model, ref, GelContact = sim
    tr = MarkerTracker(ref)
    _, j = _match(tr.reference_px, model.markers.reference_px)
    rng = np.random.default_rng(5)
    for fn in np.linspace(0.0, 12.0, 9):
        contact = GelContact(normal_force_n=float(fn), shear_force_n=(0.5 * fn, -0.3 * fn))
        img, truth = model.frame(contact, rng)
        f = tr.update(img)
        err = np.linalg.norm(f.position_px - truth.marker_px[j], axis=1)
        assert f.frame_valid
        assert np.median(err) <= 0.2, (fn, np.median(err))


def test_lost_markers_are_redetected_near_their_prediction(truth, reference):
    # a 5 px window without pyramid cannot follow a 10 px jump: every LK track fails and
    # each marker is found again as a blob near its previous position
    pos, _ = truth
    tr = MarkerTracker(reference, win_size_px=5, pyramid_levels=0)
    _, j = _match(tr.reference_px, pos)
    disp = press_field(pos, translation_px=(8.0, -6.0))
    f = tr.update(render(pos + disp, sigma_px=SIGMA))
    assert f.frame_valid
    assert np.count_nonzero(f.source == MarkerSource.REDETECTED) >= 30
    measured = f.source <= MarkerSource.REDETECTED
    err = np.linalg.norm(f.displacement_px - disp[j], axis=1)
    assert np.median(err[measured]) < 0.3
