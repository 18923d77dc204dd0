"""The supervisor's findings and responses, on hand-made evidence (no flight)."""

import math

import numpy as np
import pytest

from aerotact.onboard.supervisor import Supervisor, SupervisorConfig

DT = 1 / 300
FRESH = {"imu": 0.0, "mocap": 0.004, "ft": 0.0, "tactile": 0.05}
PUSH = {"ft": 5.0, "tactile": 5.2, "fused": 5.1}


def _sup(source="fused", **kw):
    return Supervisor(SupervisorConfig(**kw), source, 15.0, 4.7, contact=True, dt=DT)


def _tick(s, t, ages=FRESH, pushes=PUSH, innovation=0.0, accel=None, force=True):
    a = np.array([0.0, 0.0, 9.81]) if accel is None else accel
    s.check(t, ages, innovation, a, np.array([0.0, 0.0, 4.7 * 9.81]), np.zeros(3), pushes, force, True)


def test_all_fresh_and_plausible_is_quiet():
    s = _sup()
    for k in range(300):
        s.ft_sample(np.array([0.1, 0.2, 5.0]) + 0.01 * np.sin(k))
        _tick(s, k * DT)
    assert s.events == [] and s.source == "fused" and not s.abort_reason


def test_a_stale_tactile_stream_degrades_the_fused_source_to_the_ft():
    s = _sup()
    _tick(s, 0.0, {**FRESH, "tactile": 0.3})
    assert s.source == "ft" and not s.abort_reason
    assert s.events[0].stream == "tactile" and "stale" in s.events[0].what and s.events[0].response == "degrade to ft"
    # the contact state then comes from the F/T push
    assert s.contact_state(0.0, True, 0.2, True) is False and s.contact_state(0.0, False, 4.0, True) is True
    # the second source failing too ends the flight
    _tick(s, 0.1, {**FRESH, "tactile": 0.4, "ft": 0.2})
    assert s.abort_reason.startswith("supervisor: ft stale")


def test_ft_nan_stuck_and_saturated_are_named():
    for reading, word in ((np.array([0.0, np.nan, 5.0]), "NaN"), (np.array([0.0, 70.0, 5.0]), "saturated")):
        s = _sup("ft")
        s.ft_sample(reading)
        _tick(s, 0.0)
        assert word in s.events[0].what and s.source == "tactile"
    s = _sup("ft")
    for k in range(12):  # z clipped at 3 N while x, y move
        s.ft_sample(np.array([0.01 * k, -0.02 * k, 3.0]))
    _tick(s, 0.0)
    assert "stuck" in s.events[0].what and s.events[0].response == "degrade to tactile"


def test_ft_samples_given_as_floats_find_what_the_arrays_find():
    rng = np.random.default_rng(4)
    readings = [rng.normal(0, 1, 3) for _ in range(20)] + [np.array([0.5, k * 0.1, 3.0]) for k in range(12)]
    readings[7] = np.array([0.1, np.inf, 2.0])
    for start in (0, 8):
        a, b = _sup(), _sup()
        for r in readings[start:]:
            a.ft_sample(r)
            b.ft_sample(r, r.tolist())
            assert (a._ft_bad, a._ft_same) == (b._ft_bad, b._ft_same)
        assert a._ft_bad  # NaN from the start, stuck from sample 8 on


def test_frozen_and_untrackable_tactile_frames():
    s = _sup("tactile")
    img = np.zeros((240, 320, 3), np.uint8)
    for _ in range(3):
        s.tactile_frame(img, True)
    _tick(s, 0.0)
    assert "frozen" in s.events[0].what and s.source == "ft"
    s = _sup("fused", invalid_frames=6)
    rng = np.random.default_rng(0)
    for _ in range(6):
        s.tactile_frame(rng.integers(0, 255, (240, 320, 3), dtype=np.uint8), False)
    _tick(s, 0.0)
    assert "untrackable" in s.events[0].what


def test_a_step_between_the_sources_blames_the_one_that_stepped():
    s = _sup()
    t = 0.0
    for k in range(300):
        t = k * DT
        step = -6.0 if k >= 170 else 0.0  # the F/T reads 6 N less from tick 170 on (and stays off)
        _tick(s, t, pushes={"ft": 5.0 + step, "tactile": 5.3, "fused": 5.1})
    assert s.events and s.events[0].stream == "ft" and "stepped" in s.events[0].what
    assert s.source == "tactile"


