import bisect
import math

import numpy as np
import pytest

from aerotact.control.dynamics import RigidBodyModel
from aerotact.control.force import ForceControlConfig, ForceLaw
from aerotact.control.geometric import GeometricController, MotionControlConfig
from aerotact.control.hybrid import HybridController
from aerotact.control.trajectory import Trajectory, TrajectoryConfig, Waypoint
from aerotact.so3 import rpy_to_R
from aerotact.types import Setpoint, VehicleState
from aerotact.vehicle import Allocator, VehicleModel

VM = VehicleModel.from_config()
BODY = RigidBodyModel(VM.mass_kg, VM.inertia_kgm2, 9.81)
Z = np.zeros(3)
DT = 1 / 300


def _state(p=Z, R=np.eye(3), v=Z, w=Z):
    return VehicleState(0.0, np.asarray(p, float), R, np.asarray(v, float), np.asarray(w, float))


def _sp(p=Z, R=np.eye(3)):
    return Setpoint(0.0, np.asarray(p, float), Z, Z, R, Z)


def test_zero_error_gives_zero_tau_p_and_hover_thrusts():
    ctrl = GeometricController(BODY, MotionControlConfig(), DT)
    tau_p = ctrl.update(_state(), _sp())
    np.testing.assert_allclose(tau_p, 0, atol=1e-12)
    vc = HybridController(BODY, GeometricController(BODY, MotionControlConfig(), DT), ForceLaw(ForceControlConfig()),
                          Allocator(VM), VM.R_B_E, None, DT)
    res = vc.update(_state(), _sp())
    np.testing.assert_allclose(res.thrusts, Allocator(VM).hover_thrusts(gravity=9.81), atol=1e-9)


def test_feedback_linearization_cancels_gravity_and_coriolis_at_any_attitude():
    R = rpy_to_R(0.2, -0.3, 1.0)
    st = _state(R=R, v=[1.0, -0.5, 0.2], w=[0.3, -0.2, 0.5])
    tau_prime = BODY.linearize(st, np.zeros(6))
    # Body-frame Newton-Euler with tau' applied: m (V_dot + W x V) = F' - m g R^T e_z ; J W_dot + W x J W = M'
    V = R.T @ st.v
    V_dot = (tau_prime[:3] - BODY.m * 9.81 * R.T @ [0, 0, 1]) / BODY.m - np.cross(st.omega, V)
    W_dot = np.linalg.solve(BODY.J, tau_prime[3:] - np.cross(st.omega, BODY.J @ st.omega))
    # M v_dot = tau = 0 in the paper's body-frame form v = [V; W]
    np.testing.assert_allclose(V_dot, 0, atol=1e-12)
    np.testing.assert_allclose(W_dot, 0, atol=1e-12)


def test_position_error_pushes_back_and_attitude_error_restores():
    ctrl = GeometricController(BODY, MotionControlConfig(pos_ki_s=0, att_ki_s=0), DT)
    tau = ctrl.update(_state(p=[0.05, 0, 0]), _sp())
    assert tau[0] < 0 and abs(tau[1]) < 1e-12
    # rolled +5 deg (right side down... positive roll about x): the moment must be negative about x
    tau = ctrl.update(_state(R=rpy_to_R(math.radians(5), 0, 0)), _sp())
    assert tau[3] < 0 and abs(tau[4]) < 1e-9


def test_feedback_acceleration_is_bounded():
    cfg = MotionControlConfig()
    ctrl = GeometricController(BODY, cfg, DT)
    ctrl.update(_state(p=[-10.0, 0, 0]), _sp())
    assert math.hypot(*ctrl.a_des[:2]) == pytest.approx(cfg.acc_limit_xy_m_s2)


def test_integrator_frozen_outside_zone_and_when_saturated():
    ctrl = GeometricController(BODY, MotionControlConfig(), DT)
    ctrl.update(_state(p=[0.5, 0, 0]), _sp())
    np.testing.assert_allclose(ctrl.int_p, 0)
    ctrl.update(_state(p=[0.01, 0, 0]), _sp(), integrate=False)
    np.testing.assert_allclose(ctrl.int_p, 0)
    ctrl.update(_state(p=[0.01, 0, 0]), _sp())
    assert ctrl.int_p[0] > 0


