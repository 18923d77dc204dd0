import math

import numpy as np
import pytest

from aerotact.config import ConfigError, VehicleConfig, build_config
from aerotact.vehicle.params import VehicleModel, effectiveness_matrix, rotor_geometry


def test_rotor0_column_matches_hand_computation():
    """Rotor 0: azimuth 30 deg, tilt +30 deg about its arm, spin +1 (CCW), 0.48 m, 0.055 m up."""
    vm = VehicleModel.from_config()
    c = vm.com_design_m
    psi, a = math.radians(30), math.radians(30)
    e_r = np.array([math.cos(psi), math.sin(psi), 0.0])
    e_t = np.array([-math.sin(psi), math.cos(psi), 0.0])
    axis = math.cos(a) * np.array([0, 0, 1.0]) - math.sin(a) * e_t
    p = 0.48 * e_r + np.array([0, 0, 0.055]) - c
    k_m = 0.021
    # moment = p x a - k_m * s * a, written out component by component
    m = np.array(
        [
            p[1] * axis[2] - p[2] * axis[1],
            p[2] * axis[0] - p[0] * axis[2],
            p[0] * axis[1] - p[1] * axis[0],
        ]
    ) - k_m * axis
    np.testing.assert_allclose(vm.B[:3, 0], axis, atol=1e-12)
    np.testing.assert_allclose(vm.B[3:, 0], m, atol=1e-12)
    assert np.isclose(np.linalg.norm(axis), 1.0)
    # tilt alternates: rotor 1 tilts the other way about its own arm
    psi1 = math.radians(90)
    e_t1 = np.array([-math.sin(psi1), math.cos(psi1), 0.0])
    np.testing.assert_allclose(vm.B[:3, 1], math.cos(a) * np.array([0, 0, 1.0]) + math.sin(a) * e_t1, atol=1e-12)


def test_B_full_rank_and_well_conditioned():
    vm = VehicleModel.from_config()
    assert vm.B.shape == (6, 6)
    assert np.linalg.matrix_rank(vm.B) == 6
    assert np.linalg.cond(vm.B) < 10


def test_equal_thrusts_give_pure_vertical_force_about_geometric_centre():
    cfg = VehicleConfig()
    pos, axes, spins = rotor_geometry(cfg)
    B = effectiveness_matrix(pos, axes, spins, cfg.rotors.k_m)
    w = B @ np.ones(6)
    np.testing.assert_allclose(w, [0, 0, 6 * math.cos(math.radians(30)), 0, 0, 0], atol=1e-12)


def test_mass_and_inertia_include_payload():
    vm = VehicleModel.from_config()
    assert vm.mass_kg == pytest.approx(4.0 + 0.255 + 0.065 + 0.060)
    J = vm.inertia_kgm2
    np.testing.assert_allclose(J, J.T)
    assert np.all(np.linalg.eigvalsh(J) > 0)
    # the rod sticks out along x: it adds to Iyy and Izz, barely to Ixx
    assert J[1, 1] - 0.18 > 0.03 and J[2, 2] - 0.30 > 0.03 and J[0, 0] - 0.18 < 0.005
    # the tip reaches past the rotor disks
    assert vm.tip_pos_m[0] + vm.com_design_m[0] > 0.48 * math.cos(math.radians(30)) + 0.19


def test_zero_tilt_is_singular():
    with pytest.raises(ConfigError, match="tilt_deg=0"):
        VehicleModel.from_config(VehicleConfig(rotors={"tilt_deg": 0.0}))


@pytest.mark.parametrize("mass", [0.0, -1.0])
def test_nonpositive_mass_rejected(mass):
    with pytest.raises(ConfigError, match="airframe_mass_kg"):
        build_config({"vehicle": {"airframe_mass_kg": mass}})


def test_short_rod_rejected():
    with pytest.raises(ConfigError, match="rotor disks"):
        VehicleModel.from_config(VehicleConfig(manipulator={"rod_length_m": 0.2}))
