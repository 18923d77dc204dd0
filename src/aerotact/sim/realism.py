"""Realism profiles: how far the simulated plant is from an ideal one (``realism.profile``).

- ``ideal``: today's plant, bit for bit: the vehicle is its model, the wind is
  ``disturbances``' gusting drag (none by default), the sensors are ``sensors``'.
- ``lab``: a motion-capture lab's vehicle. Everything here is on the plant side; the stack
  keeps its nominal model and sees only its messages:

  - model error (``vehicle.tolerances``): each seed flies a physical vehicle drawn from
    the measurement tolerances (mass, inertia, CoM, payload masses, per-rotor thrust and
    drag coefficients, axis tilts, motor time constants);
  - air (``sim.turbulence``): Dryden turbulence at indoor intensities plus the mean wind
    ``disturbances.wind_mps``, through the airframe's quadratic drag and the rotors' linear
    drag (``sim.aero``); the ideal profile's Ornstein-Uhlenbeck gust is not used;
  - rotors (``sim.aero``): thrust fluctuation, battery sag;
  - the wall (``sim.aero``): the rotor wash's suction and unsteadiness near the wall;
  - the rod (``rod_bending``): the carbon tube bends between the F/T sensor and the pad;
  - timing: motion-capture dropouts and latency jitter, controller-period jitter (each
    command reaches the ESCs late by a random fraction of a period), ESC command quantisation.

Every magnitude with its source or its fit: docs/realism.md and configs/realism_lab.yaml.

Random numbers: child 6 of the run's ``SeedSequence`` (children 0-5 are the ideal plant's, so
the sensors draw the same noise in both profiles), then one generator per term.
"""

from __future__ import annotations

import collections
import math

import numpy as np
from pydantic import Field, field_validator

from aerotact import jit
from aerotact.configbase import BlockConfig
from aerotact.sim.aero import RotorAeroConfig, WallEffectConfig, rotor_drag_force
from aerotact.sim.turbulence import DrydenConfig
from aerotact.so3 import quat_to_R_c
from aerotact.types import MocapSample
from aerotact.vehicle.tolerances import ToleranceConfig

__all__ = ["PROFILES", "EXPERIMENT_LAYER", "RealismConfig", "TimingConfig", "RodConfig", "rod_bending",
           "PlantRealism"]

PROFILES: dict[str, str] = {
    "ideal": "the vehicle is its model; no air, no wall aerodynamics, ideal timing (today's numbers)",
    "lab": "a motion-capture lab: model error, Dryden air, rotor and wall aerodynamics, timing jitter",
}

# The experiments and the demo fly the lab unless a --config file or --realism says otherwise:
# their numbers are meant to be compared with the paper's real flights. A bare `fly` and
# ``Config()`` stay ideal (the reference numbers, the golden tests). The supervisor's
# unexplained-force limit is retuned with it, for every force source alike: the wall's
# recirculating wash in the lab reaches the ideal plant's 3 N (a rotor losing a third of its
# thrust) within a push; 8 N is one rotor's whole hover thrust (7.3 N) and a margin, so in the
# lab this monitor catches a rotor that stops, not one that weakens (docs/realism.md). In an ideal
# flight without faults the residual never comes near 3 N, so `--realism ideal` still gives
# the ideal numbers. The push limit must hold for 20 ms before the mission retreats: in the lab
# the wall's wash knocks the vehicle off a touch and it comes back faster than the touch speed,
# and the impact's transient (a few ms, the gel's 4 ms contact time constant) reaches the 15 N
# limit on the F/T while the push in force control stays near F_ref (docs/realism.md).
EXPERIMENT_LAYER = {"realism": {"profile": "lab"},
                    "onboard": {"supervisor": {"residual_max_n": 8.0}, "mission": {"max_force_hold_s": 0.02}}}


