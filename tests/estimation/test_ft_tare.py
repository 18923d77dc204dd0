import numpy as np
import pytest

from aerotact.estimation.contact_force import FtTare


def test_tare_is_the_mean_of_the_free_flight_before_the_touch():
    rng = np.random.default_rng(0)
    bias = np.array([0.3, -0.2, 0.5])
    tare = FtTare(window_s=1.0, guard_s=0.3, drift_n_sqrt_s=0.05)
    t_touch = 5.0
    for k in range(int(t_touch * 300)):
        t = k / 300
        # the last 0.2 s before the detector fires the pad already presses (a late detector)
        f = bias + rng.normal(0, 0.6, 3) + (np.array([0, 0, -3.0]) if t > t_touch - 0.2 else 0.0)
        tare.update(t, f, touching=False)
    tare.update(t_touch, bias + [0, 0, -4.0], touching=True)
    assert tare.freeze(t_touch)
    np.testing.assert_allclose(tare.value, bias, atol=0.12)  # 300 samples of 0.6 N: SEM 0.035
    # the uncertainty: standard error of the mean plus 0.8 s of drift
    np.testing.assert_allclose(tare.std, np.sqrt(0.36 / 300 + 0.05**2 * 0.8), rtol=0.15)
    assert tare.tares == 1


def test_no_free_flight_keeps_the_old_tare_and_grows_its_uncertainty():
    tare = FtTare(drift_n_sqrt_s=0.05)
    for k in range(5):
        tare.update(k / 300, np.ones(3), touching=False)
    assert not tare.freeze(1.0)
    np.testing.assert_allclose(tare.value, 0.0)
    np.testing.assert_allclose(tare.std, 0.05)
    with pytest.raises(ValueError, match="window_s=0"):
        FtTare(window_s=0.0)


def test_samples_right_after_a_contact_are_left_out():
    tare = FtTare(window_s=1.0, guard_s=0.3)
    tare.update(0.0, np.zeros(3), touching=True)
    for k in range(1, 600):
        t = k / 300
        # the gel lets go during the first 0.3 s after the contact ends: those read a push
        tare.update(t, np.array([0, 0, -2.0]) if t < 0.3 else np.array([0.1, 0.1, 0.1]), touching=False)
    assert tare.freeze(2.5)
    np.testing.assert_allclose(tare.value, 0.1, atol=1e-9)


def test_a_long_light_touch_leaves_the_older_free_flight_with_more_uncertainty():
    tare = FtTare(window_s=1.0, guard_s=0.3, drift_n_sqrt_s=0.05)
    for k in range(600):  # 2 s of free flight reading 0.2 N
        tare.update(k / 300, np.full(3, 0.2), touching=False)
    for k in range(600, 1200):  # then 2 s of a light touch (pressing) before the contact event
        tare.update(k / 300, np.array([0.0, 0.0, -0.6]), touching=True)
    assert tare.freeze(4.0)
    np.testing.assert_allclose(tare.value, 0.2, atol=1e-12)  # the touch is not in the tare
    # it keeps 0.7-1.7 s (the last guard_s before the touch dropped), centred 1.2 s: drifted since
    np.testing.assert_allclose(tare.std, 0.05 * np.sqrt(4.0 - 1.2), rtol=0.01)


def test_a_contact_right_after_another_keeps_the_old_tare():
    rng = np.random.default_rng(3)
    tare = FtTare(window_s=1.0, guard_s=0.3)
    t = 0.0
    for k in range(600):  # free flight at 0.2 N, then a contact
        t = k / 300
        tare.update(t, 0.2 + rng.normal(0, 0.05, 3), touching=False)
    tare.update(t + 0.01, np.zeros(3), touching=True)
    assert tare.freeze(t + 0.01)
    for k in range(1, 2400):  # an 8 s contact; the bias has moved meanwhile
        tare.update(t + k / 300, np.array([0, 0, -5.0]), touching=True)
    t_end = t + 8.0
    for k in range(1, 60):  # 0.2 s of free flight (inside the guard), then touching again
        tare.update(t_end + k / 300, np.full(3, 0.6), touching=False)
    tare.update(t_end + 0.2, np.zeros(3), touching=True)
    # no stale pre-contact readings reused: no new tare, the old one with a wider uncertainty
    std0 = tare.std.copy()
    assert not tare.freeze(t_end + 0.2)
    np.testing.assert_allclose(tare.value, 0.2, atol=0.02)
    assert tare.tares == 1 and np.all(tare.std > std0)
    tare.update(t_end + 0.3, None, touching=False)  # a missing reading is skipped


def test_compensation_on_floats_equals_the_array_expressions():
    from aerotact.estimation.contact_force import FtCompensator
    from aerotact.so3 import cross, expm_so3
    from aerotact.types import BaseWrench, ImuSample

    rng = np.random.default_rng(6)
    R_B_E = expm_so3(rng.normal(0, 1, 3))
    comp = FtCompensator(0.3, np.array([0.25, 0.01, -0.02]), R_B_E)
    for _ in range(300):
        imu = ImuSample(0.0, rng.normal(0, 2, 3), rng.normal(0, 3, 3) + [0, 0, 9.81])
        ft = BaseWrench(0.0, rng.normal(0, 5, 3), np.zeros(3))
        w = imu.gyro
        want = 0.3 * (R_B_E.T @ (imu.accel + cross(w, cross(w, comp.r)))) - ft.force
        assert comp.contact_force(ft, imu).tobytes() == want.tobytes()
