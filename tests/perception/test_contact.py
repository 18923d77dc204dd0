from types import SimpleNamespace

import numpy as np
import pytest

from aerotact.perception.contact import ContactDetectorConfig, MarkerContactDetector


def _field(mean_px: float, valid: bool = True):
    # the detector reads only the displacements and the frame's validity
    d = np.zeros((39, 2))
    d[:, 0] = mean_px
    return SimpleNamespace(displacement_px=d, frame_valid=valid)


def test_contact_needs_the_dwell_and_leaves_with_hysteresis():
    det = MarkerContactDetector()
    states = [det.update(_field(m)) for m in (0.04, 0.3, 0.3, 0.2, 0.13, 0.1, 0.1)]
    assert states == [False, False, True, True, True, True, False]
    assert [e[1] for e in det.events] == [True, False]


def test_a_light_touch_is_touching_but_no_contact_event():
    det = MarkerContactDetector()
    det.update(_field(0.04))
    assert not det.touching
    for _ in range(10):  # between leave_px (0.12) and enter_px (0.25): pressing lightly
        det.update(_field(0.2))
    assert det.touching and not det.in_contact and det.events == []
    det.update(_field(0.2, valid=False))  # an invalid frame keeps what was seen
    assert det.touching
    with pytest.raises(ValueError, match="leave_px"):
        ContactDetectorConfig(enter_px=0.1, leave_px=0.2)
