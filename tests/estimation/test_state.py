import numpy as np
import pytest

from aerotact.clock import Clock
from aerotact.estimation.state import EstimatorConfig, StateEstimator
from aerotact.sensors.mocap import MocapConfig, MotionCapture
from aerotact.so3 import expm_so3, rotation_angle, rpy_to_R
from aerotact.types import ImuSample, VehicleState

G = 9.81


def _truth(t, a=np.array([0.5, -0.2, 0.1])):
    """Constant world acceleration from rest at the origin, constant attitude."""
    return VehicleState(t, 0.5 * a * t * t, rpy_to_R(0.1, -0.05, 0.3), a * t, np.zeros(3))


def test_tracks_accelerating_vehicle_through_late_noisy_mocap():
    a = np.array([0.5, -0.2, 0.1])
    clock = Clock(1200)
    mc = MotionCapture(MocapConfig(latency_s=0.005), clock, np.random.default_rng(0))
    R = _truth(0.0).R
    est = StateEstimator(EstimatorConfig(), 4 / 1200, 2e-4, G, _truth(0.0))
    rng = np.random.default_rng(1)
    errs_p, errs_v = [], []
    for k in range(1, 3601):  # 3 s at 1200 Hz, estimator at 300 Hz
        t = k / 1200
        if k % mc.divisor == 0:
            mc.capture(_truth(t))
        if k % 4 == 0:
            f = R.T @ (a + [0, 0, G]) + rng.normal(0, 0.03, 3)  # specific force in B
            est.predict(ImuSample(t, rng.normal(0, 0.002, 3), f))
            z = mc.poll(t)
            if z is not None:
                assert z.t_available - z.t_capture == pytest.approx(0.005)
                est.correct(z)
            if t > 1.0:
                tr = _truth(t)
                errs_p.append(np.linalg.norm(est.p - tr.p))
                errs_v.append(np.linalg.norm(est.v - tr.v))
    # at up to 1.4 m/s, a 5 ms latency uncompensated would be ~7 mm of lag
    assert np.median(errs_p) < 0.5e-3
    assert np.median(errs_v) < 0.02
    assert rotation_angle(est.R, R) < np.radians(0.2)


def test_mocap_noise_statistics_and_latency():
    clock = Clock(1200)
    cfg = MocapConfig(pos_noise_m=1e-3, att_noise_deg=0.5, latency_s=0.005)
    mc = MotionCapture(cfg, clock, np.random.default_rng(3))
    tr = VehicleState(0.0, np.zeros(3), np.eye(3), np.zeros(3), np.zeros(3))
    mc.capture(tr)
    assert mc.poll(0.004) is None
    s = mc.poll(0.005)
    assert s is not None and s.t_capture == 0.0
    P, A = [], []
    for _ in range(4000):
        mc.capture(tr)
        s = mc.poll(1.0)
        P.append(s.p)
        A.append(np.degrees(rotation_angle(s.R, np.eye(3))))
    assert np.std(np.array(P), axis=0) == pytest.approx([1e-3] * 3, rel=0.06)
    # geodesic angle of a 3-D Gaussian rotation vector: RMS = sqrt(3) sigma
    assert np.sqrt(np.mean(np.square(A))) == pytest.approx(np.sqrt(3) * 0.5, rel=0.06)


def test_mocap_rate_must_divide_physics_rate():
    with pytest.raises(ValueError, match="mocap rate 250 Hz"):
        MotionCapture(MocapConfig(rate_hz=250), Clock(1200), np.random.default_rng(0))


def test_attitude_correction_pulls_towards_mocap():
    tr = VehicleState(0.0, np.zeros(3), np.eye(3), np.zeros(3), np.zeros(3))
    est = StateEstimator(EstimatorConfig(attitude_gain=0.2), 0.004, 2e-4, G, tr)
    est.R = expm_so3(np.array([0.0, 0.05, 0.0]))
    from aerotact.types import MocapSample

    for k in range(40):
        est.predict(ImuSample(0.004 * (k + 1), np.zeros(3), np.array([0, 0, G])))
        est.correct(MocapSample(0.004 * k, 0.004 * (k + 1), np.zeros(3), np.eye(3)))
    assert rotation_angle(est.R, np.eye(3)) < 0.05 * 0.8**39 * 1.01


