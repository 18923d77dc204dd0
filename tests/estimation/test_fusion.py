import numpy as np
import pytest

from aerotact.estimation.fusion import ContactForceFilter, FusionConfig

# The noise a flight derives from its sensor and force models (onboard.derive), given here.
NOISE = {"sigma_ft_n": 0.6, "sigma_tac_n": (0.7, 0.7, 2.1), "q_ft_bias_n_sqrt_s": 0.05}


def _cfg(**kw) -> FusionConfig:
    return FusionConfig(**{**NOISE, **kw})


def _paper(**kw) -> FusionConfig:
    return FusionConfig.paper(**{**NOISE, **kw})
from aerotact.estimation.kalman import KalmanFilter


def test_kf_random_walk_reaches_closed_form_steady_state():
    Q, R = 0.04, 1.0
    kf = KalmanFilter([0.0], [[10.0]])
    rng = np.random.default_rng(0)
    for _ in range(200):
        kf.predict([[1.0]], [[Q]])
        kf.update([rng.normal()], [[1.0]], [[R]])
    # prior variance M = P + Q solves M = M R / (M + R) + Q  =>  M^2 - Q M - Q R = 0
    M = (Q + np.sqrt(Q * Q + 4 * Q * R)) / 2
    assert kf.P[0, 0] == pytest.approx(M * R / (M + R), rel=1e-9)


def test_kf_joseph_update_keeps_covariance_symmetric_psd():
    rng = np.random.default_rng(1)
    kf = KalmanFilter(np.zeros(4), np.eye(4))
    for _ in range(100):
        F = np.eye(4) + 0.01 * rng.normal(size=(4, 4))
        kf.predict(F, 1e-4 * np.eye(4))
        H = rng.normal(size=(2, 4))
        kf.update(rng.normal(size=2), H, 1e-6 * np.eye(2))
    assert np.allclose(kf.P, kf.P.T)
    assert np.all(np.linalg.eigvalsh(kf.P) >= -1e-12)
    with pytest.raises(ValueError, match="not finite"):
        kf.update([np.nan, 0.0], np.eye(2, 4), np.eye(2))


def test_fusion_of_two_sensors_is_inverse_variance_weighting():
    cfg = _paper(q_force_n_sqrt_s=0.0, sigma_ft_n=0.5, sigma_tac_n=(1.0, 1.0, 1.0))
    f = ContactForceFilter(cfg)
    f.kf.P = 1e9 * np.eye(3)  # diffuse prior
    f.update_ft(0.0, np.array([1.0, 2.0, -5.0]))
    f.update_tactile(0.0, 0.0, np.array([2.0, 0.0, -6.0]))
    w = (1 / 0.25) / (1 / 0.25 + 1 / 1.0)
    np.testing.assert_allclose(f.estimate(), w * np.array([1, 2, -5.0]) + (1 - w) * np.array([2, 0, -6.0]), atol=1e-6)
    np.testing.assert_allclose(f.force_std, np.sqrt(1 / (1 / 0.25 + 1.0)), rtol=1e-6)


def test_late_tactile_frames_are_fused_at_their_capture_time():
    rng = np.random.default_rng(2)
    cfg = _cfg()
    ft = [(k / 300, rng.normal(size=3) - [0, 0, 5]) for k in range(1, 301)]
    tac = [(k / 30, rng.normal(size=3) - [0, 0, 5]) for k in range(1, 30)]
    # In time order (the reference): every measurement applied at its own time.
    ref = ContactForceFilter(cfg)
    events = sorted([(t, 0, z) for t, z in ft] + [(t, 1, z) for t, z in tac], key=lambda e: (e[0], e[1]))
    for t, kind, z in events:
        if kind == 0:
            ref.update_ft(t, z)
        else:
            ref.update_tactile(t, t, z)
    # As they arrive: tactile one frame (1/30 s) late.
    late = ContactForceFilter(cfg)
    arrivals = sorted([(t, 0, t, z) for t, z in ft] + [(t + 1 / 30, 1, t, z) for t, z in tac],
                      key=lambda e: (e[0], e[1]))
    for t_arr, kind, t_cap, z in arrivals:
        if kind == 0:
            late.update_ft(t_arr, z)
        else:
            late.update_tactile(t_cap, t_arr, z)
    np.testing.assert_allclose(late.estimate(), ref.estimate(), atol=1e-9)
    np.testing.assert_allclose(late.kf.P, ref.kf.P, atol=1e-12)
    assert late.late_tactile == len(tac)


