import math

import numpy as np
import pytest

from aerotact.vehicle import MotorModel, VehicleModel

VM = VehicleModel.from_config()


def test_first_order_lag_matches_exponential():
    mot = MotorModel(VM)
    tau = VM.config.rotors.motor_tau_s
    T_cmd = np.full(6, 10.0)
    mot.command_thrusts(T_cmd)
    w_cmd = math.sqrt(10.0 / VM.config.rotors.k_f)
    dt = 1e-3
    thrusts = mot.advance(50, dt)
    # speed at the start of step k is w_cmd (1 - exp(-k dt / tau))
    k = np.arange(50)
    w = w_cmd * (1 - np.exp(-k * dt / tau))
    np.testing.assert_allclose(thrusts[:, 0], VM.config.rotors.k_f * w**2, rtol=1e-12)
    assert mot.omega[0] == pytest.approx(w_cmd * (1 - math.exp(-50 * dt / tau)))


def test_thrust_is_kf_omega_squared():
    mot = MotorModel(VM, omega0=np.full(6, 500.0))
    np.testing.assert_allclose(mot.thrusts, VM.config.rotors.k_f * 500.0**2)


def test_out_of_range_thrust_is_an_error_not_clipped():
    mot = MotorModel(VM)
    with pytest.raises(ValueError, match="rotor speeds outside"):
        mot.command_thrusts(np.full(6, VM.thrust_max_n * 1.5))
    with pytest.raises(ValueError, match="finite"):
        mot.command_thrusts(np.array([np.nan, 1, 1, 1, 1, 1]))


def test_a_late_command_leaves_the_rotors_on_the_previous_one_until_it_arrives():
    """Controller-period jitter: the same exponential, switched at the command's arrival."""
    dt, n, delay = 1.0 / 1200, 4, 0.0017
    tau = VM.config.rotors.motor_tau_s
    mot = MotorModel(VM, omega0=np.full(6, 400.0))
    mot.command_thrusts(np.full(6, 6.0))
    mot.advance(n, dt)
    w0 = mot.omega.copy()
    w_prev = mot.omega_cmd.copy()
    mot.command_thrusts(np.full(6, 9.0))
    late = mot.advance(n, dt, delay)
    t = np.arange(n) * dt
    w_old = w_prev + (w0 - w_prev) * np.exp(-t[:, None] / tau)
    before = t < delay  # ticks 0..2 start before the command arrives
    np.testing.assert_allclose(late[before], VM.config.rotors.k_f * w_old[before] ** 2, rtol=1e-12)
    # the speed at the period's end: the old command's exponential for `delay`, the new one after
    w_d = w_prev + (w0 - w_prev) * math.exp(-delay / tau)
    w_end = mot.omega_cmd + (w_d - mot.omega_cmd) * math.exp(-(n * dt - delay) / tau)
    np.testing.assert_allclose(mot.omega, w_end, rtol=1e-12)
    # no delay is the undelayed period, bit for bit
    a, b = MotorModel(VM, omega0=np.full(6, 400.0)), MotorModel(VM, omega0=np.full(6, 400.0))
    a.command_thrusts(np.full(6, 9.0))
    b.command_thrusts(np.full(6, 9.0))
    assert np.array_equal(a.advance(n, dt), b.advance(n, dt, 0.0))
    with pytest.raises(ValueError, match="one command period"):
        mot.advance(n, dt, n * dt)


