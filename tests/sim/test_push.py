"""A seeded end-to-end push flight, small enough for CI, and the mission's safety logic."""

import math

import numpy as np
import pytest

from aerotact.config import build_config
from aerotact.control.mission import MissionConfig, Phase, PushMission
from aerotact.control.trajectory import TrajectoryConfig
from aerotact.sim import fly
from aerotact.types import VehicleState

SHORT = {"onboard": {"mission": {"force_time_s": 3.0, "hover_s": 0.5}}}


def test_push_flight_holds_the_reference_force(knn):
    # with a worn gel: its frames show 1 N more press while in contact
    cfg = build_config(SHORT, {"sensors": {"tactile_camera": {"force_offset_n": 1.0}}, "sim": {"seed": 5}})
    r = fly("push", cfg, estimator=knn)
    m = r.metrics
    assert not m["aborted"], m["abort_reason"]
    assert r.mission["phase"] == "DONE"
    assert m["contact_time_s"] == pytest.approx(3.0, abs=0.1)
    assert m["force_rmse_n"] < 1.0
    assert m["force_overshoot_n"] < 5.0  # never above twice F_ref
    d = r.data
    w = (d["t"] > r.mission["t_force_start"] + 1) & (d["t"] < r.mission["t_force_end"])
    assert abs(np.mean(d["push_true"][w]) - 5.0) < 0.6
    # the controller never used ground truth: its measurement differs from it
    assert np.std(d["push_used"][w] - d["push_true"][w]) > 0.05
    assert r.mission["fusion_updates"]["tactile"] > 50
    # the F/T was re-tared once, at the touch; the filter's tactile offset state holds what
    # the tactile stream is really off by in this contact (this small kNN's error plus the 1 N)
    assert r.mission["ft_tares"] == 1 and r.mission["fusion_bias_states"] == "both"
    tac_off = np.nanmean(d["push_tac"][w] - d["push_true"][w])
    assert abs(tac_off) > 0.5 and np.mean(d["tac_bias"][w]) == pytest.approx(tac_off, abs=0.3)
    # the offset is the sensor's in contact only: free-flight frames read no push
    fr = r.frames
    free = ~fr["truth_contact"] & np.isfinite(fr["force_S"][:, 2])
    at_rest = knn.predict(np.zeros((1, 78))).force[0, 2]  # the estimate of an undeformed gel
    assert free.sum() > 50 and np.median(fr["force_S"][free, 2]) == pytest.approx(at_rest, abs=0.3)


def test_unreachable_wall_is_refused_before_flight(knn):
    cfg = build_config({"world": {"wall": {"distance_m": 50.0, "width_m": 60.0}}})
    with pytest.raises(ValueError, match="cannot be reached"):
        fly("push", cfg, estimator=knn)


def test_missing_model_names_the_command():
    with pytest.raises(FileNotFoundError, match="aerotact train force"):
        fly("push", build_config({"onboard": {"tactile": {"force_model": "/nonexistent/knn.force"}}}))


def _mission():
    R_wall = np.eye(3)[:, [1, 2, 0]]
    return PushMission(MissionConfig(), TrajectoryConfig(), np.array([0, 0, 0.25]),
                       np.array([2.0, 0, 1.5]), R_wall, np.array([0.73, 0, 0]), 0.25)


def _state(p):
    return VehicleState(0.0, np.asarray(p, float), np.eye(3), np.zeros(3), np.zeros(3))


def test_the_mission_push_limit_can_hold_through_an_impact_transient():
    R_wall = np.eye(3)[:, [1, 2, 0]]
    m = PushMission(MissionConfig(max_force_hold_s=0.02), TrajectoryConfig(), np.array([0, 0, 0.25]),
                    np.array([2.0, 0, 1.5]), R_wall, np.array([0.73, 0, 0]), 0.25)
    m.update(100.0, _state(m.hover_p), False, 0.0)
    m.update(101.0, _state(m.hover_p), True, 3.0)
    for t, push in ((101.100, 18.0), (101.110, 17.0), (101.115, 5.0), (101.200, 16.0), (101.215, 16.0)):
        m.update(t, _state(m.hover_p), True, push)
    assert m.phase == Phase.FORCE  # 15 ms above the limit twice
    m.update(101.221, _state(m.hover_p), True, 16.0)
    assert m.phase == Phase.RETREAT and m.abort_reason == "push 16.0 N above the limit 15.0 N for 0.021 s"