def test_scalar_filter_equals_its_array_formulation_bit_for_bit():
    """predict and correct work in Python floats; the array expressions they stand for give
    the same bits (issue 18). The compiled prediction (numba, on by default) is compared with
    this path in tests/app/bench/test_equivalence.py."""
    from aerotact.so3 import vee
    from aerotact.types import MocapSample

    rng = np.random.default_rng(5)
    dt, r, k_att = 1 / 300, max(2e-4, 1e-5) ** 2, 0.2
    tr = VehicleState(0.0, rng.normal(0, 1, 3), rpy_to_R(0.1, -0.2, 0.3), rng.normal(0, 1, 3), np.zeros(3))
    est = StateEstimator(EstimatorConfig(attitude_gain=k_att), dt, 2e-4, G, tr)
    est.compiled = False
    p, v, R, P = tr.p.copy(), tr.v.copy(), tr.R.copy(), np.array([[1e-4, 0.0], [0.0, 1e-2]])
    Q, g = est._Q, np.array([0.0, 0.0, -G])
    hist = []
    for k in range(1, 400):
        t = k * dt
        imu = ImuSample(t, rng.normal(0, 0.3, 3), rng.normal(0, 1, 3) + [0, 0, G])
        est.predict(imu)
        a_W = R @ imu.accel + g
        p = p + v * dt + 0.5 * dt * dt * a_W
        v = v + a_W * dt
        R = R @ expm_so3(imu.gyro * dt)
        (a, b), (_, d) = P
        p00 = a + 2 * dt * b + dt * dt * d + Q[0, 0]
        p01 = b + dt * d + Q[0, 1]
        P = np.array([[p00, p01], [p01, d + Q[1, 1]]])
        hist.append((t, p, v, R))
        for _ in range(1 + (k % 5 == 0)):  # now and then two fixes without a prediction between
            if k % 3:
                z = MocapSample(t - 0.004, t, p + rng.normal(0, 1e-3, 3), R @ expm_so3(rng.normal(0, 0.01, 3)))
                est.correct(z)
                tk, pk, vk, Rk = next(h for h in reversed(hist) if h[0] <= z.t_capture + 1e-9) if any(
                    h[0] <= z.t_capture + 1e-9 for h in hist) else hist[0]
                p_then = pk + vk * (z.t_capture - tk)
                S = P[0, 0] + r
                K = P[:, 0] / S
                y = z.p - p_then
                assert est.innovation_m == float(np.sqrt(y @ y))
                p = p + K[0] * y
                v = v + K[1] * y
                P = P - np.outer(K, P[0])
                err = Rk.T @ z.R
                R = R @ expm_so3(k_att * (0.5 * vee(err - err.T)))
                if est._n_corr % 1000 == 0:
                    U, _, Vt = np.linalg.svd(R)
                    R = U @ Vt
        for got, want in ((est.p, p), (est.v, v), (est.R, R), (est.P, P)):
            assert got.tobytes() == want.tobytes()


def test_float_rotation_helpers_equal_their_numpy_scalar_forms():
    from aerotact.so3 import expm_so3_xyz, quat_to_R

    rng = np.random.default_rng(2)
    for _ in range(200):
        q = rng.normal(size=4)
        q /= np.linalg.norm(q)
        w, x, y, z = q  # NumPy scalars, as before
        want = np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                         [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                         [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])
        assert quat_to_R(q).tobytes() == want.tobytes()
        assert quat_to_R(list(q)).tobytes() == want.tobytes()
        r = rng.normal(0, 0.5, 3)
        assert expm_so3(r).tobytes() == expm_so3_xyz(*map(float, r)).tobytes() == expm_so3(list(r)).tobytes()
