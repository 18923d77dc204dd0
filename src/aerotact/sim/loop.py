"""The closed loop: a plain function over the physics ticks.

Per tick (physics rate): motion capture captures on its own ticks; at controller ticks the IMU
is read, the estimator predicts and fuses any mocap pose that has arrived, the reference is
sampled, the controller computes the wrench, allocation gives thrusts and the motor model the
thrust profile over the next control period; the world steps. The recorder samples the
truth, the estimate, the reference and the commands at its own rate.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from aerotact.clock import Clock
from aerotact.config import Config
from aerotact.control.dynamics import RigidBodyModel
from aerotact.control.geometric import GeometricController
from aerotact.control.pipeline import VehicleController
from aerotact.estimation.state import StateEstimator
from aerotact.sensors.imu import Imu
from aerotact.sensors.mocap import MotionCapture
from aerotact.sim.metrics import flight_metrics
from aerotact.sim.recorder import Recorder
from aerotact.sim.scenarios import get_scenario
from aerotact.so3 import R_to_rpy, rotation_angle
from aerotact.vehicle.allocation import Allocator
from aerotact.vehicle.motor import MotorModel
from aerotact.world.world import World

__all__ = ["FlightResult", "fly", "RECORD_FIELDS"]

RECORD_FIELDS = {
    "p": 3,  # true CoM position, W [m]
    "p_ref": 3,  # reference position, W [m]
    "p_est": 3,  # estimated position, W [m]
    "v": 3,  # true velocity, W [m/s]
    "rpy": 3,  # true roll, pitch, yaw [rad]
    "rpy_ref": 3,  # reference roll, pitch, yaw [rad]
    "att_err": 1,  # geodesic attitude error [rad]
    "omega": 3,  # true body rates [rad/s]
    "tau_cmd": 6,  # allocated wrench tau' in B [N, N m]
    "thrust_cmd": 6,  # commanded rotor thrusts [N]
    "rotor_speed": 6,  # rotor speeds [rad/s]
    "saturated": 1,  # allocation saturated (0/1)
}


@dataclass
class FlightResult:
    """Outcome of one flight.

    Attributes
    ----------
    scenario : str
    config : Config
    seed : int
    data : dict of str -> ndarray
        Recorded channels (see ``RECORD_FIELDS``), ``t`` first.
    metrics : dict
        ``scenario, duration_s, pos_rmse_m, att_rmse_deg, max_pos_err_m, real_time_factor,
        saturated_fraction, crashed`` and scenario-specific extras.
    wall_s : float
        Wall time of the loop (physics, control, sensors, recorder) [s].
    """

    scenario: str
    config: Config
    seed: int
    data: dict
    metrics: dict
    wall_s: float


def fly(
    scenario: str,
    config: Config | None = None,
    duration_s: float | None = None,
    seed: int | None = None,
    progress: Callable[[float, float], None] | None = None,
) -> FlightResult:
    """Fly a registered scenario in closed loop.

    Parameters
    ----------
    scenario : str
        Registered scenario name (see ``aerotact.sim.SCENARIOS``).
    config : Config, optional
    duration_s : float, optional
        Flight time [s]; the scenario's default when None.
    seed : int, optional
        Seed of every noise source; ``config.sim.seed`` when None.
    progress : callable (t_sim, t_total), optional
        Called about once per simulated second.
    """
    cfg = config or Config()
    sc = get_scenario(scenario)
    T = sc.duration_s if duration_s is None else float(duration_s)
    if not (T > 0 and math.isfinite(T)):
        raise ValueError(f"duration_s must be a positive finite number, got {duration_s!r}")
    seed = cfg.sim.seed if seed is None else int(seed)

    clock = Clock(cfg.world.physics_hz)
    cdiv = clock.divisor(cfg.control.rate_hz, "controller")
    rdiv = clock.divisor(cfg.sim.record_hz, "recorder")
    rng_mocap, rng_imu = (np.random.default_rng(s) for s in np.random.SeedSequence(seed).spawn(2))

    from aerotact.vehicle.params import VehicleModel

    vm = VehicleModel.from_config(cfg.vehicle)
    p0 = np.asarray(sc.start(cfg, vm), dtype=float)
    R0 = sc.start_R()
    world = World(cfg.world, cfg.vehicle, tuple(p0), R0)
    g = cfg.world.gravity_m_s2
    body = RigidBodyModel(vm.mass_kg, vm.inertia_kgm2, g)
    alloc = Allocator(vm)
    omega0 = alloc.speeds(alloc.hover_thrusts(R0, g)) if sc.airborne else None
    motors = MotorModel(vm, omega0)
    mocap = MotionCapture(cfg.mocap, clock, rng_mocap)
    imu = Imu(cfg.imu, rng_imu)
    traj = sc.reference(cfg, p0)
    est = StateEstimator(
        cfg.estimator, cdiv * clock.dt, cfg.mocap.pos_noise_m, g, world.vehicle_state()
    )
    ctrl = VehicleController(body, GeometricController(body, cfg.control), alloc)

    n_ticks = int(round(T * clock.physics_hz))
    rec = Recorder(RECORD_FIELDS, n_ticks // rdiv + 1)
    mdiv = mocap.divisor
    dt = clock.dt
    crash_tilt = math.radians(cfg.sim.crash_tilt_deg)
    crash_err = cfg.sim.crash_pos_err_m
    crashed = False
    crash_reason = ""
    profile = np.zeros((cdiv, vm.n_rotors))
    j = 0
    n_sat = 0
    n_ctrl = 0
    sp = traj.sample(0.0)
    res = None
    report_every = clock.physics_hz
    t_wall0 = time.perf_counter()
    for k in range(n_ticks):
        t = k * dt
        if k % mdiv == 0:
            mocap.capture(world.vehicle_state())
        if k % cdiv == 0:
            if k > 0:
                est.predict(imu.read(world.imu()))
            z = mocap.poll(t)
            if z is not None:
                est.correct(z)
            xs = est.state()
            sp = traj.sample(t)
            res = ctrl.update(xs, sp)
            motors.command_thrusts(res.thrusts)
            profile = motors.advance(cdiv, dt)
            j = 0
            n_ctrl += 1
            n_sat += res.saturated
            p_true, cos_tilt = world.position_and_tilt_cos()
            err = float(np.linalg.norm(p_true - sp.p))
            tilt = math.acos(max(-1.0, min(1.0, cos_tilt)))
            if not math.isfinite(err) or err > crash_err or tilt > crash_tilt:
                crashed = True
                crash_reason = (
                    f"position error {err:.2f} m" if err > crash_err else f"tilt {math.degrees(tilt):.0f} deg"
                )
        if k % rdiv == 0:
            truth = world.vehicle_state()
            rec.append(
                t,
                p=truth.p,
                p_ref=sp.p,
                p_est=est.p,
                v=truth.v,
                rpy=R_to_rpy(truth.R),
                rpy_ref=R_to_rpy(sp.R),
                att_err=rotation_angle(truth.R, sp.R),
                omega=truth.omega,
                tau_cmd=ctrl.tau_prime,
                thrust_cmd=res.thrusts if res is not None else np.nan,
                rotor_speed=motors.omega,
                saturated=float(res.saturated) if res is not None else np.nan,
            )
        if crashed:
            break
        world.set_thrusts(profile[j])
        j += 1
        world.step()
        if progress is not None and k % report_every == 0:
            progress(t, T)
    wall = time.perf_counter() - t_wall0
    data = rec.arrays()
    sim_s = world.time
    metrics = flight_metrics(
        sc, data, sim_s=sim_s, wall_s=wall, saturated_fraction=n_sat / max(n_ctrl, 1)
    )
    metrics["duration_s"] = round(T, 6)
    metrics["crashed"] = crashed
    if crashed:
        metrics["crash_reason"] = crash_reason
    return FlightResult(sc.name, cfg, seed, data, metrics, wall)