def test_engaged_force_control_takes_the_rod_axis_only():
    # Wall ahead along world x (the rod, level): body x is the force law's push, y and z stay
    # under motion control; releasing hands x back and restarts the position integral.
    law = ForceLaw(ForceControlConfig(F_ref_n=5.0, K_sp=0, K_sd=0, K_fp=0, K_fi=0))
    vc = HybridController(BODY, GeometricController(BODY, MotionControlConfig(), DT), law, Allocator(VM), VM.R_B_E,
                          np.array([1.0, 0, 0]), DT)
    vc.update(_state(p=[0.02, 0.02, 0]), _sp())
    assert not vc.engaged and vc.tau[0] < 0  # motion control pulls x back to the setpoint
    vc.engage(_state(p=[0.02, 0.02, 0]))
    law.engage(5.0)  # start the law at 5 N (bumpless from the motion controller's push otherwise)
    vc.update(_state(p=[0.02, 0.02, 0]), _sp(), F_meas=5.0)
    assert vc.engaged and vc.tau[0] == pytest.approx(law.u) and law.u == pytest.approx(5.0)
    assert vc.tau[1] < 0  # y still under motion control
    vc.motion.int_p[:] = 0.3
    vc.release()
    assert not vc.engaged and np.all(vc.motion.int_p == 0)
    with pytest.raises(ValueError, match="wall"):
        HybridController(BODY, GeometricController(BODY, MotionControlConfig(), DT), law, Allocator(VM), VM.R_B_E,
                         None, DT).engage(_state())


def test_min_jerk_trajectory_respects_limits_and_ends():
    lim = TrajectoryConfig(v_max_m_s=1.0, a_max_m_s2=1.5)
    tr = Trajectory([0, 0, 1], [Waypoint((2.0, 1.0, 1.5), (0, 0, 90), hold_s=1.0)], lim)
    ts = np.linspace(0, tr.end_time, 2001)
    S = [tr.sample(t) for t in ts]
    v = np.array([np.linalg.norm(s.v) for s in S])
    a = np.array([np.linalg.norm(s.a) for s in S])
    assert v.max() <= 1.0 + 1e-6 and a.max() <= 1.5 + 1e-6
    np.testing.assert_allclose(S[0].p, [0, 0, 1])
    np.testing.assert_allclose(S[-1].p, [2, 1, 1.5], atol=1e-12)
    np.testing.assert_allclose(S[-1].R, rpy_to_R(0, 0, math.pi / 2), atol=1e-12)
    # continuity of position
    p = np.array([s.p for s in S])
    assert np.max(np.linalg.norm(np.diff(p, axis=0), axis=1)) < 0.01


def test_jump_waypoint_is_a_step():
    tr = Trajectory([0, 0, 1], [Waypoint((0, 1, 1), jump=True)], t_start=2.0)
    np.testing.assert_allclose(tr.sample(1.999).p, [0, 0, 1])
    np.testing.assert_allclose(tr.sample(2.0).p, [0, 1, 1])


def test_bad_waypoint_rejected():
    with pytest.raises(ValueError, match="finite"):
        Waypoint((0, float("nan"), 1))
    with pytest.raises(ValueError, match="hold_s"):
        Waypoint((0, 0, 1), hold_s=-1)


class _ArrayGeometric:
    """The geometric controller's update as the array expressions it stands for (before it ran
    on Python floats, issue 18): the reference of the bit-for-bit test below."""

    def __init__(self, c: GeometricController):
        self.c = c
        self.int_p, self.int_R = c.int_p.copy(), c.int_R.copy()

    def update(self, state, sp, integrate=True):
        from aerotact.so3 import cross

        c = self.c
        m, J = c.model.m, c.model.J
        R, Om = state.R, state.omega
        e_p = state.p - sp.p
        e_v = state.v - sp.v
        if integrate and c.K_i > 0 and float(e_p @ e_p) < c._int_zone2:
            lim = c._int_lim_p
            self.int_p = np.minimum(np.maximum(self.int_p + e_p * c.dt, -lim), lim)
        a_fb = -c.K_p * e_p - c.K_v * e_v - c.K_i * self.int_p
        n_xy = math.hypot(a_fb[0], a_fb[1])
        if n_xy > c._a_xy:
            a_fb[:2] *= c._a_xy / n_xy
        if abs(a_fb[2]) > c._a_z:
            a_fb[2] = math.copysign(c._a_z, a_fb[2])
        a_des = sp.a + a_fb
        Rt = R.T
        V_dot_des = Rt @ a_des - cross(Om, Rt @ state.v)
        RdtR = sp.R.T @ R
        A = RdtR
        e_R = 0.5 * np.array([A[2, 1] - A[1, 2], A[0, 2] - A[2, 0], A[1, 0] - A[0, 1]])
        e_W = Om - RdtR.T @ sp.omega
        if integrate and c.K_RI > 0:
            lim = c._int_lim_R
            self.int_R = np.minimum(np.maximum(self.int_R + e_R * c.dt, -lim), lim)
        W_dot_des = -c.K_R * e_R - c.K_W * e_W - c.K_RI * self.int_R
        return np.concatenate([m * V_dot_des, J @ W_dot_des]), e_R, a_des


@pytest.mark.parametrize("kw", [{}, {"pos_int_limit_m_s2": 0.0, "att_int_limit_rad_s2": 0.0},
                                {"acc_limit_xy_m_s2": 0.2, "acc_limit_z_m_s2": 0.1}])
