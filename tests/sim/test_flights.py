"""Closed-loop flights, kept short for CI (the full-length numbers come from `aerotact fly`)."""

import numpy as np
import pytest

from aerotact.config import Config
from aerotact.sim import SCENARIOS, fly


def test_hover_holds_millimetres_with_mocap_noise():
    r = fly("hover", duration_s=6.0, seed=1)
    m = r.metrics
    assert not m["crashed"]
    assert m["pos_rmse_m"] <= 0.003
    assert m["att_rmse_deg"] <= 0.3
    assert m["saturated_fraction"] == 0.0


def test_fully_actuated_holds_position_at_15_deg_pitch():
    m = fly("pitch_hold", duration_s=9.0, seed=2).metrics
    assert m["hold_pitch_deg"] == pytest.approx(15.0, abs=1.0)
    assert m["hold_max_pos_err_m"] <= 0.005
    assert m["hold_max_pitch_err_deg"] <= 1.0


def test_lateral_step_settles_fast_without_overshoot():
    m = fly("step", duration_s=6.0, seed=3).metrics
    assert m["settling_time_s"] < 3.0
    assert m["overshoot_pct"] < 10.0
    assert not m["crashed"]


def test_takeoff_and_waypoints_track():
    m = fly("waypoints", duration_s=10.0, seed=4).metrics
    assert not m["crashed"]
    assert m["max_pos_err_m"] < 0.03


def test_same_seed_same_flight_other_seed_other_noise():
    a = fly("hover", duration_s=1.0, seed=7).data
    b = fly("hover", duration_s=1.0, seed=7).data
    c = fly("hover", duration_s=1.0, seed=8).data
    for k in a:
        np.testing.assert_array_equal(a[k], b[k])
    assert not np.array_equal(a["p_est"], c["p_est"])


def test_unknown_scenario_lists_known_ones():
    with pytest.raises(KeyError, match="known scenarios: .*hover"):
        fly("loop_the_loop")


def test_bad_duration_and_rates_rejected():
    with pytest.raises(ValueError, match="duration_s"):
        fly("hover", duration_s=-1)
    with pytest.raises(ValueError, match="controller rate 350 Hz"):
        fly("hover", Config().with_updates(control={"rate_hz": 350}), duration_s=0.1)


def test_every_scenario_runs_briefly():
    for name in SCENARIOS:
        r = fly(name, duration_s=0.5, seed=0)
        assert not r.metrics["crashed"]
        assert len(r.data["t"]) == 50  # 0.5 s at the 100 Hz recorder