def test_frames_later_than_a_frame_with_gaps_and_contact_changes_equal_in_order_fusion():
    """Two frames late, F/T readings missing for a while, frames out of contact: after every
    arrival the filter equals one fed the same measurements in time order (none is lost)."""
    rng = np.random.default_rng(12)
    cfg = _cfg(q_force_n_sqrt_s=0.3)
    ft = [(k / 300, None if 40 <= k < 70 else rng.normal(size=3) - [0, 0, 5]) for k in range(1, 151)]
    tac = [(k / 30, rng.normal(0, 0.1, 3) - [0, 0, 5.5], k > 3) for k in range(1, 15)]
    late = ContactForceFilter(cfg)
    events = sorted([(t, 0, None, z, None) for t, z in ft] + [(t + 2 / 30, 1, t, z, c) for t, z, c in tac],
                    key=lambda e: (e[0], e[1]))
    arrived: list = []
    for t_arr, kind, t_cap, z, c in events:
        if kind == 0:
            late.update_ft(t_arr, z)
            arrived.append((t_arr, 0, z, None))
            continue
        late.update_tactile(t_cap, t_arr, z, in_contact=c)
        arrived.append((t_cap, 1, z, c))
        ref = ContactForceFilter(cfg)
        for t, k, zz, cc in sorted(arrived, key=lambda e: (e[0], e[1])):
            if k == 0:
                ref.update_ft(t, zz)
            else:
                ref.update_tactile(t, t, zz, in_contact=cc)
        ref._predict_to(late.t)
        np.testing.assert_allclose(late.kf.x, ref.kf.x, atol=1e-9)
        np.testing.assert_allclose(late.kf.P, ref.kf.P, atol=1e-12)
    assert late.updates["tactile"] == len(tac) and late.skipped["ft"] == 30


def test_nonfinite_measurements_are_skipped_and_counted():
    f = ContactForceFilter(_cfg())
    f.update_ft(0.01, np.array([np.nan, 0, 0]))
    f.update_tactile(0.0, 0.02, None)
    assert f.skipped == {"ft": 1, "tactile": 1} and f.updates == {"ft": 0, "tactile": 0}


def test_tactile_bias_state_recovers_a_constant_bias():
    rng = np.random.default_rng(3)
    f = ContactForceFilter(_paper(bias_states="tactile"))
    truth = np.array([0.3, -0.2, -5.0])
    bias = np.array([0.0, 0.0, 1.0])
    est = []
    for k in range(1, 3001):
        t = k / 300
        f.update_ft(t, truth + rng.normal(0, 0.6, 3))
        if k % 10 == 0:
            f.update_tactile(t, t, truth + bias + rng.normal(0, [0.7, 0.7, 2.1]))
        if k > 2700:
            est.append(f.estimate())
    np.testing.assert_allclose(f.bias_tac, bias, atol=0.35)
    assert f.has_tac_bias and not f.has_ft_bias
    # the (fast) force estimate is unbiased: its mean over the last second
    np.testing.assert_allclose(np.mean(est, axis=0), truth, atol=0.1)


def test_ft_bias_state_recovers_a_drifting_ft_offset():
    rng = np.random.default_rng(4)
    f = ContactForceFilter(_paper(bias_states="ft", q_ft_bias_n_sqrt_s=0.05))
    truth = np.array([0.0, 0.0, -5.0])
    b_ft = np.array([0.0, 0.0, 0.8])
    for k in range(1, 6001):
        t = k / 300
        f.update_ft(t, truth + b_ft + rng.normal(0, 0.6, 3))
        if k % 10 == 0:
            f.update_tactile(t, t, truth + rng.normal(0, 0.5, 3))
    np.testing.assert_allclose(f.bias_ft, b_ft, atol=0.3)
    assert f.has_ft_bias and not f.has_tac_bias


def _contact_with_both_biases(seed: int, t_end: float = 12.0):
    """A 5 N push; the F/T tared at the touch then drifting (the filter's model: a random walk
    of 0.05 N/sqrt(s) per axis), the tactile reading a steady 1 N more push (its offset in
    this contact) with 0.07 N frame noise."""
    rng = np.random.default_rng(seed)
    f = ContactForceFilter(_cfg())
    truth = np.array([0.2, -0.1, -5.0])
    off = np.array([0.0, 0.0, -1.0])  # reads 1 N more push (F_c,z < 0 pushes)
    f.start_contact(0.0, ft_bias_std_n=0.05)
    est, drift = [], np.zeros(3)
    for k in range(1, int(t_end * 300) + 1):
        t = k / 300
        drift = drift + 0.05 * np.sqrt(1 / 300) * rng.normal(size=3)
        f.update_ft(t, truth + drift + rng.normal(0, 0.6, 3))
        if k % 10 == 0:
            f.update_tactile(t - 1 / 30, t, truth + off + rng.normal(0, 0.07, 3), in_contact=True)
        if t > t_end - 1:
            est.append(f.estimate())
    return f, truth, off, drift, np.mean(est, axis=0)


