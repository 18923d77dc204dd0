"""The realism profiles (sim/realism.py): ideal is the plant as it was, lab flies a physical
vehicle off its model with Dryden air, rotor and wall aerodynamics and timing jitter."""

import math

import numpy as np
import pytest

from aerotact.config import Config, ConfigError, build_config
from aerotact.sim import fly
from aerotact.sim.aero import Lorentzian, WallEffect, WallEffectConfig
from aerotact.sim.plant import SimPlant
from aerotact.sim.turbulence import Dryden, DrydenConfig, dryden_scales
from aerotact.types import MocapSample
from aerotact.vehicle.params import VehicleModel

LAB = {"realism": {"profile": "lab"}}


def _plant(layer, seed=0):
    cfg = build_config(layer)
    return SimPlant(cfg, seed, (0.0, 0.0, 1.5), np.eye(3), airborne=True, contact_sensors=False)


def test_ideal_is_the_default_and_builds_no_realism():
    assert Config().realism.profile == "ideal"
    assert _plant({}).realism is None


def test_an_unknown_profile_lists_the_known_ones():
    with pytest.raises(ConfigError, match=r"unknown realism profile 'field'; known: ideal, lab"):
        build_config({"realism": {"profile": "field"}})


def test_lab_flies_a_physical_vehicle_drawn_per_seed_while_the_model_stays_nominal():
    nominal = VehicleModel.from_config(Config().vehicle).mass_kg
    a, b, a2 = _plant(LAB, 0), _plant(LAB, 1), _plant(LAB, 0)
    masses = [p.world.subtree_mass() for p in (a, b, a2)]
    assert masses[0] != pytest.approx(nominal, abs=1e-4) and masses[1] != pytest.approx(masses[0], abs=1e-4)
    assert masses[2] == masses[0]  # the same seed, the same vehicle
    assert abs(masses[0] / nominal - 1) < 0.05
    # the plant's own model (what the stack builds) is the nominal one
    assert a.vehicle.mass_kg == pytest.approx(nominal)
    ke = a.realism.error
    assert np.all(np.abs(ke.k_f_factor - 1) <= 3 * 0.03 + 1e-12)
    assert not np.allclose(a.motors.tau_s, Config().vehicle.rotors.motor_tau_s)


def test_tolerances_outside_their_physical_range_are_refused_by_name():
    for field, value in (("mass_rel", 0.5), ("tilt_deg", -0.1), ("k_f_rel", 1.0)):
        with pytest.raises(ConfigError, match=field):
            build_config({"realism": {"tolerances": {field: value}}})
    with pytest.raises(ConfigError, match="sigma_w_mps"):
        build_config({"realism": {"air": {"sigma_w_mps": 5.0}}})


def test_dryden_low_altitude_scales_and_intensities():
    L, sig = dryden_scales(DrydenConfig(sigma_w_mps=0.1, altitude_m=1.5))
    # MIL-F-8785C at h = 4.92 ft: L_w = h, L_u = h / (0.177 + 0.000823 h)^1.2, sigma_u / sigma_w = 1 / (...)^0.4
    k = 0.177 + 0.000823 * 1.5 / 0.3048
    assert L[2] == pytest.approx(1.5) and L[0] == pytest.approx(1.5 / k**1.2)
    assert sig[0] / sig[2] == pytest.approx(1 / k**0.4)


def test_dryden_gusts_have_the_model_variance():
    c = DrydenConfig(sigma_w_mps=0.1, altitude_m=1.5, airspeed_min_mps=20.0)  # short taus: a short test
    d = Dryden(c, 0.0, 0.01, np.random.default_rng(3))
    x = np.array([d.update() for _ in range(40000)])
    assert x.std(axis=0) == pytest.approx(d.sigma, rel=0.12)
    # the vertical gust decorrelates within its tau; the along-wind one (a longer scale) is slower
    lag = int(round(d.tau[2] / 0.01))
    corr = [np.corrcoef(x[:-lag, j], x[lag:, j])[0, 1] for j in (0, 2)]
    assert corr[0] > corr[1]


def test_lorentzian_has_unit_variance_and_its_corner():
    p = Lorentzian(4, 2.0, 1 / 300, np.random.default_rng(1))
    x = np.array([p.update() for _ in range(60000)])
    assert x.std() == pytest.approx(1.0, rel=0.08)
    lag = 24  # 1/(2 pi 2 Hz) s at 300 Hz: the correlation falls to 1/e
    r = np.mean([np.corrcoef(x[:-lag, j], x[lag:, j])[0, 1] for j in range(4)])
    assert r == pytest.approx(math.exp(-1), abs=0.08)


