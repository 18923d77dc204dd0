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

from aerotact import jit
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
        # The measurement matrices by index (the history keeps the index): F/T, tactile in
        # contact, tactile out of contact.
        self._Hs = np.stack([self._H_ft, self._H_tac, self._H_tac_free])
        self.contacts = 0
        self._jit_last: np.ndarray | None = None
        self._jit_d2: deque[np.ndarray] = deque(maxlen=config.jitter_frames)
        self._hist = _History(n)
        # the F/T update and a tactile frame's re-application by one compiled call each where
        # numba loads (the same arithmetic as the Python path, bit for bit); False: Python
        self.compiled = _ft_update_c is not None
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
        z = _force3(force_E, "F/T force measurement")
        kf, h = self.kf, self._hist
        if self.compiled and kf.compiled:
            h.make_room()
            # the prediction, the update, the history's new entry and its trim in one call
            x, P, t_f, h.lo, h.hi, ok = _ft_update_c(kf.x, kf.P, self.t, self._Q_rate, self._H_ft, self._R_ft, z, t,
                                                     t - self.config.history_s, *h.arrays(), h.lo, h.hi)
            if ok:
                kf.x, kf.P, self.t = x, P, t_f
                self.updates["ft"] += 1
                return
        self._apply(t, z, 0, self._R_ft)
        self.updates["ft"] += 1
        self._trim(t)

    def _apply(self, t: float, z: np.ndarray, h: int, R: np.ndarray) -> None:
        """Predict to ``t``, fuse ``z = H x + v, v ~ N(0, R)`` with ``H = self._Hs[h]``, and
        keep it in the history with the state after it (for re-application when an older
        tactile frame arrives)."""
        kf, H = self.kf, self._Hs[h]
        if kf.compiled and _predict_joseph_c is not None:
            # The prediction and the update in one compiled call (the same arithmetic)
            dt = t - self.t
            x, P, ok = _predict_joseph_c(kf.x, kf.P, self._Q_rate, dt, z, H, R)
            if ok:
                kf.x, kf.P = x, P
                if not (dt <= 0):
                    self.t = t
                self._hist.append(t, z, h, R, x, P, self.t)
                return
        self._predict_to(t)
        kf.update(z, H, R)
        self._hist.append(t, z, h, R, kf.x, kf.P, self.t)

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
        z = _force3(force_E, "tactile force measurement")
        R = self._R_tac
        if c.tactile_noise == "estimator" and std_E is not None and np.all(np.isfinite(std_E)):
            R = np.diag(np.maximum(_force3(std_E, "tactile force std"), c.sigma_tac_floor_n) ** 2)
        elif c.tactile_noise == "jitter" and in_contact:
            R = self._jitter_R(z)
        h = 1 if in_contact else 2
        kf, hist = self.kf, self._hist
        if self.compiled and kf.compiled:
            hist.make_room()
            x, P, t_f, hist.hi, late, ok = _fuse_late_c(kf.x, kf.P, self.t, self._Q_rate, self._Hs, z, h, R, t_capture,
                                                        t_now, *hist.arrays(), hist.lo, hist.hi)
            if ok:
                kf.x, kf.P, self.t = x, P, t_f
                self.updates["tactile"] += 1
                self.late_tactile += late
                return
        # Every measurement fused after the capture time (F/T and tactile alike) is undone,
        # the frame is fused at its capture time, and those measurements are applied again.
        lo, hi = hist.lo, hist.hi
        i = bisect.bisect_right(hist.t, t_capture, lo, hi)
        replay: list = []
        if i > lo:
            replay = [(float(hist.t[j]), hist.z[j].copy(), int(hist.h[j]), hist.R[j].copy()) for j in range(i, hi)]
            kf.x, kf.P, self.t = hist.x[i - 1].copy(), hist.P[i - 1].copy(), float(hist.ts[i - 1])
            hist.hi = i
            if replay:
                self.late_tactile += 1
            t_fuse = t_capture
        else:
            # Older than the whole history (or none kept since ``start_contact``): fuse it
            # now, at the filter's time (approximate).
            t_fuse = max(self.t, t_capture)
        self._apply(t_fuse, z, h, R)
        self.updates["tactile"] += 1
        for t_m, z_m, h_m, R_m in replay:
            self._apply(t_m, z_m, h_m, R_m)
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
        self._hist.lo = self._hist.hi = 0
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
        """Drop the history older than ``history_s`` before ``t``; the newest entry stays."""
        h = self._hist
        keep = t - self.config.history_s
        k = h.lo
        while k < h.hi - 1 and h.t[k] < keep:
            k += 1
        h.lo = k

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

    @property
    def bias_index(self) -> tuple[int, int]:
        """Where the F/T bias and the tactile offset start in the state ``kf.x`` (3 entries each),
        -1 for a state the filter does not have."""
        return (-1 if self._i_ft is None else self._i_ft.start, -1 if self._i_tac is None else self._i_tac.start)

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


