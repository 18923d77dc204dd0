"""Motor model: first-order lag on rotor speed; thrust ``k_f w^2``; drag torque ``k_m T``.

``dw/dt = (w_cmd - w) / tau``. Between two controller updates the command is constant, so the
speed follows the exact exponential ``w_k = w_cmd + (w_0 - w_cmd) exp(-k dt / tau)``; we
evaluate it for all physics substeps of one control period at once. A command that reaches the
ESCs late (``advance(..., delay_s)``, the lab's controller-period jitter) leaves the rotors
following the previous command until then, on the same exponential. The drag torque about each
thrust axis, ``-k_m s_i T_i``, is applied by the world (its actuator gear), from the thrust.
"""

from __future__ import annotations

import math

import numpy as np

from aerotact import jit
from aerotact.smallvec import all_finite, min_max
from aerotact.vehicle.params import VehicleModel

__all__ = ["MotorModel"]


def _late(omega, w_prev, w_cmd, tau, n_steps, dt, delay, k_f, thrusts):  # pragma: no cover - compiled
    """:meth:`MotorModel._advance_late` in one compiled call: writes the thrust of each step
    into ``thrusts`` (n_steps, n) [N] and returns the speeds after the period (n,) [rad/s]. The
    same operations element by element as the NumPy path, with the exponentials of the
    compiled runtime (NumPy's ``exp`` may differ in the last bit on some machines)."""
    n = omega.shape[0]
    after = np.empty(n)
    for j in range(n):
        w0 = omega[j]
        wp = w_prev[j]
        wc = w_cmd[j]
        ta = tau[j]
        w_d = wp + (w0 - wp) * math.exp(-delay / ta)
        for k in range(n_steps + 1):
            t = k * dt
            if t < delay:
                w = wp + (w0 - wp) * math.exp(-t / ta)
            else:
                w = wc + (w_d - wc) * math.exp(-max(t - delay, 0.0) / ta)
            if k < n_steps:
                thrusts[k, j] = k_f * w * w
            else:
                after[j] = w
    return after


_late_c = jit.njit(_late)


class MotorModel:
    """Rotor-speed dynamics of all rotors.

    Parameters
    ----------
    model : VehicleModel
    omega0 : (n,) array_like, optional
        Initial rotor speeds [rad/s] (default: stopped).
    """

    def __init__(self, model: VehicleModel, omega0: np.ndarray | None = None):
        rc = model.config.rotors
        self.k_f = rc.k_f
        self.tau_s = rc.motor_tau_s
        self.omega_min = rc.omega_min_rad_s
        self.omega_max = rc.omega_max_rad_s
        n = model.n_rotors
        self.omega = np.zeros(n) if omega0 is None else np.array(omega0, dtype=float)
        if self.omega.shape != (n,):
            raise ValueError(f"omega0 must have shape ({n},), got {self.omega.shape}")
        self.omega_cmd = self.omega.copy()
        self._omega_cmd_prev = self.omega_cmd
        self._decay_cache: dict[tuple[int, float], np.ndarray] = {}
        # a late command's period by one compiled call (``_late``) where numba loads; False: the
        # NumPy path (the reference)
        self.compiled = _late_c is not None

    def command_thrusts(self, thrusts: np.ndarray) -> None:
        """Set the speed command from desired thrusts [N] (``w_cmd = sqrt(T / k_f)``).

        Raises ValueError for non-finite thrusts or thrusts outside the speed limits: the
        allocator is responsible for bounds, the motor does not silently clip them.
        """
        T = np.asarray(thrusts, dtype=float)
        if T.shape != self.omega.shape or not all_finite(T):
            raise ValueError(f"thrusts must be a finite array of shape {self.omega.shape}, got {T}")
        w = np.sqrt(np.maximum(T, 0.0) / self.k_f)
        tol = 1e-6 * self.omega_max
        (w_lo, w_hi), (T_lo, _) = min_max(w), min_max(T)
        if T_lo < -1e-9 or w_lo < self.omega_min - tol or w_hi > self.omega_max + tol:
            raise ValueError(
                f"thrusts {np.round(T, 4).tolist()} N need rotor speeds outside "
                f"[{self.omega_min}, {self.omega_max}] rad/s"
            )
        if w_lo < self.omega_min or w_hi > self.omega_max:
            w = np.minimum(np.maximum(w, self.omega_min), self.omega_max)
        self._omega_cmd_prev = self.omega_cmd
        self.omega_cmd = w

    def advance(self, n_steps: int, dt: float, delay_s: float = 0.0) -> np.ndarray:
        """Advance ``n_steps`` physics steps of ``dt`` seconds; return the thrust applied during
        each step, shape (n_steps, n) [N] (speed at the start of each step).

        ``delay_s`` [s], in [0, n_steps dt): the latest command takes effect this long into the
        period; the rotors follow the previous one until then.
        """
        if delay_s:
            return self._advance_late(n_steps, dt, delay_s)
        key = (n_steps, dt)
        decay = self._decay_cache.get(key)
        if decay is None:
            # exp(-k dt / tau) for k = 0 .. n_steps (the last row is the state after the period)
            decay = np.exp(-np.arange(n_steps + 1)[:, None] * dt / self.tau_s)
            self._decay_cache[key] = decay
        return self._follow(self.omega_cmd + (self.omega - self.omega_cmd) * decay)

    def _advance_late(self, n_steps: int, dt: float, delay_s: float) -> np.ndarray:
        if not (0.0 < delay_s < n_steps * dt):
            raise ValueError(f"command delay {delay_s!r} s must lie in [0, {n_steps * dt:.6g}) s (one command period)")
        if self.compiled:
            tau = self.tau_s  # (n,) per rotor in the lab profile (its model error), else one number
            if type(tau) is not np.ndarray or tau.shape != self.omega.shape:
                tau = np.full(self.omega.shape, tau, dtype=float)
            thrusts = np.empty((n_steps, self.omega.shape[0]))
            self.omega = _late_c(self.omega, self._omega_cmd_prev, self.omega_cmd, tau, n_steps, float(dt),
                                 float(delay_s), self.k_f, thrusts)
            return thrusts
        t = np.arange(n_steps + 1)[:, None] * dt
        w_prev, w_cmd = self._omega_cmd_prev, self.omega_cmd
        w_old = w_prev + (self.omega - w_prev) * np.exp(-t / self.tau_s)
        w_d = w_prev + (self.omega - w_prev) * np.exp(-delay_s / self.tau_s)  # the speed when it arrives
        w_new = w_cmd + (w_d - w_cmd) * np.exp(-np.maximum(t - delay_s, 0.0) / self.tau_s)
        return self._follow(np.where(t < delay_s, w_old, w_new))

    def _follow(self, w: np.ndarray) -> np.ndarray:
        """Take the speeds ``w`` (n_steps + 1, n) of a period: the last is the state after it;
        return the thrust of each step [N]."""
        self.omega = w[-1].copy()
        ws = w[:-1]
        return self.k_f * ws * ws

    @property
    def thrusts(self) -> np.ndarray:
        """Present thrust of each rotor [N]."""
        return self.k_f * self.omega * self.omega
