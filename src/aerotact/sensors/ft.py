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
from pydantic import Field

from aerotact import jit
from aerotact.configbase import BlockConfig
from aerotact.types import BaseWrench

__all__ = ["FtConfig", "FtSensor"]


_TWO_PI = 2 * math.pi


class FtConfig(BlockConfig):
    """F/T sensor parameters (sources in the module docstring)."""

    force_noise_n: float = Field(0.05, ge=0, description="White force noise std per axis [N] (ATI Gamma "
                                 "SI-65-5 resolution 1/80 N, after its internal filter).")
    torque_noise_nm: float = Field(0.003, ge=0, description="White torque noise std per axis [N m] (resolution "
                                   "1/800 N m, after its internal filter).")
    vibration_m_s2: float = Field(5.0, ge=0, description="Rotor vibration acceleration at hover speed [m/s^2], felt "
                                  "through the rod's inertia (multirotor arms vibrate at 1-3 g; the rod base is "
                                  "mounted rigidly, undamped).")
    bias_walk_n_sqrt_s: float = Field(0.05, ge=0, description="Force bias random walk [N/sqrt(s)] (motor heat "
                                      "reaching the strain gauges; tared before take-off).")
    bias_walk_nm_sqrt_s: float = Field(0.002, ge=0, description="Torque bias random walk [N m/sqrt(s)].")


def _sample(phase, w, dt, vib, w_hover, dirs, m, force, torque, white, bias, k, f, q):  # pragma: no cover - compiled
    """One sample in one compiled call (:meth:`FtSensor.sample`): advances ``phase`` (n,) [rad]
    in place by ``w dt``, writes the (3,) force and torque into ``f`` and ``q``. The same
    operations as the Python path except the vibration's sum over the rotors, here in rotor order
    (NumPy's ``amp @ dirs`` is a BLAS product, whose order and fused multiply-adds are its own).
    The caller allocates ``f`` and ``q``: an array a compiled call returns costs ~0.6 us to hand
    back to Python (numba boxes it through its type's pickle), more than the call's arithmetic."""
    v0 = 0.0
    v1 = 0.0
    v2 = 0.0
    for i in range(phase.shape[0]):
        p = (phase[i] + w[i] * dt) % _TWO_PI
        phase[i] = p
        r = w[i] / w_hover
        a = vib * (r * r) * math.sin(p)
        v0 += a * dirs[i, 0]
        v1 += a * dirs[i, 1]
        v2 += a * dirs[i, 2]
    f[0] = force[0] + m * v0 + white[k, 0] + bias[k, 0]
    f[1] = force[1] + m * v1 + white[k, 1] + bias[k, 1]
    f[2] = force[2] + m * v2 + white[k, 2] + bias[k, 2]
    q[0] = torque[0] + white[k, 3] + bias[k, 3]
    q[1] = torque[1] + white[k, 4] + bias[k, 4]
    q[2] = torque[2] + white[k, 5] + bias[k, 5]