def test_the_wall_sucks_harder_as_the_vehicle_closes_in():
    vm = VehicleModel.from_config(Config().vehicle)
    c = WallEffectConfig(suction=0.05, unsteady=0.0, unsteady_normal=0.0)
    n_W = np.array([1.0, 0.0, 0.0])
    face = np.array([2.0, 0.0, 1.5])
    T = np.full(6, 8.0)
    eff = WallEffect(c, vm.rotor_pos_m, 0.19, face, n_W, 1 / 300, np.random.default_rng(0))
    near = eff.force_W(np.array([2.0 - 0.8, 0, 1.5]), np.eye(3), T)
    far = eff.force_W(np.array([2.0 - 1.6, 0, 1.5]), np.eye(3), T)
    assert near[0] > 2 * far[0] > 0 and abs(near[1]) < 1e-12


def test_mocap_jitter_keeps_order_and_drops_some():
    p = _plant({"realism": {"profile": "lab", "timing": {"mocap_dropout": 0.2, "mocap_jitter_s": 0.004}}})
    got = []
    for k in range(3000):
        got += [m for m in p.sense(k, k * p.dt) if isinstance(m, MocapSample)]
        p.advance()
    t_cap = np.array([m.t_capture for m in got])
    t_av = np.array([m.t_available for m in got])
    assert np.all(np.diff(t_cap) > 0) and np.all(np.diff(t_av) >= 0)
    assert 0.7 < len(got) / (3000 / p.mocap.divisor) < 0.9
    lat = t_av - t_cap
    assert lat.min() >= p.mocap.latency_s - 1e-9 and lat.max() > p.mocap.latency_s + 1e-4


def test_esc_quantisation_puts_speeds_on_their_steps():
    p = _plant(LAB)
    q = p.realism.quantise(np.array([5.0, 6.123, 7.0, 8.0, 9.0, 10.0]))
    w = np.sqrt(q / Config().vehicle.rotors.k_f) / (900.0 / 2000)
    assert np.allclose(w, np.round(w))


def test_a_lab_hover_is_off_its_setpoint_by_millimetres_not_micrometres():
    ideal = fly("hover", build_config({"sim": {"seed": 2, "duration_s": 5.0}})).metrics
    lab = fly("hover", build_config({**LAB, "sim": {"seed": 2, "duration_s": 5.0}})).metrics
    assert not lab["crashed"]
    assert ideal["pos_rmse_m"] < 5e-4 < lab["pos_rmse_m"] < 0.03


def test_the_shipped_lab_config_is_what_the_experiments_fly():
    from pathlib import Path

    from aerotact.config import load_config
    from aerotact.sim.realism import EXPERIMENT_LAYER

    root = Path(__file__).resolve().parents[2]
    assert load_config(root / "configs" / "realism_lab.yaml") == build_config(EXPERIMENT_LAYER)


def test_controller_jitter_delays_commands_within_a_period_and_is_refused_beyond_it():
    p = _plant(LAB)
    d = np.array([p.realism.command_delay() for _ in range(2000)])
    jitter = Config().realism.timing.controller_jitter_s
    assert d.min() >= 0.0 and d.max() <= jitter and abs(d.mean() - jitter / 2) < 0.05 * jitter
    with pytest.raises(ValueError, match="controller_jitter_s 0.004 s must be less than one controller period"):
        _plant({"realism": {"profile": "lab", "timing": {"controller_jitter_s": 0.004}}})