class TimingConfig(BlockConfig):
    """Timing imperfections of the lab profile."""

    mocap_dropout: float = Field(0.005, ge=0, le=0.5, description="Probability that a motion-capture fix is lost "
                                 "(marker occlusion; OptiTrack tracking in a clear volume loses well under 1 %).")
    mocap_jitter_s: float = Field(0.002, ge=0, le=0.05, description="Extra motion-capture latency, uniform in "
                                  "[0, this] [s] in whole physics ticks, order kept (network and host scheduling).")
    controller_jitter_s: float = Field(0.001, ge=0, le=0.01, description="The controller's command reaches the "
                                       "ESCs late by a uniform draw in [0, this] [s] each period (an onboard "
                                       "computer's scheduling; it must stay below one controller period).")
    esc_steps: int = Field(2000, ge=0, le=65536, description="ESC command resolution over the speed range (DShot: "
                           "2000 throttle steps; 0: not quantised).")


class RodConfig(BlockConfig):
    """The rod's bending between the F/T sensor and the pad (lab profile): the carbon tube as a
    cantilever, lumped into two hinges at the F/T point with its tip stiffness."""

    compliant: bool = Field(False, description="Bend the rod (two hinges at the F/T point, about the rod's "
                            "transverse axes); false: welded. Off in the lab: the bending itself does not change "
                            "a push (docs/realism.md), while the hinges make MuJoCo's pad contact, whose softness "
                            "scales with the mass behind it, creep along the wall.")
    modulus_gpa: float = Field(100.0, ge=20.0, le=300.0, description="Young's modulus of the tube along its axis "
                               "[GPa] (roll-wrapped carbon tubes: 70-135 GPa).")
    wall_m: float = Field(0.001, gt=0.0, le=0.005, description="Tube wall thickness [m] (the 20 mm tube's 65 g with "
                          "fittings: about 1 mm of carbon at 1600 kg/m^3).")
    damping_ratio: float = Field(0.02, ge=0.0, le=0.2, description="Damping of the first bending mode, fraction of "
                                 "critical (carbon laminates 0.5-2 %, plus the joints').")


def rod_bending(realism: RealismConfig, vehicle) -> tuple[float, float] | None:
    """Hinge stiffness [N m/rad] and damping [N m s/rad] that give the rod of ``vehicle``
    (a ``VehicleModel``) its cantilever tip stiffness ``3 E I / L^3``, or None for a welded rod.

    Lumped at the base, a hinge of stiffness ``k`` moves the tip ``F L^2 / k``; a cantilever
    ``F L^3 / (3 E I)``: so ``k = 3 E I / L``. The damping is ``2 zeta sqrt(k J)`` with ``J``
    the rod and GelSight's inertia about the F/T point.
    """
    rc = realism.rod
    if realism.profile == "ideal" or not rc.compliant:
        return None
    mc = vehicle.config.manipulator
    D, L = mc.rod_diameter_m, mc.rod_length_m
    if not 2 * rc.wall_m < D:
        raise ValueError(f"realism.rod.wall_m {rc.wall_m} m must be less than the tube's radius "
                         f"({D / 2} m, vehicle.manipulator.rod_diameter_m)")
    d = D - 2 * rc.wall_m
    I = math.pi / 64 * (D**4 - d**4)
    k = 3 * rc.modulus_gpa * 1e9 * I / L
    J = 0.0
    for part in vehicle.parts:
        if part.name in ("rod", "gelsight"):
            r = part.center_m - vehicle.ft_pos_m
            J += part.mass_kg * float(r @ r) + float(part.inertia_kgm2[1])
    return k, 2 * rc.damping_ratio * math.sqrt(k * J)


class RealismConfig(BlockConfig):
    """How real the simulated plant is (sim/realism.py): the profile and the lab's magnitudes."""

    profile: str = Field("ideal", description="ideal (the vehicle is its model, today's numbers) | lab (model "
                         "error, Dryden air, rotor and wall aerodynamics, timing; docs/realism.md). The experiments "
                         "and the demo fly lab unless told otherwise.")
    tolerances: ToleranceConfig = Field(default_factory=ToleranceConfig)
    air: DrydenConfig = Field(default_factory=DrydenConfig)
    rotors: RotorAeroConfig = Field(default_factory=RotorAeroConfig)
    wall: WallEffectConfig = Field(default_factory=WallEffectConfig)
    timing: TimingConfig = Field(default_factory=TimingConfig)
    rod: RodConfig = Field(default_factory=RodConfig)

    @field_validator("profile")
    @classmethod
    def _profile(cls, v: str) -> str:
        if v not in PROFILES:
            raise ValueError(f"unknown realism profile {v!r}; known: {', '.join(PROFILES)}")
        return v