@pytest.mark.parametrize("compiled", [False, True])
def test_geometric_update_on_floats_equals_the_array_expressions_bit_for_bit(kw, compiled):
    """The Python path bit for bit; the compiled one (numba) to the rounding level (its matrix
    products are sums in index order, not BLAS's)."""
    from aerotact.so3 import expm_so3

    ctrl = GeometricController(BODY, MotionControlConfig(**kw), DT)
    if compiled and not ctrl.compiled:
        pytest.skip("numba does not load here")
    ctrl.compiled = compiled
    ref = _ArrayGeometric(ctrl)

    def same(a, b):
        if compiled:
            np.testing.assert_allclose(a, b, rtol=1e-12, atol=1e-13)
            return True
        return a.tobytes() == b.tobytes()

    rng = np.random.default_rng(3)
    for k in range(600):
        s = 0.02 if k % 3 else 1.0  # inside and outside the integrator zone
        state = VehicleState(k * DT, rng.normal(0, s, 3), expm_so3(rng.normal(0, 0.2, 3)), rng.normal(0, 0.5, 3),
                             rng.normal(0, 1.0, 3))
        sp = Setpoint(k * DT, rng.normal(0, s, 3), rng.normal(0, 0.5, 3), rng.normal(0, 1.0, 3),
                      expm_so3(rng.normal(0, 0.2, 3)), rng.normal(0, 1.0, 3))
        integrate = k % 7 != 0
        got = ctrl.update(state, sp, integrate)
        want, e_R, a_des = ref.update(state, sp, integrate)
        assert same(got, want)
        assert same(ctrl.e_R, e_R) and same(ctrl.a_des, a_des)
        assert same(ctrl.int_p, ref.int_p) and same(ctrl.int_R, ref.int_R)
        if compiled:  # the reference follows the compiled integrators (their rounding is not carried on)
            ref.int_p, ref.int_R = ctrl.int_p.copy(), ctrl.int_R.copy()


@pytest.mark.parametrize("compiled", [False, True])
def test_linearize_on_floats_equals_the_numpy_scalar_expressions(compiled):
    """The Python path bit for bit; the compiled one to the rounding level."""
    from aerotact.so3 import expm_so3

    body = RigidBodyModel(BODY.m, BODY.J, BODY.g)
    if compiled and not body.compiled:
        pytest.skip("numba does not load here")
    body.compiled = compiled
    rng = np.random.default_rng(8)
    for k in range(300):
        state = VehicleState(0.0, Z, expm_so3(rng.normal(0, 0.5, 3)), rng.normal(0, 1, 3), rng.normal(0, 2, 3))
        tau = rng.normal(0, 5, 6)
        R = state.R
        vx, vy, vz = R.T @ state.v
        wx, wy, wz = state.omega
        hx, hy, hz = BODY.J @ state.omega
        m, mg = BODY.m, BODY.m * BODY.g
        gx, gy, gz = R[2]
        want = np.array([m * (wy * vz - wz * vy) + mg * gx, m * (wz * vx - wx * vz) + mg * gy,
                         m * (wx * vy - wy * vx) + mg * gz, wy * hz - wz * hy, wz * hx - wx * hz,
                         wx * hy - wy * hx]) + tau
        got = body.linearize(state, tau if k % 2 else tau.tolist())
        if compiled:
            np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-12)
        else:
            assert got.tobytes() == want.tobytes()


def test_trajectory_samples_on_floats_equal_the_array_expressions():
    from aerotact.so3 import euler_rates_to_body

    traj = Trajectory(np.array([0.1, -0.2, 0.3]), [Waypoint((1.0, 0.5, 1.2), (0.0, 0.0, 30.0), hold_s=0.5),
                                                   Waypoint((0.2, 0.4, 0.8), (0.0, 0.0, -20.0))])
    for t in np.linspace(-0.5, traj.end_time + 0.5, 701):
        got = traj.sample(float(t))
        i = bisect.bisect_right(traj._starts, t) - 1
        s = traj._segs[i] if i >= 0 else None
        if s is None or not (s.T > 0 and t < s.t0 + s.T):
            continue
        tau = (t - s.t0) / s.T
        t2, t3 = tau * tau, tau * tau * tau
        sv = 10 * t3 - 15 * t3 * tau + 6 * t3 * t2
        sd = (30 * t2 - 60 * t3 + 30 * t2 * t2) / s.T
        sdd = (60 * tau - 180 * t2 + 120 * t3) / (s.T * s.T)
        dp, de = s.p1 - s.p0, s.e1 - s.e0
        e = s.e0 + sv * de
        for g, w in ((got.p, s.p0 + sv * dp), (got.v, sd * dp), (got.a, sdd * dp), (got.R, rpy_to_R(*e)),
                     (got.omega, euler_rates_to_body(e, sd * de))):
            assert g.tobytes() == w.tobytes()