def test_both_bias_states_tell_the_tactile_offset_from_the_ft_drift():
    errs, drifts = [], []
    for seed in range(5):
        f, truth, off, drift, est = _contact_with_both_biases(seed)
        # the offset is read off the fresh F/T at the touch, the later drift off the tactile
        np.testing.assert_allclose(f.bias_tac, off, atol=0.2)
        np.testing.assert_allclose(f.bias_ft, drift, atol=0.2)
        errs.append(np.linalg.norm(est - truth))
        drifts.append(np.linalg.norm(drift))
    # better than either sensor alone: the tactile is 1 N off, the F/T off by its drift
    assert np.sqrt(np.mean(np.square(errs))) < 0.6 * np.sqrt(np.mean(np.square(drifts)))


def test_only_one_bias_state_takes_the_whole_difference():
    rng = np.random.default_rng(6)
    f = ContactForceFilter(_cfg(bias_states="ft"))
    truth, off = np.array([0.0, 0.0, -5.0]), np.array([0.0, 0.0, -1.0])
    f.start_contact(0.0, ft_bias_std_n=0.05)
    for k in range(1, 3001):
        t = k / 300
        f.update_ft(t, truth + rng.normal(0, 0.6, 3))
        if k % 10 == 0:
            f.update_tactile(t, t, truth + off + rng.normal(0, 0.07, 3))
    # the F/T bias state explains the tactile offset as F/T drift: the estimate follows the tactile
    assert f.bias_ft[2] == pytest.approx(1.0, abs=0.15)
    assert f.estimate()[2] == pytest.approx(-6.0, abs=0.2)


def test_out_of_contact_tactile_frames_carry_no_offset():
    truth, off = np.array([0.0, 0.0, -5.0]), np.array([0.0, 0.0, -1.0])
    moved = {}
    for c in (True, False):
        rng = np.random.default_rng(9)
        f = ContactForceFilter(_cfg(q_force_n_sqrt_s=0.1, tactile_noise="calibration", sigma_tac_n=(0.1, 0.1, 0.1)))
        f.start_contact(0.0, ft_bias_std_n=0.01)
        for k in range(1, 301):  # the fresh F/T pins the force
            f.update_ft(k / 300, truth + rng.normal(0, 0.6, 3))
        f.update_tactile(f.t, f.t, truth + off, in_contact=c)
        moved[c] = f.bias_tac
    # in contact the 1 N difference is the tactile offset; out of contact it cannot be (the
    # offset state is not even correlated with the force yet: it stays exactly where it was)
    assert moved[True][2] == pytest.approx(-1.0, abs=0.15)
    np.testing.assert_array_equal(moved[False], 0.0)


def test_start_contact_restarts_the_bias_priors():
    f, *_ = _contact_with_both_biases(7, t_end=3.0)
    assert np.abs(f.bias_tac).max() > 0.5
    f.start_contact(f.t, ft_bias_std_n=np.array([0.01, 0.02, 0.03]))
    np.testing.assert_allclose(f.bias_tac, 0.0)
    np.testing.assert_allclose(f.bias_ft, 0.0)
    np.testing.assert_allclose(np.diag(f.kf.P)[f._i_ft], [1e-4, 4e-4, 9e-4])
    np.testing.assert_allclose(np.diag(f.kf.P)[f._i_tac], _cfg().sigma_tac_bias0_n**2)
    assert np.allclose(f.kf.P[:3, 3:], 0.0) and f.contacts == 2
    with pytest.raises(ValueError, match="bias prior std"):
        f.start_contact(f.t, ft_bias_std_n=np.nan)


def test_jitter_noise_measures_the_white_part_of_the_tactile_stream():
    rng = np.random.default_rng(8)
    f = ContactForceFilter(_cfg())
    R = None
    for k in range(60):
        # a steady offset plus 0.1 N white noise: the offset does not count
        z = np.array([0.0, 0.0, -6.0]) + rng.normal(0, 0.1, 3)
        R = f._jitter_R(z)
    np.testing.assert_allclose(np.sqrt(np.diag(R)), 0.1, rtol=0.35)
    # before 10 differences: the configured calibration noise
    g = ContactForceFilter(_cfg())
    np.testing.assert_allclose(g._jitter_R(np.zeros(3)), np.diag(np.square(_cfg().sigma_tac_n)))


def test_fusion_config_names_what_is_wrong():
    with pytest.raises(ValueError, match="tactile_noise"):
        FusionConfig(tactile_noise="kalman")
    with pytest.raises(ValueError, match="q_force_n_sqrt_s"):
        FusionConfig(q_force_n_sqrt_s=-1.0)
    with pytest.raises(ValueError, match="sigma_tac_floor_n"):
        FusionConfig(sigma_tac_floor_n=0.0)
    with pytest.raises(ValueError, match="bias_states"):
        FusionConfig(bias_states="all")
    with pytest.raises(ValueError, match="sigma_tac_n"):
        FusionConfig(sigma_tac_n=(1.0, 0.0, 1.0))
    assert _cfg().bias_states == "both" and FusionConfig.paper().bias_states == "none"
    # the derived noise must be given to build a filter on its own
    with pytest.raises(ValueError, match="sigma_ft_n"):
        ContactForceFilter(FusionConfig())


