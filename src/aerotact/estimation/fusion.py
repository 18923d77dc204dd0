"""The paper's contact-force fusion (Sec. III-C): a Kalman filter on the contact force.

State ``F_c`` (3) [N], the force the surface exerts on the tip, frame E; optionally one
sensor's bias ``b`` (3) [N]: the tactile bias (sensor wear, ageing, the rig-to-flight
mounting difference) or the F/T bias (thermal drift). Both at once are not observable
(only their difference is), so the filter refuses that.

    process:      F_c' = 0 (+ white noise q_F),      b' = 0 (+ white noise q_b)
    measurements: F_ft  = F_c [+ b_ft] + n_ft        (F/T, compensated, controller rate)
                  F_tac = F_c [+ b_tac] + n_tac      (tactile, 30 Hz, one frame late)

Asynchronous updates at each sensor's rate. The tactile measurement describes the contact at
its capture time, about one frame (33 ms) before it arrives: the filter keeps the F/T
measurements of the last half second and, when a tactile frame arrives, goes back to the
state at its capture time, fuses it there, and re-applies the F/T measurements that came
after (buffer and re-apply, exact for a linear filter). A missing or non-finite measurement
skips its update and is counted. With ``adaptive_tactile`` the tactile noise of each update
is the estimator's own uncertainty (e.g. the kNN neighbour spread) instead of a constant.
"""

from __future__ import annotations

import bisect
from dataclasses import dataclass

import numpy as np

from aerotact.estimation.kalman import KalmanFilter

__all__ = ["FusionConfig", "ContactForceFilter"]


@dataclass(frozen=True)
class FusionConfig:
    """Noise model of the fusion filter.

    Attributes
    ----------
    q_force_n_sqrt_s : float
        Process noise of the contact force (how fast it may change) [N / sqrt(s)].
    sigma_ft_n : float
        F/T measurement noise std per axis after compensation (white noise and vibration) [N].
    sigma_tac_n : tuple of 3 float
        Tactile measurement noise std per axis of E [N] (the estimator's test RMSE).
    tactile_bias : bool
        Estimate a tactile bias.
    ft_bias : bool
        Estimate an F/T bias instead (exclusive with ``tactile_bias``).
    q_bias_n_sqrt_s : float
        Bias random walk [N / sqrt(s)].
    sigma_bias0_n : float
        Prior std of the bias [N].
    adaptive_tactile : bool
        Use the per-frame tactile uncertainty as its noise (never below ``sigma_tac_floor_n``).
    sigma_tac_floor_n : float
    history_s : float
        How long F/T measurements are kept for re-application [s].
    """

    q_force_n_sqrt_s: float = 20.0
    sigma_ft_n: float = 0.6
    sigma_tac_n: tuple[float, float, float] = (0.7, 0.7, 2.1)
    tactile_bias: bool = False
    ft_bias: bool = False
    q_bias_n_sqrt_s: float = 0.05
    sigma_bias0_n: float = 1.0
    adaptive_tactile: bool = False
    sigma_tac_floor_n: float = 0.2
    history_s: float = 0.5