def test_the_push_limit_holds_on_every_source_and_an_unexplained_force_retreats():
    s = _sup("ft")
    _tick(s, 0.0, pushes={"ft": 5.0, "tactile": 16.0, "fused": 9.0})
    assert "tactile push 16.0 N above the limit" in s.abort_reason
    s = _sup()
    for k in range(300):  # 4 N of sideways force the rotors do not make
        _tick(s, k * DT, accel=np.array([4.0 / 4.7, 0.0, 9.81]))
    assert s.events[0].stream == "vehicle" and s.abort_reason and s.residual_peak_n > 3.0
    s = _sup()
    _tick(s, 0.0, innovation=0.05)
    assert "biased state estimate" in s.abort_reason


def test_a_push_limit_with_a_hold_lets_an_impact_transient_pass_but_not_an_over_push():
    s = Supervisor(SupervisorConfig(), "fused", 15.0, 4.7, contact=True, dt=DT, max_push_hold_s=0.02)
    for k in range(4):  # 10 ms above the limit (an impact), then back at F_ref
        _tick(s, k * DT, pushes={"ft": 16.0 if k < 3 else 5.0, "tactile": 5.2, "fused": 9.0})
    assert not s.abort_reason
    for k in range(10, 20):  # then 16 N for 33 ms
        _tick(s, k * DT, pushes={"ft": 16.0, "tactile": 5.2, "fused": 9.0})
    assert "ft push 16.0 N above the limit 15.0 N for 0.020 s" in s.abort_reason


def test_a_lost_contact_is_logged_once_per_loss_and_the_ft_sees_it_first():
    s = _sup()
    states = []
    # in force control: pressing 5 N, then the F/T reads nothing while the detector still says
    # contact (its dwell), then both agree there is none, then a new contact and a new loss
    for k, (tac, push) in enumerate([(True, 5.0), (True, 5.0), (True, 0.1), (True, 0.1), (True, 0.1),
                                      (False, 0.1), (True, 5.0), (True, 5.0), (False, 0.0)]):
        states.append(s.contact_state(k * DT, tac, push, True))
    assert states == [True, True, True, True, False, False, True, True, False]
    lost = [e for e in s.events if e.stream == "contact"]
    assert len(lost) == 2 and lost[0].response.startswith("hold") and lost[0].t == pytest.approx(4 * DT)
    assert not math.isnan(lost[1].t)


def test_a_true_change_of_the_force_is_no_step():
    # the tactile estimate follows the F/T a few frames late: the difference comes back
    s = _sup()
    for k in range(400):
        ft = 5.0 if k < 200 else 1.0
        tac = 5.0 if k < 215 else 1.0  # 50 ms late
        _tick(s, k * DT, pushes={"ft": ft, "tactile": tac, "fused": ft})
    assert not [e for e in s.events if "stepped" in e.what]


def test_limits_are_validated():
    with pytest.raises(ValueError, match="tactile_max_age_s"):
        SupervisorConfig(tactile_max_age_s=0.0)


def test_an_ft_reading_a_pull_is_wrong():
    s = _sup("fused")
    for k in range(3):
        _tick(s, k * DT, pushes={"ft": -4.0, "tactile": 5.0, "fused": 1.0})
    assert s.events[0].stream == "ft" and "pull" in s.events[0].what and s.source == "tactile"


def test_an_autopilot_state_stream_is_watched_instead_of_the_motion_capture():
    # onboard.state_source autopilot: the stack hands the autopilot estimate's age, no mocap age
    s = _sup()
    fresh = {k: v for k, v in FRESH.items() if k != "mocap"} | {"autopilot": 0.01}
    _tick(s, 0.0, fresh)
    assert s.events == []
    _tick(s, 0.2, {**fresh, "autopilot": 0.15})
    assert s.abort_reason == "supervisor: autopilot stale (0.150 s without a message, limit 0.1 s)"
    assert s.events[-1].stream == "autopilot" and s.events[-1].response == "retreat"


def test_an_outside_finding_retreats_and_sensor_streams_stay_the_supervisors():
    s = _sup()
    s.outside_fault(1.0, "offboard", "the autopilot left OFFBOARD (mode AUTO.LAND)")
    assert s.abort_reason == "supervisor: the autopilot left OFFBOARD (mode AUTO.LAND)"
    assert (s.events[0].t, s.events[0].stream, s.events[0].response) == (1.0, "offboard", "retreat")
    with pytest.raises(ValueError, match="sensor stream"):
        s.outside_fault(1.0, "ft", "bad")