def _force3(force_E, what: str) -> np.ndarray:
    """A measured force as a float64 (3,) array; another shape is refused by name."""
    z = np.asarray(force_E, dtype=float)
    if z.shape != (3,):
        raise ValueError(f"{what} of shape {z.shape}: the filter takes 3-vectors [N] in E")
    return z


class _History:
    """The filter's recent measurement updates, in the order of their times: rows
    ``[lo, hi)`` of preallocated arrays (one compiled call reads and writes them; a list of
    tuples cost a Python loop per re-applied measurement).

    Per row: the measurement time ``t``, ``z`` (3,), the index ``h`` of its measurement
    matrix, its noise ``R`` (3, 3), and the state after it: ``x`` (n,), ``P`` (n, n) and the
    filter's time ``ts``. The arrays grow (doubling) and move their rows back to the start
    when full (:meth:`make_room`).
    """

    def __init__(self, n: int, capacity: int = 64):
        self.n = n
        self.lo = self.hi = 0
        self._alloc(capacity)

    def _alloc(self, cap: int) -> None:
        n = self.n
        self.t, self.z, self.h = np.empty(cap), np.empty((cap, 3)), np.empty(cap, np.int64)
        self.R = np.empty((cap, 3, 3))
        self.x, self.P, self.ts = np.empty((cap, n)), np.empty((cap, n, n)), np.empty(cap)

    def arrays(self) -> tuple:
        return self.t, self.z, self.h, self.R, self.x, self.P, self.ts

    def make_room(self) -> None:
        """At least one free row after ``hi`` (a call adds at most one row)."""
        cap = len(self.t)
        if self.hi < cap:
            return
        lo, hi = self.lo, self.hi
        rows = [a[lo:hi].copy() for a in self.arrays()]
        if hi - lo > cap // 2:
            self._alloc(2 * cap)
        for a, r in zip(self.arrays(), rows):
            a[: hi - lo] = r
        self.lo, self.hi = 0, hi - lo

    def append(self, t, z, h, R, x, P, ts) -> None:
        self.make_room()
        k = self.hi
        self.t[k], self.z[k], self.h[k], self.R[k], self.x[k], self.P[k], self.ts[k] = t, z, h, R, x, P, ts
        self.hi = k + 1


def _ft_update(x, P, t, Q_rate, H, R, z, t_meas, keep, lt, lz, lh, lR, lx, lP, ls, lo, hi):  # pragma: no cover
    """:meth:`ContactForceFilter.update_ft`'s compiled step: the prediction to ``t_meas`` and
    the update (``_predict_joseph``), the new history row at ``hi`` (room for it made by the
    caller) and the trim of the rows older than ``keep`` (the newest stays). Returns
    (x, P, filter time, lo, hi, ok); ok False leaves the history as it was."""
    dt = t_meas - t
    x2, P2, ok = _predict_joseph_c(x, P, Q_rate, dt, z, H, R)
    if not ok:
        return x, P, t, lo, hi, False
    if not (dt <= 0.0):
        t = t_meas
    _put_c(lt, lz, lh, lR, lx, lP, ls, hi, t_meas, z, 0, R, x2, P2, t)
    hi += 1
    while lo < hi - 1 and lt[lo] < keep:
        lo += 1
    return x2, P2, t, lo, hi, True