def _quantise(thrusts, k_f, w_step, w_lo, w_hi):  # pragma: no cover - compiled
    """:meth:`PlantRealism.quantise` element by element (the same operations: bit for bit)."""
    out = np.empty(thrusts.shape[0])
    for i in range(thrusts.shape[0]):
        w = math.sqrt(max(thrusts[i], 0.0) / k_f)
        w = min(max(np.rint(w / w_step) * w_step, w_lo), w_hi)
        out[i] = k_f * w * w
    return out


def _period(profile, k_f_factor, frac, x, sag, qpos, qvel, wind_mean, gust_axes, gust, rho_cda, d_rot, mass_kg,
            hover_n, wall, r_B, p_face, n_W, d_min, radius, suction, axes, xi):  # pragma: no cover - compiled
    """:meth:`PlantRealism.period` in one compiled call, from the random terms already drawn
    (the thrust fluctuation ``x`` (n,), the gust ``gust`` (3,), the wall's ``xi`` (3,)): the
    scaled thrust profile (n_steps, n) [N] and the force W (3,) [N]. The profile and its mean
    are NumPy's operations (bit for bit); the force reads the state from MuJoCo's ``qpos`` and
    ``qvel`` and sums its small products in index order (NumPy's ``@`` is a BLAS product, with
    its own order and fused multiply-adds: the rounding level)."""
    n_steps, n = profile.shape
    out = np.empty((n_steps, n))
    mean = np.empty(n)
    for i in range(n):
        fac = k_f_factor[i] * (1.0 + frac * x[i]) * sag
        acc = 0.0
        for k in range(n_steps):
            v = profile[k, i] * fac
            out[k, i] = v
            acc = v if k == 0 else acc + v  # NumPy's mean over axis 0: the rows added in order
        mean[i] = acc / n_steps
    R = quat_to_R_c(qpos[3], qpos[4], qpos[5], qpos[6])  # so3.quat_to_R's products
    v_rel = np.empty(3)
    for a in range(3):
        v_rel[a] = qvel[a] - (wind_mean[a] + (gust_axes[a, 0] * gust[0] + gust_axes[a, 1] * gust[1]
                                               + gust_axes[a, 2] * gust[2]))
    total = 0.0
    for i in range(n):
        total += mean[i]
    speed = math.sqrt(v_rel[0] * v_rel[0] + v_rel[1] * v_rel[1] + v_rel[2] * v_rel[2])
    along = v_rel[0] * R[0, 2] + v_rel[1] * R[1, 2] + v_rel[2] * R[2, 2]
    drag = -mass_kg * d_rot * (total / hover_n)
    f = np.empty(3)
    for a in range(3):
        f[a] = -rho_cda * speed * v_rel[a] + drag * (v_rel[a] - along * R[a, 2])
    if wall:
        G = 0.0
        for i in range(n):
            dist = 0.0
            for a in range(3):
                r_a = qpos[a] + (r_B[i, 0] * R[a, 0] + r_B[i, 1] * R[a, 1] + r_B[i, 2] * R[a, 2])
                dist += (p_face[a] - r_a) * n_W[a]
            ratio = radius / max(dist, d_min)
            G += mean[i] * (ratio * ratio)
        for a in range(3):
            f[a] += G * (suction * n_W[a] + (axes[a, 0] * xi[0] + axes[a, 1] * xi[1] + axes[a, 2] * xi[2]))
    return out, f


_quantise_c = jit.njit(_quantise)
_period_c = jit.njit(_period)