def test_supervisor_aborts_on_excess_force_nan_and_contact_loss():
    m = _mission()
    m.update(100.0, _state(m.hover_p), False, 0.0)  # takeoff done -> approach
    assert m.phase == Phase.APPROACH
    m.update(101.0, _state(m.hover_p), True, 3.0)
    assert m.phase == Phase.FORCE
    m.update(101.1, _state(m.hover_p), True, 30.0)
    assert m.phase == Phase.RETREAT and "above the limit" in m.abort_reason
    m = _mission()
    m.update(100.0, _state(m.hover_p), False, 0.0)
    m.update(101.0, _state(m.hover_p), True, 3.0)
    m.update(101.1, _state(m.hover_p), True, math.nan)
    assert m.phase == Phase.RETREAT and "not finite" in m.abort_reason
    m = _mission()
    m.update(100.0, _state(m.hover_p), False, 0.0)
    m.update(101.0, _state(m.hover_p), True, 3.0)
    m.update(101.2, _state(m.hover_p), False, 0.0)
    m.update(101.8, _state(m.hover_p), False, 0.0)
    assert m.phase == Phase.RETREAT and "contact lost" in m.abort_reason


def test_approach_slows_to_the_touch_speed_for_its_last_centimetres():
    m = _mission()
    c = m.config
    m.update(100.0, _state(m.hover_p), False, 0.0)
    assert m.phase == Phase.APPROACH
    t, p_prev, speeds = 100.0, m.hover_p.copy(), []
    while t < 140.0 and m.phase == Phase.APPROACH:
        t += 0.01
        sp = m.update(t, _state(m.hover_p), False, 0.0)
        # remaining distance from the reference's tip to the wall face, along the normal
        speeds.append((c.standoff_m - float((sp.p - m.hover_p) @ m.n), float(sp.v @ m.n)))
        p_prev = sp.p
        if speeds[-1][0] < -c.overtravel_m + 1e-4:
            break
    gap, v = np.array(speeds).T
    assert v.max() == pytest.approx(c.approach_speed_m_s, rel=0.02)  # cruising in the open
    assert np.all(v[gap < c.touch_zone_m - 1e-6] <= c.touch_speed_m_s * 1.001)  # slow at the touch
    assert gap.min() == pytest.approx(-c.overtravel_m, abs=1e-3)  # still aims past the face
    assert m.phase == Phase.APPROACH  # and waits for the contact there
    # contact anywhere on the touch leg starts force control
    sp = m.update(t + 0.01, _state(p_prev), True, 1.0)
    assert m.phase == Phase.FORCE


def test_a_touch_that_rebounds_at_once_approaches_again_a_later_loss_holds():
    m = _mission()
    m.update(100.0, _state(m.hover_p), False, 0.0)
    m.update(101.0, _state(m.hover_p), True, 1.0)
    assert m.phase == Phase.FORCE and len(m.contacts) == 1
    back = m.hover_p + 0.2 * m.n  # 5 cm short of the face: the pad bounced off
    m.hold_at(back, 101.2)
    assert m.phase == Phase.APPROACH and m.contacts == [] and np.isnan(m.t_force_start)
    sp = m.update(101.3, _state(back), False, 0.0)
    assert float(sp.v @ m.n) <= m.config.touch_speed_m_s * 1.001  # slowly, from where it is
    m.update(104.0, _state(back), True, 1.0)
    assert m.phase == Phase.FORCE and len(m.contacts) == 1 and m.t_force_start == 104.0
    m.hold_at(back, 104.0 + m.config.rebound_s + 0.1)  # an established contact lost: hold there
    assert m.phase == Phase.FORCE and m.update(104.7, _state(back), False, 0.0).p == pytest.approx(back)


def test_touch_leg_must_fit_the_approach():
    with pytest.raises(ValueError, match="touch_zone_m=0.3 m must be less than standoff_m=0.25"):
        MissionConfig(touch_zone_m=0.3)
    with pytest.raises(ValueError, match="touch_speed_m_s=0.1 must be at most approach_speed_m_s=0.05"):
        MissionConfig(touch_speed_m_s=0.1)


def test_bad_push_config_rejected():
    with pytest.raises(ValueError, match="onboard.force_source"):
        build_config({"onboard": {"force_source": "gps"}})