def _put(lt, lz, lh, lR, lx, lP, ls, k, t, z, h, R, x, P, ts):  # pragma: no cover - compiled
    """History row ``k`` := (t, z, h, R, x, P, ts)."""
    lt[k] = t
    lh[k] = h
    ls[k] = ts
    for a in range(3):
        lz[k, a] = z[a]
        for b in range(3):
            lR[k, a, b] = R[a, b]
    n = x.shape[0]
    for a in range(n):
        lx[k, a] = x[a]
        for b in range(n):
            lP[k, a, b] = P[a, b]


def _fuse_late(x, P, t, Q_rate, Hs, z, h, R, t_capture, t_now, lt, lz, lh, lR, lx, lP, ls, lo, hi):  # pragma: no cover
    """:meth:`ContactForceFilter.update_tactile`'s re-application in one compiled call: undo the
    rows after ``t_capture``, fuse the frame there, fuse those rows again, predict to ``t_now``
    (the Python path's steps in its order). Returns (x, P, filter time, hi, late, ok): ``late``
    1 where rows were re-applied; ok False (an update that did not come out finite) leaves
    everything as it was, for the Python path."""
    i = hi
    while i > lo and lt[i - 1] > t_capture:  # bisect_right of the sorted times
        i -= 1
    k = hi - i if i > lo else 0
    # the rows to re-apply, before their places are written
    rt, rz, rh, rR = lt[i:i + k].copy(), lz[i:i + k].copy(), lh[i:i + k].copy(), lR[i:i + k].copy()
    if i > lo:
        xs, Ps, ts = lx[i - 1].copy(), lP[i - 1].copy(), ls[i - 1]
        t_fuse = t_capture
        at = i
    else:
        xs, Ps, ts = x, P, t
        t_fuse = t_capture if t_capture > t else t  # max(t, t_capture)
        at = hi
    n = x.shape[0]
    out_x = np.empty((k + 1, n))
    out_P = np.empty((k + 1, n, n))
    out_t = np.empty(k + 1)
    for j in range(k + 1):
        if j == 0:
            tm, zm, hm, Rm = t_fuse, z, h, R
        else:
            tm, zm, hm, Rm = rt[j - 1], rz[j - 1], rh[j - 1], rR[j - 1]
        dt = tm - ts
        x2, P2, ok = _predict_joseph_c(xs, Ps, Q_rate, dt, zm, Hs[hm], Rm)
        if not ok:
            return x, P, t, hi, 0, False
        xs, Ps = x2, P2
        if not (dt <= 0.0):
            ts = tm
        out_x[j] = x2
        out_P[j] = P2
        out_t[j] = ts
    for j in range(k + 1):
        if j == 0:
            _put_c(lt, lz, lh, lR, lx, lP, ls, at, t_fuse, z, h, R, out_x[0], out_P[0], out_t[0])
        else:
            _put_c(lt, lz, lh, lR, lx, lP, ls, at + j, rt[j - 1], rz[j - 1], rh[j - 1], rR[j - 1], out_x[j], out_P[j],
                 out_t[j])
    # _predict_to(t_now): P + Q_rate dt, elementwise as NumPy's
    dt = t_now - ts
    if not (dt <= 0.0):
        Pp = np.empty((n, n))
        for a in range(n):
            for b in range(n):
                Pp[a, b] = Ps[a, b] + Q_rate[a, b] * dt
        Ps = Pp
        ts = t_now
    return xs, Ps, ts, at + k + 1, 1 if k > 0 else 0, True


_put_c = jit.njit(_put) if _predict_joseph_c is not None else None
_ft_update_c = jit.njit(_ft_update) if _put_c is not None else None
_fuse_late_c = jit.njit(_fuse_late) if _put_c is not None else None
