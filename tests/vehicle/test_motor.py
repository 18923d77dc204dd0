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
