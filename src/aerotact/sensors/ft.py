"""Base F/T sensor (ATI Gamma class) at the rod base, sampled at the physics rate.

Reading = true base wrench (what the vehicle exerts on the rod assembly, F/T frame = E axes:
z along the rod) + what a real sensor on a multirotor adds:

- white noise at the sensor's resolution (ATI Gamma SI-65-5: 1/80 N, 1/800 N m steps;
  we take 0.05 N and 0.003 N m rms per axis after its internal filter);
- airframe vibration at the rotor frequencies, felt by the rod's inertia: the rigid-body
  physics does not vibrate, so the sensor adds ``m_rod * a_vib`` with ``a_vib`` a sum over
  rotors of ``A (w_i / w_hover)^2 sin(phi_i)`` along fixed random directions (rotor
  imbalance forces grow with the square of the speed; ``A`` = 5 m/s^2 at hover: multirotor
  frames vibrate at 1-3 g on the arms, and the rod base is mounted rigidly, undamped);
- a slowly drifting bias (motor heat reaching the strain gauges): a random walk of
  0.05 N / sqrt(s) per force axis and 0.002 N m / sqrt(s) per torque axis from zero (the
  sensor is tared before take-off).

Each parameter is in ``FtConfig``; the physics provides the truth and the rotor speeds.
"""

from __future__ import annotations

import math

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from aerotact.types import BaseWrench

__all__ = ["FtConfig", "FtSensor"]


class FtConfig(BaseModel):
    """F/T sensor parameters (sources in the module docstring)."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    force_noise_n: float = Field(0.05, ge=0, description="White force noise std per axis.")
    torque_noise_nm: float = Field(0.003, ge=0, description="White torque noise std per axis.")
    vibration_m_s2: float = Field(5.0, ge=0, description="Rotor vibration acceleration at hover speed.")
    bias_walk_n_sqrt_s: float = Field(0.05, ge=0, description="Force bias random walk.")
    bias_walk_nm_sqrt_s: float = Field(0.002, ge=0, description="Torque bias random walk.")


class FtSensor:
    """Simulated F/T sensor.

    Parameters
    ----------
    config : FtConfig
    rod_mass_kg : float
        Mass of what hangs on the sensor (rod and GelSight), for the vibration force.
    hover_speed_rad_s : float
        Rotor speed at hover (vibration amplitude reference).
    n_rotors : int
    dt : float
        Sample period [s] (the physics step).
    rng : numpy.random.Generator
    """

    def __init__(
        self,
        config: FtConfig,
        rod_mass_kg: float,
        hover_speed_rad_s: float,
        n_rotors: int,
        dt: float,
        rng: np.random.Generator,
    ):
        self.config = config
        self.m_rod = float(rod_mass_kg)
        self.w_hover = float(hover_speed_rad_s)
        self.dt = float(dt)
        self._rng = rng
        d = rng.normal(size=(n_rotors, 3))
        self._dirs = d / np.linalg.norm(d, axis=1, keepdims=True)
        self._phase = rng.uniform(0, 2 * math.pi, n_rotors)
        self.bias = np.zeros(6)
        self._sq_dt = math.sqrt(self.dt)

    def read(self, truth: BaseWrench, rotor_speed_rad_s: np.ndarray) -> BaseWrench:
        """One sample from the true base wrench and the present rotor speeds."""
        c = self.config
        w = np.asarray(rotor_speed_rad_s, dtype=float)
        self._phase = (self._phase + w * self.dt) % (2 * math.pi)
        amp = c.vibration_m_s2 * (w / self.w_hover) ** 2 * np.sin(self._phase)
        f_vib = self.m_rod * (amp @ self._dirs)
        n = self._rng.normal(size=12)
        self.bias[:3] += c.bias_walk_n_sqrt_s * self._sq_dt * n[6:9]
        self.bias[3:] += c.bias_walk_nm_sqrt_s * self._sq_dt * n[9:12]
        force = truth.force + f_vib + c.force_noise_n * n[:3] + self.bias[:3]
        torque = truth.torque + c.torque_noise_nm * n[3:6] + self.bias[3:]
        return BaseWrench(truth.t, force, torque)
