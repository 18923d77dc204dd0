"""``SimPlant``: the simulated vehicle in its world, seen by the onboard stack only through
messages.

It holds the MuJoCo world (``world.World``), the motors, the simulated sensors and the
disturbances. Each physics tick, :meth:`SimPlant.sense` returns the messages that have
become available by then, each sensor at its own rate and latency:

- motion capture (``MocapSample``): captured at its rate, delivered after its latency;
- IMU (``ImuSample``): read at every command tick (the flight controller's rate), including
  t = 0;
- F/T (``BaseWrench``): at every physics tick (contact missions);
- GelSight (``TactileFrame``): rendered at 30 Hz from the true contact, delivered one frame
  later, some dropped (contact missions). Its ground truth stays here, by frame index
  (:meth:`frame_truth`).

:meth:`SimPlant.apply` takes the stack's command at a command tick: rotor thrusts go to the
motor model (which lags them over the next period); a body wrench is allocated first, as an
autopilot would. :meth:`SimPlant.advance` applies the rotor thrusts and steps the physics.
Wind acts on the vehicle's centre of mass (``sim.disturbances``). :meth:`truth` is the
ground truth for the recorder and the metrics.

Faults (``sim.faults``) act on the messages, the rotors, the disturbance force and the wall.

Random numbers: one generator per source, all from ``SeedSequence(seed)``: children 0 mocap,
1 IMU, 2 F/T, 3 wind, 4 the GelSight camera, 5 the faults, 6 the realism profile's terms.

Realism (``sim.realism``, ``realism.profile``): ``ideal`` is the plant above; ``lab`` flies a
physical vehicle drawn from the model's tolerances and adds Dryden air, rotor and wall
aerodynamics and timing jitter (``PlantRealism``, hooked in here at three places: the world
it builds, the thrusts and force of a command, the messages of a tick).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from aerotact.clock import Clock
from aerotact.sensors.ft import FtSensor
from aerotact.sensors.gelsight.camera import GelSightCamera
from aerotact.sensors.imu import Imu
from aerotact.sensors.mocap import MotionCapture
from aerotact.sim.disturbances import Wind
from aerotact.sim.faults import FaultInjector
from aerotact.sim.realism import PlantRealism, rod_bending
from aerotact.smallvec import all_finite, norm
from aerotact.types import (
    AttitudeThrustCommand,
    BaseWrench,
    ImuSample,
    MocapSample,
    PlantStart,
    RotorThrustCommand,
    TactileFrame,
    TactileTruth,
    VehicleState,
    WrenchCommand,
    fast_init,
)
from aerotact.vehicle.allocation import Allocator
from aerotact.vehicle.motor import MotorModel
from aerotact.vehicle.params import VehicleModel
from aerotact.world.world import World

__all__ = ["Plant", "SimPlant", "PlantTruth", "capture_tactile"]

Message = MocapSample | ImuSample | BaseWrench | TactileFrame


class Plant(Protocol):
    """What the scheduler needs of a plant stepped on a physics tick (``SimPlant``; a plant of
    protocol emulators can offer the same). The onboard stack sees none of it: only the
    messages of ``sense`` and ``start``."""

    clock: Clock
    command_divisor: int

    def start(self) -> PlantStart: ...

    def sense(self, k: int, t: float) -> list[Message]: ...

    def apply(self, cmd) -> None: ...

    def advance(self) -> None: ...

    def truth(self) -> PlantTruth: ...

    def frame_truth(self, index: int) -> TactileTruth | None: ...

    def crash(self, p_ref: np.ndarray, max_err_m: float, max_tilt_deg: float) -> str: ...

    @property
    def time(self) -> float: ...

    @property
    def frames_dropped(self) -> int: ...


def capture_tactile(world: World, camera: GelSightCamera) -> None:
    """Expose one tactile frame now, from the world's present contact state (the tip contact,
    the texture under it, the poses and the sliding velocity)."""
    contact = world.tip_contact()
    if contact is None or contact.other != "wall":
        camera.capture(world.time)
        return
    surface = world.surface_at(contact.point)
    tip, R_W_E = world.tip_pose()
    _, R_wall = world.wall_frame()
    camera.capture(world.time, contact, surface.texture, surface.local_m, R_W_E, R_wall, tip, world.tip_velocity())


@fast_init
@dataclass(frozen=True, slots=True)
class PlantTruth:
    """Ground truth at one instant (for the recorder and the metrics, never the stack).

    Attributes
    ----------
    state : VehicleState
        True state.
    push_n : float
        True normal force of the wall on the pad [N] (0 out of contact).
    shear_n : float
        True in-plane force of the wall on the pad [N].
    rotor_speed : (n,) ndarray
        Rotor speeds [rad/s].
    wall_gap_m : float
        Distance of the pad's apex in front of the wall face, along its normal [m] (negative:
        behind it, e.g. pressed in, or through a wall that gave way); NaN without a wall.
    push_peak_n : float
        The largest true push since the last ``truth()``, at every physics tick when
        ``sim.track_push_peaks`` (else ``push_n``) [N].
    """

    state: VehicleState
    push_n: float
    shear_n: float
    rotor_speed: np.ndarray
    wall_gap_m: float
    push_peak_n: float


class SimPlant:
    """The simulated plant (see module docstring).

    Parameters
    ----------
    config : aerotact.config.Config
    seed : int
    start_p : (3,) array_like
        CoM position at t = 0 [m].
    start_R : (3, 3) ndarray, optional
        Attitude at t = 0 (level when None).
    airborne : bool
        Rotors at hover speed at t = 0 (a flight that starts hovering) or stopped (on the floor).
    contact_sensors : bool
        Simulate the F/T sensor and the GelSight camera (contact missions); reference flights
        leave them out (nothing reads them, and a camera frame costs milliseconds).
    """

    def __init__(self, config, seed: int, start_p, start_R: np.ndarray | None = None, airborne: bool = False,
                 contact_sensors: bool = True):
        cfg = config
        self.config = cfg
        self.clock = Clock(cfg.world.physics_hz)
        self.dt = self.clock.dt
        self.command_divisor = self.clock.divisor(cfg.onboard.rate_hz, "controller (onboard.rate_hz)")
        seeds = np.random.SeedSequence(seed).spawn(6)
        rng_mocap, rng_imu, rng_ft, rng_wind, rng_cam = (np.random.default_rng(s) for s in seeds[:5])
        self.vehicle = vm = VehicleModel.from_config(cfg.vehicle)
        self.world = World(cfg.world, cfg.vehicle, tuple(np.asarray(start_p, dtype=float)), start_R,
                           rod_bending(cfg.realism, vm))
        g = cfg.world.gravity_m_s2
        self._alloc = Allocator(vm)
        omega0 = self._alloc.speeds(self._alloc.hover_thrusts(start_R, g)) if airborne else None
        self.motors = MotorModel(vm, omega0)
        self.mocap = MotionCapture(cfg.sensors.mocap, self.clock, rng_mocap)
        self.imu = Imu(cfg.sensors.imu, rng_imu)
        self.ft = self.camera = None
        p_face, R_wall = self.world.wall_frame()
        self.n_W = R_wall[:, 2]
        self._p_face = p_face if cfg.world.wall.enabled else None
        if contact_sensors:
            m_rod, _ = vm.rod_assembly()
            hover_w = float(np.mean(self._alloc.speeds(self._alloc.hover_thrusts(gravity=g))))
            self.ft = FtSensor(cfg.sensors.ft, m_rod, hover_w, vm.n_rotors, self.dt, rng_ft)
            self.camera = GelSightCamera(cfg.sensors.gelsight, cfg.sensors.tactile_camera, self.clock,
                                         seed=int(rng_cam.integers(2**31)))
        # wind along the wall face (sideways to a push)
        y_W = np.cross(self.n_W, [0.0, 0.0, 1.0])
        u_W = y_W / (np.linalg.norm(y_W) or 1.0)
        self.wind = Wind(cfg.disturbances, u_W, rng_wind)
        for f in cfg.faults:
            if f.kind == "stiff_wall" and f.size < 2 * self.dt:
                raise ValueError(f"faults: stiff_wall magnitude {f.size} s must be at least two physics steps "
                                 f"({2 * self.dt:.5f} s at world.physics_hz={cfg.world.physics_hz})")
        self.faults = FaultInjector(cfg.faults, seeds[5], self.n_W, u_W)
        self._truths: dict[int, TactileTruth] = {}
        self._mocap_div = self.mocap.divisor
        self._track_peaks = bool(cfg.sim.track_push_peaks) and contact_sensors
        self._peak = 0.0
        self._camera_div = 0 if self.camera is None else self.camera.divisor
        self._profile = np.zeros((self.command_divisor, vm.n_rotors))
        self._j = 0
        self._k = 0
        self.realism = (PlantRealism(self, np.random.SeedSequence(seed, spawn_key=(6,)))
                        if cfg.realism.profile != "ideal" else None)

    # ------------------------------------------------------------------ messages out

    def start(self) -> PlantStart:
        """The pose at t = 0 and the GelSight's no-contact reference frame."""
        ref = None if self.camera is None else self.camera.reference
        return PlantStart(self.world.vehicle_state(), ref)

    def sense(self, k: int, t: float) -> list[Message] | tuple:
        """The messages available at physics tick ``k`` (time ``t`` [s]), captured from the
        state the last step produced (an empty tuple on most ticks of a reference flight)."""
        w = self.world
        out: list[Message] = []
        if k % self._mocap_div == 0:
            self.mocap.capture_pose(*w.pose_views())
        if self.camera is not None:
            if k % self._camera_div == 0:
                capture_tactile(w, self.camera)
            for frame, truth in self.camera.poll(t):
                self._truths[frame.index] = truth
                out.append(frame)
        if self.ft is not None:
            out.append(self.ft.sample(*w.base_wrench_views(), self.motors.omega))
        if self.mocap.pending(t):
            out.extend(self.mocap.available(t))
        if k % self.command_divisor == 0:
            out.append(self.imu.read(w.imu()))
        if self.realism is not None:
            out = self.realism.messages(out, t)
        if self.faults and out:
            out = self.faults.messages(out)
        return out or ()

    def frame_truth(self, index: int) -> TactileTruth | None:
        """Ground truth of a tactile frame that was delivered (once: it is forgotten then)."""
        return self._truths.pop(index, None)

    # ------------------------------------------------------------------ commands in

    def apply(self, cmd) -> None:
        """Take the stack's command at a command tick (held for one command period)."""
        if isinstance(cmd, RotorThrustCommand):
            thrusts = np.asarray(cmd.thrusts, dtype=float)
        elif isinstance(cmd, WrenchCommand):
            w = np.asarray(cmd.wrench_B, dtype=float)
            if w.shape != (6,) or not np.all(np.isfinite(w)):
                raise ValueError(f"wrench command at t={cmd.t} s must be 6 finite numbers [N, N m], got {w.tolist()}")
            thrusts = self._alloc.allocate(w).thrusts
        elif isinstance(cmd, AttitudeThrustCommand):
            raise TypeError("the simulated plant flies rotor thrusts or a body wrench (onboard.output thrusts | "
                            "wrench); an attitude + thrust setpoint needs an autopilot's attitude loop")
        else:
            raise TypeError(f"the plant takes RotorThrustCommand or WrenchCommand, not {type(cmd).__name__}")
        n = self.vehicle.n_rotors
        if thrusts.shape != (n,) or not all_finite(thrusts):
            raise ValueError(f"rotor thrust command at t={cmd.t} s must be {n} finite thrusts [N], got "
                             f"{np.asarray(thrusts).tolist()}")
        real = self.realism
        if real is not None:
            thrusts = real.quantise(thrusts)
        delay = 0.0 if real is None else real.command_delay()
        self._profile = self.motors.command_period(thrusts, self.command_divisor, self.dt, delay)
        self._j = 0
        if self.faults:
            self.faults.update(cmd.t, self.world)
            scale = self.faults.thrust_scale(self.vehicle.n_rotors)
            if scale is not None:
                self._profile = self._profile * scale
        if real is not None:
            self._profile, force = real.period(self._profile, cmd.t, self.world)
            gust = self.faults.force_W() if self.faults else None
            self.world.set_disturbance(force if gust is None else force + gust)
        elif self.wind.active or self.faults:
            force = self.wind.update(self.command_divisor * self.dt) if self.wind.active else np.zeros(3)
            gust = self.faults.force_W() if self.faults else None
            self.world.set_disturbance(force if gust is None else force + gust)

    def advance(self) -> None:
        """Apply this tick's rotor thrusts and step the physics once."""
        j = self._j
        # a command holds its last thrusts when the next is late (a plant without commands)
        self.world.set_thrusts(self._profile[j if j < self.command_divisor else -1])
        self._j = j + 1
        self.world.step()
        if self._track_peaks:
            self._peak = max(self._peak, self._push())

    # ------------------------------------------------------------------ truth

    @property
    def time(self) -> float:
        return self.world.time

    def truth(self) -> PlantTruth:
        """True state and the true contact force on the pad along the wall normal."""
        w = self.world
        state = w.vehicle_state()
        tc = w.tip_contact()
        if tc is not None and tc.other == "wall":
            n_t = (state.R @ self.vehicle.R_B_E).T @ self.n_W
            push = -float(tc.force_E @ n_t)
            shear = norm(tc.force_E - (tc.force_E @ n_t) * n_t)
        else:
            push, shear = 0.0, 0.0
        gap = math.nan
        if self._p_face is not None:
            tip, _ = w.tip_pose()
            gap = -float(self.n_W @ (tip - self._p_face))
        peak = max(push, self._peak)
        self._peak = 0.0
        return PlantTruth(state, push, shear, self.motors.omega.copy(), gap, peak)

    def _push(self) -> float:
        """True push of the wall on the pad along its normal now [N] (0 out of contact)."""
        tc = self.world.tip_contact()
        if tc is None or tc.other != "wall":
            return 0.0
        n_t = (self.world.vehicle_state().R @ self.vehicle.R_B_E).T @ self.n_W
        return -float(tc.force_E @ n_t)

    def crash(self, p_ref: np.ndarray, max_err_m: float, max_tilt_deg: float) -> str:
        """Why the vehicle counts as crashed against the reference ``p_ref`` ("" when it does not)."""
        p, cos_tilt = self.world.position_and_tilt_cos()
        err = norm(p - p_ref)
        tilt = math.acos(max(-1.0, min(1.0, cos_tilt)))
        if not math.isfinite(err) or err > max_err_m:
            return f"position error {err:.2f} m"
        if tilt > math.radians(max_tilt_deg):
            return f"tilt {math.degrees(tilt):.0f} deg"
        return ""

    @property
    def frames_dropped(self) -> int:
        return 0 if self.camera is None else self.camera.dropped
