"""The paper's contact-force fusion (Sec. III-C): a Kalman filter on the contact force.

State ``F_c`` (3) [N], the force the surface exerts on the tip, frame E; optionally (beyond
the paper) the bias of each sensor since the contact began: ``b_ft`` (3), the F/T's thermal
drift since its last tare, and ``b_tac`` (3), the tactile estimator's offset in this contact
(sensor wear and ageing, the rig-to-flight mounting difference, a contact unlike the
calibration's).

    process:      F_c' = 0 (+ white noise q_F),   b_ft' = 0 (+ q_ft),   b_tac' = 0 (+ q_tac)
    measurements: F_ft  = F_c [+ b_ft]  + n_ft       (F/T, tared, compensated, controller rate)
                  F_tac = F_c [+ b_tac] + n_tac      (tactile, 30 Hz, one frame late; the
                                                      offset only while in contact)

Two biased sensors alone make only the difference of their biases observable. What
separates them here is what is known of each when a contact begins (``start_contact``): the
F/T was tared against the free flight just before (``estimation.contact_force.FtTare``), so
its bias starts near zero with the tare's uncertainty and then random-walks at the sensor's
known rate; the tactile offset of a new contact is unknown (prior ``sigma_tac_bias0_n``) but
steady (a much slower walk). In the first second of a contact the filter reads the tactile
offset off the fresh F/T; from then on the tactile stream, drift-free, tells the F/T's
drift. With only one of the two states the filter takes the whole difference for that
sensor's bias.

Asynchronous updates at each sensor's rate. The tactile measurement describes the contact at
its capture time, about one frame (33 ms) before it arrives: the filter keeps the
measurements of the last half second and, when a tactile frame arrives, goes back to the
state at its capture time, fuses it there, and re-applies the measurements (F/T and earlier
tactile) that came after (buffer and re-apply, exact for a linear filter). A missing or non-finite measurement
skips its update and is counted.

The tactile noise ``R_tac`` (``tactile_noise``): ``calibration``, the estimator's test RMSE
on the rig (the paper's choice; it also holds the spread of offsets from press to press,
which the ``b_tac`` state now models); ``estimator``, each frame's own uncertainty (the kNN
neighbour spread, the MLP ensemble spread); or ``jitter``, the white part measured on the
stream itself in this contact: half the mean square of frame-to-frame differences over the
last ``jitter_frames`` frames (a difference-based variance estimator: a slow offset cancels
in the differences, only the frame noise and the true force's own change stay).
"""

from __future__ import annotations

import bisect
import math
from collections import deque
from typing import Literal, get_args

import numpy as np
from pydantic import Field, field_validator

from aerotact.configbase import BlockConfig
from aerotact.estimation.kalman import KalmanFilter, _predict_joseph_c
from aerotact.smallvec import all_finite

__all__ = ["FusionConfig", "ContactForceFilter", "BIAS_STATES", "TACTILE_NOISE"]