def test_the_lab_rod_bends_with_the_cantilever_stiffness_and_rings_near_40_hz():
    """A 20 mm x 1 mm carbon tube, 0.55 m, E = 100 GPa: 3EI/L = 1.47e3 N m/rad at the base."""
    from aerotact.sim.realism import rod_bending
    from aerotact.world.world import World

    bent = {"realism": {"profile": "lab", "rod": {"compliant": True}}}
    cfg = build_config(bent)
    vm = VehicleModel.from_config(cfg.vehicle)
    k, c = rod_bending(cfg.realism, vm)
    I = math.pi / 64 * (0.02**4 - 0.018**4)
    assert k == pytest.approx(3 * 100e9 * I / 0.55, rel=1e-12)
    assert rod_bending(Config().realism, vm) is None
    assert rod_bending(build_config(LAB).realism, vm) is None  # welded in the lab by default
    assert _plant(bent).world.model.nq == 9 and _plant(LAB).world.model.nq == 7 == _plant({}).world.model.nq
    # in free fall nothing loads the rod: a kick rings at its first bending mode and decays
    w = World(cfg.world, cfg.vehicle, (0.0, 0.0, 50.0), np.eye(3), (k, c))
    j = w.model.joint("rod_bend_y").qposadr[0]
    w.data.qvel[w.model.joint("rod_bend_y").dofadr[0]] = 0.2
    q = []
    for _ in range(600):  # 0.5 s
        w.step()
        q.append(w.data.qpos[j])
    q = np.array(q)
    ups = np.flatnonzero((q[:-1] < 0) & (q[1:] >= 0))
    f = (len(ups) - 1) / ((ups[-1] - ups[0]) * w.dt)
    assert 30.0 < f < 50.0
    assert np.abs(q[-60:]).max() < np.abs(q[:60]).max()  # damped
    thin = build_config({"realism": {"profile": "lab", "rod": {"compliant": True, "wall_m": 0.004}},
                         "vehicle": {"manipulator": {"rod_diameter_m": 0.008}}})
    with pytest.raises(ValueError, match="wall_m 0.004 m must be less than the tube's radius"):
        rod_bending(thin.realism, VehicleModel.from_config(thin.vehicle))


def test_the_compiled_esc_steps_equal_the_numpy_ones_bit_for_bit():
    p = _plant(LAB)
    r = p.realism
    if not r.compiled:
        pytest.skip("numba does not load here: only the NumPy path runs")
    T = np.concatenate([np.random.default_rng(1).uniform(0.0, 14.0, 300), [0.0, -1e-12, 1e-9]])
    got = r.quantise(T)
    r.compiled = False
    np.testing.assert_array_equal(got, r.quantise(T))  # sqrt, a rounding to the step, products: IEEE


@pytest.mark.parametrize("wall", [True, False])
def test_a_compiled_lab_period_equals_the_numpy_path(wall):
    """``PlantRealism.period`` compiled against its NumPy path, plant against plant from the same
    seed, near the wall (its suction and wash) and away from it, tilted and moving: the thrust
    profile bit for bit, the force to the rounding level (its small products in index order).
    The motors run the same path on both plants."""
    layer = {**LAB, "world": {"wall": {"enabled": wall}}}
    rng = np.random.default_rng(2)
    plants = []
    for compiled in (True, False):
        cfg = build_config(layer)
        p = SimPlant(cfg, 5, (1.4, 0.2, 1.5), np.eye(3), airborne=True, contact_sensors=False)
        if not p.realism.compiled:
            pytest.skip("numba does not load here: only the NumPy path runs")
        p.realism.compiled = compiled  # the motors compiled on both: their exp is tested in test_motor.py
        plants.append(p)
    a, b = plants
    assert (a.realism.wall is not None) == wall
    from aerotact.types import RotorThrustCommand

    for k in range(300):
        if k % 50 == 0:  # a new pose and velocity (the same on both), so that every term moves
            q = rng.normal(size=4)
            q /= np.linalg.norm(q) * (1 if q[0] > 0 else -1)
            for p in plants:
                p.world.data.qpos[3:7] = [q[0] * 3, *q[1:]] / np.linalg.norm([q[0] * 3, *q[1:]])
                p.world.data.qvel[0:3] = rng.normal(0, 1.0, 3) if p is a else a.world.data.qvel[0:3]
        cmd = RotorThrustCommand(k / 300, rng.uniform(3.0, 12.0, 6))
        a.apply(cmd)
        b.apply(cmd)
        np.testing.assert_array_equal(a._profile, b._profile)
        fa, fb = a.world.data.xfrc_applied[a.world._body, :3], b.world.data.xfrc_applied[b.world._body, :3]
        np.testing.assert_allclose(fa, fb, rtol=0, atol=1e-12 * max(1.0, float(np.abs(fb).max())))
        for p in plants:
            for _ in range(4):
                p.advance()
        np.testing.assert_allclose(a.world.data.qpos, b.world.data.qpos, rtol=0, atol=1e-9)