def test_one_call_predict_update_equals_the_two_steps_bit_for_bit():
    # the compiled predict + update of _apply against _predict_to and KalmanFilter.update
    rng = np.random.default_rng(3)
    zs = rng.normal(size=(400, 3))
    runs = []
    for one_call in (True, False):
        f = ContactForceFilter(_cfg(), t0=0.0)
        if not one_call:
            import aerotact.estimation.fusion as fusion_mod

            f.compiled = False  # the history's kernels too
            saved, fusion_mod._predict_joseph_c = fusion_mod._predict_joseph_c, None
        try:
            f.start_contact(0.0, 0.1)
            t = 0.0
            for i in range(400):
                t += 1 / 300
                f.update_ft(t, zs[i])
                if i % 10 == 5:
                    f.update_tactile(t - 0.033, t, zs[i] + 0.1)
                f.update_ft(t, zs[i])  # dt = 0: no prediction
        finally:
            if not one_call:
                fusion_mod._predict_joseph_c = saved
        runs.append((f.kf.x.copy(), f.kf.P.copy(), f.t, f.late_tactile))
    (x1, P1, t1, l1), (x2, P2, t2, l2) = runs
    assert x1.tobytes() == x2.tobytes() and P1.tobytes() == P2.tobytes() and t1 == t2 and l1 == l2 > 0


@pytest.mark.parametrize("bias_states", ["both", "none"])
def test_the_compiled_history_equals_the_python_path_bit_for_bit(bias_states):
    """The F/T update and a late frame's re-application by one compiled call each against the
    Python path, after every call: frames one and two frames late, frames out of contact,
    F/T gaps (one longer than the history), repeated times, a frame older than the whole
    history, a new contact, and more history than the arrays first hold (they grow)."""
    rng = np.random.default_rng(21)
    cfg = _cfg(bias_states=bias_states, history_s=0.5)
    filters = [ContactForceFilter(cfg), ContactForceFilter(cfg)]
    filters[1].compiled = False
    assert filters[0].compiled
    k_tac = 0
    for k in range(1, 700):
        t = k / 300
        z = None if 200 <= k < 230 or 500 <= k < 680 else rng.normal(size=3) - [0, 0, 5]
        calls = [("ft", t, z)]
        if k % 7 == 0 and z is not None:
            calls.append(("ft", t, rng.normal(size=3)))  # the same time again
        if k % 10 == 3 and not 500 <= k < 680:
            k_tac += 1
            late = (1 + (k_tac % 2)) / 30 if k != 403 else 0.9  # the last: older than all history
            calls.append(("tac", t - late, t, rng.normal(0, 0.2, 3) - [0, 0, 5.5], k_tac % 5 != 0))
        if k == 450:
            calls.append(("start", t, 0.1))
        for call in calls:
            for f in filters:
                if call[0] == "ft":
                    f.update_ft(call[1], call[2])
                elif call[0] == "tac":
                    f.update_tactile(call[1], call[2], call[3], in_contact=call[4])
                else:
                    f.start_contact(call[1], call[2])
            a, b = filters
            assert a.kf.x.tobytes() == b.kf.x.tobytes() and a.kf.P.tobytes() == b.kf.P.tobytes(), (k, call[0])
            assert (a.t, a.late_tactile, a.updates, a.skipped) == (b.t, b.late_tactile, b.updates, b.skipped)
            ha, hb = a._hist, b._hist
            assert ha.hi - ha.lo == hb.hi - hb.lo
            for x, y in zip(ha.arrays(), hb.arrays()):
                assert x[ha.lo:ha.hi].tobytes() == y[hb.lo:hb.hi].tobytes()
    a = filters[0]
    assert a.late_tactile > 40 and len(a._hist.t) > 64 and a.skipped["ft"] == 210


def test_a_measurement_of_another_shape_is_refused_by_name():
    f = ContactForceFilter(_cfg(tactile_noise="estimator"))
    with pytest.raises(ValueError, match=r"F/T force measurement of shape \(2,\)"):
        f.update_ft(0.01, np.zeros(2))
    with pytest.raises(ValueError, match=r"tactile force measurement of shape \(4,\)"):
        f.update_tactile(0.0, 0.01, np.zeros(4))
    with pytest.raises(ValueError, match=r"tactile force std of shape \(2,\)"):
        f.update_tactile(0.0, 0.01, np.zeros(3), std_E=np.ones(2))
    assert f.updates == {"ft": 0, "tactile": 0}