class ContactForceFilter:
    """Asynchronous KF fusing F/T and tactile contact-force measurements (see module doc).

    Parameters
    ----------
    config : FusionConfig
    use_ft, use_tactile : bool
        Which measurements to fuse (single-sensor filters are the same filter with one).
    t0 : float
        Start time [s].
    """

    def __init__(self, config: FusionConfig, use_ft: bool = True, use_tactile: bool = True, t0: float = 0.0):
        if not (use_ft or use_tactile):
            raise ValueError("the filter needs at least one of use_ft, use_tactile")
        self.config = config
        self.use_ft, self.use_tactile = use_ft, use_tactile
        if config.tactile_bias and config.ft_bias:
            raise ValueError("tactile_bias and ft_bias together are not observable; choose one")
        both = use_tactile and use_ft
        self.bias_of = "tactile" if (config.tactile_bias and both) else ("ft" if (config.ft_bias and both) else "")
        n = 6 if self.bias_of else 3
        P0 = np.diag([25.0] * 3 + [config.sigma_bias0_n**2] * (n - 3))
        # Process noise per second, diag(q_F^2 I, q_b^2 I): Q = Q_rate dt.
        self._Q_rate = np.diag([config.q_force_n_sqrt_s**2] * 3 + [config.q_bias_n_sqrt_s**2] * (n - 3))
        self.kf = KalmanFilter(np.zeros(n), P0)
        self.t = t0
        self.n = n
        I, Z = np.eye(3), np.zeros((3, 3))
        self._H_ft = np.hstack([I, I if self.bias_of == "ft" else Z])[:, :n]
        self._H_tac = np.hstack([I, I if self.bias_of == "tactile" else Z])[:, :n]
        self._R_ft = config.sigma_ft_n**2 * np.eye(3)
        self._R_tac = np.diag(np.square(config.sigma_tac_n))
        # Recent F/T updates: (t, z, x after, P after, filter time after).
        self._log: list[tuple[float, np.ndarray, np.ndarray, np.ndarray, float]] = []
        self.skipped = {"ft": 0, "tactile": 0}
        self.updates = {"ft": 0, "tactile": 0}
        self.late_tactile = 0

    # ---------------------------------------------------------------- core steps

    def _predict_to(self, t: float) -> None:
        dt = t - self.t
        if dt <= 0:
            return
        # F = I (constant force and bias), Q = diag(q) dt (the same products as
        # np.diag(q * dt): zeros off the diagonal)
        self.kf.P = self.kf.P + self._Q_rate * dt
        self.t = t

    def _ft_update(self, z: np.ndarray) -> None:
        self.kf.update(z, self._H_ft, self._R_ft)

    # ---------------------------------------------------------------- public API

    def update_ft(self, t: float, force_E: np.ndarray | None) -> None:
        """Fuse an F/T contact-force measurement taken at ``t`` (None or non-finite: skip)."""
        if not self.use_ft:
            return
        if force_E is None or not np.isfinite(force_E).all():
            self.skipped["ft"] += 1
            self._predict_to(t)
            return
        self._apply_ft(t, np.asarray(force_E, dtype=float))
        self.updates["ft"] += 1
        self._trim(t)

    def _apply_ft(self, t: float, z: np.ndarray) -> None:
        self._predict_to(t)
        self._ft_update(z)
        # The state after this update, for re-application of later tactile frames.
        self._log.append((t, z, self.kf.x.copy(), self.kf.P.copy(), self.t))

    def update_tactile(self, t_capture: float, t_now: float, force_E: np.ndarray | None,
                       std_E: np.ndarray | None = None) -> None:
        """Fuse a tactile measurement of the contact at ``t_capture``, arriving at ``t_now``."""
        if not self.use_tactile:
            return
        if force_E is None or not np.all(np.isfinite(force_E)):
            self.skipped["tactile"] += 1
            self._predict_to(t_now)
            return
        c = self.config
        R = self._R_tac
        if c.adaptive_tactile and std_E is not None and np.all(np.isfinite(std_E)):
            R = np.diag(np.maximum(np.asarray(std_E, dtype=float), c.sigma_tac_floor_n) ** 2)
        z = np.asarray(force_E, dtype=float)
        # F/T updates after the capture time are undone, the tactile frame is fused at its
        # capture time, and those F/T measurements are applied again.
        i = bisect.bisect_right([e[0] for e in self._log], t_capture)
        replay = [(e[0], e[1]) for e in self._log[i:]]
        if replay and i > 0:
            _, _, x, P, t_state = self._log[i - 1]
            self.kf.x, self.kf.P, self.t = x.copy(), P.copy(), t_state
            del self._log[i:]
            self.late_tactile += 1
        elif replay:
            replay = []  # the capture is older than the history: fuse it now (approximate)
        self._predict_to(t_capture)
        self.kf.update(z, self._H_tac, R)
        self.updates["tactile"] += 1
        for t_m, z_m in replay:
            self._apply_ft(t_m, z_m)
        self._predict_to(t_now)

    def _trim(self, t: float) -> None:
        keep = t - self.config.history_s
        k = 0
        while k < len(self._log) - 1 and self._log[k][0] < keep:
            k += 1
        if k:
            del self._log[:k]

    def estimate(self) -> np.ndarray:
        """Contact force estimate in E [N] (the process model is constant: no prediction)."""
        return self.kf.x[:3].copy()

    @property
    def bias(self) -> np.ndarray:
        return self.kf.x[3:6].copy() if self.n == 6 else np.zeros(3)

    @property
    def force_std(self) -> np.ndarray:
        return np.sqrt(np.diag(self.kf.P)[:3])