class FusionConfig(BlockConfig):
    """Noise model of the fusion filter. The defaults are our filter (both bias states, the
    tactile noise measured in the contact); ``FusionConfig.paper()`` is the paper's. Fields
    left null are derived from the sensor and force models (``aerotact.onboard.derive``); a
    filter built on its own needs them given."""

    q_force_n_sqrt_s: float = Field(
        3.0, ge=0, description="Process noise of the contact force [N/sqrt(s)]: with the F/T alone the filter's "
        "time constant is sigma_ft sqrt(dt) / q (12 ms at 3): quick enough for the touch, slow enough to smooth "
        "the rotor vibration; at 20 it passed the vibration through (docs/force_control.md, the ablation).")
    sigma_ft_n: float | None = Field(
        None, gt=0, description="F/T measurement noise std per axis after compensation [N]; null: from the F/T "
        "sensor model (white noise over one controller period and the rotor vibration).")
    sigma_tac_n: tuple[float, float, float] | None = Field(
        None, description="Tactile measurement noise std per axis of E [N]; null: the force model's test RMSE "
        "(stored in its file), or 0.7, 0.7, 2.1 N (the paper-sized kNN's) for a model without one.")
    bias_states: Literal["none", "ft", "tactile", "both"] = Field(
        "both", description="Bias states beside F_c: ft (the F/T's drift since its tare), tactile (the tactile "
        "offset of this contact), both, or none (the paper's filter).")
    q_ft_bias_n_sqrt_s: float | None = Field(
        None, ge=0, description="Random walk of the F/T bias state [N/sqrt(s)]; null: the F/T sensor model's "
        "drift (sensors.ft.bias_walk_n_sqrt_s).")
    sigma_ft_bias0_n: float = Field(1.0, ge=0, description="Prior std of the F/T bias before the first tare [N].")
    q_tac_bias_n_sqrt_s: float = Field(
        0.005, ge=0, description="Random walk of the tactile offset [N/sqrt(s)]: slow, the offset of a steady "
        "contact is steady.")
    sigma_tac_bias0_n: float = Field(1.0, ge=0, description="Prior std of the tactile offset at each contact [N].")
    tactile_noise: Literal["calibration", "estimator", "jitter"] = Field(
        "jitter", description="R_tac: calibration (the test RMSE, the paper's), estimator (each frame's own "
        "spread) or jitter (measured on the stream in this contact); module docstring.")
    sigma_tac_floor_n: float = Field(
        0.05, gt=0, description="Floor of the tactile noise [N] (0 would make the filter trust two identical "
        "frames absolutely).")
    jitter_frames: int = Field(
        30, ge=10, description="Window of the jitter estimate [frames] (it needs 11 frames of the contact first, "
        "10 differences; until then sigma_tac_n).")
    history_s: float = Field(0.5, ge=0, description="How long measurements are kept for re-application [s] "
                             "(15 frames; a tactile frame is one frame late).")

    @field_validator("sigma_tac_n")
    @classmethod
    def _sigma_tac(cls, v):
        if v is not None and not all(math.isfinite(x) and x > 0 for x in v):
            raise ValueError(f"sigma_tac_n={v} must be three finite values > 0 [N]")
        return v

    @classmethod
    def paper(cls, **kw) -> FusionConfig:
        """The paper's filter: no bias states, the tactile noise from the calibration (with
        our q_F of 3 N/sqrt(s); the paper gives none, ours used 20 before)."""
        return cls(**{"bias_states": "none", "tactile_noise": "calibration", **kw})

    @property
    def ft_bias(self) -> bool:
        """Whether the F/T bias state is asked for."""
        return self.bias_states in ("ft", "both")

    @property
    def tactile_bias(self) -> bool:
        """Whether the tactile offset state is asked for."""
        return self.bias_states in ("tactile", "both")