_sample_c = jit.njit(_sample)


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
        Owned by the sensor from here on (its noise is drawn in blocks, see ``read``).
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
        self._phase = rng.uniform(0, 2 * math.pi, n_rotors)  # per rotor [rad], advanced in place
        self.bias = np.zeros(6)
        self._sq_dt = math.sqrt(self.dt)
        c = config
        # Per-axis factors of the 12 standard normals of a sample: white noise (force, torque)
        # then bias increments (force, torque); the products are the ones the per-axis
        # formulas in the module docstring compute.
        self._white_std = np.array([c.force_noise_n] * 3 + [c.torque_noise_nm] * 3)
        self._walk_std = np.array([c.bias_walk_n_sqrt_s * self._sq_dt] * 3 + [c.bias_walk_nm_sqrt_s * self._sq_dt] * 3)
        # The normals are drawn a block of samples at a time: the same numbers as one draw
        # per sample (NumPy fills arrays from the stream in order), at a fraction of the
        # per-call cost at 1 kHz. The generator belongs to this sensor: anything else
        # drawing from it would see the stream advanced by up to a block.
        # Per block: the white noise of each sample and the bias after it (the walk summed in
        # sample order, as the per-sample += did: np.cumsum accumulates sequentially).
        self._white = np.empty((0, 6))
        self._bias_seq = np.empty((0, 6))
        self._white_l: list[list[float]] | None = None  # the block as Python floats (the Python path)
        self._bias_l: list[list[float]] | None = None
        self._k = 0
        # The rotor-speed factors of the vibration, kept while the speeds stay the same (the
        # motors change them once per command period, the sensor samples every physics tick).
        self._w_key: list | None = None
        # a sample by one compiled call (``_sample``) where numba loads; False: the Python path
        # (the reference; the vibration's sum differs at the rounding level, see ``_sample``)
        self.compiled = _sample_c is not None

    _BLOCK = 1024  # samples of noise drawn at once

    def read(self, truth: BaseWrench, rotor_speed_rad_s: np.ndarray) -> BaseWrench:
        """One sample from the true base wrench and the present rotor speeds."""
        return self.sample(truth.t, truth.force, truth.torque, rotor_speed_rad_s)

    def sample(self, t: float, force: np.ndarray, torque: np.ndarray, rotor_speed_rad_s: np.ndarray) -> BaseWrench:
        """:meth:`read` from the true force [N] and torque [N m] (3,) at time ``t`` [s] (F/T
        frame), which are only read: they may be views of the physics' buffers."""
        if self.compiled:
            k = self._next_noise()
            w, f, q = rotor_speed_rad_s, force, torque
            if type(w) is not np.ndarray or type(f) is not np.ndarray or type(q) is not np.ndarray:
                w, f, q = (np.asarray(a, dtype=float) for a in (w, f, q))
            f_out, q_out = np.empty(3), np.empty(3)
            _sample_c(self._phase, w, self.dt, self.config.vibration_m_s2, self.w_hover, self._dirs, self.m_rod, f, q,
                      self._white, self._bias_seq, k, f_out, q_out)
            return BaseWrench(t, f_out, q_out)
        return self._sample_python(t, force, torque, rotor_speed_rad_s)

    def _next_noise(self) -> int:
        """This sample's row of the noise block (a new block when it is used up); ``bias`` set to
        the bias after it."""
        k = self._k
        if k == len(self._white):
            self._draw_block()
            k = 0
        self._k = k + 1
        self.bias = self._bias_seq[k]
        return k

    def _draw_block(self) -> None:
        """The next ``_BLOCK`` samples' white noise and bias (see ``__init__``)."""
        noise = self._rng.normal(size=(self._BLOCK, 12))
        self._white = self._white_std * noise[:, :6]
        # bias random walk: b += sigma_walk sqrt(dt) n, sample after sample
        self._bias_seq = np.cumsum(np.vstack([self.bias, self._walk_std * noise[:, 6:12]]), axis=0)[1:]
        self._white_l = self._bias_l = None  # as Python floats when the Python path reads them

    def _sample_python(self, t: float, force: np.ndarray, torque: np.ndarray,
                       rotor_speed_rad_s: np.ndarray) -> BaseWrench:
        """:meth:`sample` in Python floats and NumPy (the reference of the compiled sample)."""
        w = np.asarray(rotor_speed_rad_s, dtype=float)
        key = w.tolist()
        if key != self._w_key:
            self._w_key = key
            self._w_dt = (w * self.dt).tolist()
            self._amp_w = self.config.vibration_m_s2 * (w / self.w_hover) ** 2
        # phase = (phase + w dt) mod 2 pi per rotor in Python floats (Python's float % is NumPy's
        # remainder: fmod, then the divisor added to a remainder of the other sign)
        phase = [(p + d) % _TWO_PI for p, d in zip(self._phase.tolist(), self._w_dt)]
        self._phase[:] = phase
        amp = self._amp_w * np.sin(self._phase)
        v0, v1, v2 = (amp @ self._dirs).tolist()
        k = self._next_noise()
        if self._white_l is None:
            self._white_l, self._bias_l = self._white.tolist(), self._bias_seq.tolist()
        # truth + m_rod a_vib + white + bias, axis by axis in Python floats: the same additions
        # in the same order as the (3,) array expressions, without their per-call cost at 1 kHz
        n0, n1, n2, n3, n4, n5 = self._white_l[k]
        b0, b1, b2, b3, b4, b5 = self._bias_l[k]
        f0, f1, f2 = force.tolist()
        q0, q1, q2 = torque.tolist()
        m = self.m_rod
        return BaseWrench(t, np.array([f0 + m * v0 + n0 + b0, f1 + m * v1 + n1 + b1, f2 + m * v2 + n2 + b2]),
                          np.array([q0 + n3 + b3, q1 + n4 + b4, q2 + n5 + b5]))
