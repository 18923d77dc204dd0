"""The supervisor: the stack trusts no stream it has not checked, on every controller tick.

Checks (limits in ``SupervisorConfig``, ``onboard.supervisor``):

- **freshness** of every stream the stack uses: the time since its last message (IMU, motion
  capture or the autopilot's state estimate, F/T, tactile frames) against a limit per stream;
- **plausibility** of each: F/T samples finite, inside the sensor's range and not stuck (a real
  sensor's noise never repeats a reading exactly), and never reading a pull on the wall (the
  pad can only push); tactile frames not frozen (the same image again) and trackable (the
  marker tracker accepts the frame); motion-capture fixes close to the estimate (the
  innovation; a jump is a bias in the state estimate);
- **agreement** of F/T and tactile in contact: their push difference must not step (each has
  a steady offset; a step within ``jump_window_s`` larger than ``jump_n`` is one of them going
  wrong, and the one whose own reading stepped is blamed);
- **the vehicle**: the force the rotors, the contact and gravity cannot explain (the IMU's
  specific force times the mass, less the commanded rotor force and the measured contact
  force), low-passed: a rotor losing thrust, a gust;
- **the push limit on every source** (F/T, tactile and fused, whichever are healthy), not only
  the one that steers the push;
- **the contact** in force control, from the trusted sources: the F/T sees a lost contact
  within 10 ms, the tactile detector within ~0.1 s.

Responses (each logged with its time in ``events`` and, for an abort, as the mission's
``abort_reason``):

=====================================  =========================================================
finding                                response
=====================================  =========================================================
tactile stale, frozen or untrackable   degrade to the F/T (if healthy) for the force and the
                                       contact state; else retreat
F/T stale, NaN, out of range, stuck,   degrade to tactile (if healthy); else retreat
reading a pull, or stepped
both force sources unhealthy           retreat
contact lost in force control          hold: the push is released at once and the vehicle holds
                                       where it is; force control resumes if the contact comes
                                       back, the mission retreats if it does not
                                       (``mission.contact_loss_s``)
push above the limit on any source     retreat
motion capture stale                   retreat (the state estimate runs on the IMU alone)
autopilot estimate stale               retreat (``onboard.state_source`` autopilot: the stack
                                       flies on the last estimate it got)
motion-capture fix far from estimate   retreat (a bias in the state estimate)
unexplained force on the vehicle       retreat
IMU stale                              retreat
=====================================  =========================================================

"Retreat" is the mission's abort: back off along the wall normal to the stand-off point and
land. A degraded source stays degraded for the rest of the flight.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from pydantic import Field

from aerotact import jit
from aerotact.configbase import BlockConfig
from aerotact.smallvec import norm

__all__ = ["SupervisorConfig", "Supervisor", "SupervisorEvent"]


class SupervisorConfig(BlockConfig):
    """Limits of the supervisor (module docstring)."""

    imu_max_age_s: float = Field(0.05, gt=0, description="IMU silent for longer than this is a fault [s] (15 "
                                 "controller ticks).")
    mocap_max_age_s: float = Field(0.1, gt=0, description="No motion-capture fix for longer [s] (24 fixes at "
                                   "240 Hz).")
    autopilot_max_age_s: float = Field(0.1, gt=0, description="No autopilot state estimate for longer [s] "
                                       "(onboard.state_source autopilot; PX4 streams ODOMETRY at 30-250 Hz).")
    ft_max_age_s: float = Field(0.05, gt=0, description="No F/T sample for longer [s] (the Net F/T streams at "
                                "1-7 kHz).")
    tactile_max_age_s: float = Field(0.25, gt=0, description="No tactile frame captured for longer [s] (7 frames "
                                     "at 30 Hz; one frame of latency and the odd dropped frame are normal).")
    ft_range_n: float = Field(65.0, gt=0, description="F/T force range per axis [N] (ATI Gamma SI-65-5: 65 N in "
                              "x and y); a reading at it is saturated.")
    ft_stuck_samples: int = Field(12, ge=2, description="An F/T axis reading the same value this many times in a "
                                  "row is stuck or clipped (10 ms at 1200 Hz; the sensor's noise never repeats).")
    frozen_frames: int = Field(3, ge=2, description="The same tactile image this many times in a row is a "
                               "frozen camera.")
    invalid_frames: int = Field(6, ge=1, description="Tactile frames in a row the marker tracker rejects "
                                "(occluded, dark or saturated gel).")
    jump_n: float = Field(3.0, gt=0, description="Step in the F/T-tactile push difference that is a sensor "
                          "going wrong [N] (the sources' own offsets are steady within a contact).")
    jump_window_s: float = Field(0.1, gt=0, description="The step is the mean over this [s] ...")
    jump_base_s: float = Field(0.5, gt=0, description="... against the mean over this before it [s].")
    jump_hold_s: float = Field(0.2, gt=0, description="The step must last this long [s]: a true change of the "
                               "force reaches the tactile estimate a frame or two after the F/T (30 Hz, one frame "
                               "late), and the difference comes back.")
    innovation_max_m: float = Field(0.01, gt=0, description="A motion-capture fix this far from the estimate "
                                    "(at its capture time) is a bias or a glitch [m] (noise: 0.2 mm).")
    residual_max_n: float = Field(3.0, gt=0, description="Force on the vehicle that neither rotors, contact nor "
                                  "gravity explain, low-passed [N]: a rotor losing a third of its thrust at hover.")
    residual_tau_s: float = Field(0.15, gt=0, description="Low-pass time constant of that residual [s] (the "
                                  "20 ms motor lag makes fast commands look unexplained).")
    ft_contact_n: float = Field(0.5, gt=0, description="F/T push above which the gel counts as touching when "
                                "the tactile stream is not trusted, and below which (for ft_loss_ticks ticks, once "
                                "it was twice as much) a contact counts as lost before the tactile detector sees "
                                "it [N] (the F/T's noise: 0.6 N).")
    ft_loss_ticks: int = Field(3, ge=1, description="Controller ticks of F/T push below ft_contact_n that end a "
                               "contact (10 ms at 300 Hz).")
    ft_pull_n: float = Field(2.0, gt=0, description="An F/T reading a pull on the wall of more than this is "
                             "wrong (the pad can only push) [N] (3x its noise).")


@dataclass(frozen=True)
class SupervisorEvent:
    """A finding and what was done: ``t`` [s], ``stream`` (``imu``, ``mocap``, ``autopilot``, ``ft``,
    ``tactile``, ``vehicle``, ``push``), ``what`` (the finding), ``response`` (``degrade to ft``,
    ``degrade to tactile``, ``retreat``)."""

    t: float
    stream: str
    what: str
    response: str


class Supervisor:
    """Stream health and the response (module docstring).

    Parameters
    ----------
    config : SupervisorConfig
    force_source : str
        The configured source (``ft``, ``tactile``, ``fused``).
    max_push_n : float
        The push limit [N] (``onboard.mission.max_force_n``).
    max_push_hold_s : float
        How long a push must stay above it [s] (``onboard.mission.max_force_hold_s``; 0: at once).
    mass_kg : float
        The vehicle's mass (for the unexplained-force residual).
    contact : bool
        A contact mission (F/T and tactile streams are expected).
    """

    def __init__(self, config: SupervisorConfig, force_source: str, max_push_n: float, mass_kg: float,
                 contact: bool, dt: float, max_push_hold_s: float = 0.0):
        """``dt``: the controller period [s]."""
        self.config = config
        self.source = force_source
        self.max_push_n = float(max_push_n)
        self.max_push_hold_s = float(max_push_hold_s)
        self._over_since: dict[str, float] = {}
        self.m = float(mass_kg)
        self.contact = contact
        self.dt = float(dt)
        self.events: list[SupervisorEvent] = []
        self.abort_reason = ""
        self.unhealthy: dict[str, str] = {}
        c = config
        self._ft_last: list[float] | None = None  # the last F/T force, Python floats
        self._ft_range, self._ft_stuck = c.ft_range_n, c.ft_stuck_samples
        self._ft_same = 0
        self._ft_bad = ""
        self._img_last: np.ndarray | None = None
        self._frozen = 0
        self._invalid = 0
        self._tactile_bad = ""
        self._contact_lost = False
        self._step_since: float | None = None
        self._step_base = np.zeros(2)
        self._ft_armed = False
        self._ft_low = 0
        self._ft_pull = 0
        n = max(2, int(round((c.jump_window_s + c.jump_base_s) / dt)))
        # The last n (ft, tactile) pushes, oldest first, as rows hist[_h0 - n:_h0] of a buffer
        # twice as long (moved back when full): the window is a contiguous (n, 2) view, the
        # array np.asarray of a deque of the same pairs would give, without building it per tick.
        self._hist_n = n
        self._hist = np.empty((2 * n, 2))
        self._h0 = 0
        self._n_window = max(1, int(round(c.jump_window_s / dt)))
        self._residual = np.zeros(3)
        # the freshness limit of each stream checked, in the order of the findings
        common = {"ft": c.ft_max_age_s, "tactile": c.tactile_max_age_s} if contact else {}
        self._limits_mocap = {"imu": c.imu_max_age_s, "mocap": c.mocap_max_age_s, **common}
        self._limits_autopilot = {"imu": c.imu_max_age_s, "autopilot": c.autopilot_max_age_s, **common}
        self.residual_peak_n = 0.0  # the largest unexplained force seen while airborne [N]
        self._alpha = 1.0 - math.exp(-dt / c.residual_tau_s)

    # ------------------------------------------------------------------ per message

    def ft_sample(self, force: np.ndarray, values: list[float] | None = None) -> None:
        """An F/T sample as it arrives: finite, in range, not stuck. ``values``: the same force
        as three Python floats, where the caller has them already."""
        if self._ft_bad:
            return
        # (Python floats: at 1200 Hz NumPy's per-call cost on 3 numbers was most of this check)
        if values is None:
            values = force.tolist() if isinstance(force, np.ndarray) else [float(x) for x in force]
        f0, f1, f2 = values
        if not (math.isfinite(f0) and math.isfinite(f1) and math.isfinite(f2)):
            self._ft_bad = "F/T reads NaN"
        elif max(abs(f0), abs(f1), abs(f2)) >= self._ft_range:
            self._ft_bad = f"F/T saturated ({np.round(force, 2).tolist()} N, range {self.config.ft_range_n} N)"
        elif (last := self._ft_last) is not None and (f0 == last[0] or f1 == last[1] or f2 == last[2]):
            # one axis repeating its reading exactly: stuck, or clipped at a range
            self._ft_same += 1
            if self._ft_same + 1 >= self._ft_stuck:
                self._ft_bad = (f"F/T stuck: an axis reads the same {self._ft_same + 1} times in a row "
                                f"({np.round(force, 3).tolist()} N)")
        else:
            self._ft_same = 0
        self._ft_last = values

    def tactile_frame(self, image: np.ndarray, valid: bool) -> None:
        """A tactile frame as the pipeline processes it: not frozen, trackable."""
        c = self.config
        last = self._img_last
        # (a sparse grid of pixels first: two frames with camera noise differ there at once)
        arrays = isinstance(image, np.ndarray) and isinstance(last, np.ndarray) and image.shape == last.shape
        same = last is not None and (not arrays or np.array_equal(image[::16, ::16], last[::16, ::16])) \
            and np.array_equal(image, last)
        self._frozen = self._frozen + 1 if same else 0
        self._img_last = image
        self._invalid = 0 if valid else self._invalid + 1
        if "tactile" not in self.unhealthy:
            if self._frozen + 1 >= c.frozen_frames:
                self._tactile_bad = f"tactile camera frozen ({self._frozen + 1} identical frames)"
            elif self._invalid >= c.invalid_frames:
                self._tactile_bad = f"tactile frames untrackable ({self._invalid} in a row: occluded gel?)"

    # ------------------------------------------------------------------ per tick

    def check(self, t: float, ages: dict[str, float], innovation_m: float, imu_accel_B: np.ndarray | None,
              commanded_force_B: np.ndarray, contact_force_B: np.ndarray, pushes: dict[str, float],
              in_force_control: bool, airborne: bool) -> None:
        """One tick's findings (see the module docstring); sets ``source`` and ``abort_reason``.

        Parameters
        ----------
        ages : dict
            Seconds since the last message of each stream the stack uses.
        innovation_m : float
            Distance of the newest motion-capture fix from the estimate [m] (0 without one).
        imu_accel_B : (3,) ndarray or None
            Specific force [m/s^2], B.
        commanded_force_B : (3,) ndarray
            The rotor force the last command asked for, B [N].
        contact_force_B : (3,) ndarray
            The measured force of the surface on the pad, B [N] (zeros when none).
        pushes : dict
            Push along the wall normal of each source (``ft``, ``tactile``, ``fused``) [N].
        in_force_control : bool
        airborne : bool
            The vehicle flies (the residual and the push limit are checked then; on the ground
            the floor carries it).
        """
        c = self.config
        # the state stream is the motion capture, or the autopilot's estimate when the stack uses it
        limits = self._limits_autopilot if "autopilot" in ages else self._limits_mocap
        for stream, lim in limits.items():
            age = ages.get(stream, math.inf)
            if age > lim and stream not in self.unhealthy:
                self._fault(t, stream, f"{stream} stale ({age:.3f} s without a message, limit {lim} s)")
        if innovation_m > c.innovation_max_m and "mocap" not in self.unhealthy:
            self._fault(t, "mocap", f"motion-capture fix {innovation_m * 1e3:.1f} mm from the estimate "
                                    f"(limit {c.innovation_max_m * 1e3:.0f} mm): a biased state estimate")
        if self.contact:
            if self._ft_bad and "ft" not in self.unhealthy:
                self._fault(t, "ft", self._ft_bad)
            if self._tactile_bad and "tactile" not in self.unhealthy:
                self._fault(t, "tactile", self._tactile_bad)
            if in_force_control:
                self._agreement(t, pushes)
            push_ft = pushes.get("ft", math.nan)
            self._ft_pull = self._ft_pull + 1 if airborne and push_ft < -c.ft_pull_n else 0
            if self._ft_pull >= c.ft_loss_ticks and "ft" not in self.unhealthy:
                self._fault(t, "ft", f"F/T reads a pull of {-push_ft:.1f} N on the wall (the pad can only push; "
                                     f"limit {c.ft_pull_n} N): a bias")
            for src, push in pushes.items() if airborne else ():
                healthy = src == "fused" and not self.unhealthy.keys() & {"ft", "tactile"} or src in ("ft", "tactile") \
                    and src not in self.unhealthy
                if healthy and push > self.max_push_n and not self.abort_reason:
                    since = self._over_since.setdefault(src, t)
                    if t - since >= self.max_push_hold_s:
                        held = f" for {t - since:.3f} s" if self.max_push_hold_s else ""
                        self._fault(t, "push", f"{src} push {push:.1f} N above the limit {self.max_push_n} N{held}")
                else:
                    self._over_since.pop(src, None)
        if imu_accel_B is not None and airborne:
            # unexplained force: m f_imu = F_rotors + F_contact + F_other (gravity is not in f_imu)
            # (per axis in Python floats: the operations of r = m f - F_cmd - F_c and
            # residual += alpha (r - residual) on the arrays, in their order)
            m, alpha = self.m, self._alpha
            a0, a1, a2 = np.asarray(imu_accel_B, dtype=float).tolist()
            c0, c1, c2 = np.asarray(commanded_force_B, dtype=float).tolist()
            f0, f1, f2 = np.asarray(contact_force_B, dtype=float).tolist()
            s0, s1, s2 = self._residual.tolist()
            res = self._residual = np.array([s0 + alpha * (m * a0 - c0 - f0 - s0), s1 + alpha * (m * a1 - c1 - f1 - s1),
                                             s2 + alpha * (m * a2 - c2 - f2 - s2)])
            mag = norm(res)
            self.residual_peak_n = max(self.residual_peak_n, mag)
            if mag > c.residual_max_n and "vehicle" not in self.unhealthy:
                self._fault(t, "vehicle", f"{mag:.1f} N on the vehicle that rotors and contact do not explain "
                                          f"(limit {c.residual_max_n} N): a rotor losing thrust, a gust?")

    def _agreement(self, t: float, pushes: dict[str, float]) -> None:
        """A lasting step in the F/T-tactile push difference, blamed on the one whose own
        reading stepped."""
        if self.unhealthy.keys() & {"ft", "tactile"}:
            return
        a, b = pushes.get("ft", math.nan), pushes.get("tactile", math.nan)
        if not (math.isfinite(a) and math.isfinite(b)):
            return
        n, k = self._hist_n, self._h0
        if k == len(self._hist):
            self._hist[: n - 1] = self._hist[k - n + 1 : k]
            k = n - 1
        self._hist[k] = (a, b)
        self._h0 = k = k + 1
        if k < n:
            return
        if _window_means_c is not None:
            # NumPy's means along the rows of the (n, 2) window, bit for bit (see _window_means)
            now0, now1, before0, before1 = _window_means_c(self._hist, k - n, k - self._n_window, k)
            now = np.array([now0, now1])
            before = np.array([before0, before1])
        else:
            h = self._hist[k - n : k]
            now = h[-self._n_window:].mean(axis=0)
            before = h[: -self._n_window].mean(axis=0)
        if self._step_since is None:
            if abs((now[0] - now[1]) - (before[0] - before[1])) > self.config.jump_n:
                self._step_since, self._step_base = t, before
            return
        d = now - self._step_base
        if abs(d[0] - d[1]) <= self.config.jump_n:
            self._step_since = None  # the other caught up: a true change of the force
        elif t - self._step_since >= self.config.jump_hold_s:
            blame = "ft" if abs(d[0]) > abs(d[1]) else "tactile"
            i, o = (0, 1) if blame == "ft" else (1, 0)
            self._fault(t, blame, f"{blame} push stepped by {d[i]:+.1f} N while the other moved {d[o]:+.1f} N "
                                  f"(for {t - self._step_since:.2f} s)")
            self._step_since = None

    def outside_fault(self, t: float, stream: str, what: str) -> None:
        """A finding made outside the stack (the hardware plant's safety layer: the autopilot
        left OFFBOARD, its link went silent): logged as an event, and the response is the
        retreat."""
        if stream in ("ft", "tactile"):
            raise ValueError(f"outside_fault stream {stream!r}: a sensor stream's faults are the supervisor's own "
                             "findings")
        self._fault(t, stream, what)

    def _fault(self, t: float, stream: str, what: str) -> None:
        """Record a finding and take the response."""
        self.unhealthy[stream] = what
        response = "retreat"
        if stream in ("ft", "tactile"):
            other = "tactile" if stream == "ft" else "ft"
            if other in self.unhealthy:
                response = "retreat"
            elif self.source in (stream, "fused"):
                response = f"degrade to {other}"
                self.source = other
            else:
                response = "none (not the force source)"
        if response == "retreat" and not self.abort_reason:
            self.abort_reason = f"supervisor: {what}"
        self.events.append(SupervisorEvent(t, stream, what, response))

    def contact_state(self, t: float, tactile_in_contact: bool, push_ft: float, in_force_control: bool) -> bool:
        """The contact state from the trusted sources, and a lost contact in force control logged
        (the stack then releases the push at once).

        The tactile detector decides, unless it is not trusted (then the F/T push above
        ``ft_contact_n``). The F/T also ends a contact before the detector does (its dwell and the
        camera's latency take ~70 ms): once its push was above twice ``ft_contact_n`` in this
        contact, ``ft_loss_ticks`` ticks below ``ft_contact_n`` are a loss."""
        c = self.config
        ft_ok = "ft" not in self.unhealthy and math.isfinite(push_ft)
        if "tactile" in self.unhealthy:
            contact = ft_ok and push_ft > c.ft_contact_n
        else:
            contact = tactile_in_contact
            if contact and ft_ok:
                self._ft_armed = self._ft_armed or push_ft > 2 * c.ft_contact_n
                self._ft_low = self._ft_low + 1 if self._ft_armed and push_ft < c.ft_contact_n else 0
                contact = self._ft_low < c.ft_loss_ticks
            elif not contact:
                self._ft_armed, self._ft_low = False, 0
        lost = in_force_control and not contact
        if lost and not self._contact_lost:
            self.events.append(SupervisorEvent(t, "contact", "contact lost during force control",
                                               "hold (push released; retreat if it does not come back)"))
        self._contact_lost = lost
        return contact


def _window_means(hist, lo, mid, hi):  # pragma: no cover - compiled
    """Column means of the rows ``[mid, hi)`` ("now") and ``[lo, mid)`` ("before") of the (m, 2)
    buffer ``hist``, as four floats: ``hist[mid:hi].mean(axis=0)`` and ``hist[lo:mid].mean(axis=0)``
    bit for bit (NumPy sums a C-ordered array along its rows one row after the other, and
    divides by the count; an empty range gives NaN as there)."""
    a0 = 0.0
    a1 = 0.0
    for i in range(mid, hi):
        a0 += hist[i, 0]
        a1 += hist[i, 1]
    b0 = 0.0
    b1 = 0.0
    for i in range(lo, mid):
        b0 += hist[i, 0]
        b1 += hist[i, 1]
    n_now = float(hi - mid)
    n_before = float(mid - lo)
    return a0 / n_now, a1 / n_now, b0 / n_before, b1 / n_before


_window_means_c = jit.njit(_window_means)