class PlantRealism:
    """The lab profile's terms, hooked into a ``SimPlant`` (built after its world, motors and
    wind direction).

    Parameters
    ----------
    plant : SimPlant
    seed : numpy.random.SeedSequence
        Child 6 of the run's.
    """

    def __init__(self, plant, seed: np.random.SeedSequence):
        from aerotact.sim.aero import Lorentzian, WallEffect
        from aerotact.sim.turbulence import Dryden
        from aerotact.vehicle.tolerances import apply_model_error, draw_model_error

        cfg = plant.config
        rc = cfg.realism
        vm = plant.vehicle
        n = vm.n_rotors
        # a new term takes a new child (spawn keeps the earlier children as they were)
        r_model, r_air, r_rotor, r_wall, r_time, r_ctrl = (np.random.default_rng(s) for s in seed.spawn(6))
        self.config = rc
        self.error = draw_model_error(rc.tolerances, n, r_model)
        apply_model_error(plant.world, vm, self.error)
        plant.motors.tau_s = vm.config.rotors.motor_tau_s * self.error.tau_factor
        self.mass_kg = float(plant.world.subtree_mass())
        dt_cmd = plant.command_divisor * plant.dt
        self.dt = plant.dt
        d = cfg.disturbances
        self.wind_mean = d.wind_mps * plant.wind.direction
        self._rho_cda = 0.5 * d.air_density_kg_m3 * d.drag_area_m2
        self.dryden = Dryden(rc.air, d.wind_mps, dt_cmd, r_air)
        u = plant.wind.direction  # gust axes: along the mean wind (the wall face), across it, vertical
        self._gust_axes = np.stack([u, np.cross([0.0, 0.0, 1.0], u), [0.0, 0.0, 1.0]], axis=1)
        self._thrust_noise = Lorentzian(n, rc.rotors.thrust_noise_hz, dt_cmd, r_rotor)
        self.hover_thrust_n = self.mass_kg * cfg.world.gravity_m_s2
        self.wall = None
        if cfg.world.wall.enabled and (rc.wall.suction > 0 or rc.wall.unsteady > 0 or rc.wall.unsteady_normal > 0):
            p_face, _ = plant.world.wall_frame()
            self.wall = WallEffect(rc.wall, vm.rotor_pos_m, vm.config.rotors.rotor_radius_m, p_face, plant.n_W,
                                   dt_cmd, r_wall)
        self._rng_time = r_time
        rot = vm.config.rotors
        self._k_f = rot.k_f
        self._w_lim = (rot.omega_min_rad_s, rot.omega_max_rad_s)
        self._w_step = rot.omega_max_rad_s / rc.timing.esc_steps if rc.timing.esc_steps else 0.0
        self._jitter_ticks = int(round(rc.timing.mocap_jitter_s / plant.dt))
        self._held: collections.deque = collections.deque()
        self._timing_on = bool(rc.timing.mocap_dropout or self._jitter_ticks)
        self._last_release = -math.inf
        self._jitter_s = rc.timing.controller_jitter_s
        if self._jitter_s >= dt_cmd:
            raise ValueError(f"realism.timing.controller_jitter_s {self._jitter_s} s must be less than one controller "
                             f"period ({dt_cmd:.6g} s at onboard.rate_hz={cfg.onboard.rate_hz})")
        self._rng_ctrl = r_ctrl
        # the period's thrusts and force (``period``) and the ESC steps (``quantise``) by one
        # compiled call each where numba loads; False: the NumPy paths (the reference)
        self.compiled = _period_c is not None
        # the wall's arguments of the compiled period when there is no wall (its term is skipped)
        self._no_wall = (np.zeros((n, 3)), np.zeros(3), np.zeros(3), np.zeros((3, 3)), np.zeros(3), 0.0, 0.0, 0.0)

    # ------------------------------------------------------------------ commands and rotors

    def quantise(self, thrusts: np.ndarray) -> np.ndarray:
        """The thrusts the ESCs can command: rotor speeds on their steps [N]."""
        if not self._w_step:
            return thrusts
        if self.compiled:
            return _quantise_c(np.asarray(thrusts, dtype=float), self._k_f, self._w_step, *self._w_lim)
        w = np.sqrt(np.maximum(thrusts, 0.0) / self._k_f)
        w = np.minimum(np.maximum(np.round(w / self._w_step) * self._w_step, self._w_lim[0]), self._w_lim[1])
        return self._k_f * w * w

    def command_delay(self) -> float:
        """How late this period's command reaches the ESCs [s] (controller-period jitter)."""
        return float(self._rng_ctrl.uniform(0.0, self._jitter_s)) if self._jitter_s else 0.0

    def thrust_factors(self, t: float) -> np.ndarray:
        """Per-rotor factor on the model's thrust over the next command period: the rotor's
        own thrust coefficient, its fluctuation and the battery sag."""
        rc = self.config.rotors
        return self.error.k_f_factor * (1.0 + rc.thrust_noise_frac * self._thrust_noise.update()) * self._sag(t)

    def _sag(self, t: float) -> float:
        """The battery sag's factor on every rotor's thrust at time ``t`` [s]."""
        return max(0.0, 1.0 - self.config.rotors.battery_sag_per_s * t) ** 2

    def period(self, profile: np.ndarray, t: float, world) -> tuple[np.ndarray, np.ndarray]:
        """The next command period at time ``t`` [s]: the model's thrust profile (n_steps, n)
        [N] times :meth:`thrust_factors`, and :meth:`force_W` at its mean thrusts W [N]."""
        if not self.compiled:
            profile = profile * self.thrust_factors(t)
            return profile, self.force_W(world, profile.mean(axis=0))
        rc = self.config.rotors
        sag = self._sag(t)
        x = self._thrust_noise.update()
        gust = self.dryden.update()
        wall = self.wall
        if wall is None:
            r_B, p_face, n_W, axes, xi, d_min, radius, suction = self._no_wall
        else:
            r_B, p_face, n_W, axes = wall.r_B, wall.p_face, wall.n_W, wall._axes
            xi, d_min, radius, suction = wall._xi.update(), wall.d_min, wall.R, wall.c.suction
        d = world.data
        return _period_c(np.ascontiguousarray(profile, dtype=float), self.error.k_f_factor, rc.thrust_noise_frac,
                         x, sag, d.qpos, d.qvel, self.wind_mean, self._gust_axes, gust, self._rho_cda,
                         rc.rotor_drag_per_s, self.mass_kg, self.hover_thrust_n, wall is not None, r_B, p_face, n_W,
                         d_min, radius, suction, axes, xi)

    def force_W(self, world, thrusts: np.ndarray) -> np.ndarray:
        """The air's and the wall's force on the vehicle over the next period, W [N]."""
        s = world.vehicle_state()
        v_air = self.wind_mean + self._gust_axes @ self.dryden.update()
        v_rel = s.v - v_air
        total = float(np.sum(thrusts))
        f = -self._rho_cda * math.sqrt(float(v_rel @ v_rel)) * v_rel
        f = f + rotor_drag_force(self.config.rotors.rotor_drag_per_s, self.mass_kg, total / self.hover_thrust_n,
                                 s.R, v_rel)
        if self.wall is not None:
            f = f + self.wall.force_W(s.p, s.R, thrusts)
        return f

    # ------------------------------------------------------------------ messages

    def messages(self, out: list, t: float) -> list:
        """Motion-capture fixes as the lab's network delivers them: some lost, some late
        (later ones wait behind them: each stream stays in order)."""
        if not self._held and (not out or not self._timing_on):
            return out  # most ticks: nothing held, nothing new
        tc = self.config.timing
        if not (self._held or any(isinstance(m, MocapSample) for m in out)):
            return out
        kept = []
        for m in out:
            if not isinstance(m, MocapSample):
                kept.append(m)
                continue
            if tc.mocap_dropout and self._rng_time.random() < tc.mocap_dropout:
                continue
            extra = self._rng_time.integers(0, self._jitter_ticks + 1) * self.dt if self._jitter_ticks else 0.0
            self._last_release = max(self._last_release, m.t_available + extra)
            self._held.append((self._last_release, m))
        while self._held and self._held[0][0] <= t + 1e-9:
            release, m = self._held.popleft()
            kept.append(MocapSample(m.t_capture, release, m.p, m.R))
        return kept

    def describe(self) -> dict:
        """The physical vehicle drawn (for the flight's account)."""
        return {"profile": self.config.profile, "model_error": self.error.describe(), "mass_kg": self.mass_kg}