@pytest.mark.parametrize("tau", ["one", "per_rotor"])
def test_a_late_period_compiled_equals_the_numpy_path(tau):
    """``_late`` (numba) against the NumPy path: the same operations element by element; only
    the exponential is the compiled runtime's (the same to the last bit or two)."""
    from aerotact.vehicle.motor import _late_c

    if _late_c is None:
        pytest.skip("numba does not load here: only the NumPy path runs")
    rng = np.random.default_rng(4)
    a, b = MotorModel(VM, omega0=np.full(6, 400.0)), MotorModel(VM, omega0=np.full(6, 400.0))
    b.compiled = False
    if tau == "per_rotor":
        a.tau_s = b.tau_s = VM.config.rotors.motor_tau_s * rng.uniform(0.8, 1.2, 6)
    dt, n = 1.0 / 1200, 4
    for _ in range(200):
        T = rng.uniform(1.0, 12.0, 6)
        delay = float(rng.uniform(0.0, n * dt)) if rng.random() < 0.9 else dt  # at a tick, too
        a.command_thrusts(T)
        b.command_thrusts(T)
        got, want = a.advance(n, dt, delay), b.advance(n, dt, delay)
        assert got.shape == want.shape == (n, 6)
        np.testing.assert_allclose(got, want, rtol=1e-14, atol=0)
        np.testing.assert_allclose(a.omega, b.omega, rtol=1e-14, atol=0)
    with pytest.raises(ValueError, match="one command period"):
        a.advance(n, dt, n * dt)


@pytest.mark.parametrize("tau", ["one", "per_rotor"])
def test_an_on_time_period_in_one_call_is_the_two_calls_bit_for_bit(tau):
    """``command_period`` (one compiled call without a delay) against ``command_thrusts`` then
    ``advance`` (NumPy): the same thrust profile, command and speeds to the last bit, thrusts at
    the speed limits (clipped within the tolerance) and at zero included; what the two calls
    refuse it refuses with their error, and leaves the state as it was."""
    from aerotact.vehicle.motor import _on_time_c

    if _on_time_c is None:
        pytest.skip("numba does not load here: only the NumPy path runs")
    rng = np.random.default_rng(7)
    a, b = MotorModel(VM, omega0=np.full(6, 400.0)), MotorModel(VM, omega0=np.full(6, 400.0))
    if tau == "per_rotor":
        a.tau_s = b.tau_s = VM.config.rotors.motor_tau_s * rng.uniform(0.8, 1.2, 6)
    k_f, w_lo, w_hi = VM.config.rotors.k_f, a.omega_min, a.omega_max
    edges = [k_f * w_hi**2 * (1 + 1e-7), k_f * w_lo**2 * (1 - 1e-7), 0.0, -0.0, -5e-10]
    dt, n = 1.0 / 1200, 4
    for i in range(300):
        T = rng.uniform(1.0, 12.0, 6)
        if i % 3 == 0:
            T[rng.integers(6)] = edges[i // 3 % len(edges)]
        got = a.command_period(T, n, dt)
        b.command_thrusts(T)
        want = b.advance(n, dt)
        assert got.shape == (n, 6) and got.tobytes() == want.tobytes()
        assert a.omega.tobytes() == b.omega.tobytes() and a.omega_cmd.tobytes() == b.omega_cmd.tobytes()
        assert a._omega_cmd_prev.tobytes() == b._omega_cmd_prev.tobytes()
    before = a.omega.copy(), a.omega_cmd.copy()
    for bad, match in ((np.full(6, VM.thrust_max_n * 1.5), "rotor speeds outside"),
                       (np.array([np.nan, 1, 1, 1, 1, 1.0]), "finite"), (np.array([-1.0, 1, 1, 1, 1, 1]), "outside")):
        with pytest.raises(ValueError, match=match):
            a.command_period(bad, n, dt)
        assert np.array_equal(a.omega, before[0]) and np.array_equal(a.omega_cmd, before[1])
    # a late command takes the two calls' path (advance's compiled late period)
    c, d = MotorModel(VM, omega0=np.full(6, 400.0)), MotorModel(VM, omega0=np.full(6, 400.0))
    got = c.command_period(np.full(6, 9.0), n, dt, 0.0017)
    d.command_thrusts(np.full(6, 9.0))
    assert got.tobytes() == d.advance(n, dt, 0.0017).tobytes()