def test_multi_contact_mission_visits_each_point_without_landing():
    R_wall = np.eye(3)[:, [1, 2, 0]]
    pts = np.array([[2.0, -0.4, 1.5], [2.0, 0.4, 1.5]])
    cfg = MissionConfig(force_time_s=2.0)
    m = PushMission(cfg, TrajectoryConfig(), np.array([0, 0, 0.25]), pts, R_wall, np.array([0.73, 0, 0]), 0.25)
    assert m.hover_points.shape == (2, 3)
    assert m.hover_points[0][1] == pytest.approx(-0.4) and m.hover_points[1][1] == pytest.approx(0.4)
    m.update(100.0, _state(m.hover_p), False, 0.0)
    m.update(101.0, _state(m.hover_p), True, 3.0)
    assert m.phase == Phase.FORCE
    m.update(103.1, _state(m.hover_p), True, 5.0)  # 2 s of force control: on to the next contact
    assert m.phase == Phase.TRANSIT and m.i_contact == 1
    assert m.contacts[0]["t_force_end"] == pytest.approx(103.1)
    t_end = m.traj.end_time
    mid = m.update(0.5 * (103.1 + t_end), _state(m.hover_p), False, 0.0)
    assert -0.4 < mid.p[1] < 0.4 and mid.p[2] > 1.0  # on its way sideways, still in the air
    m.update(t_end + 0.01, _state(m.hover_p), False, 0.0)
    assert m.phase == Phase.APPROACH
    m.update(t_end + 1.0, _state(m.hover_p), True, 4.0)
    m.update(t_end + 3.1, _state(m.hover_p), True, 5.0)
    assert m.phase == Phase.RETREAT and not m.abort_reason  # the last contact ends the tour
    d = m.describe()
    assert len(d["contacts"]) == 2 and d["contacts_planned"] == 2
    assert d["t_force_start"] == pytest.approx(101.0) and d["t_force_end"] == pytest.approx(103.1)


def _in_transit(y: float) -> PushMission:
    """A two-contact mission (at y = -+``y``) just past its first contact, now in TRANSIT."""
    R_wall = np.eye(3)[:, [1, 2, 0]]
    pts = np.array([[2.0, -y, 1.5], [2.0, y, 1.5]])
    m = PushMission(MissionConfig(force_time_s=1.0), TrajectoryConfig(), np.array([0, 0, 0.25]), pts, R_wall,
                    np.array([0.73, 0, 0]), 0.25)
    m.update(100.0, _state(m.hover_p), False, 0.0)
    m.update(101.0, _state(m.hover_p), True, 3.0)
    m.update(102.1, _state(m.hover_p), True, 5.0)
    assert m.phase == Phase.TRANSIT
    return m


def test_abort_during_transit_retreats_from_where_it_is():
    m = _in_transit(0.4)
    here = m.traj.sample(102.5).p
    m.abort(102.5, "test")
    assert m.phase == Phase.RETREAT and m.traj.sample(102.5).p == pytest.approx(here, abs=1e-6)


def test_bad_contact_points_rejected(knn):
    with pytest.raises(ValueError, match="(?s)contacts_uv_m.*at most 2"):
        MissionConfig(contacts_uv_m=((0.0, 1.0, 2.0),))
    with pytest.raises(ValueError, match="contacts_uv_m"):
        MissionConfig(contacts_uv_m=((0.0, math.nan),))
    with pytest.raises(ValueError, match="snapshot_every"):
        fly("push", snapshot_every=-1)
    with pytest.raises(FileNotFoundError, match="aerotact train texture"):
        fly("push", build_config({"onboard": {"texture": {"model": "/nonexistent/tex.onnx"}}}), estimator=knn)


def test_abort_on_the_second_approach_does_not_jump_back_to_the_first_contact():
    m = _in_transit(0.5)
    t = m.traj.end_time + 0.01
    m.update(t, _state(m.hover_p), False, 0.0)  # -> APPROACH of contact 2
    assert m.phase == Phase.APPROACH
    here = m.traj.sample(t + 0.5).p
    m.update(t + 0.5, _state(here), False, 30.0)  # over the limit
    assert m.phase == Phase.RETREAT
    start = m.traj.sample(t + 0.5).p
    assert start == pytest.approx(here, abs=1e-6) and start[1] > 0.4  # not back at y = -0.5
