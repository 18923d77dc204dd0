"""The one contact detector: hysteresis and dwell on a scalar signal (marker displacement or
the texture network's p_contact)."""

from types import SimpleNamespace

import numpy as np
import pytest

from aerotact.perception.contact import ContactDetector, MarkerContactConfig, TextureContactConfig, marker_signal_px


def _field(mean_px: float, valid: bool = True):
    # the signal reads only the displacements and the frame's validity
    d = np.zeros((39, 2))
    d[:, 0] = mean_px
    return SimpleNamespace(displacement_px=d, frame_valid=valid)


def _feed(det, values, dt=1 / 30):
    states = []
    for k, m in enumerate(values):
        det.update(marker_signal_px(_field(m)), k * dt)
        states.append(det.in_contact)
    return states


def test_marker_contact_needs_two_frames_and_leaves_with_hysteresis():
    det = ContactDetector(MarkerContactConfig())
    states = _feed(det, (0.04, 0.3, 0.3, 0.2, 0.13, 0.1, 0.1))
    assert states == [False, False, True, True, True, True, False]
    assert [e.kind for e in det.events] == ["contact_start", "contact_end"]
    assert det.events[0].t_s == pytest.approx(2 / 30) and det.events[0].lambda_ == 1


def test_a_dropped_frame_in_the_dwell_still_needs_two_frames():
    det = ContactDetector(MarkerContactConfig())
    det.update(0.3, 0.0)
    assert not det.in_contact
    det.update(0.3, 3 / 30)  # two frames lost between: the second frame completes the dwell
    assert det.in_contact


def test_a_light_touch_is_touching_but_no_contact_event():
    det = ContactDetector(MarkerContactConfig())
    det.update(marker_signal_px(_field(0.04)), 0.0)
    assert not det.touching
    for k in range(10):  # between leave (0.12 px) and enter (0.25 px): pressing lightly
        det.update(marker_signal_px(_field(0.2)), (k + 1) / 30)
    assert det.touching and not det.in_contact and det.events == []
    assert marker_signal_px(_field(0.2, valid=False)) is None
    det.update(None, 0.5)  # an invalid frame keeps what was seen
    assert det.touching
    with pytest.raises(ValueError, match="leave"):
        MarkerContactConfig(enter=0.1, leave=0.2)
    with pytest.raises(ValueError, match="NaN"):
        det.update(float("nan"), 0.6)


def test_texture_contact_hysteresis_and_dwell():
    d = ContactDetector(TextureContactConfig())
    dt = 1 / 30
    seq = [0.0, 0.9, 0.9, 0.5, 0.9, 0.9, 0.9, 0.9, 0.5, 0.4, 0.1, 0.2, 0.9, 0.1, 0.1, 0.1, 0.1]
    events = []
    for k, p in enumerate(seq):
        ev = d.update(p, k * dt)
        events.append(None if ev is None else (k, ev.kind, ev.lambda_))
    got = [e for e in events if e]
    # a dip to 0.5 resets the pending start; 4 frames >= 0.7 (0.1 s) start contact at k = 7;
    # 0.5 and 0.4 lie inside the hysteresis band and keep contact; the end needs 4 frames <= 0.3.
    assert got == [(7, "contact_start", 1), (16, "contact_end", 0)]
    assert d.lambda_ == 0


def test_zero_dwell_and_errors():
    d = ContactDetector(TextureContactConfig(enter=0.6, leave=0.4, dwell_s=0.0))
    assert d.update(0.61, 0.0).kind == "contact_start"
    assert d.update(0.5, 0.033) is None and d.in_contact
    assert d.update(0.39, 0.066).kind == "contact_end"
    with pytest.raises(ValueError, match="leave"):
        TextureContactConfig(enter=0.3, leave=0.7)
    with pytest.raises(ValueError, match="< 1"):
        TextureContactConfig(enter=1.2, leave=0.3)


def test_marker_signal_is_numpys_mean_of_norms_bit_for_bit():
    # the float64 fast path runs the ufunc reductions of np.mean(np.linalg.norm(d, axis=1)): the same
    # bits on any displacements; other arrays take those functions themselves
    rng = np.random.default_rng(3)
    for n in (1, 2, 7, 8, 9, 39, 63, 130):
        for scale in (1e-6, 0.3, 7.0, 1e3):
            d = scale * rng.standard_normal((n, 2))
            want = float(np.mean(np.linalg.norm(d, axis=1)))
            got = marker_signal_px(SimpleNamespace(displacement_px=d, frame_valid=True))
            assert got == want or (np.isnan(got) and np.isnan(want))
    d32 = rng.standard_normal((39, 2)).astype(np.float32)
    assert marker_signal_px(SimpleNamespace(displacement_px=d32, frame_valid=True)) == float(
        np.mean(np.linalg.norm(d32, axis=1)))
    with pytest.warns(RuntimeWarning):  # no markers: NumPy's mean of nothing, as before
        assert np.isnan(marker_signal_px(SimpleNamespace(displacement_px=np.zeros((0, 2)), frame_valid=True)))
