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


def _on_time(T, k_f, w_min, w_max, tol, omega, decay, w_cmd, thrusts):  # pragma: no cover - compiled
    """:meth:`MotorModel.command_thrusts` then :meth:`MotorModel.advance` without a delay, in one
    compiled call: the same IEEE operations element by element as the NumPy path (its
    ``sqrt(max(T, 0) / k_f)``, the clip to the speed limits, ``w_cmd + (w_0 - w_cmd) decay_k``
    and ``(k_f w) w``), so the same bits. ``decay`` (n_steps + 1, 1 or n) is the NumPy path's
    table. Writes the speed command into ``w_cmd`` (n,) and each step's thrust into ``thrusts``
    (n_steps, n); the speeds after the period go into ``omega``. Returns False, writing nothing
    into ``omega``, when a thrust is not finite or needs a speed beyond the limits (the caller
    raises the NumPy path's error)."""
    n = T.shape[0]
    for j in range(n):
        t = T[j]
        if not math.isfinite(t) or t < -1e-9:
            return False
        # (t > 0 else +0: NumPy's SIMD maximum(T, 0) keeps the +0 of a T of -0)
        w = math.sqrt((t if t > 0.0 else 0.0) / k_f)
        if w < w_min - tol or w > w_max + tol:
            return False
        w_cmd[j] = w_max if w > w_max else (w_min if w < w_min else w)
    n_steps = thrusts.shape[0]
    per_rotor = decay.shape[1] > 1
    for j in range(n):
        wc = w_cmd[j]
        dw = omega[j] - wc
        for k in range(n_steps + 1):
            w = wc + dw * decay[k, j if per_rotor else 0]
            if k < n_steps:
                thrusts[k, j] = k_f * w * w
            else:
                omega[j] = w
    return True


_on_time_c = jit.njit(_on_time)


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

    def command_period(self, thrusts: np.ndarray, n_steps: int, dt: float, delay_s: float = 0.0) -> np.ndarray:
        """:meth:`command_thrusts` then :meth:`advance`: the thrust of each step of the period
        that this command starts, (n_steps, n) [N]. One compiled call where numba loads and
        the command is on time (the same numbers as the two calls, which it stands in for)."""
        T = thrusts
        if (delay_s or not self.compiled or type(T) is not np.ndarray or T.dtype != np.float64
                or T.shape != self.omega.shape):
            self.command_thrusts(thrusts)
            return self.advance(n_steps, dt, delay_s)
        decay = self._decay(n_steps, dt)
        w_cmd = np.empty_like(self.omega)
        out = np.empty((n_steps, self.omega.shape[0]))
        omega = self.omega.copy()
        if not _on_time_c(T, self.k_f, self.omega_min, self.omega_max, 1e-6 * self.omega_max, omega, decay, w_cmd,
                          out):
            self.command_thrusts(thrusts)  # raises the error with the thrusts and the limits
            raise AssertionError("unreachable: the compiled check refused thrusts that command_thrusts took")
        self._omega_cmd_prev = self.omega_cmd
        self.omega_cmd = w_cmd
        self.omega = omega
        return out

    def _decay(self, n_steps: int, dt: float) -> np.ndarray:
        """exp(-k dt / tau) for k = 0 .. n_steps, (n_steps + 1, 1) or with a per-rotor tau (n_steps
        + 1, n) (the last row is the state after the period), kept per (n_steps, dt)."""
        key = (n_steps, dt)
        decay = self._decay_cache.get(key)
        if decay is None:
            decay = np.exp(-np.arange(n_steps + 1)[:, None] * dt / self.tau_s)
            self._decay_cache[key] = decay
        return decay

    def advance(self, n_steps: int, dt: float, delay_s: float = 0.0) -> np.ndarray:
        """Advance ``n_steps`` physics steps of ``dt`` seconds; return the thrust applied during
        each step, shape (n_steps, n) [N] (speed at the start of each step).

        ``delay_s`` [s], in [0, n_steps dt): the latest command takes effect this long into the
        period; the rotors follow the previous one until then.
        """
        if delay_s:
            return self._advance_late(n_steps, dt, delay_s)
        return self._follow(self.omega_cmd + (self.omega - self.omega_cmd) * self._decay(n_steps, dt))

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