BIAS_STATES: tuple[str, ...] = get_args(FusionConfig.model_fields["bias_states"].annotation)
TACTILE_NOISE: tuple[str, ...] = get_args(FusionConfig.model_fields["tactile_noise"].annotation)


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
        unset = [k for k in ("sigma_ft_n", "sigma_tac_n", "q_ft_bias_n_sqrt_s") if getattr(config, k) is None]
        if unset:
            raise ValueError(f"FusionConfig fields {unset} are null: they are derived from the sensor and force "
                             "models by aerotact.onboard.derive; give them to build a filter on its own")
        self.config = config
        self.use_ft, self.use_tactile = use_ft, use_tactile
        both = use_tactile and use_ft
        # Bias states only where the other sensor can tell them (a single sensor's bias is
        # not observable from its own stream).
        self.has_ft_bias = bool(config.ft_bias and both)
        self.has_tac_bias = bool(config.tactile_bias and both)
        n = 3
        self._i_ft = self._i_tac = None
        diag_P0, diag_q = [25.0] * 3, [config.q_force_n_sqrt_s**2] * 3
        if self.has_ft_bias:
            self._i_ft = slice(n, n + 3)
            n += 3
            diag_P0 += [config.sigma_ft_bias0_n**2] * 3
            diag_q += [config.q_ft_bias_n_sqrt_s**2] * 3
        if self.has_tac_bias:
            self._i_tac = slice(n, n + 3)
            n += 3
            diag_P0 += [config.sigma_tac_bias0_n**2] * 3
            diag_q += [config.q_tac_bias_n_sqrt_s**2] * 3
        # Process noise per second, diag(q_F^2 I, q_ft^2 I, q_tac^2 I): Q = Q_rate dt.
        self._Q_rate = np.diag(diag_q)
        self.kf = KalmanFilter(np.zeros(n), np.diag(diag_P0))
        self.t = t0
        self.n = n
        I = np.eye(3)
        self._H_ft = np.zeros((3, n))
        self._H_ft[:, :3] = I
        if self._i_ft is not None:
            self._H_ft[:, self._i_ft] = I
        # Tactile in contact (with its offset) and out of contact (no offset: no marker motion).
        self._H_tac_free = np.zeros((3, n))
        self._H_tac_free[:, :3] = I
        self._H_tac = self._H_tac_free.copy()
        if self._i_tac is not None:
            self._H_tac[:, self._i_tac] = I
        self._R_ft = config.sigma_ft_n**2 * np.eye(3)
        self._R_tac = np.diag(np.square(config.sigma_tac_n))
        self.contacts = 0
        self._jit_last: np.ndarray | None = None
        self._jit_d2: deque[np.ndarray] = deque(maxlen=config.jitter_frames)
        # Recent measurement updates (F/T and tactile), in the order of their times:
        # (t, z, H, R, x after, P after, filter time after).
        self._log: list[tuple] = []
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

    # ---------------------------------------------------------------- public API

    def update_ft(self, t: float, force_E: np.ndarray | None) -> None:
        """Fuse an F/T contact-force measurement taken at ``t`` (None or non-finite: skip)."""
        if not self.use_ft:
            return
        if force_E is None or not all_finite(np.asarray(force_E, dtype=float)):
            self.skipped["ft"] += 1
            self._predict_to(t)
            return
        self._apply_ft(t, np.asarray(force_E, dtype=float))
        self.updates["ft"] += 1
        self._trim(t)

    def _apply_ft(self, t: float, z: np.ndarray) -> None:
        self._apply(t, z, self._H_ft, self._R_ft)

    def _apply(self, t: float, z: np.ndarray, H: np.ndarray, R: np.ndarray) -> None:
        """Predict to ``t``, fuse ``z = H x + v, v ~ N(0, R)``, and log it with the state after
        it (for re-application when an older tactile frame arrives)."""
        kf = self.kf
        if kf.compiled and _predict_joseph_c is not None and z.shape == (3,) and R.shape == (3, 3):
            # The prediction and the update in one compiled call (the same arithmetic; ~18,600
            # a push flight): its x and P are fresh arrays that nothing writes into in place
            # but start_contact, which drops the log, so the log keeps them without copies.
            dt = t - self.t
            x, P, ok = _predict_joseph_c(kf.x, kf.P, self._Q_rate, dt, z, H, R)
            if ok:
                kf.x, kf.P = x, P
                if not (dt <= 0):
                    self.t = t
                self._log.append((t, z, H, R, x, P, self.t))
                return
        self._predict_to(t)
        kf.update(z, H, R)
        self._log.append((t, z, H, R, kf.x.copy(), kf.P.copy(), self.t))

    def update_tactile(self, t_capture: float, t_now: float, force_E: np.ndarray | None,
                       std_E: np.ndarray | None = None, in_contact: bool = True) -> None:
        """Fuse a tactile measurement of the contact at ``t_capture``, arriving at ``t_now``.

        ``in_contact``: the frame shows a contact (the tactile offset applies); out of contact
        the estimate is of an undeformed gel and carries no offset."""
        if not self.use_tactile:
            return
        if force_E is None or not np.all(np.isfinite(force_E)):
            self.skipped["tactile"] += 1
            self._predict_to(t_now)
            return
        c = self.config
        z = np.asarray(force_E, dtype=float)
        R = self._R_tac
        if c.tactile_noise == "estimator" and std_E is not None and np.all(np.isfinite(std_E)):
            R = np.diag(np.maximum(np.asarray(std_E, dtype=float), c.sigma_tac_floor_n) ** 2)
        elif c.tactile_noise == "jitter" and in_contact:
            R = self._jitter_R(z)
        H = self._H_tac if in_contact else self._H_tac_free
        # Every measurement fused after the capture time (F/T and tactile alike) is undone,
        # the frame is fused at its capture time, and those measurements are applied again.
        i = bisect.bisect_right([e[0] for e in self._log], t_capture)
        replay: list = []
        if i > 0:
            replay = [(e[0], e[1], e[2], e[3]) for e in self._log[i:]]
            *_, x, P, t_state = self._log[i - 1]
            self.kf.x, self.kf.P, self.t = x.copy(), P.copy(), t_state
            del self._log[i:]
            if replay:
                self.late_tactile += 1
            t_fuse = t_capture
        else:
            # Older than the whole history (or none kept since ``start_contact``): fuse it
            # now, at the filter's time (approximate).
            t_fuse = max(self.t, t_capture)
        self._apply(t_fuse, z, H, R)
        self.updates["tactile"] += 1
        for t_m, z_m, H_m, R_m in replay:
            self._apply(t_m, z_m, H_m, R_m)
        self._predict_to(t_now)

    def start_contact(self, t: float, ft_bias_std_n: float | np.ndarray | None = None) -> None:
        """A new contact begins at ``t``: the priors of the bias states start again.

        ``b_ft`` restarts at zero with std ``ft_bias_std_n`` (scalar or per axis of E [N]):
        the uncertainty of the tare the F/T measurements were just re-zeroed with; None keeps
        its present estimate. ``b_tac`` restarts at zero with ``sigma_tac_bias0_n`` (a new
        contact, a new offset). Their correlations with the rest are dropped, and so is the
        measurement history (a tactile frame captured before the restart is fused on
        arrival)."""
        self._predict_to(t)
        x, P = self.kf.x, self.kf.P
        for idx, std in ((self._i_ft, ft_bias_std_n), (self._i_tac, self.config.sigma_tac_bias0_n)):
            if idx is None or std is None:
                continue
            s = np.broadcast_to(np.asarray(std, dtype=float), (3,))
            if not (np.isfinite(s).all() and (s >= 0).all()):
                raise ValueError(f"bias prior std {s.tolist()} must be finite and >= 0 [N]")
            x[idx] = 0.0
            P[idx, :] = 0.0
            P[:, idx] = 0.0
            P[idx, idx] = np.diag(s**2)
        self._log.clear()
        self._jit_last = None
        self._jit_d2.clear()
        self.contacts += 1

    def _jitter_R(self, z: np.ndarray) -> np.ndarray:
        """R_tac from this contact's frame-to-frame differences (``tactile_noise="jitter"``)."""
        c = self.config
        if self._jit_last is not None:
            self._jit_d2.append((z - self._jit_last) ** 2)
        self._jit_last = z.copy()
        if len(self._jit_d2) < 10:
            return self._R_tac
        # var(z_k - z_k-1) = 2 sigma^2 for white noise on a slow signal
        var = 0.5 * np.mean(self._jit_d2, axis=0)
        return np.diag(np.maximum(var, c.sigma_tac_floor_n**2))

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
    def bias_ft(self) -> np.ndarray:
        """Estimated F/T bias since the tare, E [N] (zeros without that state)."""
        return self.kf.x[self._i_ft].copy() if self._i_ft is not None else np.zeros(3)

    @property
    def bias_tac(self) -> np.ndarray:
        """Estimated tactile offset of the present contact, E [N] (zeros without that state)."""
        return self.kf.x[self._i_tac].copy() if self._i_tac is not None else np.zeros(3)

    def bias_pushes(self, n_E: np.ndarray) -> tuple[float, float]:
        """The F/T bias and the tactile offset as pushes along the unit normal ``n_E`` (E):
        ``-b . n`` [N] each (0 without the state); the numbers ``-float(bias_ft @ n_E)`` and
        ``-float(bias_tac @ n_E)`` give, without their copies."""
        x = self.kf.x
        b_ft = -float(x[self._i_ft] @ n_E) if self._i_ft is not None else -float(np.zeros(3) @ n_E)
        b_tac = -float(x[self._i_tac] @ n_E) if self._i_tac is not None else -float(np.zeros(3) @ n_E)
        return b_ft, b_tac

    @property
    def force_std(self) -> np.ndarray:
        return np.sqrt(np.diag(self.kf.P)[:3])
